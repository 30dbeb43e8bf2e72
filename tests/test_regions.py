"""Body parts followed as regions (humanimation.track.regions): geometry and motion, with numbers."""

import cv2
import numpy as np
import pytest

from humanimation.skeleton import JOINT_INDEX, LIMB_BONES
from humanimation.track.flow import FlowSettings
from humanimation.track.regions import (RegionSettings, apply, band_patch, fit_similarity, limb_band,
                                        part_motions, torso_polygon)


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


def _torso_scene(n=6, shift=(2.0, 1.0)):
    """A textured image sliding by ``shift`` px a frame, and 16 joints on it (a frontal pose)."""
    img0 = textured(240, 320, seed=3)
    uv0 = np.full((16, 2), np.nan)
    pose = {"head": (160, 30), "neck": (160, 60), "chest": (160, 90), "abdomen": (160, 150),
            "right_shoulder": (120, 65), "left_shoulder": (200, 65), "right_hip": (135, 165), "left_hip": (185, 165),
            "right_elbow": (100, 110), "left_elbow": (220, 110), "right_wrist": (95, 150), "left_wrist": (225, 150),
            "right_knee": (135, 200), "left_knee": (185, 200), "right_ankle": (135, 230), "left_ankle": (185, 230)}
    for name, p in pose.items():
        uv0[JOINT_INDEX[name]] = p
    frames = [cv2.warpAffine(img0, np.float32([[1, 0, k * shift[0]], [0, 1, k * shift[1]]]), (320, 240))
              for k in range(n)]
    return frames, uv0, np.array(shift)


def test_a_torso_joint_sliding_off_its_part_is_held_to_the_torso():
    from humanimation.track.passes import PassSettings, TrackingPass
    frames, uv0, shift = _torso_scene()
    rs = JOINT_INDEX["right_shoulder"]
    # Around the shoulder, frame 1 shows its frame-0 look moved 4 px farther than the torso
    # (the arm's edge or the skin sliding): the shoulder's own window follows that.
    u, v = (uv0[rs] + shift).astype(int)
    slid = cv2.warpAffine(frames[0], np.float32([[1, 0, shift[0] + 4], [0, 1, shift[1]]]), (320, 240))
    f1 = frames[1].copy()
    f1[v - 12:v + 13, u - 12:u + 13] = slid[v - 12:v + 13, u - 12:u + 13]
    errors = {}
    for enabled in (True, False):
        tp = TrackingPass(PassSettings(regions=RegionSettings(enabled=enabled)))
        tp.start(frames[0], uv0)
        tp.step(f1)
        errors[enabled] = np.linalg.norm(tp.uv[rs] - (uv0[rs] + shift))
    assert errors[False] > 2.5          # alone, it went with the sliding patch
    assert errors[True] < 0.5           # with the torso, it stays where the torso put it


def test_parts_are_not_used_when_the_joints_do_not_move_with_them():
    from humanimation.track.passes import PassSettings, TrackingPass
    frames, uv0, shift = _torso_scene()
    tp = TrackingPass(PassSettings())
    tp.start(frames[0], uv0)
    members = [JOINT_INDEX[n] for n in ("neck", "chest", "abdomen", "right_shoulder", "left_shoulder",
                                        "right_hip", "left_hip")]
    # All torso joints moved 5 px the other way: they do not move with the torso, which is then not used.
    tp.uv[members] -= (5.0, 0.0)
    prev = tp.uv.copy()
    tp.alive[:] = True
    assert not tp._coherent(np.float32([[1, 0, 2.0], [0, 1, 1.0]]), prev + (5.0, 0.0), members)
    assert tp._coherent(np.float32([[1, 0, 2.0], [0, 1, 1.0]]), prev - shift, members)


def test_band_patch_is_the_band_resampled_along_the_bone():
    img = np.tile(np.arange(320, dtype=np.uint8)[None, :], (240, 1))     # grey level = column
    band = limb_band(np.array([100.0, 120.0]), np.array([164.0, 120.0]), RegionSettings(limb_width=0.25, limb_start=0.0))
    patch = band_patch(img, band)
    assert patch.shape == (12, 32)
    # along the patch, the column advances 64 px over 32 samples: 2 grey levels per sample
    assert np.allclose(np.diff(patch[6]), 2.0, atol=1e-3) and patch[6, 0] == pytest.approx(100.0, abs=1.0)


