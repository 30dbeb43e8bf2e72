"""``humanimation reconstruct``: 2D tracks to a 3D motion file."""

from __future__ import annotations

import argparse
import sys

from ..checks import check_noise_px
from ..errors import InputError
from .convert import add_keypoint_options, keypoint_kwargs


def register(sub):
    p = sub.add_parser(
        "reconstruct", help="2D tracks -> 3D motion",
        description="Reconstruct the 3D skeleton of every frame from 2D joint tracks and a camera.",
        epilog="Example:\n  humanimation reconstruct tracks.json --height-m 1.75 --camera camera.json -o motion.json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("tracks", help="tracks file (humanimation/tracks@1) or 2D keypoints from another tool")
    p.add_argument("--camera", help="camera file (K, image_size, dist); default: focal 0.85 x the larger image side")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--skeleton", help="skeleton file with the person's bone lengths (humanimation/skeleton@1)")
    g.add_argument("--height-m", type=float, help="the person's standing height in metres (default proportions)")
    p.add_argument("--method", default="default",
                   help="'seed' = the paper's method as written; 'global' = sequence-wide choices; default: the best")
    add_keypoint_options(p)
    p.add_argument("--overrides", help="near/far choices file (humanimation/overrides@1)")
    p.add_argument("--butterworth-hz", type=float, default=None,
                   help="also low-pass the 3D joints: zero-lag Butterworth, order 4, this cut-off in Hz (e.g. 6)")
    p.add_argument("--noise-px", type=float, default=None,
                   help="the tracks' 2D error per coordinate in pixels, if you know it (0: exact projections); "
                        "default: estimated from the tracks, at least 2%% of the torso's image length")
    p.add_argument("-o", "--output", required=True, help="motion file to write (humanimation/motion@1)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from ..io import load_camera, load_skeleton, save_motion
    from ..lift.overrides import load_overrides
    from ..progress import ReconstructionBar
    from ..reconstruct import check_method, reconstruct

    check_method(args.method)
    out = Path(args.output)
    if out.exists() and not args.force:
        raise InputError(f"{out} already exists (use --force to overwrite)")
    from ..io.keypoints import load_any_tracks
    tracks = load_any_tracks(args.tracks, **keypoint_kwargs(args))
    camera = load_camera(args.camera) if args.camera else None
    skeleton = load_skeleton(args.skeleton) if args.skeleton else None
    if args.height_m is not None and not args.height_m > 0:
        raise InputError(f"--height-m must be a positive number of metres, got {args.height_m}")
    if args.noise_px is not None:
        check_noise_px(args.noise_px, "--noise-px")          # before the progress bar, naming the option
    overrides = load_overrides(args.overrides) if args.overrides else None
    with ReconstructionBar(disable=args.quiet) as bar:
        motion = reconstruct(tracks, camera=camera, skeleton=skeleton, height_m=args.height_m,
                             method=args.method, overrides=overrides, butterworth_hz=args.butterworth_hz,
                             noise_px=args.noise_px, progress=bar)
    save_motion(out, motion, force=True)
    print(summary_line(out, motion), file=sys.stderr)
    for line in note_lines(motion):
        print(line, file=sys.stderr)
    return 0


def note_lines(motion) -> list[str]:
    """What a command says after a reconstruction besides its summary: the focal length's
    origin (:func:`focal_line`), what was cleaned off the tracks (:func:`cleaning_line`), the
    camera's elevation read from the person's travel (:func:`view_line`) and the floor the fit
    found (:func:`floor_line`)."""
    lines = (focal_line(motion), cleaning_line(motion), view_line(motion), floor_line(motion))
    return [line for line in lines if line]


def view_line(motion) -> str | None:
    """The camera's elevation as the person's travel reads it (``diagnostics.travel_elevation_deg``,
    docs/formats.md); None where it was not read."""
    d = motion.diagnostics
    e, sd = d.get("travel_elevation_deg"), d.get("travel_depth_sd_m")
    if e is None:
        return None
    how = f"{e:.1f} deg down" if e >= 0 else f"{-e:.1f} deg up (taken as level)"
    return f"view: the camera looks {how}, read from the person's travel (depth spread {sd:.2f} m)"


def floor_line(motion) -> str | None:
    """The floor plane the planted ankles were held to (``diagnostics.floor``, docs/formats.md);
    None when the fit used none."""
    fl = motion.diagnostics.get("floor") or {}
    if not fl.get("used"):
        return None
    return (f"floor: {fl['points']} planted ankle points held near one plane, the camera "
            f"{-fl['offset_m']:.2f} m above it (median distance {100 * fl['distance_m_p50']:.1f} cm)")


def cleaning_line(motion) -> str | None:
    """The glitches lifted as missing and the left/right swaps exchanged back
    (``diagnostics.glitches`` / ``swaps``, docs/formats.md); None when there were none."""
    d = motion.diagnostics
    parts = []
    glitches = (d.get("glitches") or {}).get("per_joint") or {}
    if glitches:
        n = sum(glitches.values())
        each = ", ".join(f"{k} {v}" for k, v in glitches.items())
        parts.append(f"{n} glitch{'es' if n != 1 else ''} lifted as missing points ({each})")
    swaps = (d.get("swaps") or {}).get("frames_per_pair") or {}
    if swaps:
        each = ", ".join(f"{k}s {v} frames" for k, v in swaps.items())
        parts.append(f"left/right swaps exchanged back ({each})")
    return "tracks cleaned: " + "; ".join(parts) if parts else None


def focal_line(motion) -> str | None:
    """Without a camera file, the focal length the motion was made with and where it came
    from (estimated by the fit, or held at the default and why); None with a camera file."""
    d = motion.diagnostics
    if d.get("camera") == "given":
        return None
    f = motion.camera.focal_px
    if d.get("focal_rejected"):
        return f"no camera file: focal length held at the default {f:.0f} px: {d['focal_rejected']}"
    if d.get("focal_estimated"):
        return f"no camera file: focal length estimated {f:.0f} px (a person is a weak ruler: give a camera file when you can)"
    from ..camera import DEFAULT_FOCAL_FACTOR
    return f"no camera file: focal length {f:.0f} px, the default ({DEFAULT_FOCAL_FACTOR} x the larger image side)"


def summary_line(out, motion) -> str:
    """What ``reconstruct`` prints when done: the file, frames, method and mean reprojection error."""
    mean_px = motion.diagnostics.get("reprojection_px_mean")
    return (f"wrote {out}: {motion.n_frames} frames, method {motion.method}, "
            f"mean reprojection error {float('nan') if mean_px is None else mean_px:.2f} px")
