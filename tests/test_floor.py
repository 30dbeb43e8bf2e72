"""The floor term of the sequence fit: planted ankles held near one plane (refine/sequence.py)."""

import numpy as np
import pytest

from humanimation.camera import Camera
from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize
from humanimation.reconstruct import reconstruct
from humanimation.refine import floor as FL
from humanimation.refine import sequence as SQ
from humanimation.refine.floor import planted_mask
from humanimation.skeleton import JOINT_INDEX, NUM_JOINTS

RA, LA, NECK = JOINT_INDEX["right_ankle"], JOINT_INDEX["left_ankle"], JOINT_INDEX["neck"]
UP_WORLD = np.array([0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def walk():
    X, fps = load_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh")
    return X[:240], fps


def _body_on(feet: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(N, 16, 3): both ankles at ``feet`` (N, 3), the neck 1.4 m above them along ``up``, the
    other joints on the way (a stick standing on the floor)."""
    X = feet[:, None, :] + np.linspace(0.1, 1.4, NUM_JOINTS)[None, :, None] * up
    X[:, RA] = X[:, LA] = feet
    X[:, NECK] = feet + 1.4 * up
    return X


def _floor_mask(N):
    m = np.zeros((N, NUM_JOINTS), dtype=bool)
    m[:, [RA, LA]] = True
    return m


def test_floor_points_plane_line_and_in_place():
    cam = Camera.from_focal(1000.0, (1920, 1080))

    def floor_points(mask, X):
        return FL.floor_points(mask, X, cam.project(X))

    rng = np.random.default_rng(0)
    tilt = np.radians(8.0)
    n_true = np.array([0.0, -np.cos(tilt), -np.sin(tilt)])        # up in a camera that looks down 8 deg
    u1 = np.array([1.0, 0.0, 0.0])
    u2 = np.cross(n_true, u1)
    origin = np.array([0.0, 1.2, 4.5])
    # spread over a 2 x 2 m patch: the plane itself
    a, b = rng.uniform(-1, 1, (2, 200))
    feet = origin + a[:, None] * u1 + b[:, None] * u2
    fp, how = floor_points(_floor_mask(200), _body_on(feet, n_true))
    assert how == "plane"
    assert np.degrees(np.arccos(fp.normal0 @ n_true)) < 0.01
    assert fp.offset0 == pytest.approx(origin @ n_true, abs=1e-9)
    assert len(fp.frames) == 400
    # a straight walk: along a line, the body's up leaning 5 deg forward along it
    feet = origin + np.linspace(-1.5, 1.5, 200)[:, None] * u2 + rng.normal(0, 0.05, (200, 1)) * u1
    lean = np.radians(5.0)
    up_body = np.cos(lean) * n_true + np.sin(lean) * u2
    fp, how = floor_points(_floor_mask(200), _body_on(feet, up_body))
    assert how == "line"
    assert np.degrees(np.arccos(fp.normal0 @ n_true)) < 1.0        # the lean along the line is removed
    # in one place: no floor term, and the reason says so -- also when the start puts the
    # still feet at depths 0.3 m apart (the spread is read in the image)
    feet = origin + rng.normal(0, 0.03, (200, 3))
    fp, how = floor_points(_floor_mask(200), _body_on(feet, n_true))
    assert fp is None and "one place" in how
    X = _body_on(feet, n_true)
    X[:, [RA, LA]] *= (1 + rng.normal(0, 0.3 / 4.5, (200, 1)))[:, :, None]  # along their rays
    fp, how = floor_points(_floor_mask(200), X)
    assert fp is None and "one place" in how
    fp, how = floor_points(np.zeros((200, NUM_JOINTS), bool), _body_on(feet, n_true))
    assert fp is None and "fewer than" in how


def test_planted_mask_from_image_speed():
    N, fps, f = 30, 30.0, 1000.0
    cam = Camera.from_focal(f, (1280, 720))
    uv = np.full((N, NUM_JOINTS, 2), 300.0)
    uv[10:, RA, 0] += 10.0 * np.arange(1, N - 9)                # 10 px a frame from frame 10: 1.2 m/s at 4 m
    uv[20, LA] = np.nan                                         # unseen: not planted
    X = np.zeros((N, NUM_JOINTS, 3))
    X[..., 2] = 4.0
    m = planted_mask(uv, X, cam, fps)
    assert m[:10, RA].all() and not m[10:, RA].any()
    assert not m[20, LA] and m[:20, LA].all() and m[21:, LA].all()
    assert not m[:, [j for j in range(NUM_JOINTS) if j not in (RA, LA)]].any()
    # 0.15 m/s at 4 m and 30 fps is 1.25 px a frame: planted; 0.25 m/s (2.1 px) is not
    uv2 = np.full((N, NUM_JOINTS, 2), 300.0)
    uv2[:, RA, 0] += 1.25 * np.arange(N)
    uv2[:, LA, 0] += 2.1 * np.arange(N)
    m2 = planted_mask(uv2, X, cam, fps)
    assert m2[:, RA].all() and not m2[:, LA].any()


@pytest.mark.parametrize("estimate_focal", [False, True])
def test_floor_rows_match_finite_differences(walk, estimate_focal):
    X, fps = walk
    case = synthesize(X[:12], fps, yaw_deg=60, noise_px=1.0, rng=0)
    X0 = case.joints_cam * 1.01
    n0 = case.world2cam_R @ UP_WORLD
    fp = FL.FloorPoints(np.arange(12), np.full(12, RA), n0, float(np.median(X0[:, RA] @ n0)))
    w = np.full((12, NUM_JOINTS), 0.5)
    prob = SQ._Problem(case.tracks.uv, w, case.camera, case.skeleton, fps, 2.0, estimate_focal, 50.0, 0.1,
                       False, fp)
    rng = np.random.default_rng(1)
    x = rng.normal(0, 0.05, prob.n_params)
    x[:prob.nz] += np.log(np.linalg.norm(X0, axis=-1)).ravel()
    x[prob.i_floor + 2] = fp.offset0
    r, Jm = prob.residuals(x, with_jac=True)
    Ja = Jm.toarray()[prob.r_floor:]
    Jn = np.zeros_like(Ja)
    h = 1e-6
    for k in range(prob.n_params):
        xp, xm = x.copy(), x.copy()
        xp[k] += h
        xm[k] -= h
        Jn[:, k] = (prob.residuals(xp)[prob.r_floor:] - prob.residuals(xm)[prob.r_floor:]) / (2 * h)
    assert len(r) - prob.r_floor == 12 + 2                      # one row per floor point, two for the tilt prior
    assert np.abs(Ja - Jn).max() < 1e-5 * max(1.0, np.abs(Jn).max())
    assert np.abs(Jn).max() > 1.0                               # the rows do depend on the unknowns


def test_the_fit_finds_the_floor_of_a_walk(walk):
    X, fps = walk
    case = synthesize(X, fps, yaw_deg=60, noise_px=2.0, rng=0)
    m = reconstruct(case.tracks, camera=case.camera, height_m=1.75)
    fl = m.diagnostics["floor"]
    assert fl["used"] and fl["start"] == "line" and fl["points"] > 50
    n_true = case.world2cam_R @ UP_WORLD
    n_fit = np.array(fl["normal_cam"])
    assert np.degrees(np.arccos(n_fit @ n_true)) < 5.0
    # the planted ankles, as fitted, on the true floor: their heights above it spread little
    planted = np.array(m.diagnostics["planted"], dtype=bool)         # (N, 16)
    assert planted.sum() == fl["points"] and not planted[:, [JOINT_INDEX["head"], NECK]].any()
    P = m.joints_cam[planted]
    h = P @ n_true
    assert np.percentile(np.abs(h - np.median(h)), 90) < 0.06
