"""What the ``sequence`` method reads off the 2D tracks before it lifts them:
gaps, the white noise, and glitches.

A **glitch** is a point that jumps away from its joint's track for a frame or
a few and comes back: a detector's left/right swap (the left wrist marked on
the right one), a point on the background or another person, a tracker's
one-frame miss.  Lifted as it is, a glitch is a joint that moved tens of
centimetres and back in a few hundredths of a second; the near/far choices
(run on low-passed tracks, which spread it over its neighbours) and the
fit's smooth motion both pay for it, and the whole body around it bends.
Measured (benchmarks/reconstruct.py --height-only --noise 2, with a glitch
starting at 0.3 % / 1 % of the points: ``--glitches``), mean root-relative
MPJPE 68.3 / 97.0 mm with the glitches lifted as they are, against 49.1
without any (docs/methods.md, session 10).

:func:`find_glitches` finds them without a model of the motion: a point is
a glitch when it lies farther than a threshold from the running median of
its own track over ``2 K + 1`` frames, ``K = GLITCH_S x fps`` (at least 1).
The median over that window passes through a jump of up to K frames, and
follows the motion, smooth or not, between them: a step (a cut, a body that
really moved) leaves no residual.  And the track must come back: the points
just before and just after a run of such frames lie within the threshold of
each other (a tracker's point that slid off would otherwise lose the right
points just before its wrong stretch).  The threshold is ``GLITCH_BODY_FRACTION``
of the body's size in the image (the median over the frames of the key
triangle's longest side: about a shoulder width, in pixels), and at least
``GLITCH_NOISE_FACTOR`` times the tracks' white noise.  The pipeline then
treats glitches as missing points (inferred by the fit, and flagged so in
the motion file).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from ..skeleton import JOINT_NAMES, KEY_JOINTS

#: Longest glitch found, seconds (the running median's half-window): about one
#: frame at 30 fps, two at 60, four at 120.
GLITCH_S = 1.0 / 30.0
#: A point is a glitch beyond this fraction of the body's image size (the key
#: triangle's longest side, about a shoulder width: ~18 cm on the body) from
#: its track's running median.  At 120 fps a wrist through the fastest turn of
#: the shared clips' motions lies 1-3 cm off that median.
GLITCH_BODY_FRACTION = 0.5
#: ... and beyond this many times the tracks' white noise (pixels).
GLITCH_NOISE_FACTOR = 8.0


def interpolate_gaps(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fill NaN gaps along axis 0 of ``a`` (N, J, D) linearly per joint; edges take the nearest value.

    Returns the filled array and the (N, J) mask of filled entries.  A joint
    that is never finite stays NaN.
    """
    out = np.array(a, dtype=float)
    N = out.shape[0]
    bad = ~np.isfinite(out).all(axis=-1)
    t = np.arange(N)
    for j in range(out.shape[1]):
        ok = ~bad[:, j]
        if ok.all() or not ok.any():
            continue
        for d in range(out.shape[2]):
            out[bad[:, j], j, d] = np.interp(t[bad[:, j]], t[ok], out[ok, j, d])
    return out, bad


def estimate_noise_px(uv: np.ndarray) -> float:
    """2D noise of tracks, pixels: the robust spread of each coordinate's second
    difference over time, ``1.4826 * median |d2 uv| / sqrt(6)`` (white noise of
    std s gives second differences of std sqrt(6) s; the motion itself adds
    little at video rates, so this slightly overestimates).  NaN-safe."""
    d2 = uv[2:] - 2 * uv[1:-1] + uv[:-2]
    d2 = np.abs(d2[np.isfinite(d2)])
    if d2.size == 0:
        return 1.0
    return float(1.4826 * np.median(d2) / np.sqrt(6.0))


