"""Planted feet in the legs' choices (step 4 of :mod:`.global_choice`).

An ankle whose image stands still (it moves less than ``PLANTED_M_S``, converted to
pixels at the body's depth) is most likely on the ground.  Two costs follow for the
legs' near/far candidates on those frames:

1. *Still in 3D too* (:func:`ankle_velocity_terms`): a candidate whose ankle moves in
   depth pays (speed / ``ANKLE_SPEED_M_S``)^2 per frame, a velocity term of the dynamic
   programming on the ankle's camera-frame path.
2. *On the floor* (:func:`floor_costs`): a candidate whose ankle is higher than the
   floor the first choices stand on, by more than ``FLOOR_FREE_M``, pays
   ``FLOOR_W`` x (excess / ``FLOOR_SCALE_M``)^2 per frame; the legs are then chosen again.

Frames and units: points in the camera frame (OpenCV: y down), metres; images in pixels;
heights along the world's down, ``down_cam`` (unit, camera frame: (0, cos e, sin e) for a
camera looking down by e), positive below the camera.
"""

from __future__ import annotations

import numpy as np

from ..camera import Camera
from ..skeleton import JOINT_INDEX as J
from ..skeleton import PARENTS

#: The joint limits and the posture prior cannot tell a crouch (thighs toward the
#: camera, knees bent 85 degrees) from straight legs leaning away; the feet
#: can: in the crouch they stay put.  Measured (benchmarks/reconstruct.py, mean
#: root-relative mm; without / with): exact 2D, exact lengths 31.6 / 27.8 (per
#: case 17.4 24.6 61.9 79.8 25.4 20.9 14.8 7.6 -> 9.8 21.8 62.8 82.9 10.3 14.1 12.7
#: 7.6); 2 px 47.9 / 46.6; height only 2 px 62.6 / 60.3; no camera 64.1 / 61.6;
#: 20 % missing 66.1 / 66.9; 5 px 66.6 / 67.2; 20 deg down, height only 94.7 /
#: 89.2.  Ungated (every frame), speed scale 1 m/s: the hops 25.4 -> 13.5 but the
#: walk 17.4 -> 21.1; gate 0.3 / 0.5 m/s, scale 0.15-0.3: 46.6-47.4 at 2 px.
ANKLE_SPEED_M_S = 0.3
PLANTED_M_S = 0.2

#: The floor.  A planted foot stands on the floor, and the floor is one plane: a leg
#: candidate that holds a still ankle high in the air is unlikely.  The floor's height is
#: read from the first choices (the ``FLOOR_PERCENTILE``-th percentile of their planted
#: ankles' heights, a low point: most planted ankles of those choices are right); an
#: ankle may rise FLOOR_FREE_M above it for free (on the mocap, planted ankles are within
#: 2.5 cm of the floor, the dance's up to 24 cm on its toes: docs/methods.md, "The floor").
#: Found on the shared dance (exact 2D, yaw 0, frames 660-885): the dancer stands on the
#: right leg, the left foot resting behind on its toes, 10 cm up; the choices took the
#: mirrored left thigh, raised forward with the shank back, its ankle 35 cm up (knee off
#: by 450 mm for 2 s).  Measured (benchmarks/battery.py, mean root-relative mm of the 8
#: cases, without / with): level 50.8 / 49.4; exact 2D (--known-noise) 24.9 / 22.9 (dance
#: yaw 0 70.6 / 54.5); lengths given 40.5 / 38.4; 20 % missing 52.2 / 50.4; noise seed 1
#: 50.5 / 50.3; no camera 52.3 / 50.7; --occlude 1 60.8 / 59.3; 5 px 63.2 / 62.1; 10 / 20 /
#: 30 deg down 58.5 / 58.5 / 66.9 -> 56.9 / 53.1 / 60.0; 30 fps 70.2 / 68.8; the held-out
#: ASF/AMC clips level 71.0 / 70.4, 10 / 20 deg down 73.0 / 82.4 -> 69.2 / 78.7.  Read
#: relative to the hips' midpoint instead (a crouch lowers it), free 0.05 m, weight 1 / 3:
#: level 50.3 / 50.4, 20 deg down 58.5 / 52.8; here, weight 30: level 49.4, 20 down 53.3;
#: percentile 50 / 75 / 90 (weight 10): level 50.8 / 49.5 / 49.4 (docs/methods.md, session 19).
FLOOR_W = 10.0
FLOOR_FREE_M = 0.1
FLOOR_SCALE_M = 0.05
FLOOR_PERCENTILE = 90.0
#: At least this many planted ankle-frames to read a floor from.
FLOOR_MIN_POINTS = 10


