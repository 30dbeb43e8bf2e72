"""The static background, and a check for a tracked point that slid onto it.

A point at the edge of the body (a shoulder, the head, a foot) can slide
off the body onto a still, textured background and stay there: the
background does not move, so Lucas-Kanade and its forward-backward check
agree, and the recent template, refreshed while the point slid, matches
the background too.  What gives it away is that the patch under it looks
like the *background model* at that place at least as well as it looks
like the joint's own templates, while the joint's keyframe template does
not look like the background there (so the place is not one where the
person stood still all along, which the model would count as background).

The background model is the per-pixel temporal median of a subsample of
frames (working scale, grey, uint8).  It is only a background where the
camera is still and the person moves over the sampled frames; with a
moving camera it is a blur without texture, the patches are flat and the
check does nothing (:data:`~.appearance.FLAT_STD`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .appearance import ncc, patch

#: Frames sampled for the median background.
BACKGROUND_SAMPLES = 25


@dataclass(frozen=True)
class BackgroundSettings:
    """When a tracked point counts as lying on the background (scores are NCC in [-1, 1]).

    enabled : run the check at all
    min_score : the patch must match the background model at least this well
    margin : ... and better than it matches the joint's keyframe template by
        at least this much
    """

    enabled: bool = True
    min_score: float = 0.98
    margin: float = 0.1


def sample_indices(n_frames: int, n_samples: int = BACKGROUND_SAMPLES) -> np.ndarray:
    """Evenly spaced frame indices, shape (min(n_frames, n_samples),), first and last included."""
    if n_frames <= 0:
        return np.zeros(0, int)
    return np.unique(np.round(np.linspace(0, n_frames - 1, min(n_frames, n_samples))).astype(int))


def median_background(images: Sequence[np.ndarray]) -> np.ndarray:
    """Per-pixel temporal median of grey images, each (H, W) uint8 -> (H, W) uint8.

    Raises ValueError when given no images or images of different shapes.
    """
    if len(images) == 0:
        raise ValueError("median_background needs at least one image, got none")
    shapes = {np.shape(im) for im in images}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise ValueError(f"median_background needs grey images of one shape (H, W), got shapes {sorted(shapes)}")
    return np.median(np.stack(images), axis=0).astype(np.uint8)


def background_scores(image: np.ndarray, background: np.ndarray, uv: np.ndarray, key: np.ndarray,
                      size: int) -> tuple[float, float]:
    """How much the patch at ``uv`` looks like the background model, and like the joint's keyframe template.

    Parameters
    ----------
    image : (H, W) uint8, the current working image
    background : (H, W) uint8, the background model at the same scale
    uv : shape (2,), working pixels (u, v)
    key : (size, size) float32, the joint's keyframe template
    size : patch side, pixels

    Returns
    -------
    (NCC of the patch with the background model's patch there, NCC of the
    patch with the keyframe template); NaN where a patch is flat.
    """
    p = patch(image, uv, size)
    return ncc(p, patch(background, uv, size)), ncc(p, key)


def on_background(bg_score: float, key_score: float, s: BackgroundSettings) -> bool:
    """The decision of :class:`BackgroundSettings` on the scores of :func:`background_scores`.

    A flat background patch (NaN ``bg_score``) is never background; a flat
    keyframe template (NaN ``key_score``) leaves ``min_score`` alone to decide.
    """
    if not np.isfinite(bg_score) or bg_score < s.min_score:
        return False
    return not (np.isfinite(key_score) and bg_score < key_score + s.margin)
