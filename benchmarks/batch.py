"""Batch throughput: one process vs a Dask LocalCluster (not a timed test).

Generates N synthetic 300-frame tracks files (humanimation/tracks@1, the
input of humanimation.reconstruct) from the shared CMU clips seen by a
virtual camera at several yaws with 1 px of noise, then reconstructs them:

- on a LocalCluster of W worker processes (one thread each), the whole
  batch, exactly as ``humanimation batch`` runs it;
- one after another in one plain process (``run_batch(workers=0)`` in a
  separate process without Dask), on an evenly spread sample of the inputs
  (``--serial-share``, default every 4th), half of it before the cluster run
  and half after.  This VM's speed drifts by up to 30 % within minutes; the
  before/after halves cancel a steady drift and their difference is printed.

Prints clips/s for both, the ratio, and the target (>= 0.9 x W).

Threads: Dask's nanny starts workers with OMP/MKL/OpenBLAS at one thread;
this script sets the same for itself before NumPy loads, so that "one
process" means one core.

Workload: humanimation.reconstruct with ``--method`` (default: the default
method, "sequence", about 1.5 CPU s per 300-frame clip here, what
``humanimation batch`` runs; "global" costs about 0.2 s, so Dask's
per-task cost weighs more), else, when that is not importable, a stand-in
that reads the file and does comparable NumPy work; the output says which.

Usage::

    python benchmarks/batch.py [--n-files 1000] [--frames 300] [--workers 2] [--method default]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from humanimation.batch import BatchOptions, run_batch  # noqa: E402
from humanimation.io import save_tracks  # noqa: E402


def stand_in_reconstruct(tracks, *, height_m=None, method="default"):
    """Comparable CPU work when humanimation.reconstruct is missing: per-frame ray-sphere-like algebra."""
    from humanimation.camera import Camera
    from humanimation.io import Motion

    cam = Camera.default(tracks.image_size)
    uv = np.nan_to_num(tracks.uv)
    rays = np.concatenate([(uv - cam.K[:2, 2]) / cam.K[0, 0], np.ones(uv.shape[:2] + (1,))], axis=-1)
    joints = rays * 4.0
    for _ in range(200):
        joints = 0.5 * (joints + rays * np.linalg.norm(joints, axis=-1, keepdims=True))
    return Motion(joints, tracks.fps, cam, "stand-in")


def generate(folder: Path, n_files: int, n_frames: int) -> None:
    from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize

    data = shared_data_dir(ROOT)
    clips = [load_clip(data / "mocap" / name) for name in ("cmu_02_01_walk.bvh", "cmu_05_06_dance.bvh")]
    rng = np.random.default_rng(0)
    for i in range(n_files):
        joints, fps = clips[i % len(clips)]
        start = int(rng.integers(0, joints.shape[0] - n_frames + 1))
        case = synthesize(joints[start:start + n_frames], fps, yaw_deg=float(rng.uniform(-90, 90)),
                          noise_px=1.0, rng=int(rng.integers(1 << 31)))
        save_tracks(folder / f"clip{i:04d}.json", case.tracks)


def _serial(inputs, outdir, opts, fn):
    """(summary, wall seconds): ``inputs`` reconstructed one after another in this process."""
    import humanimation.reconstruct  # noqa: F401  (imports outside the timing)

    t = time.perf_counter()
    summary = run_batch(inputs, outdir, options=opts, workers=0, force=True, progress=False, reconstruct_fn=fn)
    return summary, time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-files", type=int, default=1000)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--method", default="default")
    ap.add_argument("--serial-share", type=int, default=4, help="one process runs every Nth input (default 4)")
    ap.add_argument("--height-m", type=float, default=1.75)
    ap.add_argument("--keep", help="keep the generated inputs in this folder (reused if present)")
    args = ap.parse_args(argv)

    try:
        from humanimation.reconstruct import reconstruct  # noqa: F401
        fn, workload = None, f"humanimation.reconstruct, method {args.method!r}"
    except ImportError as e:
        fn, workload = stand_in_reconstruct, f"STAND-IN workload (humanimation.reconstruct not importable: {e})"

    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="humanimation_batch_bench_"))
    src = work / "in"
    src.mkdir(parents=True, exist_ok=True)
    have = len(list(src.glob("clip*.json")))
    t0 = time.perf_counter()
    if have != args.n_files:
        shutil.rmtree(src)
        src.mkdir()
        generate(src, args.n_files, args.frames)
    print(f"inputs: {args.n_files} tracks files x {args.frames} frames in {src} "
          f"({time.perf_counter() - t0:.1f} s to make)")
    print(f"workload: {workload}")
    print(f"cores: {os.cpu_count()}, load average before: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    opts = BatchOptions(height_m=args.height_m, method=args.method)

    sample = sorted(src.glob("clip*.json"))[::max(1, args.serial_share)]
    halves = (sample[0::2], sample[1::2])
    serial_out = work / "out_serial"
    serial_process = ProcessPoolExecutor(1)      # a plain process: no Dask threads in it
    serial_process.submit(_serial, sample[:1], serial_out, opts, fn).result()     # its imports, warmed

    from humanimation.batch import _client

    t = time.perf_counter()
    client, cluster = _client(args.workers, None)     # the LocalCluster 'humanimation batch' starts
    client.run(lambda: __import__("humanimation.reconstruct"))   # warm the workers' imports
    t_start = time.perf_counter() - t

    before, t_before = serial_process.submit(_serial, halves[0], serial_out, opts, fn).result()
    print(f"one process, before: {len(before.done)} done, {len(before.failed)} failed in {t_before:.1f} s "
          f"= {len(before.results) / t_before:.2f} clips/s", flush=True)
    t = time.perf_counter()
    par = run_batch(src, work / "out_cluster", options=opts, client=client, force=True, reconstruct_fn=fn)
    t_par = time.perf_counter() - t
    print(f"LocalCluster({args.workers} workers): {len(par.done)} done, {len(par.failed)} failed in {t_par:.1f} s "
          f"(+ {t_start:.1f} s cluster start) = {len(par.results) / t_par:.2f} clips/s "
          f"({len(par.results) / (t_par + t_start):.2f} with the start)", flush=True)
    after, t_after = serial_process.submit(_serial, halves[1], serial_out, opts, fn).result()
    print(f"one process, after: {len(after.done)} done, {len(after.failed)} failed in {t_after:.1f} s "
          f"= {len(after.results) / t_after:.2f} clips/s", flush=True)
    serial_process.shutdown()
    client.close()
    cluster.close()
    t_serial = t_before + t_after
    serial_results = before.results + after.results
    print(f"one process: {len(serial_results)} clips (every {args.serial_share}th input) in {t_serial:.1f} s "
          f"= {len(serial_results) / t_serial:.2f} clips/s")
    ratio = (len(par.results) / t_par) / (len(serial_results) / t_serial)
    target = 0.9 * args.workers
    print(f"ratio cluster / one process: {ratio:.2f} (target >= {target:.2f} = 0.9 x {args.workers}): "
          f"{'MET' if ratio >= target else 'NOT MET'}")
    # CPU seconds per clip inside run_job, on one process and on the workers: what the ratio
    # would be on otherwise idle cores (the machine may be shared; the load average says)
    cpu_serial = sum(r.cpu_seconds for r in serial_results) / len(serial_results)
    cpu_worker = sum(r.cpu_seconds for r in par.results) / len(par.results)
    busy = sum(r.seconds for r in par.results) / (t_par * args.workers)
    print(f"CPU s per clip: one process {cpu_serial:.3f}, workers {cpu_worker:.3f}; per-clip wall on workers "
          f"{sum(r.seconds for r in par.results) / len(par.results):.3f} s; workers busy {100 * busy:.0f}% "
          f"of the run; CPU-bound ratio on idle cores ~ {args.workers * cpu_serial / cpu_worker * busy:.2f}")
    print(f"load average after: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    failed = [r for r in serial_results + par.results if r.status == "failed"]
    if failed:
        print("failures:", failed[:3])
    if not args.keep:
        shutil.rmtree(work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
