"""Bone proportions from tracks and a height (refine/proportions.py), and the rest-pose height."""

import numpy as np
import pytest

from humanimation.metrics import root_relative_mpjpe_mm
from humanimation.mocap.synthetic import load_mapped_clip, shared_data_dir, synthesize
from humanimation.reconstruct import reconstruct
from humanimation.refine.proportions import CEILING, FLOOR, KEY_SIDES, key_triangle_depth_m, lengths_from_projections
from humanimation.refine.sequence import HEIGHT_CHAIN
from humanimation.skeleton import BONE_KEYS, HEAD_ABOVE_ANKLE_FRACTION, JOINT_INDEX, Skeleton


@pytest.fixture(scope="module")
def walk():
    m = load_mapped_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh", frames=slice(0, 150))
    return m


def _chain(lengths):
    return sum(w * lengths[k] for k, w in HEIGHT_CHAIN.items())


def test_standing_height_is_the_rest_pose_head_above_the_ankles(walk):
    # the CMU rig stands 1.348 m (head joint) above its floor, the ankles ~0.034 m
    assert walk.standing_height_m == pytest.approx((1.348 - 0.034) / HEAD_ABOVE_ANKLE_FRACTION, rel=0.01)
    assert HEAD_ABOVE_ANKLE_FRACTION == pytest.approx(0.896)
    # the same subject in another clip of the same rig: the same height
    dance = load_mapped_clip(shared_data_dir() / "mocap/cmu_05_06_dance.bvh", frames=slice(0, 2))
    assert dance.standing_height_m == pytest.approx(walk.standing_height_m, rel=1e-9)


def test_proportions_come_from_the_tracks_and_the_size_from_the_height(walk):
    case = synthesize(walk.joints_world, walk.fps, yaw_deg=0.0)
    table = Skeleton.from_height(walk.standing_height_m)
    true = case.skeleton.bone_lengths_m
    # this rig is far from the table: legs ~15 % longer, chest-neck ~30 % shorter
    assert true["right_hip-right_knee"] / table.bone_lengths_m["right_hip-right_knee"] > 1.12
    assert true["chest-neck"] / table.bone_lengths_m["chest-neck"] < 0.75
    # the body's depth off by one common factor (what P3P on the table's key triangle gives)
    depth = 0.9 * case.joints_cam[:, JOINT_INDEX["chest"], 2]
    est, diag = lengths_from_projections(case.uv_true, depth, case.camera, table, HEIGHT_CHAIN)
    L = est.bone_lengths_m
    assert _chain(L) == pytest.approx(_chain(table.bone_lengths_m), rel=1e-6)    # the height's size
    # proportions: each leg bone and upper arm against the thigh, as in the truth, within 6 %
    for key in ("right_knee-right_ankle", "left_hip-left_knee", "right_shoulder-right_elbow", "chest-neck"):
        got = L[key] / L["right_hip-right_knee"]
        want = true[key] / true["right_hip-right_knee"]
        assert got == pytest.approx(want, rel=0.06), key
    assert diag["scale"] == pytest.approx(1 / 0.9 * _chain(table.bone_lengths_m) / _chain(true), rel=0.06)


def test_key_triangle_depth_is_the_triangles_distance_and_scales_with_its_size(walk):
    case = synthesize(walk.joints_world, walk.fps, yaw_deg=60.0)
    key = [JOINT_INDEX[n] for n in ("right_shoulder", "left_shoulder", "chest")]
    truth = case.joints_cam[:, key, 2].mean(axis=1)
    z = key_triangle_depth_m(case.uv_true, case.camera, case.skeleton)
    assert np.nanmax(np.abs(z / truth - 1)) < 0.02          # measured 1.0 % at worst (the median of the P3P poses)
    # a triangle assumed 10 % smaller is placed 10 % nearer, every frame
    small = Skeleton({k: 0.9 * v for k, v in case.skeleton.bone_lengths_m.items()})
    np.testing.assert_allclose(key_triangle_depth_m(case.uv_true, case.camera, small), 0.9 * z, rtol=1e-6)
    uv = case.uv_true.copy()
    uv[5, JOINT_INDEX["chest"]] = np.nan
    assert np.isnan(key_triangle_depth_m(uv, case.camera, case.skeleton)[5])


