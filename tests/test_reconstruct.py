"""Reconstruction methods on real CMU motion capture seen by a virtual camera."""

import numpy as np
import pytest

from humanimation.camera import Camera
from humanimation.errors import InputError
from humanimation.io import Tracks
from humanimation.lift.brightness import brightness_choice
from humanimation.lift.limits import TWIST_DEG, twist_violation, violation
from humanimation.lift.overrides import parse_overrides
from humanimation.metrics import procrustes_mpjpe_mm, root_relative_mpjpe_mm
from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize
from humanimation.refine import pipeline
from humanimation.reconstruct import reconstruct
from humanimation.refine.butterworth import butterworth_lowpass
from humanimation.refine.sequence import MAX_ITER, _Problem
from humanimation.skeleton import JOINT_INDEX, Skeleton


@pytest.fixture(scope="module")
def walk():
    X, fps = load_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh")
    return X[:120], fps


@pytest.mark.parametrize("method", ["seed", "global", "sequence"])
def test_methods_reconstruct_a_real_walk(walk, method):
    X, fps = walk
    case = synthesize(X, fps, yaw_deg=60, noise_px=0.0)
    m = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton, method=method)
    assert m.joints_cam.shape == (120, 16, 3) and m.method == method
    rr = root_relative_mpjpe_mm(m.joints_cam, case.joints_cam)
    # measured (benchmarks/reconstruct.py, 400 frames): seed 231, global 24, sequence 44 mm
    limit = {"seed": 400.0, "global": 60.0, "sequence": 90.0}[method]
    assert rr < limit
    assert m.diagnostics["reprojection_px_mean"] < 1.0
    # all joints in front of the camera
    assert np.all(m.joints_cam[..., 2][np.isfinite(m.joints_cam[..., 2])] > 0)


def test_global_beats_seed_on_exact_input(walk):
    X, fps = walk
    case = synthesize(X, fps, yaw_deg=60, noise_px=0.0)
    errs = {meth: procrustes_mpjpe_mm(reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton,
                                                  method=meth).joints_cam, case.joints_cam)
            for meth in ("seed", "global")}
    assert errs["global"] < 0.5 * errs["seed"]


def test_sequence_estimates_focal_and_flags_inferred_points(walk):
    X, fps = walk
    case = synthesize(X, fps, yaw_deg=30, noise_px=1.0, missing_frac=0.1, rng=3)
    m = reconstruct(case.tracks, height_m=1.7)           # no camera: focal estimated from the default
    d = m.diagnostics
    assert d["focal_estimated"] is True and d["camera"].startswith("default")
    assert 0.05 < d["inferred_fraction"] < 0.15
    assert np.array_equal(np.array(d["inferred"], bool), ~case.tracks.visible())
    assert np.isfinite(m.joints_cam).all()               # missing points are inferred, not left out
    assert set(d["estimated_bone_lengths_m"]) == set(Skeleton.from_height(1.7).bone_lengths_m)


def test_seed_reports_its_rules(walk):
    X, fps = walk
    case = synthesize(X, fps, yaw_deg=0, noise_px=0.0)
    m = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton, method="seed")
    d = m.diagnostics
    assert d["calibration"]["success"] and d["calibration"]["rms_residual_px"] < 1e-3
    assert sum(d["ambiguity_rules"].values()) > 0 and "continuity" in d["ambiguity_rules"]


def test_overrides_force_a_choice(walk):
    X, fps = walk
    case = synthesize(X, fps, yaw_deg=60)
    ov = parse_overrides({"format": "humanimation/overrides@1",
                          "choices": [{"frame": 0, "joint": "right_elbow", "choice": "far"}]})
    for method in ("seed", "global"):
        a = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton, method=method, overrides=ov)
        ov_near = {(0, JOINT_INDEX["right_elbow"]): 0}
        b = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton, method=method, overrides=ov_near)
        j, s = JOINT_INDEX["right_elbow"], JOINT_INDEX["right_shoulder"]
        # far is farther from the camera along the elbow's ray than near
        assert np.linalg.norm(a.joints_cam[0, j]) > np.linalg.norm(b.joints_cam[0, j]) or \
            np.allclose(a.joints_cam[0, j], b.joints_cam[0, j])   # tangent: both the same
        assert np.isfinite(a.joints_cam[0, s]).all()


