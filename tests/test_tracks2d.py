"""Glitches in 2D tracks (humanimation.refine.tracks2d), pinned with numbers."""

import numpy as np
import pytest

from humanimation.refine import tracks2d
from humanimation.refine.tracks2d import body_size_px, find_glitches
from humanimation.skeleton import JOINT_INDEX, KEY_JOINTS

FPS = 120.0


def _tracks(n=240, seed=0, noise_px=1.0):
    """A body ~80 px wide (shoulders 80 px apart) whose joints move on smooth curves, (n, 16, 2) px."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None] / FPS
    base = rng.uniform(300, 700, (16, 2))
    base[JOINT_INDEX["right_shoulder"]] = (460, 300)
    base[JOINT_INDEX["left_shoulder"]] = (540, 300)
    base[JOINT_INDEX["chest"]] = (500, 330)
    # each joint swings up to 60 px at 0.5-2 Hz (a wrist at ~1.5 m/s at 4.5 m, f = 1000 px)
    amp = rng.uniform(10, 60, (16, 2))
    freq = rng.uniform(0.5, 2.0, (16, 2))
    uv = base + amp * np.sin(2 * np.pi * freq * t[..., None] + rng.uniform(0, 6, (16, 2)))
    return uv + rng.normal(0, noise_px, uv.shape)


def test_body_size_is_the_key_triangles_longest_side():
    uv = _tracks(noise_px=0.0)
    key = uv[:, list(KEY_JOINTS)]
    longest = np.max([np.linalg.norm(key[:, a] - key[:, b], axis=-1) for a, b in ((0, 1), (0, 2), (1, 2))], axis=0)
    assert body_size_px(uv) == pytest.approx(np.median(longest))
    assert 70 < body_size_px(uv) < 130


def test_smooth_motion_has_no_glitches():
    g = find_glitches(_tracks(), FPS)
    assert g.skipped is None and not g.mask.any()
    # the window: 2 K + 1 frames with K = GLITCH_S x fps (4 at 120 fps, 1 at 30 fps)
    assert g.window_frames == 9
    assert find_glitches(_tracks(), 30.0).window_frames == 3
    # the threshold: half the body's size (noise 1 px: 8 px is lower)
    assert g.threshold_px == pytest.approx(tracks2d.GLITCH_BODY_FRACTION * body_size_px(_tracks()))


def test_short_jumps_are_glitches_and_a_step_is_not():
    uv = _tracks()
    clean = uv.copy()
    rw, lw, ra = JOINT_INDEX["right_wrist"], JOINT_INDEX["left_wrist"], JOINT_INDEX["right_ankle"]
    uv[50, rw] += (90, 0)                                  # one frame, 90 px
    uv[100:104, lw] = clean[100:104, rw]                   # a left/right swap for 4 frames (K at 120 fps)
    uv[0, ra] += (0, -120)                                 # the first frame itself
    uv[150:, JOINT_INDEX["head"]] += (200, 0)              # a step: the point really moved, and stays
    g = find_glitches(uv, FPS)
    expected = np.zeros((len(uv), 16), bool)
    expected[50, rw] = True
    expected[100:104, lw] = np.linalg.norm(clean[100:104, rw] - clean[100:104, lw], axis=-1) > g.threshold_px
    expected[0, ra] = True
    assert expected[100:104, lw].all()                     # the premise: the wrists are far enough apart
    assert np.array_equal(g.mask, expected)
    assert g.summary()["points"] == 6
    assert g.summary()["per_joint"] == {"right_wrist": 1, "left_wrist": 4, "right_ankle": 1}


def test_a_right_point_before_a_wrong_stretch_is_not_a_glitch():
    """A tracker's point jumps off for a frame, comes back for two, then slides off for good
    (the Pose2Sim cam01 right wrist, frames 10-16, keyframes every 10): at 60 fps (K = 2) the
    running median at the second right frame is the wrong stretch's, but the track does not
    come back around it."""
    uv = _tracks()
    rw = JOINT_INDEX["right_wrist"]
    uv[11, rw] += (100, 0)
    uv[14:30, rw] += (100, 0)
    g = find_glitches(uv, 60.0)
    assert g.window_frames == 5
    assert np.flatnonzero(g.mask[:, rw]).tolist() == [11]


def test_a_jump_longer_than_the_window_is_not_a_glitch():
    uv = _tracks()
    uv[60:66, JOINT_INDEX["left_elbow"]] += (100, 0)       # 6 frames > K = 4 at 120 fps
    assert not find_glitches(uv, FPS).mask[:, JOINT_INDEX["left_elbow"]].any()


def test_missing_points_are_neither_glitches_nor_in_the_way():
    uv = _tracks()
    uv[80:90, JOINT_INDEX["right_knee"]] = np.nan
    uv[91, JOINT_INDEX["right_knee"]] += (0, 100)          # just after the gap
    g = find_glitches(uv, FPS)
    assert not g.mask[80:90].any()
    assert np.flatnonzero(g.mask[:, JOINT_INDEX["right_knee"]]).tolist() == [91]


def test_the_threshold_follows_the_noise_when_the_noise_is_large():
    uv = _tracks(noise_px=8.0)
    g = find_glitches(uv, FPS)
    assert g.threshold_px == pytest.approx(tracks2d.GLITCH_NOISE_FACTOR * tracks2d.estimate_noise_px(uv))
    assert g.threshold_px > tracks2d.GLITCH_BODY_FRACTION * body_size_px(uv)


def test_when_nothing_is_searched_it_says_why(monkeypatch):
    g = find_glitches(_tracks(n=5), FPS)                   # fewer frames than the 9-frame window
    assert not g.mask.any() and "fewer than the 9-frame window" in g.skipped
    uv = _tracks()
    uv[:, JOINT_INDEX["chest"]] = np.nan
    g = find_glitches(uv, FPS)
    assert not g.mask.any() and g.skipped == "no frame shows the whole key triangle"
    # a search that would take every point of a key-triangle joint removes nothing
    # (a negative threshold makes every point a glitch)
    monkeypatch.setattr(tracks2d, "GLITCH_BODY_FRACTION", -1.0)
    monkeypatch.setattr(tracks2d, "GLITCH_NOISE_FACTOR", -1.0)
    g = find_glitches(_tracks(), FPS)
    assert not g.mask.any() and g.skipped.startswith("every point of right_shoulder")
