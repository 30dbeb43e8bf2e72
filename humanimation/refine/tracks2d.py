"""What the ``sequence`` method reads off the 2D tracks before it lifts them:
gaps, the white noise, glitches and left/right swaps.

A **glitch** is a point that jumps away from its joint's track for a frame or
a few and comes back: a detector's left/right swap (the left wrist marked on
the right one), a point on the background or another person, a tracker's
one-frame miss.  Lifted as it is, a glitch is a joint that moved tens of
centimetres and back in a few hundredths of a second; the near/far choices
(run on low-passed tracks, which spread it over its neighbours) and the
fit's smooth motion both pay for it, and the whole body around it bends.
Measured (benchmarks/reconstruct.py --height-only --noise 2, with a glitch
starting at 0.3 % / 1 % of the points: ``--glitches``), mean root-relative
MPJPE 55.8 / 81.0 mm with the glitches lifted as they are, 49.2 / 51.4 with
them found, against 49.3 without any (docs/methods.md, session 10).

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

A **left/right swap** that lasts longer -- a detector that keeps the two
legs' labels exchanged for a stretch of frames, as it does when it sees the
person from the side -- is no glitch: the running median follows it.  But
where it starts and ends, both joints of a mirror pair jump, each to where
the other was.  :func:`find_swaps` chooses each pair's labelling per frame
(as given, or exchanged) by second-order dynamic programming on the pair's
two tracks: exchanging removes those jumps' accelerations and pays a toggle
cost, and the labelling may change only where both points jump, each to
where the other was (or where the two are close); legs that really cross
pass each other with their speed, which exchanging would reverse.  Where
two points meet (two wrists 10 px apart), their motion cannot tell which is
which when they part, and the pair follows the pair above it (the elbows,
the knees).  The limbs' pairs are
searched, not the shoulders and hips (taken as given: in side views they
are close, and a mirror labelling moves as smoothly as the given one).
Measured (``--swaps 0.003``: per limb, a 5-60 frame swap of its two lower
joints starts at 0.3 % of the frames): height only, 2 px 103.7 -> 49.1 mm;
exact 2D and lengths 96.3 -> 23.4 (the same as without swaps).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from ..lift.viterbi import viterbi2
from ..skeleton import JOINT_INDEX, JOINT_NAMES, KEY_JOINTS, MIRROR_PAIRS, MIRROR_PARTS, PARENTS, ROOT_FIRST
from .runs import long_runs, true_runs

#: Longest glitch found, seconds (the running median's half-window): about one
#: frame at 30 fps, two at 60, four at 120.
GLITCH_S = 1.0 / 30.0
#: A point is a glitch beyond this fraction of the body's image size (the key
#: triangle's longest side, about a shoulder width: ~18 cm on the body) from
#: its track's running median.  Measured on the 7 shared mocap clips (3D, no
#: noise; the hops' rest-pose first frame left out), the largest distance of a
#: joint from its running median: 1.1-8.0 cm at 120 fps (9 frames; 99.9th
#: percentile 0.4-3.5 cm), 0.7-7.8 at 60 (5), 0.8-25.7 at 30 (3 frames: the
#: dance's knee, the one real point found at that rate; 99.9th percentile 0.5-6.0).
GLITCH_BODY_FRACTION = 0.5
#: ... and beyond this many times the tracks' white noise (pixels).
GLITCH_NOISE_FACTOR = 8.0


def short_gaps(missing: np.ndarray, max_frames: int) -> np.ndarray:
    """(N, J) bool: the entries of ``missing`` (N, J) bool that lie in a gap of at most
    ``max_frames`` frames with a seen frame on both sides (what interpolation fills well)."""
    out = np.zeros_like(missing, dtype=bool)
    for j in range(missing.shape[1]):
        for a, b in true_runs(missing[:, j]):
            if 0 < a and b < len(missing) and b - a <= max_frames:
                out[a:b, j] = True
    return out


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


#: A point missing for longer than this (seconds) is filled relative to its parent
#: (:func:`interpolate_gaps_with_parents`); shorter gaps linearly in the image, which
#: averages the point's own neighbours instead of adding its parent's noise.  Measured
#: (benchmarks/reconstruct.py --height-only --noise 2, mean root-relative mm of the 8
#: cases): 20 % of the points missing at random 52.9 with 0.1 s, 55.3 with every gap
#: filled relative to the parent (docs/methods.md, session 16).
RELATIVE_GAP_S = 0.1


def interpolate_gaps_with_parents(uv: np.ndarray, min_gap: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Fill missing points of tracks ``uv`` (N, 16, 2) pixels, long gaps relative to the parent.

    Every gap is first filled linearly (:func:`interpolate_gaps`).  Then, parents first,
    each joint's gaps of ``min_gap`` frames or more take the parent's (filled) point plus
    the joint's own image offset from its parent, interpolated linearly over the gap (held
    at the seen end where the gap runs to the first or last frame): a hand unseen for a
    second moves on with its arm instead of waiting where it was last seen.  The root, and
    a joint never seen together with its parent, keep the linear fill.

    Returns the filled tracks and the (N, 16) mask of filled entries.
    """
    uv = np.asarray(uv, dtype=float)
    out, bad = interpolate_gaps(uv)
    for j in ROOT_FIRST[1:]:
        p = PARENTS[j]
        long_gap = long_runs(bad[:, j], min_gap)
        parent_placed = np.isfinite(out[:, p]).all(axis=-1)
        both = ~bad[:, j] & parent_placed
        if not long_gap.any() or not both.any():
            continue
        offset = np.where(both[:, None], uv[:, j] - out[:, p], np.nan)
        offset, _ = interpolate_gaps(offset[:, None, :])
        fill = long_gap & parent_placed
        out[fill, j] = out[fill, p] + offset[fill, 0]
    return out, bad


