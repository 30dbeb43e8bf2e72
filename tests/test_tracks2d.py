"""Glitches in 2D tracks (humanimation.refine.tracks2d), pinned with numbers."""

import numpy as np
import pytest

from humanimation.refine import tracks2d
from humanimation.refine.tracks2d import key_triangle_size_px, find_glitches, find_swaps
from humanimation.skeleton import JOINT_INDEX, KEY_JOINTS, MIRROR_PAIRS, MIRROR_PARTS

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
    assert key_triangle_size_px(uv) == pytest.approx(np.median(longest))
    assert 70 < key_triangle_size_px(uv) < 130


def test_smooth_motion_has_no_glitches():
    g = find_glitches(_tracks(), FPS)
    assert g.skipped is None and not g.mask.any()
    # the window: 2 K + 1 frames with K = GLITCH_S x fps (4 at 120 fps, 1 at 30 fps)
    assert g.window_frames == 9
    assert find_glitches(_tracks(), 30.0).window_frames == 3
    # the threshold: half the body's size (noise 1 px: 8 px is lower)
    assert g.threshold_px == pytest.approx(tracks2d.GLITCH_BODY_FRACTION * key_triangle_size_px(_tracks()))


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
    assert g.threshold_px > tracks2d.GLITCH_BODY_FRACTION * key_triangle_size_px(uv)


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


def _swap(uv, frames, parts=("knee", "ankle")):
    out = uv.copy()
    for part in parts:
        r, l = JOINT_INDEX["right_" + part], JOINT_INDEX["left_" + part]
        out[frames, r], out[frames, l] = uv[frames, l], uv[frames, r]
    return out


def _legs_apart(uv):
    """The legs' points well apart (so that their swap is a jump of both)."""
    uv = uv.copy()
    for part in ("knee", "ankle"):
        uv[:, JOINT_INDEX["right_" + part], 0] -= 80
        uv[:, JOINT_INDEX["left_" + part], 0] += 80
    return uv


def test_a_long_swap_is_found_and_exchanged_back():
    clean = _legs_apart(_tracks())
    uv = _swap(clean, slice(60, 150))                       # 90 frames: far beyond any glitch window
    thr = tracks2d.jump_threshold_px(uv)
    s = find_swaps(uv, thr)
    pairs = list(MIRROR_PARTS)
    expected = np.zeros((len(uv), 6), bool)
    expected[60:150, pairs.index("knee")] = expected[60:150, pairs.index("ankle")] = True
    assert np.array_equal(s.swapped, expected)
    assert s.summary()["frames_per_pair"] == {"knee": 90, "ankle": 90}
    assert np.array_equal(s.apply(uv), clean)
    assert s.joint_mask().sum() == 4 * 90
    # per-point arrays (a confidence, (N, 16)) are exchanged the same way
    conf = np.tile(np.arange(16.0), (len(uv), 1))
    back = s.apply(conf)
    rk, lk = JOINT_INDEX["right_knee"], JOINT_INDEX["left_knee"]
    assert back[100, rk] == lk and back[100, lk] == rk and back[10, rk] == rk and back[100, 0] == 0
    assert not find_glitches(uv, FPS).mask[60:150].any()   # the glitch search does not see it


def test_a_swap_over_most_of_the_clip_is_the_labelling():
    """A pair labelled otherwise than the limb above it pays per frame: of the two stretches
    either side of one swap, the shorter is the exchanged one."""
    clean = _legs_apart(_tracks())
    uv = _swap(clean, slice(0, 160))                        # 160 of 240 frames
    s = find_swaps(uv, tracks2d.jump_threshold_px(uv))
    knee = MIRROR_PARTS.index("knee")
    assert np.flatnonzero(s.swapped[:, knee]).tolist() == list(range(160, 240))


def test_points_that_cross_smoothly_are_not_swapped():
    uv = _tracks()
    t = np.arange(len(uv))
    # the two ankles pass each other at frame 120, 2 px a frame each way (and the knees too)
    for part, v in (("ankle", 2.0), ("knee", 1.5)):
        uv[:, JOINT_INDEX["right_" + part], 0] = 500 + v * (t - 120)
        uv[:, JOINT_INDEX["left_" + part], 0] = 500 - v * (t - 120)
    assert not find_swaps(uv, tracks2d.jump_threshold_px(uv)).swapped.any()