def test_bad_overrides():
    with pytest.raises(InputError, match="unknown joint 'tail'"):
        parse_overrides({"format": "humanimation/overrides@1", "choices": [{"frame": 0, "joint": "tail", "choice": "near"}]})
    with pytest.raises(InputError, match="key-triangle joint"):
        parse_overrides({"format": "humanimation/overrides@1", "choices": [{"frame": 0, "joint": "chest", "choice": "near"}]})
    with pytest.raises(InputError, match="'choice' must be 'near' or 'far'"):
        parse_overrides({"format": "humanimation/overrides@1", "choices": [{"frame": 0, "joint": "head", "choice": "up"}]})


def test_reconstruct_input_errors():
    t = Tracks(np.zeros((2, 16, 2)), (640, 480))
    with pytest.raises(InputError, match="unknown method 'magic'"):
        reconstruct(t, height_m=1.7, method="magic")
    with pytest.raises(InputError, match="give the person's skeleton or height"):
        reconstruct(t)
    with pytest.raises(InputError, match="camera image size"):
        reconstruct(t, height_m=1.7, camera=Camera.default((100, 100)))


def _trunk_facing_the_camera():
    """(X (1, 16, 3) with the key triangle placed 4 m away, facing -z: towards an OpenCV camera; JOINT_INDEX)."""
    X = np.zeros((1, 16, 3))
    J = JOINT_INDEX
    X[0, J["right_shoulder"]] = [-0.2, -0.5, 4.0]
    X[0, J["left_shoulder"]] = [0.2, -0.5, 4.0]
    X[0, J["chest"]] = [0.0, -0.3, 4.0]
    return X, J


def test_knee_limit_pin():
    # standing: thigh straight down, trunk facing -z (towards an OpenCV camera)
    X, J = _trunk_facing_the_camera()
    X[0, J["abdomen"]] = [0.0, 0.0, 4.0]
    X[0, J["right_hip"]] = [-0.1, 0.1, 4.0]
    X[0, J["left_hip"]] = [0.1, 0.1, 4.0]
    X[0, J["right_knee"]] = [-0.1, 0.5, 4.0]
    # flexed knee: ankle behind the knee (away from the camera, +z) is allowed...
    back = np.array([[-0.1, 0.8, 4.25]])
    assert violation(J["right_ankle"], back, X)[0] == 0
    # ...bent forwards (towards the camera) by ~40 degrees is hyperextension
    fwd = np.array([[-0.1, 0.8, 3.75]])
    # (the hyperextension limit, plus the hinge turned 180 - 60 degrees the wrong way)
    hyper = np.arcsin(0.25 / np.hypot(0.3, 0.25)) - np.radians(10)
    assert violation(J["right_ankle"], fwd, X)[0] == pytest.approx(hyper + np.radians(120), abs=1e-6)
    # ...and bent sideways (outwards, -x) by 90 degrees of flexion is 90 - 60
    # degrees out of the hinge, at full weight (bent more than 30 degrees)
    side = np.array([[-0.4, 0.5, 4.0]])
    assert violation(J["right_ankle"], side, X)[0] == pytest.approx(np.radians(30), abs=1e-6)
    # a knee bent only 15 degrees sideways counts half (no hinge axis when straight)
    side15 = X[0, J["right_knee"]] + 0.3 * np.array([[-np.sin(np.radians(15)), np.cos(np.radians(15)), 0.0]])
    assert violation(J["right_ankle"], side15, X)[0] == pytest.approx(np.radians(30) * 0.5, abs=1e-6)


