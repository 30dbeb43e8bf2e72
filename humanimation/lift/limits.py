"""Anatomical joint limits used to choose between near and far candidates.

Each limit is a range of a direction angle of one bone in a body frame:

* trunk frame (from the key triangle): ``right`` = left shoulder -> right
  shoulder, ``up`` = chest -> shoulder midpoint made orthogonal to
  ``right``, ``forward = up x right`` (the way the chest faces);
* pelvis frame: ``right`` = left hip -> right hip, ``up`` = hip midpoint ->
  abdomen made orthogonal, ``forward = up x right``.

For a bone direction d (unit), the *sagittal angle* is
``atan2(d . forward, -d . up)``: 0 pointing straight down, positive
forward.  Limits (degrees), rounded from the ranges of motion in
Kapandji, *The Physiology of the Joints* (vols. 2 and 3) and the AAOS
tables, widened so that normal motion never violates them:

============  ======  ================================================
joint         frame   allowed
============  ======  ================================================
neck          trunk   within 45 of ``up``
head          trunk   within 75 of ``up``
abdomen       trunk   sagittal angle of chest->abdomen in [-90, 35]
                      (trunk flexion puts the chest forward of the
                      pelvis); lateral lean within 40
hips          trunk   on their own side: ``d . right`` >= 0.2 (right)
knees         pelvis  thigh sagittal angle in [-40, 140] (extension 40,
                      flexion 140); abduction <= 55, adduction <= 35
ankles        pelvis  knee bends backwards: hyperextension <= 10;
                      a bent knee's bending axis within 60 of the
                      pelvis's left-right axis (a hinge; hip rotation
                      turns it by up to about 45)
elbows        trunk   upper-arm extension (backwards) <= 75 unless the
                      arm is raised above horizontal; across toward the
                      other side only in front of the trunk (behind it,
                      medial and backward components not both beyond
                      sin 20: ``BEHIND_MEDIAL_DEG``)
wrists        trunk   elbow flexion <= 160 (angle between the segments);
                      the hinge bends forwards about ``right``: the
                      other way by at most 15
twist         spine   the hip line turned from the shoulder line about
                      the spine by at most 40 (:func:`twist_violation`,
                      global choices only)
============  ======  ================================================

:func:`violation` returns by how much (radians) a candidate breaks its
joint's limit: 0 inside the range.  :func:`posture_cost` is the soft prior
on top: spine, neck, pelvis and limbs near a standing body's directions, and
the forearm in front of the trunk's frontal plane or not far behind it
(``FOREARM_W``), an upper arm swung back charged more than one raised forward
(``ARM_BACK_SCALE_DEG``).
"""

from __future__ import annotations

import numpy as np

from ..skeleton import JOINT_INDEX as J

_DEG = np.pi / 180

