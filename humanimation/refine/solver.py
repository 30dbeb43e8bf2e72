"""Levenberg-Marquardt for sequence problems: banded in time plus a few global unknowns.

The normal equations of a sequence fit couple each frame's unknowns only
with those of nearby frames (bones within a frame, accelerations over three
frames), plus a handful of global unknowns (bone lengths, focal length).
Ordered frame by frame, the local block is banded (half-bandwidth
``kd``); the global unknowns are eliminated by a Schur complement.  One
banded Cholesky factorisation (LAPACK ``pbtrf`` via
:func:`scipy.linalg.cholesky_banded`) per iteration: cost linear in the
number of frames.

Robust loss: soft-L1 on a chosen range of residuals
(``rho(s) = 2 (sqrt(1 + s) - 1)``, ``s = (r / f_scale)^2``), by iteratively
reweighted least squares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg.lapack import dtrtri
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


def _block_tridiagonal(A_coo, n: int, b: int):
    """Diagonal (nb, b, b) and sub-diagonal (nb - 1, b, b) blocks of a symmetric matrix (padded to nb*b)."""
    nb = -(-n // b)
    D = np.zeros((nb, b, b))
    E = np.zeros((max(nb - 1, 0), b, b))
    r, c, v = A_coo.row, A_coo.col, A_coo.data
    br, bc = r // b, c // b
    # a product's COO has no duplicate entries, so plain assignment is exact
    same = br == bc
    D[br[same], r[same] % b, c[same] % b] = v[same]
    sub = br == bc + 1
    E[bc[sub], r[sub] % b, c[sub] % b] = v[sub]
    if np.any(np.abs(br - bc) > 1):
        raise ValueError("matrix is not block-tridiagonal: the unknowns are not ordered frame by frame")
    pad = nb * b - n
    if pad:
        D[-1, b - pad:, b - pad:] = np.eye(pad)
    return D, E


def _bt_cholesky(D, E):
    """Block Cholesky of a block-tridiagonal SPD matrix.

    Returns the inverses of the diagonal factors ``Li = L_i^-1`` (nb, b, b)
    and the sub-diagonal factors ``M_i = E_i L_i^-T`` (nb - 1, b, b): with the
    inverses every later step is a matrix product, far cheaper in Python
    than many small triangular solves.
    """
    nb, b, _ = D.shape
    Li = np.empty_like(D)
    M = np.empty_like(E)
    cur = D[0]
    for i in range(nb):
        try:
            L = np.linalg.cholesky(cur)
        except np.linalg.LinAlgError:
            raise NotPositiveDefinite from None
        inv, info = dtrtri(L, lower=1)
        if info != 0:
            raise NotPositiveDefinite
        Li[i] = inv
        if i + 1 < nb:
            M[i] = E[i] @ inv.T
            cur = D[i + 1] - M[i] @ M[i].T
    return Li, M


def _bt_solve(Li, M, rhs):
    """Solve (L L^T) x = rhs for the factor of :func:`_bt_cholesky`; rhs (nb*b, k)."""
    nb, b, _ = Li.shape
    y = rhs.reshape(nb, b, -1).copy()
    for i in range(nb):
        if i:
            y[i] -= M[i - 1] @ y[i - 1]
        y[i] = Li[i] @ y[i]
    for i in range(nb - 1, -1, -1):
        if i + 1 < nb:
            y[i] -= M[i].T @ y[i + 1]
        y[i] = Li[i].T @ y[i]
    return y.reshape(nb * b, -1)


def _robust(r, robust_rows, f_scale):
    """Per-residual sqrt weights and the total cost.

    robust_rows : boolean mask or index of the residuals with the soft-L1 loss.
    """
    w = np.ones_like(r)
    mask = np.zeros(r.size, dtype=bool)
    mask[robust_rows] = True
    s = (r[mask] / f_scale) ** 2
    cost_rob = f_scale ** 2 * np.sum(np.sqrt(1 + s) - 1)
    w[mask] = (1 + s) ** -0.25
    return w, cost_rob + 0.5 * np.sum(r[~mask] ** 2)


def solve_banded_lm(*args, **kwargs) -> SolveResult:
    """:func:`_solve_banded_lm` with BLAS kept to one thread: its many small
    sequential factorisations are slower multi-threaded (measured 15x on 2 cores)."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _solve_banded_lm(*args, **kwargs)


def _solve_banded_lm(fun, x0, *, local_order: np.ndarray, global_idx: np.ndarray, block: int,
                    robust_rows=slice(0, 0), f_scale: float = 1.0, max_iter: int = 30,
                    rtol: float = 1e-6, lam0: float = 1e-3, on_iteration=None) -> SolveResult:
    """Minimise ``sum rho(r_i(x))`` by Levenberg-Marquardt.

    Parameters
    ----------
    fun : callable x -> (r (M,), J (M, P) sparse)
    x0 : (P,) start
    local_order : (P_local,) indices of the local unknowns, frame by frame
        (so that the local block of J^T J has half-bandwidth <= kd)
    global_idx : (P_global,) indices of the global unknowns
    block : block size of the block-tridiagonal local part (unknowns of
        consecutive frames that residuals couple, e.g. two frames' worth)
    robust_rows : the residuals that get the soft-L1 loss
    on_iteration : optional callable ``(iteration, max_iter)`` after each iteration
    """
    x = np.array(x0, dtype=float)
    nl, ng = len(local_order), len(global_idx)
    r, J = fun(x)
    w, cost = _robust(r, robust_rows, f_scale)
    lam = lam0
    it = 0
    reason = "maximum iterations reached"
    success = False
    for it in range(1, max_iter + 1):
        Jw = sp.diags(w) @ J
        Jl = Jw[:, local_order].tocsc()
        Jg = Jw[:, global_idx].toarray() if ng else np.zeros((Jw.shape[0], 0))
        rw = w * r
        A = (Jl.T @ Jl).tocoo()
        Bm = Jl.T @ Jg                                   # (nl, ng)
        C = Jg.T @ Jg
        gl = Jl.T @ rw
        gg = Jg.T @ rw
        D0, E = _block_tridiagonal(A, nl, block)
        nb = D0.shape[0]
        diagA = np.einsum("bii->bi", D0).copy()
        diagC = np.diag(C).copy()
        pad = nb * block - nl
        improved = False
        for _ in range(12):
            D = D0.copy()
            idx = np.arange(block)
            D[:, idx, idx] += lam * (diagA + 1e-9 * diagA.mean()) + 1e-12
            try:
                Ld, M = _bt_cholesky(D, E)
            except NotPositiveDefinite:
                lam *= 10
                continue
            rhs = np.column_stack([gl, Bm]) if ng else gl[:, None]
            rhs = np.vstack([rhs, np.zeros((pad, rhs.shape[1]))])
            sol = _bt_solve(Ld, M, rhs)[:nl]
            Ainv_g, Ainv_B = sol[:, 0], sol[:, 1:]
            if ng:
                S = C + np.diag(lam * diagC + 1e-12) - Bm.T @ Ainv_B
                dg = np.linalg.solve(S, gg - Bm.T @ Ainv_g)
                dl = Ainv_g - Ainv_B @ dg
            else:
                dg, dl = np.zeros(0), Ainv_g
            step = np.zeros_like(x)
            step[local_order] = -dl
            step[global_idx] = -dg
            x_new = x + step
            r_new, J_new = fun(x_new)
            w_new, cost_new = _robust(r_new, robust_rows, f_scale)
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