#: The least 2D error a point of real tracks has, per coordinate, in torso lengths
#: (:func:`torso_px`).  The second difference (:func:`estimate_noise_px`) sees only
#: the white part of a track's error: a tracker's drift, a detector's pose-dependent
#: offset, where an annotator puts a joint's centre all vary slowly and pass through
#: it.  Measured on the Pose2Sim clips (benchmarks/track.py): the OpenPose 2D reference
#: against the projected triangulation lies 8.0 / 5.6 px (median distance) from it on
#: cam01 / cam02, 2.6 / 2.1 % of their 260 / 224 px torsos per coordinate, while the
#: second difference reads 2.9 / 1.6 px; our tracks with keyframes every 10 frames read
#: 0.41 / 0.36 px, 5.4 / 4.8 px from that reference.  (The benchmark's synthetic 2 px
#: noise on 72 px torsos lies above the floor, 1.4 px.)
NOISE_FLOOR_TORSO = 0.02


def noise_floor_px(uv: np.ndarray) -> float:
    """``NOISE_FLOOR_TORSO`` x :func:`torso_px` of tracks ``uv`` (N, 16, 2) pixels; 0 when no
    frame shows the torso."""
    torso = torso_px(uv)
    return float(NOISE_FLOOR_TORSO * torso) if np.isfinite(torso) else 0.0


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


def key_triangle_size_px(uv: np.ndarray) -> float:
    """The body's size in the image, pixels: the median over frames of the key triangle's
    longest side (``uv`` (N, 16, 2) pixels, NaN for missing); NaN when no frame has it.
    Unlike the tracker's per-frame :func:`humanimation.track.constraints.body_size_px` (the
    bounding box of one frame's points, which grows and shrinks with the limbs' pose), it
    does not change with what the arms and legs do."""
    key = uv[:, list(KEY_JOINTS)]
    sides = np.stack([np.linalg.norm(key[:, a] - key[:, b], axis=-1) for a, b in ((0, 1), (0, 2), (1, 2))], axis=1)
    longest = sides.max(axis=1)
    longest = longest[np.isfinite(longest)]
    return float(np.median(longest)) if longest.size else float("nan")


def torso_px(uv: np.ndarray) -> float:
    """The torso's image length, pixels: the median over frames of the distance neck ->
    mid-hip in ``uv`` (N, 16, 2) pixels, NaN for missing; NaN when no frame has it.  Unlike
    :func:`key_triangle_size_px` it hardly changes as the body turns about its long axis."""
    J = JOINT_INDEX
    d = np.linalg.norm(uv[:, J["neck"]] - 0.5 * (uv[:, J["right_hip"]] + uv[:, J["left_hip"]]), axis=-1)
    d = d[np.isfinite(d)]
    return float(np.median(d)) if d.size else float("nan")


