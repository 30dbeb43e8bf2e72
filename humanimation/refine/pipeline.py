"""The ``sequence`` method: global choices, then joint refinement of the whole sequence."""

from __future__ import annotations

import numpy as np

from ..camera import Camera
from ..checks import require_key_triangle_seen
from ..lift.global_choice import key_triangle_path, lift_global
from ..lift.limits import trunk_frame
from ..skeleton import JOINT_INDEX, JOINT_NAMES, KEY_JOINTS, LIMB_BONES, Skeleton, bone_key
from .butterworth import butterworth_lowpass
from .floor import planted_mask
from .proportions import key_triangle_depth_m, lengths_from_projections
from .sequence import HEIGHT_CHAIN, KNOWN_LENGTH_SIGMA, LENGTH_PRIOR_SIGMA, chain_length_m, refine_sequence
from .tracks2d import (RELATIVE_GAP_S, estimate_noise_px, find_glitches, find_swaps, interpolate_gaps,
                       interpolate_gaps_with_parents, noise_floor_px,
                       short_gaps, torso_px)

#: A planted ankle's stance is read through gaps in its track up to this long (seconds):
#: with 20 % of the points missing at random, reading only the seen frames broke the hops'
#: stances (planted 80 -> 10 % of the ankle-frames, floor points 643 -> 79 at yaw 60).
PLANTED_GAP_S = 0.05
#: Floor on the reprojection sigma, pixels (tracks are never better than this).
MIN_SIGMA_PX = 0.5
#: Tracks noisier than this (estimated, pixels) are low-passed (Butterworth, zero lag)
#: before the near/far choices, at :func:`choice_cutoff_hz`.
SMOOTH_ABOVE_PX = 0.5
#: The choices' cut-off for the reference noise density (below), and the highest, Hz.
CHOICE_CUTOFF_HZ = 6.0
#: ... the lowest, Hz.
CHOICE_CUTOFF_MIN_HZ = 2.0
#: The reference noise: white noise of this many torso lengths (image distance neck ->
#: mid-hip, median over the frames) per point at CUTOFF_REF_FPS: 2 px on the benchmark's
#: 72 px torsos at 120 frames a second, where 6 Hz was measured best.
CUTOFF_REF_NOISE = 2.0 / 72.0
CUTOFF_REF_FPS = 120.0
#: The cut-off falls as the noise's density (variance per hertz: (noise / torso)^2 / fps)
#: to the power -CUTOFF_EXPONENT: the frequency where the motion's spectrum meets the
#: noise's comes down as the noise goes up.
CUTOFF_EXPONENT = 1.0 / 3.0


def choice_cutoff_hz(noise_px: float, torso_length_px: float, fps: float) -> float:
    """The low-pass cut-off of the tracks the choices see, Hz: CHOICE_CUTOFF_HZ at the
    reference noise density (CUTOFF_REF_NOISE torsos at CUTOFF_REF_FPS), lower for noisier
    tracks, fewer frames a second or a smaller body in the image, by the density to the
    power -CUTOFF_EXPONENT, within [CHOICE_CUTOFF_MIN_HZ, CHOICE_CUTOFF_HZ].  Measured
    (docs/methods.md, session 11), height only, mean root-relative mm of the 8 cases, fixed
    6 Hz / this (both with the floor term before its in-place rule): 120 fps 2 px 47.9 / 47.6, 5 px 72.3 / 66.5; 60 fps 2 px 58.5 / 61.3 (noise
    seed 1 53.9 / 54.8), 5 px 86.2 / 82.4; 30 fps 2 px 73.5 / 67.2 (seed 1 70.0 / 62.0), 5 px
    116.0 / 94.7; 30 fps 2 px exact lengths 64.7 / 60.5."""
    if not (np.isfinite(noise_px) and np.isfinite(torso_length_px) and torso_length_px > 0 and noise_px > 0):
        return CHOICE_CUTOFF_HZ
    density = (noise_px / torso_length_px) ** 2 / fps
    ref = CUTOFF_REF_NOISE ** 2 / CUTOFF_REF_FPS
    return float(np.clip(CHOICE_CUTOFF_HZ * (density / ref) ** -CUTOFF_EXPONENT,
                         CHOICE_CUTOFF_MIN_HZ, CHOICE_CUTOFF_HZ))