def still_steps(uv_joint: np.ndarray, depth_m: float, focal_px: float, fps: float) -> np.ndarray:
    """(N - 1,) bool: the steps t -> t + 1 over which a point's image uv_joint (N, 2) pixels
    moves less than PLANTED_M_S at depth_m metres (False where it is unseen)."""
    speed_m_s = np.linalg.norm(np.diff(uv_joint, axis=0), axis=-1) * depth_m / focal_px * fps
    return np.nan_to_num(speed_m_s, nan=np.inf) < PLANTED_M_S


def frames_of_steps(steps: np.ndarray) -> np.ndarray:
    """(..., N) bool: the frames from or to which a step of ``steps`` (..., N - 1) bool is taken."""
    out = np.zeros(steps.shape[:-1] + (steps.shape[-1] + 1,), dtype=bool)
    out[..., 1:] |= steps
    out[..., :-1] |= steps
    return out


def leg_still_steps(level, uv, X, camera: Camera, fps: float) -> np.ndarray:
    """(B, N - 1) bool: per leg group of ``level`` (each (knee, ankle)), the steps over which
    the ankle's image stands still (:func:`still_steps`) at its hip's median depth in X
    (N, 16, 3) metres; all False for a leg whose hip is never placed.  uv (N, 16, 2) pixels."""
    out = np.zeros((len(level), max(len(uv) - 1, 0)), dtype=bool)
    for b, (knee, ankle) in enumerate(level):
        hip_z = X[:, PARENTS[knee], 2]
        if np.isfinite(hip_z).any():
            out[b] = still_steps(uv[:, ankle], float(np.nanmedian(hip_z)), camera.focal_px, fps)
    return out


def ankle_velocity_terms(per_group, still: np.ndarray, fps: float, K: int):
    """The velocity term of the legs' dynamic programming (``ANKLE_SPEED_M_S``).

    per_group : the leg groups' (cand, unary, combos); still : (B, N - 1) their ankles'
    still steps (:func:`leg_still_steps`); K : candidates per group.
    Returns (B, N, K, 3) the ankles' camera-frame positions per candidate, and
    (B, N - 1) the velocity weight per transition: 1 / (ANKLE_SPEED_M_S dt)^2 on the
    still steps, else 0.
    """
    N = still.shape[1] + 1
    Xv = np.zeros((len(per_group), N, K, 3))
    for b, (cand, _, _) in enumerate(per_group):
        Xv[b, :, :cand.shape[1]] = cand[:, :, 1]
    return Xv, np.where(still, 1.0 / (ANKLE_SPEED_M_S / fps) ** 2, 0.0)


def floor_costs(per_group, choice, still: np.ndarray, down_cam: np.ndarray, K: int) -> np.ndarray | None:
    """(B, N, K) the floor cost of the legs' candidates (module docstring, 2.), or None
    where no floor can be read (fewer than FLOOR_MIN_POINTS planted ankle-frames).

    per_group, still, K : as :func:`ankle_velocity_terms`; choice : (B, N) the first
    choices (candidate index per leg and frame); down_cam : (3,) unit, the world's down in
    the camera frame.
    """
    N = still.shape[1] + 1
    planted = frames_of_steps(still)
    heights = [cand[:, :, 1] @ down_cam for cand, _, _ in per_group]       # (N, C) metres below the camera
    chosen = np.concatenate([h[np.arange(N), choice[b]][planted[b]] for b, h in enumerate(heights)])
    chosen = chosen[np.isfinite(chosen)]
    if chosen.size < FLOOR_MIN_POINTS:
        return None
    floor_m = float(np.percentile(chosen, FLOOR_PERCENTILE))
    out = np.zeros((len(per_group), N, K))
    for b, h in enumerate(heights):
        excess = np.maximum(0.0, floor_m - h - FLOOR_FREE_M)
        out[b, :, :h.shape[1]] = np.where(planted[b][:, None],
                                          np.nan_to_num(FLOOR_W * np.square(excess / FLOOR_SCALE_M)), 0.0)
    return out