#: How far (degrees) the forearm may bend backwards about the trunk's right
#: axis (measured on the shared mocap: at most 13 degrees).
ELBOW_HYPEREXTENSION_DEG = 15.0
#: How far (degrees) a bent knee's bending axis may turn from the pelvis's
#: left-right axis (hip rotation, +-45, with slack; the shared mocap: within 35 but for a dance).
KNEE_HINGE_DEG = 60.0


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / n


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def cross3(a, b):
    """Cross product of 3-vectors (..., 3), broadcast: numpy's ``np.cross`` without its
    axis handling, which cost more than the product on the choices' small stacks
    (a tenth of the ``sequence`` method's time at 100 frames)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def body_frame(right_pt, left_pt, low_pt, high_pt=None):
    """(right, up, forward) unit axes, each shape (..., 3), camera frame.

    ``right`` = left_pt -> right_pt; ``up`` from ``low_pt`` to the midpoint
    of the pair (or to ``high_pt``), orthogonalised against ``right``.
    """
    right = _unit(right_pt - left_pt)
    top = 0.5 * (right_pt + left_pt) if high_pt is None else high_pt
    up = top - low_pt
    up = _unit(up - _dot(up, right)[..., None] * right)
    forward = cross3(up, right)
    return right, up, forward


def trunk_frame(joints_cam: np.ndarray):
    """The trunk frame of the module docstring: :func:`body_frame` of the key
    triangle (shoulders, chest) of joints (..., 16, 3)."""
    X = joints_cam
    return body_frame(X[..., J["right_shoulder"], :], X[..., J["left_shoulder"], :], X[..., J["chest"], :])


def pelvis_frame(joints_cam: np.ndarray):
    """The pelvis frame of the module docstring: right = left hip -> right hip,
    up = hip midpoint -> abdomen, of joints (..., 16, 3)."""
    rh, lh = joints_cam[..., J["right_hip"], :], joints_cam[..., J["left_hip"], :]
    return body_frame(rh, lh, 0.5 * (rh + lh), joints_cam[..., J["abdomen"], :])


def sagittal_angle(d, up, forward):
    """Radians of unit direction(s) ``d`` (..., 3) from straight down (-``up``) toward ``forward``."""
    return np.arctan2(_dot(d, forward), -_dot(d, up))


def _outside(x, lo, hi):
    return np.maximum(lo - x, 0) + np.maximum(x - hi, 0)


def violation(joint: int, cand_cam: np.ndarray, joints_cam: np.ndarray) -> np.ndarray:
    """Radians by which candidate positions of ``joint`` break its limit.

    Parameters
    ----------
    joint : canonical joint index
    cand_cam : array, shape (..., 3), metres, camera frame
    joints_cam : array, shape (..., 16, 3), metres: the joints placed so far
        (the key triangle and every joint before ``joint`` in
        EXPANSION_ORDER); others may be NaN.

    Returns
    -------
    array, shape (...), radians, >= 0 (NaN where the frame is undefined).
    """
    X = joints_cam
    right, up, fwd = trunk_frame(X)
    zero = np.zeros(cand_cam.shape[:-1])

    def d_from(parent):
        return _unit(cand_cam - X[..., parent, :])

    if joint in (J["neck"], J["head"]):
        d = d_from(J["chest"] if joint == J["neck"] else J["neck"])
        limit = 45 * _DEG if joint == J["neck"] else 75 * _DEG
        return np.maximum(np.arccos(np.clip(_dot(d, up), -1, 1)) - limit, 0)
    if joint == J["abdomen"]:
        d = d_from(J["chest"])
        sag = sagittal_angle(d, up, fwd)
        lateral = np.arcsin(np.clip(_dot(d, right), -1, 1))
        return _outside(sag, -90 * _DEG, 35 * _DEG) + _outside(lateral, -40 * _DEG, 40 * _DEG)
    if joint in (J["right_hip"], J["left_hip"]):
        side = 1.0 if joint == J["right_hip"] else -1.0
        d = d_from(J["abdomen"])
        return np.maximum(0.2 - side * _dot(d, right), 0)
    if joint in (J["right_elbow"], J["left_elbow"]):
        shoulder = J["right_shoulder"] if joint == J["right_elbow"] else J["left_shoulder"]
        d = d_from(shoulder)
        sag = sagittal_angle(d, up, fwd)
        raised = _dot(d, up) > 0
        side = 1.0 if joint == J["right_elbow"] else -1.0
        return (np.where(raised, 0.0, np.maximum(-75 * _DEG - sag, 0))
                + _behind_medial_violation(side * _dot(d, right), _dot(d, fwd)))
    if joint in (J["right_wrist"], J["left_wrist"]):
        elbow = J["right_elbow"] if joint == J["right_wrist"] else J["left_elbow"]
        shoulder = J["right_shoulder"] if joint == J["right_wrist"] else J["left_shoulder"]
        a = _unit(X[..., elbow, :] - X[..., shoulder, :])
        b = d_from(elbow)
        flex = np.arccos(np.clip(_dot(a, b), -1, 1))
        # the elbow is a hinge: flexing, the forearm turns about the trunk's
        # right axis (a x b points along +right); bending the other way
        # (hyperextension) is limited to ELBOW_HYPEREXTENSION_DEG
        hyper = np.arcsin(np.clip(-_dot(cross3(a, b), right), -1, 1))
        return np.maximum(flex - 160 * _DEG, 0) + np.maximum(hyper - ELBOW_HYPEREXTENSION_DEG * _DEG, 0)
    # legs: pelvis frame
    rh, lh = X[..., J["right_hip"], :], X[..., J["left_hip"], :]
    p_right, p_up, p_fwd = pelvis_frame(X)
    if joint in (J["right_knee"], J["left_knee"]):
        side = 1.0 if joint == J["right_knee"] else -1.0
        hip = rh if side > 0 else lh
        d = _unit(cand_cam - hip)
        sag = sagittal_angle(d, p_up, p_fwd)
        abd = np.arcsin(np.clip(side * _dot(d, p_right), -1, 1))
        return _outside(sag, -40 * _DEG, 140 * _DEG) + _outside(abd, -35 * _DEG, 55 * _DEG)
    if joint in (J["right_ankle"], J["left_ankle"]):
        knee = J["right_knee"] if joint == J["right_ankle"] else J["left_knee"]
        hip = J["right_hip"] if joint == J["right_ankle"] else J["left_hip"]
        a = _unit(X[..., knee, :] - X[..., hip, :])
        b = d_from(knee)
        # flexion is a rotation about -right: sin(flexion) = -(a x b) . right
        s = -_dot(cross3(a, b), p_right)
        flex = np.arcsin(np.clip(s, -1, 1))
        return np.maximum(-10 * _DEG - flex, 0) + _knee_hinge_violation(a, b, -p_right)
    return zero


#: An upper arm crosses toward the other side only in front of the trunk (horizontal
#: adduction); behind the frontal plane the back is in the way, and an arm reaches
#: medially there only hanging, a little (a hand behind the back).  Its direction's
#: medial and backward components (unit direction . -side x right and . -forward) may
#: not both exceed sin(BEHIND_MEDIAL_DEG).  On the seven shared mocap clips both
#: together reach at most 0.18 (10 degrees: a hanging arm swung back); a mirrored
#: raised arm, pointing across and behind the chest, reaches 0.5 and more: the CMU mj walk
#: (yaw 60, whole clip) ends raising its right arm sideways, nearly along the camera's
#: ray, and holding it for 1.7 s; the choices took the mirror (across and behind), the
#: unaries alike (the pose prior saturated for both), wrist off by 0.8 m.  Measured
#: (benchmarks/reconstruct.py, whole clips, mean root-relative mm of the 8 cases,
#: without / with): height only 2 px 54.0 / 52.2 (mj yaw 60 55.2 / 40.7), noise seed 1
#: 52.4 / 50.8, 20 % missing 55.0 / 52.9, no camera 55.6 / 53.6, 10 deg down 64.0 / 62.9,
#: 60 fps 61.5 / 60.8, 5 px 65.1 / 64.6; exact 2D 28.1, lengths given 2 px 41.5, 20 deg
#: down 66.5, ASF/AMC 70.1 unchanged; the first 400 frames unchanged but 10 deg down
#: 60.9 / 60.7; the Pose2Sim 2D reference lifted unchanged (82.5 / 108.4).
BEHIND_MEDIAL_DEG = 20.0


def _behind_medial_violation(lateral, forward):
    """Radians by which upper-arm directions go both medially and behind the trunk.

    lateral : (...) the unit direction's component along the arm's own side (right
    for the right arm); forward : (...) along the trunk's forward axis.
    """
    m = np.minimum(-lateral, -forward)
    return np.maximum(np.arcsin(np.clip(m, -1.0, 1.0)) - BEHIND_MEDIAL_DEG * _DEG, 0.0)


def _knee_hinge_violation(thigh, shank, flex_axis):
    """Radians by which a bent knee turns out of its hinge.

    The knee bends about one axis, ``flex_axis`` (the pelvis's left axis)
    turned about the thigh by the hip's rotation; the hinge angle is how far
    the actual bending axis (thigh x shank) is turned from that line about
    the thigh (0-180 degrees: sideways is 90, bent the wrong way 180 -- this
    adds to the hyperextension limit, which alone was measured too weak).
    Beyond KNEE_HINGE_DEG it is a violation, scaled by how bent the knee is
    (full from 30 degrees of flexion: a straight knee has no axis).
    thigh, shank : (..., 3) unit; flex_axis : (..., 3) unit.
    """
    c = cross3(thigh, shank)
    h = flex_axis - _dot(flex_axis, thigh)[..., None] * thigh
    h = _unit(h)
    hinge = np.abs(np.arctan2(_dot(c, cross3(thigh, h)), _dot(c, h)))
    bend = np.arcsin(np.clip(np.linalg.norm(c, axis=-1), 0, 1))
    weight = np.minimum(bend / (30 * _DEG), 1.0)
    return np.maximum(hinge - KNEE_HINGE_DEG * _DEG, 0) * weight


#: The trunk turns about the spine by at most about 45 degrees between the shoulders and
#: the pelvis (thoracolumbar axial rotation: Kapandji vol. 3; the shared mocap at most 36,
#: a dance; walking 25).  The angle is the hip line's against the shoulders' right axis
#: about the spine (hip midpoint -> shoulder midpoint), both made orthogonal to it; a
#: pelvis turned beyond TWIST_DEG breaks the limit by the excess.  Used by the global
#: choices (the ``global`` and ``sequence`` methods), not the seed's.
TWIST_DEG = 40.0


def twist_violation(joint: int, cand_cam: np.ndarray, joints_cam: np.ndarray) -> np.ndarray:
    """Radians by which hip candidates turn the pelvis about the spine beyond ``TWIST_DEG``.

    joint : canonical index (0 for any joint but a hip); cand_cam : (..., 3) metres,
    camera frame; joints_cam : (..., 16, 3) metres, the shoulders and the other hip
    placed (0 where the other hip is not: NaN in, 0 out).
    Returns (...) radians, >= 0.
    """
    if joint not in (J["right_hip"], J["left_hip"]):
        return np.zeros(cand_cam.shape[:-1])
    X = joints_cam
    rs, ls = X[..., J["right_shoulder"], :], X[..., J["left_shoulder"], :]
    other = X[..., J["left_hip"] if joint == J["right_hip"] else J["right_hip"], :]
    rh, lh = (cand_cam, other) if joint == J["right_hip"] else (other, cand_cam)
    axis = _unit(0.5 * (rs + ls - rh - lh))
    hips = rh - lh
    hips = hips - _dot(hips, axis)[..., None] * axis
    right = rs - ls
    right = _unit(right - _dot(right, axis)[..., None] * axis)
    angle = np.arctan2(np.linalg.norm(cross3(right, hips), axis=-1), _dot(right, hips))
    return np.nan_to_num(np.maximum(angle - TWIST_DEG * _DEG, 0.0))


#: The head's *centre* (docs/conventions.md) sits anywhere from straight above
#: the neck to well in front of it, depending on who marks it: the CMU rigs'
#: ``Head`` joint is the skull base, 4-22 degrees behind the trunk's up axis
#: (medians of the shared clips, sagittal angle of neck -> head); the
#: Pose2Sim markers' head centre (head top + upper neck, what detectors give)
#: 29 / 34 / 42 degrees in front (10th / 50th / 90th percentile).  So the
#: head's posture cost is free within HEAD_FREE_DEG of a direction
#: HEAD_FORWARD_DEG forward of up (a cone from 10 degrees back to 35 forward)
#: and grows with the angle beyond it.  With the neutral straight up, a head
#: centre 34 degrees forward cost as much as its mirror 34 degrees back, and
#: the mirror was chosen.  Measured (neutral up, no free cone / this / 30
#: degrees forward without a cone): benchmarks/track.py, the 2D reference
#: lifted with the height, root-relative mm cam01 / cam02 101.6 / 136.3,
#: 100.2 / 129.0, 88.8 / 129.0; benchmarks/reconstruct.py, mean of the 8 cases,
#: exact 2D exact lengths 28.2 / 28.2 / 30.1, 2 px 43.4 / 43.4 / 44.1, height
#: only 2 px 58.7 / 58.7 / 58.7 (the 30-degree prior moves the CMU heads).
HEAD_FORWARD_DEG = 12.5
HEAD_FREE_DEG = 22.5
#: Soft posture prior: (joint, parent-relative neutral direction in the trunk
#: frame as (right, up, forward) weights, scale in degrees).  The neutral
#: directions are those of a standing body; "side" flips the
#: right component for left joints.  The hip joints sit in front of the
#: lumbar spine (the abdomen joint), about 20 degrees forward of the
#: abdomen's frontal plane: every shared mocap rig puts them there (median
#: forward component 0.30-0.46), and it is what tells a pelvis tipped
#: forward from one tipped back when the body faces the camera (where the
#: abdomen is derived on the shoulder-hip line instead, the hips are in its
#: frontal plane: docs/methods.md measures both).  The cost is
#: ((angle to neutral - free angle) / scale)^2, the free angle 0 but for the
#: head's cone: a spine, neck or pelvis rarely bends far from its neutral,
#: limbs often do, so their scales are wide.
_PRIOR = {
    "neck": ((0.0, 1.0, 0.0), 30.0),
    "head": ((0.0, np.cos(HEAD_FORWARD_DEG * _DEG), np.sin(HEAD_FORWARD_DEG * _DEG)), 40.0),
    "abdomen": ((0.0, -1.0, 0.0), 20.0),
    "right_hip": ((0.55, -0.75, 0.35), 25.0),
    "left_hip": ((-0.55, -0.75, 0.35), 25.0),
    "right_elbow": ((0.0, -1.0, 0.0), 75.0),
    "left_elbow": ((0.0, -1.0, 0.0), 75.0),
    "right_knee": ((0.0, -1.0, 0.0), 60.0),
    "left_knee": ((0.0, -1.0, 0.0), 60.0),
}
_PRIOR_PARENT = {"neck": "chest", "head": "neck", "abdomen": "chest", "right_hip": "abdomen",
                 "left_hip": "abdomen", "right_elbow": "right_shoulder", "left_elbow": "left_shoulder",
                 "right_knee": "right_hip", "left_knee": "left_hip"}
#: Angles (degrees) around a neutral direction that cost nothing.
_PRIOR_FREE_DEG = {"head": HEAD_FREE_DEG}
#: An upper arm behind the trunk's frontal plane is scaled by ARM_BACK_SCALE_DEG instead (degrees):
#: the shoulder flexes (forward) to 180 but extends (backward) only to about 60 (AAOS),
#: and arms work in front of the body, so one swung back is rarer than one raised
#: forward by as much.  The standing prior alone charged an arm raised 78 deg forward
#: (the zombie walk's, along the camera's rays) 1.08 and its mirror, 40 deg back, 0.28;
#: with this, 0.79.
#: Measured (benchmarks/reconstruct.py --methods sequence, whole clips, mean root-relative
#: mm of the 8 cases, 75 (symmetric) -> 45): height only 2 px 52.0 -> 51.3; exact 2D
#: (--known-noise) 25.0 -> 24.8; 20 % missing 52.1 -> 52.2; seed 1 50.4 -> 50.6; no
#: camera 53.2 -> 53.2; --occlude 1 61.0 -> 60.8; 10 / 20 deg down 59.1 / 58.9 -> 58.5 /
#: 58.5; the held-out ASF/AMC clips level 71.0 -> 71.0, 10 / 20 deg down 83.1 / 87.1 ->
#: 73.0 / 82.4 (zombie walk yaw 0 at 10 down 159.8 -> 107.8).  35 / 55: level 52.3 / 51.3,
#: ASF/AMC 10 down 72.4 / 77.1.
ARM_BACK_SCALE_DEG = 45.0
#: Scales (degrees) of the directions behind the trunk's frontal plane, where they differ.
_PRIOR_BACK_SCALE_DEG = {"right_elbow": ARM_BACK_SCALE_DEG, "left_elbow": ARM_BACK_SCALE_DEG}
#: joint -> (parent, unit neutral direction, scale, free angle, scale behind the frontal
#: plane; radians)
_PRIOR_BY_INDEX = {J[n]: (J[_PRIOR_PARENT[n]], np.asarray(v) / np.linalg.norm(v), s * _DEG,
                          _PRIOR_FREE_DEG.get(n, 0.0) * _DEG, _PRIOR_BACK_SCALE_DEG.get(n, s) * _DEG)
                   for n, (v, s) in _PRIOR.items()}


#: Hands work in front of the body: the forearm (elbow -> wrist) points forward of
#: the trunk's frontal plane, or not far behind it.  On the shared mocap its
#: forward component (unit direction . trunk forward) exceeds -0.2 in 94-100 % of
#: the frames of every clip and arm (median 0.40-0.69).  A wrist candidate pays
#: FOREARM_W x ((-forward - FOREARM_MARGIN) / FOREARM_SCALE)^2 below -FOREARM_MARGIN.
#: The elbow's hinge limit cannot tell a forearm from its mirror when the arm is
#: turned so that the bend is not about the trunk's right axis; this can.
#: Measured (benchmarks/reconstruct.py, mean root-relative mm, without / with):
#: exact 2D, exact lengths 31.8 / 31.6 (02 walk yaw 60 26.1 / 24.6, hops yaw 60
#: 25.5 / 20.9, dance yaw 60 75.1 / 79.8); 2 px 50.7 / 47.9 (worst 86.8 / 66.8);
#: height only 2 px 65.5 / 62.6; 5 px 67.2 / 66.6; no camera 66.8 / 64.1; 20 %
#: missing 68.3 / 66.1; 20 deg down 49.4 / 45.5.  Weights 1 / 10: 2 px 50.3 / 48.4;
#: margin 0.1: 48.1, 0.0 (W 1): 50.5.
FOREARM_W = 3.0
FOREARM_MARGIN = 0.2
FOREARM_SCALE = 0.2
_FOREARM_PRIOR = {J["right_wrist"]: J["right_elbow"], J["left_wrist"]: J["left_elbow"]}


def posture_cost(joint: int, cand_cam: np.ndarray, joints_cam: np.ndarray) -> np.ndarray:
    """Dimensionless soft cost of a candidate's bone direction against the
    neutral standing posture, in the trunk frame (0 for joints without a prior);
    for the wrists, the forearm's lean behind the trunk's frontal plane (``FOREARM_W``);
    an upper arm behind that plane on the narrower ``ARM_BACK_SCALE_DEG``.

    Shapes as :func:`violation`; returns shape (...).
    """
    forearm = joint in _FOREARM_PRIOR and FOREARM_W > 0
    if not forearm and joint not in _PRIOR_BY_INDEX:
        return np.zeros(cand_cam.shape[:-1])
    X = joints_cam
    right, up, fwd = trunk_frame(X)
    if forearm:
        f = _dot(_unit(cand_cam - X[..., _FOREARM_PRIOR[joint], :]), fwd)
        return FOREARM_W * np.square(np.maximum(0.0, -f - FOREARM_MARGIN) / FOREARM_SCALE)
    parent, w, scale, free, back_scale = _PRIOR_BY_INDEX[joint]
    neutral = w[0] * right + w[1] * up + w[2] * fwd
    d = _unit(cand_cam - X[..., parent, :])
    ang = np.arccos(np.clip(_dot(d, neutral), -1, 1))
    if back_scale != scale:
        scale = np.where(_dot(d, fwd) < 0, back_scale, scale)
    return np.square(np.maximum(ang - free, 0.0) / scale)
