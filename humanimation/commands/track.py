"""``humanimation track``: 2D tracks of the 16 joints from a video and its annotations."""

from __future__ import annotations

import argparse
import sys

from ..errors import InputError


def register(sub):
    p = sub.add_parser(
        "track", help="track the 16 annotated joints through a video",
        description="Track the 16 joints through a video (or image folder), starting from the annotation "
                    "of frame 0 and re-tracking between any later keyframes of the annotations file. "
                    "Pyramidal Lucas-Kanade with forward-backward checks, appearance checks against the "
                    "annotated patches and the skeleton's 2D constraints; each point gets a confidence "
                    "(0..1) and a status, and a point the tracker cannot see (occluded, lost) is written "
                    "as null, not guessed.",
        epilog="Example:\n  humanimation track clip.mp4 --annotations clip_annotations.json -o clip_tracks.json\n"
               "  (make the annotations with: humanimation annotate clip.mp4)",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("video", help="video file (mp4, avi, mov, mkv, webm) or folder of images")
    p.add_argument("--annotations", required=True, help="annotations file (humanimation/annotations@1)")
    p.add_argument("-o", "--output", required=True, help="tracks file to write (humanimation/tracks@1)")
    p.add_argument("--fps", type=float, help="frame rate of an image folder (default 30) or override")
    p.add_argument("--frames", type=int, help="track only the first N frames")
    p.add_argument("--flow-scale", type=float,
                   help="working scale for optical flow, e.g. 0.5 (default: automatic, half resolution "
                        "above 1100 px)")
    p.add_argument("--joints-alone", action="store_true",
                   help="track each point by itself, not with the torso and limb it belongs to "
                        "(for points that are not a body's joints; docs/tracking.md)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true", help="overwrite an existing tracks file")
    p.set_defaults(func=run)


def track_to_file(video, annotations_path, output, *, fps=None, frames=None, flow_scale=None,
                  progress=True, force=True, joints_alone=False):
    """Open, track and save; returns the :class:`~humanimation.track.TrackResult`.

    ``joints_alone``: no body parts followed as regions (:mod:`humanimation.track.regions`).
    """
    from ..io.annotations import load_annotations
    from ..track import PassSettings, TrackOptions, save_track_result, track_source
    from ..track.regions import RegionSettings
    from ..video import open_video

    if frames is not None and frames < 1:
        raise InputError(f"--frames must be at least 1, got {frames}")
    if flow_scale is not None and not (0 < flow_scale <= 1):
        raise InputError(f"--flow-scale must be in (0, 1], got {flow_scale}")
    ann = load_annotations(annotations_path)
    with open_video(video, fps=fps) as source:
        options = TrackOptions(flow_scale=flow_scale,
                               passes=PassSettings(regions=RegionSettings(enabled=not joints_alone)))
        result = track_source(source, ann, options=options, progress=progress, max_frames=frames)
    save_track_result(output, result, force=force)
    return result


def run(args) -> int:
    from pathlib import Path
    if Path(args.output).exists() and not args.force:
        raise InputError(f"{args.output} already exists (use --force to overwrite)")
    result = track_to_file(args.video, args.annotations, args.output, fps=args.fps, frames=args.frames,
                           flow_scale=args.flow_scale, progress=not args.quiet, joints_alone=args.joints_alone)
    lost = result.longest_loss()
    seen = result.tracks.visible().mean()
    print(f"wrote {args.output}: {result.tracks.n_frames} frames, {100 * seen:.1f}% of points seen, "
          f"longest loss {int(lost.max())} frames, {result.frames_per_s:.0f} frames/s", file=sys.stderr)
    return 0
