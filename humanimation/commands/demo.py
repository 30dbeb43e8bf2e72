"""``humanimation demo``: run a bundled example end to end."""

from __future__ import annotations

import argparse

from ..demo import CLIPS


def register(sub):
    p = sub.add_parser(
        "demo", help="run the bundled example (real footage) end to end",
        description="Track the 16 joints through the bundled real clip (Pose2Sim demo, camera 01) from its "
                    "first-frame annotation, reconstruct the 3D skeleton, and write the tracks, the motion, a "
                    "picture of the skeleton over the video and from turned viewpoints, an MP4 of those views "
                    "and a BVH for Blender. '--clip cmu-walk' reconstructs a motion-capture walk instead.",
        epilog="Example:\n  humanimation demo -o humanimation-demo",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", default="humanimation-demo", help="folder to write into (default: %(default)s)")
    p.add_argument("--clip", default="pose2sim", choices=CLIPS, help="which bundled example (default: %(default)s)")
    p.add_argument("--method", default="default", help="reconstruction method (default: the best)")
    p.add_argument("--no-movie", action="store_true", help="skip the MP4")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..demo import run_demo
    from ..reconstruct import check_method

    check_method(args.method)
    paths = run_demo(args.output, clip=args.clip, method=args.method, movie=not args.no_movie,
                     progress=not args.quiet)
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    print(f"done: results are in {args.output}/ (sheet.png, skeleton.mp4, skeleton.bvh); "
          f"open the 3D viewer with: humanimation view {args.output}/motion.json"
)
    return 0