def test_elbow_hinge_pin():
    # arm hanging at the side, trunk facing -z (the camera); the forearm bent
    # forwards (towards the camera) is flexion, backwards by more than 15
    # degrees is hyperextension
    X, J = _trunk_facing_the_camera()
    X[0, J["right_elbow"]] = [-0.2, -0.2, 4.0]
    fwd = X[0, J["right_elbow"]] + 0.25 * np.array([[0.0, np.cos(np.radians(60)), -np.sin(np.radians(60))]])
    assert violation(J["right_wrist"], fwd, X)[0] == 0
    back = X[0, J["right_elbow"]] + 0.25 * np.array([[0.0, np.cos(np.radians(40)), np.sin(np.radians(40))]])
    assert violation(J["right_wrist"], back, X)[0] == pytest.approx(np.radians(25), abs=1e-6)


def test_an_upper_arm_crosses_only_in_front_of_the_trunk():
    # trunk facing the camera (-z): the right arm's medial side is +x, behind is +z
    X, J = _trunk_facing_the_camera()
    shoulder = X[0, J["right_shoulder"]]

    def elbow(d):
        return shoulder + 0.28 * np.asarray(d, dtype=float)[None] / np.linalg.norm(d)

    # raised a little (so the extension limit does not apply), across and behind: both
    # components 1 / sqrt(2.04), 44.4 degrees -> 24.4 beyond the 20 allowed
    beyond = np.arcsin(1 / np.sqrt(2.04)) - np.radians(20)
    assert violation(J["right_elbow"], elbow([1.0, -0.2, 1.0]), X)[0] == pytest.approx(beyond, abs=1e-9)
    # the same across in front of the chest (a hug) is allowed
    assert violation(J["right_elbow"], elbow([1.0, 0.0, -1.0]), X)[0] == 0
    # hanging, a little behind and across (a hand behind the back) is allowed
    assert violation(J["right_elbow"], elbow([0.15, 1.0, 0.15]), X)[0] == 0
    # the left arm is mirrored: its medial side is -x
    left = X[0, J["left_shoulder"]] + 0.28 * np.array([[-1.0, -0.2, 1.0]]) / np.sqrt(2.04)
    assert violation(J["left_elbow"], left, X)[0] == pytest.approx(beyond, abs=1e-9)
    outward = X[0, J["left_shoulder"]] + 0.28 * np.array([[1.0, -0.2, 1.0]]) / np.sqrt(2.04)
    assert violation(J["left_elbow"], outward, X)[0] == 0


def test_a_pelvis_turned_about_the_spine_past_the_twist_limit_breaks_it_by_the_excess():
    # shoulders along x at y = -0.5, the spine vertical (+y is down), the hips 0.5 m below
    X, J = _trunk_facing_the_camera()

    def hips_turned(deg):
        a = np.radians(deg)
        half = 0.15 * np.array([np.cos(a), 0.0, np.sin(a)])      # turned about the vertical
        Y = X.copy()
        Y[0, J["right_hip"]] = np.array([0.0, 0.0, 4.0]) - half
        Y[0, J["left_hip"]] = np.array([0.0, 0.0, 4.0]) + half
        return Y

    assert TWIST_DEG == 40.0
    for deg, excess in ((0, 0.0), (30, 0.0), (-30, 0.0), (50, 10.0), (-55, 15.0), (180, 140.0)):
        Y = hips_turned(deg)
        for hip in ("right_hip", "left_hip"):                   # either hip is the candidate
            got = twist_violation(J[hip], Y[:, J[hip]], Y)[0]
            assert got == pytest.approx(np.radians(excess), abs=1e-9), (deg, hip)
    # tilting the pelvis sideways (about the camera's axis) is not a twist
    Y = hips_turned(0)
    Y[0, J["right_hip"], 1] += 0.1
    Y[0, J["left_hip"], 1] -= 0.1
    assert twist_violation(J["left_hip"], Y[:, J["left_hip"]], Y)[0] == 0
    # other joints, or the other hip not placed yet: no violation
    assert twist_violation(J["right_knee"], Y[:, J["right_knee"]], Y)[0] == 0
    Y = hips_turned(90)
    Y[0, J["left_hip"]] = np.nan
    assert twist_violation(J["right_hip"], Y[:, J["right_hip"]], Y)[0] == 0


