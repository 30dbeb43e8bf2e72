"""Reconstruct many clips at once on Dask's distributed scheduler.

Inputs (:func:`find_inputs`): tracks files and 2D keypoint files of every
layout :mod:`humanimation.io.keypoints` reads, OpenPose folders, and videos
with an annotations file beside them (``clip.annotations.json`` or
``clip.mp4.annotations.json``), which are tracked first
(:mod:`humanimation.track`).  Each input ``NAME`` gives
``OUTDIR/NAME.motion.json`` (and ``OUTDIR/NAME.tracks.json`` for a video).

Guarantees:

- one bad input fails alone: every error becomes a :class:`JobResult`
  with the reason, named in the :class:`BatchSummary`;
- a rerun skips inputs whose output exists (unless ``force``);
- outputs are written to a temporary name and renamed when complete
  (:func:`humanimation.io.jsonio.write_json_atomic`), so an interrupted
  run never leaves a file that looks finished.

Workers: a :class:`dask.distributed.LocalCluster` of worker processes
(one thread each) by default, or an existing cluster given by its
scheduler address.  docs/batch.md shows how to run one.
"""

from __future__ import annotations

import glob
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .errors import InputError

#: Video file endings that are tracked first when annotations lie beside them.
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")
_KEYPOINT_SUFFIXES = (".json", ".csv", ".npz")
_OUTPUT_ENDINGS = (".motion.json", ".tracks.json", "annotations.json", ".part")
_EXISTS = "output exists (use --force to redo)"
#: Seconds to wait for an existing Dask scheduler to answer.
CONNECT_TIMEOUT_S = 10
#: Dask settings for the local workers :func:`run_batch` starts.  Measured here on 300-frame clips
#: (benchmarks/batch.py): the workers' statistical profiler and the MALLOC_TRIM_THRESHOLD_=65536
#: Dask's nanny sets each cost about 10% more CPU per clip than the same work in a plain process.
#: One BLAS/OpenMP thread per worker process, as Dask's default.  The workers' housekeeping
#: runs less often than Dask's defaults (event-loop tick 20 ms, memory monitor 100 ms, system
#: monitor 500 ms): on 300 clips that is 7.0-7.7 -> 8.3-8.4 clips/s on 2 workers.  The cost: a
#: worker notices that it is over its memory limit within 2 s instead of 0.1 s.
LOCAL_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1},
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.tick.limit": "30s",
    "distributed.worker.memory.monitor-interval": "2s",
    "distributed.admin.system-monitor.interval": "5s",
}


@dataclass(frozen=True)
class Job:
    """One input and where its results go.

    Attributes
    ----------
    input : tracks/keypoint file, OpenPose folder, or video (absolute path)
    output : the motion file to write
    annotations : for a video, its annotations file; else None
    tracks_output : for a video, where its tracks are written; else None
    """

    input: Path
    output: Path
    annotations: Path | None = None
    tracks_output: Path | None = None

    @property
    def kind(self) -> str:
        return "video" if self.annotations is not None else "tracks"


@dataclass(frozen=True)
class BatchOptions:
    """What every job is run with (see ``humanimation reconstruct``)."""

    height_m: float | None = None
    method: str = "default"
    input_format: str | None = None
    image_size: tuple[int, int] | None = None
    fps: float | None = None


@dataclass
class JobResult:
    """Outcome of one job: status "done", "failed" or "skipped", and why; wall and CPU seconds it took."""

    input: str
    output: str
    status: str
    reason: str = ""
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    n_frames: int = 0


@dataclass
class BatchSummary:
    """All job results, in input order.  Truthy when nothing failed."""

    results: list[JobResult] = field(default_factory=list)
    seconds: float = 0.0

    def _with(self, status):
        return [r for r in self.results if r.status == status]

    @property
    def done(self) -> list[JobResult]:
        return self._with("done")

    @property
    def failed(self) -> list[JobResult]:
        return self._with("failed")

    @property
    def skipped(self) -> list[JobResult]:
        return self._with("skipped")

    def __bool__(self) -> bool:
        return not self.failed

    def report(self) -> str:
        """The summary shown at the end of ``humanimation batch``."""
        others = [r for r in self.skipped if r.reason != _EXISTS]
        lines = [f"{len(self.done)} done, {len(self.skipped)} skipped ({len(self.skipped) - len(others)} "
                 f"already done), {len(self.failed)} failed ({len(self.results)} inputs, {self.seconds:.1f} s)"]
        if others:
            lines.append("skipped:")
            lines += [f"  {r.input}: {r.reason}" for r in others]
        if self.failed:
            lines.append("failed:")
            lines += [f"  {r.input}: {r.reason}" for r in self.failed]
        return "\n".join(lines)


