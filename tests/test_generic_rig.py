"""BVH namings we have no table for: joints found by name and hierarchy (mocap/generic_rig.py)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from humanimation.errors import InputError
from humanimation.mocap.bvh import parse_bvh, read_bvh
from humanimation.mocap.generic_rig import generic_rig, split_side
from humanimation.mocap.rigs import detect_rig, map_clip
from humanimation.mocap.synthetic import shared_clip_paths

PROJECT_ROOT = Path(__file__).resolve().parents[1]
CLIPS = {p.name: p for p in shared_clip_paths(PROJECT_ROOT)}
WALK = CLIPS["cmu_02_01_walk.bvh"]

#: The walk's CMU names as an Unreal-mannequin-style game rig names them (clavicle, upperarm,
#: lowerarm, thigh, calf, ball, spine_0N, _l/_r suffixes): nothing here is in rigs.RIGS.
GAME_RIG = {
    "Hips": "pelvis", "LowerBack": "spine_01", "Spine": "spine_02", "Spine1": "spine_03",
    "Neck": "neck_01", "Neck1": "neck_02", "Head": "head",
    **{f"{S}{a}": f"{b}_{s}" for S, s in (("Left", "l"), ("Right", "r")) for a, b in (
        ("Shoulder", "clavicle"), ("Arm", "upperarm"), ("ForeArm", "lowerarm"), ("Hand", "hand"),
        ("FingerBase", "index_01"), ("HandIndex1", "index_02"), ("UpLeg", "thigh"), ("Leg", "calf"),
        ("Foot", "foot"), ("ToeBase", "ball"))},
    "LThumb": "thumb_01_l", "RThumb": "thumb_01_r", "LHipJoint": "hipjoint_l", "RHipJoint": "hipjoint_r",
}


def _renamed(text: str, mapping) -> str:
    """The BVH text with every JOINT/ROOT name replaced through ``mapping`` (a dict or a function)."""
    rename = mapping.get if isinstance(mapping, dict) else mapping
    return re.sub(r"^(\s*(?:ROOT|JOINT)\s+)(\S+)", lambda m: m.group(1) + rename(m.group(2)), text,
                  flags=re.MULTILINE)


@pytest.mark.parametrize("name", sorted(CLIPS))
def test_finds_the_same_joints_as_every_explicit_cmu_mapping(name):
    clip = read_bvh(CLIPS[name])
    known = detect_rig(clip.names)
    found = generic_rig(clip.names, [j.parent for j in clip.joints], end_sites=[j.is_end_site for j in clip.joints])
    assert found.joints == known.joints
    assert found.chest_anchor == known.chest_anchor
    assert found.toes == known.toes


@pytest.mark.parametrize("style", ["mixamo", "game"])
def test_an_unknown_naming_maps_like_the_original(style):
    text = WALK.read_text()
    if style == "mixamo":       # Mixamo's export: the same words as MotionBuilder's, in a namespace
        renamed = _renamed(text, lambda n: f"mixamorig:{n}")
    else:
        renamed = _renamed(text, GAME_RIG)
    clip = parse_bvh(renamed, source=f"{style}.bvh")
    with pytest.raises(InputError, match="unknown rig naming"):
        detect_rig(clip.names, source=f"{style}.bvh")
    mapped = map_clip(clip)
    original = map_clip(read_bvh(WALK))
    assert mapped.rig.name == "generic"
    assert mapped.unit_name == original.unit_name
    np.testing.assert_allclose(mapped.joints_world, original.joints_world, atol=1e-9)
    assert mapped.joints_world.shape == (343, 16, 3)


@pytest.mark.parametrize("raw,expected", [
    ("LeftForeArm", ("left", "forearm")), ("mixamorig:RightHand", ("right", "hand")),
    ("lowerarm_l", ("left", "lowerarm")), ("Thigh.R", ("right", "thigh")), ("LElbow", ("left", "elbow")),
    ("r_knee", ("right", "knee")), ("arm_left", ("left", "arm")), ("Leg", (None, "leg")),
    ("Root", (None, "root")), ("lowerback", (None, "lowerback")), ("Head", (None, "head")),
])
def test_side_and_word_of_a_name(raw, expected):
    assert split_side(raw) == expected


def test_missing_or_doubled_joints_are_named():
    text = WALK.read_text()
    no_elbow = parse_bvh(_renamed(text, lambda n: {"LeftForeArm": "LeftBone7"}.get(n, f"x:{n}")), source="a.bvh")
    with pytest.raises(InputError) as err:
        map_clip(no_elbow)
    assert "unknown rig naming" in str(err.value)
    assert "cannot tell the left elbow joint from the names (none)" in str(err.value)
    two_heads = parse_bvh(_renamed(text, lambda n: {"Neck1": "Head"}.get(n, f"x:{n}")), source="b.bvh")
    with pytest.raises(InputError, match=r"cannot tell the head joint from the names \(Head, x:Head\)"):
        map_clip(two_heads)
