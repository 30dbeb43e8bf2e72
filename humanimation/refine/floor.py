"""The floor under the feet: which ankles stand on it, and how the sequence fit may hold them.

A foot on the floor stands still in the image (:func:`planted_mask`) and lies on one plane
with every other planted foot of the sequence.  The fit (:mod:`.sequence`, residual 6) holds
the planted ankles near a plane it fits too, when the feet travel far enough for the
plane's tilt to be told (:func:`floor_points`).  Measured: docs/methods.md, session 11.
Frames and units: points in the camera frame, metres; images in pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..camera import Camera
from ..lift.planted import frames_of_steps, still_steps
from ..skeleton import JOINT_INDEX as J
from .runs import long_runs
from .tracks2d import torso_px

#: A planted ankle stands still at least this long (seconds): at the top of a jump an
#: ankle's image also stops, for a few hundredths of a second.
PLANTED_MIN_S = 0.1


def planted_mask(uv: np.ndarray, X: np.ndarray, camera: Camera, fps: float) -> np.ndarray:
    """(N, 16) bool: the ankles whose image stands still (it moves less than
    :data:`~humanimation.lift.planted.PLANTED_M_S` at the hips' median depth in X,
    (N, 16, 3) metres) from the frame before or to the frame after, for at least
    :data:`PLANTED_MIN_S` -- a foot on the floor.
    uv (N, 16, 2) pixels, NaN where unseen (never planted)."""
    N = len(uv)
    out = np.zeros(uv.shape[:2], dtype=bool)
    if N < 2:
        return out
    depth_m = float(np.nanmedian(X[:, [J["right_hip"], J["left_hip"]], 2]))
    for name in ("right_ankle", "left_ankle"):
        j = J[name]
        still = frames_of_steps(still_steps(uv[:, j], depth_m, camera.focal_px, fps))
        out[:, j] = long_runs(still, max(2, int(round(PLANTED_MIN_S * fps))))
    return out


#: At least this many floor points (frame, joint) for a floor term.
MIN_FLOOR_POINTS = 10
#: ... travelling at least this far (standard deviation of one foot's planted image
#: positions, in torso lengths; a torso is about a third of a metre): about 0.2 m, a step.
FLOOR_MIN_SPREAD_TORSO = 0.5


@dataclass
class FloorPoints:
    """The points held near the floor: frames, joints (K,) int; the plane's start: normal0
    (3,) unit, camera frame, pointing from the floor into the body; offset0 metres
    (the plane is n . X = offset)."""

    frames: np.ndarray
    joints: np.ndarray
    normal0: np.ndarray
    offset0: float
    along: np.ndarray | None = None        # (3,) unit: the line the points lie along, if they do


def floor_points(floor, X0, uv) -> tuple[FloorPoints | None, str]:
    """The floor term's points and start from a (N, 16) bool mask, the start X0 (N, 16, 3)
    metres and the tracks uv (N, 16, 2) pixels, and what was done.

    How far the planted feet travel is read in the image, foot by foot (the standard
    deviation of each ankle's planted image positions along its first and second principal
    directions, the larger of the two ankles, in torso lengths, :func:`.tracks2d.torso_px`):
    the start's depths are what is uncertain, and feet that stand still but are placed at
    varying depths would look as if they walked.  Spread over the floor (both directions at
    least FLOOR_MIN_SPREAD_TORSO): the normal starts as the least-squares plane's of the
    points as X0 has them; along a line only (a straight walk): as the body's median up
    (mid-ankle -> neck) with its component along the points' line removed; in one place: no
    floor term (feet that stay put do not tell the floor's tilt, and the body's up for it
    was measured to hurt: docs/methods.md, session 11).
    ``floor`` None gives (None, "off")."""
    if floor is None:
        return None, "off"
    ft, fj = np.nonzero(np.asarray(floor, dtype=bool))
    P = X0[ft, fj]
    ok = np.isfinite(P).all(axis=-1) & np.isfinite(uv[ft, fj]).all(axis=-1)
    ft, fj, P = ft[ok], fj[ok], P[ok]
    if len(ft) < MIN_FLOOR_POINTS:
        return None, f"{len(ft)} planted ankle points (fewer than {MIN_FLOOR_POINTS})"
    torso = torso_px(uv)
    spread = np.zeros(2)
    for j in np.unique(fj):
        q = uv[ft[fj == j], j]
        if len(q) >= 3:
            spread = np.maximum(spread, np.linalg.svd(q - q.mean(axis=0), compute_uv=False)[:2] / np.sqrt(len(q)))
    spread = spread / torso if np.isfinite(torso) and torso > 0 else np.zeros(2)
    if spread[0] < FLOOR_MIN_SPREAD_TORSO:
        return None, f"the planted feet stay in one place (spread {spread[0]:.2f} torso lengths)"
    c = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - c, full_matrices=False)
    up = np.nanmedian(X0[:, J["neck"]] - 0.5 * (X0[:, J["right_ankle"]] + X0[:, J["left_ankle"]]), axis=0)
    if spread[1] >= FLOOR_MIN_SPREAD_TORSO:
        n0, how = vt[2], "plane"
    else:
        n0, how = up - (up @ vt[0]) * vt[0], "line"
    n0 = n0 / np.linalg.norm(n0)
    if n0 @ up < 0:
        n0 = -n0
    return FloorPoints(ft, fj, n0, float(np.median(P @ n0)), vt[0] if how == "line" else None), how