def _annotations_beside(video: Path) -> Path | None:
    for cand in (video.with_suffix(".annotations.json"), video.with_name(video.name + ".annotations.json")):
        if cand.is_file():
            return cand
    return None


def _is_openpose_folder(d: Path) -> bool:
    from .io.keypoints import detect_format
    try:
        return detect_format(d) == "openpose"
    except InputError:
        return False


def _candidates(p: Path, outdir: Path) -> list[Path]:
    """Inputs in one directory entry (a file or folder)."""
    if p.absolute() == outdir.absolute() or p.name.startswith("."):
        return []
    if p.is_dir():
        return [p] if _is_openpose_folder(p) else []
    name = p.name.lower()
    if any(name.endswith(e) for e in _OUTPUT_ENDINGS):
        return []
    if p.suffix.lower() in _KEYPOINT_SUFFIXES or p.suffix.lower() in VIDEO_SUFFIXES:
        return [p]
    return []


def find_inputs(dir_or_glob: str | os.PathLike, outdir) -> list[Path]:
    """The inputs of a batch: the entries of a folder, or the matches of a glob pattern.

    A folder that is itself an OpenPose output folder is one input.  Files
    ending ``.motion.json``, ``.tracks.json`` or ``annotations.json``, hidden
    files and the output folder are left out.  Returns absolute paths (symbolic links kept, so that files beside them are found), sorted.
    """
    from .io.keypoints._common import natural_key

    src = Path(dir_or_glob)
    outdir = Path(outdir)
    if src.is_dir():
        if _is_openpose_folder(src):
            found = [src]
        else:
            found = [c for e in sorted(src.iterdir(), key=natural_key) for c in _candidates(e, outdir)]
    elif src.is_file():
        found = [src]
    else:
        matches = sorted(glob.glob(str(dir_or_glob), recursive=True))
        if not matches and not glob.has_magic(str(dir_or_glob)):
            raise InputError(f"batch input {src} does not exist")
        found = [c for m in matches for c in _candidates(Path(m), outdir)]
    if not found:
        raise InputError(f"no inputs found in {dir_or_glob} (expected tracks or keypoint files, OpenPose "
                         f"folders, or videos with VIDEO.annotations.json beside them)")
    return [p.absolute() for p in found]


def _names(inputs: list[Path]) -> list[str]:
    """Output base names: the stem, else the full name, else parent_name where they collide."""
    stems = [p.name if p.is_dir() else p.stem for p in inputs]
    names = []
    for p, s in zip(inputs, stems):
        if stems.count(s) > 1:
            s = p.name
        names.append(s)
    return [f"{p.parent.name}_{n}" if names.count(n) > 1 else n for p, n in zip(inputs, names)]


def plan_jobs(inputs: list[Path], outdir) -> list[Job]:
    """One :class:`Job` per input, outputs under ``outdir``."""
    outdir = Path(outdir).resolve()
    jobs = []
    for p, name in zip(inputs, _names(inputs)):
        out = outdir / f"{name}.motion.json"
        if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES:
            jobs.append(Job(p, out, _annotations_beside(p), outdir / f"{name}.tracks.json"))
        else:
            jobs.append(Job(p, out))
    return jobs


class _Skip(Exception):
    """A job that cannot run here, for a reason that is not the input's fault."""


def _track_video(job: Job):
    try:
        from .io.annotations import load_annotations
        from .track import track_source
        from .video import open_video
    except ImportError as e:
        raise _Skip(f"tracking is not available in this installation ({e})") from None
    ann = load_annotations(job.annotations)
    with open_video(job.input) as source:
        result = track_source(source, ann, progress=False)
    return result.tracks


def _default_reconstruct():
    try:
        from .reconstruct import reconstruct
    except ImportError as e:
        raise _Skip(f"reconstruction is not available in this installation ({e})") from None
    return reconstruct


