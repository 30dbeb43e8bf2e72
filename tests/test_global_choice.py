"""The global choices' building blocks (lift/global_choice.py)."""

import numpy as np
import pytest

import humanimation.lift.global_choice as gc
from humanimation.lift import planted, pose_prior
from humanimation.calibrate.p3p import key_triangle_poses
from humanimation.lift.expand import candidates_for, posture_costs
from humanimation.lift.limits import twist_violation
from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize
from humanimation.skeleton import KEY_JOINTS, NUM_JOINTS


@pytest.fixture(scope="module")
def dance():
    X, fps = load_clip(shared_data_dir() / "mocap/cmu_05_06_dance.bvh", frames=slice(0, 60))
    return synthesize(X, fps, yaw_deg=30, noise_px=2.0, rng=3)


def _brute_force(group, rays, X, L, twisted):
    """Every combination placed joint by joint from scratch (each candidate's twist
    violation appended to ``twisted``)."""
    G = len(group)
    unary, cand = [], []
    for c in range(2 ** G):
        combo = [(c >> (G - 1 - i)) & 1 for i in range(G)]
        Xc = X.copy()
        u = np.zeros(len(X))
        for i, j in enumerate(group):
            cj, rs, viol = candidates_for(j, rays, Xc, L[j])
            twist = twist_violation(j, cj, Xc[:, None])       # the trunk's twist limit (a hip)
            twisted.append(twist)
            uj = gc._unary(viol + twist, rs.lengthened_m, L[j]) + posture_costs(j, cj, Xc) + pose_prior.costs(j, cj, Xc)
            u += np.nan_to_num(uj[:, combo[i]], nan=0.0)
            Xc[:, j] = cj[:, combo[i]]
        unary.append(u)
        cand.append(Xc[:, list(group)])
    return np.stack(cand, 1), np.stack(unary, 1)


