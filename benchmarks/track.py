"""Benchmark: 2D joint tracking on real footage (Pose2Sim cam01/cam02), and 3D after it.

Run from the project root::

    python benchmarks/track.py [--data ../shared/data/video/pose2sim_single] [--frames 100]
                               [--predict-frames K] [--no-background-check] [--annotations 8]

For each camera: a first-frame annotation is built from the OpenPose
BODY_25B reference at frame 0 (humanimation.track.reference), the 16 joints
are tracked through the frames, and the tracks are compared with the
reference on the 12 limb joints: median and 90th-percentile pixel distance,
the most consecutive frames each joint was lost, and frames per second
(tracking alone on frames already decoded, one OpenCV thread, per second
of CPU time, ``time.process_time``, so that other load on the machine does
not count; and end to end from the file, wall time).  The same for plain ``cv2.calcOpticalFlowPyrLK`` with
default settings.  When ``humanimation.reconstruct`` exists, the tracks are
lifted to 3D with the camera of cameras_cam01_cam02.json and compared with
the triangulated TRC in that camera's frame (root-relative MPJPE, root =
mid-hip, and PA-MPJPE, millimetres; humanimation.metrics), with the
subject's height taken from the TRC.  The 2D reference itself is lifted the
same way, to show the error the lifting alone adds.

The reference archive is extracted to a temporary folder at run time.
"""

from __future__ import annotations

import argparse
import json
import sys
import tarfile
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from humanimation.camera import Camera  # noqa: E402
from humanimation.io.annotations import Annotations, annotations_from_points, save_annotations  # noqa: E402
from humanimation.io.tracks import Tracks  # noqa: E402
from humanimation.skeleton import JOINT_NAMES  # noqa: E402
from humanimation.metrics import procrustes_mpjpe_mm, root_relative_mpjpe_mm  # noqa: E402
from humanimation.track import PassSettings, TrackOptions, longest_runs, track, track_plain_lk  # noqa: E402
from humanimation.track.reference import LIMB_INDEX, LIMB_JOINTS, joints_from_body25b, joints_from_named  # noqa: E402
from humanimation.video import open_video  # noqa: E402
from humanimation.errors import InputError  # noqa: E402
from humanimation.mocap.synthetic import shared_data_dir  # noqa: E402

def _default_data() -> Path:
    """The Pose2Sim clip in the shared data folder (``$HUMANIMATION_SHARED_DATA``
    or ``../shared/data``: :func:`~humanimation.mocap.synthetic.shared_data_dir`)."""
    try:
        return shared_data_dir(ROOT) / "video" / "pose2sim_single"
    except InputError:
        return ROOT.parent / "shared" / "data" / "video" / "pose2sim_single"


DATA = _default_data()
TRC_NAMES = {"right_shoulder": "RShoulder", "right_elbow": "RElbow", "right_wrist": "RWrist",
             "left_shoulder": "LShoulder", "left_elbow": "LElbow", "left_wrist": "LWrist",
             "right_hip": "RHip", "right_knee": "RKnee", "right_ankle": "RAnkle",
             "left_hip": "LHip", "left_knee": "LKnee", "left_ankle": "LAnkle",
             "head_top": "Head", "upper_neck": "Neck"}


def load_ref2d(archive: Path, cam: str, tmp: Path) -> np.ndarray:
    """BODY_25B keypoints of one camera: shape (N, 25, 3), (u, v, score)."""
    with tarfile.open(archive) as tar:
        members = [m for m in tar.getmembers() if m.name.startswith(f"{cam}_json/") and m.name.endswith(".json")]
        tar.extractall(tmp, members=members, filter="data")
    files = sorted((tmp / f"{cam}_json").glob("*.json"))
    out = np.zeros((len(files), 25, 3))
    for t, f in enumerate(files):
        people = json.loads(f.read_text())["people"]
        if people:
            out[t] = np.array(people[0]["pose_keypoints_2d"], float).reshape(25, 3)
    return out


