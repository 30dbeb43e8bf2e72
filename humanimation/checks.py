"""Small checks shared by the validators at the public boundary."""

from __future__ import annotations

import math
from pathlib import Path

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


def existing_file(path, what: str) -> Path:
    """``path`` as a Path, or an :class:`InputError` "<what> <path> does not exist"
    / "... is a directory, not a file"."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{what} {p} does not exist")
    if p.is_dir():
        raise InputError(f"{what} {p} is a directory, not a file")
    return p
