"""BVH motion capture: reading the file and forward kinematics over all frames.

The reader is ours (a small recursive-descent parser over whitespace tokens);
tests check its forward kinematics against the ``bvhio`` library.

Conventions (those of the Biovision format as the CMU conversions use it):

- A joint's ``OFFSET`` is its position in its parent's frame, in file units.
- ``CHANNELS`` may come in any order.  The rotation channels, in the order
  listed, are *intrinsic* Euler rotations in degrees: ``Zrotation Yrotation
  Xrotation`` means ``R_local = Rz @ Ry @ Rx``.
- A position channel replaces the matching component of the joint's
  ``OFFSET`` (the root's OFFSET is usually zero, so its position channels
  are its position in the world); this is also ``bvhio``'s reading.
- World pose: ``R_world[j] = R_world[parent] @ R_local[j]`` and
  ``p_world[j] = p_world[parent] + R_world[parent] @ t_local[j]``, where
  ``t_local`` is the offset with any position channels applied.
- ``End Site`` blocks become joints without channels named
  ``"<parent>_EndSite"``.

The world frame is the file's own (Y up for every CMU conversion); units are
the file's (see :mod:`humanimation.mocap.rigs` for metres).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import existing_file
from ..errors import InputError

_POSITION_AXES = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
_ROTATION_AXES = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}

#: Suffix given to End Site pseudo-joints: ``"Head" -> "Head_EndSite"``.
END_SITE_SUFFIX = "_EndSite"


@dataclass(frozen=True)
class BvhJoint:
    """One joint of the hierarchy.

    Attributes
    ----------
    name : joint name as in the file (End Sites: ``"<parent>_EndSite"``)
    parent : index of the parent joint in :attr:`BvhClip.joints`, -1 for the root
    offset : array, shape (3,), file units, parent frame
    channels : channel names in file order (empty for End Sites)
    channel_start : column of the first channel in :attr:`BvhClip.motion`
    is_end_site : True for an End Site
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...]
    channel_start: int
    is_end_site: bool = False


@dataclass(frozen=True)
class BvhClip:
    """A parsed BVH file.

    Attributes
    ----------
    joints : the hierarchy, every parent before its children (file order)
    motion : array, shape (N, C): channel values per frame, file units and
        degrees, columns in the order the channels are declared
    frame_time_s : seconds per frame (the file's ``Frame Time``)
    path : the file read, or None
    """

    joints: tuple[BvhJoint, ...]
    motion: np.ndarray
    frame_time_s: float
    path: str | None = None

    @property
    def n_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def index(self, name: str) -> int:
        """Index of a joint by name; :class:`InputError` if absent."""
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise InputError(f"{self.path or 'BVH clip'}: no joint named {name!r}")

    @property
    def fps(self) -> float:
        """Frames per second, ``1 / Frame Time``, snapped to the nearest integer
        when within 0.01 of it (files print Frame Time with few digits:
        0.0083333 s is 120 fps)."""
        fps = 1.0 / self.frame_time_s
        return float(round(fps)) if abs(fps - round(fps)) < 0.01 else fps

    def forward_kinematics(self, frames=None) -> tuple[np.ndarray, np.ndarray]:
        """:func:`forward_kinematics` of this clip."""
        return forward_kinematics(self, frames)

    def rest_positions(self) -> np.ndarray:
        """:func:`rest_positions` of this clip."""
        return rest_positions(self)


def read_bvh(path) -> BvhClip:
    """Parse a BVH file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    BvhClip

    Raises
    ------
    InputError
        The file is missing, is not a BVH file, or is malformed; the message
        names the file and line.
    """
    p = existing_file(path, "BVH file")
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read BVH file {p}: {e.strerror}") from None
    # latin-1 never fails to decode, so a binary file reaches the HIERARCHY check below.
    return parse_bvh(raw.decode("latin-1"), source=str(p))


def parse_bvh(text: str, *, source: str = "BVH text") -> BvhClip:
    """Parse BVH text (see :func:`read_bvh`); ``source`` names it in messages."""
    lines = text.splitlines()
    tokens: list[tuple[str, int]] = []  # (token, 1-based line) of the hierarchy
    motion_line = None
    for ln, line in enumerate(lines, start=1):
        parts = line.split()
        if parts and parts[0] == "MOTION":
            motion_line = ln
            break
        tokens.extend((t, ln) for t in parts)
    if not tokens or tokens[0][0] != "HIERARCHY":
        first = tokens[0][0][:40] if tokens else "nothing"
        raise InputError(f"{source} is not a BVH file: it must start with HIERARCHY, found {first!r}")
    if motion_line is None:
        raise InputError(f"{source}: BVH file has no MOTION section")

    parser = _HierarchyParser(tokens, source)
    joints = parser.parse()
    n_channels = sum(len(j.channels) for j in joints)
    motion, frame_time = _parse_motion(lines, motion_line, n_channels, source)
    return BvhClip(tuple(joints), motion, frame_time, source)


