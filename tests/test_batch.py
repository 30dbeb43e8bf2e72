"""Batch runs on Dask: inputs, skipping, failures that stay alone, atomic outputs, the command."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import cloudpickle
import numpy as np
import pytest

from humanimation import batch as batch_mod
from humanimation.batch import BatchOptions, find_inputs, plan_jobs, run_batch, run_job
from humanimation.camera import Camera
from humanimation.cli import main
from humanimation.errors import InputError
from humanimation.io import Motion, Tracks, load_motion, save_tracks

# workers unpickle the stand-ins below by value: they need not import this test module
cloudpickle.register_pickle_by_value(sys.modules[__name__])

try:
    import humanimation.reconstruct  # noqa: F401
    HAVE_RECONSTRUCT = True
except ImportError:
    HAVE_RECONSTRUCT = False

ROOT = Path(__file__).resolve().parents[1]
VIDEO = Path("/work/shared/data/video/pose2sim_single/cam01.mp4")
if not VIDEO.exists():
    VIDEO = ROOT.parent / "shared" / "data" / "video" / "pose2sim_single" / "cam01.mp4"
ANNOTATIONS = next((p for p in (ROOT / "humanimation" / "data" / "pose2sim_cam01" / "annotations.json",
                                 ROOT / "humanimation" / "data" / "cam01_annotations.json") if p.exists()),
                   ROOT / "humanimation" / "data" / "pose2sim_cam01" / "annotations.json")


def fake_reconstruct(tracks, *, height_m=None, method="default"):
    """Stand-in for humanimation.reconstruct.reconstruct: a motion 3 m in front of the camera.
    An fps of 13 means 'this input is bad' (InputError); 17 means 'a bug' (ZeroDivisionError)."""
    if tracks.fps == 13:
        raise InputError("stand-in: this clip is bad")
    if tracks.fps == 17:
        return 1 / 0
    joints = np.zeros((tracks.n_frames, 16, 3))
    joints[..., 2] = 3.0 * (height_m or 1.0)
    return Motion(joints, tracks.fps, Camera.default(tracks.image_size), f"fake-{method}")


def make_tracks(n_frames=20, fps=30.0, seed=0):
    rng = np.random.default_rng(seed)
    uv = rng.uniform(100, 600, size=(n_frames, 16, 2))
    return Tracks(uv, (640, 720), fps, np.ones((n_frames, 16)))


def write_inputs(folder: Path, n=4, bad_fps=None):
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        fps = bad_fps if (bad_fps and i == 1) else 30.0
        paths.append(save_tracks(folder / f"clip{i:02d}.json", make_tracks(fps=fps, seed=i)))
    return paths


@pytest.fixture(scope="module")
def client():
    """One LocalCluster for the module (2 worker processes, 1 thread each)."""
    import logging

    from dask.distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_find_inputs_folder_glob_and_what_is_left_out(tmp_path):
    src = tmp_path / "in"
    write_inputs(src, n=2)
    (src / "clip00.motion.json").write_text("{}")
    (src / "clip00.tracks.json").write_text("{}")
    (src / "walk.annotations.json").write_text("{}")
    (src / ".hidden.json").write_text("{}")
    (src / "notes.txt").write_text("x")
    op = src / "op_json"
    op.mkdir()
    (op / "f_000000000000_keypoints.json").write_text(json.dumps({"version": 1.3, "people": []}))
    (src / "empty_dir").mkdir()
    out = src / "out"
    out.mkdir()
    (out / "x.json").write_text("{}")
    found = find_inputs(src, out)
    assert [p.name for p in found] == ["clip00.json", "clip01.json", "op_json"]
    assert [p.name for p in find_inputs(str(src / "clip*.json"), out)] == ["clip00.json", "clip01.json"]
    assert find_inputs(op, out) == [op.absolute()]
    with pytest.raises(InputError, match=r"no inputs found in .*nothing\*\.json"):
        find_inputs(str(src / "nothing*.json"), out)
    with pytest.raises(InputError, match=r"batch input .*missing does not exist"):
        find_inputs(src / "missing", out)


def test_output_names_stay_apart_when_stems_collide(tmp_path):
    a, b = tmp_path / "x" / "walk.json", tmp_path / "x" / "walk.csv"
    c = tmp_path / "y" / "walk.json"
    jobs = plan_jobs([a, b, c], tmp_path / "out")
    names = [j.output.name for j in jobs]
    assert len(set(names)) == 3 and "walk.csv.motion.json" in names


def test_run_job_never_raises_and_names_the_reason(tmp_path):
    good, bad = write_inputs(tmp_path / "in", n=2, bad_fps=13)
    opts = BatchOptions(height_m=1.8)
    jobs = plan_jobs([good, bad, tmp_path / "in" / "absent.json"], tmp_path / "out")
    r = [run_job(j, opts, fake_reconstruct) for j in jobs]
    assert [x.status for x in r] == ["done", "failed", "failed"]
    assert r[1].reason == "stand-in: this clip is bad"
    assert r[2].reason.endswith("absent.json does not exist")
    m = load_motion(jobs[0].output)
    assert m.method == "fake-default" and np.allclose(m.joints_cam[..., 2], 5.4)
    assert not jobs[1].output.exists()


def test_batch_on_local_cluster_one_bad_input_fails_alone_and_rerun_skips(tmp_path, client):
    src = tmp_path / "in"
    write_inputs(src, n=5, bad_fps=13)
    (src / "clip04.json").write_text('{"format": "humanimation/tracks@1", "uv": [')   # truncated
    save_tracks(src / "clip05.json", make_tracks(fps=17))                             # stand-in "bug"
    out = tmp_path / "out"
    s = run_batch(src, out, options=BatchOptions(height_m=1.7, method="m"), client=client,
                  reconstruct_fn=fake_reconstruct, progress=False)
    assert not s
    assert [Path(r.input).name for r in s.done] == ["clip00.json", "clip02.json", "clip03.json"]
    failed = {Path(r.input).name: r.reason for r in s.failed}
    assert failed["clip01.json"] == "stand-in: this clip is bad"
    assert "is not valid JSON (line 1, column" in failed["clip04.json"]
    assert failed["clip05.json"] == "internal error (ZeroDivisionError: division by zero)"
    report = s.report()
    assert report.startswith("3 done, 0 skipped (0 already done), 3 failed (6 inputs")
    assert "clip01.json: stand-in: this clip is bad" in report
    assert sorted(p.name for p in out.iterdir()) == ["clip00.motion.json", "clip02.motion.json",
                                                     "clip03.motion.json"]   # no temporary files left
    stamp = (out / "clip00.motion.json").stat().st_mtime_ns
    again = run_batch(src, out, options=BatchOptions(height_m=1.7), client=client,
                      reconstruct_fn=fake_reconstruct, progress=False)
    assert len(again.skipped) == 3 and len(again.failed) == 3 and not again.done
    assert (out / "clip00.motion.json").stat().st_mtime_ns == stamp
    forced = run_batch(src, out, options=BatchOptions(height_m=1.7), client=client,
                       reconstruct_fn=fake_reconstruct, progress=False, force=True)
    assert len(forced.done) == 3 and load_motion(out / "clip00.motion.json").method == "fake-default"


def test_existing_scheduler_by_address(tmp_path, client):
    write_inputs(tmp_path / "in", n=2)
    s = run_batch(tmp_path / "in", tmp_path / "out", options=BatchOptions(height_m=1.7),
                  scheduler=client.scheduler.address, reconstruct_fn=fake_reconstruct, progress=False)
    assert len(s.done) == 2


def test_unreachable_scheduler_is_an_input_error(tmp_path, monkeypatch):
    write_inputs(tmp_path / "in", n=1)
    monkeypatch.setattr(batch_mod, "CONNECT_TIMEOUT_S", 1)
    with pytest.raises(InputError, match=r"cannot connect to the Dask scheduler at tcp://127.0.0.1:9: "):
        run_batch(tmp_path / "in", tmp_path / "out", scheduler="tcp://127.0.0.1:9",
                  reconstruct_fn=fake_reconstruct, progress=False)


def test_interrupted_write_leaves_no_finished_looking_file(tmp_path, monkeypatch):
    """A crash in the middle of writing the motion leaves neither the output nor a temporary file."""
    import humanimation.io.jsonio as jsonio

    (src,) = write_inputs(tmp_path / "in", n=1)
    (job,) = plan_jobs([src], tmp_path / "out")
    (tmp_path / "out").mkdir()
    real_write = jsonio.os.fdopen

    class HalfWrite:
        """A file that writes the first part of what it is given, then dies."""

        def __init__(self, f):
            self.f = f

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

        def write(self, text):
            self.f.write(text[:len(text) // 2])
            self.f.flush()
            raise KeyboardInterrupt

    monkeypatch.setattr(jsonio.os, "fdopen", lambda fd, *a, **k: HalfWrite(real_write(fd, *a, **k)))
    with pytest.raises(KeyboardInterrupt):
        run_job(job, BatchOptions(), fake_reconstruct)
    monkeypatch.setattr(jsonio.os, "fdopen", real_write)
    assert list((tmp_path / "out").iterdir()) == []
    # interrupted at the rename: the written temporary file goes too
    monkeypatch.setattr(jsonio.os, "replace", lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        run_job(job, BatchOptions(), fake_reconstruct)
    assert list((tmp_path / "out").iterdir()) == []


def test_video_without_annotations_is_skipped_with_the_reason(tmp_path):
    v = tmp_path / "in" / "walk.mp4"
    v.parent.mkdir()
    v.write_bytes(b"")
    s = run_batch(tmp_path / "in", tmp_path / "out", workers=0, reconstruct_fn=fake_reconstruct, progress=False)
    assert s.skipped[0].reason.startswith("video without annotations beside it")
    assert "skipped:\n  " in s.report() and bool(s)


@pytest.mark.skipif(not HAVE_RECONSTRUCT, reason="humanimation.reconstruct not importable yet")
def test_batch_command_with_the_real_reconstruct(tmp_path, capsys):
    from humanimation.mocap.synthetic import load_clip, shared_data_dir, synthesize

    joints, fps = load_clip(shared_data_dir(ROOT) / "mocap" / "cmu_02_01_walk.bvh", frames=range(0, 40))
    src = tmp_path / "in"
    src.mkdir()
    for i, yaw in enumerate((0.0, 40.0)):
        save_tracks(src / f"walk{i}.json", synthesize(joints, fps, yaw_deg=yaw, rng=i).tracks)
    (src / "broken.json").write_text("")
    args = ["batch", str(src), "-o", str(tmp_path / "out"), "--height-m", "1.75", "--method", "seed",
            "--workers", "0", "--quiet"]
    assert main(args) == 1
    out = capsys.readouterr().out
    assert out.startswith("2 done, 0 skipped (0 already done), 1 failed (3 inputs")
    assert f"  {src / 'broken.json'}: input file {src / 'broken.json'} is empty" in out
    m = load_motion(tmp_path / "out" / "walk1.motion.json")
    assert m.method == "seed" and m.n_frames == 40 and np.isfinite(m.joints_cam).mean() > 0.9


def cut_video(src: Path, dst: Path, n_frames: int):
    """The first frames of a real video, re-encoded (keeps the video test short)."""
    import av

    with av.open(str(src)) as inp, av.open(str(dst), "w") as out:
        s_in = inp.streams.video[0]
        s_out = out.add_stream("libx264", rate=int(round(float(s_in.average_rate))))
        s_out.width, s_out.height, s_out.pix_fmt = s_in.codec_context.width, s_in.codec_context.height, "yuv420p"
        for i, frame in enumerate(inp.decode(video=0)):
            if i >= n_frames:
                break
            for packet in s_out.encode(frame.reformat(format="yuv420p")):
                out.mux(packet)
        for packet in s_out.encode():
            out.mux(packet)


@pytest.mark.skipif(not (HAVE_RECONSTRUCT and VIDEO.exists() and ANNOTATIONS.exists()),
                    reason="needs humanimation.reconstruct, humanimation.track, the shared video and its annotations")
def test_video_with_annotations_is_tracked_then_reconstructed(tmp_path):
    pytest.importorskip("humanimation.track")
    src = tmp_path / "in"
    src.mkdir()
    cut_video(VIDEO, src / "cam01.mp4", 12)
    shutil.copy(ANNOTATIONS, src / "cam01.annotations.json")
    s = run_batch(src, tmp_path / "out", options=BatchOptions(height_m=1.75, method="seed"), workers=0,
                  progress=False)
    assert [r.status for r in s.results] == ["done"], s.report()
    assert (tmp_path / "out" / "cam01.tracks.json").exists()
    assert load_motion(tmp_path / "out" / "cam01.motion.json").n_frames == 12


def test_batch_help_has_an_example(capsys):
    with pytest.raises(SystemExit):
        main(["batch", "--help"])
    assert "Example: humanimation batch" in capsys.readouterr().out
