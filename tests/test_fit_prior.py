"""The pose prior's term in the sequence fit (refine/sequence.py, residual 7)."""

import numpy as np
import pytest

from humanimation.lift import pose_prior
from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize
from humanimation.refine import sequence as SQ
from humanimation.skeleton import JOINT_INDEX, JOINT_NAMES, NUM_JOINTS


@pytest.fixture(scope="module")
def walk():
    X, fps = load_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh")
    return X[:120], fps


def _problem(case, fps, prior_w):
    w = np.full((case.tracks.n_frames, NUM_JOINTS), 0.5)
    return SQ._Problem(case.tracks.uv, w, case.camera, case.skeleton, fps, 2.0, False, 50.0, 0.1,
                       False, None, prior_w)


def _start(prob, X0):
    x = np.zeros(prob.n_params)
    x[:prob.nz] = np.log(np.linalg.norm(X0, axis=-1)).ravel()
    x[prob.nz + prob.ne:prob.nz + prob.ne + prob.ng] = prob.g0
    return x


def test_the_scored_joints_are_the_limbs_lower_joints():
    names = {JOINT_NAMES[k] for k in SQ.PRIOR_JOINTS}
    assert names == {"right_wrist", "left_wrist", "right_ankle", "left_ankle"}
    wrist = JOINT_INDEX["right_wrist"]
    assert SQ.PRIOR_DEPS[wrist] == (wrist, JOINT_INDEX["right_elbow"], JOINT_INDEX["right_shoulder"])


def test_prior_rows_values_and_their_z_derivatives(walk):
    X, fps = walk
    case = synthesize(X[:10], fps, yaw_deg=60, noise_px=1.0, rng=0)
    prob = _problem(case, fps, 0.05)
    assert prob.n_res - prob.r_prior == 10 * len(SQ.PRIOR_JOINTS)
    X0 = case.joints_cam * 1.01
    x = _start(prob, X0)
    r, Jm = prob.residuals(x, with_jac=True)
    Xp = prob.points(x)[0]
    # the values: sqrt(w cost + floor), frame-major
    for i, k in enumerate(SQ.PRIOR_JOINTS):
        cost = pose_prior.costs(k, Xp[:, k][:, None], Xp)[:, 0]
        np.testing.assert_allclose(r[prob.r_prior + i::len(SQ.PRIOR_JOINTS)],
                                   np.sqrt(0.05 * cost + SQ.POSE_PRIOR_FLOOR), rtol=1e-12)
    # the z columns against central differences of the residuals themselves, on the
    # structure's entries: a row by the z of its own joint and of the bones it hangs from
    # (the body frame moves with the other side's shoulder or hip too, which the Jacobian
    # leaves out).  The tables are piecewise linear and the density has a floor: at a kink
    # forward and central differences part, so 95 % of the entries must agree to 1 %.
    Ja = Jm.toarray()[prob.r_prior:]
    h = 1e-5
    K = len(SQ.PRIOR_JOINTS)
    agree, total, biggest = 0, 0, 0.0
    for t in range(10):
        for i, k in enumerate(SQ.PRIOR_JOINTS):
            for j in SQ.PRIOR_DEPS[k]:
                c, row = t * NUM_JOINTS + j, t * K + i
                xp, xm = x.copy(), x.copy()
                xp[c] += h
                xm[c] -= h
                jn = (prob.residuals(xp)[prob.r_prior + row] - prob.residuals(xm)[prob.r_prior + row]) / (2 * h)
                agree += int(abs(Ja[row, c] - jn) <= 1e-2 * max(1.0, abs(jn)))
                total += 1
                biggest = max(biggest, abs(jn))
    assert agree >= 0.95 * total
    assert biggest > 0.05                               # the rows do turn with the ray lengths
    # no entries by the pixel offsets, the bones' lengths or anything else
    assert not np.any(Ja[:, prob.nz:])


def test_no_prior_rows_when_the_weight_is_zero(walk):
    X, fps = walk
    case = synthesize(X[:10], fps, yaw_deg=60, noise_px=1.0, rng=0)
    assert _problem(case, fps, 0.0).n_res == _problem(case, fps, 0.05).r_prior


def test_the_fit_with_the_prior_moves_the_limbs_toward_likelier_poses(walk, monkeypatch):
    X, fps = walk
    case = synthesize(X, fps, yaw_deg=60, noise_px=2.0, rng=0)
    start = case.joints_cam.copy()
    # the right forearm flipped through depth about the elbow in the start: an unlikely pose
    e, wr = JOINT_INDEX["right_elbow"], JOINT_INDEX["right_wrist"]
    d = start[:, wr] - start[:, e]
    ray = start[:, e] / np.linalg.norm(start[:, e], axis=-1, keepdims=True)
    start[:, wr] -= 2 * np.sum(d * ray, axis=-1, keepdims=True) * ray

    def prior_cost(res):
        Xf = res.joints_cam
        return float(sum(pose_prior.costs(k, Xf[:, k][:, None], Xf)[:, 0].sum() for k in SQ.PRIOR_JOINTS))

    monkeypatch.setattr(SQ, "POSE_PRIOR_W", 0.0)
    without = SQ.refine_sequence(start, case.tracks.uv, case.camera, case.skeleton, fps=fps)
    # a heavier weight than the default's, so that the pull shows in a short fit (at the
    # default 0.05 this start's prior cost falls 1.4 %, at 1.0 by 9 %)
    monkeypatch.setattr(SQ, "POSE_PRIOR_W", 1.0)
    with_prior = SQ.refine_sequence(start, case.tracks.uv, case.camera, case.skeleton, fps=fps)
    assert prior_cost(with_prior) < 0.95 * prior_cost(without)
    # and the tracks are still fitted
    assert with_prior.reprojection_px < 1.5 * without.reprojection_px + 0.1