def test_group_candidates_equal_every_combination_placed_from_scratch(dance):
    case = dance
    rays = case.camera.rays(case.tracks.uv)
    L = case.skeleton.parent_lengths()
    key = list(KEY_JOINTS)
    P = key_triangle_poses(case.tracks.uv[:, key], np.array(case.skeleton.key_triangle_m()), case.camera).points_cam
    X = np.full((len(rays), NUM_JOINTS, 3), np.nan)
    X[:, key] = P[:, 0]
    twisted = []
    for level in gc.GROUP_LEVELS:
        picked = []
        for g in level:
            cand, unary, combos = gc._group_candidates(g, rays, X, L)
            want_cand, want_unary = _brute_force(g, rays, X, L, twisted)
            assert combos.shape == (2 ** len(g), len(g))
            np.testing.assert_allclose(unary, want_unary, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(cand, want_cand, rtol=1e-12, atol=1e-12, equal_nan=True)
            assert np.ptp(unary, axis=1).max() > 0            # the combinations do differ
            picked.append((g, cand[np.arange(len(X)), np.argmin(unary, axis=1)]))
        for g, placed in picked:                          # the next level hangs from this one
            X[:, list(g)] = placed
    # some pelvis candidates of this dance turn beyond the twist limit (and pay for it)
    assert np.nanmax(np.concatenate([t.ravel() for t in twisted])) > 0


def test_forearm_prior_charges_only_a_hand_well_behind_the_trunk():
    from humanimation.lift import limits
    from humanimation.skeleton import JOINT_INDEX as J
    # trunk facing -z (toward a camera at the origin): right = -x, up = -y, forward = -z
    X = np.full((1, NUM_JOINTS, 3), np.nan)
    X[0, J["right_shoulder"]] = [-0.18, -0.3, 4.0]
    X[0, J["left_shoulder"]] = [0.18, -0.3, 4.0]
    X[0, J["chest"]] = [0.0, -0.12, 4.0]
    X[0, J["right_elbow"]] = [-0.2, 0.0, 4.0]
    fwd = limits.body_frame(X[:, J["right_shoulder"]], X[:, J["left_shoulder"]], X[:, J["chest"]])[2][0]
    np.testing.assert_allclose(fwd, [0, 0, -1], atol=1e-12)

    def cost(forward):                                  # forearm 0.25 m, forward component `forward`
        d = np.array([0.0, np.sqrt(1 - forward ** 2), -forward])
        return limits.posture_cost(J["right_wrist"], (X[0, J["right_elbow"]] + 0.25 * d)[None], X)[0]

    assert cost(0.6) == 0.0 and cost(-limits.FOREARM_MARGIN + 1e-9) == 0.0
    behind = -limits.FOREARM_MARGIN - limits.FOREARM_SCALE            # one scale past the margin
    assert cost(behind) == pytest.approx(limits.FOREARM_W)
    assert cost(-0.9) > cost(-0.6) > 0
    # the elbow itself has its own (standing) prior, unchanged by this one
    assert limits.posture_cost(J["right_elbow"], X[:, J["right_elbow"]], X)[0] > 0


def test_an_upper_arm_swung_back_costs_more_than_one_raised_forward_by_as_much():
    from humanimation.lift import limits
    from humanimation.skeleton import JOINT_INDEX as J
    # trunk facing -z (toward a camera at the origin): right = -x, up = -y, forward = -z
    X = np.full((1, NUM_JOINTS, 3), np.nan)
    X[0, J["right_shoulder"]] = [-0.18, -0.3, 4.0]
    X[0, J["left_shoulder"]] = [0.18, -0.3, 4.0]
    X[0, J["chest"]] = [0.0, -0.12, 4.0]

    def cost(joint, forward_deg):                       # upper arm 0.3 m, swung forward of hanging
        a = np.radians(forward_deg)
        shoulder = X[0, J["right_shoulder" if joint == "right_elbow" else "left_shoulder"]]
        return limits.posture_cost(J[joint], (shoulder + 0.3 * np.array([0.0, np.cos(a), -np.sin(a)]))[None], X)[0]

    assert limits.ARM_BACK_SCALE_DEG == 45.0
    for arm in ("right_elbow", "left_elbow"):
        assert cost(arm, 0.0) == pytest.approx(0.0, abs=1e-12)
        assert cost(arm, 40.0) == pytest.approx((40 / 75) ** 2)              # forward: the standing scale
        assert cost(arm, -40.0) == pytest.approx((40 / 45) ** 2)             # back: the narrower one
        # the zombie walk's arm raised 78 deg forward against its mirror 40 deg back: the
        # standing prior's lead for the mirror, 1.08 - 0.28, is down to 1.08 - 0.79
        assert cost(arm, 78.0) - cost(arm, -40.0) == pytest.approx((78 / 75) ** 2 - (40 / 45) ** 2)
    # the knees keep one symmetric scale
    hip = np.array([-0.1, 0.2, 4.0])
    X[0, J["right_hip"]] = hip

    def knee(forward_deg):                              # thigh 0.4 m, swung forward of hanging
        a = np.radians(forward_deg)
        return limits.posture_cost(J["right_knee"], (hip + 0.4 * np.array([0.0, np.cos(a), -np.sin(a)]))[None], X)[0]

    assert knee(-30.0) == pytest.approx(knee(30.0))


def test_head_prior_prefers_the_head_centre_forward_of_the_neck():
    from humanimation.lift import limits
    from humanimation.skeleton import JOINT_INDEX as J
    # trunk facing -z (toward a camera at the origin): right = -x, up = -y, forward = -z
    X = np.full((1, NUM_JOINTS, 3), np.nan)
    X[0, J["right_shoulder"]] = [-0.18, -0.3, 4.0]
    X[0, J["left_shoulder"]] = [0.18, -0.3, 4.0]
    X[0, J["chest"]] = [0.0, -0.12, 4.0]
    X[0, J["neck"]] = [0.0, -0.3, 4.0]

    def cost(forward_deg):                              # head 0.2 m from the neck, leaning forward
        a = np.radians(forward_deg)
        head = X[0, J["neck"]] + 0.2 * np.array([0.0, -np.cos(a), -np.sin(a)])
        return limits.posture_cost(J["head"], head[None], X)[0]

    # free from 10 degrees back (a skull-base head joint) to 35 forward (a detector's head centre)
    for a in (-10.0, 0.0, 12.5, 34.9):
        assert cost(a) == pytest.approx(0.0, abs=1e-12), a
    assert cost(45.0) == pytest.approx((10 / 40) ** 2)                # 10 deg past the cone, scale 40
    assert cost(-30.0) == pytest.approx((20 / 40) ** 2)
    # a head centre seen 34 deg in front of the neck beats its mirror behind it
    assert cost(34.0) < cost(-34.0)


def test_planted_ankles_weigh_only_frames_where_the_ankle_image_stands_still():
    from humanimation.camera import Camera
    from humanimation.skeleton import JOINT_INDEX as J
    N, fps = 5, 30.0
    cam = Camera.from_focal(1000.0, (1280, 720))
    uv = np.zeros((N, NUM_JOINTS, 2))
    # the right ankle moves 1 px per frame (0.12 m/s at 4 m: planted), then 10 px (1.2 m/s: swinging)
    uv[:, J["right_ankle"], 0] = [0, 1, 2, 12, 22]
    X = np.full((N, NUM_JOINTS, 3), np.nan)
    X[:, J["right_hip"]] = X[:, J["left_hip"]] = [0, 0, 4.0]
    level = gc.GROUP_LEVELS[gc.LEG_LEVEL]
    cand = np.zeros((N, 4, 2, 3))
    cand[..., 1, 2] = np.arange(4)
    per_group = [(cand, None, None), (cand, None, None)]
    Xv, w = planted.ankle_velocity_terms(per_group, planted.leg_still_steps(level, uv, X, cam, fps), fps, K=4)
    assert Xv.shape == (2, N, 4, 3) and np.all(Xv[..., 2] == np.arange(4))
    full = 1.0 / (planted.ANKLE_SPEED_M_S / fps) ** 2
    np.testing.assert_allclose(w[0], [full, full, 0, 0])                    # right: planted, then swinging
    np.testing.assert_allclose(w[1], full)                                  # left ankle still: planted throughout


def test_planted_feet_keep_the_hops_crouch(monkeypatch):
    # measured (hops, yaw 0, exact 2D and lengths, 400 frames): without the feet the
    # crouch before each hop came out as straight legs leaning away (left thigh 15-20 deg
    # forward of the trunk instead of 55-77, knee 300-400 mm off): 25.4 mm; with them 10.3.
    # On this crouch alone (frames 150-230): 77 mm without, 22 with.
    from humanimation.metrics import root_relative_mpjpe_mm
    from humanimation.reconstruct import reconstruct
    X, fps = load_clip(shared_data_dir() / "mocap/cmu_01_01_jump_hops_assimp.bvh", frames=slice(150, 230))
    case = synthesize(X, fps)

    def err():
        m = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton)
        return root_relative_mpjpe_mm(m.joints_cam, case.joints_cam)
    with_feet = err()
    monkeypatch.setattr(planted, "ANKLE_SPEED_M_S", 0.0)
    without = err()
    assert with_feet < 35 and without > 60