#: The fit's reprojection sigma, as a multiple of the tracks' estimated white
#: noise (:func:`estimate_noise_px`): what the 2D residuals must absorb is more
#: than the frame-to-frame jitter -- slowly varying track errors, and a body whose
#: joints are not the rigid skeleton's.  Measured (benchmarks/reconstruct.py, mean
#: root-relative mm, factor 1 / 3): exact lengths 2 px 46.6 / 43.7 (noise seed 1
#: 47.0 / 43.3), 5 px 67.2 / 64.4, 20 deg down 45.1 / 42.8; height only 2 px 60.3 /
#: 59.8, 5 px 82.7 / 81.7, no camera 61.6 / 60.1, 20 % missing 66.9 / 65.7; exact 2D
#: unchanged (the floor MIN_SIGMA_PX holds); factors 2 / 4: 44.1 / 43.5 (exact
#: lengths, 2 px).  A fit that trusts the white-noise sigma follows the noise into
#: depth (more iterations made it worse: 46.6 after 4, 51.4 after 16).
SIGMA_FACTOR = 3.0


#: When the bone lengths are estimated (only a height given) and the camera looks
#: at the body about level (:data:`LEVEL_VIEW_DEG`), the near/far choices use the
#: limb bones (upper arm, forearm, thigh, shank) this much shorter than estimated;
#: the fit then starts from the estimate itself.  Measured (benchmarks/reconstruct.py
#: --height-only, mean root-relative MPJPE of the 8 cases, factor 1 / 0.97, applied
#: at every elevation): level, 2 px 57.8 / 50.7 mm (all 8 cases better), exact 2D
#: 54.9 / 46.9, 5 px 78.0 / 73.7, 20 % missing 62.5 / 55.3; camera 10 deg down
#: 70.5 / 67.8, but 20 deg down 85.7 / 94.2 and 30 deg down 91.1 / 97.9; the
#: Pose2Sim 2D reference lifted, cam01 108 / 79, cam02 131 / 128 (docs/methods.md,
#: session 7).  Why is not established.  The hypothesis it was tried on: a limb
#: taken too long has two candidates apart in every frame and cannot cross from near
#: to far where the real limb turns through the image plane, one taken too short
#: can.  But with the exact lengths any shortening hurts (0.99: 40.7 -> 44.2 mm at
#: 2 px; 0.97: 43.0), so it is not a general "err short" rule; it is applied to
#: estimated lengths only, whose single bones are off by up to +-10 %, and only
#: where the estimate's premise holds (a camera that looks down never sees a
#: standing leg parallel to the image: refine/proportions.py).
CHOICE_LIMB_FACTOR = 0.97
#: The camera counts as about level when the body's trunk, as the choices' key
#: triangle places it (:func:`~humanimation.lift.global_choice.key_triangle_path`),
#: leans its top toward the camera by less than this (median over the sequence;
#: :func:`view_elevation_deg`).  That median is the camera's
#: elevation plus the person's own lean: on the 8 cases it came out -15..9 deg with
#: a level camera, -7..13 at 10 deg down, 13..23 at 20, 18..33 at 30; the Pose2Sim
#: cameras (18-22 deg down) 5 (cam01, the subject leans away from it) and 16 (cam02).
#: With this gate: level 50.7, 10 deg down 67.7, 20 deg down 85.7, 30 deg down 91.1
#: (then, with the upright bones corrected at views that read looking down,
#: proportions.UPRIGHT_BONES: 66.5, 76.6, 74.4).
LEVEL_VIEW_DEG = 10.0
#: A person who travels over a level floor carries the key triangle at a nearly constant
#: height above it (the chest bobs a few cm while walking), so its path, each frame's
#: centroid at its depth (camera frame), lies in a plane parallel to the floor, and the
#: slope of its height against its depth is the camera's elevation (an unrolled camera:
#: its x axis level).  The depths are P3P's on the table's triangle, right up to one
#: factor, which the slope does not see; their jitter is small against a travel of
#: metres.  Read when the depths spread by at least TRAVEL_MIN_SD_M (standard deviation
#: over the frames; :func:`travel_elevation_deg`).  On the 7 shared mocap clips at yaw 0
#: / 60, 2 px, low-passed, with the camera level / 10 / 20 deg down: the walks, hops,
#: lambada and zombie walk (depth spread 0.5-1.4 m) within 1.5 deg of the truth but the
#: mj walk at yaw 60 (spread 0.28 m: 8 deg off); the dance at yaw 0 (1.2 m, it crouches as
#: it goes) 2-5 deg off; the charleston (0.1 m) 0-18 deg off.  The trunk's own lean, read
#: instead where nobody travels, came out 8 deg for the frontal walk 20 deg down and -15
#: deg level.
TRAVEL_MIN_SD_M = 0.5