def test_clean_synthetic_tracks_have_no_swaps_and_swapped_ones_are_repaired():
    from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize

    X, fps = load_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh", frames=slice(0, 300))
    for yaw, noise, glitches in ((0, 2, 0), (60, 2, 0), (90, 2, 0), (60, 5, 0), (90, 5, 0), (60, 2, 0.01)):
        # 90: side on, the legs cross in the image; 5 px: the hips (not searched) were found
        # swapped at 5 px when they were, and took the legs with them
        case = synthesize(X, fps, yaw_deg=yaw, noise_px=noise, glitch_frac=glitches, rng=1)
        uv = case.tracks.uv.copy()
        uv[find_glitches(uv, fps).mask] = np.nan
        assert not find_swaps(uv, tracks2d.jump_threshold_px(uv)).swapped.any(), (yaw, noise, glitches)
    case = synthesize(X, fps, yaw_deg=60, noise_px=2.0, swap_frac=0.005, rng=1)
    per_joint = case.swapped.mean(axis=0)
    assert case.swapped.sum() > 100 and per_joint.max() < 0.5   # the premise: some swaps, a minority
    s = find_swaps(case.tracks.uv, tracks2d.jump_threshold_px(case.tracks.uv))
    assert (s.joint_mask() == case.swapped).mean() > 0.98


def test_points_that_meet_where_their_swap_ends_follow_the_limb_above(monkeypatch):
    """The wrists are swapped with the elbows for frames 60-149, and at frame 150 the two
    wrists are 4 px apart: their own motion cannot tell that the swap ends there (either
    labelling moves smoothly on), the elbows' can."""
    uv = _tracks(noise_px=0.5)
    t = np.arange(len(uv))
    rw, lw = JOINT_INDEX["right_wrist"], JOINT_INDEX["left_wrist"]
    re, le = JOINT_INDEX["right_elbow"], JOINT_INDEX["left_elbow"]
    uv[:, re] = (420, 400)
    uv[:, le] = (580, 400)
    gap = 2 + 0.8 * np.abs(t - 150)                             # the wrists meet at frame 150
    uv[:, rw] = np.stack([500 - gap, 480 + 0 * t], axis=-1)
    uv[:, lw] = np.stack([500 + gap, 480 + 0 * t], axis=-1)
    swapped_uv = _swap(uv, slice(60, 150), parts=("elbow", "wrist"))
    pairs = [r for r, _ in MIRROR_PAIRS]
    thr = tracks2d.jump_threshold_px(swapped_uv)
    s = find_swaps(swapped_uv, thr)
    assert np.flatnonzero(s.swapped[:, pairs.index(re)]).tolist() == list(range(60, 150))
    assert np.flatnonzero(s.swapped[:, pairs.index(rw)]).tolist() == list(range(60, 150))
    monkeypatch.setattr(tracks2d, "SWAP_PARENT_COST", 0.0)     # the wrists alone: the end is lost
    alone = find_swaps(swapped_uv, thr)
    assert np.flatnonzero(alone.swapped[:, pairs.index(rw)]).tolist() != list(range(60, 150))


def test_no_swap_search_without_a_threshold():
    uv = np.full((20, 16, 2), 300.0)                       # every point on one pixel: no body size
    assert tracks2d.jump_threshold_px(uv) == 0.0
    for thr in (0.0, float("nan")):
        assert not find_swaps(uv, thr).swapped.any()


def test_points_that_jump_alone_start_no_swap(monkeypatch):
    """The shared lambada (2 180 frames, 120 fps) with 1 % glitches: two glitches the glitch
    search leaves (a knee marked on the other knee's place, 40 px off, just under the 42 px
    threshold), 35 frames apart, are no swap's start and end; any frame allowed to toggle, they
    were taken for a 34-frame swap of the knees."""
    from humanimation.mocap.synthetic import load_mapped_clip, shared_data_dir, synthesize

    clip = load_mapped_clip(sorted((shared_data_dir() / "mocap" / "asfamc").glob("*lambada*.amc"))[0])
    case = synthesize(clip.joints_world, clip.fps, yaw_deg=0, noise_px=2.0, glitch_frac=0.01, rng=0)
    uv = case.tracks.uv.copy()
    g = find_glitches(uv, clip.fps)
    uv[g.mask] = np.nan
    assert not find_swaps(uv, g.threshold_px).swapped.any()
    monkeypatch.setattr(tracks2d, "SWAP_CROSS_RATIO", 1e9)           # any frame may toggle
    assert find_swaps(uv, g.threshold_px).summary()["frames_per_pair"] == {"knee": 34}


