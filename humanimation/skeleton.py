"""The 16-joint skeleton as data: names, parent tree, bone lengths.

Everything that walks the skeleton (lifting, refinement, rendering,
export) walks :data:`PARENTS` / :data:`EXPANSION_ORDER`; nothing else
hard-codes the tree.

Joint definitions (where each point sits on the body) are on
``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .checks import is_finite_number
from .errors import InputError

#: Canonical joint names, in the order of every ``(..., 16, ...)`` array.
JOINT_NAMES: tuple[str, ...] = (
    "head", "neck", "chest", "abdomen",
    "right_shoulder", "right_elbow", "right_wrist",
    "left_shoulder", "left_elbow", "left_wrist",
    "right_hip", "right_knee", "right_ankle",
    "left_hip", "left_knee", "left_ankle",
)
NUM_JOINTS = len(JOINT_NAMES)
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}

_PARENT_NAMES = {
    "head": "neck", "neck": "chest", "chest": None, "abdomen": "chest",
    "right_shoulder": "chest", "right_elbow": "right_shoulder", "right_wrist": "right_elbow",
    "left_shoulder": "chest", "left_elbow": "left_shoulder", "left_wrist": "left_elbow",
    "right_hip": "abdomen", "right_knee": "right_hip", "right_ankle": "right_knee",
    "left_hip": "abdomen", "left_knee": "left_hip", "left_ankle": "left_knee",
}

#: ``PARENTS[j]`` is the index of joint j's parent; -1 for the root (chest).
PARENTS: tuple[int, ...] = tuple(
    -1 if _PARENT_NAMES[n] is None else JOINT_INDEX[_PARENT_NAMES[n]] for n in JOINT_NAMES
)
ROOT = JOINT_INDEX["chest"]


def _root_first() -> tuple[int, ...]:
    order = [ROOT]
    for j in order:
        order.extend(c for c in range(NUM_JOINTS) if PARENTS[c] == j)
    return tuple(order)


#: Every joint, each after its parent: the root, its children, theirs (breadth first).
ROOT_FIRST: tuple[int, ...] = _root_first()

#: The key triangle (paper sec. 3.1): right shoulder, left shoulder, chest.
KEY_JOINTS: tuple[int, int, int] = (
    JOINT_INDEX["right_shoulder"], JOINT_INDEX["left_shoulder"], JOINT_INDEX["chest"],
)
#: The triangle's extra edge, not in the parent tree.
KEY_EDGE: tuple[int, int] = (JOINT_INDEX["right_shoulder"], JOINT_INDEX["left_shoulder"])

#: Order in which joints are lifted after the key triangle: the paper's
#: Fig. 4 (arms from the shoulders, neck and head, then trunk and legs).
#: Every joint's parent comes before it.
EXPANSION_ORDER: tuple[int, ...] = tuple(JOINT_INDEX[n] for n in (
    "right_elbow", "right_wrist",
    "left_elbow", "left_wrist",
    "neck", "head",
    "abdomen", "right_hip", "right_knee", "right_ankle",
    "left_hip", "left_knee", "left_ankle",
))

#: The parts that come in left/right pairs, each after the one above it.
MIRROR_PARTS: tuple[str, ...] = ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")
#: Left/right joint pairs (right index, left index), in :data:`MIRROR_PARTS`' order.
MIRROR_PAIRS: tuple[tuple[int, int], ...] = tuple(
    (JOINT_INDEX["right_" + p], JOINT_INDEX["left_" + p]) for p in MIRROR_PARTS
)
#: Each paired joint's mirror joint (right <-> left).
MIRROR_OF: dict[int, int] = {**{r: l for r, l in MIRROR_PAIRS}, **{l: r for r, l in MIRROR_PAIRS}}


def bone_key(parent: int | str, child: int | str) -> str:
    """The ``"parent-child"`` key of a bone, in canonical names."""
    p = JOINT_NAMES[parent] if isinstance(parent, (int, np.integer)) else parent
    c = JOINT_NAMES[child] if isinstance(child, (int, np.integer)) else child
    return f"{p}-{c}"


#: Every bone with a length: the 15 tree bones (parent, child) and the key edge.
BONES: tuple[tuple[int, int], ...] = tuple(
    (PARENTS[j], j) for j in range(NUM_JOINTS) if PARENTS[j] >= 0
) + (KEY_EDGE,)
BONE_KEYS: tuple[str, ...] = tuple(bone_key(p, c) for p, c in BONES)
#: The key triangle's three sides, as bone keys (both ends in :data:`KEY_JOINTS`).
KEY_SIDES: tuple[str, ...] = tuple(k for (p, c), k in zip(BONES, BONE_KEYS) if p in KEY_JOINTS and c in KEY_JOINTS)
#: The limb bones (parent, child): upper arms, forearms, thighs, shanks, each upper
#: bone before the lower one of its limb (right arm, left arm, right leg, left leg).
LIMB_BONES: tuple[tuple[int, int], ...] = tuple(
    (p, c) for p, c in BONES[:-1] if JOINT_NAMES[c].rsplit("_", 1)[-1] in ("elbow", "wrist", "knee", "ankle"))

# Segment lengths as fractions of standing height H.
# Limb segments: Winter, D. A. (2009) Biomechanics and Motor Control of Human
# Movement, 4th ed., Fig. 4.1 (after Drillis & Contini 1966); thigh and shank
# joint-centre values from de Leva (1996), J. Biomech. 29(9):1223-1230,
# doi:10.1016/0021-9290(95)00178-6.  Trunk points (chest, abdomen) are this
# project's definitions (docs/conventions.md), derived from the same table.
_SHOULDER_WIDTH = 0.259 * 0.85   # Winter's biacromial 0.259 H; joint centres ~15% inside
_CHEST_DROP = 0.5 * _SHOULDER_WIDTH  # chest sits this far below the shoulder line
_HIP_WIDTH = 0.11                # hip joint centres (surface breadth ~0.19 H)
_PELVIS_RISE = 0.06              # abdomen (pelvis centre) above the hip-joint line
_SHOULDER_TO_HIP = 0.288         # shoulder level to hip level (Winter)
#: Height of the head joint (head centre, midway between chin 0.870 H and
#: vertex 1.0 H) above the ankle joint (0.039 H, Winter), as a fraction of the
#: standing height: a standing pose's head-to-ankle distance / this = its height.
HEAD_ABOVE_ANKLE_FRACTION = (0.870 + 1.0) / 2 - 0.039

HEIGHT_FRACTIONS: dict[str, float] = {
    "chest-neck": _CHEST_DROP,
    "neck-head": 0.117,          # shoulder level 0.818 H to head centre (0.870+1.0)/2 H
    "chest-abdomen": _SHOULDER_TO_HIP - _CHEST_DROP - _PELVIS_RISE,
    "chest-right_shoulder": float(np.hypot(_SHOULDER_WIDTH / 2, _CHEST_DROP)),
    "chest-left_shoulder": float(np.hypot(_SHOULDER_WIDTH / 2, _CHEST_DROP)),
    "right_shoulder-right_elbow": 0.186,
    "left_shoulder-left_elbow": 0.186,
    "right_elbow-right_wrist": 0.146,
    "left_elbow-left_wrist": 0.146,
    "abdomen-right_hip": float(np.hypot(_HIP_WIDTH / 2, _PELVIS_RISE)),
    "abdomen-left_hip": float(np.hypot(_HIP_WIDTH / 2, _PELVIS_RISE)),
    "right_hip-right_knee": 0.2425,
    "left_hip-left_knee": 0.2425,
    "right_knee-right_ankle": 0.2493,
    "left_knee-left_ankle": 0.2493,
    "right_shoulder-left_shoulder": _SHOULDER_WIDTH,
}


@dataclass(frozen=True)
class Skeleton:
    """Bone lengths of one person.

    Attributes
    ----------
    bone_lengths_m : dict[str, float]
        Length in metres of every bone in :data:`BONE_KEYS` ("parent-child",
        canonical names), including the key edge right_shoulder-left_shoulder.
    """

    bone_lengths_m: dict[str, float] = field(default_factory=dict)

    def __post_init__(self):
        missing = [k for k in BONE_KEYS if k not in self.bone_lengths_m]
        if missing:
            raise InputError(f"skeleton lacks bone lengths for: {', '.join(missing)}")
        unknown = [k for k in self.bone_lengths_m if k not in BONE_KEYS]
        if unknown:
            raise InputError(
                f"skeleton has unknown bones: {', '.join(unknown)} "
                f"(expected 'parent-child' keys such as {BONE_KEYS[0]!r})")
        for k, v in self.bone_lengths_m.items():
            if not (isinstance(v, (int, float)) and is_finite_number(v) and v > 0):
                raise InputError(f"bone length {k!r} must be a positive number of metres, got {v!r}")

    @classmethod
    def from_height(cls, height_m: float) -> "Skeleton":
        """Default proportions (:data:`HEIGHT_FRACTIONS`) scaled to a standing height in metres."""
        if not (isinstance(height_m, (int, float)) and is_finite_number(height_m)
                and height_m > 0):
            raise InputError(f"height must be a positive number of metres, got {height_m!r}")
        return cls({k: f * float(height_m) for k, f in HEIGHT_FRACTIONS.items()})

    def length(self, parent: int, child: int) -> float:
        """Length in metres of the bone parent-child (either order for the key edge)."""
        key = bone_key(parent, child)
        if key not in self.bone_lengths_m:
            key = bone_key(child, parent)
        return self.bone_lengths_m[key]

    def parent_lengths(self) -> np.ndarray:
        """Shape (16,), metres: length of each joint's bone to its parent (NaN for the root)."""
        out = np.full(NUM_JOINTS, np.nan)
        for j, p in enumerate(PARENTS):
            if p >= 0:
                out[j] = self.length(p, j)
        return out

    def key_triangle_m(self) -> tuple[float, float, float]:
        """Side lengths in metres: (rs-ls, ls-chest, chest-rs)."""
        rs, ls, ch = KEY_JOINTS
        return self.length(rs, ls), self.length(ch, ls), self.length(ch, rs)

    def scaled(self, factor: float) -> "Skeleton":
        return Skeleton({k: v * factor for k, v in self.bone_lengths_m.items()})


def bone_lengths_from_joints(joints: np.ndarray) -> dict[str, float]:
    """Median bone lengths of a joint sequence.

    Parameters
    ----------
    joints : array, shape (N, 16, 3), metres, any frame
        NaN rows are ignored.

    Returns
    -------
    dict[str, float]: "parent-child" -> median length in metres over frames.
    """
    joints = np.asarray(joints, dtype=float)
    out = {}
    for (p, c), key in zip(BONES, BONE_KEYS):
        d = np.linalg.norm(joints[:, c] - joints[:, p], axis=-1)
        out[key] = float(np.nanmedian(d))
    return out