def travel_elevation_deg(uv: np.ndarray, depth_m: np.ndarray, camera: Camera) -> tuple[float, float]:
    """The camera's elevation from the key triangle's path, degrees (positive: looking
    down), and the spread of its depths (standard deviation, metres): NaN for the
    elevation when they spread less than :data:`TRAVEL_MIN_SD_M` or fewer than 10
    frames have a depth.

    uv : (N, 16, 2) pixels; depth_m : (N,) metres, the key triangle's centroid's depth per
    frame (:func:`~.proportions.key_triangle_depth_m`), NaN where unknown."""
    c = np.mean(uv[:, list(KEY_JOINTS)], axis=1)                     # (N, 2) pixels
    ok = np.isfinite(c).all(axis=-1) & np.isfinite(depth_m)
    if ok.sum() < 10:
        return float("nan"), float("nan")
    ray = camera.rays(c[ok])                                          # (M, 3) unit, camera frame
    Z = np.asarray(depth_m, dtype=float)[ok]
    Y = ray[:, 1] / ray[:, 2] * Z                                     # metres, camera frame
    spread = float(np.std(Z))
    if spread < TRAVEL_MIN_SD_M:
        return float("nan"), spread
    slope = np.polyfit(Z, Y, 1)[0]                                    # dY/dZ = -tan(elevation)
    return float(np.degrees(np.arctan(-slope))), spread


