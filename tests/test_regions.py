"""Body parts followed as regions (humanimation.track.regions): geometry and motion, with numbers."""

import cv2
import numpy as np
import pytest

from humanimation.skeleton import JOINT_INDEX
from humanimation.track.flow import FlowSettings
from humanimation.track.regions import (RegionSettings, apply, fit_similarity, limb_band, part_motions,
                                        torso_polygon)


def textured(h=240, w=320, seed=0):
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.uniform(0, 255, (h, w)).astype(np.float32), (0, 0), 2.0)
    return cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def similarity(angle_deg, scale, t):
    a = np.radians(angle_deg)
    return np.array([[scale * np.cos(a), -scale * np.sin(a), t[0]], [scale * np.sin(a), scale * np.cos(a), t[1]]])


def test_band_is_limb_width_times_length_and_starts_along_the_bone():
    s = RegionSettings(limb_width=0.4, limb_start=0.25)
    band = limb_band(np.array([10.0, 20.0]), np.array([10.0, 120.0]), s)
    # A vertical bone of 100 px: 40 px wide, from 25 px below the upper joint to the lower joint.
    assert np.allclose(sorted(set(band[:, 0])), [-10.0, 30.0])
    assert np.allclose(sorted(set(band[:, 1])), [45.0, 120.0])
    assert limb_band(np.array([0.0, 0.0]), np.array([3.0, 0.0]), s) is None   # shorter than 2 x the minimum width


def test_torso_polygon_shrinks_about_its_centre_and_needs_all_corners():
    uv = np.full((16, 2), np.nan)
    for name, p in (("right_shoulder", (0, 0)), ("left_shoulder", (100, 0)), ("left_hip", (100, 200)),
                    ("right_hip", (0, 200))):
        uv[JOINT_INDEX[name]] = p
    quad = torso_polygon(uv, 0.5)
    assert np.allclose(quad, [[25, 50], [75, 50], [75, 150], [25, 150]])
    uv[JOINT_INDEX["left_hip"]] = np.nan
    assert torso_polygon(uv, 0.5) is None


def test_part_motion_recovers_a_known_similarity():
    img0 = textured()
    A_true = similarity(4.0, 1.03, (3.5, -2.0))
    # img1(A x) = img0(x): warp img0 forward by A.
    img1 = cv2.warpAffine(img0, A_true, (img0.shape[1], img0.shape[0]), flags=cv2.INTER_LINEAR)
    part = np.array([[100.0, 80.0], [200.0, 80.0], [200.0, 160.0], [100.0, 160.0]])
    A, none = part_motions(img0, img1, [part, None], RegionSettings(), FlowSettings())
    assert none is None
    q = np.array([150.0, 120.0])
    assert np.linalg.norm(apply(A, q) - apply(A_true, q)) < 0.2
    assert np.allclose(A[:, :2], A_true[:, :2], atol=0.01)


def test_a_flat_part_has_no_motion_rather_than_a_guess():
    img = np.full((120, 160), 128, np.uint8)
    part = np.array([[20.0, 20.0], [100.0, 20.0], [100.0, 100.0], [20.0, 100.0]])
    assert part_motions(img, img, [part], RegionSettings(), FlowSettings()) == [None]


def test_fit_refuses_too_few_consistent_corners():
    s = RegionSettings(min_features=6, min_inlier_frac=0.5)
    rng = np.random.default_rng(1)
    p0 = rng.uniform(0, 100, (10, 2))
    p1 = p0 + 5.0
    assert np.allclose(fit_similarity(p0, p1, np.zeros(10), s)[:, 2], 5.0, atol=1e-6)
    fb = np.full(10, np.inf)
    fb[:5] = 0.0                        # only 5 corners tracked both ways
    assert fit_similarity(p0, p1, fb, s) is None
    p1_random = rng.uniform(0, 100, (10, 2))   # no common motion: RANSAC keeps few
    assert fit_similarity(p0, p1_random, np.zeros(10), s) is None
