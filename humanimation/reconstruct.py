"""2D tracks -> 3D motion: the one entry point every front end calls."""

from __future__ import annotations

import time

import numpy as np

from .camera import Camera
from .checks import check_noise_px, require_key_triangle_seen
from .errors import InputError
from .io.motion import Motion
from .io.tracks import Tracks
from .skeleton import JOINT_NAMES, KEY_JOINTS, Skeleton

#: Methods, best first; the first is the default.
METHODS = ("sequence", "global", "seed")
DEFAULT_METHOD = METHODS[0]


def check_method(method: str) -> str:
    """The method to run for ``method`` ("default" -> :data:`DEFAULT_METHOD`); InputError if unknown.
    Commands call it before any work, so that a typo fails at once and not per clip."""
    if method == "default":
        return DEFAULT_METHOD
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (choose from {', '.join(METHODS)}, or default)")
    return method


def _method_parameters(method: str) -> dict:
    """The constants a method ran with, for the motion file."""
    if method == "seed":
        return {}
    from .lift import global_choice as g
    from .lift import limits as lim
    from .lift import planted as pl
    from .lift import pose_prior as pp
    out = {"accel_scale_m_s2": g.ACCEL_SCALE_M_S2, "limit_scale_rad": g.LIMIT_SCALE_RAD,
           "lengthen_scale": g.LENGTHEN_SCALE, "tilt_w": g.TILT_W, "tilt_deg": g.TILT_DEG,
           "ankle_speed_m_s": pl.ANKLE_SPEED_M_S, "planted_m_s": pl.PLANTED_M_S,
           "floor_w": pl.FLOOR_W, "floor_free_m": pl.FLOOR_FREE_M, "floor_scale_m": pl.FLOOR_SCALE_M,
           "floor_percentile": pl.FLOOR_PERCENTILE,
           "forearm_w": lim.FOREARM_W, "head_forward_deg": lim.HEAD_FORWARD_DEG,
           "head_free_deg": lim.HEAD_FREE_DEG, "pose_prior_weight": pp.WEIGHT,
           "pose_prior_bandwidth": pp.BANDWIDTH, "pose_prior_tables": pp.PRIOR_PATH.name}
    if method == "sequence":
        from .refine import floor as fl
        from .refine import pipeline as p
        from .refine import proportions as q
        from .refine import sequence as s
        from .refine import tracks2d as t2
        out.update({"bone_sigma": s.BONE_SIGMA, "key_and_trunk_sigma": s.KEY_SIGMA, "spine_sigma": s.SPINE_SIGMA,
                    "length_prior_sigma": s.LENGTH_PRIOR_SIGMA, "trunk_prior_sigma": s.TRUNK_PRIOR_SIGMA,
                    "known_length_sigma": s.KNOWN_LENGTH_SIGMA, "symmetry_sigma": s.SYMMETRY_SIGMA,
                    "focal_prior_sigma": s.FOCAL_PRIOR_SIGMA, "accel_m_s2": s.ACCEL_M_S2,
                    "robust_scale": s.ROBUST_SCALE, "choice_cutoff_hz": p.CHOICE_CUTOFF_HZ,
                    "choice_cutoff_min_hz": p.CHOICE_CUTOFF_MIN_HZ, "cutoff_ref_noise_torsos": p.CUTOFF_REF_NOISE,
                    "cutoff_ref_fps": p.CUTOFF_REF_FPS, "cutoff_exponent": p.CUTOFF_EXPONENT,
                    "smooth_above_px": p.SMOOTH_ABOVE_PX, "noise_floor_torsos": t2.NOISE_FLOOR_TORSO,
                    "max_iterations": s.MAX_ITER,
                    "height_chain_sigma": s.HEIGHT_CHAIN_SIGMA, "fit_pose_prior_weight": s.POSE_PRIOR_W,
                    "fit_pose_prior_joints": [JOINT_NAMES[k] for k in s.PRIOR_JOINTS],
                    "proportion_percentile": q.PERCENTILE, "proportion_floor": q.FLOOR,
                    "proportion_ceiling": q.CEILING, "limb_stretch": round(float(np.exp(s.LIMB_STRETCH_LOG)), 4),
                    "limb_stretch_sigma": s.LIMB_STRETCH_SIGMA,
                    "choice_limb_factor": p.CHOICE_LIMB_FACTOR, "level_view_deg": p.LEVEL_VIEW_DEG,
                    "upright_bones": list(q.UPRIGHT_BONES), "chain_slack": p.CHAIN_SLACK,
                    "focal_chain_tol": p.FOCAL_CHAIN_TOL, "floor": p.FLOOR, "floor_sigma_m": s.FLOOR_SIGMA_M,
                    "floor_loss": "cauchy", "floor_tilt_sigma": s.FLOOR_TILT_SIGMA, "floor_roll_sigma": s.FLOOR_ROLL_SIGMA,
                    "floor_min_spread_torso": fl.FLOOR_MIN_SPREAD_TORSO, "planted_min_s": fl.PLANTED_MIN_S,
                    "planted_gap_s": p.PLANTED_GAP_S})
    return out