class _HierarchyParser:
    def __init__(self, tokens, source):
        self.tokens = tokens
        self.pos = 1  # after HIERARCHY
        self.source = source
        self.joints: list[BvhJoint] = []
        self.n_channels = 0

    def _where(self) -> str:
        ln = self.tokens[min(self.pos, len(self.tokens) - 1)][1]
        return f"{self.source}, line {ln}"

    def _next(self, what: str) -> str:
        if self.pos >= len(self.tokens):
            raise InputError(f"{self.source}: hierarchy ends early, expected {what}")
        tok = self.tokens[self.pos][0]
        self.pos += 1
        return tok

    def _expect(self, word: str):
        where = self._where()
        tok = self._next(repr(word))
        if tok != word:
            raise InputError(f"{where}: expected {word!r}, found {tok!r}")

    def _floats(self, n: int, what: str) -> np.ndarray:
        where = self._where()
        vals = [self._next(what) for _ in range(n)]
        try:
            return np.array([float(v) for v in vals])
        except ValueError:
            raise InputError(f"{where}: {what} must be {n} numbers, found {' '.join(vals)!r}") from None

    def parse(self) -> list[BvhJoint]:
        self._expect("ROOT")
        self._joint(parent=-1)
        if self.pos != len(self.tokens):
            raise InputError(f"{self._where()}: unexpected {self.tokens[self.pos][0]!r} after the root joint")
        return self.joints

    def _joint(self, parent: int):
        where = self._where()
        name = self._next("a joint name")
        if name in ("{", "}"):
            raise InputError(f"{where}: joint has no name")
        self._expect("{")
        self._expect("OFFSET")
        offset = self._floats(3, "OFFSET")
        where = self._where()
        self._expect("CHANNELS")
        count_tok = self._next("a channel count")
        try:
            count = int(count_tok)
        except ValueError:
            raise InputError(f"{where}: CHANNELS count must be an integer, found {count_tok!r}") from None
        channels = tuple(self._next("a channel name") for _ in range(count))
        bad = [c for c in channels if c not in _POSITION_AXES and c not in _ROTATION_AXES]
        if bad:
            raise InputError(f"{where}: unknown channel {bad[0]!r} in joint {name!r} "
                             "(expected Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation)")
        if len(set(channels)) != len(channels):
            raise InputError(f"{where}: joint {name!r} repeats a channel: {' '.join(channels)}")
        if any(j.name == name for j in self.joints):
            raise InputError(f"{where}: joint name {name!r} is used twice")
        me = len(self.joints)
        self.joints.append(BvhJoint(name, parent, offset, channels, self.n_channels))
        self.n_channels += count
        while True:
            where = self._where()
            tok = self._next("'}'")
            if tok == "JOINT":
                self._joint(parent=me)
            elif tok == "End":
                self._expect("Site")
                self._expect("{")
                self._expect("OFFSET")
                end_offset = self._floats(3, "End Site OFFSET")
                self._expect("}")
                self.joints.append(BvhJoint(name + END_SITE_SUFFIX, me, end_offset, (), self.n_channels, True))
            elif tok == "}":
                return
            else:
                raise InputError(f"{where}: expected JOINT, End Site or '}}' in joint {name!r}, found {tok!r}")