def test_a_bone_never_seen_keeps_the_table_proportion_and_none_falls_below_the_floor(walk):
    case = synthesize(walk.joints_world, walk.fps, yaw_deg=0.0)
    table = Skeleton.from_height(walk.standing_height_m)
    uv = case.uv_true.copy()
    uv[:, JOINT_INDEX["left_wrist"]] = np.nan
    # the right forearm seen only end-on: its image is a point
    uv[:, JOINT_INDEX["right_wrist"]] = uv[:, JOINT_INDEX["right_elbow"]]
    est, diag = lengths_from_projections(uv, case.joints_cam[:, JOINT_INDEX["chest"], 2], case.camera, table,
                                         HEIGHT_CHAIN)
    k = diag["scale"]
    L, L0 = est.bone_lengths_m, table.bone_lengths_m
    assert L["left_elbow-left_wrist"] == pytest.approx(k * L0["left_elbow-left_wrist"])
    assert L["right_elbow-right_wrist"] == pytest.approx(FLOOR * k * L0["right_elbow-right_wrist"])
    assert diag["floored"] == ["right_elbow-right_wrist"]
    assert diag["from_table"] == ["left_elbow-left_wrist"]


def test_a_track_that_slid_off_its_joint_does_not_make_its_bone_long(walk):
    case = synthesize(walk.joints_world, walk.fps, yaw_deg=0.0)
    table = Skeleton.from_height(walk.standing_height_m)
    depth = case.joints_cam[:, JOINT_INDEX["chest"], 2]
    clean, d_clean = lengths_from_projections(case.uv_true, depth, case.camera, table, HEIGHT_CHAIN)
    assert d_clean["capped"] == []
    uv = case.uv_true.copy()
    # the right wrist's track slid 3 forearms away from the elbow (onto the background)
    e, w = JOINT_INDEX["right_elbow"], JOINT_INDEX["right_wrist"]
    uv[:, w] = uv[:, e] + 3.0 * (uv[:, w] - uv[:, e])
    est, diag = lengths_from_projections(uv, depth, case.camera, table, HEIGHT_CHAIN)
    L, L0, k = est.bone_lengths_m, table.bone_lengths_m, diag["scale"]
    assert diag["capped"] == ["right_elbow-right_wrist"]
    limbs = [b for b in BONE_KEYS if b not in KEY_SIDES and b not in ("chest-abdomen", "neck-head", "chest-neck")]
    median_ratio = np.median([L[b] / (k * L0[b]) for b in limbs if b != "right_elbow-right_wrist"] + [CEILING])
    assert L["right_elbow-right_wrist"] / (k * L0["right_elbow-right_wrist"]) <= CEILING * median_ratio + 1e-9
    # without the cap it would have been about 3 x the clean length; capped it is 1.6 x (this
    # rig's forearm is short for its height: the cap is relative to the limbs' median ratio)
    assert L["right_elbow-right_wrist"] < 1.7 * clean.bone_lengths_m["right_elbow-right_wrist"]


def test_the_fit_holds_a_limb_within_its_stretch_of_the_prior():
    from humanimation.camera import Camera
    from humanimation.refine import sequence as SQ
    cam = Camera.from_focal(1000, (1280, 720))
    prob = SQ._Problem(np.full((3, 16, 2), 640.0), np.ones((3, 16)), cam, Skeleton.from_height(1.7), 30.0, 2.0,
                       False, 25.0)
    x = np.zeros(prob.n_params)
    gi = prob.nz + prob.ne + np.arange(prob.ng)
    x[gi] = prob.g0
    rows = slice(prob.r_len + prob.ng, prob.r_len + prob.ng + len(prob.limb_groups))
    forearm = BONE_KEYS.index("right_elbow-right_wrist")
    i = list(prob.limb_groups).index(forearm)
    for factor, expected in ((1.10, 0.0), (1 / 1.10, 0.0), (1.30, np.log(1.30 / 1.15) / SQ.LIMB_STRETCH_SIGMA),
                             (1 / 1.30, np.log(1.30 / 1.15) / SQ.LIMB_STRETCH_SIGMA)):
        x[gi[forearm]] = prob.g0[forearm] + np.log(factor)
        r = prob.residuals(x)[rows]
        assert r[i] == pytest.approx(expected, abs=1e-9)
        assert np.count_nonzero(r) == (1 if expected else 0)
    # trunk bones and the key triangle's sides have no such rows
    names = [BONE_KEYS[b] for b in prob.limb_groups]
    assert "chest-abdomen" not in names and "right_shoulder-left_shoulder" not in names