def test_the_noise_floor_is_a_fiftieth_of_the_torso():
    """Neck 200 px above the mid-hip: a floor of 0.02 x 200 = 4 px, whatever the jitter."""
    uv = _tracks(noise_px=0.0)
    uv[:, JOINT_INDEX["neck"]] = (500, 300)
    uv[:, JOINT_INDEX["right_hip"]] = (480, 500)
    uv[:, JOINT_INDEX["left_hip"]] = (520, 500)
    assert tracks2d.NOISE_FLOOR_TORSO == 0.02
    assert tracks2d.noise_floor_px(uv) == pytest.approx(4.0)
    uv[::2, JOINT_INDEX["neck"]] = np.nan                  # the median over the frames that show it
    assert tracks2d.noise_floor_px(uv) == pytest.approx(4.0)
    uv[:, JOINT_INDEX["neck"]] = np.nan
    assert tracks2d.noise_floor_px(uv) == 0.0              # no torso anywhere: no floor


def test_short_gaps_are_the_inner_gaps_up_to_the_length():
    missing = np.zeros((12, 2), bool)
    missing[[0, 3, 6, 7, 9, 10, 11], 0] = True    # an edge gap, gaps of 1 and 2 frames, a trailing edge gap
    missing[2:8, 1] = True                       # one gap of 6 frames
    got = tracks2d.short_gaps(missing, 2)
    assert np.flatnonzero(got[:, 0]).tolist() == [3, 6, 7]
    assert not got[:, 1].any()
    assert np.flatnonzero(tracks2d.short_gaps(missing, 6)[:, 1]).tolist() == [2, 3, 4, 5, 6, 7]


def test_true_runs_are_start_stop_pairs():
    from humanimation.refine.runs import true_runs

    assert true_runs(np.array([1, 1, 0, 1, 0, 0, 1], bool)) == [(0, 2), (3, 4), (6, 7)]
    assert true_runs(np.zeros(3, bool)) == [] and true_runs(np.ones(3, bool)) == [(0, 3)]


def test_a_long_gap_is_filled_with_the_parent_and_a_short_one_linearly():
    from humanimation.refine.tracks2d import interpolate_gaps_with_parents
    from humanimation.skeleton import JOINT_INDEX, NUM_JOINTS
    n = 60
    t = np.arange(n)
    # the whole body sways (not linear in time); the right wrist keeps its offset from the elbow
    sway = np.stack([40 * np.sin(t / 6.0), 10 * np.cos(t / 9.0)], axis=-1)
    rest = np.random.default_rng(0).uniform(100, 500, (NUM_JOINTS, 2))
    uv = rest[None] + sway[:, None]
    truth = uv.copy()
    wrist, knee = JOINT_INDEX["right_wrist"], JOINT_INDEX["left_knee"]
    uv[10:40, wrist] = np.nan          # 30 frames: long
    uv[20:22, knee] = np.nan           # 2 frames: short
    uv[50:, wrist] = np.nan            # to the end: the offset is held
    filled, mask = interpolate_gaps_with_parents(uv, min_gap=5)
    assert mask[10:40, wrist].all() and mask[20:22, knee].all() and mask.sum() == 30 + 2 + 10
    assert np.allclose(filled[10:40, wrist], truth[10:40, wrist])
    assert np.allclose(filled[50:, wrist], truth[50:, wrist])
    linear = uv[19, knee] + (uv[22, knee] - uv[19, knee]) * np.array([[1 / 3], [2 / 3]])
    assert np.allclose(filled[20:22, knee], linear)          # short: linear in the image
    assert not np.allclose(linear, truth[20:22, knee])       # (which is not the truth here)
    plain, _ = tracks2d.interpolate_gaps(uv)
    assert np.abs(plain[10:40, wrist] - truth[10:40, wrist]).max() > 20   # linear alone misses the sway
