"""Exact choice of one candidate per frame over a whole sequence.

Second-order dynamic programming (Viterbi over pairs of consecutive
choices): the cost of a path k_0..k_{N-1} through per-frame candidate
positions X[t, k] is::

    sum_t unary[t, k_t]
      + w_acc * sum_t |X[t, k_t] - 2 X[t-1, k_{t-1}] + X[t-2, k_{t-2}]|^2
      + w_vel * sum_t |X[t, k_t] - X[t-1, k_{t-1}]|^2

which, unlike "nearest the previous frame", lets a later frame overturn an
early choice, and tells a limb that passes smoothly through a tangent
(depth-reversal) point from one that bounces off it.
"""

from __future__ import annotations

import numpy as np


def viterbi2(X: np.ndarray, unary: np.ndarray, *, w_acc: float, w_vel: float = 0.0,
             forced: np.ndarray | None = None, X_vel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost choice per frame, for B independent problems at once.

    Parameters
    ----------
    X : array, shape (B, N, K, D) or (N, K, D)
        Candidate positions (any unit; costs use the same unit squared).
        A candidate with a NaN coordinate is unavailable unless every
        candidate of its frame is NaN (then the frame carries no
        information and its motion terms are dropped).
    unary : array, shape (B, N, K) or (N, K)
        Per-candidate cost; ``inf`` forbids a candidate.
    w_acc, w_vel : weights of squared acceleration and velocity (per frame);
        ``w_vel`` may also be an array of shape (B, N-1) or (N-1,): per transition.
    forced : int array, shape (B, N) or (N,), optional
        Candidate index to force per frame, -1 for free.
    X_vel : array, shape (B, N, K, Dv) or (N, K, Dv), optional
        What the velocity term measures (default: ``X``); NaN counts as 0.

    Returns
    -------
    choice : int array, shape (B, N) or (N,)
    cost : array, shape (B,) or (), each path's total cost
    """
    X = np.asarray(X, dtype=float)
    single = X.ndim == 3
    if single:
        X, unary = X[None], np.asarray(unary)[None]
        forced = None if forced is None else np.asarray(forced)[None]
        X_vel = None if X_vel is None else np.asarray(X_vel, dtype=float)[None]
    B, N, K, _ = X.shape
    U = np.array(unary, dtype=float)
    avail = np.all(np.isfinite(X), axis=-1)
    empty = ~avail.any(axis=2)                                          # (B, N)
    U[~avail & ~empty[..., None]] = np.inf
    U[empty] = 0.0
    if forced is not None:
        f = np.asarray(forced)
        b_idx, t_idx = np.nonzero(f >= 0)
        keep = U[b_idx, t_idx, f[b_idx, t_idx]]
        U[b_idx, t_idx] = np.inf
        U[b_idx, t_idx, f[b_idx, t_idx]] = np.where(np.isfinite(keep), keep, 0.0)
    Xz = np.where(np.isfinite(X), X, 0.0)
    if N == 1:
        k = np.argmin(U[:, 0], axis=1)
        cost = U[np.arange(B), 0, k]
        return (k[0:1], cost[0]) if single else (k[:, None], cost)

    # V[b, t, i, j]: velocity cost between X[t, i] and X[t+1, j].
    Xv = Xz if X_vel is None else np.where(np.isfinite(X_vel), X_vel, 0.0)
    diff1 = Xv[:, 1:, None, :, :] - Xv[:, :-1, :, None, :]
    live1 = ~(empty[:, 1:] | empty[:, :-1])
    wv = np.asarray(w_vel, dtype=float)
    wv = wv.reshape(1, 1) if wv.ndim == 0 else (wv[None] if single else wv)          # (B or 1, N-1 or 1)
    V = wv[..., None, None] * np.einsum("btijd,btijd->btij", diff1, diff1) * live1[..., None, None]
    # A[b, t, h, i, j]: acceleration cost for X[t, h], X[t+1, i], X[t+2, j].
    if N >= 3:
        # |x2 - 2 x1 + x0|^2 from per-frame norms and Gram matrices of consecutive
        # frames (no (K, K, K, D) temporary); positions centred first so the
        # expansion does not lose precision
        Xc = Xz - Xz.reshape(B, -1, Xz.shape[-1]).mean(axis=1)[:, None, None, :]
        sq = np.einsum("btkd,btkd->btk", Xc, Xc)
        g12 = np.einsum("btid,btjd->btij", Xc[:, 1:-1], Xc[:, 2:])
        g02 = np.einsum("bthd,btjd->bthj", Xc[:, :-2], Xc[:, 2:])
        g01 = np.einsum("bthd,btid->bthi", Xc[:, :-2], Xc[:, 1:-1])
        acc2 = (sq[:, :-2, :, None, None] + 4 * sq[:, 1:-1, None, :, None] + sq[:, 2:, None, None, :]
                - 4 * g12[:, :, None, :, :] + 2 * g02[:, :, :, None, :] - 4 * g01[:, :, :, :, None])
        live2 = ~(empty[:, 2:] | empty[:, 1:-1] | empty[:, :-2])
        A = w_acc * np.maximum(acc2, 0.0) * live2[..., None, None, None]
        # Fold the velocity and unary terms of frame t into A once, outside the loop.
        A += (V[:, 1:] + U[:, 2:, None, :])[:, :, None, :, :]
        A = np.ascontiguousarray(A.transpose(1, 0, 2, 3, 4))             # (N-2, B, h, i, j)
    D = U[:, 0, :, None] + U[:, 1, None, :] + V[:, 0]                   # (B, i, j)
    back = np.zeros((N, B, K, K), dtype=np.intp)
    for t in range(2, N):
        tot = D[:, :, :, None] + A[t - 2]
        bt = tot.argmin(axis=1)
        back[t] = bt
        D = tot.min(axis=1)
    flat = D.reshape(B, -1).argmin(axis=1)
    cost = D.reshape(B, -1)[np.arange(B), flat]
    choice = np.empty((B, N), dtype=np.intp)
    choice[:, -2], choice[:, -1] = np.divmod(flat, K)
    rows = np.arange(B)
    for t in range(N - 1, 1, -1):
        choice[:, t - 2] = back[t, rows, choice[:, t - 1], choice[:, t]]
    return (choice[0], cost[0]) if single else (choice, cost)