@pytest.mark.parametrize("yaw, frontal", [(0.0, True), (60.0, False)])
def test_the_key_triangle_is_the_tracks_only_when_seen_from_the_front(walk, yaw, frontal):
    case = synthesize(walk.joints_world, walk.fps, yaw_deg=yaw)
    table = Skeleton.from_height(walk.standing_height_m)
    depth = key_triangle_depth_m(case.uv_true, case.camera, table)
    est, diag = lengths_from_projections(case.uv_true, depth, case.camera, table, HEIGHT_CHAIN)
    L, L0, k = est.bone_lengths_m, table.bone_lengths_m, diag["scale"]
    width = "right_shoulder-left_shoulder"
    # the chest is on the midline: its two sides to the shoulders are equal either way
    assert L["chest-right_shoulder"] == pytest.approx(L["chest-left_shoulder"], rel=1e-12)
    if frontal:
        # the tracks' shape: this rig's shoulders are wider for its chest sides than the table's
        assert not set(KEY_SIDES) & set(diag["from_table"])
        got = L[width] / L["chest-right_shoulder"]
        true = case.skeleton.bone_lengths_m
        assert got == pytest.approx(true[width] / true["chest-right_shoulder"], rel=0.03)
        assert got > 1.04 * L0[width] / L0["chest-right_shoulder"]
    else:
        # seen at 60 degrees the width is foreshortened: the table's shape, at the common scale
        assert set(KEY_SIDES) <= set(diag["from_table"])
        for b in KEY_SIDES:
            assert L[b] == pytest.approx(k * L0[b])
    assert all(L[b] >= 0.5 * k * L0[b] * (1 - 1e-9) for b in BONE_KEYS)


def test_height_only_reconstruction_finds_the_rigs_proportions(walk):
    case = synthesize(walk.joints_world, walk.fps, yaw_deg=60.0, noise_px=2.0, rng=0)
    m = reconstruct(case.tracks, camera=case.camera, height_m=walk.standing_height_m)
    d = m.diagnostics["proportions_from_tracks"]
    assert d is not None and d["ratio_to_table"]["right_hip-right_knee"] > 1.0
    # measured: 150 frames of this walk, yaw 60, 2 px: 58 mm with the proportions
    # from the tracks, 123 mm with the table's (yaw 0: 91 and 194 mm)
    assert root_relative_mpjpe_mm(m.joints_cam, case.joints_cam) < 80.0
    # and given the true lengths nothing is re-estimated
    m2 = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton)
    assert m2.diagnostics["proportions_from_tracks"] is None