def test_lift_global_with_a_given_key_triangle_path_is_the_same_and_leaves_it_alone(dance):
    """The pipeline hands lift_global the key triangle it already chose (a clip short
    enough to be its own reading sample): same joints, and the path is not written into."""
    case = dance
    uv = case.tracks.uv
    path = gc.key_triangle_path(uv, case.camera, case.skeleton, 30.0)
    before = path.X.copy()
    X_given, _ = gc.lift_global(uv, case.camera, case.skeleton, fps=30.0, key_path=path)
    X_alone, _ = gc.lift_global(uv, case.camera, case.skeleton, fps=30.0)
    np.testing.assert_array_equal(X_given, X_alone)
    np.testing.assert_array_equal(path.X, before)
    assert np.isfinite(X_given).all() and np.isnan(before[:, 0]).all()     # the path holds the triangle only


def test_cross3_is_the_cross_product():
    from humanimation.lift.limits import cross3
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(5, 4, 3)), rng.normal(size=(4, 3))
    np.testing.assert_allclose(cross3(a, b), np.cross(a, b), atol=1e-12)
    np.testing.assert_allclose(cross3(np.array([1.0, 0, 0]), np.array([0, 1.0, 0])), [0, 0, 1.0])


def test_floor_costs_charge_a_planted_ankle_held_above_the_floor_of_the_first_choices():
    from humanimation.camera import Camera
    from humanimation.skeleton import JOINT_INDEX as J
    N, fps = 20, 30.0
    cam = Camera.from_focal(1000.0, (1280, 720))
    uv = np.zeros((N, NUM_JOINTS, 2))
    uv[10:, J["left_ankle"], 0] = 10.0 * np.arange(10)          # the left ankle swings from frame 10
    X = np.full((N, NUM_JOINTS, 3), np.nan)
    X[:, J["right_hip"]] = X[:, J["left_hip"]] = [0, 0, 4.0]
    level = gc.GROUP_LEVELS[gc.LEG_LEVEL]
    cand = np.zeros((N, 4, 2, 3))
    cand[..., 2] = 4.0
    cand[:, :, 1, 1] = [1.0, 0.8, 0.95, 0.7]      # the ankle candidates' heights: 1.0, 0.8, 0.95 and 0.7 m below the camera
    per_group = [(cand, None, None), (cand, None, None)]
    choice = np.zeros((2, N), dtype=int)           # the first choices stand on the floor, 1 m below the camera
    down = np.array([0.0, 1.0, 0.0])
    cost = planted.floor_costs(per_group, choice, planted.leg_still_steps(level, uv, X, cam, fps), down, K=4)
    assert cost.shape == (2, N, 4)
    excess = np.maximum(0.0, np.array([0.0, 0.2, 0.05, 0.3]) - planted.FLOOR_FREE_M)
    expected = planted.FLOOR_W * (excess / planted.FLOOR_SCALE_M) ** 2      # 0, 40, 0 (within the free 0.1 m), 160
    np.testing.assert_allclose(cost[0], np.broadcast_to(expected, (N, 4)))   # right ankle planted throughout
    np.testing.assert_allclose(cost[1, :10], np.broadcast_to(expected, (10, 4)))
    assert np.all(cost[1, 11:] == 0)                                         # swinging: no floor
    # too few planted ankle-frames to read a floor from
    uv_moving = uv.copy()
    uv_moving[:, [J["right_ankle"], J["left_ankle"]], 0] = 10.0 * np.arange(N)[:, None]
    assert planted.floor_costs(per_group, choice, planted.leg_still_steps(level, uv_moving, X, cam, fps), down,
                               K=4) is None


def test_a_still_foot_on_its_toes_is_not_taken_for_a_raised_leg(monkeypatch):
    # the shared dance, exact 2D, yaw 0: from frame 660 the dancer stands on the right leg,
    # the left foot resting behind on its toes, 10 cm up.  Without the floor the choices took
    # the mirrored thigh, raised forward with the shank back, the ankle 35 cm up (measured:
    # left knee 535 mm off in the camera frame, against 77 with the floor)
    from humanimation.reconstruct import reconstruct
    from humanimation.skeleton import JOINT_INDEX as J
    X, fps = load_clip(shared_data_dir() / "mocap/cmu_05_06_dance.bvh")
    case = synthesize(X, fps)

    def knee_mm():
        m = reconstruct(case.tracks, camera=case.camera, skeleton=case.skeleton, noise_px=0)
        return 1000 * np.linalg.norm(m.joints_cam[660:, J["left_knee"]] - case.joints_cam[660:, J["left_knee"]],
                                     axis=-1).mean()
    with_floor = knee_mm()
    monkeypatch.setattr(planted, "FLOOR_W", 0.0)
    assert with_floor < 150 and knee_mm() > 400
