"""A rig mapping for BVH namings not in :data:`~humanimation.mocap.rigs.RIGS`, from names and structure.

Mocap from other sources (Mixamo's ``mixamorig:LeftForeArm``, game rigs'
``lowerarm_l``, ``Thigh.R``, ``LElbow``) names the same joints differently.
:func:`generic_rig` finds them by the same definitions as the explicit
mappings (docs/mocap.md, "The 16 joints on a rig"), reading names only
where the anatomy is unambiguous and the hierarchy elsewhere:

- elbow, wrist, knee, ankle, head, neck: by name (after dropping any
  ``namespace:`` prefix, case, separators and a left/right marker), from the
  word lists below;
- shoulder = the elbow joint's parent, hip = the knee joint's parent (so a
  rig's "Shoulder" that is a clavicle is never taken for the arm);
- neck = the neck joint nearest the root on the path to the head (the neck
  base); abdomen = the root (the pelvis centre, as on every CMU rig);
- chest anchor = the deepest joint that both shoulders and the neck hang
  from (the upper-spine joint the clavicles and neck leave).

Anything missing or ambiguous (two joints for one role) is an
:class:`~humanimation.errors.InputError` naming what was found.
"""

from __future__ import annotations

import re

from ..errors import InputError
from .rigs import RigMapping

#: Words (after normalisation) that name each limb joint.
ELBOW_WORDS = ("forearm", "lowerarm", "elbow", "radius", "ulna")
WRIST_WORDS = ("hand", "wrist")
KNEE_WORDS = ("leg", "lowerleg", "shin", "calf", "knee", "crus", "tibia")
ANKLE_WORDS = ("foot", "ankle")
TOE_WORDS = ("toe", "toebase", "toes", "ball")
HEAD_WORDS = ("head",)

_SIDE_WORDS = {"left": "left", "right": "right", "l": "left", "r": "right"}


def _normalise(name: str) -> str:
    """Lower case, namespace and separators removed: ``mixamorig:Left_Fore-Arm`` -> ``leftforearm``."""
    return re.sub(r"[\s_.\-]", "", name.rsplit(":", 1)[-1].rsplit("|", 1)[-1]).lower()


def split_side(name: str) -> tuple[str | None, str]:
    """(side or None, base word) of a joint name.

    Left/Right as a prefix or suffix word (``LeftArm``, ``arm_left``), or a
    single L/R letter set off by case or a separator (``LElbow``,
    ``lowerarm_l``, ``Thigh.R``, ``l_knee``).
    """
    raw = name.rsplit(":", 1)[-1].rsplit("|", 1)[-1]
    norm = _normalise(raw)
    for word in ("left", "right"):
        if norm.startswith(word) and len(norm) > len(word):
            return word, norm[len(word):]
        if norm.endswith(word) and len(norm) > len(word):
            return word, norm[:-len(word)]
    m = re.fullmatch(r"([LRlr])(?:[\s_.\-]+|(?=[A-Z]))(.+)", raw)
    if m:
        return _SIDE_WORDS[m.group(1).lower()], _normalise(m.group(2))
    m = re.fullmatch(r"(.+?)[\s_.\-]+([LRlr])", raw)
    if m:
        return _SIDE_WORDS[m.group(2).lower()], _normalise(m.group(1))
    return None, norm


def _one(found: list[int], what: str, names, source: str) -> int:
    if len(found) != 1:
        listed = ", ".join(names[i] for i in found) or "none"
        raise InputError(f"{source}: cannot tell the {what} joint from the names ({listed})")
    return found[0]


def _ancestors(i: int, parents) -> list[int]:
    """i, its parent, ..., the root."""
    out = []
    while i >= 0:
        out.append(i)
        i = parents[i]
    return out


def generic_rig(names, parents, *, source: str = "BVH file", end_sites=None) -> RigMapping:
    """A :class:`RigMapping` for an unknown naming.

    Parameters
    ----------
    names : joint names, hierarchy order (parents before children)
    parents : parent index of each joint, -1 for the root
    end_sites : optional bool per joint, True for BVH End Sites (never mapped)

    Raises
    ------
    InputError
        A joint is missing or named twice (the message says which).
    """
    names = list(names)
    skip = set() if end_sites is None else {i for i, e in enumerate(end_sites) if e}
    parsed = [split_side(n) if i not in skip else (None, "") for i, n in enumerate(names)]

    def find(words, side):
        return [i for i, (s, base) in enumerate(parsed) if s == side and base in words]

    joints: dict[str, str] = {}
    index: dict[str, int] = {}
    toes = []
    for side in ("right", "left"):
        for canon, words, parent_canon in (("elbow", ELBOW_WORDS, "shoulder"), ("knee", KNEE_WORDS, "hip")):
            i = _one(find(words, side), f"{side} {canon}", names, source)
            p = parents[i]
            if p < 0:
                raise InputError(f"{source}: the {side} {canon} joint {names[i]!r} is the root")
            index[f"{side}_{canon}"], index[f"{side}_{parent_canon}"] = i, p
        for canon, words, parent_canon in (("wrist", WRIST_WORDS, "elbow"), ("ankle", ANKLE_WORDS, "knee")):
            below = [i for i in find(words, side) if index[f"{side}_{parent_canon}"] in _ancestors(i, parents)]
            index[f"{side}_{canon}"] = _one(below, f"{side} {canon}", names, source)
        toe = [i for i in find(TOE_WORDS, side) if parents[i] == index[f"{side}_ankle"]]
        toes.append(toe[0] if len(toe) == 1 else None)
    head = _one([i for i, (s, base) in enumerate(parsed) if s is None and base in HEAD_WORDS], "head", names, source)
    path_to_head = _ancestors(head, parents)[::-1]                 # root ... head
    necks = [i for i in path_to_head if "neck" in parsed[i][1]]
    if not necks:
        raise InputError(f"{source}: no neck joint between the root and the head {names[head]!r}")
    index["head"], index["neck"] = head, necks[0]
    root = path_to_head[0]
    index["abdomen"] = root
    shared = set(_ancestors(parents[index["neck"]], parents))
    for side in ("right", "left"):
        shared &= set(_ancestors(index[f"{side}_shoulder"], parents))
    anchor = max(shared, key=lambda i: len(_ancestors(i, parents))) if shared else root
    if anchor == root:
        raise InputError(f"{source}: the shoulders and the neck hang from no spine joint above the root")
    for canon, i in index.items():
        joints[canon] = names[i]
    return RigMapping(
        name="generic",
        description="found from the joint names and the hierarchy (humanimation.mocap.generic_rig)",
        joints=joints,
        chest_anchor=names[anchor],
        toes=(names[toes[0]], names[toes[1]]) if None not in toes else None,
    )