def test_choices_take_estimated_limbs_short_and_given_lengths_as_given(walk, monkeypatch):
    import humanimation.refine.pipeline as pipeline
    from humanimation.refine.pipeline import CHOICE_LIMB_FACTOR, LIMB_BONE_KEYS, choice_skeleton
    assert CHOICE_LIMB_FACTOR == pytest.approx(0.97)
    assert sorted(k.split("-")[1] for k in LIMB_BONE_KEYS) == sorted(
        f"{s}_{j}" for s in ("left", "right") for j in ("elbow", "wrist", "knee", "ankle"))
    table = Skeleton.from_height(1.8)
    short = choice_skeleton(table).bone_lengths_m
    for k in BONE_KEYS:
        factor = CHOICE_LIMB_FACTOR if k in LIMB_BONE_KEYS else 1.0   # trunk and key triangle untouched
        assert short[k] == pytest.approx(factor * table.bone_lengths_m[k], rel=1e-12)

    seen = []
    real_lift = pipeline.lift_global
    monkeypatch.setattr(pipeline, "lift_global", lambda uv, cam, sk, **kw: (seen.append(sk), real_lift(uv, cam, sk, **kw))[1])
    case = synthesize(walk.joints_world[:40], walk.fps, yaw_deg=30.0)
    reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton)
    assert seen[-1].bone_lengths_m == case.skeleton.bone_lengths_m           # given lengths: as given
    m = reconstruct(case.tracks, camera=case.camera, height_m=walk.standing_height_m)
    estimated = m.diagnostics["proportions_from_tracks"]["ratio_to_table"]
    got = seen[-1].bone_lengths_m
    table = Skeleton.from_height(walk.standing_height_m).bone_lengths_m
    for k in ("right_hip-right_knee", "chest-abdomen"):     # the slack on top, where it applied
        factor = (CHOICE_LIMB_FACTOR if k in LIMB_BONE_KEYS else 1.0) * m.diagnostics["chain_slack"]
        assert got[k] == pytest.approx(factor * estimated[k] * table[k], rel=2e-3)


def test_view_elevation_is_the_cameras_look_down_angle_plus_the_persons_lean(walk):
    from humanimation.refine.pipeline import LEVEL_VIEW_DEG, view_elevation_deg
    level = synthesize(walk.joints_world, walk.fps, yaw_deg=30.0)
    down = synthesize(walk.joints_world, walk.fps, yaw_deg=30.0, pitch_deg=20.0)
    e0, e20 = view_elevation_deg(level.joints_cam), view_elevation_deg(down.joints_cam)
    assert abs(e0) < LEVEL_VIEW_DEG                     # the walker leans a few degrees
    assert e20 - e0 == pytest.approx(20.0, abs=1.5)     # the camera's 20 degrees on top
    assert np.isnan(view_elevation_deg(np.full((3, 16, 3), np.nan)))


def test_the_limb_factor_applies_only_to_a_level_view(walk, monkeypatch):
    import humanimation.refine.pipeline as pipeline
    down = synthesize(walk.joints_world[:60], walk.fps, yaw_deg=30.0, pitch_deg=30.0)
    m = reconstruct(down.tracks, camera=down.camera, height_m=walk.standing_height_m)
    assert m.diagnostics["view_elevation_deg"] > pipeline.LEVEL_VIEW_DEG
    assert m.diagnostics["choice_limb_factor"] == 1.0
    # ... and the shanks' images are taken as foreshortened by that elevation
    assert m.diagnostics["proportions_from_tracks"]["elevation_deg"] == pytest.approx(m.diagnostics["view_elevation_deg"], abs=0.01)
    level = synthesize(walk.joints_world[:60], walk.fps, yaw_deg=30.0)
    m = reconstruct(level.tracks, camera=level.camera, height_m=walk.standing_height_m)
    assert m.diagnostics["view_elevation_deg"] < pipeline.LEVEL_VIEW_DEG
    assert m.diagnostics["choice_limb_factor"] == pipeline.CHOICE_LIMB_FACTOR
    assert m.diagnostics["proportions_from_tracks"]["elevation_deg"] == 0.0


