"""``humanimation synth``: a mocap clip seen by a virtual camera, as tracks + camera + truth files."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ..io import Motion, save_camera, save_motion, save_skeleton, save_tracks
from ..mocap.synthetic import load_mapped_clip, synthesize

OUTPUT_FILES = ("tracks.json", "camera.json", "skeleton.json", "truth.json")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "synth",
        help="make 2D tracks, a camera and the 3D truth from a BVH motion capture clip",
        description="Place a motion capture clip (BVH, or CMU's ASF/AMC) in front of a virtual level camera (docs/mocap.md), "
                    "project its 16 joints, optionally add pixel noise and remove points, and write "
                    "OUTDIR/tracks.json, camera.json, skeleton.json (the clip's exact bone lengths) and "
                    "truth.json (the true joints in the camera frame, a humanimation/motion@1 file).",
        epilog="Example:\n  humanimation synth ../shared/data/mocap/cmu_02_01_walk.bvh -o walk60 "
               "--yaw 60 --noise-px 2 --seed 1\n"
               "  humanimation reconstruct walk60/tracks.json --camera walk60/camera.json "
               "--skeleton walk60/skeleton.json -o walk60/motion.json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("clip", metavar="CLIP.bvh", help="BVH motion capture file, or an ASF/AMC motion file (.amc)")
    p.add_argument("--asf", metavar="SKELETON.asf", default=None,
                   help="the ASF skeleton of an .amc clip (default: found beside it)")
    p.add_argument("-o", "--output", metavar="OUTDIR", required=True, help="folder to write the four files to")
    p.add_argument("--yaw", type=float, default=0.0, metavar="DEG",
                   help="camera yaw about the vertical through the subject, degrees; 0 = facing the subject's "
                        "front at the first frame, 90 = the subject's left side (default 0)")
    p.add_argument("--pitch", type=float, default=0.0, metavar="DEG",
                   help="how far the camera looks down at the subject, degrees, raised on a sphere about "
                        "them (default 0: level; -80 < DEG < 80)")
    p.add_argument("--distance-m", type=float, default=4.5, metavar="D",
                   help="camera distance from the subject's mean pelvis position, metres (horizontal for a "
                        "level camera; default 4.5)")
    p.add_argument("--focal-px", type=float, default=1000.0, metavar="F", help="focal length, pixels (default 1000)")
    p.add_argument("--image-size", default="1280x720", metavar="WxH", help="image size in pixels (default 1280x720)")
    p.add_argument("--noise-px", type=float, default=0.0, metavar="S",
                   help="std of Gaussian noise on each pixel coordinate (default 0)")
    p.add_argument("--missing", type=float, default=0.0, metavar="FRAC",
                   help="fraction of points removed at random (default 0)")
    p.add_argument("--glitches", type=float, default=0.0, metavar="FRAC",
                   help="fraction of points where a detector-like glitch starts: for 1-3 frames the point is "
                        "on its mirror joint (a left/right swap) or 40-150 px off (default 0)")
    p.add_argument("--swaps", type=float, default=0.0, metavar="FRAC",
                   help="per limb (arms, legs), the fraction of frames where a 5-60 frame left/right swap of the "
                        "limb's elbow and wrist (knee and ankle) labels starts (default 0)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed for noise and removal (default 0)")
    p.add_argument("--frames", default=None, metavar="A:B",
                   help="use frames A to B-1 of the clip (Python slice; either end may be left out)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(func=run)


def parse_frames(text: str | None, n_frames: int) -> slice:
    """``"A:B"`` -> a slice of a clip of ``n_frames`` frames that selects at least one frame."""
    if text is None:
        return slice(None)
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        start, stop = (int(x) if x.strip() else None for x in parts)
    except ValueError:
        raise InputError(f"--frames must look like A:B (integers, either may be left out), got {text!r}") from None
    sl = slice(start, stop)
    if len(range(n_frames)[sl]) == 0:
        raise InputError(f"--frames {text} selects no frames of a clip with {n_frames} frames")
    return sl


def parse_image_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--image-size must look like WIDTHxHEIGHT, e.g. 1280x720, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise InputError(f"--image-size must be positive, got {text!r}")
    return w, h


def run(args) -> int:
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder")
    size = parse_image_size(args.image_size)
    path = Path(args.clip)
    mapped = load_mapped_clip(path, asf_path=args.asf)
    n_total = mapped.joints_world.shape[0]
    frames = parse_frames(args.frames, n_total)
    joints_world = mapped.joints_world[frames]
    if not args.force:
        existing = [str(out / f) for f in OUTPUT_FILES if (out / f).exists()]
        if existing:
            raise InputError(f"output files already exist: {', '.join(existing)} (use --force to overwrite)")
    case = synthesize(joints_world, mapped.fps, yaw_deg=args.yaw, pitch_deg=args.pitch, distance_m=args.distance_m,
                      focal_px=args.focal_px, image_size=size, noise_px=args.noise_px,
                      missing_frac=args.missing, glitch_frac=args.glitches,
                      swap_frac=args.swaps, rng=args.seed)
    first = range(n_total)[frames][0]
    diagnostics = {
        "source": str(path), "rig": mapped.rig.name, "unit_m": mapped.unit_m, "unit": mapped.unit_name,
        "first_source_frame": first, "noise_px": args.noise_px, "missing_frac": args.missing,
        "glitch_frac": args.glitches, "glitched_points": int(case.glitched.sum()), "swap_frac": args.swaps,
        "swapped_points": int(case.swapped.sum()), "seed": args.seed,
        **case.placement(),
    }
    truth = Motion(case.joints_cam, mapped.fps, case.camera, method="ground-truth",
                   bone_lengths_m=case.skeleton.bone_lengths_m, diagnostics=diagnostics, uv=case.uv_true)
    out.mkdir(parents=True, exist_ok=True)
    save_tracks(out / "tracks.json", case.tracks)
    save_camera(out / "camera.json", case.camera)
    save_skeleton(out / "skeleton.json", case.skeleton)
    save_motion(out / "truth.json", truth)
    print(f"{case.tracks.n_frames} frames of {path.name} ({mapped.rig.name}, {mapped.unit_name}) seen from "
          f"yaw {case.yaw_deg:g} deg" + (f", {case.pitch_deg:g} deg down," if case.pitch_deg else "")
          + f" at {case.distance_m:.2f} m"
          + (f" (pushed back {case.pushed_back_m:.2f} m)" if case.pushed_back_m else "")
          + f"; wrote {', '.join(str(out / f) for f in OUTPUT_FILES)}")
    return 0
