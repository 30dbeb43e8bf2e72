"""Levenberg-Marquardt for sequence problems: banded in time plus a few global unknowns.

The normal equations of a sequence fit couple each frame's unknowns only
with those of nearby frames (bones within a frame, accelerations over three
frames), plus a handful of global unknowns (bone lengths, focal length).
Ordered frame by frame, the local block is banded (half-bandwidth
``kd``); the global unknowns are eliminated by a Schur complement.  One
banded Cholesky factorisation (LAPACK ``dpbtrf``) per iteration: cost linear in the
number of frames.

Robust loss: soft-L1 on a chosen range of residuals
(``rho(s) = 2 (sqrt(1 + s) - 1)``, ``s = (r / f_scale)^2``), by iteratively
reweighted least squares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg.lapack import dpbtrf, dtbtrs
from threadpoolctl import threadpool_limits


@dataclass
class SolveResult:
    x: np.ndarray
    cost: float
    iterations: int
    success: bool
    reason: str


class NotPositiveDefinite(Exception):
    pass


@dataclass
class BandLayout:
    """Where each stored entry of a sparse symmetric matrix goes in lower band storage:
    the matrix's structure (CSR ``indptr``, ``indices``), which entries lie on or below
    the diagonal (``lower``), their flat positions in the band (``at``) and the
    half-bandwidth ``kd``.  Levenberg-Marquardt's normal matrices share one structure
    (the Jacobian's pattern does not change between iterations), so it is found once."""

    indptr: np.ndarray
    indices: np.ndarray
    lower: np.ndarray
    at: np.ndarray
    kd: int

    def fits(self, A) -> bool:
        return (A.indptr.shape == self.indptr.shape and A.indices.shape == self.indices.shape
                and np.array_equal(A.indptr, self.indptr) and np.array_equal(A.indices, self.indices))


def band_layout(A, n: int, max_kd: int) -> BandLayout:
    """The :class:`BandLayout` of a symmetric CSR matrix (n, n); kd is the matrix's own
    half-bandwidth, at most ``max_kd`` (else ValueError)."""
    rows = np.repeat(np.arange(n), np.diff(A.indptr))
    d = rows - A.indices
    lower = d >= 0
    d, c = d[lower], A.indices[lower]
    kd = int(np.max(d)) if d.size else 0
    if kd > max_kd:
        raise ValueError(f"matrix half-bandwidth {kd} exceeds {max_kd}: "
                         "the unknowns are not ordered frame by frame")
    # LAPACK's layout (Fortran order: no copy on the way in); entry [d, c] at d + (kd + 1) c
    return BandLayout(A.indptr.copy(), A.indices.copy(), lower, d + (kd + 1) * c.astype(np.int64), kd)


def _lower_band(A, n: int, max_kd: int, layout: BandLayout | None = None) -> tuple[np.ndarray, BandLayout]:
    """Lower band storage (kd + 1, n) of a symmetric sparse matrix: ``ab[i - j, j] = A[i, j]``,
    and its :class:`BandLayout` (``layout`` is reused when A has its structure).

    Duplicate entries are summed, as in the sparse matrix itself, without sorting its
    indices first (a product of sparse matrices comes unsorted; sorting its 10 M entries
    took about a quarter of this function's time at 10 000 frames: 5.7 -> 4.2 s CPU over
    one fit; the layout found once instead of every iteration: 4.5 -> 2.2 s over the six
    calls of one fit at 10 000 frames, the same numbers).
    """
    A = A.tocsr()                                    # (a product of sparse matrices already is)
    if layout is None or not layout.fits(A):
        layout = band_layout(A, n, max_kd)
    flat = np.bincount(layout.at, weights=A.data[layout.lower], minlength=(layout.kd + 1) * n)
    return flat.reshape((layout.kd + 1, n), order="F"), layout


def _band_cholesky(ab):
    """Lower Cholesky factor of a banded SPD matrix (LAPACK ``dpbtrf``), same storage."""
    L, info = dpbtrf(ab, lower=1, overwrite_ab=1)
    if info != 0:
        raise NotPositiveDefinite
    return L


#: Columns of the band factor solved at a time by :func:`_band_forward`.
FORWARD_BLOCK = 1024


def _band_forward(L, rhs, block: int = FORWARD_BLOCK):
    """L^-1 rhs for the band factor L (kd + 1, n); rhs (n, k).

    Solved ``block`` rows at a time: LAPACK's ``dtbtrs`` sweeps the whole band once per
    right-hand side, and the band (99 x 48 per frame doubles: 380 MB at 10 000 frames) does
    not stay in cache between the k = 17 sweeps (the Schur complement's columns).  A block
    of the band (0.8 MB) does, and only its first kd rows couple to the block before it,
    through the kd x kd upper-triangular part of L left of the block.  CPU per solve, one
    thread, kd = 98, k = 17: 1 000 frames 91 -> 29 ms, 10 000 frames 1.11 -> 0.46 s; the
    same numbers (to 3e-15).
    """
    kd, n = L.shape[0] - 1, L.shape[1]
    block = max(block, kd)                     # each block couples only to the one before it
    if n <= 2 * block or kd == 0:
        return _tbtrs(L, rhs)
    y = np.empty_like(rhs, order="F")
    a, c = np.triu_indices(kd)                 # L[s + a, s - kd + c] = ab[kd + a - c, s - kd + c], a <= c
    for s in range(0, n, block):
        e = min(s + block, n)
        b = np.array(rhs[s:e], order="F")
        if s > 0:
            T = np.zeros((kd, kd))
            T[a, c] = L[kd + a - c, s - kd + c]
            m = min(kd, e - s)
            b[:m] -= (T @ y[s - kd:s])[:m]
        y[s:e] = _tbtrs(L[:, s:e], b)
    return y


def _tbtrs(L, rhs):
    y, info = dtbtrs(L, rhs, uplo="L", trans="N")
    if info != 0:
        raise NotPositiveDefinite
    return y


def _band_backward(L, y):
    """L^-T y for the band factor L; y (n, k)."""
    x, info = dtbtrs(L, y, uplo="L", trans="T")
    if info != 0:
        raise NotPositiveDefinite
    return x


def _loss_masks(n, robust_rows, cauchy_rows):
    """(soft-L1, Cauchy, plain) boolean masks over ``n`` residuals; a row in both takes Cauchy's."""
    mask = np.zeros(n, dtype=bool)
    mask[robust_rows] = True
    cmask = np.zeros(n, dtype=bool)
    cmask[cauchy_rows] = True
    mask &= ~cmask
    return mask, cmask, ~(mask | cmask)


def _robust(r, robust_rows, f_scale, cauchy_rows=slice(0, 0), masks=None):
    """Per-residual sqrt weights and the total cost.

    robust_rows : boolean mask or index of the residuals with the soft-L1 loss;
    cauchy_rows : ... with the Cauchy loss (f^2 / 2 log(1 + (r / f)^2): it stops pulling
    far residuals); masks : :func:`_loss_masks` of them, when the caller has it.
    """
    w = np.ones_like(r)
    mask, cmask, plain = _loss_masks(r.size, robust_rows, cauchy_rows) if masks is None else masks
    s = (r[mask] / f_scale) ** 2
    cost_rob = f_scale ** 2 * np.sum(np.sqrt(1 + s) - 1)
    w[mask] = (1 + s) ** -0.25
    sc = (r[cmask] / f_scale) ** 2
    cost_c = 0.5 * f_scale ** 2 * np.sum(np.log1p(sc))
    w[cmask] = (1 + sc) ** -0.5
    return w, cost_rob + cost_c + 0.5 * np.sum(r[plain] ** 2)


def solve_banded_lm(*args, **kwargs) -> SolveResult:
    """:func:`_solve_banded_lm` with BLAS kept to one thread: the band is narrow (98), and
    threads only add overhead (measured on a 300-frame clip, 2 cores: 0.87 s wall with one
    thread, 1.30 s wall and twice the CPU with two)."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _solve_banded_lm(*args, **kwargs)


def _solve_banded_lm(fun, x0, *, local_order: np.ndarray, global_idx: np.ndarray, bandwidth: int,
                    robust_rows=slice(0, 0), f_scale: float = 1.0, max_iter: int = 30,
                    rtol: float = 1e-6, lam0: float = 1e-3, on_iteration=None,
                    cauchy_rows=slice(0, 0)) -> SolveResult:
    """Minimise ``sum rho(r_i(x))`` by Levenberg-Marquardt.

    Parameters
    ----------
    fun : callable x -> (r (M,), J (M, P) sparse)
    x0 : (P,) start
    local_order : (P_local,) indices of the local unknowns, frame by frame
        (so that the local block of J^T J has half-bandwidth <= kd)
    global_idx : (P_global,) indices of the global unknowns
    bandwidth : half-bandwidth of the local block of J^T J in ``local_order``
        (e.g. two frames' worth of unknowns plus one joint's, when residuals
        couple frames at most 2 apart and a joint's unknowns are consecutive)
    robust_rows : the residuals that get the soft-L1 loss
    cauchy_rows : the residuals that get the Cauchy loss (:func:`_robust`)
    on_iteration : optional callable ``(iteration, max_iter)`` after each iteration
    """
    x = np.array(x0, dtype=float)
    nl, ng = len(local_order), len(global_idx)
    r, J = fun(x)
    masks = _loss_masks(r.size, robust_rows, cauchy_rows)     # the same rows every iteration
    w, cost = _robust(r, robust_rows, f_scale, cauchy_rows, masks)
    lam = lam0
    layout = None
    work = None
    it = 0
    reason = "maximum iterations reached"
    success = False
    for it in range(1, max_iter + 1):
        J = sp.csc_matrix(J)                             # no copy when it is one
        Jw = sp.csc_matrix((J.data * w[J.indices], J.indices, J.indptr), shape=J.shape)
        Jl = Jw[:, local_order]
        Jg = Jw[:, global_idx].toarray() if ng else np.zeros((Jw.shape[0], 0))
        rw = w * r
        band0, layout = _lower_band(Jl.T @ Jl, nl, bandwidth, layout)
        Bm = Jl.T @ Jg                                   # (nl, ng)
        C = Jg.T @ Jg
        gl = Jl.T @ rw
        gg = Jg.T @ rw
        diagA = band0[0].copy()
        diagC = np.diag(C).copy()
        rhs = np.asfortranarray(np.column_stack([gl, Bm]) if ng else gl[:, None])
        improved = False
        if work is None or work.shape != band0.shape:
            work = np.empty_like(band0, order="F")   # LAPACK factors in place: one buffer per fit
        for _ in range(12):
            band = work
            np.copyto(band, band0)
            band[0] += lam * (diagA + 1e-9 * diagA.mean()) + 1e-12
            try:
                # A = L L^T; with y = L^-1 [g_l, B], the Schur complement is
                # C - (L^-1 B)^T (L^-1 B), and only one column goes back through L^-T.
                L = _band_cholesky(band)
                y = _band_forward(L, rhs)
            except NotPositiveDefinite:
                lam *= 10
                continue
            yg, yB = y[:, 0], y[:, 1:]
            if ng:
                S = C + np.diag(lam * diagC + 1e-12) - yB.T @ yB
                dg = np.linalg.solve(S, gg - yB.T @ yg)
                dl = _band_backward(L, (yg - yB @ dg)[:, None])[:, 0]
            else:
                dg, dl = np.zeros(0), _band_backward(L, yg[:, None])[:, 0]
            step = np.zeros_like(x)
            step[local_order] = -dl
            step[global_idx] = -dg
            x_new = x + step
            r_new, J_new = fun(x_new)
            w_new, cost_new = _robust(r_new, robust_rows, f_scale, cauchy_rows, masks)
            if np.isfinite(cost_new) and cost_new < cost:
                rel = (cost - cost_new) / max(cost, 1e-300)
                x, r, J, w, cost = x_new, r_new, J_new, w_new, cost_new
                lam = max(lam / 3, 1e-9)
                improved = True
                break
            lam *= 4
        if on_iteration is not None:
            on_iteration(it, max_iter)
        if not improved:
            reason, success = "no further decrease", True
            break
        if rel < rtol:
            reason, success = "converged", True
            break
    return SolveResult(x, float(cost), it, success, reason)