@dataclass(frozen=True)
class Glitches:
    """Outcome of :func:`find_glitches`.

    mask : (N, 16) bool, True at the points found to be glitches (seen points only)
    threshold_px : the distance from the running median beyond which a point is one, pixels
        (NaN when not searched)
    window_frames : the running median's length, frames (2 K + 1)
    skipped : why nothing was searched or removed (None when the search ran)
    """

    mask: np.ndarray
    threshold_px: float
    window_frames: int
    skipped: str | None = None

    def summary(self) -> dict:
        """For the motion file's diagnostics (docs/formats.md)."""
        per_joint = self.mask.sum(axis=0)
        return {"points": int(self.mask.sum()),
                "per_joint": {JOINT_NAMES[j]: int(n) for j, n in enumerate(per_joint) if n},
                "threshold_px": None if not np.isfinite(self.threshold_px) else round(self.threshold_px, 2),
                "window_frames": self.window_frames, "skipped": self.skipped}


def body_size_px(uv: np.ndarray) -> float:
    """The body's size in the image, pixels: the median over frames of the key triangle's
    longest side (``uv`` (N, 16, 2) pixels, NaN for missing); NaN when no frame has it."""
    key = uv[:, list(KEY_JOINTS)]
    sides = np.stack([np.linalg.norm(key[:, a] - key[:, b], axis=-1) for a, b in ((0, 1), (0, 2), (1, 2))], axis=1)
    longest = sides.max(axis=1)
    longest = longest[np.isfinite(longest)]
    return float(np.median(longest)) if longest.size else float("nan")


def _out_and_back(candidates: np.ndarray, filled: np.ndarray, threshold: float) -> np.ndarray:
    """The runs of ``candidates`` (N, J) bool, consecutive frames of one joint, after which the
    track comes back: the points just before and just after the run (``filled`` (N, J, 2)
    pixels, gaps interpolated) lie within ``threshold`` pixels of each other.  A run at
    either end of the clip has one side only, and is kept.  (Where a tracker's point has
    slid off, the running median follows the wrong places for a while, and a right point
    just before a wrong stretch is a candidate: it is not out and back.  Measured on the
    Pose2Sim cam01 tracks with keyframes every 10 frames: of 6 candidates, the 3 right
    points go, the 3 glitches, 118-164 px off the reference, stay.)"""
    N = len(candidates)
    keep = np.zeros_like(candidates)
    for j in np.flatnonzero(candidates.any(axis=0)):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], candidates[:, j].astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):          # frames a .. b-1
            if a == 0 or b == N or np.linalg.norm(filled[a - 1, j] - filled[b, j]) <= threshold:
                keep[a:b, j] = True
    return keep


def find_glitches(uv: np.ndarray, fps: float, noise_px: float | None = None) -> Glitches:
    """Points of ``uv`` (N, 16, 2) pixels (NaN for missing) that jump off their track
    for at most ``GLITCH_S`` and come back (module docstring).

    fps : frames per second; noise_px : the tracks' white noise, pixels
    (:func:`estimate_noise_px` when None).  A search that would leave a
    key-triangle joint never seen removes nothing (``skipped`` says so).
    """
    uv = np.asarray(uv, dtype=float)
    N = uv.shape[0]
    half = max(1, int(round(GLITCH_S * fps)))
    window = 2 * half + 1
    none = np.zeros(uv.shape[:2], dtype=bool)
    if N < window:
        return Glitches(none, float("nan"), window, f"{N} frames: fewer than the {window}-frame window")
    body_px = body_size_px(uv)
    if not np.isfinite(body_px):
        return Glitches(none, float("nan"), window, "no frame shows the whole key triangle")
    if noise_px is None:
        noise_px = estimate_noise_px(uv)
    threshold = max(GLITCH_BODY_FRACTION * body_px, GLITCH_NOISE_FACTOR * noise_px)
    filled, _ = interpolate_gaps(uv)
    # mirror: the window at the first frame is frames 1..K reflected, so that a
    # first frame that is itself a glitch is not the median of its own copies
    med = median_filter(np.nan_to_num(filled), size=(window, 1, 1), mode="mirror")
    dist = np.linalg.norm(uv - med, axis=-1)
    mask = _out_and_back(np.nan_to_num(dist, nan=0.0) > threshold, filled, threshold)
    left = np.isfinite(uv).all(axis=-1) & ~mask
    lost = [JOINT_NAMES[j] for j in KEY_JOINTS if not left[:, j].any()]
    if lost:
        return Glitches(none, threshold, window, f"every point of {', '.join(lost)} would be a glitch")
    return Glitches(mask, threshold, window)
