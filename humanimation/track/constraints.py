"""The skeleton's 2D constraints on one tracking step.

Two checks, both in working-scale pixels, on joints tracked from the
previous frame to this one:

* limbs do not teleport: a joint's displacement may not exceed
  ``max(jump_frac * body_px, jump_factor * median displacement)``;
* bones change length smoothly: between two frames a tree bone may change
  length by at most ``max(bone_abs_px, bone_rel * length)``, and never grow
  beyond ``bone_growth`` times its length at the last keyframe.  When a
  bone breaks a rule, the endpoint with the weaker appearance score is
  blamed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..skeleton import JOINT_INDEX, NUM_JOINTS, PARENTS

#: Tree bones (parent, child), as index arrays.
_BONE_P = np.array([PARENTS[j] for j in range(NUM_JOINTS) if PARENTS[j] >= 0])
_BONE_C = np.array([j for j in range(NUM_JOINTS) if PARENTS[j] >= 0])


@dataclass(frozen=True)
class SkeletonLimits:
    jump_frac: float = 0.15
    jump_factor: float = 6.0
    bone_abs_px: float = 4.0
    bone_rel: float = 0.2
    bone_growth: float = 1.5


def bone_lengths(uv: np.ndarray) -> np.ndarray:
    """Lengths of the 15 tree bones: uv shape (16, 2) pixels -> shape (15,) pixels (NaN if an end is NaN)."""
    return np.linalg.norm(uv[_BONE_C] - uv[_BONE_P], axis=1)


_SHOULDERS = [JOINT_INDEX["right_shoulder"], JOINT_INDEX["left_shoulder"]]
_HIPS = [JOINT_INDEX["right_hip"], JOINT_INDEX["left_hip"]]


def torso_height_px(uv: np.ndarray) -> float:
    """Distance from the shoulders' midpoint to the hips' midpoint of uv (16, 2), pixels (NaN if one
    is missing): the image scale of an upright body, which turning about the vertical leaves alone."""
    return float(np.linalg.norm(uv[_SHOULDERS].mean(axis=0) - uv[_HIPS].mean(axis=0)))


def body_size_px(uv: np.ndarray) -> float:
    """Diagonal of the bounding box of the finite points of uv (16, 2), pixels."""
    ok = np.all(np.isfinite(uv), axis=1)
    if ok.sum() < 2:
        return 0.0
    return float(np.linalg.norm(np.ptp(uv[ok], axis=0)))


def check_step(uv_prev: np.ndarray, uv_new: np.ndarray, alive: np.ndarray, score: np.ndarray,
               key_lengths_px: np.ndarray, body_px: float, limits: SkeletonLimits) -> tuple[np.ndarray, np.ndarray]:
    """Joints to reject after one step.

    Parameters
    ----------
    uv_prev, uv_new : arrays, shape (16, 2), working pixels, previous and this frame
    alive : array, shape (16,), bool: joints tracked in both frames (the candidates)
    score : array, shape (16,): appearance score (higher is better; NaN counts as 0.5)
    key_lengths_px : array, shape (15,): tree bone lengths at the last keyframe
    body_px : body size at the keyframe (:func:`body_size_px`)

    Returns
    -------
    jump : array, shape (16,), bool: rejected as a teleport
    bone : array, shape (16,), bool: rejected by a bone-length rule
    """
    alive = alive.copy()
    d = np.linalg.norm(uv_new - uv_prev, axis=1)
    jump = np.zeros(NUM_JOINTS, bool)
    if alive.any():
        limit = max(limits.jump_frac * body_px, limits.jump_factor * float(np.median(d[alive])))
        jump = alive & (d > limit)
        alive &= ~jump
    s = np.where(np.isfinite(score), score, 0.5)
    bone = np.zeros(NUM_JOINTS, bool)
    l_prev = bone_lengths(uv_prev)
    l_new = bone_lengths(uv_new)
    for b, (p, c) in enumerate(zip(_BONE_P, _BONE_C)):
        if not (alive[p] and alive[c]):
            continue
        bad = abs(l_new[b] - l_prev[b]) > max(limits.bone_abs_px, limits.bone_rel * l_prev[b])
        if np.isfinite(key_lengths_px[b]) and key_lengths_px[b] > limits.bone_abs_px:
            bad |= l_new[b] > limits.bone_growth * key_lengths_px[b]
        if bad:
            blame = p if s[p] < s[c] else c
            bone[blame] = True
            alive[blame] = False
    return jump, bone