def test_brightness_cue():
    img = np.zeros((50, 50, 3), np.uint8)
    img[:, 25:] = 200
    assert brightness_choice(img, (10, 10), (40, 10)) == 0      # child brighter: near
    assert brightness_choice(img, (40, 10), (10, 10)) == 1
    assert brightness_choice(img, (10, 10), (12, 10)) is None


def test_butterworth_zero_lag_and_gaps():
    fps = 100.0
    t = np.arange(300) / fps
    X = np.zeros((300, 1, 3))
    X[:, 0, 0] = np.sin(2 * np.pi * 1.0 * t)                       # 1 Hz passes
    X[:, 0, 1] = np.sin(2 * np.pi * 30.0 * t)                      # 30 Hz is removed
    X[150:155] = np.nan
    Y, short = butterworth_lowpass(X, fps, cutoff_hz=6.0)
    ok = np.isfinite(Y[:, 0, 0])
    assert np.isnan(Y[150:155]).all() and short == 0
    assert np.abs(Y[20:130, 0, 0] - X[20:130, 0, 0]).max() < 0.01   # no lag
    assert np.abs(Y[20:130, 0, 1]).max() < 0.05 and np.isfinite(Y[ok]).all()
    with pytest.raises(InputError, match="cut-off must be between 0 and fps/2"):
        butterworth_lowpass(X, fps, cutoff_hz=60.0)


def test_refinement_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    cam = Camera.from_focal(1000, (1280, 720))
    uv = rng.uniform(300, 900, (4, 16, 2))
    for focal, from_height in ((False, False), (True, False), (False, True), (True, True)):
        prob = _Problem(uv, np.ones((4, 16)), cam, Skeleton.from_height(1.7), 30.0, 2.0, focal, 25.0,
                        from_height=from_height)
        x = rng.normal(size=prob.n_params) * 0.1
        x[:prob.nz] += np.log(4.5)
        _, J = prob.residuals(x, with_jac=True)
        J = J.toarray()
        h = 1e-6
        bones = prob.nz + prob.ne + np.arange(prob.ng)
        for i in np.concatenate([rng.choice(prob.nz + prob.ne, 40, replace=False), bones]):
            xp, xm = x.copy(), x.copy()
            xp[i] += h
            xm[i] -= h
            np.testing.assert_allclose(J[:, i], (prob.residuals(xp) - prob.residuals(xm)) / (2 * h), atol=1e-5)


def test_sequence_without_key_triangle_is_an_input_error(walk):
    X, fps = walk
    case = synthesize(X[:20], fps, yaw_deg=60)
    uv = case.tracks.uv.copy()
    uv[:, JOINT_INDEX["chest"]] = np.nan
    with pytest.raises(InputError, match="the key triangle is never seen: no frame has chest"):
        reconstruct(Tracks(uv, case.tracks.image_size, fps), camera=case.camera, skeleton=case.skeleton)
    uv = case.tracks.uv.copy()
    uv[:, JOINT_INDEX["left_wrist"]] = np.nan            # never seen: left NaN, the rest reconstructs
    m = reconstruct(Tracks(uv, case.tracks.image_size, fps), camera=case.camera, skeleton=case.skeleton)
    assert np.isnan(m.joints_cam[:, JOINT_INDEX["left_wrist"]]).all()
    assert np.isfinite(m.joints_cam[:, JOINT_INDEX["right_wrist"]]).all()
    assert "left_wrist" in m.diagnostics["global_choice"]["refinement_skipped"]
    # with only a height, the view's readings are reported on this path too (docs/formats.md)
    m = reconstruct(Tracks(uv, case.tracks.image_size, fps), camera=case.camera, height_m=1.7)
    assert "left_wrist" in m.diagnostics["global_choice"]["refinement_skipped"]
    assert {"view_elevation_deg", "legs_elevation_deg", "choice_limb_factor", "chain_slack", "travel_elevation_deg", "travel_depth_sd_m",
            "focal_rejected"} <= set(m.diagnostics)
    assert m.diagnostics["chain_slack"] in (1.0, pipeline.CHAIN_SLACK)


