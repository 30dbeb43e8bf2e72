"""The sequence solver's linear algebra, pinned against dense NumPy."""

import numpy as np
import pytest
import scipy.sparse as sp

from scipy.linalg import solve_triangular
from scipy.linalg.lapack import dpbtrf

from humanimation.refine.solver import _band_forward, _lower_band, _robust, solve_banded_lm


def _chain_problem(n_frames=40, per_frame=6, n_global=3, seed=0):
    """Linear least squares shaped like a sequence fit: residuals within a frame, second
    differences of each unknown over 3 frames, and a few global unknowns seen everywhere."""
    rng = np.random.default_rng(seed)
    nl = n_frames * per_frame
    rows, cols, vals, k = [], [], [], 0
    for t in range(n_frames):
        for _ in range(2 * per_frame):                 # within-frame couplings
            a, b = rng.integers(0, per_frame, 2)
            rows += [k, k]
            cols += [t * per_frame + a, t * per_frame + b]
            vals += list(rng.normal(size=2))
            k += 1
        for i in range(per_frame):                     # each unknown's acceleration
            if t + 2 < n_frames:
                rows += [k, k, k]
                cols += [t * per_frame + i, (t + 1) * per_frame + i, (t + 2) * per_frame + i]
                vals += [1.0, -2.0, 1.0]
                k += 1
    Jl = sp.csr_matrix((vals, (rows, cols)), shape=(k, nl))
    Jg = rng.normal(size=(k, n_global))
    J = sp.hstack([Jl, sp.csr_matrix(Jg)]).tocsr()
    b = rng.normal(size=k)
    return J, b, nl


def test_lower_band_storage_and_bandwidth_check():
    A = sp.csr_matrix(np.array([[4.0, 1, 2, 0], [1, 5, 0, 3], [2, 0, 6, 1], [0, 3, 1, 7]]))
    ab, layout = _lower_band(A, 4, max_kd=2)
    assert ab.shape == (3, 4)                          # half-bandwidth 2
    np.testing.assert_array_equal(ab[0], [4, 5, 6, 7])
    np.testing.assert_array_equal(ab[1, :3], [1, 0, 1])
    np.testing.assert_array_equal(ab[2, :2], [2, 3])
    with pytest.raises(ValueError, match="half-bandwidth 2 exceeds 1"):
        _lower_band(A, 4, max_kd=1)
    # the same structure, new values: the layout is reused and the band is the new matrix's
    B = A.copy()
    B.data = B.data * 2.0
    ab2, layout2 = _lower_band(B, 4, max_kd=2, layout=layout)
    assert layout2 is layout
    np.testing.assert_array_equal(ab2, 2.0 * ab)
    # another structure: a new layout, never a stale one
    C = sp.csr_matrix(np.array([[4.0, 1, 0, 0], [1, 5, 0, 0], [0, 0, 6, 1], [0, 0, 1, 7]]))
    ab3, layout3 = _lower_band(C, 4, max_kd=2, layout=layout)
    assert layout3 is not layout and ab3.shape == (2, 4)
    np.testing.assert_array_equal(ab3[1, :3], [1, 0, 1])


@pytest.mark.parametrize("n, block", [(50, 8), (53, 7), (41, 20), (30, 3), (30, 64)])
def test_band_forward_in_blocks_matches_a_dense_triangular_solve(n, block):
    """Solved a block at a time (blocks longer than the band, a last block shorter than it,
    a block asked shorter than the band, or one block), L^-1 rhs is the dense triangular solve's."""
    kd = 6
    rng = np.random.default_rng(1)
    ab = np.asfortranarray(rng.normal(size=(kd + 1, n)) * 0.2)
    ab[0] = 2.0 + rng.random(n)
    L, info = dpbtrf(ab, lower=1)
    assert info == 0
    dense = np.zeros((n, n))
    for d in range(kd + 1):
        idx = np.arange(n - d)
        dense[idx + d, idx] = L[d, :n - d]
    rhs = rng.normal(size=(n, 4))
    y = _band_forward(L, rhs, block=block)
    np.testing.assert_allclose(y, solve_triangular(dense, rhs, lower=True), rtol=1e-12, atol=1e-12)


def test_banded_lm_solves_a_linear_problem_like_dense_least_squares():
    J, b, nl = _chain_problem()
    P = J.shape[1]
    x_dense = np.linalg.lstsq(J.toarray(), b, rcond=None)[0]
    sol = solve_banded_lm(lambda x: (J @ x - b, J), np.zeros(P), local_order=np.arange(nl),
                          global_idx=np.arange(nl, P), bandwidth=2 * 6 + 5, max_iter=20, rtol=1e-14)
    assert sol.success
    np.testing.assert_allclose(sol.x, x_dense, atol=1e-6)
    assert sol.cost == pytest.approx(0.5 * np.sum((J.toarray() @ x_dense - b) ** 2), rel=1e-9)


def test_banded_lm_refuses_unknowns_out_of_frame_order():
    J, b, nl = _chain_problem()
    P = J.shape[1]
    shuffled = np.random.default_rng(1).permutation(nl)
    with pytest.raises(ValueError, match="not ordered frame by frame"):
        solve_banded_lm(lambda x: (J @ x - b, J), np.zeros(P), local_order=shuffled,
                        global_idx=np.arange(nl, P), bandwidth=17)


def test_sequence_jacobian_structure_is_in_column_major_order():
    from humanimation.camera import Camera
    from humanimation.refine import sequence as sq
    from humanimation.skeleton import Skeleton
    uv = np.random.default_rng(0).uniform(300, 700, (7, 16, 2))
    p = sq._Problem(uv, np.ones((7, 16)), Camera.from_focal(1000, (1280, 720)), Skeleton.from_height(1.7),
                    30.0, 2.0, True, sq.ACCEL_M_S2, 0.1, True)
    order = np.lexsort((p.rows, p.cols))                      # by column, then row
    assert np.array_equal(p.csc_order, order)
    assert np.array_equal(p.csc_indices, p.rows[order])
    assert p.csc_indptr[-1] == len(p.rows) and np.all(np.diff(p.csc_indptr) >= 0)
    J = p._csc(np.arange(len(p.rows), dtype=float) + 1)      # each value lands at its own (row, col)
    assert J[p.rows[5], p.cols[5]] == 6.0 and J[p.rows[-1], p.cols[-1]] == len(p.rows)


def test_robust_losses_pinned_by_numbers():
    r = np.array([0.5, 3.0, 3.0, 3.0])
    w, cost = _robust(r, robust_rows=[1], f_scale=1.5, cauchy_rows=[2])
    # plain: r^2 / 2; soft-L1: f^2 (sqrt(1 + (r/f)^2) - 1); Cauchy: f^2 / 2 log(1 + (r/f)^2)
    assert cost == pytest.approx(0.125 + 2.25 * (np.sqrt(5) - 1) + 1.125 * np.log(5) + 4.5)
    np.testing.assert_allclose(w, [1.0, 5 ** -0.25, 5 ** -0.5, 1.0])
    # near zero both are the plain loss; far out Cauchy's pull (w^2 r) falls, soft-L1's stays
    far = np.array([30.0, 30.0])
    wf, _ = _robust(far, robust_rows=[0], f_scale=1.5, cauchy_rows=[1])
    assert (wf[1] ** 2 * 30.0) < 0.2 < 1.4 < (wf[0] ** 2 * 30.0) < 1.6
    # a row in both gets Cauchy's
    w2, _ = _robust(r, robust_rows=[1, 2], f_scale=1.5, cauchy_rows=[2])
    np.testing.assert_allclose(w2, w)
