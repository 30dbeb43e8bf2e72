"""Errors of a 3D joint sequence against ground truth (benchmarks and tests).

All take ``pred`` and ``true`` of shape (N, 16, 3), metres, same frame, and
return millimetres averaged over every joint of every frame where both are
finite.
"""

from __future__ import annotations

import numpy as np

from .skeleton import JOINT_INDEX, PARENTS

_HIPS = [JOINT_INDEX["right_hip"], JOINT_INDEX["left_hip"]]


def mpjpe_mm(pred, true) -> float:
    """Mean per-joint position error, mm."""
    e = np.linalg.norm(np.asarray(pred) - np.asarray(true), axis=-1)
    return float(np.nanmean(e) * 1000)


def root_relative_mpjpe_mm(pred, true, mask=None) -> float:
    """MPJPE after aligning the mid-hip points (each frame), mm; with ``mask`` (N, 16) bool,
    over those joint-frames only (NaN if none)."""
    pred, true = np.asarray(pred, float), np.asarray(true, float)
    p = pred - pred[:, _HIPS].mean(axis=1, keepdims=True)
    t = true - true[:, _HIPS].mean(axis=1, keepdims=True)
    if mask is not None:
        if not np.any(mask):
            return float("nan")
        p = np.where(np.asarray(mask, bool)[..., None], p, np.nan)
    return mpjpe_mm(p, t)


def procrustes_mpjpe_mm(pred, true) -> float:
    """PA-MPJPE: MPJPE after the best similarity transform per frame (Umeyama 1991), mm."""
    pred, true = np.asarray(pred, float), np.asarray(true, float)
    errs = []
    for P, T in zip(pred, true):
        ok = np.isfinite(P).all(axis=1) & np.isfinite(T).all(axis=1)
        if ok.sum() < 3:
            continue
        P, T = P[ok], T[ok]
        mp, mt = P.mean(0), T.mean(0)
        P0, T0 = P - mp, T - mt
        U, S, Vt = np.linalg.svd(T0.T @ P0)
        D = np.eye(3)
        D[2, 2] = np.sign(np.linalg.det(U @ Vt))
        R = U @ D @ Vt
        s = np.trace(np.diag(S) @ D) / np.sum(P0 ** 2)
        errs.append(np.linalg.norm(s * P0 @ R.T + mt - T, axis=1))
    return float(np.mean(np.concatenate(errs)) * 1000) if errs else float("nan")


def wrong_side_fraction(pred, true, min_dz_m: float = 0.02) -> float:
    """Fraction of (frame, non-root joint) whose depth order relative to its
    parent differs from the truth's (near/far chosen wrong), counted where the
    true depth difference exceeds ``min_dz_m`` (2 cm: a bone within about a
    degree of the image plane has no meaningful side)."""
    pred, true = np.asarray(pred, float), np.asarray(true, float)
    wrong = total = 0
    for j, p in enumerate(PARENTS):
        if p < 0:
            continue
        dz_t = true[:, j, 2] - true[:, p, 2]
        dz_p = pred[:, j, 2] - pred[:, p, 2]
        ok = np.isfinite(dz_t) & np.isfinite(dz_p) & (np.abs(dz_t) > min_dz_m)
        wrong += int((np.sign(dz_t[ok]) != np.sign(dz_p[ok])).sum())
        total += int(ok.sum())
    return wrong / total if total else float("nan")