#: The limb bones :data:`CHOICE_LIMB_FACTOR` applies to.
LIMB_BONE_KEYS = tuple(bone_key(p, c) for p, c in LIMB_BONES)
#: The estimated lengths are taken this much longer (choices and fit) when the
#: view reads level by the trunk *and* by the legs (:func:`legs_elevation_deg`,
#: from a first round of choices; both below :data:`LEVEL_VIEW_DEG`).  A standing
#: height's bones (:data:`~.sequence.HEIGHT_CHAIN`) are 1.04 x what the
#: anthropometric table stacks for that height -- their joint centres do not stand
#: straight above each other: 1.037-1.044 on the 7 shared CMU clips' rigs, 1.041
#: for the Pose2Sim subject -- but the estimate (refine/proportions.py) is already
#: a little long on some motions, so the value is the one that did best over all 7
#: clips (yaw 0 / 60, 2 px, noise seeds 0 and 1; root-relative / camera-frame mm,
#: slack 1.00 / 1.02 / 1.03 / 1.04): the benchmark's 4 clips 50.7 / 180, 49.3 /
#: 126, 49.0 / 114, 49.5 / 114 (seed 1: 52.0 / 179, 50.2 / 127, 49.5 / 113,
#: 49.8 / 110); the 3 ASF/AMC clips (charleston, lambada, zombie; no other rule
#: was measured on them) 75.6 / 116, 78.2 / 85, 78.4 / 96, 79.1 / 121 (seed 1:
#: 79.4 / 120, 78.3 / 89, 79.1 / 102, 80.0 / 129) -- root-relative within the
#: choices' chaos, camera frame best at 1.02-1.03 over both sets.  The gate: under
#: a camera that looks down the estimate's legs come out short, its common factor
#: then already makes the other bones too long (the Pose2Sim cam01, read level by
#: its trunk, 5 deg, but 15 deg by its legs: bones 1.03-1.09 x the truth); gated by
#: the trunk alone, cam01 went 79 / 80 -> 85 / 154 mm (at 1.04).  With the gate
#: the Pose2Sim reference lifted is unchanged (cam01 79, cam02 121), and so are 20
#: and 30 deg down.
CHAIN_SLACK = 1.03
#: Frames a second per reading of the legs' elevation (the first round of choices
#: runs on the tracks taken down to about this rate, and on at most
#: :data:`ELEVATION_READ_FRAMES` of them: a median over the clip, not a pose).
ELEVATION_READ_HZ = 30.0
ELEVATION_READ_FRAMES = 300
#: Without a camera file the fit estimates the focal length, and the image ties it
#: to the body's size (a body farther away and bigger, under a longer focal, looks
#: the same but for perspective, which a person 4.5 m away barely shows).  The
#: height is the only anchor of the size, so an estimate that moved the height's
#: chain more than this (|log|; the chain's prior sigma is
#: :data:`~.sequence.HEIGHT_CHAIN_SIGMA`, 0.02) traded the focal against the size,
#: and the fit is made again with the focal held at the default.  Measured (no
#: camera, height only, 2 px, with a slack of 1.04): the chain moved 1.10 and 1.23 x
#: on the dance (focal 1 022 and 903 px for a true 1 000, default 1 088), at most
#: 1.013 x on the other 6 cases (focal 1 066-1 104); with the camera given the
#: dance's chain moves 1.04-1.05 x.  Mean root-relative mm: estimated 55.3 (dance
#: 78 / 121), held everywhere 50.0, this rule 49.4; with the slack at 1.03, 49.2
#: (noise seed 1: 49.7); no slack, 53.5 -> 50.6 (docs/methods.md).
FOCAL_CHAIN_TOL = 0.08


#: Hold planted ankles near one floor plane in the fit (:data:`~.sequence.FLOOR_SIGMA_M`,
#: :mod:`.floor`).
FLOOR = True


def _median_elevation_deg(up: np.ndarray) -> float:
    """Elevation, degrees, of the median of directions ``up`` (N, 3), camera frame (any
    length; NaN or zero rows skipped): positive when they lean their top toward the
    camera (the camera's -z).  NaN when there is none."""
    n = np.linalg.norm(up, axis=-1)
    ok = np.isfinite(up).all(axis=-1) & (n > 0)
    if not ok.any():
        return float("nan")
    u = np.median(up[ok] / n[ok, None], axis=0)
    return float(np.degrees(np.arcsin(np.clip(-u[2] / np.linalg.norm(u), -1.0, 1.0))))


def view_elevation_deg(joints_cam: np.ndarray) -> float:
    """Degrees the trunk of ``joints_cam`` (N, 16, 3) metres, camera frame, leans its top
    toward the camera: the median of its up axis (:func:`~humanimation.lift.limits.trunk_frame`)
    over the frames, as an elevation (positive: seen from above, as by a camera looking
    down at an upright person).  NaN when no frame has a trunk."""
    return _median_elevation_deg(trunk_frame(joints_cam)[1])


def legs_elevation_deg(joints_cam: np.ndarray) -> float:
    """Degrees the legs of ``joints_cam`` (N, 16, 3) metres, camera frame, lean their top
    toward the camera: the median direction from the ankles' midpoint to the hips'
    midpoint, as an elevation (positive: seen from above).  Less of a person's own
    lean than the trunk's (:func:`view_elevation_deg`): through a gait cycle the legs
    swing about the vertical.  NaN when no frame has both legs."""
    j = JOINT_INDEX
    hips = 0.5 * (joints_cam[:, j["right_hip"]] + joints_cam[:, j["left_hip"]])
    ankles = 0.5 * (joints_cam[:, j["right_ankle"]] + joints_cam[:, j["left_ankle"]])
    return _median_elevation_deg(hips - ankles)