def load_trc(path: Path) -> dict[str, np.ndarray]:
    """TRC markers: name -> array (N, 3), metres, world frame of the calibration."""
    lines = path.read_text().splitlines()
    names = [n for n in lines[3].split("\t")[2:] if n]
    rows = np.array([[float(x) for x in ln.split("\t")[2:2 + 3 * len(names)]] for ln in lines[5:] if ln.strip()])
    return {n: rows[:, 3 * i:3 * i + 3] for i, n in enumerate(names)}


def pixel_errors(uv: np.ndarray, ref: np.ndarray, keyframes=(0,)) -> dict:
    """Distances (px) on the 12 limb joints, over frames that are not keyframes."""
    frames = np.setdiff1d(np.arange(uv.shape[0]), keyframes)
    d = np.linalg.norm(uv[frames][:, LIMB_INDEX] - ref[frames][:, LIMB_INDEX], axis=-1)
    seen = np.isfinite(d)
    lost = longest_runs(~np.all(np.isfinite(uv), axis=-1))
    return {"median_px": float(np.median(d[seen])) if seen.any() else float("nan"),
            "p90_px": float(np.percentile(d[seen], 90)) if seen.any() else float("nan"),
            "missing_frac": float(1 - seen.mean()),
            "max_lost_frames": int(lost.max()),
            "lost_per_joint": lost,
            "per_joint_median_px": np.array([np.median(d[seen[:, k], k]) if seen[:, k].any() else np.nan
                                     for k in range(d.shape[1])])}


def errors_3d(joints_cam: np.ndarray, ref_cam: np.ndarray) -> dict:
    return {"mpjpe_mm": root_relative_mpjpe_mm(joints_cam, ref_cam),
            "pa_mpjpe_mm": procrustes_mpjpe_mm(joints_cam, ref_cam)}


def stature_m(trc: dict[str, np.ndarray]) -> float:
    """Standing height from the TRC, metres: head top to the heels' midpoint in frame 0, plus 3 cm
    (the heel marker sits above the floor)."""
    heels = 0.5 * (trc["RHeel"][0] + trc["LHeel"][0])
    return float(np.linalg.norm(trc["Head"][0] - heels) + 0.03)


def run_camera(cam: str, data: Path, n_frames: int, tmp: Path, keyframe_every=(), options=None) -> dict:
    video_path = data / f"{cam}.mp4"
    ref = joints_from_body25b(load_ref2d(data / "ref2d_openpose_body25b_cam01_cam02.tar.gz", cam, tmp))
    source = open_video(video_path)
    n = min(n_frames, source.n_frames, ref.shape[0])
    ann = annotations_from_points(ref[0], source.image_size)
    frames = list(source.frames(0, n, gray=True))

    cv2.setNumThreads(1)
    ours = track(frames, ann, n_frames=n, image_size=source.image_size, fps=source.fps, progress=False,
                 options=options)
    t0 = time.perf_counter()
    track(source.frames(0, n, gray=True), ann, n_frames=n, image_size=source.image_size, fps=source.fps,
          progress=False, options=options)
    end_to_end = n / (time.perf_counter() - t0)
    c0 = time.process_time()
    plain, _ = track_plain_lk(frames, ann, n_frames=n, image_size=source.image_size, fps=source.fps)
    plain_s = time.process_time() - c0
    cv2.setNumThreads(-1)

    result = {"cam": cam, "n": n, "ours": pixel_errors(ours.tracks.uv, ref[:n]), "plain": pixel_errors(plain.uv, ref[:n])}
    result["ref"] = ref[:n]
    result["ours"]["fps"] = ours.frames_per_cpu_s
    result["ours"]["fps_end_to_end"] = end_to_end
    result["plain"]["fps"] = n / plain_s
    result["plain"]["fps_end_to_end"] = float("nan")
    result["tracks"] = {"ours": ours.tracks, "plain": plain}
    result["source"] = source
    # The intended workflow on hard footage: corrective keyframes (here from the reference).
    result["keyframed"] = {}
    for every in keyframe_every:
        kf = {t: {name: (float(ref[t, j, 0]), float(ref[t, j, 1])) for j, name in enumerate(JOINT_NAMES)}
              for t in range(0, n, every) if np.all(np.isfinite(ref[t]))}
        r = track(frames, Annotations(source.image_size, kf), n_frames=n, image_size=source.image_size,
                  fps=source.fps, progress=False, options=options)
        result["keyframed"][every] = pixel_errors(r.tracks.uv, ref[:n], keyframes=sorted(kf))
        result["keyframed"][every]["n_keyframes"] = len(kf)
        result["tracks"][f"kf{every}"] = r.tracks
    return result