def test_a_camera_looking_down_lengthens_the_shanks_by_one_over_the_cosine(walk):
    from humanimation.refine.proportions import UPRIGHT_BONES
    case = synthesize(walk.joints_world, walk.fps, yaw_deg=30.0, pitch_deg=20.0)
    table = Skeleton.from_height(walk.standing_height_m)
    depth = case.joints_cam[:, JOINT_INDEX["chest"], 2]
    level, d0 = lengths_from_projections(case.uv_true, depth, case.camera, table, HEIGHT_CHAIN)
    down, d20 = lengths_from_projections(case.uv_true, depth, case.camera, table, HEIGHT_CHAIN, elevation_deg=20.0)
    assert set(UPRIGHT_BONES) == {"right_knee-right_ankle", "left_knee-left_ankle", "chest-abdomen"}
    assert d0["elevation_deg"] == 0.0 and d20["elevation_deg"] == 20.0
    for shank in ("right_knee-right_ankle", "left_knee-left_ankle"):
        assert shank not in d0["floored"] and shank not in d20["floored"]
        ratio = (down.bone_lengths_m[shank] / down.bone_lengths_m["right_hip-right_knee"]) / (
            level.bone_lengths_m[shank] / level.bone_lengths_m["right_hip-right_knee"])
        assert ratio == pytest.approx(1 / np.cos(np.radians(20.0)), rel=1e-9)
    # the chain still has the height's length, and a negative elevation (looking up) changes nothing
    assert _chain(down.bone_lengths_m) == pytest.approx(_chain(table.bone_lengths_m), rel=1e-6)
    up, _ = lengths_from_projections(case.uv_true, depth, case.camera, table, HEIGHT_CHAIN, elevation_deg=-20.0)
    assert up.bone_lengths_m == level.bone_lengths_m


def test_legs_elevation_reads_the_cameras_look_down_angle(walk):
    from humanimation.refine.pipeline import LEVEL_VIEW_DEG, legs_elevation_deg
    level = synthesize(walk.joints_world, walk.fps, yaw_deg=30.0)
    down = synthesize(walk.joints_world, walk.fps, yaw_deg=30.0, pitch_deg=20.0)
    e0, e20 = legs_elevation_deg(level.joints_cam), legs_elevation_deg(down.joints_cam)
    assert abs(e0) < 0.5 * LEVEL_VIEW_DEG               # legs swing about the vertical
    assert e20 - e0 == pytest.approx(20.0, abs=1.0)
    assert np.isnan(legs_elevation_deg(np.full((3, 16, 3), np.nan)))


