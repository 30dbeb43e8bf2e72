"""From a BVH rig's joints to the project's 16 canonical joints, in metres.

Each supported rig naming is one explicit :class:`RigMapping` (see
:data:`RIGS`); docs/mocap.md defines every canonical joint on the rigs.
In short:

- shoulders, elbows, wrists, hips, knees, ankles: the rig's arm, forearm,
  hand, upleg, leg and foot joints (each is the joint's origin, i.e. the
  joint centre);
- head: the rig's head joint; neck: the rig's neck *base* joint (where the
  neck leaves the upper spine);
- abdomen: the pelvis centre, the root (Hips) position;
- chest: a point rigidly attached to the upper-spine joint the clavicles and
  neck hang from (the *chest anchor*), placed in that joint's frame below the
  rest-pose midpoint of the shoulders by :data:`CHEST_DROP_FRACTION` x the
  rest-pose shoulder width, along the rest-pose direction from the anchor to
  the root (the spine's downward direction).

Units: CMU's conversions are in CMU units (1/0.45 inch = 0.0254/0.45 m).
:func:`detect_unit_m` picks the file unit from the rig's size: the one unit
in :data:`UNIT_CANDIDATES_M` under which the rest-pose leg (hip to knee to
ankle) is an adult's 0.6-1.1 m.  (The shared 131 clip, described as metres,
is in CMU units too: its rest-pose thigh is 7.3 units long.)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..errors import InputError
from ..skeleton import HEAD_ABOVE_ANKLE_FRACTION, JOINT_INDEX, JOINT_NAMES, NUM_JOINTS


class KinematicClip(Protocol):
    """What the mapping needs of a clip: :class:`~humanimation.mocap.bvh.BvhClip`
    and :class:`~humanimation.mocap.asf.AsfAmcClip` both provide it."""

    path: str | None

    @property
    def names(self) -> tuple[str, ...]: ...

    @property
    def fps(self) -> float: ...

    def index(self, name: str) -> int: ...

    def rest_positions(self) -> np.ndarray:
        """Shape (J, 3), file units: the rest pose (all rotations zero), joint frames parallel to the world."""

    def forward_kinematics(self, frames=None) -> tuple[np.ndarray, np.ndarray]:
        """(R_world (N, J, 3, 3), p_world (N, J, 3) file units) of every joint."""


#: Metres per CMU unit: the CMU database's length unit is 1/0.45 inch.
CMU_UNIT_M = 0.0254 / 0.45

#: Units a BVH file may be written in, metres per file unit.  Consecutive
#: candidates differ by a factor of more than 1.8 = 1.1 / 0.6, so at most
#: one puts the rest-pose leg into :data:`LEG_LENGTH_RANGE_M`.
UNIT_CANDIDATES_M: dict[str, float] = {
    "metre": 1.0,
    "CMU unit (1/0.45 inch)": CMU_UNIT_M,
    "inch": 0.0254,
    "centimetre": 0.01,
    "millimetre": 0.001,
}

#: Plausible adult rest-pose leg length (hip-knee plus knee-ankle), metres.
LEG_LENGTH_RANGE_M = (0.6, 1.1)

#: Chest sits this many rest-pose shoulder widths below the shoulder midpoint,
#: which makes the key triangle near right-angled isosceles (sides w, 0.71 w, 0.71 w).
CHEST_DROP_FRACTION = 0.5

#: Canonical joints read directly from a rig joint (all but chest).
DIRECT_JOINTS: tuple[str, ...] = tuple(n for n in JOINT_NAMES if n != "chest")


@dataclass(frozen=True)
class RigMapping:
    """How one rig naming maps onto the 16 canonical joints.

    Attributes
    ----------
    name : short identifier ("cmu_motionbuilder", ...)
    description : where this naming comes from
    joints : canonical name -> rig joint name, for the 15 canonical joints
        other than chest (abdomen maps to the root)
    chest_anchor : the upper-spine joint the clavicles and neck hang from
    signature : further rig joints that tell this naming apart from others
        that map the same way (not required)
    toes : (right toe, left toe) rig joints, used only to check facing
    """

    name: str
    description: str
    joints: dict[str, str]
    chest_anchor: str
    signature: tuple[str, ...] = ()
    toes: tuple[str, str] | None = None

    def required(self) -> tuple[str, ...]:
        """The rig joints this mapping reads (the 15 direct joints and the chest anchor)."""
        return tuple(dict.fromkeys([*(self.joints[n] for n in DIRECT_JOINTS), self.chest_anchor]))


def _limbs(arm: str, forearm: str, hand: str, upleg: str, leg: str, foot: str) -> dict[str, str]:
    """Canonical limb joints from rig name patterns with ``{side}`` = Left/Right."""
    out = {}
    for side, rig_side in (("right", "Right"), ("left", "Left")):
        out.update({
            f"{side}_shoulder": arm.format(side=rig_side), f"{side}_elbow": forearm.format(side=rig_side),
            f"{side}_wrist": hand.format(side=rig_side), f"{side}_hip": upleg.format(side=rig_side),
            f"{side}_knee": leg.format(side=rig_side), f"{side}_ankle": foot.format(side=rig_side),
        })
    return out


#: The rig namings we know, tried in this order.
RIGS: tuple[RigMapping, ...] = (
    RigMapping(
        name="cmu_motionbuilder",
        description="CMU BVH conversion, MotionBuilder-friendly naming (cmu_02_01, cmu_05_06): "
                    "Hips, LowerBack, Spine, Spine1, Neck, Neck1, Head; LeftShoulder (clavicle), "
                    "LeftArm, LeftForeArm, LeftHand, LeftHandIndex1; LeftUpLeg, LeftLeg, LeftFoot",
        joints={"head": "Head", "neck": "Neck", "abdomen": "Hips",
                **_limbs("{side}Arm", "{side}ForeArm", "{side}Hand", "{side}UpLeg", "{side}Leg", "{side}Foot")},
        chest_anchor="Spine1",
        signature=("LeftHandIndex1", "RightHandIndex1"),
        toes=("RightToeBase", "LeftToeBase"),
    ),
    RigMapping(
        name="cmu_original",
        description="CMU BVH conversion, older naming (cmu_01_01 via assimp): as MotionBuilder's "
                    "but the finger joints are LFingers/RFingers and the End Sites carry lengths",
        joints={"head": "Head", "neck": "Neck", "abdomen": "Hips",
                **_limbs("{side}Arm", "{side}ForeArm", "{side}Hand", "{side}UpLeg", "{side}Leg", "{side}Foot")},
        chest_anchor="Spine1",
        signature=("LFingers", "RFingers", "LeftFingerBase"),
        toes=("RightToeBase", "LeftToeBase"),
    ),
    RigMapping(
        name="cmu_3dsmax",
        description="CMU BVH conversion, 3ds Max naming (cmu_131): Hips, lowerback, Chest, Chest2, "
                    "lowerneck, Neck, Head; LeftCollar (clavicle), LeftShoulder (= arm), LeftElbow, "
                    "LeftWrist; LeftHip, LeftKnee, LeftAnkle",
        joints={"head": "Head", "neck": "lowerneck", "abdomen": "Hips",
                **_limbs("{side}Shoulder", "{side}Elbow", "{side}Wrist", "{side}Hip", "{side}Knee", "{side}Ankle")},
        chest_anchor="Chest2",
        signature=("LeftCollar", "RightCollar"),
        toes=("RightToe", "LeftToe"),
    ),
    RigMapping(
        name="cmu_asf",
        description="CMU's native ASF/AMC skeleton (humanimation.mocap.asf): each joint is the end of "
                    "the bone named: thorax = neck base, upperneck = head joint, lclavicle = shoulder, "
                    "lhumerus = elbow, lradius = wrist, lhipjoint = hip, lfemur = knee, ltibia = ankle",
        joints={"head": "upperneck", "neck": "thorax", "abdomen": "root",
                **{f"{side}_{joint}": f"{side[0]}{bone}" for side in ("right", "left")
                   for joint, bone in (("shoulder", "clavicle"), ("elbow", "humerus"), ("wrist", "radius"),
                                       ("hip", "hipjoint"), ("knee", "femur"), ("ankle", "tibia"))}},
        chest_anchor="thorax",
        signature=("lowerneck", "upperback"),
        toes=("rfoot", "lfoot"),
    ),
)


def detect_rig(names, *, source: str = "BVH file") -> RigMapping:
    """The rig naming of a list of joint names.

    Among the rigs of :data:`RIGS` whose :meth:`~RigMapping.required` joints
    are all present, the first whose ``signature`` joints are present too,
    else the first of them (namings that map the same way, such as
    cmu_motionbuilder and cmu_original, differ only in their signatures).

    Raises
    ------
    InputError
        No known naming fits; the message lists, per known rig, the joints it
        needs and which of them are missing.
    """
    have = set(names)
    fitting = [rig for rig in RIGS if have.issuperset(rig.required())]
    for rig in fitting:
        if have.issuperset(rig.signature):
            return rig
    if fitting:
        return fitting[0]
    lines = []
    for rig in RIGS:
        missing = [n for n in rig.required() if n not in have]
        lines.append(f"  {rig.name} needs {', '.join(rig.required())} (missing: {', '.join(missing)})")
    raise InputError(f"{source}: unknown rig naming; the known namings are:\n" + "\n".join(lines))


def get_rig(name: str) -> RigMapping:
    """A rig of :data:`RIGS` by its name."""
    for rig in RIGS:
        if rig.name == name:
            return rig
    raise InputError(f"unknown rig {name!r} (known: {', '.join(r.name for r in RIGS)})")


def leg_length_units(clip: KinematicClip, rig: RigMapping) -> float:
    """Mean rest-pose leg length (hip-knee + knee-ankle, both sides), file units."""
    rest = clip.rest_positions()
    total = 0.0
    for side in ("right", "left"):
        hip, knee, ankle = (rest[clip.index(rig.joints[f"{side}_{j}"])] for j in ("hip", "knee", "ankle"))
        total += np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee)
    return total / 2


def detect_unit_m(clip: KinematicClip, rig: RigMapping) -> tuple[float, str]:
    """Metres per file unit, from the rig's size.

    Returns
    -------
    (unit_m, unit_name) : the one candidate of :data:`UNIT_CANDIDATES_M` under
        which the rest-pose leg length lies in :data:`LEG_LENGTH_RANGE_M`.

    Raises
    ------
    InputError
        No candidate fits (the message gives the leg length in file units).
    """
    leg = leg_length_units(clip, rig)
    lo, hi = LEG_LENGTH_RANGE_M
    for name, unit in UNIT_CANDIDATES_M.items():
        if lo <= leg * unit <= hi:
            return unit, name
    raise InputError(
        f"{clip.path or 'BVH clip'}: cannot tell the length unit: the rest-pose leg is {leg:.4g} file units, "
        f"which is no adult leg ({lo}-{hi} m) in any of {', '.join(UNIT_CANDIDATES_M)}; give the unit explicitly")


def chest_local(clip: KinematicClip, rig: RigMapping) -> np.ndarray:
    """Shape (3,), file units: the chest point in the chest anchor's joint frame.

    In the rest pose (all rotations zero) every joint frame is parallel to
    the world, so the offset is built there: shoulder midpoint m, shoulder
    width w, unit direction d from the anchor to the root;
    ``chest = m + CHEST_DROP_FRACTION * w * d``, relative to the anchor.
    """
    rest = clip.rest_positions()
    anchor = rest[clip.index(rig.chest_anchor)]
    rs = rest[clip.index(rig.joints["right_shoulder"])]
    ls = rest[clip.index(rig.joints["left_shoulder"])]
    root = rest[0]
    down = root - anchor
    norm = np.linalg.norm(down)
    if norm == 0:
        raise InputError(f"{clip.path or 'BVH clip'}: chest anchor {rig.chest_anchor!r} sits on the root; "
                         "the spine has no downward direction")
    width = np.linalg.norm(ls - rs)
    return (rs + ls) / 2 + CHEST_DROP_FRACTION * width * down / norm - anchor


@dataclass(frozen=True)
class MappedClip:
    """A BVH clip's motion on the 16 canonical joints.

    Attributes
    ----------
    joints_world : array, shape (N, 16, 3), metres, the file's world frame (Y up for CMU)
    fps : frames per second
    rig : the mapping used
    unit_m : metres per file unit
    unit_name : which unit that is (or "given")
    standing_height_m : the subject's standing height from the rest pose
        (:func:`standing_height_m`), metres
    """

    joints_world: np.ndarray
    fps: float
    rig: RigMapping
    unit_m: float
    unit_name: str
    standing_height_m: float


def map_clip(clip: KinematicClip, *, rig: RigMapping | None = None, unit_m: float | None = None,
             unit_name: str = "given", frames=None) -> MappedClip:
    """The 16 canonical joints of every frame, in metres.

    Parameters
    ----------
    clip : BvhClip or AsfAmcClip
    rig : the mapping; None detects it from the joint names (:func:`detect_rig`),
        else, for an unknown naming, finds the joints by name and hierarchy
        (:func:`humanimation.mocap.generic_rig.generic_rig`)
    unit_m : metres per file unit; None detects it (:func:`detect_unit_m`)
    unit_name : what to call a given ``unit_m`` in the result
    frames : None (all), a slice or an index array

    Returns
    -------
    MappedClip
    """
    source = clip.path or "mocap clip"
    if rig is None:
        rig = _detect_or_find(clip, source)
    if unit_m is None:
        unit_m, unit_name = detect_unit_m(clip, rig)
    else:
        if not (isinstance(unit_m, (int, float)) and np.isfinite(unit_m) and unit_m > 0):
            raise InputError(f"unit must be a positive number of metres per file unit, got {unit_m!r}")
    R_world, p_world = clip.forward_kinematics(frames)
    out = np.empty((p_world.shape[0], NUM_JOINTS, 3))
    for name in DIRECT_JOINTS:
        out[:, JOINT_INDEX[name]] = p_world[:, clip.index(rig.joints[name])]
    a = clip.index(rig.chest_anchor)
    out[:, JOINT_INDEX["chest"]] = p_world[:, a] + R_world[:, a] @ chest_local(clip, rig)
    return MappedClip(out * unit_m, clip.fps, rig, float(unit_m), unit_name,
                      standing_height_m(clip, rig, float(unit_m)))


def standing_height_m(clip: KinematicClip, rig: RigMapping, unit_m: float) -> float:
    """The subject's standing height, metres, from the rig's rest pose (standing
    upright, Y up, as BVH and ASF rest poses are): the head joint's height above
    the mean of the ankles divided by :data:`~humanimation.skeleton.HEAD_ABOVE_ANKLE_FRACTION`.

    What a user would give as "the person's height"; unlike a height read off
    the motion it is the same for every clip of one rig, crouching or not.
    """
    rest = clip.rest_positions()
    head = rest[clip.index(rig.joints["head"]), 1]
    ankles = np.mean([rest[clip.index(rig.joints[f"{s}_ankle"]), 1] for s in ("right", "left")])
    return float((head - ankles) * unit_m / HEAD_ABOVE_ANKLE_FRACTION)


def _detect_or_find(clip: KinematicClip, source: str) -> RigMapping:
    """A known naming (:func:`detect_rig`), else one found by :func:`~.generic_rig.generic_rig`."""
    try:
        return detect_rig(clip.names, source=source)
    except InputError as known:
        hierarchy = getattr(clip, "joints", None)
        if hierarchy is None:
            raise
        from .generic_rig import generic_rig
        try:
            return generic_rig(clip.names, [j.parent for j in hierarchy], source=source,
                               end_sites=[j.is_end_site for j in hierarchy])
        except InputError as found:
            raise InputError(f"{known}\nand finding the joints by name and hierarchy failed: "
                             f"{str(found).removeprefix(source + ': ')}") from None


def toes_world(clip: KinematicClip, rig: RigMapping, unit_m: float, frames=None) -> np.ndarray:
    """Shape (N, 2, 3), metres, world: the rig's (right, left) toe joints
    (not canonical joints; used to check which way the subject faces)."""
    if rig.toes is None:
        raise InputError(f"rig {rig.name} names no toe joints")
    _, p_world = clip.forward_kinematics(frames)
    return p_world[:, [clip.index(t) for t in rig.toes]] * unit_m
