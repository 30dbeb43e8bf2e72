"""The benchmark metrics (humanimation/metrics.py), pinned with numbers."""

import numpy as np
import pytest

from humanimation.metrics import procrustes_mpjpe_mm, root_relative_mpjpe_mm, wrong_side_fraction
from humanimation.skeleton import JOINT_INDEX as J, NUM_JOINTS, PARENTS


def _body(rng, n=5):
    X = rng.normal(scale=0.3, size=(n, NUM_JOINTS, 3))
    X[..., 2] += 4.0
    return X


def test_wrong_side_counts_flipped_children_beyond_the_threshold():
    rng = np.random.default_rng(0)
    T = _body(rng)
    # every child 5 cm farther than its parent... except the left wrist, 20 cm nearer
    def depth(j):                      # bones from the root
        return 0 if PARENTS[j] < 0 else 1 + depth(PARENTS[j])
    for j in range(NUM_JOINTS):
        T[:, j, 2] = 4.0 + 0.05 * depth(j)
    T[:, J["left_wrist"], 2] = T[:, J["left_elbow"], 2] - 0.20
    assert wrong_side_fraction(T, T) == 0.0
    P = T.copy()
    P[:, J["left_wrist"], 2] = T[:, J["left_elbow"], 2] + 0.20      # mirrored about its parent
    n_bones = sum(p >= 0 for p in PARENTS)
    assert wrong_side_fraction(P, T) == pytest.approx(1 / n_bones)
    # at a 10 cm threshold only the left wrist's bone counts at all: it is wrong in every frame
    assert wrong_side_fraction(P, T, min_dz_m=0.10) == 1.0
    assert wrong_side_fraction(T, T, min_dz_m=0.10) == 0.0
    assert np.isnan(wrong_side_fraction(P, T, min_dz_m=1.0))        # nothing to count


def test_root_relative_and_procrustes_errors_pinned():
    rng = np.random.default_rng(1)
    T = _body(rng)
    # a rigid shift changes nothing root-relative
    assert root_relative_mpjpe_mm(T + [0.3, -0.1, 0.5], T) == pytest.approx(0.0, abs=1e-9)
    # a rotation about the root is undone by Procrustes, not by root alignment
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    rot = (T - T.mean(axis=1, keepdims=True)) @ R.T + T.mean(axis=1, keepdims=True)
    assert procrustes_mpjpe_mm(rot, T) == pytest.approx(0.0, abs=1e-6)
    assert root_relative_mpjpe_mm(rot, T) > 10.0
    # one joint 10 cm off in every frame: 100 mm / 16 joints
    P = T.copy()
    P[:, J["head"], 0] += 0.10
    assert root_relative_mpjpe_mm(P, T) == pytest.approx(100.0 / NUM_JOINTS)


def test_root_relative_mpjpe_over_a_mask_of_joint_frames():
    from humanimation.metrics import root_relative_mpjpe_mm
    from humanimation.skeleton import JOINT_INDEX
    true = np.random.default_rng(0).normal(size=(3, 16, 3))
    pred = true.copy()
    pred[1, JOINT_INDEX["right_wrist"]] += (0.0, 0.0, 0.3)          # one joint-frame 300 mm off
    mask = np.zeros((3, 16), bool)
    mask[1, JOINT_INDEX["right_wrist"]] = mask[2, JOINT_INDEX["head"]] = True
    assert root_relative_mpjpe_mm(pred, true, mask=mask) == pytest.approx(150.0)
    assert root_relative_mpjpe_mm(pred, true) == pytest.approx(300.0 / 48)
    assert np.isnan(root_relative_mpjpe_mm(pred, true, mask=np.zeros((3, 16), bool)))
