"""Cameras that look down at the subject: the synthetic placement (mocap/synthetic.py)
and the key triangle's tilt prior (lift/global_choice.py, TILT_W)."""

import numpy as np
import pytest

import humanimation.lift.global_choice as gc
from humanimation.lift import pose_prior
from humanimation.errors import InputError
from humanimation.metrics import root_relative_mpjpe_mm
from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize
from humanimation.reconstruct import reconstruct
from humanimation.skeleton import JOINT_INDEX as J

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
    # trunk (top away) is chosen in every frame, 187 mm; with it 23 mm, the true tilt in
    # every frame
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
    assert with_prior < 40 and without > 150
