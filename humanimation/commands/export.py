"""``humanimation export``: a motion file -> BVH, glTF (.glb), C3D, TRC, CSV or NPZ."""

from __future__ import annotations

import argparse

from ..export import FORMATS, check_format, export_motion
from ..io import load_motion


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="export a motion to BVH, glTF, C3D, TRC, CSV or NPZ",
        description="Write a reconstructed motion (humanimation/motion@1 JSON) in a format other tools "
                    "read: bvh (Blender, MotionBuilder: a retargeting-ready rig), gltf (binary .glb "
                    "with a skeleton and one animation), c3d (biomechanics, millimetres), trc (OpenSim "
                    "markers, metres), csv (one row per frame and joint) or npz (NumPy arrays). Every "
                    "format uses the world frame: Y up, the floor at y = 0 (estimated from the feet), "
                    "the subject first facing +Z, metres (docs/exports.md).",
        epilog="Example: humanimation export walk_motion.json -o walk.bvh\n"
               "         humanimation export walk_motion.json --format gltf -o walk.glb --force",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("motion", metavar="MOTION.json", help="motion file written by 'humanimation reconstruct'")
    p.add_argument("--format", "-f", dest="fmt", metavar="{" + ",".join(FORMATS) + "}",
                   help="output format (default: from FILE's ending; an unknown one is reported with the list)")
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="file to write (.bvh, .glb, .c3d, .trc, .csv or .npz)")
    p.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    p.set_defaults(func=run)


def run(args) -> int:
    check_format(args.fmt, args.output)          # a bad format or ending fails before the motion is read
    motion = load_motion(args.motion)
    result = export_motion(motion, args.fmt, args.output, force=args.force)
    w = result.world
    line = (f"wrote {result.path}: {result.fmt}, {result.n_frames} frames at {result.fps:g} fps; "
            f"world frame Y up from {w.up_method} ({w.reason})")
    if result.fmt in ("bvh", "gltf"):
        line += f"; rig error {result.fk_error_max_m * 1000:.2f} mm max"
        if result.filled_frames:
            gaps = ", ".join(f"{k} {v}" for k, v in result.filled_frames.items())
            line += f"; interpolated missing joints (frames): {gaps}"
    print(line)
    return 0