def _parse_motion(lines, motion_line: int, n_channels: int, source):
    i = motion_line  # 0-based index of the line after MOTION
    header = []
    while i < len(lines) and len(header) < 2:
        if lines[i].strip():
            header.append((i + 1, lines[i].split()))
        i += 1
    if len(header) < 2:
        raise InputError(f"{source}: MOTION section needs 'Frames:' and 'Frame Time:' lines")
    (ln_f, frames_tok), (ln_t, time_tok) = header
    if len(frames_tok) != 2 or frames_tok[0] != "Frames:":
        raise InputError(f"{source}, line {ln_f}: expected 'Frames: N', found {' '.join(frames_tok)!r}")
    try:
        n_frames = int(frames_tok[1])
    except ValueError:
        n_frames = -1
    if n_frames < 0:
        raise InputError(f"{source}, line {ln_f}: frame count must be a non-negative integer, found {frames_tok[1]!r}")
    if len(time_tok) != 3 or time_tok[:2] != ["Frame", "Time:"]:
        raise InputError(f"{source}, line {ln_t}: expected 'Frame Time: SECONDS', found {' '.join(time_tok)!r}")
    try:
        frame_time = float(time_tok[2])
    except ValueError:
        frame_time = float("nan")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise InputError(f"{source}, line {ln_t}: Frame Time must be a positive number of seconds, found {time_tok[2]!r}")

    body = lines[i:]
    # Fast path: all numbers at once; on any mismatch, find the offending line for the message.
    try:
        values = np.array(" ".join(body).split(), dtype=float)
    except ValueError:
        values = None
    if values is not None and values.size == n_frames * n_channels and np.all(np.isfinite(values)):
        return values.reshape(n_frames, n_channels), frame_time
    frame = 0
    for k, line in enumerate(body):
        parts = line.split()
        if not parts:
            continue
        ln = i + k + 1
        if frame >= n_frames:
            raise InputError(f"{source}, line {ln}: more frame lines than the {n_frames} declared by 'Frames:'")
        if len(parts) != n_channels:
            raise InputError(f"{source}, line {ln}: frame {frame} has {len(parts)} values, "
                             f"expected {n_channels} (one per channel)")
        try:
            row = np.array(parts, dtype=float)
        except ValueError:
            bad = next(p for p in parts if not _is_float(p))
            raise InputError(f"{source}, line {ln}: frame {frame} has a non-numeric value {bad!r}") from None
        if not np.all(np.isfinite(row)):
            raise InputError(f"{source}, line {ln}: frame {frame} has a non-finite value")
        frame += 1
    raise InputError(f"{source}: 'Frames:' declares {n_frames} frames but the file has {frame}")


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def local_transforms(clip: BvhClip, frames=None) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's rotation and translation relative to its parent.

    Parameters
    ----------
    clip : BvhClip
    frames : None (all), a slice, or an index array into the clip's frames

    Returns
    -------
    R_local : array, shape (N, J, 3, 3): rotation of joint frame in parent frame
    t_local : array, shape (N, J, 3), file units: joint origin in parent frame
    """
    motion = clip.motion if frames is None else clip.motion[frames]
    if motion.ndim == 1:
        motion = motion[None]
    n, nj = motion.shape[0], len(clip.joints)
    R = np.broadcast_to(np.eye(3), (n, nj, 3, 3)).copy()
    t = np.broadcast_to(np.stack([j.offset for j in clip.joints]), (n, nj, 3)).copy()
    for k, joint in enumerate(clip.joints):
        order, cols = "", []
        for c, name in enumerate(joint.channels):
            col = joint.channel_start + c
            if name in _POSITION_AXES:
                t[:, k, _POSITION_AXES[name]] = motion[:, col]
            else:
                order += _ROTATION_AXES[name]
                cols.append(col)
        if order:
            # Intrinsic rotations in channel order: R = R_first @ R_second @ R_third
            # (scipy's upper-case from_euler convention; composed here because
            # from_euler costs about 2 us per rotation, 0.2 s on a 2752-frame clip).
            Rk = _axis_rotation(order[0], motion[:, cols[0]])
            for axis, col in zip(order[1:], cols[1:]):
                Rk = Rk @ _axis_rotation(axis, motion[:, col])
            R[:, k] = Rk
    return R, t


def _axis_rotation(axis: str, angle_deg: np.ndarray) -> np.ndarray:
    """Shape (N, 3, 3): right-handed rotations about X, Y or Z by angles in degrees."""
    a = np.radians(angle_deg)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    m = 3 - i - j
    out[..., m, m] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def forward_kinematics(clip: BvhClip, frames=None) -> tuple[np.ndarray, np.ndarray]:
    """World rotation and position of every joint (End Sites included) in every frame.

    Parameters
    ----------
    clip : BvhClip
    frames : None (all), a slice, or an index array

    Returns
    -------
    R_world : array, shape (N, J, 3, 3): joint frame -> world (file's world frame)
    p_world : array, shape (N, J, 3), file units, world frame
    """
    R_local, t_local = local_transforms(clip, frames)
    R_world = np.empty_like(R_local)
    p_world = np.empty_like(t_local)
    for k, joint in enumerate(clip.joints):
        p = joint.parent
        if p < 0:
            R_world[:, k] = R_local[:, k]
            p_world[:, k] = t_local[:, k]
        else:
            R_world[:, k] = R_world[:, p] @ R_local[:, k]
            p_world[:, k] = p_world[:, p] + np.einsum("nij,nj->ni", R_world[:, p], t_local[:, k])
    return R_world, p_world


def rest_positions(clip: BvhClip) -> np.ndarray:
    """Shape (J, 3), file units: the rest pose the OFFSETs define (no
    rotation, no position channels applied; the root at its OFFSET)."""
    out = np.zeros((len(clip.joints), 3))
    for k, joint in enumerate(clip.joints):
        if joint.parent >= 0:
            out[k] = out[joint.parent] + joint.offset
        else:
            out[k] = joint.offset
    return out
