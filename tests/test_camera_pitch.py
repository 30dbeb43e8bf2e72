"""Cameras that look down at the subject: the synthetic placement (mocap/synthetic.py)
and the key triangle's tilt prior (lift/global_choice.py, TILT_W)."""

import numpy as np
import pytest

import humanimation.lift.global_choice as gc
from humanimation.lift import pose_prior
from humanimation.errors import InputError
from humanimation.metrics import root_relative_mpjpe_mm
from humanimation.mocap.synthetic import load_clip, load_mapped_clip, shared_data_dir, synthesize
from humanimation.reconstruct import reconstruct
from humanimation.skeleton import JOINT_INDEX as J
from humanimation.skeleton import Skeleton

UP = np.array([0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def walk():
    return load_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh", frames=slice(0, 200))


def test_pitched_camera_placement_pinned(walk):
    X, fps = walk
    level, down = synthesize(X, fps), synthesize(X, fps, pitch_deg=20)
    target = down.target_world
    np.testing.assert_allclose(target, level.target_world)
    # raised on the sphere about the target: 4.5 m away, 4.5 sin 20 = 1.539 m higher
    offset = down.cam_center_world - target
    assert np.linalg.norm(offset) == pytest.approx(4.5)
    assert offset[1] == pytest.approx(4.5 * np.sin(np.radians(20)))
    R = down.world2cam_R
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert R[2] @ UP == pytest.approx(-np.sin(np.radians(20)))    # the axis points 20 deg down
    assert R[0] @ UP == pytest.approx(0.0, abs=1e-12)             # no roll: image rows stay level
    assert R[1] @ UP < 0                                          # image down is world down
    # the target is on the optical axis, and the level camera is what pitch 0 gives
    np.testing.assert_allclose((R @ target + down.world2cam_t)[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(level.world2cam_R, synthesize(X, fps, pitch_deg=0.0).world2cam_R)
    assert down.placement()["pitch_deg"] == 20.0 and level.pitch_deg == 0.0
    # seen from above, the head is nearer than the ankles
    T = down.joints_cam
    assert np.median(T[:, J["head"], 2] - T[:, J["right_ankle"], 2]) < -0.4


@pytest.mark.parametrize("bad", [90.0, -85.0, float("nan"), "20", True])
def test_pitch_must_be_a_sensible_angle(walk, bad):
    X, fps = walk
    with pytest.raises(InputError, match="pitch_deg"):
        synthesize(X, fps, pitch_deg=bad)


def _triangle(tilt_away_deg):
    """Key triangle (right shoulder, left shoulder, chest) 4 m away whose top leans away by the angle."""
    a = np.radians(tilt_away_deg)
    up = np.array([0.0, -np.cos(a), np.sin(a)])          # camera frame: y down, z forward
    chest = np.array([0.0, 0.0, 4.0])
    mid = chest + 0.18 * up
    return np.array([[[-0.18, 0, 0] + mid, [0.18, 0, 0] + mid, chest]])


def test_tilt_cost_charges_only_a_top_leaning_away():
    assert gc._tilt_cost(_triangle(-20.0))[0] == 0.0               # top toward the camera: free
    assert gc._tilt_cost(_triangle(0.0))[0] == pytest.approx(0.0, abs=1e-24)
    assert gc._tilt_cost(_triangle(gc.TILT_DEG))[0] == pytest.approx(gc.TILT_W)
    assert gc._tilt_cost(_triangle(2 * gc.TILT_DEG))[0] == pytest.approx(
        gc.TILT_W * (np.sin(np.radians(2 * gc.TILT_DEG)) / np.sin(np.radians(gc.TILT_DEG))) ** 2)
    assert gc._tilt_cost(np.full((1, 3, 3), np.nan))[0] == 0.0


def test_frontal_walk_seen_from_above_keeps_its_trunk_leaning_toward_the_camera(walk, monkeypatch):
    # measured (200 frames, 2 px, exact lengths): without the tilt prior (and the learned
    # pose prior, which alone keeps the true tilt in 69 % of these frames) the mirrored
    # trunk (top away) is chosen in every frame, 187 mm (137 since the legs' floor cost,
    # session 19); with it 23 mm (19), the true tilt in every frame
    X, fps = walk
    case = synthesize(X, fps, pitch_deg=20, noise_px=2.0, rng=0)
    T = case.joints_cam

    def run():
        m = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton)
        P = m.joints_cam
        top = 0.5 * (P[:, J["right_shoulder"]] + P[:, J["left_shoulder"]]) - P[:, J["chest"]]
        return root_relative_mpjpe_mm(P, T), float(np.mean(top[:, 2] < 0))

    with_prior, toward = run()
    monkeypatch.setattr(gc, "TILT_W", 0.0)
    monkeypatch.setattr(pose_prior, "WEIGHT", 0.0)
    without, toward0 = run()
    assert np.all((0.5 * (T[:, J["right_shoulder"]] + T[:, J["left_shoulder"]]) - T[:, J["chest"]])[:, 2] < 0)
    assert toward0 < 0.1 and toward > 0.95
    assert with_prior < 40 and without > 100


def test_with_an_elevation_the_tilt_cost_expects_the_top_toward_the_camera_by_it():
    # a camera 20 deg down sees an upright trunk's top lean 20 deg toward it: free, and
    # the prior's scale counts from there
    assert gc._tilt_cost(_triangle(-20.0), 20.0)[0] == pytest.approx(0.0, abs=1e-24)
    assert gc._tilt_cost(_triangle(-30.0), 20.0)[0] == 0.0
    assert gc._tilt_cost(_triangle(-20.0 + gc.TILT_DEG), 20.0)[0] == pytest.approx(gc.TILT_W)
    assert gc._tilt_cost(_triangle(0.0), 20.0)[0] == pytest.approx(
        gc.TILT_W * (np.sin(np.radians(20.0)) / np.sin(np.radians(gc.TILT_DEG))) ** 2)
    # elevation 0 is the level prior
    assert gc._tilt_cost(_triangle(gc.TILT_DEG), 0.0)[0] == pytest.approx(gc._tilt_cost(_triangle(gc.TILT_DEG))[0])


@pytest.fixture(scope="module")
def long_walk():
    return load_mapped_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh", frames=slice(0, 300))


def test_travel_elevation_reads_the_cameras_look_down_angle(long_walk):
    from humanimation.refine.pipeline import TRAVEL_MIN_SD_M, travel_elevation_deg
    from humanimation.refine.proportions import key_triangle_depth_m
    table = Skeleton.from_height(long_walk.standing_height_m)
    got = {}
    for pitch in (0.0, 20.0):
        case = synthesize(long_walk.joints_world, long_walk.fps, yaw_deg=30.0, pitch_deg=pitch, noise_px=2.0, rng=0)
        depth = key_triangle_depth_m(case.tracks.uv, case.camera, table)     # P3P's, on the table's triangle
        got[pitch] = travel_elevation_deg(case.tracks.uv, depth, case.camera)
    # 2.5 s of walking, 30 deg off the optical axis: the depth spreads ~0.7 m; the reading
    # comes out ~1 deg low (measured -1.2 / 19.1)
    assert got[0.0][1] > TRAVEL_MIN_SD_M and got[20.0][1] > TRAVEL_MIN_SD_M
    assert got[0.0][0] == pytest.approx(0.0, abs=1.5)
    assert got[20.0][0] == pytest.approx(20.0, abs=1.5)
    # nobody travels (the first frame held): no reading, and the spread says why
    still = np.repeat(case.tracks.uv[:1], 100, axis=0)
    deg, sd = travel_elevation_deg(still, np.repeat(depth[:1], 100), case.camera)
    assert np.isnan(deg) and sd == pytest.approx(0.0, abs=1e-9)
    # too few frames with a depth: no reading
    few = np.full_like(depth, np.nan)
    few[::40] = depth[::40]
    assert np.isnan(travel_elevation_deg(case.tracks.uv, few, case.camera)[0])


def _record_choice_elevations(monkeypatch) -> list:
    """The ``elevation_deg`` of every lift_global call the pipeline makes, recorded into the returned list."""
    import humanimation.refine.pipeline as pipeline
    asked = []
    real_lift = pipeline.lift_global

    def spy(*a, **kw):
        asked.append(kw["elevation_deg"])
        return real_lift(*a, **kw)

    monkeypatch.setattr(pipeline, "lift_global", spy)
    return asked


def test_the_choices_expect_the_elevation_the_travel_reads(long_walk, monkeypatch):
    # the frontal walk 20 deg down, only the height given (300 frames, 2 px): the trunk's
    # own lean reads -5 deg (level), and the mirrored trunk wins; the travel reads 19.1
    # (measured 79.5 mm with it, 112.6 without; since the legs' floor cost, session 19, which
    # takes its down from the reading too: 44.2 and 61.5)
    import humanimation.refine.pipeline as pipeline
    case = synthesize(long_walk.joints_world, long_walk.fps, pitch_deg=20.0, noise_px=2.0, rng=0)
    asked = _record_choice_elevations(monkeypatch)
    m = reconstruct(case.tracks, camera=case.camera, height_m=long_walk.standing_height_m)
    with_reading = root_relative_mpjpe_mm(m.joints_cam, case.joints_cam)
    d = m.diagnostics
    assert d["travel_elevation_deg"] == pytest.approx(20.0, abs=1.5) and d["travel_depth_sd_m"] > 0.5
    assert d["view_elevation_deg"] == d["travel_elevation_deg"]          # the travel's, not the trunk's
    assert asked and all(e == pytest.approx(d["travel_elevation_deg"], abs=0.01) for e in asked)
    monkeypatch.setattr(pipeline, "travel_elevation_deg", lambda *a: (float("nan"), 0.0))
    asked.clear()
    m = reconstruct(case.tracks, camera=case.camera, height_m=long_walk.standing_height_m)
    without = root_relative_mpjpe_mm(m.joints_cam, case.joints_cam)
    assert m.diagnostics["travel_elevation_deg"] is None and set(asked) == {0.0}
    assert with_reading < 50 and without > with_reading + 10


def test_a_reading_below_level_is_taken_as_level(long_walk, monkeypatch):
    # cameras look level or down at people: a travel reading up (here -1.2 deg, noise
    # on a level camera) leaves the level prior
    import humanimation.refine.pipeline as pipeline
    case = synthesize(long_walk.joints_world[:120], long_walk.fps, yaw_deg=30.0, noise_px=2.0, rng=0)
    asked = _record_choice_elevations(monkeypatch)
    monkeypatch.setattr(pipeline, "travel_elevation_deg", lambda *a: (-7.0, 1.0))
    m = reconstruct(case.tracks, camera=case.camera, height_m=long_walk.standing_height_m)
    assert m.diagnostics["travel_elevation_deg"] == -7.0 and set(asked) == {0.0}