def glitch_window(fps: float) -> int:
    """The running median's length, frames: 2 K + 1 with K = ``GLITCH_S`` x ``fps`` (at least 1)."""
    return 2 * max(1, int(round(GLITCH_S * fps))) + 1


def jump_threshold_px(uv: np.ndarray, noise_px: float | None = None) -> float:
    """How far, pixels, a point must jump to be a glitch or a swap: ``GLITCH_BODY_FRACTION`` x
    :func:`key_triangle_size_px`, at least ``GLITCH_NOISE_FACTOR`` x the white noise ``noise_px``
    (:func:`estimate_noise_px` when None).  NaN when no frame shows the whole key triangle."""
    if noise_px is None:
        noise_px = estimate_noise_px(uv)
    return max(GLITCH_BODY_FRACTION * key_triangle_size_px(uv), GLITCH_NOISE_FACTOR * noise_px)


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
        for a, b in true_runs(candidates[:, j]):          # frames a .. b-1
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
    window = glitch_window(fps)
    none = np.zeros(uv.shape[:2], dtype=bool)
    if N < window:
        return Glitches(none, float("nan"), window, f"{N} frames: fewer than the {window}-frame window")
    threshold = jump_threshold_px(uv, noise_px)
    if not np.isfinite(threshold):
        return Glitches(none, float("nan"), window, "no frame shows the whole key triangle")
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


@dataclass(frozen=True)
class Swaps:
    """Outcome of :func:`find_swaps`.

    swapped : (N, 6) bool, True where mirror pair p (:data:`~humanimation.skeleton.MIRROR_PAIRS`:
        shoulders, elbows, wrists, hips, knees, ankles) has its labels exchanged
    threshold_px : the jump that counts, pixels (NaN when not searched)
    """

    swapped: np.ndarray
    threshold_px: float

    def joint_mask(self) -> np.ndarray:
        """(N, 16) bool: the points whose label was exchanged."""
        out = np.zeros((self.swapped.shape[0], len(JOINT_NAMES)), dtype=bool)
        for p, (r, l) in enumerate(MIRROR_PAIRS):
            out[:, r] |= self.swapped[:, p]
            out[:, l] |= self.swapped[:, p]
        return out

    def apply(self, a: np.ndarray) -> np.ndarray:
        """A copy of ``a`` (N, 16, ...) with each swapped pair's entries exchanged back."""
        out = np.array(a, copy=True)
        for p, (r, l) in enumerate(MIRROR_PAIRS):
            t = self.swapped[:, p]
            out[t, r], out[t, l] = a[t, l], a[t, r]
        return out

    def summary(self) -> dict:
        """For the motion file's diagnostics (docs/formats.md)."""
        return {"frames_per_pair": {n: int(c) for n, c in zip(MIRROR_PARTS, self.swapped.sum(axis=0)) if c},
                "threshold_px": None if not np.isfinite(self.threshold_px) else round(self.threshold_px, 2)}


#: Exchanging a pair's labels (or exchanging them back) costs this, in the units of the
#: accelerations (a quarter of the jump threshold, squared): a swap's start or end, where both
#: points jump the threshold or more, saves at least 64 (a point that steps by d costs
#: 2 (d / unit)^2 in accelerations, 32 at the threshold); noise and motion, a few.
SWAP_TOGGLE_COST = 16.0
#: A frame labelled as exchanged costs this: of two labellings that move alike, the one as given.
SWAP_UNARY = 1e-3
#: The labelling may change only between frames where exchanging the labels makes both tracks
#: continue -- the two points' moves, each to where the other was, sum to less than this
#: fraction of their moves as labelled -- or where both sums are under the threshold (the two
#: points close: which is which is open there).  A point that jumps alone (a glitch longer than
#: the glitch search's window: 3 frames at 30 fps) or onto its mirror joint's place is no
#: swap's start.  Without this rule, such jumps the glitch search left were paired into false
#: swaps of up to 66 frames: on the 7 shared clips at full length, 120 and 30 fps, yaw 0 / 60 /
#: 90, 2 and 5 px with 1 % glitches, 23 of the 84 cases had some; with it, 1 (9 frames).
SWAP_CROSS_RATIO = 0.5
#: A frame whose pair is labelled otherwise than the pair above it (wrists and elbows, ankles
#: and knees; elbows and knees against the shoulders and hips, taken as given) costs this.  Two
#: points that meet (two wrists 10 px apart) cannot tell by their motion which is which when
#: they part: the limb above them can.  A pair's own swap, without the limb above, still shows:
#: its start and end save 64 or more each, against this per frame (a 120-frame one: 60).
SWAP_PARENT_COST = 0.5
#: The acceleration unit is at least this many times the tracks' white noise (whose second
#: differences have a std of sqrt(6) x it): under more noise only larger jumps count.
SWAP_NOISE_UNIT = 2 * np.sqrt(6.0)
#: The pairs searched: the limbs'.  The shoulders and the hips are close in the image in side
#: views, where a mirror labelling moves as smoothly as the given one; searched too, they were
#: found swapped on 4 of the 8 clean benchmark cases at 5 px (91-164 frames), and took the legs
#: with them.
SWAP_PARTS = ("elbow", "wrist", "knee", "ankle")