def run_job(job: Job, options: BatchOptions, reconstruct_fn: Callable | None = None) -> JobResult:
    """Run one job (on a worker): read or track, reconstruct, write; never raises.

    ``reconstruct_fn(tracks, height_m=..., method=...) -> Motion`` defaults
    to :func:`humanimation.reconstruct.reconstruct`.
    """
    from .io import save_motion, save_tracks
    from .io.keypoints import load_any_tracks

    start, cpu_start = time.perf_counter(), time.process_time()
    res = JobResult(str(job.input), str(job.output), "failed")
    try:
        if job.kind == "video":
            tracks = _track_video(job)
            save_tracks(job.tracks_output, tracks, force=True)
        elif job.input.suffix.lower() in VIDEO_SUFFIXES:
            raise _Skip("video without annotations beside it (VIDEO.annotations.json); annotate it first")
        else:
            tracks = load_any_tracks(job.input, input_format=options.input_format,
                                     image_size=options.image_size, fps=options.fps)
        fn = reconstruct_fn or _default_reconstruct()
        motion = fn(tracks, height_m=options.height_m, method=options.method)
        save_motion(job.output, motion, force=True)
        res.status, res.n_frames = "done", int(tracks.n_frames)
    except _Skip as e:
        res.status, res.reason = "skipped", str(e)
    except InputError as e:
        res.reason = str(e)
    except Exception as e:  # a bug, or a resource problem: still this input's failure alone
        res.reason = f"internal error ({type(e).__name__}: {e})"
    res.seconds = time.perf_counter() - start
    res.cpu_seconds = time.process_time() - cpu_start
    return res


def _client(workers: int | None, scheduler: str | None):
    """(client, cluster-or-None): a new LocalCluster, or a connection to ``scheduler``."""
    import logging

    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s"), None
        except (OSError, TimeoutError, ValueError) as e:
            raise InputError(f"cannot connect to the Dask scheduler at {scheduler}: {e}") from None
    n = workers or os.cpu_count() or 1
    with dask.config.set(LOCAL_WORKER_CONFIG):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_batch(source, outdir, *, options: BatchOptions | None = None, workers: int | None = None,
              scheduler: str | None = None, client=None, force: bool = False, progress: bool = True,
              reconstruct_fn: Callable | None = None) -> BatchSummary:
    """Reconstruct every input of ``source`` (a folder, glob pattern or list of paths) into ``outdir``.

    Parameters
    ----------
    workers : local worker processes (default: the number of cores); 0 runs
        every job in this process, one after another (no Dask)
    scheduler : address of an existing Dask scheduler (``tcp://host:8786``);
        its workers must see the same paths
    client : an existing :class:`dask.distributed.Client` to use instead
    force : redo inputs whose output exists
    reconstruct_fn : stand-in for :func:`humanimation.reconstruct.reconstruct`
        (must be picklable by reference or registered with cloudpickle)
    """
    options = options or BatchOptions()
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise InputError(f"--workers must be a whole number >= 0, got {workers!r}")
    if options.height_m is not None and not (isinstance(options.height_m, (int, float))
                                             and 0 < options.height_m < float("inf")):
        raise InputError(f"--height-m must be a positive number of metres, got {options.height_m}")
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise InputError(f"output folder {outdir} is a file")
    inputs = [Path(p).absolute() for p in source] if isinstance(source, (list, tuple)) else find_inputs(source, outdir)
    jobs = plan_jobs(inputs, outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results: dict[int, JobResult] = {}
    todo = []
    for i, job in enumerate(jobs):
        if job.output.exists() and not force:
            results[i] = JobResult(str(job.input), str(job.output), "skipped", _EXISTS)
        else:
            todo.append(i)

    from tqdm.auto import tqdm

    def new_bar():
        return tqdm(total=len(todo), desc="batch", unit="clip", disable=not progress or not todo)

    if workers == 0:
        bar = new_bar()
        for i in todo:
            results[i] = run_job(jobs[i], options, reconstruct_fn)
            bar.update()
        bar.close()
    elif todo:
        from dask.distributed import as_completed

        own = client is None
        cluster = None
        if own:
            client, cluster = _client(workers, scheduler)
        bar = new_bar()
        try:
            futures = client.map(run_job, [jobs[i] for i in todo], options=options, reconstruct_fn=reconstruct_fn,
                                 pure=False)
            index = {f.key: i for f, i in zip(futures, todo)}
            for fut in as_completed(futures):
                i = index[fut.key]
                try:
                    results[i] = fut.result()
                except Exception as e:  # the worker died (memory, crash): this input fails alone
                    results[i] = JobResult(str(jobs[i].input), str(jobs[i].output), "failed",
                                           f"worker failed ({type(e).__name__}: {e})")
                bar.update()
        finally:
            bar.close()
            if own:
                client.close()
                if cluster is not None:
                    cluster.close()
    return BatchSummary([results[i] for i in range(len(jobs))], time.perf_counter() - start)
