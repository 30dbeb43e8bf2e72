"""Benchmark: 3D reconstruction on the shared CMU clips (issue 2 / 3).

Each clip x camera yaw x 2D noise: the clip is put ~4.5 m in front of a
1280x720, f = 1000 px camera, projected, noised, and reconstructed with
every method; printed per case: MPJPE in the camera frame, root-relative
MPJPE (mid-hip aligned), PA-MPJPE (all mm), the fraction of frames whose
key-triangle pose is wrong (its normal more than 30 degrees from the truth), the fraction
of joint-frames on the wrong side of their parent (where the true depth
difference exceeds 2 cm; ``side10``: 10 cm), and frames per second.

    python benchmarks/reconstruct.py [--methods seed,global,sequence] [--yaw 0,60] [--noise 0,2]
                                     [--max-frames N] [--height-only [--height-from rest|motion]]
                                     [--no-camera] [--missing 0.2] [--glitches 0.01] [--swaps 0.005] [--seed K] [--pitch 20]
                                     [--clips bvh|asfamc|all] [--every K]

``--height-only`` gives the subject's standing height from the rig's rest
pose (docs/mocap.md, "Standing height") instead of the exact bone lengths.
``--pitch P`` raises the camera to look down at the subject by P degrees
(0, level, by default; lab and surveillance cameras look down 10-30).
``--clips asfamc`` measures on the three CMU ASF/AMC clips instead (charleston,
lambada, zombie walk: the learned pose prior's training clips, but no other rule
was measured on them -- a check that a change is not tuned to the four BVH clips
the issues' targets are set on); ``--clips all`` on all seven.
``--every K`` keeps every K-th of those frames (the mocap is 120 frames a second: ``--every 4``
is a 30 fps video of the same seconds; with ``--max-frames 400``, 100 frames).
``--occlude S`` hides four limb stretches of S seconds per case (a tracker's long losses:
right elbow and wrist, left wrist, right ankle, left knee and ankle, each from a random
frame) and prints the hidden joint-frames' mean root-relative error too (``hidden``).

Not a test: numbers are for the issue notes.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from humanimation.errors import InputError  # noqa: E402
from humanimation.metrics import (mpjpe_mm, procrustes_mpjpe_mm, root_relative_mpjpe_mm,  # noqa: E402
                                  wrong_side_fraction)
from humanimation.mocap.synthetic import load_mapped_clip, shared_clip_paths, shared_data_dir, synthesize  # noqa: E402
from humanimation.reconstruct import reconstruct  # noqa: E402
from humanimation.skeleton import JOINT_INDEX, KEY_JOINTS  # noqa: E402


def key_wrong_fraction(pred, true, tol_deg=30.0) -> float:
    """Fraction of frames whose key triangle faces the wrong way: its normal
    more than ``tol_deg`` from the true one (the P3P alternatives are tilted
    or mirrored copies; noise alone moves the normal by a few degrees)."""
    def normal(X):
        rs, ls, ch = (X[:, j] for j in KEY_JOINTS)
        n = np.cross(ls - rs, ch - rs)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)
    cos = np.einsum("ni,ni->n", normal(pred), normal(true))
    return float(np.mean(~(cos > np.cos(np.radians(tol_deg)))))


OCCLUDED_GROUPS = (("right_elbow", "right_wrist"), ("left_wrist",), ("right_ankle",), ("left_knee", "left_ankle"))


def occlude_limbs(case, seconds: float, rng: np.random.Generator):
    """The case with each of OCCLUDED_GROUPS missing for ``seconds`` from a random frame; and
    the (N, 16) bool mask of the hidden joint-frames."""
    uv = case.tracks.uv.copy()
    n = len(uv)
    length = max(1, int(round(seconds * case.tracks.fps)))
    hidden = np.zeros(uv.shape[:2], bool)
    for names in OCCLUDED_GROUPS:
        start = int(rng.integers(0, max(1, n - length)))
        for name in names:
            hidden[start:start + length, JOINT_INDEX[name]] = True
    uv[hidden] = np.nan
    conf = None if case.tracks.confidence is None else np.where(hidden, 0.0, case.tracks.confidence)
    return replace(case, tracks=replace(case.tracks, uv=uv, confidence=conf)), hidden


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--methods", default="seed,global,sequence",
                    help="comma-separated: seed (the paper), global, sequence (the default method)")
    ap.add_argument("--yaw", default="0,60")
    ap.add_argument("--noise", default="0,2")
    ap.add_argument("--missing", type=float, default=0.0, help="fraction of 2D points removed at random")
    ap.add_argument("--glitches", type=float, default=0.0,
                    help="fraction of 2D points where a detector-like glitch starts (1-3 frames: a left/right "
                         "swap or a 40-150 px jump; mocap.synthetic.synthesize's glitch_frac)")
    ap.add_argument("--swaps", type=float, default=0.0,
                    help="per limb (arms, legs), the fraction of frames where a 5-60 frame left/right swap "
                         "of the limb's two lower joints starts (synthesize's swap_frac)")
    ap.add_argument("--max-frames", type=int, default=0, help="use only the first N frames of each clip")
    ap.add_argument("--height-only", action="store_true",
                    help="give the methods only the subject's height (default: exact bone lengths)")
    ap.add_argument("--height-from", choices=("rest", "motion"), default="rest",
                    help="with --height-only: the rig's rest-pose standing height (default; the same for "
                         "every clip of one subject), or 'motion': the clip's median head-to-ankle "
                         "height / 0.87 (sessions 1-3; low for crouching clips)")
    ap.add_argument("--no-camera", action="store_true", help="do not give the camera (focal unknown)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pitch", type=float, default=0.0,
                    help="camera looks down at the subject by this many degrees (default 0: level)")
    ap.add_argument("--every", type=int, default=1,
                    help="keep every K-th frame (after --max-frames): the same seconds at 1/K of the frame rate")
    ap.add_argument("--clips", choices=("bvh", "asfamc", "all"), default="bvh",
                    help="the four shared BVH clips (default: the issues' targets), the three ASF/AMC ones, or all")
    ap.add_argument("--occlude", type=float, default=0.0,
                    help="seconds: per case, four limb stretches hidden that long (right elbow and wrist, left "
                         "wrist, right ankle, left knee and ankle), each from a random frame (--seed): a "
                         "tracker's long losses; the errors of the hidden joint-frames are printed too")
    ap.add_argument("--known-noise", action="store_true",
                    help="tell the sequence method the 2D noise added (--noise) instead of letting it "
                         "estimate it (the estimate never goes below 2 %% of the torso: exact 2D is taken as 1.4 px)")
    args = ap.parse_args(argv)
    if args.every < 1:
        ap.error(f"--every must be a whole number of frames, at least 1 (got {args.every})")
    methods = args.methods.split(",")
    paths = []
    if args.clips in ("bvh", "all"):
        paths += shared_clip_paths()
    if args.clips in ("asfamc", "all"):
        paths += sorted((shared_data_dir() / "mocap" / "asfamc").glob("*.amc"))
    print(f"{'clip':<32} {'yaw':>4} {'noise':>5} {'method':<8} {'MPJPE':>7} {'rootrel':>7} {'PA':>6} "
          f"{'keywrong':>8} {'side':>6} {'fps':>8} {'side10':>6}" + (f" {'hidden':>7}" if args.occlude > 0 else ""))
    rows = []
    for path in paths:
        frames = slice(0, args.max_frames) if args.max_frames else None
        mapped = load_mapped_clip(path)
        joints_world, fps = mapped.joints_world, mapped.fps
        if frames:
            joints_world = joints_world[frames]
        if args.every > 1:
            joints_world, fps = joints_world[::args.every], fps / args.every
        for yaw in [float(y) for y in args.yaw.split(",")]:
            for noise in [float(n) for n in args.noise.split(",")]:
                case = synthesize(joints_world, fps, yaw_deg=yaw, pitch_deg=args.pitch, noise_px=noise,
                                  missing_frac=args.missing, glitch_frac=args.glitches,
                                  swap_frac=args.swaps, rng=args.seed)
                hidden = np.zeros(case.joints_cam.shape[:2], bool)
                if args.occlude > 0:
                    case, hidden = occlude_limbs(case, args.occlude, np.random.default_rng(args.seed))
                height = None
                if args.height_only and args.height_from == "rest":
                    height = mapped.standing_height_m
                elif args.height_only:
                    head_to_ankle = np.nanmedian(
                        case.joints_cam[:, 0, 1] - 0.5 * (case.joints_cam[:, 12, 1] + case.joints_cam[:, 15, 1]))
                    height = float(abs(head_to_ankle) / 0.87)   # rough standing height from the clip
                for m in methods:
                    t0 = time.perf_counter()
                    try:
                        P = reconstruct(case.tracks, camera=None if args.no_camera else case.camera,
                                        skeleton=None if height else case.skeleton, height_m=height,
                                        method=m, noise_px=noise if args.known_noise and m == "sequence"
                                        else None).joints_cam
                    except InputError as e:       # nothing reconstructed (the seed's calibration failed)
                        print(f"  {path.stem} yaw {yaw:.0f} noise {noise:g} {m}: failed: {e}", flush=True)
                        P = np.full_like(case.joints_cam, np.nan)
                    dt = time.perf_counter() - t0
                    T = case.joints_cam
                    r = (path.stem, yaw, noise, m, mpjpe_mm(P, T), root_relative_mpjpe_mm(P, T),
                         procrustes_mpjpe_mm(P, T), key_wrong_fraction(P, T), wrong_side_fraction(P, T),
                         len(P) / dt, wrong_side_fraction(P, T, min_dz_m=0.10), root_relative_mpjpe_mm(P, T, mask=hidden))
                    rows.append(r)
                    print(f"{r[0]:<32} {r[1]:>4.0f} {r[2]:>5.1f} {r[3]:<8} {r[4]:>7.1f} {r[5]:>7.1f} {r[6]:>6.1f} "
                          f"{r[7]:>8.3f} {r[8]:>6.3f} {r[9]:>8.0f} {r[10]:>6.3f}"
                          + (f" {r[11]:>7.1f}" if args.occlude > 0 else ""), flush=True)
    print("\nmean over cases:")
    for m in methods:
        sel = [r for r in rows if r[3] == m]
        print(f"  {m:<8} MPJPE {np.mean([r[4] for r in sel]):.1f}  rootrel {np.mean([r[5] for r in sel]):.1f}  "
              f"PA {np.mean([r[6] for r in sel]):.1f}  worst rootrel {np.max([r[5] for r in sel]):.1f}  "
              f"keywrong {np.mean([r[7] for r in sel]):.3f}  side {np.mean([r[8] for r in sel]):.3f}  "
              f"side10 {np.mean([r[10] for r in sel]):.3f}  fps(min) {np.min([r[9] for r in sel]):.0f}"
              + (f"  hidden {np.nanmean([r[11] for r in sel]):.1f}" if args.occlude > 0 else ""))


if __name__ == "__main__":
    main()