def find_swaps(uv: np.ndarray, threshold_px: float, noise_px: float | None = None) -> Swaps:
    """Left/right swaps of ``uv`` (N, 16, 2) pixels (NaN for missing) that last any number of
    frames (module docstring); ``threshold_px`` as :func:`find_glitches` uses (NaN or 0: no
    search); ``noise_px`` the tracks' white noise (:func:`estimate_noise_px` when None).

    Per searched mirror pair (:data:`SWAP_PARTS`, each after the one above it), the labelling
    of each frame (as given, or exchanged) is chosen by second-order dynamic programming
    (:func:`~humanimation.lift.viterbi.viterbi2`) on the pair's two tracks (gaps
    interpolated): squared accelerations in units of a quarter of ``threshold_px`` (at least
    :data:`SWAP_NOISE_UNIT` x the noise), plus :data:`SWAP_TOGGLE_COST` per change of
    labelling, :data:`SWAP_PARENT_COST` per frame labelled otherwise than the pair above, and
    :data:`SWAP_UNARY` per exchanged frame.
    """
    uv = np.asarray(uv, dtype=float)
    N = uv.shape[0]
    swapped = np.zeros((N, len(MIRROR_PAIRS)), dtype=bool)
    if N < 3 or not np.isfinite(threshold_px) or threshold_px <= 0:
        return Swaps(swapped, float(threshold_px))
    if noise_px is None:
        noise_px = estimate_noise_px(uv)
    unit = max(threshold_px / 4.0, SWAP_NOISE_UNIT * noise_px)
    filled, _ = interpolate_gaps(uv)
    pair_of = {j: p for p, pair in enumerate(MIRROR_PAIRS) for j in pair}
    searched = [MIRROR_PARTS.index(part) for part in SWAP_PARTS]
    state_coord = np.zeros((N, 2, 1))
    state_coord[:, 1] = 1.0                             # a toggle moves it by 1: costs w_vel per transition
    for p in searched:                                  # MIRROR_PARTS: each pair after the one above it
        r, l = MIRROR_PAIRS[p]
        if not np.isfinite(filled[:, [r, l]]).all():
            continue
        ur, ul = filled[:, r], filled[:, l]
        X = np.stack([np.concatenate([ur, ul], axis=-1), np.concatenate([ul, ur], axis=-1)], axis=1)   # (N, 2, 4)
        stay = np.linalg.norm(np.diff(ur, axis=0), axis=-1) + np.linalg.norm(np.diff(ul, axis=0), axis=-1)
        cross = np.linalg.norm(ur[1:] - ul[:-1], axis=-1) + np.linalg.norm(ul[1:] - ur[:-1], axis=-1)
        may_toggle = (cross < SWAP_CROSS_RATIO * stay) | (np.maximum(cross, stay) < threshold_px)
        toggle_cost = np.where(may_toggle, SWAP_TOGGLE_COST, 1e9)          # 1e9: no toggle there
        unary = np.zeros((N, 2))
        unary[:, 1] = SWAP_UNARY
        # the pair above (the trunk's joints, unpaired, and the unsearched pairs: as given)
        above = swapped[:, pair_of[PARENTS[r]]] if PARENTS[r] in pair_of else np.zeros(N, dtype=bool)
        unary[np.arange(N), (~above).astype(int)] += SWAP_PARENT_COST
        choice, _ = viterbi2(X, unary, w_acc=1.0 / unit ** 2, w_vel=toggle_cost, X_vel=state_coord)
        swapped[:, p] = choice == 1
    return Swaps(swapped, float(threshold_px))
