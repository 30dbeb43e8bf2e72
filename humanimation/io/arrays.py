"""Turning nested JSON lists into float arrays with messages naming frame and joint."""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import InputError
from ..skeleton import JOINT_NAMES, NUM_JOINTS


def _num(x, where: str) -> float:
    if x is None:
        return np.nan
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise InputError(f"{where}: expected a number or null, got {x!r}")
    try:
        x = float(x)
    except OverflowError:
        raise InputError(f"{where}: number {str(x)[:20]}... is too large") from None
    if not np.isfinite(x):
        raise InputError(f"{where}: expected a finite number, got {x!r}")
    return x


def joint_array(data, dim: int, field: str, path, *, allow_missing_point: bool = True) -> np.ndarray:
    """A ``(N, 16, dim)`` float array from nested lists.

    A whole point may be ``null`` (missing: NaN) when ``allow_missing_point``.
    Errors name the file, field, frame and joint.
    """
    if not isinstance(data, list):
        raise InputError(f"{path}: '{field}' must be a list of frames, got {type(data).__name__}")
    out = np.full((len(data), NUM_JOINTS, dim), np.nan)
    for t, frame in enumerate(data):
        if not isinstance(frame, list) or len(frame) != NUM_JOINTS:
            n = len(frame) if isinstance(frame, list) else type(frame).__name__
            raise InputError(f"{path}: '{field}' frame {t} must list {NUM_JOINTS} joints, got {n}")
        for j, pt in enumerate(frame):
            if pt is None and allow_missing_point:
                continue
            if type(pt) is list and len(pt) == dim and all(type(x) is float and math.isfinite(x) for x in pt):
                out[t, j] = pt          # the common case, checked without building a message
                continue
            where = f"{path}: '{field}' frame {t}, joint {JOINT_NAMES[j]}"
            if not isinstance(pt, list) or len(pt) != dim:
                raise InputError(f"{where}: expected {dim} numbers, got {pt!r}")
            out[t, j] = [_num(x, where) for x in pt]
    return out


def frame_joint_scalars(data, field: str, path, n_frames: int) -> np.ndarray:
    """A ``(N, 16)`` float array (null -> NaN)."""
    if not isinstance(data, list) or len(data) != n_frames:
        raise InputError(f"{path}: '{field}' must list {n_frames} frames")
    out = np.full((n_frames, NUM_JOINTS), np.nan)
    for t, frame in enumerate(data):
        if not isinstance(frame, list) or len(frame) != NUM_JOINTS:
            raise InputError(f"{path}: '{field}' frame {t} must list {NUM_JOINTS} values")
        for j, x in enumerate(frame):
            if type(x) is float and math.isfinite(x):
                out[t, j] = x
            else:
                out[t, j] = _num(x, f"{path}: '{field}' frame {t}, joint {JOINT_NAMES[j]}")
    return out


def check_joint_names(names, path) -> np.ndarray:
    """Permutation taking a file's joint order to the canonical one.

    Returns ``perm`` with ``canonical[..., k] = file[..., perm[k]]``.
    """
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise InputError(f"{path}: 'joint_names' must be a list of {NUM_JOINTS} strings")
    if len(names) != NUM_JOINTS:
        raise InputError(f"{path}: expected {NUM_JOINTS} joints, got {len(names)}")
    unknown = sorted(set(names) - set(JOINT_NAMES))
    if unknown:
        raise InputError(f"{path}: unknown joint names {unknown} (expected {list(JOINT_NAMES)})")
    if len(set(names)) != len(names):
        raise InputError(f"{path}: 'joint_names' repeats a joint")
    return np.array([names.index(n) for n in JOINT_NAMES])


def image_size(value, path) -> tuple[int, int]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, numbers.Real) and not isinstance(v, bool) and v > 0 for v in value)):
        raise InputError(f"{path}: 'image_size' must be [width, height] in positive pixels, got {value!r}")
    return int(value[0]), int(value[1])
