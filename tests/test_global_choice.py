"""The global choices' building blocks (lift/global_choice.py)."""

import numpy as np
import pytest

import humanimation.lift.global_choice as gc
from humanimation.calibrate.p3p import key_triangle_poses
from humanimation.lift.expand import candidates_for, posture_costs
from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize
from humanimation.skeleton import KEY_JOINTS, NUM_JOINTS


@pytest.fixture(scope="module")
def dance():
    X, fps = load_clip(shared_data_dir() / "mocap/cmu_05_06_dance.bvh", frames=slice(0, 60))
    return synthesize(X, fps, yaw_deg=30, noise_px=2.0, rng=3)


def _brute_force(group, rays, X, L):
    """Every combination placed joint by joint from scratch."""
    G = len(group)
    unary, cand = [], []
    for c in range(2 ** G):
        combo = [(c >> (G - 1 - i)) & 1 for i in range(G)]
        Xc = X.copy()
        u = np.zeros(len(X))
        for i, j in enumerate(group):
            cj, rs, viol = candidates_for(j, rays, Xc, L[j])
            uj = gc._unary(viol, rs.lengthened_m, L[j]) + posture_costs(j, cj, Xc)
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
    for level in gc.GROUP_LEVELS:
        picked = []
        for g in level:
            cand, unary, combos = gc._group_candidates(g, rays, X, L, 1.0)
            want_cand, want_unary = _brute_force(g, rays, X, L)
            assert combos.shape == (2 ** len(g), len(g))
            np.testing.assert_allclose(unary, want_unary, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(cand, want_cand, rtol=1e-12, atol=1e-12, equal_nan=True)
            assert np.ptp(unary, axis=1).max() > 0            # the combinations do differ
            picked.append((g, cand[np.arange(len(X)), np.argmin(unary, axis=1)]))
        for g, placed in picked:                          # the next level hangs from this one
            X[:, list(g)] = placed