def _reading_sample(uv: np.ndarray, fps: float) -> tuple[np.ndarray, float]:
    """The tracks a reading of the view runs on: every s-th frame (about
    :data:`ELEVATION_READ_HZ`), at most :data:`ELEVATION_READ_FRAMES` of them, from the
    middle of the clip; returns them and their frame rate."""
    step = max(1, int(round(fps / ELEVATION_READ_HZ)))
    sub = uv[::step]
    if len(sub) > ELEVATION_READ_FRAMES:
        start = (len(sub) - ELEVATION_READ_FRAMES) // 2
        sub = sub[start:start + ELEVATION_READ_FRAMES]
    return sub, fps / step


def choice_skeleton(estimated: Skeleton) -> Skeleton:
    """The skeleton the choices use when the lengths are estimated: limbs x :data:`CHOICE_LIMB_FACTOR`."""
    return Skeleton({k: v * (CHOICE_LIMB_FACTOR if k in LIMB_BONE_KEYS else 1.0)
                     for k, v in estimated.bone_lengths_m.items()})


def _view_diagnostics(elevation: float, legs_elevation: float, limb_factor: float, chain_slack: float,
                      travel: tuple[float, float]) -> dict:
    """What the view's readings decided (docs/formats.md): the readings in degrees (None where
    not read), the travel's depth spread in metres, and the factors applied."""
    def rounded(a):
        return round(a, 2) if np.isfinite(a) else None
    return {"view_elevation_deg": rounded(elevation), "legs_elevation_deg": rounded(legs_elevation),
            "travel_elevation_deg": rounded(travel[0]), "travel_depth_sd_m": rounded(travel[1]),
            "choice_limb_factor": limb_factor, "chain_slack": chain_slack}


def _round_summary(i: int, res) -> dict:
    return {"round": i, "solver": res.reason, "evaluations": res.iterations,
            "reprojection_px": round(res.reprojection_px, 3), "focal_px": round(res.focal_px, 2),
            "bone_length_cv": round(res.bone_cv, 5)}