def test_progress_reports_the_choices_then_each_fit_iteration():
    from humanimation.progress import ReconstructionBar
    X, fps = load_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh", frames=slice(0, 60))
    case = synthesize(X, fps, noise_px=1.0, rng=0)
    seen = []
    reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton, method="sequence",
                progress=lambda *a: seen.append(a))
    assert seen[0] == ("choices", 1, 1)
    fits = seen[1:]
    assert fits and all(s == "fit" and t == MAX_ITER for s, _, t in fits)
    assert [d for _, d, _ in fits] == list(range(1, len(fits) + 1))
    # the bar takes the same calls and ends full
    with ReconstructionBar(disable=True) as bar:
        for a in seen:
            bar(*a)
    assert bar.stages == seen and bar._bar.n == bar._bar.total == 1 + MAX_ITER


@pytest.mark.parametrize("method", ["seed", "global", "sequence"])
def test_every_method_refuses_input_it_cannot_reconstruct(walk, method):
    X, fps = walk
    case = synthesize(X[:12], fps, yaw_deg=30)
    uv = case.tracks.uv.copy()
    uv[:, JOINT_INDEX["right_shoulder"]] = np.nan
    with pytest.raises(InputError, match="the key triangle is never seen: no frame has right_shoulder"):
        reconstruct(Tracks(uv, case.tracks.image_size, fps), camera=case.camera, skeleton=case.skeleton,
                    method=method)
    same = np.full_like(uv, 300.0)            # every joint on one pixel: no frame has a key-triangle pose
    why = (r"the paper's frame-0 calibration \(Lowe's method on the key triangle\) failed: image segment 0 has "
           r"zero length" if method == "seed" else
           r"the key triangle \(shoulders and chest\) has no pose in 12 of 12 frames, most often because of "
           r"coincident image points")
    with pytest.raises(InputError, match=rf"no frame could be reconstructed \(12 frames, method {method}\): {why}"):
        reconstruct(Tracks(same, case.tracks.image_size, fps), camera=case.camera, skeleton=case.skeleton,
                    method=method)


def test_acceleration_scale_follows_the_whole_body_not_one_bone():
    # The accelerations' unit: it scales with the body grown as a whole (moving along the rays:
    # shrinking toward the camera is not free), but growing one or a few bones (into depth)
    # does not move it, so it cannot buy cheaper accelerations.
    cam = Camera.from_focal(1000, (1280, 720))
    prob = _Problem(np.full((3, 16, 2), 640.0), np.ones((3, 16)), cam, Skeleton.from_height(1.7), 30.0, 2.0,
                    False, 25.0)
    g0 = prob.g0
    S0, _ = prob.body_scale(g0)
    assert S0 == pytest.approx(np.exp(g0.mean()))
    assert prob.body_scale(g0 + np.log(1.1))[0] == pytest.approx(1.1 * S0)
    few = g0.copy()
    few[:5] += 1.0                                   # five bones 2.7 x longer
    assert prob.body_scale(few)[0] == pytest.approx(S0)
    S, dlogS = prob.body_scale(g0 + np.linspace(0, 0.15, len(g0)))
    assert dlogS.sum() == pytest.approx(1.0) and np.count_nonzero(dlogS) == 2    # the two middle bones


