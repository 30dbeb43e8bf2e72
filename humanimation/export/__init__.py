"""Exports of a motion to the formats other tools read (docs/exports.md).

Every export is written in the world frame of :mod:`.world` (Y up, floor at
y = 0, the subject initially facing +Z, metres unless the format wants
millimetres), to a temporary file beside the target that is renamed when
complete.

>>> from humanimation.export import export_motion
>>> result = export_motion(motion, "bvh", "walk.bvh")      # doctest: +SKIP
>>> result.fk_error_max_m < 1e-3                           # doctest: +SKIP
True
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..io import Motion
from .prepared import PreparedMotion, prepare_motion
from .world import WorldFrame, estimate_world_frame

#: Format name -> file suffixes it may be written to (first = the usual one).
FORMATS: dict[str, tuple[str, ...]] = {
    "bvh": (".bvh",),
    "gltf": (".glb",),
    "c3d": (".c3d",),
    "trc": (".trc",),
    "csv": (".csv",),
    "npz": (".npz",),
}


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote.

    Attributes
    ----------
    path : the file written
    fmt : its format
    n_frames : frames written
    fps : frame rate
    world : the camera -> world transform the file is expressed in
    filled_frames : {joint: frames filled by interpolation} (rig formats: bvh, gltf)
    fk_error_max_m : largest forward-kinematics error of the rig against the
        motion's joints, metres (rig formats; NaN otherwise)
    bone_deviation_max_m : largest deviation of an observed bone length from
        the rig's rest length, metres: the floor under ``fk_error_max_m``
    bone_lengths_source : "motion" or "measured"
    """

    path: Path
    fmt: str
    n_frames: int
    fps: float
    world: WorldFrame
    filled_frames: dict = field(default_factory=dict)
    fk_error_max_m: float = float("nan")
    bone_deviation_max_m: float = float("nan")
    bone_lengths_source: str = "motion"


@contextmanager
def atomic_output(path, *, force: bool = False):
    """Yield a temporary path beside ``path``; rename it to ``path`` when the block succeeds.

    An existing ``path`` is an :class:`InputError` unless ``force``; missing
    folders are created; a failed write leaves neither a partial file nor
    the temporary one.
    """
    p = Path(path)
    if p.is_dir():
        raise InputError(f"output {p} is a directory, not a file")
    if p.exists() and not force:
        raise InputError(f"{p} already exists (use --force to overwrite)")
    parent = p.parent if str(p.parent) else Path(".")
    if parent.exists() and not parent.is_dir():
        raise InputError(f"output folder {parent} is a file")
    parent.mkdir(parents=True, exist_ok=True)   # as the JSON writers do
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part", dir=parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())   # mkstemp makes 0600; a finished export gets the usual mode
    try:
        yield Path(tmp)
        os.replace(tmp, p)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def check_format(fmt: str | None, path=None) -> str:
    """The normalised format name; :class:`InputError` for an unknown one or a mismatched suffix.

    ``fmt`` None takes the format from ``path``'s ending (:data:`FORMATS`).
    """
    if fmt is None:
        suffix = Path(path).suffix.lower() if path is not None else ""
        known = {s: f for f, ss in FORMATS.items() for s in ss}
        if suffix not in known and suffix != ".gltf":
            raise InputError(f"cannot tell the format of {path} from its ending {suffix or '(none)'}; give "
                             f"--format ({', '.join(FORMATS)}) or end the file in {', '.join(known)}")
        fmt = known.get(suffix, "gltf")
    name = str(fmt).lower().lstrip(".")
    if name == "glb":
        name = "gltf"
    if name not in FORMATS:
        raise InputError(f"unknown export format {fmt!r} (choose one of {', '.join(FORMATS)})")
    if path is not None:
        suffix = Path(path).suffix.lower()
        known = {s: f for f, ss in FORMATS.items() for s in ss}
        if suffix == ".gltf":
            raise InputError(f"{path}: the glTF export is binary; name the file with .glb")
        if suffix in known and known[suffix] != name:
            raise InputError(f"{path}: the suffix {suffix} is for {known[suffix]}, but the format is {name}")
    return name


def export_motion(motion: Motion, fmt: str | None, path, *, force: bool = False) -> ExportResult:
    """Write ``motion`` to ``path`` in format ``fmt`` (one of :data:`FORMATS`).

    Parameters
    ----------
    motion : humanimation.io.Motion (joints in the camera frame, metres)
    fmt : "bvh", "gltf" (.glb), "c3d", "trc", "csv" or "npz"; None: from ``path``'s ending
    path : output file
    force : overwrite an existing file

    Returns
    -------
    ExportResult.  Raises :class:`InputError` for an unknown format, an
    existing output without ``force``, or a motion that cannot be exported.
    """
    name = check_format(fmt, path)
    p = Path(path)
    if p.exists() and not force and not p.is_dir():
        raise InputError(f"{p} already exists (use --force to overwrite)")
    prep = prepare_motion(motion)
    writer = _writer(name)
    with atomic_output(p, force=force) as tmp:
        if name == "trc":
            writer(prep, tmp, name=p.name)   # the TRC header names the file
        else:
            writer(prep, tmp)
    extra = {}
    if name in ("bvh", "gltf"):
        rm = prep.rig
        extra = dict(filled_frames=dict(prep.filled[1]), fk_error_max_m=rm.fk_error_max_m,
                     bone_deviation_max_m=rm.bone_deviation_max_m)
    return ExportResult(p, name, prep.n_frames, prep.fps, prep.world,
                        bone_lengths_source=prep.bone_lengths_source, **extra)


def _writer(name: str):
    if name == "bvh":
        from .bvh import write_bvh
        return write_bvh
    if name == "gltf":
        from .gltf import write_glb
        return write_glb
    if name == "c3d":
        from .c3d import write_c3d
        return write_c3d
    if name == "trc":
        from .trc import write_trc
        return write_trc
    if name == "csv":
        from .table import write_csv
        return write_csv
    from .table import write_npz
    return write_npz


__all__ = ["export_motion", "ExportResult", "FORMATS", "WorldFrame", "estimate_world_frame",
           "PreparedMotion", "prepare_motion", "atomic_output", "check_format"]
