"""The silhouette search for lost limb ends (humanimation/track/silhouette.py) and its use by a pass."""

import cv2
import numpy as np

from humanimation.skeleton import JOINT_INDEX, PARENTS
from humanimation.track.passes import STATUS, PassSettings, TrackingPass
from humanimation.track.silhouette import SilhouetteSettings, blurred, find_limb_end, foreground_mask

S = SilhouetteSettings()


def _bar_mask(parent, angle_deg, length, shape=(200, 200), width=5):
    fg = np.zeros(shape, np.uint8)
    a = np.radians(angle_deg)
    end = np.asarray(parent, float) + length * np.array([np.cos(a), np.sin(a)])
    cv2.line(fg, tuple(int(round(v)) for v in parent), tuple(int(round(v)) for v in end), 1, width)
    return fg > 0, end


def test_foreground_is_what_differs_from_the_background_by_min_diff():
    bg = np.full((60, 60), 100, np.uint8)
    img = bg.copy()
    img[20:40, 20:40] = 100 + S.min_diff + 10         # the person
    img[5, 5] = 255                                    # a one-pixel speck: opened away
    img[50:55, 40:55] = 100 + S.min_diff // 2          # too little difference
    fg = foreground_mask(img, blurred(bg), S)
    assert fg[30, 30] and fg[21, 21]
    assert fg[19, 30]                                  # grown by 2 px
    assert not fg[5, 5] and not fg[52, 47] and not fg[10, 50]


def test_the_end_is_found_on_the_bar_nearest_the_last_direction_at_the_last_length():
    parent = np.array([100.0, 100.0])
    fg, end = _bar_mask(parent, 30.0, 40.0)
    fg2, _ = _bar_mask(parent, -36.0, 40.0)
    found = find_limb_end(fg | fg2, parent, np.array([40.0, 0.0]), S)
    # swung 30 degrees (not 36) from its last direction, at the last image length
    assert found is not None and np.linalg.norm(found - end) < 1.5
    # the last vector's length is the bone's: a shorter one ends short of the bar's end
    short = find_limb_end(fg, parent, np.array([20.0, 0.0]), S)
    assert short is not None and abs(np.linalg.norm(short - parent) - 20.0) < 1e-6


def test_no_end_beyond_the_turn_limit_off_the_mask_or_over_the_torso():
    parent = np.array([100.0, 100.0])
    fg, end = _bar_mask(parent, 60.0, 40.0)
    assert find_limb_end(fg, parent, np.array([40.0, 0.0]), S) is None          # 60 > max_turn_deg
    fg, end = _bar_mask(parent, 0.0, 30.0)
    assert find_limb_end(fg, parent, np.array([40.0, 0.0]), S) is None          # the bar is shorter than the bone
    torso = np.array([[90.0, 80.0], [160.0, 80.0], [160.0, 120.0], [90.0, 120.0]])
    assert find_limb_end(fg, parent, np.array([25.0, 0.0]), S) is not None
    assert find_limb_end(fg, parent, np.array([25.0, 0.0]), S, torso) is None   # over the torso: says nothing
    assert find_limb_end(fg, np.array([np.nan, 1.0]), np.array([25.0, 0.0]), S) is None
    blur = fg.copy()
    blur[:120] = True                                   # 60 % of the image: not a silhouette
    assert find_limb_end(blur, parent, np.array([25.0, 0.0]), S) is None
    assert find_limb_end(blur, parent, np.array([25.0, 0.0]), SilhouetteSettings(max_fg_frac=0.7)) is not None


def test_holes_up_to_max_gap_samples_are_bridged():
    parent = np.array([100.0, 100.0])
    fg, _ = _bar_mask(parent, 0.0, 48.0)
    step = 48.0 / S.samples                             # 3 px between samples
    holed = fg.copy()
    holed[:, 118:123] = False                           # 5 px: at most 2 samples
    assert find_limb_end(holed, parent, np.array([48.0, 0.0]), S) is not None
    holed[:, 112:126] = False                           # 14 px: 4 or 5 samples
    assert 14 / step > S.max_gap + 1
    assert find_limb_end(holed, parent, np.array([48.0, 0.0]), S) is None


def _scene(wrist_angle_deg):
    """A textured still background and a bright uniform body (torso, right arm) over it: grey
    (240, 320) image, the background, and the 16 joints (pixels) with the right forearm
    at ``wrist_angle_deg`` from the image's +u axis."""
    rng = np.random.default_rng(3)
    bg = cv2.GaussianBlur((rng.random((240, 320)) * 120).astype(np.uint8), (5, 5), 0)
    uv = np.array([[160, 40], [160, 70], [160, 90], [160, 140], [135, 72], [105, 95], [90, 125],
                   [185, 72], [215, 95], [230, 125], [147, 150], [143, 190], [140, 228],
                   [173, 150], [177, 190], [180, 228]], float)
    elbow = uv[JOINT_INDEX["right_elbow"]]
    a = np.radians(wrist_angle_deg)
    uv[JOINT_INDEX["right_wrist"]] = elbow + 33.5 * np.array([np.cos(a), np.sin(a)])
    img = bg.copy()
    cv2.fillConvexPoly(img, uv[[4, 7, 13, 10]].astype(np.int32), 230)
    for j in range(16):
        if PARENTS[j] >= 0:
            cv2.line(img, tuple(uv[PARENTS[j]].astype(int)), tuple(uv[j].astype(int)), 230, 7)
    return img, bg, uv


def test_a_pass_finds_a_lost_wrist_on_the_silhouette_and_not_without_it():
    wrist = JOINT_INDEX["right_wrist"]
    img0, bg, uv0 = _scene(116.6)                     # the keyframe pose: forearm down and out
    img1, _, uv1 = _scene(80.0)                       # the forearm swung 37 degrees, fast
    for enabled in (True, False):
        settings = PassSettings(silhouette=SilhouetteSettings(enabled=enabled))
        tp = TrackingPass(settings, bg)
        tp.start(img0, uv0)
        _, conf, status = tp.step(img1)
        if enabled:
            assert status[wrist] == STATUS["recovered"] and conf[wrist] == S.confidence
            # within the elbow's own slip (its window on the uniform arm moved 5 px)
            elbow_slip = np.linalg.norm(tp.uv[JOINT_INDEX["right_elbow"]] - uv1[JOINT_INDEX["right_elbow"]])
            assert np.linalg.norm(tp.uv[wrist] - uv1[wrist]) < max(elbow_slip, 1.0) + 1.0
        else:
            assert status[wrist] != STATUS["recovered"] or np.linalg.norm(tp.uv[wrist] - uv1[wrist]) > 10.0