def test_a_flexing_spine_is_fitted_without_bending_the_body(monkeypatch):
    """The shared dance's chest-abdomen distance runs 0.120-0.193 m.  Held as constant
    as the trunk's other bones (KEY_SIGMA), the fit brought the whole body ~15 cm toward
    the camera to keep it short; with the spine's own looser SPINE_SIGMA it does not
    (exact 2D, exact median lengths, 400 frames: camera frame 143 -> 97 mm, root-relative
    61 -> 54; since the trunk's twist limit in the choices, 141 -> 104 and 59.1 -> 55.7).  Exact 2D taken as exact: no noise floor (with the floor of real tracks,
    NOISE_FLOOR_TORSO, the fit's sigma is 4 px and both give 149 mm)."""
    from humanimation.metrics import mpjpe_mm
    from humanimation.refine import sequence as seq
    from humanimation.refine import tracks2d

    monkeypatch.setattr(tracks2d, "NOISE_FLOOR_TORSO", 0.0)

    X, fps = load_clip(shared_data_dir() / "mocap/cmu_05_06_dance.bvh", frames=slice(0, 400))
    case = synthesize(X, fps, yaw_deg=0, noise_px=0.0, rng=0)
    spine = np.linalg.norm(case.joints_cam[:, JOINT_INDEX["chest"]] - case.joints_cam[:, JOINT_INDEX["abdomen"]], axis=-1)
    assert np.percentile(spine, 95) > 1.4 * np.median(spine)          # the premise: it flexes
    errors = {}
    for name in ("KEY_SIGMA", "SPINE_SIGMA"):
        sigmas = seq.BONE_SIGMAS.copy()
        sigmas[seq.BONE_KEYS.index("chest-abdomen")] = getattr(seq, name)
        monkeypatch.setattr(seq, "BONE_SIGMAS", sigmas)
        m = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton)
        errors[name] = (mpjpe_mm(m.joints_cam, case.joints_cam), root_relative_mpjpe_mm(m.joints_cam, case.joints_cam))
    assert errors["SPINE_SIGMA"][0] < errors["KEY_SIGMA"][0] - 30
    assert errors["SPINE_SIGMA"][1] < errors["KEY_SIGMA"][1] - 2.5


def test_glitches_are_lifted_as_missing_points(walk, monkeypatch):
    """Detector-like glitches (1 % of the points start one: a left/right swap or a
    40-150 px jump for 1-3 frames) bend the body when lifted as they are; found
    (refine/tracks2d.py) and lifted as missing, the error is that of clean tracks
    (measured on this case: 20.8 mm, clean 21.0, glitches lifted 67.9)."""
    from humanimation.refine import tracks2d

    X, fps = walk
    case = synthesize(X, fps, yaw_deg=60, noise_px=2.0, glitch_frac=0.01, rng=0)
    clean = synthesize(X, fps, yaw_deg=60, noise_px=2.0, rng=0)
    m = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton)
    found = np.array(m.diagnostics["inferred"], bool) & case.tracks.visible()
    assert m.diagnostics["glitches"]["points"] == found.sum() > 0
    assert not (found & ~case.glitched).any()                         # nothing else taken
    far = case.glitched & (np.linalg.norm(case.tracks.uv - case.uv_true, axis=-1) > 60)
    assert (found & far).sum() >= 0.9 * far.sum()                     # the glitches that matter found
    on = root_relative_mpjpe_mm(m.joints_cam, case.joints_cam)
    base = root_relative_mpjpe_mm(reconstruct(clean.tracks, camera=clean.camera, skeleton=clean.skeleton).joints_cam,
                                  clean.joints_cam)
    monkeypatch.setattr(pipeline, "find_glitches", lambda uv, fps, noise_px=None: tracks2d.Glitches(
        np.zeros(uv.shape[:2], bool), float("nan"), 0, "off"))
    off = root_relative_mpjpe_mm(reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton).joints_cam,
                                 case.joints_cam)
    assert on < base + 5.0
    assert off > on + 20.0


def test_left_right_swaps_are_exchanged_back(walk, monkeypatch):
    """A detector that keeps the labels of two limbs exchanged for 5-60 frames (here the arms
    for 38 frames, the legs for 11): found (refine/tracks2d.find_swaps) and exchanged back, the
    error is that of clean tracks (measured: 18.9 mm, clean 18.9, swaps lifted as given 62.2)."""
    from humanimation.refine import tracks2d

    X, fps = walk
    case = synthesize(X, fps, yaw_deg=60, noise_px=2.0, swap_frac=0.01, rng=1)
    clean = synthesize(X, fps, yaw_deg=60, noise_px=2.0, rng=1)
    m = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton)
    assert m.diagnostics["swaps"]["frames_per_pair"] == {"elbow": 38, "wrist": 38, "knee": 11, "ankle": 11}
    on = root_relative_mpjpe_mm(m.joints_cam, case.joints_cam)
    base = root_relative_mpjpe_mm(reconstruct(clean.tracks, camera=clean.camera, skeleton=clean.skeleton).joints_cam,
                                  clean.joints_cam)
    monkeypatch.setattr(pipeline, "find_swaps", lambda uv, thr, noise: tracks2d.Swaps(
        np.zeros((len(uv), 6), bool), float("nan")))
    off = root_relative_mpjpe_mm(reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton).joints_cam,
                                 case.joints_cam)
    assert on < base + 3.0
    assert off > on + 20.0


