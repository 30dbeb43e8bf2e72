"""The arm-leg coordination of walking in the global choices (lift/global_choice.py)."""

import numpy as np
import pytest

import humanimation.lift.global_choice as gc
from humanimation.lift import pose_prior
from humanimation.lift.limits import body_frame
from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize
from humanimation.reconstruct import reconstruct
from humanimation.skeleton import JOINT_INDEX as J


def _clip(name, n=200, yaw=0.0):
    X, fps = load_clip(shared_data_dir() / f"mocap/{name}.bvh", frames=slice(0, n))
    return synthesize(X, fps, yaw_deg=yaw), fps


def _forward(X):
    return body_frame(X[:, J["right_shoulder"]], X[:, J["left_shoulder"]], X[:, J["chest"]])[2]


@pytest.mark.parametrize("name, walks", [("cmu_02_01_walk", True), ("cmu_05_06_dance", False),
                                         ("cmu_01_01_jump_hops_assimp", False)])
def test_only_a_walking_body_counts_as_walking(name, walks):
    case, fps = _clip(name)
    thighs, info = gc.gait_thighs(case.joints_cam, fps, _forward(case.joints_cam))
    assert info["applied"] is walks and (thighs is not None) is walks
    if walks:
        # the CMU walk: 1.2 m/s forward, thighs in antiphase
        assert info["forward_speed_m_s"] == pytest.approx(1.2, abs=0.15)
        assert info["thigh_correlation"] < -0.8
        assert thighs.shape == (200, 2) and abs(np.mean(thighs[:, 0])) < 1e-9
    elif name.startswith("cmu_01"):
        assert info["thigh_correlation"] > 0.9          # hops: both legs together


def test_gait_cost_charges_an_arm_swinging_with_its_own_leg():
    N = 4
    axes = np.tile(np.eye(3), (N, 1, 1))                # right = x, up = y, forward = z
    shoulder = np.zeros((N, 3))
    # candidate 0 swings forward (+z), candidate 1 back, at +-0.2 rad about the mean 0
    elbow = np.zeros((N, 2, 3))
    elbow[:, 0] = [0.0, -np.cos(0.2), np.sin(0.2)]
    elbow[:, 1] = [0.0, -np.cos(0.2), -np.sin(0.2)]
    thigh = np.full(N, 0.3)                           # the same-side thigh forward
    cost = gc._gait_cost(elbow, shoulder, axes, thigh)
    assert cost[:, 0] == pytest.approx(gc.GAIT_W * 0.2 * 0.3 / gc.GAIT_SCALE_RAD ** 2)
    np.testing.assert_allclose(cost[:, 1], 0.0)


def test_walk_seen_from_the_front_swings_its_arms_the_right_way(monkeypatch):
    # measured (400 frames, exact 2D): without it the right arm is mirrored for the whole
    # clip (right elbow 96 mm off on average); with it 33 mm.  (The learned pose prior
    # alone also gets this arm right, 10.7 mm with or without the coupling: it is off here,
    # so that what is tested is the coupling.)
    monkeypatch.setattr(pose_prior, "WEIGHT", 0.0)
    case, fps = _clip("cmu_02_01_walk", n=400)
    T = case.joints_cam

    def arm_error(m):
        e = J["right_elbow"]
        return float(np.mean(np.linalg.norm(m.joints_cam[:, e] - T[:, e], axis=-1))) * 1000

    with_gait = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton, method="global")
    assert with_gait.diagnostics["gait_coupling"]["applied"] is True
    monkeypatch.setattr(gc, "GAIT_W", 0.0)
    without = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton, method="global")
    assert without.diagnostics["gait_coupling"]["applied"] is False
    assert arm_error(with_gait) < 0.6 * arm_error(without)


def test_thigh_swing_is_read_about_the_worlds_vertical():
    # a level camera (down = +y) and one looking down 20 deg; the body faces the camera (-z)
    X = np.zeros((3, 16, 3))
    for side, a in (("right", 0.3), ("left", -0.3)):            # right thigh 0.3 rad forward, left back
        X[:, J[f"{side}_hip"]] = [0.1 if side == "right" else -0.1, 0.0, 4.0]
        X[:, J[f"{side}_knee"]] = X[:, J[f"{side}_hip"]] + 0.4 * np.array([0.0, np.cos(a), -np.sin(a)])
    fwd = np.tile([0.0, 0.0, -1.0], (3, 1))
    np.testing.assert_allclose(gc.thigh_swing(X, fwd, np.array([0.0, 1.0, 0.0])), [[0.3, -0.3]] * 3, atol=1e-12)
    # the same body seen from a camera 20 deg down: its points turned about the camera's x axis
    e = np.radians(20.0)
    R = np.array([[1, 0, 0], [0, np.cos(e), -np.sin(e)], [0, np.sin(e), np.cos(e)]])
    down = R @ np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(down, [0.0, np.cos(e), np.sin(e)], atol=1e-12)
    np.testing.assert_allclose(gc.thigh_swing(X @ R.T, fwd @ R.T, down), [[0.3, -0.3]] * 3, atol=1e-12)
