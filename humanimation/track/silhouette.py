"""A lost limb end found again on the person's silhouette.

With a still camera the person is what differs from the background model
(:mod:`.background`): a foreground mask.  A wrist or ankle whose window lost
it (bare skin, a fast swing) still sits at the end of a band of foreground
that starts at its parent: the forearm, the shank.  So, when the parent is
seen, the bone is swung about the parent from its last image direction; of
the directions along which the mask covers the whole bone (its last image
length), the span nearest the last direction is the limb, and its middle
gives the joint's place -- unless that bone lies over the torso, where the
mask is full in every direction and says nothing.

Measured on the Pose2Sim clips (docs/tracking.md, session 20; mean of 8 frame-0
annotations, 3D root-relative mm after ``reconstruct``): cam01 185.5 -> 179.9,
cam02 209.6 -> 168.9, limb points missing 28.9 -> 24.9 % and 18.5 -> 9.6 %; the
2D median and 90th percentile of the points given rise a little (cam02 15.9 / 70
-> 16.7 / 69 px), and found points lie 15-40 px from the reference.

Everything here is in working-scale pixels; images are grey (H, W) uint8.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SilhouetteSettings:
    """How a lost limb end is looked for on the silhouette.

    enabled : look at all (needs a background model)
    min_diff : grey levels a pixel must differ from the background model by (after a
        5 px blur of both) to count as the person
    max_turn_deg : the bone is swung at most this far from its last image direction
    step_deg : in steps of this many degrees
    samples : points sampled along the bone
    max_gap : at most this many consecutive samples may miss the mask (holes where
        clothes match the background)
    min_length_frac, max_length_frac : the bone's last image length is held within
        these fractions of its keyframe length
    confidence : the confidence a joint found this way gets
    max_fg_frac : a mask covering more of the image than this is not a person's silhouette
        (a moving camera, whose background model is a blur; a light switched on): no search
    when_occluded : look also in a frame where the joint was lost because its window stopped
        looking like it (the template search is not run then: an occluder is in the way)
    """

    enabled: bool = True
    min_diff: int = 30
    max_turn_deg: float = 45.0
    step_deg: float = 3.0
    samples: int = 16
    max_gap: int = 2
    min_length_frac: float = 0.6
    max_length_frac: float = 1.1
    confidence: float = 0.5
    max_fg_frac: float = 0.35
    when_occluded: bool = True


def blurred(img: np.ndarray) -> np.ndarray:
    """The 5 px Gaussian blur the mask compares, (H, W) uint8."""
    return cv2.GaussianBlur(img, (5, 5), 0)


def foreground_mask(img: np.ndarray, background_blurred: np.ndarray, s: SilhouetteSettings) -> np.ndarray:
    """(H, W) bool: pixels of grey image ``img`` that differ from the blurred background model by
    at least ``min_diff`` grey levels, specks opened away, then grown by 2 px."""
    diff = cv2.absdiff(blurred(img), background_blurred)
    fg = (diff >= s.min_diff).astype(np.uint8)
    fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    return cv2.dilate(fg, np.ones((5, 5), np.uint8)) > 0


def _inside(polygon: np.ndarray | None, point: np.ndarray) -> bool:
    if polygon is None:
        return False
    return cv2.pointPolygonTest(polygon.astype(np.float32).reshape(-1, 1, 2), (float(point[0]), float(point[1])),
                                False) >= 0


def find_limb_end(fg: np.ndarray, parent_uv: np.ndarray, last_vec: np.ndarray, s: SilhouetteSettings,
                  torso: np.ndarray | None = None) -> np.ndarray | None:
    """Where a lost limb end lies on the silhouette, (2,) working px, or None.

    fg : (H, W) bool foreground mask; parent_uv : (2,) the seen parent; last_vec : (2,)
    the bone's last image vector (parent -> joint; its length is the bone's length here);
    torso : (4, 2) the torso polygon, or None.  The directions within ``max_turn_deg``
    of ``last_vec`` along which the bone is covered -- its end on the mask, and no more
    than ``max_gap`` consecutive samples off it -- are found; of the span of covered
    directions nearest ``last_vec``, the middle (the limb's axis, not its edge) is the
    bone's.  None when no direction is covered, or when the bone found has its middle or
    its end over the torso.
    """
    length = float(np.hypot(*last_vec))
    if not (np.all(np.isfinite(parent_uv)) and np.isfinite(length) and length > 2.0):
        return None
    if fg.mean() > s.max_fg_frac:
        return None                                   # not a silhouette
    h, w = fg.shape
    a0 = float(np.arctan2(last_vec[1], last_vec[0]))
    steps = int(s.max_turn_deg // s.step_deg)
    ang = a0 + np.radians(s.step_deg) * np.arange(-steps, steps + 1)        # (A,) in order
    u = np.stack([np.cos(ang), np.sin(ang)], axis=-1)                       # (A, 2)
    t = np.linspace(1.0 / s.samples, 1.0, s.samples) * length
    pts = parent_uv[None, None] + t[None, :, None] * u[:, None]             # (A, S, 2)
    ij = np.round(pts).astype(int)
    inside = (ij[..., 0] >= 0) & (ij[..., 0] < w) & (ij[..., 1] >= 0) & (ij[..., 1] < h)
    on = np.zeros(inside.shape, bool)
    on[inside] = fg[ij[..., 1][inside], ij[..., 0][inside]]
    # covered: the end on the person, and no run of more than max_gap samples off it
    run = np.zeros(len(ang), int)
    longest = np.zeros(len(ang), int)
    for k in range(s.samples):
        run = np.where(on[:, k], 0, run + 1)
        longest = np.maximum(longest, run)
    covered = on[:, -1] & (longest <= s.max_gap)
    if not covered.any():
        return None
    # the covered direction nearest the last one, then the middle of the covered span it is
    # in: the limb's axis, not its edge
    k = int(np.flatnonzero(covered)[np.argmin(np.abs(np.flatnonzero(covered) - steps))])
    lo, hi = k, k
    while lo > 0 and covered[lo - 1]:
        lo -= 1
    while hi < len(ang) - 1 and covered[hi + 1]:
        hi += 1
    a = 0.5 * (ang[lo] + ang[hi])
    d = np.array([np.cos(a), np.sin(a)])
    end = parent_uv + length * d
    if _inside(torso, end) or _inside(torso, parent_uv + 0.5 * length * d):
        return None
    return end