def test_the_reading_sample_is_about_30_hz_and_bounded():
    from humanimation.refine.pipeline import ELEVATION_READ_FRAMES, _reading_sample
    uv = np.arange(5000, dtype=float)[:, None, None] * np.ones((1, 16, 2))
    sub, fps = _reading_sample(uv, 120.0)
    assert fps == 30.0 and len(sub) == ELEVATION_READ_FRAMES
    assert np.all(np.diff(sub[:, 0, 0]) == 4)
    assert sub[0, 0, 0] == 4 * ((1250 - ELEVATION_READ_FRAMES) // 2)   # from the middle of the clip
    short, fps = _reading_sample(uv[:100], 25.0)
    assert fps == 25.0 and len(short) == 100


def test_the_chain_slack_applies_only_when_trunk_and_legs_read_level(walk, monkeypatch):
    import humanimation.refine.pipeline as pipeline
    from humanimation.refine.pipeline import CHAIN_SLACK
    from humanimation.refine.sequence import chain_length_m
    assert CHAIN_SLACK == pytest.approx(1.03)
    priors = []
    real_fit = pipeline.refine_sequence
    monkeypatch.setattr(pipeline, "refine_sequence", lambda X0, uv, cam, sk, **kw: (priors.append(sk), real_fit(X0, uv, cam, sk, **kw))[1])
    table = Skeleton.from_height(walk.standing_height_m)
    level = synthesize(walk.joints_world[:60], walk.fps, yaw_deg=30.0)
    m = reconstruct(level.tracks, camera=level.camera, height_m=walk.standing_height_m)
    assert m.diagnostics["legs_elevation_deg"] < pipeline.LEVEL_VIEW_DEG
    assert m.diagnostics["chain_slack"] == CHAIN_SLACK
    assert chain_length_m(priors[-1].bone_lengths_m) == pytest.approx(CHAIN_SLACK * chain_length_m(table.bone_lengths_m), rel=1e-9)
    down = synthesize(walk.joints_world[:60], walk.fps, yaw_deg=30.0, pitch_deg=30.0)
    m = reconstruct(down.tracks, camera=down.camera, height_m=walk.standing_height_m)
    assert m.diagnostics["chain_slack"] == 1.0 and m.diagnostics["legs_elevation_deg"] is None
    assert chain_length_m(priors[-1].bone_lengths_m) == pytest.approx(chain_length_m(table.bone_lengths_m), rel=1e-9)
    m = reconstruct(level.tracks, camera=level.camera, skeleton=level.skeleton)     # given lengths: as given
    assert m.diagnostics["chain_slack"] == 1.0
    assert priors[-1].bone_lengths_m == level.skeleton.bone_lengths_m


def test_a_focal_estimate_that_moves_the_height_chain_is_held_at_the_default(walk, monkeypatch):
    import humanimation.refine.pipeline as pipeline
    from dataclasses import replace
    from humanimation.camera import Camera
    case = synthesize(walk.joints_world[:60], walk.fps, yaw_deg=30.0)
    default_f = Camera.default(case.tracks.image_size).focal_px
    m = reconstruct(case.tracks, height_m=walk.standing_height_m)              # no camera: estimated, kept
    assert m.diagnostics["focal_estimated"] and m.diagnostics["focal_rejected"] is None
    assert len(m.diagnostics["rounds"]) == 1
    calls = []
    real_fit = pipeline.refine_sequence

    def drifting_fit(X0, uv, cam, sk, **kw):
        calls.append(kw["estimate_focal"])
        res = real_fit(X0, uv, cam, sk, **kw)
        if kw["estimate_focal"]:       # as if the focal had traded against the size: the chain 1.2 x
            res = replace(res, skeleton=res.skeleton.scaled(1.2), focal_px=0.8 * default_f)
        return res
    monkeypatch.setattr(pipeline, "refine_sequence", drifting_fit)
    m = reconstruct(case.tracks, height_m=walk.standing_height_m)
    assert calls == [True, False]
    assert not m.diagnostics["focal_estimated"]
    assert m.diagnostics["focal_rejected"].startswith("the estimate, ")
    assert "moved the height's chain 1.2" in m.diagnostics["focal_rejected"]
    assert m.diagnostics["estimated_focal_px"] == pytest.approx(default_f)
    assert [r["round"] for r in m.diagnostics["rounds"]] == [0, 1]


def test_a_head_seen_short_in_every_frame_is_held_at_its_floor_and_the_spine_is_not(walk):
    """A person leaning toward the camera: the head's image (neck -> head centre) is short in
    every frame.  The head is held at HEAD_FLOOR x the table (people and rigs agree on it to
    ~15 %); the spine, whose points every rig places differently, only at TRUNK_FLOOR."""
    from humanimation.refine.proportions import HEAD_FLOOR, TRUNK_FLOOR
    case = synthesize(walk.joints_world, walk.fps, yaw_deg=0.0)
    table = Skeleton.from_height(walk.standing_height_m)
    uv = case.uv_true.copy()
    neck, head, chest, abdomen = (JOINT_INDEX[n] for n in ("neck", "head", "chest", "abdomen"))
    uv[:, head] = uv[:, neck] + 0.3 * (uv[:, head] - uv[:, neck])          # 0.3 x the head's true image
    uv[:, abdomen] = uv[:, chest] + 0.2 * (uv[:, abdomen] - uv[:, chest])  # the spine's: 0.2 x
    est, diag = lengths_from_projections(uv, case.joints_cam[:, chest, 2], case.camera, table, HEIGHT_CHAIN)
    k, L, L0 = diag["scale"], est.bone_lengths_m, table.bone_lengths_m
    assert HEAD_FLOOR == pytest.approx(0.9) and TRUNK_FLOOR == pytest.approx(0.5)
    assert L["neck-head"] == pytest.approx(HEAD_FLOOR * k * L0["neck-head"])
    assert L["chest-abdomen"] == pytest.approx(TRUNK_FLOOR * k * L0["chest-abdomen"])
    assert {"neck-head", "chest-abdomen"} <= set(diag["floored"])