def _why_no_key_triangle(uv, skeleton: Skeleton, camera: Camera, diag: dict) -> str:
    """Why no frame was placed (for an error message): the seed's frame-0 calibration, else
    the commonest reason the key triangle has no pose."""
    from collections import Counter

    from .calibrate.p3p import key_triangle_poses
    calibration = diag.get("calibration")
    if calibration and not calibration.get("success"):
        return (f"the paper's frame-0 calibration (Lowe's method on the key triangle) failed: "
                f"{calibration.get('reason')}; every later frame starts from it (another method enumerates "
                f"every pose of the key triangle: --method global or sequence)")
    poses = key_triangle_poses(uv[:, list(KEY_JOINTS)], skeleton.key_triangle_m(), camera)
    reasons = Counter(r or "no real solution in front of the camera" for r, n in zip(poses.reason, poses.n_solutions)
                      if n == 0)
    if not reasons:
        return "every frame's key triangle has a pose, but no body could be built on it"
    reason, count = reasons.most_common(1)[0]
    return (f"the key triangle (shoulders and chest) has no pose in {sum(reasons.values())} of {len(uv)} frames, "
            f"most often because of {reason} ({count} frames); check the tracks, the camera and the "
            f"person's size")


def reconstruct(tracks: Tracks, *, camera: Camera | None = None, skeleton: Skeleton | None = None,
                height_m: float | None = None, method: str = "default", frames=None,
                overrides: dict | None = None, butterworth_hz: float | None = None,
                noise_px: float | None = None, progress=None) -> Motion:
    """3D joints of every frame from 2D tracks.

    Parameters
    ----------
    tracks : 2D joint pixels per frame
    camera : intrinsics; None = :meth:`Camera.default` for the tracks' image size
    skeleton : the person's bone lengths; or give ``height_m`` for default proportions
    method : "default", or one of :data:`METHODS` ("seed" = the paper as written)
    frames : callable t -> RGB uint8 image (H, W, 3), optional: for the brightness cue
    overrides : {(frame, joint index): 0 near | 1 far}
    butterworth_hz : optional cut-off of a zero-lag Butterworth low-pass applied
        to the 3D result (:func:`humanimation.refine.butterworth.butterworth_lowpass`,
        order 4 per pass, per gap-free segment)
    noise_px : the tracks' 2D error per coordinate in pixels, when known (0 for exact
        projections); None: estimated, never below 2 % of the torso's image length
        (``sequence`` only: :func:`humanimation.refine.pipeline.lift_sequence`)
    progress : optional callable ``(stage, done, total)`` told as the work
        advances (``sequence``: stage "choices" once, then "fit" per solver
        iteration, of at most ``total``)

    Returns
    -------
    Motion with ``joints_cam`` (N, 16, 3) metres in the camera frame.
    """
    method = check_method(method)
    if noise_px is not None:
        noise_px = check_noise_px(noise_px, "the 2D noise")
    lengths_known = skeleton is not None
    if skeleton is None:
        if height_m is None:
            raise InputError("give the person's skeleton or height")
        skeleton = Skeleton.from_height(height_m)
    if camera is None:
        camera = Camera.default(tracks.image_size)
        camera_note = "default (no camera given)"
    else:
        camera_note = "given"
    if tuple(camera.image_size) != tuple(tracks.image_size):
        raise InputError(f"camera image size {list(camera.image_size)} differs from the tracks' {list(tracks.image_size)}")
    uv = np.where(tracks.visible()[..., None], tracks.uv, np.nan)
    require_key_triangle_seen(uv)

    start = time.perf_counter()
    if method == "seed":
        from .lift.seed import lift_seed
        joints, diag = lift_seed(uv, camera, skeleton, frames=frames, overrides=overrides)
    elif method == "global":
        from .lift.global_choice import lift_global
        joints, diag = lift_global(uv, camera, skeleton, fps=tracks.fps, overrides=overrides)
    else:
        from .refine.pipeline import lift_sequence
        joints, diag, skeleton, camera = lift_sequence(
            uv, camera, skeleton, fps=tracks.fps, confidence=tracks.confidence,
            estimate_focal=camera_note != "given", overrides=overrides,
            lengths_known=lengths_known, noise_px=noise_px, progress=progress)
    if butterworth_hz is not None:
        from .refine.butterworth import butterworth_lowpass
        joints, short = butterworth_lowpass(joints, tracks.fps, cutoff_hz=butterworth_hz)
        diag = dict(diag)
        diag["butterworth"] = {"cutoff_hz": float(butterworth_hz), "order_per_pass": 4, "zero_lag": True,
                               "segments_too_short": int(short)}
    elapsed = time.perf_counter() - start
    if not np.isfinite(joints[:, list(KEY_JOINTS)]).all(axis=(1, 2)).any():      # nothing was placed
        raise InputError(f"no frame could be reconstructed ({len(joints)} frames, method {method}): "
                         f"{_why_no_key_triangle(uv, skeleton, camera, diag)}")

    reproj = np.linalg.norm(camera.project(joints) - uv, axis=-1)
    diag = dict(diag)
    diag.update({
        "parameters": _method_parameters(method),
        "camera": camera_note,
        "seconds": round(elapsed, 4),
        "reprojection_px_mean": float(np.nanmean(reproj)) if np.isfinite(reproj).any() else None,
        "reprojection_px_per_frame": [None if not np.isfinite(r).any() else round(float(np.nanmean(r)), 3)
                                      for r in reproj],
        "frames_without_3d": int((~np.isfinite(joints).all(axis=(1, 2))).sum()),
    })
    return Motion(joints, tracks.fps, camera, method, dict(skeleton.bone_lengths_m), diag, uv=tracks.uv)
