"""Walking the expansion order: both candidates of every joint, for all frames.

Shared by the seed method and the global method: given the key triangle's
joints in every frame, each joint of :data:`~humanimation.skeleton.EXPANSION_ORDER`
is intersected (ray-sphere) with its parent, and a ``choose`` callback picks
near (0) or far (1) per frame, vectorised over frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..skeleton import EXPANSION_ORDER, JOINT_NAMES, PARENTS
from . import ray_sphere
from .limits import posture_cost, violation


@dataclass
class JointCandidates:
    """Per-joint candidates of one expansion, shape (N, 2, 3) metres (near, far)."""

    cand_cam: dict[int, np.ndarray] = field(default_factory=dict)
    case: dict[int, np.ndarray] = field(default_factory=dict)
    lengthened_m: dict[int, np.ndarray] = field(default_factory=dict)
    violation_rad: dict[int, np.ndarray] = field(default_factory=dict)   # (N, 2)


def candidates_for(joint: int, rays: np.ndarray, joints_cam: np.ndarray, length_m: float):
    """Ray-sphere candidates of ``joint`` and their limit violations.

    rays : (N, 16, 3) unit; joints_cam : (N, 16, 3) metres (parents placed).
    Returns (cand (N, 2, 3), RaySphere, violation (N, 2) radians).
    """
    rs = ray_sphere.intersect(rays[:, joint], joints_cam[:, PARENTS[joint]], length_m)
    cand = np.stack([rs.near_cam, rs.far_cam], axis=1)
    viol = violation(joint, cand, joints_cam[:, None])       # both candidates, one trunk frame
    return cand, rs, viol


def posture_costs(joint: int, cand: np.ndarray, joints_cam: np.ndarray) -> np.ndarray:
    """(N, 2) soft posture cost of both candidates (:func:`.limits.posture_cost`)."""
    return posture_cost(joint, cand, joints_cam[:, None])


def expand(rays: np.ndarray, joints_cam: np.ndarray, parent_lengths_m: np.ndarray, choose,
           order=EXPANSION_ORDER) -> tuple[np.ndarray, JointCandidates]:
    """Place every joint in ``order``.

    Parameters
    ----------
    rays : (N, 16, 3) unit rays, camera frame
    joints_cam : (N, 16, 3) metres; the key joints filled, others anything
        (overwritten).
    parent_lengths_m : (16,) bone length to the parent, metres
    choose : callable (joint, cand (N,2,3), RaySphere, violation (N,2)) -> int array (N,)

    Returns the filled joints (a copy) and every joint's candidates.
    """
    X = np.array(joints_cam, dtype=float)
    info = JointCandidates()
    for j in order:
        cand, rs, viol = candidates_for(j, rays, X, parent_lengths_m[j])
        k = np.asarray(choose(j, cand, rs, viol))
        X[:, j] = cand[np.arange(len(k)), k]
        info.cand_cam[j], info.case[j] = cand, rs.case
        info.lengthened_m[j], info.violation_rad[j] = rs.lengthened_m, viol
    return X, info


def lengthened_report(info: JointCandidates, min_m: float = 1e-4, limit: int = 200) -> list[dict]:
    """Frames and joints whose bone had to be lengthened (no ray-sphere intersection)."""
    out = []
    for j, extra in info.lengthened_m.items():
        for t in np.nonzero(extra > min_m)[0]:
            out.append({"frame": int(t), "joint": JOINT_NAMES[j], "lengthened_m": round(float(extra[t]), 5)})
    out.sort(key=lambda r: (r["frame"], r["joint"]))
    return out[:limit]
