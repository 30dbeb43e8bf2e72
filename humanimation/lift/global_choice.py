"""Whole-sequence disambiguation (``--method global``): the seed's steps,
with every choice made over the whole sequence instead of frame by frame.

1. Every pose of the key triangle in every frame (up to four: P3P,
   :func:`humanimation.calibrate.p3p.key_triangle_poses`).
2. Each pose scored per frame by how consistent the rest of the body is
   under it: the body is built on it group by group (the groups of step 4,
   each group's cheapest near/far combination) and charged for broken joint
   limits, the posture prior and bones that must be lengthened to reach
   their rays; and a
   pose whose top leans away from the camera pays (cameras look level or
   down at people: ``TILT_W``).
3. One pose per frame chosen by second-order dynamic programming
   (:func:`.viterbi.viterbi2`): pose consistency + smooth motion of the
   triangle.  A wrong pose early cannot lock in.
4. Then, group by group down the tree (pelvis; neck and head; each leg
   below the hip; each arm), the near/far choices of a group's joints made
   together (every combination enumerated) the same way: joint limits, a
   soft posture prior, lengthening + smooth acceleration (half of it of the
   camera-frame path, half of the path relative to the group's parent in
   the trunk frame: :func:`_motion_state`), judged at about
   CHOICE_RATE_HZ; when the body walks, the arms also swing in antiphase
   with their own legs (:func:`gait_thighs`, ``GAIT_W``); an ankle whose
   image stands still is planted, and a leg candidate moving it in depth,
   or holding it above the floor the first choices of the legs stand on,
   pays (:mod:`.planted`; the legs are then chosen again).

Costs are dimensionless: an acceleration is measured against
``ACCEL_SCALE_M_S2 * dt^2`` (noisy tracks are low-passed before, by the
``sequence`` method), a
limit violation against ``LIMIT_SCALE_RAD``, a lengthening against
``LENGTHEN_SCALE`` x the bone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..calibrate.p3p import key_triangle_poses
from ..camera import Camera
from ..skeleton import JOINT_NAMES, KEY_JOINTS, NUM_JOINTS, PARENTS, Skeleton
from . import planted, pose_prior
from .expand import candidates_for, posture_costs
from .limits import sagittal_angle, trunk_frame, twist_violation
from .viterbi import viterbi2

ACCEL_SCALE_M_S2 = 20.0
LIMIT_SCALE_RAD = 0.05
LENGTHEN_SCALE = 0.05
#: Cameras look at people level or from above (tripods at chest height, lab and
#: surveillance cameras 10-30 degrees down), so the trunk -- upright in the world --
#: leans its top toward the camera or not at all.  A key-triangle pose whose top
#: (shoulder midpoint above the chest) leans away from the camera by an angle a
#: pays TILT_W x (sin a / sin TILT_DEG)^2 per frame.  It separates the triangle's
#: two tilts, which the body alone barely does under noise: with the camera
#: looking down 20 degrees the mirrored trunk (top away) was chosen in 99 % of
#: the frames of the frontal walk, whose true pose is the one the body prefers in
#: 81 % of them.  Measured (benchmarks/reconstruct.py --noise 2, exact lengths,
#: mean root-relative MPJPE of the 8 cases, without / with): pitch 0 51.2 / 50.2
#: mm, 10 down 70.1 / 62.7, 20 down 70.4 / 55.2, 10 up (the prior wrong) 56.8 /
#: 56.8; exact 2D unchanged (32.7, 34.3 at 20 down); TILT_DEG 5 / 20: 51.4 / 48.8
#: at pitch 0, 52.9 / 61.8 at 20 down.  Weight 1 -> 3 (session 19, after the legs' floor
#: cost; benchmarks/battery.py, mean root-relative mm of the 8 cases): the held-out
#: ASF/AMC clips level 70.4 -> 53.7 (the charleston at yaw 0, which leans 14 deg, 136.7 ->
#: 67.6: its mirrored trunk was chosen in 55 % of the frames), 10 / 20 deg down 69.2 / 78.7
#: -> 64.2 / 71.5; the four BVH clips level 49.4 -> 48.3, --occlude 1 59.3 -> 55.3, 30 fps
#: 68.8 -> 64.8, seed 1 50.3 -> 49.3, 10 / 20 / 30 deg down 56.9 / 53.1 / 60.0 -> 56.4 /
#: 53.0 / 60.4, no camera 50.7 -> 50.6; worse: 5 px 62.1 -> 64.3, lengths given 38.4 ->
#: 39.5, 20 % missing 50.4 -> 51.0, exact 2D 22.9 -> 23.3.  Weight 2 / 6 / 12: level 47.5 /
#: 50.6 / 53.3, ASF/AMC 62.0 / 53.6 / 53.0, lengths 39.4 / 38.1 / 40.2.
TILT_W = 3.0
TILT_DEG = 10.0


#: Joints whose near/far choices are made together, and the order of the groups
#: (each group's parents are placed by earlier groups or the key triangle).
_J = {n: i for i, n in enumerate(JOINT_NAMES)}
#: (The arms come after the legs, for the gait coupling below.)
GROUP_LEVELS: tuple[tuple[tuple[int, ...], ...], ...] = (
    ((_J["abdomen"], _J["right_hip"], _J["left_hip"]),
     (_J["neck"], _J["head"])),
    ((_J["right_knee"], _J["right_ankle"]), (_J["left_knee"], _J["left_ankle"])),
    ((_J["right_elbow"], _J["right_wrist"]), (_J["left_elbow"], _J["left_wrist"])),
)
ARM_LEVEL = 2
LEG_LEVEL = 1
#: Arm-leg coordination in walking and running: each arm swings in antiphase
#: with the leg on its own side (forward as that leg goes back; Meyns, Bruijn &
#: Duysens 2013, "The how and why of arm swing during human walking", Gait &
#: Posture 38(4):555-562, doi:10.1016/j.gaitpost.2013.02.006).  A frontal view
#: cannot tell an arm's forward swing from its mirror, the legs (decided by the
#: knee's hinge) can; so, when the body walks -- the pelvis progresses forward
#: at GAIT_SPEED_M_S or more (median over the clip) and the thighs alternate
#: (their sagittal angles correlate below GAIT_CORR) -- an arm candidate whose
#: upper arm swings with its own thigh costs GAIT_W x (arm angle x thigh angle)
#: / GAIT_SCALE_RAD^2 per frame (both angles about their clip means).
#: Measured (benchmarks/reconstruct.py, exact 2D, exact lengths, global /
#: sequence): 02 walk yaw 0 35.3 / 33.0 -> 26.9 / 24.4 mm, yaw 60 29.0 / 29.5 ->
#: 25.7 / 26.1; the other clips do not walk (the dance's legs alternate, 0.14 m/s)
#: and are unchanged; at 2 px the walk's thighs from the low-passed tracks do not
#: alternate clearly enough (correlation +0.3) and nothing changes.  The thighs'
#: swing is read about the world's vertical (:func:`thigh_swing`), not in the pelvis
#: frame: under noise the pelvis frame tips back and forth, which moves both
#: thighs' angles together and hides their antiphase (02 walk yaw 0, height only,
#: 2 px: the choices' thighs correlate -0.15 in the pelvis frame, -0.60 about the
#: vertical; the truth -0.94 / -0.88).  Measured (benchmarks/battery.py): the walk
#: at yaw 0 47.7 -> 46.3 mm (right elbow on the wrong side in 42 -> 30 % of the
#: choices' frames): level 51.3 -> 51.2, no camera 53.2 -> 52.8; but at 5 px the
#: coupling now also applies to the walk at yaw 60, 47.8 -> 51.3 (5 px 62.9 -> 63.3);
#: every other condition unchanged.  The arm's swing read the same way instead of
#: in the trunk frame: the same numbers.  Then the weight, 1 / 3 / 10 (battery, mm):
#: level 51.2 / 50.8 / 50.6 (walk yaw 0 46.3 / 43.5 / 43.9), no camera 52.8 / 52.3 /
#: 51.7, seed 1 50.6 / 50.5 / 50.5, 5 px 63.3 / 63.2 / 63.3, exact 2D 24.8 / 24.9 /
#: 25.0, 30 fps 70.3 / 70.2 / 70.2, 20 % missing 52.2 / - / 52.0; the ASF/AMC clips,
#: 20 deg down and --occlude unchanged at 3.
GAIT_W = 3.0
GAIT_SCALE_RAD = 10 * np.pi / 180
GAIT_CORR = -0.3
GAIT_SPEED_M_S = 0.5
#: Thighs that move less than this (std of the sagittal angle) do not walk.
GAIT_MIN_SWING_RAD = 5 * np.pi / 180
#: Fewer frames than this (with both thighs placed) tell nothing about walking.
GAIT_MIN_FRAMES = 10


def _sagittal(d, up, fwd):
    """:func:`.limits.sagittal_angle` of direction(s) ``d`` (..., 3), not necessarily unit."""
    return sagittal_angle(d / np.linalg.norm(d, axis=-1, keepdims=True), up, fwd)


def world_down_cam(elevation_deg: float) -> np.ndarray:
    """(3,) unit: the world's down in the camera frame of an unrolled camera that looks
    down by ``elevation_deg`` degrees (0: level, (0, 1, 0))."""
    e = np.radians(elevation_deg)
    return np.array([0.0, np.cos(e), np.sin(e)])


def thigh_swing(X: np.ndarray, forward: np.ndarray, down_cam: np.ndarray) -> np.ndarray:
    """(N, 2) radians: each thigh's (right, left) angle from the world's down toward
    ``forward`` (N, 3) made horizontal, in the plane they span.

    X : (N, 16, 3) metres, camera frame; down_cam : (3,) unit, the world's down in the
    camera frame ((0, cos e, sin e) for a camera looking down by e)."""
    fh = forward - (forward @ down_cam)[:, None] * down_cam
    fh = fh / np.linalg.norm(fh, axis=-1, keepdims=True)
    d = np.stack([X[:, _J[f"{s}_knee"]] - X[:, _J[f"{s}_hip"]] for s in ("right", "left")], axis=1)
    return np.arctan2(np.einsum("nsi,ni->ns", d, fh), d @ down_cam)


def gait_thighs(X: np.ndarray, fps: float, trunk_forward: np.ndarray,
                down_cam: np.ndarray = np.array([0.0, 1.0, 0.0])) -> tuple[np.ndarray | None, dict]:
    """Whether the body walks, and if so its thighs' swing.

    X : (N, 16, 3) metres, camera frame, with pelvis and legs placed;
    trunk_forward : (N, 3) unit, the trunk's forward axis; down_cam : (3,) unit, the
    world's down in the camera frame (default: a level camera).

    Returns ((N, 2) thigh swing angles (right, left) about their means, radians
    (:func:`thigh_swing`) -- or None when the body does not walk; and the numbers
    the decision was made on).
    """
    info = {"applied": False}
    if len(X) < GAIT_MIN_FRAMES:
        return None, info
    rh, lh = X[:, _J["right_hip"]], X[:, _J["left_hip"]]
    v = np.einsum("ni,ni->n", np.gradient(0.5 * (rh + lh), axis=0) * fps, trunk_forward)
    speed = float(np.nanmedian(v)) if np.isfinite(v).any() else float("nan")
    info["forward_speed_m_s"] = round(speed, 3) if np.isfinite(speed) else None
    h = thigh_swing(X, trunk_forward, down_cam)
    ok = np.isfinite(h).all(axis=1)
    if ok.sum() < GAIT_MIN_FRAMES:
        return None, info
    h = h - h[ok].mean(axis=0)
    swing = h[ok].std(axis=0)
    corr = float(np.mean(h[ok, 0] * h[ok, 1]) / max(swing[0] * swing[1], 1e-12))
    info["thigh_correlation"] = round(corr, 3)
    if not (np.isfinite(speed) and speed >= GAIT_SPEED_M_S and swing.min() >= GAIT_MIN_SWING_RAD and corr <= GAIT_CORR):
        return None, info
    info["applied"] = True
    return h, info


def _gait_cost(cand_elbow, shoulder, trunk_axes, thigh):
    """(N, C) cost of arm candidates swinging with their own thigh.

    cand_elbow : (N, C, 3) metres; shoulder : (N, 3); trunk_axes : (N, 3, 3)
    (columns right, up, forward); thigh : (N,) radians about its mean.
    """
    a = _sagittal(cand_elbow - shoulder[:, None], trunk_axes[:, None, :, 1], trunk_axes[:, None, :, 2])
    a = a - np.nanmean(a)
    return GAIT_W * np.nan_to_num(np.maximum(a * thigh[:, None], 0) / GAIT_SCALE_RAD ** 2)


#: Frame rate the near/far choices are judged at.  At higher rates a bounce off
#: a near-tangent point costs less acceleration per frame than the small jump
#: a slightly wrong parent forces on the true, crossing path; at about 30 Hz
#: the velocity reversal of a bounce dominates again.
CHOICE_RATE_HZ = 30.0
#: The key triangle's dynamic programming sees one frame in s; its pose costs are
#: weighted by sqrt(s) (half-way, in log, between the coarse frames alone and
#: standing in for the skipped ones).  With the costs of the coarse frames alone
#: the path stays on a wrong tilt between two near-crossings of the solutions
#: even where the true pose costs half as much (frontal walk seen 20 deg from
#: above, 120 fps).  Measured (benchmarks/reconstruct.py, mean root-relative mm,
#: exponent 0 / 0.5 / 1): 20 deg down, exact lengths 2 px 42.8 / 39.7 / 39.7, height
#: only 86.1 / 83.5 (worst 118.7 / 102.2) / -; level, exact lengths 2 px 43.4 /
#: 43.4 / 44.3, exact 2D 28.2 / 28.2 / 30.3, height only 2 px 58.9 / 58.7.
TRIANGLE_UNARY_EXPONENT = 0.5
#: ... and the limb groups' (step 4) likewise (0 before session 14: the coarse frames' costs
#: alone).  The joint limits and the posture prior over a mirrored limb's stretch of frames
#: were outweighed by the motion terms, which tell a mirrored stretch only at its two ends.
#: Measured (benchmarks/reconstruct.py --max-frames 400, mean root-relative mm of the 8
#: cases, exponent 0 / 0.3 / 0.5 / 0.7 / 1): height only 2 px 46.3 / 46.6 / 44.8 / 44.7 /
#: 45.8; exact 2D 28.5 / 27.8 / 27.2 / 28.2 / 29.6; lengths given 2 px 39.9 / 39.7 / 39.4 /
#: 38.2 / 39.8; 20 % missing 50.2 / 48.3 / 50.2 / 50.1 / 50.9; noise seed 1 48.8 / 47.0 /
#: 47.1 / 46.9 / 46.4.  At 0.5 also: no camera 48.3 -> 46.4, 5 px 63.4 -> 63.3, 20 / 30 deg
#: down 69.7 / 80.0 -> 69.1 / 77.0 but 10 deg down 58.7 -> 60.9, 1 % glitches 49.4 -> 49.0,
#: ASF/AMC exact 26.9 -> 25.6 and 2 px 74.7 -> 69.1, 60 fps 58.8 -> 57.6 (30 fps: no coarse
#: frames, unchanged); the Pose2Sim 2D reference lifted 83 / 119 -> 82.5 / 118.8.
LIMB_UNARY_EXPONENT = 0.5


def _coarse_to_fine(Xs, Us, w_acc, fps, X_vel=None, w_vel=0.0, unary_exponent=0.0):
    """Choices by dynamic programming on every s-th frame (s = fps / CHOICE_RATE_HZ),
    then, in between, the candidate nearest the interpolation of the chosen ones.
    The coarse frames' unary costs are weighted by s ** unary_exponent (1 would
    stand in for the frames skipped; 0 counts the coarse frames alone).

    Xs : (B, N, K, D), Us : (B, N, K); returns (B, N) choices.
    """
    B, N, K, D = Xs.shape
    step = max(1, int(round(fps / CHOICE_RATE_HZ)))
    if step == 1 or N < 3 * step:
        return viterbi2(Xs, Us, w_acc=w_acc, X_vel=X_vel, w_vel=w_vel)[0]
    idx = np.arange(0, N, step)
    if idx[-1] != N - 1:
        idx = np.append(idx, N - 1)
    wv = np.asarray(w_vel, dtype=float)
    if wv.ndim:                  # per transition: a coarse step counts where all its fine steps do
        wv = np.minimum.reduceat(wv, idx[:-1], axis=-1)
    coarse, _ = viterbi2(Xs[:, idx], Us[:, idx] * step ** unary_exponent, w_acc=w_acc / step ** 4,
                         X_vel=None if X_vel is None else X_vel[:, idx], w_vel=wv / step ** 2)
    rows = np.arange(B)[:, None]
    chosen = Xs[rows, idx[None, :], coarse]                      # (B, M, D)
    t = np.arange(N)
    target = np.empty((B, N, D))
    for b in range(B):
        for d in range(D):
            target[b, :, d] = np.interp(t, idx, chosen[b, :, d])
    dist = np.linalg.norm(np.nan_to_num(Xs - target[:, :, None, :], nan=1e9), axis=-1) + np.where(
        np.isfinite(Us), 0.0, 1e12)
    out = np.argmin(dist, axis=2)
    out[:, idx] = coarse
    return out


#: Share of the acceleration cost on the camera-frame path of a group's
#: joints; the rest is on their path relative to the group's parent, in the
#: trunk frame.
CAMERA_PATH_SHARE = 0.5


def _motion_state(cand, parent_cam, trunk_axes):
    """What the dynamic programming measures accelerations of.

    cand : (N, C, G, 3) metres, camera frame: a group's candidates;
    parent_cam : (N, 3) metres: the group's parent joint;
    trunk_axes : (N, 3, 3): columns right, up, forward of the trunk frame
    (:func:`.limits.trunk_frame`), camera frame.
    Returns (N, C, 6 G): the camera-frame positions and the positions
    relative to the parent in the trunk frame,
    weighted so that squared distances split the cost CAMERA_PATH_SHARE :
    1 - CAMERA_PATH_SHARE.  A mirrored limb is about as smooth as the true
    one in the camera frame; relative to a trunk that turns or jitters, it
    is not, and the parent's own jitter drops out.
    """
    N, C, G, _ = cand.shape
    rel = np.einsum("nij,ncgi->ncgj", trunk_axes, cand - parent_cam[:, None, None])
    return np.concatenate([np.sqrt(CAMERA_PATH_SHARE) * cand.reshape(N, C, 3 * G),
                           np.sqrt(1.0 - CAMERA_PATH_SHARE) * rel.reshape(N, C, 3 * G)], axis=-1)


def _group_candidates(group, rays, X, L):
    """Every near/far combination of a group's joints.

    group : joint indices, each after its parent; rays : (N, 16, 3) unit, camera
    frame; X : (N, 16, 3) metres, the joints placed so far; L : (16,) metres,
    each joint's bone length to its parent.
    Returns cand (N, C, G, 3) metres, unary (N, C), combos (C, G) of 0 near / 1 far,
    with C = 2^G; each joint's candidates are intersected from its parent's
    position in the same combination (or from X when the parent is outside the group).
    A joint's candidates depend only on the choices before it in the group, so they
    are computed once per prefix of choices (1 + 2 + 4 for a group of three, not 3 x 8).
    """
    N, G = X.shape[0], len(group)
    combos = np.array([[(c >> (G - 1 - i)) & 1 for i in range(G)] for c in range(2 ** G)])
    states = {(): (X, np.zeros(N))}          # prefix of choices -> (joints so far, its cost)
    for j in group:
        grown = {}
        for prefix, (Xc, cost) in states.items():
            cj, rs, viol = candidates_for(j, rays, Xc, L[j])
            viol = viol + twist_violation(j, cj, Xc[:, None])
            u = np.nan_to_num(_unary(viol, rs.lengthened_m, L[j]) + posture_costs(j, cj, Xc)
                              + pose_prior.costs(j, cj, Xc), nan=0.0)
            for k in (0, 1):
                Xn = Xc.copy()
                Xn[:, j] = cj[:, k]
                grown[prefix + (k,)] = (Xn, cost + u[:, k])
        states = grown
    cand = np.stack([states[tuple(c)][0][:, list(group)] for c in combos], axis=1)
    unary = np.stack([states[tuple(c)][1] for c in combos], axis=1)
    return cand, unary, combos


def _tilt_cost(tri_cam, elevation_deg: float = 0.0):
    """(N,) cost of key-triangle poses (N, 3, 3) (right shoulder, left shoulder, chest; metres,
    camera frame) whose top leans away from the camera (``TILT_W``) -- or, seen by a camera
    that looks down by ``elevation_deg``, leans toward it by less than that; 0 where
    undefined."""
    up = 0.5 * (tri_cam[:, 0] + tri_cam[:, 1]) - tri_cam[:, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        away = up[:, 2] / np.linalg.norm(up, axis=-1)       # sine of the lean away from the camera
    lean = np.arcsin(np.clip(np.nan_to_num(away), -1.0, 1.0)) + np.radians(elevation_deg)
    return TILT_W * np.square(np.sin(np.maximum(0.0, lean)) / np.sin(np.radians(TILT_DEG)))


def _unary(viol, lengthened, L):
    return np.square(viol / LIMIT_SCALE_RAD) + np.square(lengthened / (LENGTHEN_SCALE * L))[..., None]


#: At most this many frames (frames x poses) are scored in one stack (step 2): the
#: stack's arrays grow with it (a group of three joints keeps 14 copies of the
#: body), and beyond a few thousand frames stacking saves nothing.  Stacking the
#: poses of short clips: sequence, height only, 189 / 341 / 270 -> 313 / 437 / 309
#: frames/s at 100 / 1 000 / 10 000 frames (benchmarks/speed.py, back to back).
POSE_BATCH_FRAMES = 40_000


@dataclass
class KeyTrianglePath:
    """Steps 1-3 of the module docstring: the key triangle's pose per frame.

    X : (N, 16, 3) metres, camera frame, NaN but the key triangle's joints;
    rays : (N, 16, 3) unit; L : (16,) metres, each joint's bone to its parent;
    valid, pose_cost : (N, K) the P3P poses that exist and their costs;
    tri_choice : (N,) the chosen pose; none : (N,) frames without a pose;
    sigma_acc : metres per frame^2, the acceleration scale; w_acc : its weight.
    """

    X: np.ndarray
    rays: np.ndarray
    L: np.ndarray
    valid: np.ndarray
    pose_cost: np.ndarray
    tri_choice: np.ndarray
    none: np.ndarray
    sigma_acc: float
    w_acc: float


def key_triangle_path(uv: np.ndarray, camera: Camera, skeleton: Skeleton, fps: float,
                      elevation_deg: float = 0.0) -> KeyTrianglePath:
    """Steps 1-3 of the module docstring on tracks ``uv`` (N, 16, 2) pixels (:class:`KeyTrianglePath`);
    ``elevation_deg``: how far the camera looks down, when known (:func:`_tilt_cost`)."""
    N = uv.shape[0]
    rays = camera.rays(uv)
    L = skeleton.parent_lengths()
    key = list(KEY_JOINTS)
    sides = np.array(skeleton.key_triangle_m())
    poses = key_triangle_poses(uv[:, key], sides, camera)
    P = poses.points_cam                                   # (N, 4, 3, 3)
    K = P.shape[1]
    valid = poses.valid & np.all(np.isfinite(P), axis=(-1, -2))

    dt = 1.0 / fps
    sigma_acc = ACCEL_SCALE_M_S2 * dt * dt
    w_acc = 1.0 / sigma_acc ** 2

    # 2. Score each triangle pose by the body built on it, group by group (each group's
    # cheapest near/far combination: a joint chosen alone can leave its child unreachable --
    # the true pose of the frontal walk seen 20 deg from above cost ~1000 in its first frames
    # through one greedy knee, and the mirrored pose was kept for 150 frames).  Measured against
    # joint-by-joint greedy (benchmarks/reconstruct.py, mean root-relative mm): exact lengths,
    # exact 2D 32.7 -> 31.8, 2 px 50.2 -> 50.7 (noise seed 1: 50.9 -> 48.7); 20 deg down 2 px
    # 55.2 -> 49.4; height only 2 px 66.8 -> 65.5 (seed 1 68.7 -> 64.1), 20 deg down 103.9 ->
    # 96.7; no camera 67.5 -> 66.8; 20 % missing 70.5 -> 68.3.
    # (Several poses are scored together, stacked along the frames -- every cost is per
    # frame -- up to POSE_BATCH_FRAMES stacked frames at a time.)
    pose_cost = np.full((N, K), np.inf)
    scored = [k for k in range(K) if valid[:, k].any()]
    per_batch = max(1, POSE_BATCH_FRAMES // max(N, 1))
    for batch in (scored[i:i + per_batch] for i in range(0, len(scored), per_batch)):
        M = len(batch)
        Xk = np.full((M * N, NUM_JOINTS, 3), np.nan)
        Xk[:, key] = np.concatenate([P[:, k] for k in batch])
        rays_k = np.concatenate([rays] * M)
        rows = np.arange(M * N)
        cost = np.zeros(M * N)
        for level in GROUP_LEVELS:                 # each group's best combination, in order
            for g in level:
                cand, unary, _ = _group_candidates(g, rays_k, Xk, L)
                pick = np.argmin(unary, axis=1)
                cost += unary[rows, pick]
                Xk[:, list(g)] = cand[rows, pick]
        for i, k in enumerate(batch):
            pose_cost[:, k] = np.where(valid[:, k], cost[i * N:(i + 1) * N] + _tilt_cost(P[:, k], elevation_deg),
                                       np.inf)

    # 3. One pose per frame, over the whole sequence.
    tri = np.where(valid[..., None, None], P, np.nan).reshape(N, K, 9)
    none = ~valid.any(axis=1)
    pose_cost[none] = 0.0
    tri_choice = _coarse_to_fine(tri[None], pose_cost[None], w_acc, fps,
                                 unary_exponent=TRIANGLE_UNARY_EXPONENT)[0]
    X = np.full((N, NUM_JOINTS, 3), np.nan)
    X[:, key] = P[np.arange(N), tri_choice]
    X[none] = np.nan

    return KeyTrianglePath(X, rays, L, valid, pose_cost, tri_choice, none, float(sigma_acc), float(w_acc))


def lift_global(uv: np.ndarray, camera: Camera, skeleton: Skeleton, *, fps: float = 30.0,
                overrides: dict | None = None, key_path: KeyTrianglePath | None = None,
                elevation_deg: float = 0.0) -> tuple[np.ndarray, dict]:
    """3D joints with sequence-wide choices.

    Parameters
    ----------
    uv : (N, 16, 2) pixels, NaN for missing; camera; skeleton (metres)
    fps : frames per second (sets the acceleration scale)
    overrides : {(frame, joint): 0 near | 1 far}
    key_path : :func:`key_triangle_path` of these same arguments, when the caller
        already has it (not recomputed; not modified)
    elevation_deg : degrees the camera looks down, when known (0: level or unknown); the
        key triangle's tilt prior expects the trunk's top to lean toward the camera by it

    Returns joints_cam (N, 16, 3) metres, camera frame, and diagnostics.
    """
    uv = np.asarray(uv, dtype=float)
    N = uv.shape[0]
    kp = key_triangle_path(uv, camera, skeleton, fps, elevation_deg) if key_path is None else key_path
    X, rays, L, w_acc = kp.X.copy(), kp.rays, kp.L, kp.w_acc
    valid, pose_cost, tri_choice, none, sigma_acc = kp.valid, kp.pose_cost, kp.tri_choice, kp.none, kp.sigma_acc

    # 4. Near/far of every joint, chosen jointly within small groups
    # (a parent's choice changes its children's candidates), group level by level.
    overrides = overrides or {}
    decisions = {}
    trunk_axes = np.stack(trunk_frame(X), axis=-1)
    down_cam = world_down_cam(elevation_deg)          # the gait's and the floor's vertical
    gait_info = {"applied": False}
    for li, level in enumerate(GROUP_LEVELS):
        per_group = [_group_candidates(g, rays, X, L) for g in level]
        if ARM_LEVEL == li and GAIT_W > 0:        # the legs are placed: does the body walk?
            thighs, gait_info = gait_thighs(X, fps, trunk_axes[:, :, 2], down_cam)
            for g, (cand, unary, _) in zip(level, per_group) if thighs is not None else ():
                side = 0 if g[0] == _J["right_elbow"] else 1
                shoulder = X[:, _J["right_shoulder" if side == 0 else "left_shoulder"]]
                unary += _gait_cost(cand[:, :, 0], shoulder, trunk_axes, thighs[:, side])
        K = max(c.shape[1] for c, _, _ in per_group)
        D = max(c.shape[2] * 6 for c, _, _ in per_group)
        Xs = np.full((len(level), N, K, D), np.nan)
        Us = np.full((len(level), N, K), np.inf)
        for b, (g, (cand, unary, combos)) in enumerate(zip(level, per_group)):
            C, G = cand.shape[1], cand.shape[2]
            Xs[b, :, :C, :6 * G] = _motion_state(cand, X[:, PARENTS[g[0]]], trunk_axes)
            Xs[b, :, :C, 6 * G:] = 0.0
            Us[b, :, :C] = unary
            Us[b, :, C:] = np.inf
            for (t, jj), c in overrides.items():
                if jj in g and t < N:
                    allowed = combos[:, g.index(jj)] == c
                    Us[b, t, :C][~allowed] = np.inf
        Xv, w_vel = None, 0.0
        still = planted.leg_still_steps(level, uv, X, camera, fps) if li == LEG_LEVEL else None
        if li == LEG_LEVEL and planted.ANKLE_SPEED_M_S > 0:
            Xv, w_vel = planted.ankle_velocity_terms(per_group, still, fps, K)
        choice = _coarse_to_fine(Xs, Us, w_acc, fps, Xv, w_vel, unary_exponent=LIMB_UNARY_EXPONENT)
        if li == LEG_LEVEL and planted.FLOOR_W > 0:
            # planted ankles on the floor the first choices stand on, then the legs again
            floor_cost = planted.floor_costs(per_group, choice, still, down_cam, K)
            if floor_cost is not None:
                choice = _coarse_to_fine(Xs, Us + floor_cost, w_acc, fps, Xv, w_vel,
                                         unary_exponent=LIMB_UNARY_EXPONENT)
        for b, (g, (cand, unary, combos)) in enumerate(zip(level, per_group)):
            k = choice[b]
            for i, j in enumerate(g):
                X[:, j] = cand[np.arange(N), k, i]
                decisions[j] = combos[k, i]
    alt = np.where(np.isfinite(pose_cost), pose_cost, np.nan)
    diag = {
        "key_triangle": {
            "solutions_per_frame": np.bincount(valid.sum(axis=1), minlength=5).tolist(),
            "frames_without_solution": int(none.sum()),
            "chosen_pose_mean_cost": float(np.nanmean(pose_cost[np.arange(N), tri_choice])),
            "alternative_pose_mean_cost": [None if np.all(np.isnan(alt[:, k])) else float(np.nanmean(alt[:, k]))
                                           for k in range(pose_cost.shape[1])],
        },
        "accel_scale_m_per_frame2": float(sigma_acc),
        "far_choices_per_joint": {JOINT_NAMES[j]: int(c.sum()) for j, c in decisions.items()},
        "gait_coupling": gait_info,
    }
    return X, diag