def lift_sequence(uv: np.ndarray, camera: Camera, skeleton_prior: Skeleton, *, fps: float,
                  confidence: np.ndarray | None = None, estimate_focal: bool = False,
                  overrides: dict | None = None, sigma_px: float | None = None,
                  lengths_known: bool = False, noise_px: float | None = None,
                  progress=None) -> tuple[np.ndarray, dict, Skeleton, Camera]:
    """3D joints by global disambiguation + sequence refinement.

    uv : (N, 16, 2) pixels, NaN for missing.
    noise_px : the tracks' 2D error per coordinate, pixels, when the caller knows it (0:
        exact projections): used as given; None: the larger of the tracks' jitter
        (:func:`.tracks2d.estimate_noise_px`) and the floor of real tracks
        (:func:`.tracks2d.noise_floor_px`)
    progress : optional callable ``(stage, done, total)``: ("choices", 1, 1)
        after the choices, ("fit", i, max_iter) after each solver iteration.

    Returns joints_cam (N, 16, 3) metres; diagnostics (estimated bone lengths
    and focal length, the fit's reprojection error, which joints were inferred
    rather than seen); the estimated skeleton; the camera with the estimated
    focal length.  One pass: a second round of choices on the fitted skeleton
    was measured to make things worse (73 -> 93 mm on exact 2D).
    """
    uv = np.asarray(uv, dtype=float)
    require_key_triangle_seen(uv)
    # the white noise the tracks show, but never less than real tracks' slow errors
    white_px, floor_px = estimate_noise_px(uv), noise_floor_px(uv)
    noise_given = noise_px is not None
    noise_px = float(noise_px) if noise_given else max(white_px, floor_px)
    noise_diag = {"estimated_noise_px": round(noise_px, 3), "white_noise_px": round(white_px, 3),
                  "noise_floor_px": round(floor_px, 3), "noise_given": noise_given}
    # glitches (points off their track for a few frames) are lifted as missing points, and
    # left/right labels a detector kept exchanged for longer are exchanged back
    glitches = find_glitches(uv, fps, noise_px)
    if glitches.mask.any():
        uv = np.where(glitches.mask[..., None], np.nan, uv)
    swaps = find_swaps(uv, glitches.threshold_px, noise_px)
    if swaps.swapped.any():
        uv = swaps.apply(uv)
        confidence = None if confidence is None else swaps.apply(confidence)
    if sigma_px is None:
        sigma_px = max(SIGMA_FACTOR * noise_px, MIN_SIGMA_PX)
    uv_filled, inferred = interpolate_gaps_with_parents(uv, max(1, int(round(RELATIVE_GAP_S * fps))))
    # Choices are made on low-passed tracks when the tracks are noisy: the key
    # triangle's pose is ill-conditioned (METHOD.md), and a few pixels of noise
    # flip it; the refinement below fits the raw tracks.
    # (the choices then assume clean tracks: widening their acceleration scale by
    # the noise was measured to make them worse, 75 -> 62 mm on exact 2D)
    uv_choose = uv_filled
    cutoff_hz = choice_cutoff_hz(noise_px, torso_px(uv_filled), fps)
    if noise_px > SMOOTH_ABOVE_PX and fps > 2.2 * cutoff_hz:
        uv_choose, _ = butterworth_lowpass(uv_filled, fps, cutoff_hz=cutoff_hz)
    proportions = None
    elevation, legs_elevation, limb_factor, chain_slack = float("nan"), float("nan"), 1.0, 1.0
    choose_with = skeleton_prior
    # the camera's elevation from the person's travel, when they travel (else NaN): the
    # choices then expect the trunk's top to lean toward the camera by it (cameras look
    # level or down at people: a reading below level is taken as level there)
    depth_m = key_triangle_depth_m(uv_choose, camera, skeleton_prior)
    travel_elevation, travel_sd_m = travel_elevation_deg(uv_choose, depth_m, camera)
    tilt_deg = max(travel_elevation, 0.0) if np.isfinite(travel_elevation) else 0.0
    if not lengths_known:
        # only a height: the proportions from the tracks (:mod:`.proportions`) before the choices
        table = skeleton_prior
        skeleton_prior, proportions = lengths_from_projections(uv_choose, depth_m, camera, table, HEIGHT_CHAIN)
        choose_with = skeleton_prior
        # the view's elevation: the travel's, else the key triangle's the choices take (NaN,
        # none anywhere: neither branch)
        key_path = key_triangle_path(uv_choose, camera, skeleton_prior, fps, elevation_deg=tilt_deg)
        elevation = travel_elevation if np.isfinite(travel_elevation) else view_elevation_deg(key_path.X)
        if elevation < LEVEL_VIEW_DEG:
            # a camera about level: the choices with the limbs short; and, when the legs
            # read level too (a first round of choices on a sample of the frames), the
            # height's chain with its slack
            sample, sample_fps = _reading_sample(uv_choose, fps)
            whole = len(sample) == len(uv_choose)          # the sample is the clip: its key triangle is known
            legs_elevation = legs_elevation_deg(lift_global(sample, camera, skeleton_prior, fps=sample_fps,
                                                            key_path=key_path if whole else None,
                                                            elevation_deg=tilt_deg)[0])
            if legs_elevation < LEVEL_VIEW_DEG:
                chain_slack = CHAIN_SLACK
                skeleton_prior = skeleton_prior.scaled(CHAIN_SLACK)
            limb_factor = CHOICE_LIMB_FACTOR
            choose_with = choice_skeleton(skeleton_prior)
        elif elevation >= LEVEL_VIEW_DEG:
            # a camera that looks down: the upright bones' images are foreshortened; the lengths again
            skeleton_prior, proportions = lengths_from_projections(uv_choose, depth_m, camera, table,
                                                                   HEIGHT_CHAIN, elevation_deg=elevation)
            choose_with = skeleton_prior
    X0, gdiag = lift_global(uv_choose, camera, choose_with, fps=fps, overrides=overrides,
                            elevation_deg=tilt_deg)
    X0, _ = interpolate_gaps(X0)
    if progress is not None:
        progress("choices", 1, 1)
    if not np.isfinite(X0).all():
        # a joint never seen in any frame (or hanging from one) cannot be placed:
        # keep the sequence-wide choices and say why the fit was skipped
        never = [JOINT_NAMES[j] for j in range(X0.shape[1]) if not np.isfinite(X0[:, j]).all()]
        gdiag = dict(gdiag)
        gdiag["refinement_skipped"] = f"joints never placed in any frame: {', '.join(never)}"
        return X0, {"global_choice": gdiag, **noise_diag,
                    "glitches": glitches.summary(), "swaps": swaps.summary(),
                    "inferred_fraction": float(inferred.mean()), "focal_estimated": False,
                    "focal_rejected": None,
                    **_view_diagnostics(elevation, legs_elevation, limb_factor, chain_slack,
                                        (travel_elevation, travel_sd_m)),
                    "estimated_bone_lengths_m": dict(skeleton_prior.bone_lengths_m),
                    "estimated_focal_px": float(camera.focal_px)}, skeleton_prior, camera
    # planted: from the low-passed tracks (white noise alone moves a point faster than a foot),
    # through short gaps too (a point missing for a frame breaks no stance), not long ones
    known = ~inferred | short_gaps(inferred, max(1, int(round(PLANTED_GAP_S * fps))))
    floor = planted_mask(np.where(known[..., None], uv_choose, np.nan), X0, camera, fps) if FLOOR else None

    def fit(with_focal: bool):
        return refine_sequence(X0, uv, camera, skeleton_prior, fps=fps, confidence=confidence, sigma_px=sigma_px,
                               floor=floor,
                               estimate_focal=with_focal,
                               length_prior_sigma=KNOWN_LENGTH_SIGMA if lengths_known else LENGTH_PRIOR_SIGMA,
                               from_height=not lengths_known,
                               on_iteration=None if progress is None else (lambda i, n: progress("fit", i, n)))

    res = fit(estimate_focal)
    history = [_round_summary(0, res)]
    focal_rejected = None
    if estimate_focal and not lengths_known:
        drift = float(np.log(chain_length_m(res.skeleton.bone_lengths_m) / chain_length_m(skeleton_prior.bone_lengths_m)))
        if abs(drift) > FOCAL_CHAIN_TOL:
            # the focal traded against the body's size: held at the default, fitted again
            focal_rejected = (f"the estimate, {res.focal_px:.0f} px, moved the height's chain "
                              f"{np.exp(drift):.3f} x (more than {np.exp(FOCAL_CHAIN_TOL):.3f} x)")
            estimate_focal = False
            res = fit(False)
            history.append(_round_summary(1, res))
    X, skeleton, cam = res.joints_cam, res.skeleton, res.camera
    diag = {
        **noise_diag,
        "glitches": glitches.summary(),
        "swaps": swaps.summary(),
        "reprojection_sigma_px": round(sigma_px, 3),
        "choices_on_lowpassed_tracks": bool(uv_choose is not uv_filled),
        "choices_cutoff_hz": round(cutoff_hz, 3) if uv_choose is not uv_filled else None,
        "rounds": history,
        "global_choice": gdiag,
        "proportions_from_tracks": proportions,
        **_view_diagnostics(elevation, legs_elevation, limb_factor, chain_slack,
                            (travel_elevation, travel_sd_m)),
        "estimated_bone_lengths_m": {k: round(v, 4) for k, v in skeleton.bone_lengths_m.items()},
        "estimated_focal_px": float(cam.focal_px),
        "focal_estimated": bool(estimate_focal),
        "focal_rejected": focal_rejected,
        "inferred_fraction": float(inferred.mean()),
        "inferred": inferred.astype(np.int8),   # (N, 16): 1 where the joint was not seen or was a glitch (placed by the fit)
        "floor": res.floor,
    }
    if floor is not None:
        diag["planted"] = floor.astype(np.int8)  # (N, 16): 1 where an ankle was taken to stand on the floor
    return X, diag, skeleton, cam
