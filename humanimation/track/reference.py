"""Mapping detector keypoints (OpenPose BODY_25B) onto the 16 joints.

Used to build a first-frame annotation from a 2D reference and to compare
tracks with it.  Trunk points follow the definitions of
:mod:`humanimation.skeleton` (docs/conventions.md):

* neck = shoulder midpoint (the skeleton's neck sits on the shoulder line);
* chest = shoulder midpoint lowered toward the hip midpoint by
  ``CHEST_FRACTION`` (0.382) of the shoulder-to-hip distance, and
  abdomen = hip midpoint raised toward the shoulder midpoint by
  ``ABDOMEN_FRACTION`` (0.06 / 0.288), the rules of the keypoint importers
  (:mod:`humanimation.io.keypoints.mapping`).  Both are fractions along the
  shoulder-hip line, so the 2D rule applied to 2D keypoints gives (nearly:
  up to perspective) the projection of the 3D rule applied to 3D markers.
  The chest used to be half a shoulder width below the shoulder midpoint:
  in the image that width shrinks as the person turns and the derived chest
  rose toward the shoulder line, a key triangle no rigid triangle projects
  to, which P3P explained by tilting the trunk (the Pose2Sim clip, 2D
  reference lifted with the height: root-relative MPJPE cam01 / cam02
  125 / 165 mm with the old rule; benchmarks/track.py for the new);
* head = head centre, the midpoint of BODY_25B's head top and upper neck.

The same rules map 3D markers (Pose2Sim TRC: ``Head`` = head top, ``Neck``
= upper neck) onto 3D joints.
"""

from __future__ import annotations

import numpy as np

from ..io.keypoints.mapping import ABDOMEN_FRACTION, CHEST_FRACTION
from ..skeleton import JOINT_INDEX, NUM_JOINTS

#: BODY_25B keypoint indices (OpenPose experimental models).
BODY25B = {"nose": 0, "left_eye": 1, "right_eye": 2, "left_ear": 3, "right_ear": 4,
           "left_shoulder": 5, "right_shoulder": 6, "left_elbow": 7, "right_elbow": 8,
           "left_wrist": 9, "right_wrist": 10, "left_hip": 11, "right_hip": 12,
           "left_knee": 13, "right_knee": 14, "left_ankle": 15, "right_ankle": 16,
           "upper_neck": 17, "head_top": 18}

#: The 12 limb joints, present in both the detector and the skeleton.
LIMB_JOINTS: tuple[str, ...] = ("right_shoulder", "right_elbow", "right_wrist", "left_shoulder",
                                "left_elbow", "left_wrist", "right_hip", "right_knee", "right_ankle",
                                "left_hip", "left_knee", "left_ankle")
LIMB_INDEX = np.array([JOINT_INDEX[n] for n in LIMB_JOINTS])


def joints_from_named(points: dict[str, np.ndarray]) -> np.ndarray:
    """16 joints from named keypoints.

    Parameters
    ----------
    points : dict with arrays of shape (..., D) (D = 2 pixels or 3 metres)
        for the 12 limb joints plus "head_top" and "upper_neck"

    Returns
    -------
    array, shape (..., 16, D), canonical joint order (NaN propagates)
    """
    first = next(iter(points.values()))
    out = np.full(first.shape[:-1] + (NUM_JOINTS, first.shape[-1]), np.nan)
    for n in LIMB_JOINTS:
        out[..., JOINT_INDEX[n], :] = points[n]
    s_mid = 0.5 * (points["right_shoulder"] + points["left_shoulder"])
    h_mid = 0.5 * (points["right_hip"] + points["left_hip"])
    out[..., JOINT_INDEX["neck"], :] = s_mid
    out[..., JOINT_INDEX["chest"], :] = s_mid + CHEST_FRACTION * (h_mid - s_mid)
    out[..., JOINT_INDEX["abdomen"], :] = h_mid + ABDOMEN_FRACTION * (s_mid - h_mid)
    out[..., JOINT_INDEX["head"], :] = 0.5 * (points["head_top"] + points["upper_neck"])
    return out


def joints_from_body25b(keypoints: np.ndarray, *, min_score: float = 0.05) -> np.ndarray:
    """16 joints from BODY_25B keypoints.

    keypoints : array, shape (..., 25, 3): (u, v, score) pixels; a score
        below ``min_score`` (OpenPose writes 0 for undetected) is missing.

    Returns array, shape (..., 16, 2), pixels, NaN where missing.
    """
    k = np.asarray(keypoints, dtype=float)
    uv = np.where((k[..., 2:3] >= min_score), k[..., :2], np.nan)
    return joints_from_named({n: uv[..., i, :] for n, i in BODY25B.items()})