def test_a_lost_joint_is_carried_by_its_band_only_while_the_band_looks_the_same():
    from humanimation.track.passes import PassSettings, TrackingPass
    frames, uv0, shift = _torso_scene()
    tp = TrackingPass(PassSettings())
    tp.start(frames[0], uv0)
    tp.step(frames[1])
    b = [k for k, (u, l) in enumerate(LIMB_BONES) if l == JOINT_INDEX["right_wrist"]][0]
    assert b in tp.band_patches                     # stored while the wrist was seen
    band = limb_band(uv0[JOINT_INDEX["right_elbow"]] + shift, uv0[JOINT_INDEX["right_wrist"]] + shift, RegionSettings())
    assert tp._band_unchanged(b, frames[1], band)
    covered = frames[1].copy()
    lo, hi = band.min(axis=0).astype(int), band.max(axis=0).astype(int)
    covered[lo[1]:hi[1], lo[0]:hi[0]] = textured(240, 320, seed=9)[lo[1]:hi[1], lo[0]:hi[0]]   # another limb in front
    assert not tp._band_unchanged(b, covered, band)
    flat = np.full_like(frames[1], 128)
    assert not tp._band_unchanged(b, flat, band)


def test_a_limb_joint_slid_up_its_limb_is_pushed_back_out_to_the_shortest_limb():
    from humanimation.track.passes import PassSettings, TrackingPass
    frames, uv0, shift = _torso_scene()
    le, ls, lw = (JOINT_INDEX[n] for n in ("left_elbow", "left_shoulder", "left_wrist"))
    key_len = np.linalg.norm(uv0[le] - uv0[ls])
    for settings, expected in ((PassSettings(), 0.85 * key_len), (PassSettings(min_limb_frac=0), 0.3 * key_len)):
        tp = TrackingPass(settings)
        tp.start(frames[0], uv0)
        direction = (uv0[le] - uv0[ls]) / key_len
        tp.uv[le] = uv0[ls] + 0.3 * key_len * direction   # the elbow slid 70 % of the way up the arm
        tp.uv[lw] = uv0[lw]
        tp._keep_limbs_long()
        assert np.linalg.norm(tp.uv[le] - uv0[ls]) == pytest.approx(expected, rel=1e-6)
        assert np.allclose((tp.uv[le] - uv0[ls]) / np.linalg.norm(tp.uv[le] - uv0[ls]), direction)
        assert np.allclose(tp.uv[lw], uv0[lw])             # the forearm is long enough: left alone
    # The body farther from the camera (its torso half as tall in the image): the limbs may be half as long.
    tp = TrackingPass(PassSettings())
    tp.start(frames[0], uv0)
    tp.uv = uv0[ls] + 0.5 * (uv0 - uv0[ls])
    for slid_to, expected in ((0.45, 0.45), (0.3, 0.425)):
        tp.uv[le] = uv0[ls] + slid_to * key_len * direction
        tp._keep_limbs_long()
        assert np.linalg.norm(tp.uv[le] - uv0[ls]) == pytest.approx(expected * key_len, rel=1e-6)
    # A frame tracked with the parts on ends with no limb shorter than that.
    tp = TrackingPass(PassSettings())
    tp.start(frames[0], uv0)
    tp.step(frames[1])
    from humanimation.skeleton import LIMB_BONES
    for upper, lower in LIMB_BONES:
        if np.all(np.isfinite(tp.uv[[upper, lower]])):
            assert np.linalg.norm(tp.uv[lower] - tp.uv[upper]) >= 0.85 * np.linalg.norm(uv0[lower] - uv0[upper]) - 1e-6


def _lost_shoulder_pass(regions_settings, lost_for):
    """A pass on the sliding torso scene whose right shoulder has been lost for ``lost_for`` frames
    (placed 40 px off, where neither its window nor a template search finds it), stepped once."""
    from humanimation.track.passes import PassSettings, TrackingPass
    frames, uv0, shift = _torso_scene()
    rs = JOINT_INDEX["right_shoulder"]
    tp = TrackingPass(PassSettings(regions=regions_settings, predict_frames=10))
    tp.start(frames[0], uv0)
    tp.step(frames[1])
    tp.alive[rs], tp.predicted[rs] = False, False
    tp.lost_frames[rs] = lost_for
    tp.uv[rs] = tp.uv[rs] + (0.0, 40.0)
    before = tp.uv[rs].copy()
    out, conf, _ = tp.step(frames[2])
    return tp, out, conf, rs, before, shift


def test_a_long_lost_torso_joint_is_carried_with_the_followed_torso_at_low_confidence():
    tp, out, conf, rs, before, shift = _lost_shoulder_pass(RegionSettings(), lost_for=30)
    assert tp.torso_followed and not tp.alive[rs]
    # output where the torso's motion takes it (past predict_frames), at torso_carry_conf
    assert np.allclose(out[rs], before + shift, atol=0.5)
    assert conf[rs] == RegionSettings().torso_carry_conf
    # without the rule it is missing; and with too few members seen the torso does not carry it
    _, out_off, conf_off, *_ = _lost_shoulder_pass(RegionSettings(torso_carry_min_seen=0), lost_for=30)
    assert np.isnan(out_off[rs]).all() and conf_off[rs] == 0
    _, out_few, *_ = _lost_shoulder_pass(RegionSettings(torso_carry_min_seen=8), lost_for=30)
    assert np.isnan(out_few[rs]).all()
