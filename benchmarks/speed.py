"""Benchmark: reconstruction cost against sequence length (issue 2 / 3).

The CMU walk is played forwards and backwards until it is long enough,
seen at yaw 60 with 2 px of noise, and each method reconstructs 100, 1000
and 10 000 frames.  Printed: CPU seconds (process time, so other load on
the machine matters less) and frames per CPU second, start-up excluded (each
method first runs once on 50 frames).  The issues ask for frames per second
on one core, so the linear-algebra libraries run one thread here
(``OMP_NUM_THREADS`` / ``OPENBLAS_NUM_THREADS`` / ``MKL_NUM_THREADS`` = 1 unless
set): process time counts every thread, and an idle multi-threaded BLAS spins
(with the default threads on 2 cores: 227-355 / 306-357 / 303-380 frames/s at
100 / 1 000 / 10 000 frames, against 317 / 391 / 363 with one).

    python benchmarks/speed.py [--methods seed,global,sequence] [--lengths 100,1000,10000] [--height-only]

``--height-only`` gives the methods the subject's standing height instead of
the bone lengths (the ``sequence`` method then also estimates the
proportions: one more round of choices).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")          # before numpy loads its BLAS

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from humanimation.mocap.synthetic import load_mapped_clip, shared_data_dir, synthesize  # noqa: E402
from humanimation.reconstruct import reconstruct  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--methods", default="seed,global,sequence")
    ap.add_argument("--lengths", default="100,1000,10000")
    ap.add_argument("--height-only", action="store_true", help="give the standing height, not the bone lengths")
    args = ap.parse_args(argv)
    clip = load_mapped_clip(shared_data_dir() / "mocap/cmu_02_01_walk.bvh")
    X, fps = clip.joints_world, clip.fps

    def person(case):
        return {"height_m": clip.standing_height_m} if args.height_only else {"skeleton": case.skeleton}
    lengths = [int(n) for n in args.lengths.split(",")]
    loop = np.concatenate([X, X[::-1]])
    long = np.concatenate([loop] * (max(lengths) // len(loop) + 1))
    print(f"{'method':<10} {'frames':>7} {'cpu_s':>8} {'frames/cpu_s':>13}")
    # start-up excluded: one short run of each method first (imports, first-call set-up)
    warm = synthesize(long[:50], fps, yaw_deg=60, noise_px=2.0, rng=1)
    for m in args.methods.split(","):
        reconstruct(warm.tracks, camera=warm.camera, method=m, **person(warm))
    for m in args.methods.split(","):
        for n in lengths:
            case = synthesize(long[:n], fps, yaw_deg=60, noise_px=2.0, rng=0)
            t0 = time.process_time()
            reconstruct(case.tracks, camera=case.camera, method=m, **person(case))
            dt = time.process_time() - t0
            print(f"{m:<10} {n:>7} {dt:>8.2f} {n / dt:>13.0f}", flush=True)


if __name__ == "__main__":
    main()
