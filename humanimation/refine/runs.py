"""Runs of consecutive frames: where a per-frame condition holds without a break."""

from __future__ import annotations

import numpy as np


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The runs of True in ``mask`` (N,) bool, as (start, stop) frame indices: frames
    start .. stop - 1, in order."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(mask).astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def long_runs(mask: np.ndarray, min_len: int) -> np.ndarray:
    """(N,) bool: the True runs of ``mask`` (N,) bool that are at least ``min_len`` frames long."""
    out = np.zeros(len(mask), dtype=bool)
    for a, b in true_runs(mask):
        if b - a >= min_len:
            out[a:b] = True
    return out
