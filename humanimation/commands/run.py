"""``humanimation run``: the whole pipeline, video + annotations -> tracks, motion, picture."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError

#: Standing height assumed when neither --height-m nor --skeleton is given, metres.
DEFAULT_HEIGHT_M = 1.75


def register(sub):
    p = sub.add_parser(
        "run", help="whole pipeline: video + annotations -> tracks, 3D motion, contact sheet",
        description="Track the annotated joints through the video (OUTDIR/tracks.json), reconstruct the 3D "
                    "skeleton of every frame with the paper's brightness cue taken from the real frames "
                    "(OUTDIR/motion.json), and draw the contact sheet: video frames with the 2D skeleton "
                    "beside the 3D skeleton from the camera and from turned viewpoints (OUTDIR/sheet.png).",
        epilog="Example:\n  humanimation run clip.mp4 --annotations clip_annotations.json --height-m 1.80 -o out/clip",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("video", help="video file (mp4, avi, mov, mkv, webm) or folder of images")
    p.add_argument("--annotations", required=True, help="annotations file (humanimation/annotations@1)")
    p.add_argument("--camera", help="camera file (K, image_size, dist); default: focal 0.85 x the larger image side")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--height-m", type=float, help=f"the person's standing height in metres (default {DEFAULT_HEIGHT_M})")
    g.add_argument("--skeleton", help="skeleton file with the person's bone lengths (humanimation/skeleton@1)")
    p.add_argument("--method", default="default", help="reconstruction method (see 'humanimation reconstruct')")
    p.add_argument("--fps", type=float, help="frame rate of an image folder")
    p.add_argument("--frames", type=int, help="use only the first N frames")
    p.add_argument("-o", "--output", required=True, help="output folder OUTDIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run_pipeline(video, annotations_path, outdir, *, camera=None, height_m=None, skeleton=None,
                 method="default", fps=None, frames=None, progress=True) -> dict:
    """Track, reconstruct and draw; returns {"tracks": path, "motion": path, "sheet": path, ...}."""
    from ..io import save_motion
    from ..io.annotations import load_annotations
    from ..progress import ReconstructionBar
    from ..reconstruct import reconstruct
    from ..render import render_contact_sheet
    from ..track import TrackOptions, save_track_result, track_source
    from ..video import open_video

    if frames is not None and frames < 1:
        raise InputError(f"--frames must be at least 1, got {frames}")
    if height_m is not None and not height_m > 0:
        raise InputError(f"--height-m must be a positive number of metres, got {height_m}")
    if height_m is None and skeleton is None:
        height_m = DEFAULT_HEIGHT_M
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    ann = load_annotations(annotations_path)
    with open_video(video, fps=fps) as source:
        result = track_source(source, ann, options=TrackOptions(), progress=progress, max_frames=frames)
        paths = {"tracks": save_track_result(out / "tracks.json", result)}
        with ReconstructionBar(disable=not progress) as bar:
            motion = reconstruct(result.tracks, camera=camera, skeleton=skeleton, height_m=height_m,
                                 method=method, frames=source, progress=bar)
        paths["motion"] = save_motion(out / "motion.json", motion)
        paths["sheet"] = render_contact_sheet(motion, out / "sheet.png", video_frames=source)
    paths["track_result"] = result
    paths["motion_obj"] = motion
    return paths


def run(args) -> int:
    from ..io import load_camera, load_skeleton
    from ..reconstruct import check_method

    check_method(args.method)            # before the tracking, not after it
    camera = load_camera(args.camera) if args.camera else None
    skeleton = load_skeleton(args.skeleton) if args.skeleton else None
    paths = run_pipeline(args.video, args.annotations, args.output, camera=camera, height_m=args.height_m,
                         skeleton=skeleton, method=args.method, fps=args.fps, frames=args.frames,
                         progress=not args.quiet)
    r = paths["track_result"]
    print(f"wrote {paths['tracks']} ({r.tracks.n_frames} frames, {100 * r.tracks.visible().mean():.1f}% of points "
          f"seen), {paths['motion']}, {paths['sheet']}", file=sys.stderr)
    from .reconstruct import note_lines
    for line in note_lines(paths["motion_obj"]):
        print(line, file=sys.stderr)
    return 0