def camera_and_3d_reference(cam: str, data: Path, image_size: tuple[int, int], n: int):
    """The camera ``cam`` of cameras_cam01_cam02.json for frames of ``image_size``, the
    triangulated TRC's first ``n`` frames as our 16 joints in that camera's frame (N, 16, 3)
    metres, and the subject's height from the TRC (metres)."""
    c = json.loads((data / "cameras_cam01_cam02.json").read_text())[cam]
    # The calibration states 1088 px wide; the video is 1080: K is kept, the size is the video's.
    camera = Camera(np.array(c["K"]), image_size, np.array(c["dist"]))
    R, t = np.array(c["world2cam_R"]), np.array(c["world2cam_t_m"])
    trc = load_trc(data / "ref3d_pose2sim_triangulated_0-100_filt_butterworth.trc")
    ref_world = joints_from_named({k: trc[v][:n] for k, v in TRC_NAMES.items()})
    return camera, ref_world @ R.T + t, stature_m(trc)


def run_3d(result: dict, data: Path) -> dict | None:
    try:
        from humanimation.reconstruct import reconstruct
    except ImportError as e:
        print(f"  3D: skipped, humanimation.reconstruct is not available ({e})")
        return None
    source = result["source"]
    n = result["n"]
    camera, ref_cam, height = camera_and_3d_reference(result["cam"], data, source.image_size, n)
    print(f"  3D: camera {result['cam']} of cameras_cam01_cam02.json, height {height:.2f} m (from the TRC), "
          "root = mid-hip; kfK = ours with reference keyframes every K frames")
    inputs = dict(result["tracks"])
    # The 2D reference itself, lifted the same way: the error the lifting alone adds.
    inputs["ref2d"] = Tracks(result["ref"], source.image_size, source.fps)
    out = {}
    for name, tracks in inputs.items():
        motion = reconstruct(tracks, camera=camera, height_m=height, frames=source)
        out[name] = errors_3d(motion.joints_cam[:n], ref_cam)
    return out


def run_annotation_spread(cam: str, data: Path, n_frames: int, tmp: Path, k: int, options=None) -> dict:
    """One run of this tracker is chaotic (a few pixels at frame 0 change which joints are lost
    later): the mean over ``k`` frame-0 annotations -- the reference's, then ``k - 1`` with
    N(0, 2 px) added to every point (seeds 1 .. k-1) -- of the 2D median / p90 px, the limb
    points missing, the most frames lost, and the 3D root-relative / PA-MPJPE mm after
    ``reconstruct`` with the camera (as :func:`run_3d`)."""
    from humanimation.reconstruct import reconstruct
    ref = joints_from_body25b(load_ref2d(data / "ref2d_openpose_body25b_cam01_cam02.tar.gz", cam, tmp))
    source = open_video(data / f"{cam}.mp4")
    n = min(n_frames, source.n_frames, ref.shape[0])
    frames = list(source.frames(0, n, gray=True))
    camera, ref_cam, height = camera_and_3d_reference(cam, data, source.image_size, n)
    rows = []
    for i in range(k):
        start = ref[0] + (np.random.default_rng(i).normal(0.0, 2.0, ref[0].shape) if i else 0.0)
        r = track(frames, annotations_from_points(start, source.image_size), n_frames=n,
                  image_size=source.image_size, fps=source.fps, progress=False, options=options)
        e2 = pixel_errors(r.tracks.uv, ref[:n])
        motion = reconstruct(r.tracks, camera=camera, height_m=height, frames=source)
        e3 = errors_3d(motion.joints_cam[:n], ref_cam)
        rows.append((e2["median_px"], e2["p90_px"], e2["missing_frac"], e2["max_lost_frames"],
                     e3["mpjpe_mm"], e3["pa_mpjpe_mm"]))
    source.close()
    m = np.mean(np.array(rows), axis=0)
    return {"median_px": m[0], "p90_px": m[1], "missing_frac": m[2], "max_lost_frames": m[3],
            "mpjpe_mm": m[4], "pa_mpjpe_mm": m[5]}


