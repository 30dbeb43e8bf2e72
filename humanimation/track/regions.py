"""Body parts followed as regions: the torso and each limb bone's band.

A joint's own Lucas-Kanade window (21 working px) sits on a shoulder's edge
or on bare skin along a limb, where it slides: on the Pose2Sim clip the
right shoulder drifted 1.5 px a frame while its checks passed.  The part
the joint belongs to is larger and carries more texture: the torso between
the shoulders and hips, the band along a bone.  Here each part's motion
between two frames is the 2D similarity (rotation, uniform scale,
translation) that Shi-Tomasi corners inside it follow, tracked forward and
backward, fitted by RANSAC; its joints are moved with it:

* **torso**: the quadrilateral right shoulder, left shoulder, left hip,
  right hip, shrunk toward its centre (:attr:`RegionSettings.torso_shrink`)
  so that it holds skin and clothes, not the arms or the background beside
  them; it carries neck, chest, abdomen, shoulders and hips
  (:data:`TORSO_MEMBERS`);
* **limb bones** (upper arm, forearm, thigh, shank; :data:`humanimation.skeleton.LIMB_BONES`),
  parents first: a band ``limb_width`` x the bone's image length wide,
  from ``limb_start`` of the way along the bone to its end; it carries the
  bone's lower joint (elbow, wrist, knee, ankle), which is rigid with it.
  A band is only built from an upper joint seen in the previous frame.
  When the lower joint is lost (its place a prediction), the band carries
  it only if the band still looks as it did when the joint was last seen
  (NCC of the band's pixels, :func:`band_patch`, at least
  ``band_min_ncc``): a limb crossing in front of it changes that, and would
  otherwise drag the prediction along with the occluder.

Where there is a background model, corners on pixels that look like the
background (absolute difference below ``foreground_min_diff`` grey levels)
are left out: a part seen edge-on holds mostly still background, which
would otherwise report no motion and hold its joints back.

A joint whose own tracking passed its checks keeps its own position unless
the part's motion puts it more than ``snap_px`` away (then the part wins);
a lost joint that is still predicted takes the part's prediction instead
of being carried with its parent.  Whether a joint is seen is still
decided by its own checks (appearance, background, skeleton): the part
does not bring a joint back, so occlusion still shows.

A part is not used when it has fewer than ``min_features`` good corners
or RANSAC keeps fewer than ``min_inlier_frac`` of them.

Measured (session 7, ``python benchmarks/track.py``): docs/tracking.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..skeleton import JOINT_INDEX
from .flow import FlowSettings, lk_forward_backward

#: Torso corners, in polygon order (working-scale positions of these joints).
TORSO_CORNERS: tuple[int, ...] = tuple(JOINT_INDEX[n] for n in ("right_shoulder", "left_shoulder", "left_hip", "right_hip"))
#: Joints moved with the torso.
TORSO_MEMBERS: tuple[int, ...] = tuple(JOINT_INDEX[n] for n in (
    "neck", "chest", "abdomen", "right_shoulder", "left_shoulder", "right_hip", "left_hip"))


@dataclass(frozen=True)
class RegionSettings:
    """How parts are followed (working-scale pixels).

    enabled : follow parts at all (False: joints are tracked alone)
    limbs : follow the limb bones too (False: the torso only)
    torso_shrink : the torso quadrilateral scaled about its centre by this
    torso_snap_px : a tracked torso joint farther than this from where the
        torso's motion puts it is moved there
    torso_carry_min_seen : a torso joint lost for longer than the pass's
        ``predict_frames`` is still output (predicted) in a frame where the torso
        is followed and at least this many of its 7 members are seen (0: never);
        fewer seen, the torso's similarity is not anchored (a spinning dancer's
        torso is no similarity of the image)
    torso_carry_conf : the confidence of such a carried joint
    limb_width : a limb band's width as a fraction of the bone's image length
    limb_min_width_px : ... and at least this wide
    limb_start : the band starts this fraction of the way from the upper joint
        (the upper joint's surroundings belong to the parent part)
    limb_snap_px : as ``torso_snap_px``, for the bone's lower joint
    band_min_ncc : a band carries its lost lower joint only if its pixels
        match, at least this well, those of the last frame it was seen in
    foreground_min_diff : corners where the frame differs from the background
        model by less than this (grey levels) are not used; 0: use all
    max_features : corners per part at most
    quality : Shi-Tomasi quality level (fraction of the part's best corner)
    min_distance_px : spacing of corners
    fb_max_px : corners whose forward-backward error exceeds this are dropped
    ransac_px : RANSAC inlier threshold of the similarity fit
    min_features : fewer good corners than this: the part is not used
    min_inlier_frac : RANSAC keeps fewer than this fraction: not used
    coherence_px : a part is not used when its seen joints (the torso's
        members; a limb band's upper joint) are, by median, farther than this
        from where its motion puts them: they do not move with it
    """

    enabled: bool = True
    limbs: bool = True
    torso_shrink: float = 0.8
    torso_snap_px: float = 1.0
    torso_carry_min_seen: int = 4
    torso_carry_conf: float = 0.1
    limb_width: float = 0.35
    limb_min_width_px: float = 4.0
    limb_start: float = 0.15
    limb_snap_px: float = 8.0
    foreground_min_diff: int = 20
    band_min_ncc: float = 0.8
    max_features: int = 200
    quality: float = 0.005
    min_distance_px: float = 4.0
    fb_max_px: float = 0.5
    ransac_px: float = 1.0
    min_features: int = 6
    min_inlier_frac: float = 0.5
    coherence_px: float = 2.0


def torso_polygon(uv: np.ndarray, shrink: float) -> np.ndarray | None:
    """The torso quadrilateral, shape (4, 2) working px, from joints ``uv`` (16, 2); None if a corner is missing."""
    quad = uv[list(TORSO_CORNERS)]
    if not np.all(np.isfinite(quad)):
        return None
    centre = quad.mean(axis=0)
    return centre + shrink * (quad - centre)


def limb_band(upper: np.ndarray, lower: np.ndarray, s: RegionSettings) -> np.ndarray | None:
    """A bone's band, shape (4, 2) working px, between points ``upper`` and ``lower`` (2,), from
    ``limb_start`` of the way along to ``lower``; None if degenerate."""
    d = lower - upper
    length = float(np.hypot(*d))
    if not np.isfinite(length) or length < 2 * s.limb_min_width_px:
        return None
    half = 0.5 * max(s.limb_width * length, s.limb_min_width_px)
    normal = np.array([-d[1], d[0]]) / length * half
    start = upper + s.limb_start * d
    return np.array([start + normal, lower + normal, lower - normal, start - normal])


def part_corners(img_prev: np.ndarray, polygon: np.ndarray, s: RegionSettings,
                 background: np.ndarray | None = None) -> np.ndarray | None:
    """Shi-Tomasi corners inside a part, shape (M, 2) working px, or None when fewer than ``min_features``.

    ``img_prev`` is the grey (H, W) uint8 working image; ``polygon`` (K, 2), convex, working px;
    ``background`` (H, W) uint8, the static background model: corners that look like it are
    left out (``foreground_min_diff``); None: corners anywhere in the part.
    """
    h, w = img_prev.shape[:2]
    lo = np.clip(np.floor(polygon.min(axis=0)).astype(int) - 1, 0, [w - 1, h - 1])
    hi = np.clip(np.ceil(polygon.max(axis=0)).astype(int) + 2, 1, [w, h])
    if np.any(hi - lo < 3):
        return None
    mask = np.zeros((hi[1] - lo[1], hi[0] - lo[0]), np.uint8)
    cv2.fillConvexPoly(mask, np.round(polygon - lo).astype(np.int32), 255)
    roi = np.ascontiguousarray(img_prev[lo[1]:hi[1], lo[0]:hi[0]])
    if background is not None and s.foreground_min_diff > 0:
        still = np.abs(roi.astype(np.int16) - background[lo[1]:hi[1], lo[0]:hi[0]]) < s.foreground_min_diff
        mask[still] = 0
    corners = cv2.goodFeaturesToTrack(roi, s.max_features, s.quality, s.min_distance_px, mask=mask)
    if corners is None or len(corners) < s.min_features:
        return None
    return corners.reshape(-1, 2).astype(float) + lo


def fit_similarity(p0: np.ndarray, p1: np.ndarray, fb_px: np.ndarray, s: RegionSettings) -> np.ndarray | None:
    """The similarity a part's corners follow, from their tracks.

    Parameters
    ----------
    p0, p1 : arrays, shape (M, 2), working px: corners in the previous and next frame
    fb_px : array, shape (M,): forward-backward error of each (inf: not tracked)

    Returns
    -------
    A : array, shape (2, 3): ``uv_next = A[:, :2] @ uv_prev + A[:, 2]``, or
        None when fewer than ``min_features`` corners pass ``fb_max_px`` or RANSAC
        keeps fewer than ``min_inlier_frac`` of them
    """
    good = fb_px < s.fb_max_px
    if good.sum() < s.min_features:
        return None
    A, inliers = cv2.estimateAffinePartial2D(p0[good], p1[good], ransacReprojThreshold=s.ransac_px)
    if A is None or inliers is None or inliers.mean() < s.min_inlier_frac:
        return None
    return A


def parts_corners(img_prev: np.ndarray, polygons: list, s: RegionSettings,
                  background: np.ndarray | None = None) -> list:
    """:func:`part_corners` of each polygon (None for a None polygon): a list of (M, 2) or None."""
    return [None if poly is None else part_corners(img_prev, poly, s, background) for poly in polygons]


def fit_parts(corners: list, p1: np.ndarray, fb_px: np.ndarray, s: RegionSettings) -> list:
    """Each part's similarity (:func:`fit_similarity`) from its corners' tracks.

    ``corners`` : :func:`parts_corners`; ``p1`` (M, 2), ``fb_px`` (M,): where the corners
    that are not None, concatenated in order, went, and their forward-backward errors.
    """
    out, k = [], 0
    for c in corners:
        if c is None:
            out.append(None)
            continue
        sl = slice(k, k + len(c))
        out.append(fit_similarity(c, p1[sl], fb_px[sl], s))
        k += len(c)
    return out


def part_motions(img_prev: np.ndarray, img_next: np.ndarray, polygons: list, s: RegionSettings,
                 flow: FlowSettings, background: np.ndarray | None = None) -> list:
    """The motion of each part from one frame to the next.

    ``polygons`` : list of (K, 2) working-px arrays (or None: no part) in ``img_prev``.
    ``background`` : the static background model, (H, W) uint8 working scale, or None:
    corners that look like it are not used (``foreground_min_diff``).
    Returns one (2, 3) similarity or None per polygon (:func:`fit_similarity`).
    All parts' corners are tracked in one forward-backward call (one pair of pyramids;
    the tracker adds its joints to that call too).
    """
    corners = parts_corners(img_prev, polygons, s, background)
    found = [c for c in corners if c is not None]
    if not found:
        return [None] * len(polygons)
    p0 = np.concatenate(found)
    p1, fb, _ = lk_forward_backward(img_prev, img_next, p0, p0, flow)
    return fit_parts(corners, p1, fb, s)


#: Size (along, across) in pixels of a band's canonical patch (:func:`band_patch`).
BAND_PATCH_PX = (32, 12)


def band_patch(img: np.ndarray, band: np.ndarray) -> np.ndarray:
    """A band's pixels resampled to a canonical patch, shape (12, 32) float32 (along the bone x across).

    ``img`` grey (H, W) uint8, ``band`` (4, 2) working px as :func:`limb_band` gives it
    (first corner at the band's start, second at its end, fourth across from the first).
    """
    w, h = BAND_PATCH_PX
    M = cv2.getAffineTransform(np.float32(band[[0, 1, 3]]), np.float32([[0, 0], [w, 0], [0, h]]))
    return cv2.warpAffine(img, M, (w, h), flags=cv2.INTER_LINEAR).astype(np.float32)


def apply(A: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Points ``uv`` (..., 2) moved by the similarity ``A`` (2, 3)."""
    return uv @ A[:, :2].T + A[:, 2]
