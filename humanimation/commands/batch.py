"""``humanimation batch``: reconstruct many clips on Dask (local processes or a cluster)."""

from __future__ import annotations

import argparse

from ..errors import InputError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "batch", help="reconstruct every clip in a folder or glob, in parallel",
        description="Reconstruct every tracks or keypoint file (any layout 'humanimation convert' reads), "
                    "OpenPose folder, and video with VIDEO.annotations.json beside it (tracked first) in "
                    "DIR_OR_GLOB, writing OUTDIR/NAME.motion.json for each. Runs on Dask: local worker "
                    "processes by default, or an existing cluster with --scheduler (docs/batch.md). "
                    "A bad input fails alone and is named in the summary (exit code 1); a rerun skips "
                    "inputs whose output exists unless --force.",
        epilog="Example: humanimation batch 'clips/*.json' -o motions/ --height-m 1.75 --workers 4",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", metavar="DIR_OR_GLOB", help="folder of inputs, or a glob pattern (quote it)")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="folder for the motion files")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: number of cores; 0 = no Dask, one by one)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use an existing Dask cluster, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--height-m", type=float, default=None, help="the people's standing height in metres")
    p.add_argument("--method", default="default", help="reconstruction method (see 'humanimation reconstruct')")
    p.add_argument("--input-format", default=None, help="layout of every input (default: detected per input)")
    p.add_argument("--image-size", nargs=2, type=int, metavar=("WIDTH", "HEIGHT"), default=None,
                   help="image size for keypoint layouts that do not store it")
    p.add_argument("--fps", type=float, default=None, help="frames per second for inputs that do not say")
    p.add_argument("--force", action="store_true", help="redo inputs whose output exists")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..batch import BatchOptions, run_batch
    from ..io.keypoints import FORMATS
    from ..reconstruct import check_method

    check_method(args.method)            # a typo fails here, not once per clip

    if args.height_m is None:
        raise InputError("give the people's standing height with --height-m H (metres)")
    if not args.height_m > 0:
        raise InputError(f"--height-m must be a positive number of metres, got {args.height_m}")
    if args.workers is not None and args.workers < 0:
        raise InputError(f"--workers must be a whole number >= 0, got {args.workers}")
    if args.input_format is not None and args.input_format not in FORMATS:
        raise InputError(f"unknown input format {args.input_format!r} (expected one of {', '.join(FORMATS)})")
    options = BatchOptions(height_m=args.height_m, method=args.method, input_format=args.input_format,
                           image_size=tuple(args.image_size) if args.image_size else None, fps=args.fps)
    summary = run_batch(args.source, args.output, options=options, workers=args.workers,
                        scheduler=args.scheduler, force=args.force, progress=not args.quiet)
    print(summary.report())
    return 0 if summary else 1
