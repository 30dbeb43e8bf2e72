"""Where to look again: the frames where a tracked joint is lost or unsure.

The annotation page (``humanimation annotate VIDEO --tracks TRACKS.json``) steps
through these so the user can correct the tracks where they most likely went
wrong: a keyframe there re-tracks the joint between keyframes
(:mod:`.tracker`).  A joint-frame is *doubtful* when the joint is missing (the
tracker lost it) or its confidence is below ``DOUBT_CONFIDENCE``; the frames
listed are where a doubtful stretch of some joint *starts* (the frame after one
where that joint was fine, or frame 0), so a joint lost for 40 frames is one
stop, not 40; stretches shorter than ``DOUBT_MIN_FRAMES`` (a dip of the
confidence for a frame or two, which the tracker recovers from) are not listed:
on the demo clip tracked from its annotation, 79 starts in 100 frames with every
stretch, 21 without the short ones.

Measured on the Pose2Sim cam01 clip tracked from its frame-0 annotation
(``benchmarks/track.py``; median / 90th percentile distance to the 2D
reference): points with confidence below 0.2: 61 / 168 px, 0.4-0.6: 34 / 129,
0.8 and above: 15 / 50; 12 % of the points missing.
"""

from __future__ import annotations

import numpy as np

from ..refine.runs import true_runs
from ..skeleton import JOINT_NAMES

#: Confidence below which a tracked point counts as unsure.
DOUBT_CONFIDENCE = 0.5
#: Doubtful stretches shorter than this many frames are not listed.
DOUBT_MIN_FRAMES = 3


def doubtful(uv: np.ndarray, confidence: np.ndarray | None = None,
             min_confidence: float = DOUBT_CONFIDENCE) -> np.ndarray:
    """(N, 16) bool: missing points (NaN in ``uv`` (N, 16, 2) pixels) and points whose
    ``confidence`` (N, 16) in [0, 1] is below ``min_confidence``."""
    out = ~np.all(np.isfinite(uv), axis=-1)
    if confidence is not None:
        out |= np.nan_to_num(np.asarray(confidence, dtype=float), nan=0.0) < min_confidence
    return out


def doubtful_starts(uv: np.ndarray, confidence: np.ndarray | None = None,
                    min_confidence: float = DOUBT_CONFIDENCE, min_frames: int = DOUBT_MIN_FRAMES) -> list[dict]:
    """The frames where a doubtful stretch (of at least ``min_frames`` frames) of some joint
    starts, in frame order: ``[{"frame": t, "joints": [names], "frames": [length of each
    joint's stretch]}]``."""
    starts: dict[int, list[tuple[str, int]]] = {}
    bad = doubtful(uv, confidence, min_confidence)
    for j, name in enumerate(JOINT_NAMES):
        for a, b in true_runs(bad[:, j]):
            if b - a < min_frames:
                continue
            starts.setdefault(int(a), []).append((name, int(b - a)))
    return [{"frame": t, "joints": [n for n, _ in starts[t]], "frames": [k for _, k in starts[t]]}
            for t in sorted(starts)]