SYNTHETIC_CLIPS = (("cmu_02_01_walk.bvh", 30.0), ("cmu_05_06_dance.bvh", 30.0))


def run_synthetic(n_frames: int, options=None) -> None:
    """The tracker on rendered bodies driven by mocap, with exact ground truth."""
    from humanimation.mocap.synthetic import load_clip, synthesize
    from humanimation.track.synthetic import render_body_video
    for name, yaw in SYNTHETIC_CLIPS:
        X, fps = load_clip(shared_data_dir(ROOT) / "mocap" / name)
        X, fps = X[::2][:n_frames], fps / 2          # 120 -> 60 fps
        case = synthesize(X, fps, yaw_deg=yaw, distance_m=4.0, focal_px=1000.0, image_size=(960, 720))
        vid = render_body_video(case.uv_true, case.joints_cam[..., 2], 1000.0, (960, 720), rng=0)
        n = len(vid.frames)
        gray = [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in vid.frames]
        ann = annotations_from_points(vid.uv_px[0], (960, 720))
        cv2.setNumThreads(1)
        ours = track(gray, ann, n_frames=n, image_size=(960, 720), fps=fps, progress=False, options=options)
        plain, plain_s = track_plain_lk(gray, ann, n_frames=n, image_size=(960, 720), fps=fps)
        cv2.setNumThreads(-1)
        print(f"\n== synthetic {name} (yaw {yaw:g} deg, {n} frames at {fps:g} fps, 960x720, "
              f"{100 * (1 - vid.visible[1:].mean()):.0f} % of joints hidden by other parts) ==")
        print(f"{'':28s}{'ours':>12s}{'plain LK':>12s}")
        rows = {}
        for label, uv in (("ours", ours.tracks.uv), ("plain", plain.uv)):
            d = np.linalg.norm(uv[1:] - vid.uv_px[1:], axis=-1)
            vis, seen = vid.visible[1:], np.isfinite(d)
            dv = d[vis & seen]
            rows[label] = (np.median(dv), np.percentile(dv, 90), 1 - seen[vis].mean(), 1 - seen[~vis].mean() if (~vis).any() else np.nan,
                           longest_runs(~np.all(np.isfinite(uv), axis=-1) & vid.visible).max())
        for k, label in enumerate(("median error, visible joints (px)", "p90 error, visible joints (px)",
                                   "visible joints missing", "hidden joints marked missing",
                                   "max frames a visible joint lost")):
            print(f"  {label:34s}{rows['ours'][k]:6.2f}{rows['plain'][k]:12.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--cams", nargs="*", default=["cam01", "cam02"])
    ap.add_argument("--keyframe-every", type=int, nargs="*", default=[20, 10], metavar="K",
                    help="also track with full keyframes from the reference every K frames (default: 20 10)")
    ap.add_argument("--write-annotation", type=Path, metavar="PATH",
                    help="only write the frame-0 annotation of the first camera to PATH (the demo's file)")
    ap.add_argument("--synthetic-frames", type=int, default=150,
                    help="frames of each synthetic clip (0 to skip the synthetic part)")
    ap.add_argument("--predict-frames", type=int, metavar="K",
                    help="PassSettings.predict_frames (default: the library's default)")
    ap.add_argument("--annotations", type=int, default=1, metavar="K",
                    help="also the mean over K frame-0 annotations (the reference's and K-1 with N(0, 2 px) "
                         "added): one run is chaotic (default 1: only the reference's)")
    ap.add_argument("--no-background-check", action="store_true",
                    help="turn off the check for points that slid onto the static background")
    args = ap.parse_args(argv)
    passes = PassSettings()
    if args.predict_frames is not None:
        passes = replace(passes, predict_frames=args.predict_frames)
    if args.no_background_check:
        passes = replace(passes, background=replace(passes.background, enabled=False))
    options = TrackOptions(passes=passes)
    print(f"tracker settings: predict_frames={passes.predict_frames}, background check "
          f"{'on' if passes.background.enabled else 'off'}")
    if args.synthetic_frames:
        run_synthetic(args.synthetic_frames, options)
    with tempfile.TemporaryDirectory() as tmp:
        if args.write_annotation:
            cam = args.cams[0]
            ref = joints_from_body25b(load_ref2d(args.data / "ref2d_openpose_body25b_cam01_cam02.tar.gz", cam, Path(tmp)))
            with open_video(args.data / f"{cam}.mp4") as src:
                save_annotations(args.write_annotation, annotations_from_points(np.round(ref[0], 2), src.image_size))
            print(f"wrote {args.write_annotation}")
            return 0
        for cam in args.cams:
            r = run_camera(cam, args.data, args.frames, Path(tmp), args.keyframe_every, options)
            print(f"\n== {cam}: {r['n']} frames, {r['source'].image_size[0]}x{r['source'].image_size[1]} px ==")
            print(f"{'':28s}{'ours':>12s}{'plain LK':>12s}")
            for key, label in (("median_px", "median error (px)"), ("p90_px", "p90 error (px)"),
                               ("missing_frac", "limb points missing"), ("max_lost_frames", "max frames lost"),
                               ("fps", "tracking fps (CPU, 1 thr)"), ("fps_end_to_end", "fps incl. decoding")):
                print(f"  {label:26s}{r['ours'][key]:12.2f}{r['plain'][key]:12.2f}")
            print("  per joint median px (ours / plain):")
            for k, n in enumerate(LIMB_JOINTS):
                print(f"    {n:16s}{r['ours']['per_joint_median_px'][k]:8.1f}{r['plain']['per_joint_median_px'][k]:8.1f}")
            for every, e in r["keyframed"].items():
                print(f"  ours with a full keyframe every {every} frames ({e['n_keyframes']} keyframes): median "
                      f"{e['median_px']:.1f} px, p90 {e['p90_px']:.1f} px, missing {100 * e['missing_frac']:.0f} %, "
                      f"max lost {e['max_lost_frames']} frames (errors on the other frames)")
            print("  frames lost per joint (ours):",
                  {JOINT_NAMES[j]: int(v) for j, v in enumerate(r['ours']['lost_per_joint']) if v})
            e3 = run_3d(r, args.data)
            if e3:
                for name, e in e3.items():
                    print(f"  3D from {name:6s}: root-relative MPJPE {e['mpjpe_mm']:.0f} mm, PA-MPJPE {e['pa_mpjpe_mm']:.0f} mm")
            r["source"].close()
            if args.annotations > 1:
                m = run_annotation_spread(cam, args.data, args.frames, Path(tmp), args.annotations, options)
                print(f"  mean over {args.annotations} frame-0 annotations: 2D median {m['median_px']:.1f} px, "
                      f"p90 {m['p90_px']:.0f} px, limb points missing {100 * m['missing_frac']:.1f} %, "
                      f"max lost {m['max_lost_frames']:.0f} frames; 3D root-relative {m['mpjpe_mm']:.1f} mm, "
                      f"PA {m['pa_mpjpe_mm']:.1f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