def test_the_choices_cutoff_follows_the_noise_density():
    c = pipeline.choice_cutoff_hz
    assert c(2.0, 72.0, 120.0) == pytest.approx(6.0)                        # the reference
    assert c(2.0, 72.0, 30.0) == pytest.approx(6.0 * 4 ** (-1 / 3))         # 4 x the density: 3.78 Hz
    assert c(5.0, 72.0, 120.0) == pytest.approx(6.0 * 6.25 ** (-1 / 3))     # 3.25 Hz
    assert c(4.0, 144.0, 120.0) == pytest.approx(6.0)                       # a body twice as big: the same
    assert c(1.0, 72.0, 120.0) == 6.0                                       # never above 6 Hz
    assert c(20.0, 72.0, 30.0) == pipeline.CHOICE_CUTOFF_MIN_HZ             # nor below 2
    assert c(2.0, float("nan"), 30.0) == 6.0 and c(0.0, 72.0, 30.0) == 6.0
    uv = np.zeros((3, 16, 2))
    uv[:, JOINT_INDEX["neck"]] = [100.0, 100.0]
    uv[:, JOINT_INDEX["right_hip"]] = [90.0, 172.0]
    uv[:, JOINT_INDEX["left_hip"]] = [110.0, 172.0]
    assert pipeline.torso_px(uv) == pytest.approx(72.0)


def test_exact_tracks_are_lifted_as_no_better_than_the_noise_floor(walk):
    """Real tracks err slowly by about 2 % of the torso (refine/tracks2d.py,
    NOISE_FLOOR_TORSO), which their jitter does not show: exact 2D shows no jitter, and
    the noise the method assumes is the floor; 5 px of white noise lies above it."""
    from humanimation.refine import tracks2d

    X, fps = walk
    for noise_px in (0.0, 5.0):
        case = synthesize(X, fps, yaw_deg=60, noise_px=noise_px, rng=0)
        d = reconstruct(case.tracks, camera=case.camera, height_m=1.75).diagnostics
        floor = tracks2d.NOISE_FLOOR_TORSO * tracks2d.torso_px(np.asarray(case.tracks.uv, float))
        assert d["noise_floor_px"] == pytest.approx(floor, abs=1e-3)
        assert d["estimated_noise_px"] == pytest.approx(max(d["white_noise_px"], floor), abs=1e-3)
        if noise_px == 0:
            assert d["white_noise_px"] < 0.2 and d["estimated_noise_px"] == pytest.approx(floor, abs=1e-3)
        else:
            assert 4.0 < d["white_noise_px"] < 6.5 and d["estimated_noise_px"] > floor


def test_a_known_noise_is_used_as_given(walk):
    """``noise_px`` given (0: exact projections) replaces the estimate and its floor: the
    fit's sigma is then its floor MIN_SIGMA_PX, 0.5 px, as before the noise floor."""
    from humanimation.refine import pipeline

    X, fps = walk
    case = synthesize(X, fps, yaw_deg=60, noise_px=0.0, rng=0)
    d = reconstruct(case.tracks, camera=case.camera, height_m=1.75, noise_px=0.0).diagnostics
    assert d["noise_given"] and d["estimated_noise_px"] == 0.0
    assert d["reprojection_sigma_px"] == pipeline.MIN_SIGMA_PX
    assert d["noise_floor_px"] > 1.0                       # recorded, not used
    with pytest.raises(InputError, match="0 or more"):
        reconstruct(case.tracks, camera=case.camera, height_m=1.75, noise_px=-1.0)
