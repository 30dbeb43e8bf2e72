"""Small checks shared by the validators at the public boundary."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import InputError


def is_finite_number(x) -> bool:
    """True for a real number that fits a float and is finite (JSON integers can be
    arbitrarily large: ``float(10**400)`` overflows); False for bools and anything else."""
    if isinstance(x, bool):
        return False
    try:
        return math.isfinite(float(x))
    except (OverflowError, TypeError, ValueError):
        return False


def check_noise_px(value, what: str) -> float:
    """A 2D noise level (pixels, 0 or more, finite) as a float, else InputError naming ``what``
    (NaN and inf are refused: neither is a noise level)."""
    if not (is_finite_number(value) and float(value) >= 0):
        raise InputError(f"{what} must be a number of pixels, 0 or more, got {value}")
    return float(value)


def existing_file(path, what: str) -> Path:
    """``path`` as a Path, or an :class:`InputError` "<what> <path> does not exist"
    / "... is a directory, not a file"."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{what} {p} does not exist")
    if p.is_dir():
        raise InputError(f"{what} {p} is a directory, not a file")
    return p


def require_key_triangle_seen(uv) -> None:
    """InputError unless every key-triangle joint is seen in some frame.

    uv : (N, 16, 2) pixels, NaN for missing.  Every method hangs the body
    from the key triangle (shoulders + chest).
    """
    from .skeleton import JOINT_NAMES, KEY_JOINTS       # here, not at the top: skeleton imports this module
    seen_ever = np.isfinite(np.asarray(uv, dtype=float)).all(axis=-1).any(axis=0)
    missing = [JOINT_NAMES[j] for j in KEY_JOINTS if not seen_ever[j]]
    if missing:
        raise InputError(f"the key triangle is never seen: no frame has {', '.join(missing)}; "
                         "every method needs the shoulders and the chest")
