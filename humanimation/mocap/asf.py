"""Acclaim ASF (skeleton) + AMC (motion), the CMU database's native format.

Our reader, written from the Acclaim format description as the CMU files use
it.  Conventions:

- Every ASF bone is a segment from its parent's end to its own end; the
  *joints* of the resulting clip are the root and the bone ends, named after
  the bone (``lfemur`` is the knee: the end of the thigh).
- A bone's ``direction`` (unit) and ``axis`` are in the world's rest frame;
  ``axis ax ay az XYZ`` gives its local frame ``C = R(ax, ay, az)`` composed
  in the order written (``XYZ``: about X first, then Y, then Z, fixed axes,
  so ``C = Rz @ Ry @ Rx``).  The AMC values of its ``dof`` (listed in dof
  order) make ``M`` composed in the same order; the bone's world rotation is
  ``R_world = R_world[parent] @ C @ M @ C.T`` and its end
  ``p = p[parent] + length * R_world @ direction``.
- Root: the AMC values follow the root's ``order`` (``TX TY TZ RX RY RZ``);
  translation is the root position, rotation composes in the root's
  ``axis`` order about the ``orientation`` frame as for a bone.
- Units: ``:units length L`` means one file unit is 1/L inch (CMU: L = 0.45,
  so a unit is 0.0254/0.45 m); ``angle deg`` or ``rad``; an AMC
  ``:RADIANS``/``:DEGREES`` line overrides the angle unit.
- AMC files carry no frame rate: CMU's are 120 fps, the default.

The world frame is the capture's, Y up for CMU.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..checks import existing_file
from ..errors import InputError
from .bvh import _axis_rotation

#: Frame rate assumed for AMC files, which do not state one (CMU captured at 120 fps).
DEFAULT_AMC_FPS = 120.0

_DOF_AXES = {"rx": "X", "ry": "Y", "rz": "Z"}


@dataclass(frozen=True)
class AsfBone:
    """One ASF bone.

    Attributes
    ----------
    name : bone name
    parent : index of the parent in :attr:`AsfSkeleton.bones` (-1 for the root)
    direction : array, shape (3,), unit, world rest frame
    length : file units
    axis_deg : array, shape (3,), degrees: the local frame's Euler angles (X, Y, Z)
    axis_order : composition order of the axis and dof rotations, e.g. "XYZ"
    dof : rotation degrees of freedom in AMC value order, e.g. ("rx", "rz")
    """

    name: str
    parent: int
    direction: np.ndarray
    length: float
    axis_deg: np.ndarray
    axis_order: str
    dof: tuple[str, ...] = ()


@dataclass(frozen=True)
class AsfSkeleton:
    """A parsed ASF file: bones (root first, parents before children) and units."""

    bones: tuple[AsfBone, ...]
    length_unit: float = 1.0           # ':units length' (file unit = 1/L inch)
    angle_unit: str = "deg"
    root_order: tuple[str, ...] = ("TX", "TY", "TZ", "RX", "RY", "RZ")
    path: str | None = None

    @property
    def unit_m(self) -> float:
        """Metres per file unit (1/L inch)."""
        return 0.0254 / self.length_unit

    def index(self, name: str) -> int:
        for i, b in enumerate(self.bones):
            if b.name == name:
                return i
        raise InputError(f"{self.path or 'ASF skeleton'}: no bone named {name!r}")


@dataclass(frozen=True)
class AsfAmcClip:
    """An ASF skeleton with AMC motion, shaped like :class:`~humanimation.mocap.bvh.BvhClip`
    for :func:`~humanimation.mocap.rigs.map_clip`.

    Attributes
    ----------
    skeleton : the ASF
    root_motion : array, shape (N, 6): root translation (file units) and rotation
        (degrees) in the order (TX, TY, TZ, RX, RY, RZ), whatever the file's order
    bone_motion : bone name -> array, shape (N, len(dof)), degrees
    fps : frames per second (AMC files state none)
    path : the AMC file read
    """

    skeleton: AsfSkeleton
    root_motion: np.ndarray
    bone_motion: dict = field(default_factory=dict)
    fps: float = DEFAULT_AMC_FPS
    path: str | None = None

    @property
    def n_frames(self) -> int:
        return int(self.root_motion.shape[0])

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.skeleton.bones)

    def index(self, name: str) -> int:
        return self.skeleton.index(name)

    def rest_positions(self) -> np.ndarray:
        """Shape (J, 3), file units: root at the origin, every bone along its direction."""
        out = np.zeros((len(self.skeleton.bones), 3))
        for k, b in enumerate(self.skeleton.bones):
            if b.parent >= 0:
                out[k] = out[b.parent] + b.length * b.direction
        return out

    def forward_kinematics(self, frames=None) -> tuple[np.ndarray, np.ndarray]:
        """World rotation and position of the root and every bone end.

        Returns
        -------
        R_world : array, shape (N, J, 3, 3): bone rotation, world rest frame -> world
        p_world : array, shape (N, J, 3), file units, world frame
        """
        root = self.root_motion if frames is None else self.root_motion[frames]
        if root.ndim == 1:
            root = root[None]
        n, nj = root.shape[0], len(self.skeleton.bones)
        R = np.empty((n, nj, 3, 3))
        p = np.empty((n, nj, 3))
        for k, b in enumerate(self.skeleton.bones):
            C = _euler(b.axis_order, np.broadcast_to(b.axis_deg, (1, 3)), "XYZ")[0]
            if b.parent < 0:
                M = _euler(b.axis_order, root[:, 3:6], "XYZ")
                R[:, k] = C @ M @ C.T
                p[:, k] = root[:, :3]
                continue
            if b.dof:
                vals = self.bone_motion[b.name]
                vals = vals if frames is None else vals[frames]
                if vals.ndim == 1:
                    vals = vals[None]
                M = _euler(b.axis_order, vals, "".join(_DOF_AXES[d] for d in b.dof))
                R[:, k] = R[:, b.parent] @ (C @ M @ C.T)
            else:
                R[:, k] = R[:, b.parent]
            p[:, k] = p[:, b.parent] + b.length * (R[:, k] @ b.direction)
        return R, p


def _euler(order: str, angles_deg: np.ndarray, value_axes: str) -> np.ndarray:
    """Shape (N, 3, 3): rotations composed in ``order`` (first axis applied first,
    fixed axes: "XYZ" -> Rz @ Ry @ Rx) from angles whose columns are about ``value_axes``."""
    n = angles_deg.shape[0]
    out = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    for axis in order:
        if axis in value_axes:
            out = _axis_rotation(axis, angles_deg[:, value_axes.index(axis)]) @ out
    return out


def _read_lines(path: Path, what: str) -> list[str]:
    existing_file(path, what)
    try:
        return path.read_bytes().decode("latin-1").splitlines()
    except OSError as e:
        raise InputError(f"cannot read {what} {path}: {e.strerror}") from None


def read_asf(path) -> AsfSkeleton:
    """Parse an ASF skeleton file; :class:`InputError` naming file and line on any problem."""
    p = Path(path)
    lines = _read_lines(p, "ASF file")
    src = str(p)
    sections: dict[str, list[tuple[int, list[str]]]] = {}
    current = None
    for ln, line in enumerate(lines, start=1):
        toks = line.split("#", 1)[0].split()
        if not toks:
            continue
        if toks[0].startswith(":"):
            current = toks[0][1:].lower()
            sections.setdefault(current, [])
            if toks[1:]:
                sections[current].append((ln, toks[1:]))
            continue
        if current is None:
            raise InputError(f"{src}, line {ln}: is not an ASF file (expected a ':version' or ':name' section)")
        sections[current].append((ln, toks))
    for needed in ("root", "bonedata", "hierarchy"):
        if needed not in sections:
            raise InputError(f"{src}: is not an ASF skeleton (no ':{needed}' section)")

    length_unit, angle_unit = 1.0, "deg"
    for ln, toks in sections.get("units", []):
        if len(toks) >= 2 and toks[0] == "length":
            length_unit = _float(toks[1], src, ln, "units length")
            if length_unit <= 0:
                raise InputError(f"{src}, line {ln}: units length must be positive")
        elif len(toks) >= 2 and toks[0] == "angle":
            angle_unit = toks[1].lower()
            if angle_unit not in ("deg", "rad"):
                raise InputError(f"{src}, line {ln}: angle unit must be deg or rad, got {toks[1]!r}")

    root_order, root_axis, orientation = ("TX", "TY", "TZ", "RX", "RY", "RZ"), "XYZ", np.zeros(3)
    for ln, toks in sections["root"]:
        if toks and toks[0] == "order":
            root_order = tuple(t.upper() for t in toks[1:])
            if sorted(root_order) != ["RX", "RY", "RZ", "TX", "TY", "TZ"]:
                raise InputError(f"{src}, line {ln}: root order must list TX TY TZ RX RY RZ, got {' '.join(toks[1:])}")
        elif toks and toks[0] == "axis":
            root_axis = _axis_order(toks[1] if len(toks) > 1 else "", src, ln)
        elif toks and toks[0] == "orientation":
            orientation = np.array([_float(t, src, ln, "root orientation") for t in toks[1:4]])

    scale = 1.0 if angle_unit == "deg" else 180.0 / np.pi
    bones = [AsfBone("root", -1, np.zeros(3), 0.0, orientation * scale, root_axis)]
    raw: dict[str, dict] = {}
    block = None
    for ln, toks in sections["bonedata"]:
        key = toks[0]
        if key == "begin":
            block = {"line": ln}
        elif key == "end":
            if block is None or "name" not in block:
                raise InputError(f"{src}, line {ln}: bone block without a name")
            for k in ("direction", "length", "axis"):
                if k not in block:
                    raise InputError(f"{src}, line {block['line']}: bone {block['name']!r} has no '{k}'")
            raw[block["name"]] = block
            block = None
        elif block is None:
            raise InputError(f"{src}, line {ln}: {key!r} outside a begin/end bone block")
        elif key == "name":
            block["name"] = toks[1]
        elif key == "direction":
            d = np.array([_float(t, src, ln, "direction") for t in toks[1:4]])
            norm = np.linalg.norm(d)
            block["direction"] = d / norm if norm > 0 else d
        elif key == "length":
            block["length"] = _float(toks[1], src, ln, "length")
        elif key == "axis":
            if len(toks) != 5:
                raise InputError(f"{src}, line {ln}: axis must be three angles and an order such as XYZ")
            block["axis"] = np.array([_float(t, src, ln, "axis") for t in toks[1:4]]) * scale
            block["order"] = _axis_order(toks[4], src, ln)
        elif key == "dof":
            dof = tuple(t.lower() for t in toks[1:])
            bad = [d for d in dof if d not in _DOF_AXES]
            if bad:
                raise InputError(f"{src}, line {ln}: unsupported dof {bad[0]!r} in bone {block.get('name')!r} "
                                 "(only rotations rx, ry, rz)")
            block["dof"] = dof

    parents: dict[str, str] = {}
    for ln, toks in sections["hierarchy"]:
        if toks[0] in ("begin", "end"):
            continue
        for child in toks[1:]:
            if child not in raw:
                raise InputError(f"{src}, line {ln}: hierarchy names unknown bone {child!r}")
            parents[child] = toks[0]
    # Parents before children: walk the tree from the root.
    order, stack = [], ["root"]
    children: dict[str, list[str]] = {}
    for c, par in parents.items():
        children.setdefault(par, []).append(c)
    while stack:
        name = stack.pop(0)
        order.append(name)
        stack.extend(children.get(name, []))
    index = {"root": 0}
    for name in order[1:]:
        b = raw[name]
        index[name] = len(bones)
        bones.append(AsfBone(name, index[parents[name]], b["direction"], float(b["length"]),
                             b["axis"], b["order"], b.get("dof", ())))
    return AsfSkeleton(tuple(bones), length_unit, angle_unit, root_order, src)


def _float(tok: str, src, ln, what) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise InputError(f"{src}, line {ln}: {what} must be a number, got {tok!r}") from None
    if not np.isfinite(v):
        raise InputError(f"{src}, line {ln}: {what} must be finite, got {tok!r}")
    return v


def _axis_order(tok: str, src, ln) -> str:
    order = tok.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise InputError(f"{src}, line {ln}: rotation order must be a permutation of XYZ, got {tok!r}")
    return order


def read_amc(path, skeleton: AsfSkeleton, *, fps: float = DEFAULT_AMC_FPS) -> AsfAmcClip:
    """Parse AMC motion for an ASF skeleton.

    Every frame must give every bone with degrees of freedom; messages name
    the file, line, frame and bone.
    """
    p = Path(path)
    lines = _read_lines(p, "AMC file")
    src = str(p)
    degrees = skeleton.angle_unit == "deg"
    moving = [b for b in skeleton.bones if b.parent >= 0 and b.dof]
    frame_lines: list[int] = []
    # bone -> (frame indices, line numbers, value tokens); converted per bone at the end.
    entries: dict[str, tuple[list[int], list[int], list[list[str]]]] = {}
    for ln, line in enumerate(lines, start=1):
        toks = line.split()
        if not toks or toks[0].startswith("#"):
            continue
        if toks[0].startswith(":"):
            if toks[0].upper() == ":RADIANS":
                degrees = False
            elif toks[0].upper() == ":DEGREES":
                degrees = True
            continue
        if len(toks) == 1 and toks[0].isdigit():
            frame_lines.append(ln)
            continue
        if not frame_lines:
            raise InputError(f"{src}, line {ln}: is not an AMC file (expected a frame number, found {toks[0]!r})")
        e = entries.setdefault(toks[0], ([], [], []))
        e[0].append(len(frame_lines) - 1)
        e[1].append(ln)
        e[2].append(toks[1:])
    if not frame_lines:
        raise InputError(f"{src}: AMC file has no frames")
    n = len(frame_lines)
    arrays = {}
    for b in [skeleton.bones[0], *moving]:
        want = 6 if b.parent < 0 else len(b.dof)
        t_idx, lns, vals = entries.get(b.name, ([], [], []))
        if t_idx != list(range(n)):
            seen = set(t_idx)
            t = next((t for t in range(n) if t not in seen), None)
            if t is not None:
                raise InputError(f"{src}, line {frame_lines[t]}: frame {t} has no values for bone {b.name!r}")
            k = next(k for k in range(1, len(t_idx)) if t_idx[k] == t_idx[k - 1])
            raise InputError(f"{src}, line {lns[k]}: frame {t_idx[k]} gives bone {b.name!r} twice")
        bad = next((k for k, v in enumerate(vals) if len(v) != want), None)
        if bad is not None:
            raise InputError(f"{src}, line {lns[bad]}: frame {bad}, bone {b.name!r}: expected {want} values, "
                             f"got {len(vals[bad])}")
        try:
            arr = np.array(vals, dtype=float).reshape(n, want)
        except ValueError:
            bad = next(k for k, v in enumerate(vals) if not all(_is_number(x) for x in v))
            raise InputError(f"{src}, line {lns[bad]}: frame {bad}, bone {b.name!r} has a non-numeric value") from None
        if not np.all(np.isfinite(arr)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
            raise InputError(f"{src}, line {lns[bad]}: frame {bad}, bone {b.name!r} has a non-finite value")
        arrays[b.name] = arr
    root_raw = arrays.pop(skeleton.bones[0].name)
    root = root_raw[:, [skeleton.root_order.index(k) for k in ("TX", "TY", "TZ", "RX", "RY", "RZ")]]
    if not degrees:
        root[:, 3:] = np.degrees(root[:, 3:])
        arrays = {k: np.degrees(v) for k, v in arrays.items()}
    return AsfAmcClip(skeleton, root, arrays, float(fps), src)


def _is_number(tok: str) -> bool:
    try:
        float(tok)
        return True
    except ValueError:
        return False


def find_asf(amc_path) -> Path:
    """The ASF for an AMC file: same stem; else the stem without a trailing
    ``_NN``/digits (CMU's ``02_01.amc`` -> ``02.asf``); else the only ASF in its folder."""
    amc = Path(amc_path)
    folder = amc.parent
    stem = amc.stem
    candidates = [folder / f"{stem}.asf"]
    trimmed = stem.rstrip("0123456789").rstrip("_-")
    if trimmed and trimmed != stem:
        candidates.append(folder / f"{trimmed}.asf")
    for c in candidates:
        if c.is_file():
            return c
    asfs = sorted(folder.glob("*.asf")) if folder.is_dir() else []
    if len(asfs) == 1:
        return asfs[0]
    raise InputError(f"no ASF skeleton found for {amc}: looked for {', '.join(str(c) for c in candidates)}"
                     + (f" and found {len(asfs)} other ASF files beside it" if asfs else "")
                     + "; name it explicitly")


def read_asf_amc(amc_path, asf_path=None, *, fps: float = DEFAULT_AMC_FPS) -> AsfAmcClip:
    """Read an AMC motion file with its ASF skeleton (found by :func:`find_asf` when not given)."""
    amc = Path(amc_path)
    if not amc.exists():
        raise InputError(f"AMC file {amc} does not exist")
    asf = Path(asf_path) if asf_path is not None else find_asf(amc)
    return read_amc(amc, read_asf(asf), fps=fps)
