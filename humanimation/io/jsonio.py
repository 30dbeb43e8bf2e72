"""Reading JSON with messages a user can act on; writing it atomically."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from ..checks import existing_file
from ..errors import InputError


def read_json_object(path, what: str) -> dict:
    """The top-level JSON object of a file, or :class:`InputError` naming the problem.

    ``what`` names the kind of file in messages ("tracks file", ...).
    """
    obj = read_json(path, what)
    if not isinstance(obj, dict):
        raise InputError(f"{what} {path} must hold a JSON object, found {type(obj).__name__}")
    return obj


def read_json(path, what: str):
    """The top-level JSON value (object, list, ...) of a file; messages as :func:`read_json_object`."""
    p = existing_file(path, what)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what} {p} is not a UTF-8 text file") from None
    except OSError as e:
        raise InputError(f"cannot read {what} {p}: {e.strerror}") from None
    if not text.strip():
        raise InputError(f"{what} {p} is empty")
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"{what} {p} is not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})") from None


def check_format(obj: dict, expected: str, path, what: str) -> None:
    """Raise unless ``obj["format"] == expected``."""
    fmt = obj.get("format")
    if fmt is None:
        raise InputError(f"{what} {path} has no 'format' field (expected {expected!r})")
    if fmt != expected:
        raise InputError(f"{what} {path} has format {fmt!r}, expected {expected!r}")


def json_ready(obj):
    """NaN/inf -> null (JSON has no NaN); numpy arrays and scalars -> Python."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray) and obj.dtype.kind in "fiub":
        if obj.dtype.kind == "f":       # in C: NaN/inf -> None, the rest Python floats
            return np.where(np.isfinite(obj), obj, None).tolist()
        return obj.tolist()
    if hasattr(obj, "tolist"):
        return json_ready(obj.tolist())
    return obj


def _numpy_default(obj):
    if hasattr(obj, "tolist"):
        return json_ready(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def to_json_text(obj) -> str:
    """Compact JSON text of ``obj``, NaN/inf as null, numpy converted.

    Data that is already JSON-ready (every ``to_dict`` here) is encoded in
    one pass by the C encoder (``dumps``, not ``dump``: only the one-shot path
    uses it); numpy values met on the way are converted as they come; only
    when a non-finite Python float turns up is the whole object walked by
    :func:`json_ready` first.
    """
    try:
        return json.dumps(obj, separators=(",", ":"), allow_nan=False, default=_numpy_default)
    except ValueError:          # a NaN or inf float outside numpy
        return json.dumps(json_ready(obj), separators=(",", ":"), allow_nan=False)


def write_json_atomic(path, obj: dict, *, force: bool = True) -> Path:
    """Write ``obj`` as JSON to a temporary file beside ``path``, then rename.

    An interrupted write never leaves a file that looks finished.  With
    ``force=False`` an existing file is an :class:`InputError`.
    """
    p = Path(path)
    if p.exists() and not force:
        raise InputError(f"{p} already exists (use --force to overwrite)")
    if p.parent and not p.parent.exists():
        p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part", dir=p.parent or ".")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)      # mkstemp makes 0600; a result file is as readable as any other
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(to_json_text(obj))
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return p
