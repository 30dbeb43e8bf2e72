"""The tracker on synthetic video with exact ground truth; annotations; the track and run commands."""

from __future__ import annotations

import json
from dataclasses import replace

import av
import cv2
import numpy as np
import pytest

from humanimation.cli import main
from humanimation.errors import InputError
from humanimation.io.annotations import (Annotations, annotations_from_dict, annotations_from_points,
                                         load_annotations, save_annotations)
from humanimation.io.tracks import load_tracks
from humanimation.skeleton import JOINT_INDEX, JOINT_NAMES
from humanimation.track import STATUS, PassSettings, TrackOptions, longest_runs, track, track_plain_lk
from humanimation.track.passes import LOST_CODES
from humanimation.track.constraints import SkeletonLimits, bone_lengths, check_step
from humanimation.track.reference import joints_from_body25b, joints_from_named
from humanimation.track.regions import RegionSettings
from humanimation.track.tracker import from_work, to_work

W = H = 200
PATCH = 27
N = 40


def _texture(rng, size, sigma=1.2):
    t = cv2.GaussianBlur(rng.uniform(0, 255, (size, size)).astype(np.float32), (0, 0), sigma)
    return np.clip((t - t.mean()) / t.std() * 50 + 128, 0, 255).astype(np.float32)


def make_scene(n=N, *, rng=0, occlude=None, retexture=None, scale=1):
    """Frames of 16 textured patches moving over a static textured background.

    occlude : (joint, first, stop): an unrelated texture covers the joint's patch on frames first..stop-1
    retexture : (joint, first): the joint's patch changes texture from frame ``first`` on
    scale : integer upscaling of the whole scene (frames and coordinates)

    Returns (frames: list of (H, W) uint8, uv: array (n, 16, 2) pixels of the patch centres).
    """
    rng = np.random.default_rng(rng)
    bg = _texture(rng, W, sigma=2.0) * 0.5 + 64
    grid = np.array([(34 + 44 * (j % 4), 34 + 44 * (j // 4)) for j in range(16)], float)
    phase = rng.uniform(0, 2 * np.pi, 16)
    tex = [_texture(rng, PATCH) for _ in range(16)]
    new_tex, occ_tex = _texture(rng, PATCH), _texture(rng, 36)
    t = np.arange(n)[:, None]
    glob = np.stack([12 * np.sin(2 * np.pi * t / 40), 8 * np.sin(2 * np.pi * t / 25)], -1)
    wob = 3 * np.stack([np.cos(2 * np.pi * t / 20 + phase), np.sin(2 * np.pi * t / 20 + phase)], -1)
    uv = grid[None] + glob + wob
    c = PATCH // 2
    frames = []
    for k in range(n):
        f = bg.copy()
        for j in range(16):
            tx = new_tex if retexture and j == retexture[0] and k >= retexture[1] else tex[j]
            M = np.float32([[1, 0, uv[k, j, 0] - c], [0, 1, uv[k, j, 1] - c]])
            mask = cv2.warpAffine(np.ones_like(tx), M, (W, H))
            f = f * (1 - mask) + cv2.warpAffine(tx, M, (W, H)) * mask
        if occlude and occlude[1] <= k < occlude[2]:
            x0, y0 = (uv[k, occlude[0]] - 18).astype(int)
            f[y0:y0 + 36, x0:x0 + 36] = occ_tex
        img = np.clip(f, 0, 255).astype(np.uint8)
        if scale != 1:
            img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
        frames.append(img)
    return frames, (uv + 0.5) * scale - 0.5


#: The patch scene's 16 points move independently: not a body, so its tests track each
#: joint alone (no torso or limb followed as a region; tests/test_regions.py tests those).
ALONE = RegionSettings(enabled=False)


def run_track(frames, ann, **kw):
    kw.setdefault("options", TrackOptions(passes=PassSettings(regions=ALONE)))
    h, w = frames[0].shape[:2]
    return track(frames, ann, n_frames=len(frames), image_size=(w, h), fps=30, progress=False, **kw)


def errors(result, uv):
    return np.linalg.norm(result.tracks.uv - uv, axis=-1)


# ---- tracking ---------------------------------------------------------------------------------

def test_follows_moving_patches_within_a_pixel():
    frames, uv = make_scene()
    r = run_track(frames, annotations_from_points(uv[0], (W, H)))
    e = errors(r, uv)
    assert np.all(np.isfinite(e))
    assert e.max() < 1.0
    assert np.median(e) < 0.1
    assert r.tracks.confidence.min() > 0.8
    assert (r.status[0] == STATUS["keyframe"]).all()
    assert (r.status[1:] == STATUS["tracked"]).all()
    assert r.tracks.fps == 30 and r.tracks.image_size == (W, H)


def test_half_resolution_flow_reports_full_resolution_pixels():
    frames, uv = make_scene(24, scale=2)
    r = run_track(frames, annotations_from_points(uv[0], (2 * W, 2 * H)), options=TrackOptions(flow_scale=0.5, passes=PassSettings(regions=ALONE)))
    assert r.flow_scale == 0.5
    assert np.nanmax(errors(r, uv)) < 1.5


def test_work_scale_round_trip_and_pixel_centres():
    uv = np.array([[0.0, 0.0], [10.0, 3.5]])
    assert np.allclose(from_work(to_work(uv, 0.5), 0.5), uv)
    # Full-res pixels 0 and 1 are averaged into working pixel 0: its centre is at full-res 0.5.
    assert np.allclose(to_work([[0.5, 0.5]], 0.5), [[0.0, 0.0]])


def test_occluded_patch_is_predicted_briefly_then_missing_then_recovered():
    j = 5
    frames, uv = make_scene(occlude=(j, 10, 20))
    opts = TrackOptions(passes=PassSettings(predict_frames=4, regions=ALONE))
    r = run_track(frames, annotations_from_points(uv[0], (W, H)), options=opts)
    e = errors(r, uv)
    assert r.status[10, j] == STATUS["lost_appearance"]
    assert all(r.status[t, j] in LOST_CODES for t in range(10, 20))
    # Frames 10-13: a prediction, carried with the parent, with low and falling confidence.
    c = r.tracks.confidence[10:14, j]
    assert np.all(np.isfinite(e[10:14, j])) and e[10:14, j].max() < 8.0
    assert np.all(c > 0) and np.all(c <= PassSettings().predict_conf) and np.all(np.diff(c) < 0)
    # Longer than predict_frames: missing, confidence 0.
    assert np.all(np.isnan(r.tracks.uv[14:20, j])) and np.all(r.tracks.confidence[14:20, j] == 0)
    assert np.all(np.isfinite(e[21:, j])) and e[21:, j].max() < 1.0       # found again after
    assert r.status[20:22, j].tolist().count(STATUS["recovered"]) == 1
    others = np.delete(e, j, axis=1)
    assert np.all(np.isfinite(others)) and others.max() < 1.0
    assert r.longest_loss()[j] == 6


def test_prediction_off_marks_an_occluded_patch_missing():
    j = 5
    frames, uv = make_scene(occlude=(j, 10, 20))
    r = run_track(frames, annotations_from_points(uv[0], (W, H)),
                  options=TrackOptions(passes=PassSettings(predict_frames=0, regions=ALONE)))
    assert np.all(np.isnan(r.tracks.uv[10:20, j])) and np.all(r.tracks.confidence[10:20, j] == 0)
    assert r.longest_loss()[j] == 10


def test_predicted_joint_stays_within_reach_of_its_parent():
    from humanimation.track.passes import TrackingPass
    frames, uv = make_scene(3)
    p = TrackingPass(PassSettings())
    p.start(frames[0], uv[0])
    j, par = JOINT_INDEX["right_wrist"], JOINT_INDEX["right_elbow"]
    p.uv[j] = p.uv[par] + 10 * (uv[0, j] - uv[0, par])       # flung far out along its bone
    p._keep_in_reach(j)
    reach = np.linalg.norm(p.uv[j] - p.uv[par])
    assert np.isclose(reach, PassSettings().reach * np.linalg.norm(uv[0, j] - uv[0, par]))


def test_keyframe_correction_retracks_backward():
    j = 6
    frames, uv = make_scene(retexture=(j, 12))
    ann0 = annotations_from_points(uv[0], (W, H))
    plain = run_track(frames, ann0)
    lost = np.isin(plain.status[12:30, j], list(LOST_CODES))
    assert lost.sum() >= 10          # the changed patch cannot be verified any more
    assert np.all(plain.tracks.confidence[12:30, j][lost] <= PassSettings().predict_conf)

    kf = dict(ann0.keyframes)
    kf[30] = {JOINT_NAMES[j]: (float(uv[30, j, 0]), float(uv[30, j, 1]))}
    r = run_track(frames, Annotations((W, H), kf))
    e = errors(r, uv)
    assert np.all(np.isfinite(e[13:30, j])) and e[13:30, j].max() < 1.0   # filled by the backward pass
    assert r.status[30, j] == STATUS["keyframe"]
    assert np.all(np.isfinite(e[31:, j])) and e[31:, j].max() < 1.0       # new template after the keyframe
    assert np.nanmax(np.delete(e, j, axis=1)) < 1.0


def test_forward_and_backward_agreeing_are_blended():
    frames, uv = make_scene(30)
    kf = {0: annotations_from_points(uv[0], (W, H)).keyframes[0],
          20: {n: (float(uv[20, k, 0]), float(uv[20, k, 1])) for k, n in enumerate(JOINT_NAMES)}}
    r = run_track(frames, Annotations((W, H), kf))
    assert (r.status[2:19] == STATUS["blended"]).mean() > 0.9
    assert (r.status[20] == STATUS["keyframe"]).all()
    assert np.nanmax(errors(r, uv)) < 1.0


def test_null_on_a_keyframe_marks_the_joint_hidden():
    frames, uv = make_scene(30)
    lw = JOINT_INDEX["left_wrist"]
    kf = dict(annotations_from_points(uv[0], (W, H)).keyframes)
    kf[10] = {"left_wrist": None}
    r = run_track(frames, Annotations((W, H), kf))
    assert np.all(np.isnan(r.tracks.uv[10:, lw])) and np.all(r.tracks.confidence[10:, lw] == 0)
    assert r.status[10, lw] == STATUS["hidden_by_user"] and r.status[25, lw] == STATUS["hidden_by_user"]
    assert np.all(np.isfinite(r.tracks.uv[:10, lw]))
    # Placed again on frame 20: tracked from there on, and back from there while it verifies.
    kf[20] = {"left_wrist": (float(uv[20, lw, 0]), float(uv[20, lw, 1]))}
    r = run_track(frames, Annotations((W, H), kf))
    assert np.isnan(r.tracks.uv[10, lw]).all()
    assert np.nanmax(errors(r, uv)[11:, lw]) < 1.0 and np.all(np.isfinite(r.tracks.uv[11:, lw]))


def test_teleport_and_stretched_bone_are_rejected():
    uv = np.array([(50.0 + 10 * (j % 4), 50.0 + 10 * (j // 4)) for j in range(16)])
    alive = np.ones(16, bool)
    score = np.full(16, 0.9)
    keylen = bone_lengths(uv)
    new = uv + 1.0
    new[JOINT_INDEX["right_wrist"]] += 80          # teleport
    jump, bone = check_step(uv, new, alive, score, keylen, 100.0, SkeletonLimits())
    assert np.flatnonzero(jump).tolist() == [JOINT_INDEX["right_wrist"]] and not bone.any()
    new = uv + 1.0
    new[JOINT_INDEX["left_knee"]] += [0, 20]       # its two bones stretch; the knee looks worse
    score[JOINT_INDEX["left_knee"]] = 0.6
    jump, bone = check_step(uv, new, alive, score, keylen, 300.0, SkeletonLimits())
    assert not jump.any() and np.flatnonzero(bone).tolist() == [JOINT_INDEX["left_knee"]]


def test_plain_lk_baseline_runs():
    frames, uv = make_scene(10)
    tracks, seconds = track_plain_lk(frames, annotations_from_points(uv[0], (W, H)), n_frames=10,
                                     image_size=(W, H), fps=30)
    assert tracks.uv.shape == (10, 16, 2) and seconds > 0
    assert np.nanmedian(np.linalg.norm(tracks.uv - uv, axis=-1)) < 2


def test_longest_runs():
    m = np.array([[1, 0], [1, 1], [0, 1], [1, 1]], bool)
    assert longest_runs(m).tolist() == [2, 3]


def test_body25b_mapping_trunk_points():
    k = np.zeros((25, 3))
    k[:, 2] = 1
    k[6, :2], k[5, :2] = (0, 0), (40, 0)       # right, left shoulder
    k[12, :2], k[11, :2] = (5, 100), (35, 100)  # hips
    k[18, :2], k[17, :2] = (20, -60), (20, -20)  # head top, upper neck
    j = joints_from_body25b(k)
    assert np.allclose(j[JOINT_INDEX["neck"]], (20, 0))
    assert np.allclose(j[JOINT_INDEX["chest"]], (20, 38.22), atol=0.01)   # 0.382 of the way to the hips
    assert np.allclose(j[JOINT_INDEX["abdomen"]], (20, 100 - 100 * 0.06 / 0.288))
    assert np.allclose(j[JOINT_INDEX["head"]], (20, -40))
    k[9, 2] = 0                                                          # undetected
    assert np.isnan(joints_from_body25b(k)[JOINT_INDEX["left_wrist"]]).all()


def test_reference_trunk_rule_commutes_with_projection():
    # The trunk points are fractions along the shoulder-hip line, so deriving them from
    # projected markers gives the projection of the ones derived in 3D -- also for a
    # person turned side-on, whose image shoulder width shrinks (the old "half a
    # shoulder width below" rule put the 2D chest 34 px off here).
    from humanimation.camera import Camera
    cam = Camera(np.array([[1000.0, 0, 640], [0, 1000, 360], [0, 0, 1]]), (1280, 720))
    c, s = np.cos(np.radians(75)), np.sin(np.radians(75))       # turned 75 deg about the vertical
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    local = {"right_shoulder": (-0.19, -0.5, 0), "left_shoulder": (0.19, -0.5, 0), "right_hip": (-0.1, 0, 0),
             "left_hip": (0.1, 0, 0), "head_top": (0, -0.8, 0), "upper_neck": (0, -0.62, 0.02)}
    names = ["right_elbow", "right_wrist", "left_elbow", "left_wrist", "right_knee", "right_ankle",
             "left_knee", "left_ankle"]
    local.update({n: (0.0, 0.3, 0.0) for n in names})
    pts3 = {n: R @ np.array(v) + (0, 0, 4.0) for n, v in local.items()}
    pts2 = {n: cam.project(p[None])[0] for n, p in pts3.items()}
    j3 = joints_from_named(pts3)
    j2 = joints_from_named(pts2)
    for name in ("neck", "chest", "abdomen"):
        proj = cam.project(j3[JOINT_INDEX[name]][None])[0]
        assert np.linalg.norm(proj - j2[JOINT_INDEX[name]]) < 1.0, name


# ---- annotations ------------------------------------------------------------------------------

def _full(size=(W, H)):
    return {n: [10.0 + j, 20.0 + j] for j, n in enumerate(JOINT_NAMES)}


def _obj(keyframes, size=(W, H)):
    return {"format": "humanimation/annotations@1", "image_size": list(size), "keyframes": keyframes}


def test_annotations_round_trip(tmp_path):
    obj = _obj({"0": _full(), "57": {"right_wrist": [3.0, 4.0]}, "60": {"head": None}})
    ann = annotations_from_dict(obj, "x")
    assert ann.frames == [0, 57, 60]
    save_annotations(tmp_path / "a.json", ann)
    back = load_annotations(tmp_path / "a.json")
    assert back.keyframes == ann.keyframes
    uv, named = back.points(57)
    assert named.sum() == 1 and np.allclose(uv[JOINT_INDEX["right_wrist"]], (3, 4))
    assert np.isnan(uv[JOINT_INDEX["head"]]).all()


@pytest.mark.parametrize("mutate,message", [
    (lambda o: o["keyframes"].pop("0"), "must include frame 0"),
    (lambda o: o["keyframes"]["0"].pop("left_knee"), "keyframe 0 must name all 16 joints; missing left_knee"),
    (lambda o: o["keyframes"]["0"].__setitem__("head", None), "keyframe 0, joint head: frame 0 must place"),
    (lambda o: o["keyframes"].__setitem__("5", {"elbow": [1, 2]}), "keyframe 5 has unknown joint"),
    (lambda o: o["keyframes"].__setitem__("5", {"head": [1, "a"]}), r"keyframe 5, joint head: expected \[u, v\]"),
    (lambda o: o["keyframes"].__setitem__("5", {"head": [500, 2]}), "lies outside the 200x200 image"),
    (lambda o: o["keyframes"].__setitem__("x", {}), "keyframe 'x' is not a frame number"),
    (lambda o: o.__setitem__("format", "other@1"), "expected 'humanimation/annotations@1'"),
    (lambda o: o.pop("image_size"), "has no 'image_size'"),
])
def test_annotation_errors_name_frame_and_joint(mutate, message):
    obj = _obj({"0": _full()})
    mutate(obj)
    with pytest.raises(InputError, match=message):
        annotations_from_dict(obj, "ann.json")


def test_annotation_file_errors(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_annotations(tmp_path / "none.json")
    p = tmp_path / "bad.json"
    p.write_text("{")
    with pytest.raises(InputError, match="not valid JSON"):
        load_annotations(p)


# ---- commands ---------------------------------------------------------------------------------

def write_mp4(path, frames, fps=30):
    with av.open(str(path), "w") as out:
        s = out.add_stream("libx264", rate=fps, options={"crf": "12"})
        s.height, s.width = frames[0].shape[:2]
        s.pix_fmt = "yuv420p"
        for f in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(cv2.cvtColor(f, cv2.COLOR_GRAY2RGB), format="rgb24")):
                out.mux(p)
        for p in s.encode():
            out.mux(p)
    return path


@pytest.fixture(scope="module")
def scene_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("scene")
    frames, uv = make_scene(24)
    video = write_mp4(d / "scene.mp4", frames)
    ann = save_annotations(d / "ann.json", annotations_from_points(uv[0], (W, H)))
    return video, ann, uv


def test_track_command_writes_tracks_with_confidence_and_status(scene_files, tmp_path, capsys):
    video, ann, uv = scene_files
    out = tmp_path / "tracks.json"
    # The scene is 16 independent patches, not a body: each is tracked alone.
    assert main(["track", str(video), "--annotations", str(ann), "-o", str(out), "--quiet", "--joints-alone"]) == 0
    tracks = load_tracks(out)
    assert tracks.n_frames == 24 and tracks.fps == pytest.approx(30)
    assert np.nanmax(np.linalg.norm(tracks.uv - uv, axis=-1)) < 1.5     # through H.264
    assert tracks.confidence is not None and tracks.confidence.min() > 0.5
    raw = json.loads(out.read_text())
    assert raw["status"][0] == ["keyframe"] * 16 and raw["status"][5][0] in ("tracked", "blended")
    assert "longest loss 0 frames" in capsys.readouterr().err
    assert main(["track", str(video), "--annotations", str(ann), "-o", str(out), "--quiet"]) == 1
    assert "already exists" in capsys.readouterr().err


def test_track_command_errors(scene_files, tmp_path, capsys):
    video, _, uv = scene_files
    wrong = save_annotations(tmp_path / "wrong.json", annotations_from_points(uv[0] / 2, (W // 2, H // 2)))
    assert main(["track", str(video), "--annotations", str(wrong), "-o", str(tmp_path / "t.json")]) == 1
    assert "annotations are for 100x100 px frames, but the video is 200x200" in capsys.readouterr().err
    late = dict(annotations_from_points(uv[0], (W, H)).keyframes)
    late[99] = {"head": (1.0, 1.0)}
    p = save_annotations(tmp_path / "late.json", Annotations((W, H), late))
    assert main(["track", str(video), "--annotations", str(p), "-o", str(tmp_path / "t.json")]) == 1
    assert "keyframe 99 is past the video's last frame 23" in capsys.readouterr().err
    assert main(["track", str(tmp_path / "none.mp4"), "--annotations", str(p), "-o", str(tmp_path / "t.json")]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_run_command_writes_tracks_motion_and_sheet(scene_files, tmp_path, capsys):
    pytest.importorskip("humanimation.reconstruct", reason="reconstruct (the lead's) is not in this tree yet")
    render = pytest.importorskip("humanimation.render", reason="render is not in this tree yet")
    if not hasattr(render, "render_contact_sheet"):
        pytest.skip("render.render_contact_sheet is not in this tree yet")
    video, ann, _ = scene_files
    out = tmp_path / "out"
    assert main(["run", str(video), "--annotations", str(ann), "--height-m", "1.7", "-o", str(out), "--quiet"]) == 0
    for name in ("tracks.json", "motion.json", "sheet.png"):
        assert (out / name).stat().st_size > 0, name
    motion = json.loads((out / "motion.json").read_text())
    assert motion["format"] == "humanimation/motion@1" and len(motion["joints_cam"]) == 24
    assert cv2.imread(str(out / "sheet.png")) is not None
    assert "no camera file: focal length" in capsys.readouterr().err     # which focal it used


# ---- synthetic body video with exact ground truth -----------------------------------------------

def _standing_pose():
    """A T-ish pose: (16, 2) pixels and (16,) depths, metres, for a 320x240 image."""
    uv = np.zeros((16, 2))
    pts = {"head": (160, 40), "neck": (160, 70), "chest": (160, 90), "abdomen": (160, 140),
           "right_shoulder": (135, 72), "right_elbow": (105, 95), "right_wrist": (90, 125),
           "left_shoulder": (185, 72), "left_elbow": (215, 95), "left_wrist": (230, 125),
           "right_hip": (147, 150), "right_knee": (143, 190), "right_ankle": (140, 228),
           "left_hip": (173, 150), "left_knee": (177, 190), "left_ankle": (180, 228)}
    for n, p in pts.items():
        uv[JOINT_INDEX[n]] = p
    return uv, np.full(16, 4.0)


def test_synthetic_body_video_truth_and_visibility():
    from humanimation.track.synthetic import render_body_video
    uv, z = _standing_pose()
    uv2, z2 = uv.copy(), z.copy()
    rw = JOINT_INDEX["right_wrist"]
    ab = JOINT_INDEX["abdomen"]
    uv2[rw], z2[rw] = uv[ab], 3.4                # the right hand in front of the belly
    uv2[JOINT_INDEX["right_elbow"]] = (125, 115)
    vid = render_body_video(np.stack([uv, uv2]), np.stack([z, z2]), 500.0, (320, 240), rng=0)
    assert len(vid.frames) == 2 and vid.frames[0].shape == (240, 320, 3) and vid.frames[0].dtype == np.uint8
    assert np.array_equal(vid.uv_px, np.stack([uv, uv2]))
    assert vid.visible[0].all()                               # nothing overlaps in the first pose
    assert vid.visible[1, rw] and not vid.visible[1, ab]       # the near hand is seen, the belly behind it not
    assert vid.visible[1, JOINT_INDEX["chest"]]
    again = render_body_video(np.stack([uv, uv2]), np.stack([z, z2]), 500.0, (320, 240), rng=0)
    assert np.array_equal(again.frames[1], vid.frames[1])     # deterministic for a seed
    body = np.abs(vid.frames[0].astype(int) - render_body_video(uv[None] + 500, z[None], 500.0, (320, 240),
                                                                rng=0).frames[0]).sum(-1) > 0
    assert body[int(uv[JOINT_INDEX["chest"], 1]), int(uv[JOINT_INDEX["chest"], 0])]   # a body is drawn there


def test_tracker_on_synthetic_mocap_walk():
    from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize
    from humanimation.track.synthetic import render_body_video
    path = shared_data_dir() / "mocap" / "cmu_02_01_walk.bvh"
    if not path.exists():
        pytest.skip(f"shared mocap not found at {path}")
    X, fps = load_clip(path)
    X = X[::2][:20]
    case = synthesize(X, fps / 2, yaw_deg=30, distance_m=4.0, focal_px=600.0, image_size=(480, 360))
    vid = render_body_video(case.uv_true, case.joints_cam[..., 2], 600.0, (480, 360), rng=0)
    gray = [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in vid.frames]
    r = run_track(gray, annotations_from_points(vid.uv_px[0], (480, 360)))
    d = np.linalg.norm(r.tracks.uv - vid.uv_px, axis=-1)
    seen = np.isfinite(d) & vid.visible
    assert seen[1:].mean() > 0.8
    assert np.median(d[seen]) < 1.5 and np.percentile(d[seen], 90) < 4


# ---- points that slid onto the static background -------------------------------------------------

def _sliding_body(n=30, planted=("left_knee", "left_ankle")):
    """Grey frames of the standing pose moving 3 px per frame to the right over a static background,
    except the ``planted`` joints, which stay put (a foot on the floor); joints (n, 16, 2) pixels."""
    from humanimation.track.synthetic import render_body_video
    uv0, z = _standing_pose()
    shift = np.stack([3.0 * np.arange(n) - 40, np.zeros(n)], -1)
    uv = uv0[None] + shift[:, None]
    for name in planted:
        uv[:, JOINT_INDEX[name]] = uv[0, JOINT_INDEX[name]]
    vid = render_body_video(uv, np.broadcast_to(z, (n, 16)).copy(), 500.0, (320, 240), rng=1)
    return [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in vid.frames], uv


def _background_pass(frames, uv, background, t_stop):
    from humanimation.track.passes import TrackingPass
    tp = TrackingPass(PassSettings(), background)
    tp.start(frames[0], uv[0])
    for t in range(1, t_stop):
        tp.step(frames[t])
    return tp


def test_median_background_and_its_errors():
    from humanimation.track.background import median_background, sample_indices
    assert sample_indices(100).tolist()[:3] == [0, 4, 8] and sample_indices(100)[-1] == 99
    assert sample_indices(3).tolist() == [0, 1, 2] and sample_indices(0).size == 0
    imgs = [np.full((4, 5), v, np.uint8) for v in (10, 200, 20)]
    bg = median_background(imgs)
    assert bg.dtype == np.uint8 and bg.shape == (4, 5) and (bg == 20).all()
    with pytest.raises(ValueError, match="at least one image"):
        median_background([])
    with pytest.raises(ValueError, match=r"one shape \(H, W\)"):
        median_background([np.zeros((4, 5), np.uint8), np.zeros((4, 6), np.uint8)])


def test_point_slid_onto_the_background_is_flagged_and_body_points_are_not():
    from humanimation.track.background import median_background
    frames, uv = _sliding_body()
    background = median_background(frames[::2])
    tp = _background_pass(frames, uv, background, 20)
    lw, le = JOINT_INDEX["left_wrist"], JOINT_INDEX["left_elbow"]
    # The wrist has slid off the arm onto the background beside it, its recent template following it
    # (as a slide does): Lucas-Kanade and the appearance check are both content.
    off_body = tp.uv[le] + (40.0, 0.0)
    tp.uv[lw] = off_body
    tp.templates.update_recent(lw, frames[19], off_body)
    _, conf, status = tp.step(frames[20])
    assert status[lw] == STATUS["lost_background"] and conf[lw] < 0.2
    body = [j for j in range(16) if j != lw]
    assert not (status[body] == STATUS["lost_background"]).any()       # points on the body are not flagged
    assert tp.bg_score[lw] > 0.98 and tp.key_score[lw] < 0.5
    # Without a background model the same slide passes every check: the new check is what catches it.
    tp = _background_pass(frames, uv, None, 20)
    tp.uv[lw] = off_body
    tp.templates.update_recent(lw, frames[19], off_body)
    _, _, status_off = tp.step(frames[20])
    assert status_off[lw] == STATUS["tracked"]
    assert np.array_equal(status_off[body], status[body])


def test_planted_foot_in_the_background_model_is_not_flagged():
    from humanimation.track.background import median_background
    frames, uv = _sliding_body()
    background = median_background(frames[::2])          # the still shank is part of the model
    tp = _background_pass(frames, uv, background, len(frames))
    la = JOINT_INDEX["left_ankle"]
    assert tp.alive[la] and np.linalg.norm(tp.uv[la] - uv[-1, la]) < 1.0
    assert tp.bg_score[la] > 0.98                          # it looks like the model there ...
    assert tp.key_score[la] > tp.bg_score[la] - 0.1        # ... but no less like its own keyframe template


def test_background_check_leaves_a_tracked_body_alone_on_a_whole_clip():
    frames, uv = _sliding_body()
    r = run_track(frames, annotations_from_points(uv[0], (320, 240)), options=TrackOptions())   # a body: parts on
    r_off = run_track(frames, annotations_from_points(uv[0], (320, 240)),
                      options=TrackOptions(passes=PassSettings(background=replace(PassSettings().background,
                                                                                  enabled=False))))
    # A correctly tracked body is not disturbed by the check.
    assert not (r.status == STATUS["lost_background"]).any()
    assert np.array_equal(r.status, r_off.status)
    assert np.array_equal(r.tracks.uv, r_off.tracks.uv, equal_nan=True)


def test_a_body_sliding_past_a_planted_leg_keeps_its_joints():
    """A thigh sweeping over the other knee: the occluded knee's limb band
    (humanimation.track.regions) sees the occluder; it must not drag the knee's prediction along."""
    frames, uv = _sliding_body()
    r = run_track(frames, annotations_from_points(uv[0], (320, 240)), options=TrackOptions())
    err = np.linalg.norm(r.tracks.uv - uv, axis=-1)
    assert np.nanmax(err) < 6.0          # bands without the check: the right knee 30-56 px off


def test_template_album_keeps_new_looks_and_finds_a_lost_joint_by_them():
    from humanimation.track.appearance import TemplateBank, search
    rng = np.random.default_rng(3)
    look_a = cv2.GaussianBlur(rng.uniform(0, 255, (120, 120)).astype(np.float32), (0, 0), 1.5).astype(np.uint8)
    look_b = cv2.GaussianBlur(rng.uniform(0, 255, (120, 120)).astype(np.float32), (0, 0), 1.5).astype(np.uint8)
    bank = TemplateBank(1, 21, album_size=2, album_novelty=0.9)
    bank.set_key(0, look_a, np.array([60.0, 60.0]))
    bank.remember(0, look_a, np.array([60.0, 60.0]))       # the keyframe's own look: not kept again
    assert bank.album[0] == []
    bank.remember(0, look_b, np.array([60.0, 60.0]))       # a new look: kept
    assert len(bank.album[0]) == 1
    bank.remember(0, look_b, np.array([60.3, 60.0]))       # nearly the same look: not kept
    assert len(bank.album[0]) == 1
    # the joint, now looking like look_b, lies 7 px right and 4 px down of where it is searched for
    scene = np.roll(np.roll(look_b, 7, axis=1), 4, axis=0)
    center = np.array([60.0, 60.0])
    _, by_key = search(scene, bank.key[0], center, 12)
    results = [search(scene, t, center, 12) for t in bank.looks(0)]
    found, best = max(results, key=lambda r: r[1])
    assert by_key < 0.5 < 0.95 < best
    np.testing.assert_allclose(found, [67.0, 64.0], atol=0.3)
    # the album holds at most album_size looks, the oldest going first
    for k in range(3):
        other = cv2.GaussianBlur(rng.uniform(0, 255, (120, 120)).astype(np.float32), (0, 0), 1.5).astype(np.uint8)
        bank.remember(0, other, center)
    assert len(bank.album[0]) == 2 and len(bank.looks(0)) == 3
    from humanimation.track.appearance import ncc, patch
    b_patch = patch(look_b, center, 21)
    assert all(ncc(b_patch, q) < 0.5 for q in bank.album[0])      # look_b, the oldest, went first


def test_ncc_is_one_for_an_affine_brightness_change_and_nan_for_a_flat_patch():
    from humanimation.track.appearance import ncc
    rng = np.random.default_rng(3)
    a = rng.uniform(0, 255, (21, 21)).astype(np.float32)
    assert ncc(a, 0.5 * a + 40) == pytest.approx(1.0, abs=1e-6)
    assert ncc(a, 255 - a) == pytest.approx(-1.0, abs=1e-6)
    b = rng.uniform(0, 255, (21, 21)).astype(np.float32)
    centred_a, centred_b = a - a.mean(), b - b.mean()
    expected = float(np.mean(centred_a * centred_b) / (centred_a.std() * centred_b.std()))
    assert ncc(a, b) == pytest.approx(expected, abs=1e-6)
    flat = np.full((21, 21), 100.0, np.float32) + rng.uniform(-1, 1, (21, 21)).astype(np.float32)  # std 0.58 < 2
    assert np.isnan(ncc(a, flat)) and np.isnan(ncc(flat, a))
