"""Appearance of a tracked point: patches and normalised cross-correlation.

Patches are square, ``size`` pixels wide, centred on a subpixel point of a
grey working-scale image, float32 grey levels.
"""

from __future__ import annotations

import cv2
import numpy as np

#: Below this standard deviation (grey levels) a patch is flat: its
#: correlation with anything is undefined, so appearance cannot be checked.
FLAT_STD = 2.0


def patch(image: np.ndarray, uv: np.ndarray, size: int) -> np.ndarray:
    """Patch of ``image`` (H, W) uint8 centred on ``uv`` = (u, v) pixels; shape (size, size), float32.

    Pixels outside the image are taken from the nearest border pixel.
    """
    return cv2.getRectSubPix(image, (size, size), (float(uv[0]), float(uv[1])), patchType=cv2.CV_32F)


def ncc(a: np.ndarray, b: np.ndarray) -> float:
    """Zero-mean normalised cross-correlation of two equal-shape patches, in [-1, 1].

    NaN when either patch is flat (std < :data:`FLAT_STD`).  Computed from
    the sums and dot products in float64 (one pass, no temporaries): the
    tracker calls it some hundred times a frame on 21 x 21 patches, where
    numpy's per-call overhead is most of the cost.
    """
    a = a.ravel().astype(np.float64)
    b = b.ravel().astype(np.float64)
    n = a.size
    sum_a, sum_b = a.sum(), b.sum()
    var_a = a @ a - sum_a * sum_a / n   # n x the variance
    var_b = b @ b - sum_b * sum_b / n
    flat = FLAT_STD * FLAT_STD * n
    if var_a < flat or var_b < flat:
        return float("nan")
    r = float((a @ b - sum_a * sum_b / n) / np.sqrt(var_a * var_b))
    return min(max(r, -1.0), 1.0)


def search(image: np.ndarray, template: np.ndarray, center_uv: np.ndarray, radius: int) -> tuple[np.ndarray, float]:
    """Best match of ``template`` within ``radius`` pixels of ``center_uv``.

    Returns
    -------
    uv : array, shape (2,), pixels (subpixel, by a parabola through the
        correlation peak and its neighbours); NaN if the window is outside
        the image
    score : the peak's normalised cross-correlation (NaN if flat)
    """
    size = template.shape[0]
    half = size // 2
    h, w = image.shape[:2]
    cu, cv_ = int(round(center_uv[0])), int(round(center_uv[1]))
    x0, x1 = max(cu - radius - half, 0), min(cu + radius + half + 1, w)
    y0, y1 = max(cv_ - radius - half, 0), min(cv_ + radius + half + 1, h)
    if x1 - x0 < size + 2 or y1 - y0 < size + 2:
        return np.full(2, np.nan), float("nan")
    window = image[y0:y1, x0:x1].astype(np.float32)
    res = cv2.matchTemplate(window, template.astype(np.float32), cv2.TM_CCOEFF_NORMED)
    _, best, _, (bx, by) = cv2.minMaxLoc(res)
    du = _parabola(res[by, bx - 1], res[by, bx], res[by, bx + 1]) if 0 < bx < res.shape[1] - 1 else 0.0
    dv = _parabola(res[by - 1, bx], res[by, bx], res[by + 1, bx]) if 0 < by < res.shape[0] - 1 else 0.0
    return np.array([x0 + bx + half + du, y0 + by + half + dv]), float(best)


def _parabola(left: float, mid: float, right: float) -> float:
    """Offset in (-0.5, 0.5) of the vertex of the parabola through three samples."""
    denom = left - 2 * mid + right
    if denom >= 0:
        return 0.0
    return min(max(0.5 * float(left - right) / float(denom), -0.5), 0.5)


class TemplateBank:
    """Per-joint templates: the one from the last keyframe, a recent one, and an album.

    The keyframe template never drifts; the recent template follows slow
    changes of appearance (a limb turning) and is replaced only when the
    point was tracked confidently.  The album keeps up to ``album_size``
    earlier looks of the joint that differ from each other (a knee bent and
    straight, a wrist turned): a lost joint is searched for with all of them,
    since the look it had when it was lost is rarely the keyframe's.
    """

    def __init__(self, n: int, size: int, album_size: int = 0, album_novelty: float = 0.9):
        self.size = size
        self.key = [None] * n
        self.recent = [None] * n
        self.album_size = album_size
        self.album_novelty = album_novelty
        self.album: list[list[np.ndarray]] = [[] for _ in range(n)]

    def set_key(self, j: int, image: np.ndarray, uv: np.ndarray) -> None:
        p = patch(image, uv, self.size)
        self.key[j] = p
        self.recent[j] = p
        self.album[j] = []

    def remember(self, j: int, image: np.ndarray, uv: np.ndarray) -> None:
        """Add the look at ``uv`` to joint ``j``'s album unless the keyframe template or an album
        entry already looks like it (NCC >= ``album_novelty``); the oldest entry goes when full."""
        if self.album_size <= 0 or self.key[j] is None:
            return
        p = patch(image, uv, self.size)
        for q in [self.key[j], *self.album[j]]:
            c = ncc(p, q)
            if not np.isfinite(c) or c >= self.album_novelty:
                return
        self.album[j].append(p)
        if len(self.album[j]) > self.album_size:
            self.album[j].pop(0)

    def looks(self, j: int) -> list[np.ndarray]:
        """Joint ``j``'s templates to search a lost joint with: the keyframe's, then the album."""
        return [] if self.key[j] is None else [self.key[j], *self.album[j]]

    def update_recent(self, j: int, image: np.ndarray, uv: np.ndarray) -> None:
        self.recent[j] = patch(image, uv, self.size)

    def score(self, j: int, image: np.ndarray, uv: np.ndarray) -> tuple[float, float]:
        """(score against the keyframe template, score against the recent one); NaN if flat."""
        p = patch(image, uv, self.size)
        return ncc(p, self.key[j]), ncc(p, self.recent[j])
