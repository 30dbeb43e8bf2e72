"""Bad input, met well: every reader gives a result or an InputError, never another exception;
every command answers 'Error: <what and where>' with exit code 1.

Property tests (hypothesis) feed random and mutated files (truncated JSON,
wrong types, NaN strings, missing keys, huge numbers, empty folders) to the
keypoint readers and to humanimation.io's load_tracks / load_motion /
load_camera / load_skeleton.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from humanimation.camera import Camera
from humanimation.cli import main
from humanimation.errors import InputError
from humanimation.io import Motion, Tracks, load_camera, load_motion, load_skeleton, load_tracks, save_tracks
from humanimation.io.keypoints import FORMATS, load_any_tracks
from humanimation.io.keypoints.mapping import COCO17, MEDIAPIPE33
from humanimation.skeleton import JOINT_NAMES, Skeleton

# more examples for a longer hunt: HUMANIMATION_FUZZ_EXAMPLES=2000 python -m pytest tests/test_bad_input.py
SETTINGS = settings(max_examples=int(os.environ.get("HUMANIMATION_FUZZ_EXAMPLES", 60)), deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
SIZE = (640, 480)


# ---- valid seed files in every format --------------------------------------------------

def _rng_points(k, n=3, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(50, 400, size=(n, k, 2)).round(2), rng.uniform(0.4, 1.0, size=(n, k)).round(3)


def seed_openpose() -> dict:
    p, c = _rng_points(25)
    return {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d":
                                        np.concatenate([p[0], c[0][:, None]], axis=1).ravel().tolist(),
                                        "face_keypoints_2d": []}]}


def seed_coco_results() -> list:
    p, c = _rng_points(17)
    return [{"image_id": t, "category_id": 1, "score": 0.9,
             "keypoints": np.concatenate([p[t], c[t][:, None]], axis=1).ravel().tolist()} for t in range(3)]


def seed_coco_dataset() -> dict:
    p, c = _rng_points(17)
    return {"images": [{"id": t, "width": SIZE[0], "height": SIZE[1], "file_name": f"{t}.jpg"} for t in range(3)],
            "annotations": [{"id": t, "image_id": t, "category_id": 1,
                             "keypoints": np.concatenate([p[t], np.full((17, 1), 2)], axis=1).ravel().tolist()}
                            for t in range(3)],
            "categories": [{"id": 1, "name": "person", "keypoints": list(COCO17.keypoints)}]}


def seed_mmpose() -> dict:
    p, c = _rng_points(17)
    return {"meta_info": {"num_keypoints": 17},
            "instance_info": [{"frame_id": t + 1, "instances": [{"keypoints": p[t].tolist(),
                                                                "keypoint_scores": c[t].tolist(),
                                                                "bbox": [[0, 0, 100, 100]], "bbox_score": 0.9}]}
                              for t in range(3)]}


def seed_mediapipe() -> dict:
    p, c = _rng_points(33)
    return {"image_size": list(SIZE), "fps": 30,
            "frames": [{"pose_landmarks": [[{"x": float(x / SIZE[0]), "y": float(y / SIZE[1]), "z": 0.0,
                                             "visibility": float(v)} for (x, y), v in zip(p[t], c[t])]]}
                       for t in range(3)]}


def seed_tracks_obj() -> dict:
    p, c = _rng_points(16)
    return Tracks(p, SIZE, 30.0, c).to_dict()


def seed_motion_obj() -> dict:
    j = np.random.default_rng(1).uniform(-1, 1, size=(3, 16, 3)) + [0, 0, 4]
    m = Motion(j, 30.0, Camera.default(SIZE), "seed", Skeleton.from_height(1.7).bone_lengths_m, {"x": 1},
               uv=_rng_points(16)[0])
    return json.loads(json.dumps(m.to_dict(), default=lambda a: np.asarray(a).tolist()))


def seed_camera_obj() -> dict:
    return {"K": [[800.0, 0.0, 319.5], [0.0, 800.0, 239.5], [0.0, 0.0, 1.0]], "image_size": list(SIZE),
            "dist": [0.01, -0.02, 0.0, 0.0, 0.0]}


def seed_skeleton_obj() -> dict:
    return {"format": "humanimation/skeleton@1", "bone_lengths_m": Skeleton.from_height(1.7).bone_lengths_m}


def seed_dlc_rows() -> list[list[str]]:
    parts = ["shoulder1", "shoulder2", "elbow1", "elbow2", "wrist1", "wrist2", "hip1", "hip2", "knee1", "knee2",
             "ankle1", "ankle2", "chin", "forehead"]
    p, c = _rng_points(len(parts))
    rows = [["scorer"] + ["DLC_resnet50_x"] * 3 * len(parts), ["bodyparts"] + [b for b in parts for _ in range(3)],
            ["coords"] + ["x", "y", "likelihood"] * len(parts)]
    for t in range(3):
        rows.append([str(t)] + [f"{v:.3f}" for j in range(len(parts)) for v in (*p[t, j], c[t, j])])
    return rows


def seed_mediapipe_rows() -> list[list[str]]:
    p, c = _rng_points(33)
    rows = [["frame", "landmark", "x", "y", "z", "visibility"]]
    for t in range(3):
        for j, name in enumerate(MEDIAPIPE33.keypoints):
            rows.append([str(t), name, f"{p[t, j, 0] / SIZE[0]:.5f}", f"{p[t, j, 1] / SIZE[1]:.5f}", "0", f"{c[t, j]}"])
    return rows


JSON_SEEDS = {"openpose": seed_openpose, "coco_results": seed_coco_results, "coco_dataset": seed_coco_dataset,
              "mmpose": seed_mmpose, "mediapipe": seed_mediapipe, "tracks": seed_tracks_obj}
CSV_SEEDS = {"deeplabcut": seed_dlc_rows, "mediapipe_csv": seed_mediapipe_rows}


def test_seeds_are_valid(tmp_path):
    """The mutations below start from files the readers accept."""
    for name, make in JSON_SEEDS.items():
        p = tmp_path / f"{name}.json"
        p.write_text(json.dumps(make()))
        assert read_any(p).n_frames >= 1, name
    for name, make in CSV_SEEDS.items():
        p = tmp_path / f"{name}.csv"
        write_csv(p, make())
        assert read_any(p).n_frames == 3, name
    np.savez(tmp_path / "h.npz", keypoints=np.random.default_rng(0).uniform(10, 300, (4, 17, 3)))
    assert read_any(tmp_path / "h.npz").n_frames == 4


# ---- mutation strategies -----------------------------------------------------------------

odd_values = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-2**62, max_value=2**62),
    st.floats(allow_nan=True, allow_infinity=True), st.just(1e308), st.just(-1e308), st.just(float("nan")),
    st.sampled_from(["NaN", "nan", "inf", "-Infinity", "1e999", "", "abc", "0x10", "1,5", "null"]),
    st.text(max_size=8), st.lists(st.integers(-3, 3), max_size=4), st.just([]), st.just({}),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2), st.just([[1, 2]] * 17),
)
#: JSON integers beyond float range (json.loads keeps them exact; float() overflows)
huge_ints = st.sampled_from([10**400, -10**400, -2**63 - 1, 2**64])
keypoint_odd_values = st.one_of(odd_values, huge_ints)


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, prefix + (i,))


def _set(obj, path, value, delete=False):
    if not path:
        return value
    parent = obj
    for k in path[:-1]:
        parent = parent[k]
    if delete:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return obj


@st.composite
def mutated_json(draw, seed_obj, values=keypoint_odd_values):
    obj = copy.deepcopy(seed_obj)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(obj))
        path = draw(st.sampled_from(paths))
        if path and draw(st.booleans()):
            obj = _set(obj, path, None, delete=True)
        else:
            obj = _set(obj, path, copy.deepcopy(draw(values)))
    text = json.dumps(obj)
    if draw(st.integers(0, 4)) == 0:                          # truncated
        text = text[:draw(st.integers(0, max(0, len(text) - 1)))]
    return text


@st.composite
def mutated_csv(draw, rows):
    rows = copy.deepcopy(rows)
    for _ in range(draw(st.integers(1, 4))):
        r = draw(st.integers(0, len(rows) - 1))
        op = draw(st.integers(0, 3))
        if op == 0 and len(rows) > 1:
            del rows[r]
        elif op == 1 and rows[r]:
            rows[r] = rows[r][:draw(st.integers(0, len(rows[r]) - 1))]
        elif rows[r]:
            c = draw(st.integers(0, len(rows[r]) - 1))
            rows[r][c] = draw(st.sampled_from(["", "NaN", "inf", "-1e999", "abc", "1e308", "x", "likelihood",
                                               "scorer", "-5", "99", "left_shoulder", "0.5"]))
    buf = io.StringIO()
    csv.writer(buf).writerows(rows)
    text = buf.getvalue()
    if draw(st.integers(0, 4)) == 0:
        text = text[:draw(st.integers(0, max(0, len(text) - 1)))]
    return text


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows(rows)


def read_any(path, fmt=None):
    return load_any_tracks(path, input_format=fmt, image_size=SIZE)


def only_input_errors(fn, *args, **kw):
    """Call ``fn``: success or InputError pass; any other exception fails the test."""
    try:
        return fn(*args, **kw)
    except InputError as e:
        assert str(e), "an InputError must say what is wrong"
        return None


# ---- property tests: keypoint readers ----------------------------------------------------

@pytest.mark.parametrize("name", sorted(JSON_SEEDS))
@SETTINGS
@given(data=st.data())
def test_mutated_json_keypoint_files(name, data):
    # huge integers in our own tracks file reach humanimation.io's loader: see test_huge_integers_...
    text = data.draw(mutated_json(JSON_SEEDS[name](), odd_values if name == "tracks" else keypoint_odd_values))
    fmt = data.draw(st.sampled_from([None, None, None] + [f for f in FORMATS]))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "input.json"
        p.write_text(text)
        only_input_errors(read_any, p, fmt)


@pytest.mark.parametrize("name", sorted(CSV_SEEDS))
@SETTINGS
@given(data=st.data())
def test_mutated_csv_keypoint_files(name, data):
    text = data.draw(mutated_csv(CSV_SEEDS[name]()))
    fmt = data.draw(st.sampled_from([None, None, "deeplabcut", "mediapipe", "coco", "h36m", "openpose"]))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "input.csv"
        p.write_text(text)
        only_input_errors(read_any, p, fmt)


@SETTINGS
@given(n_files=st.integers(0, 3), data=st.data())
def test_mutated_openpose_folders(n_files, data):
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d) / "op_json"
        folder.mkdir()
        for t in range(n_files):
            text = data.draw(st.one_of(st.just(json.dumps(seed_openpose())), mutated_json(seed_openpose())))
            (folder / f"clip_{t:012d}_keypoints.json").write_text(text)
        fmt = data.draw(st.sampled_from([None, "openpose", "openpose-body25", "openpose-body25b", "openpose-coco18"]))
        only_input_errors(read_any, folder, fmt)


shapes = st.tuples(st.integers(0, 4), st.sampled_from([0, 1, 16, 17, 18]), st.integers(0, 4))


@SETTINGS
@given(key=st.sampled_from(["keypoints", "positions_2d", "poses_2d", "other", "image_size", "fps", "layout"]),
       shape=shapes, dtype=st.sampled_from(["f8", "f4", "i4", "U3", "O", "c16", "?"]),
       fill=st.sampled_from([0.0, np.nan, np.inf, 1e308, -5.0, 123.4]),
       extra=st.sampled_from([None, ("image_size", [0, 10]), ("fps", -1.0), ("layout", "zzz"), ("res_w", "a"),
                              ("image_size", [640, 480]), ("fps", [1, 2])]),
       truncate=st.booleans())
def test_mutated_npz_files(key, shape, dtype, fill, extra, truncate):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "clip.npz"
        if dtype == "O":
            arr = np.empty(shape, dtype=object)
            arr[...] = fill
        elif dtype == "U3":
            arr = np.full(shape, "1.5")
        else:
            with np.errstate(invalid="ignore", over="ignore"):
                arr = np.full(shape, fill).astype(dtype)
        arrays = {key: arr}
        if extra:
            arrays[extra[0]] = np.asarray(extra[1], dtype=object if extra[0] == "res_w" else None)
        np.savez(p, **arrays)
        if truncate:
            b = p.read_bytes()
            p.write_bytes(b[: len(b) // 2])
        only_input_errors(read_any, p, None)
        only_input_errors(read_any, p, "h36m")


@SETTINGS
@given(blob=st.binary(max_size=300), suffix=st.sampled_from([".json", ".csv", ".npz", ".npy", ".txt", ""]),
       fmt=st.sampled_from([None] + list(FORMATS)))
def test_random_bytes_to_every_reader(blob, suffix, fmt):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"input{suffix}"
        p.write_bytes(blob)
        only_input_errors(read_any, p, fmt)


def test_empty_folder_and_missing_path(tmp_path):
    with pytest.raises(InputError, match=r"folder .*empty holds no \.json files"):
        read_any(tmp_path / "empty" if (tmp_path / "empty").mkdir() is None else None)
    with pytest.raises(InputError, match=r"input .*nothing does not exist"):
        read_any(tmp_path / "nothing")
    for fmt in FORMATS:
        with pytest.raises(InputError):
            read_any(tmp_path / "nothing", fmt)


# ---- property tests: humanimation.io loaders ----------------------------------------------

IO_SEEDS = {"tracks": (seed_tracks_obj, load_tracks), "motion": (seed_motion_obj, load_motion),
            "camera": (seed_camera_obj, load_camera), "skeleton": (seed_skeleton_obj, load_skeleton)}


def test_io_seeds_are_valid(tmp_path):
    for name, (make, load) in IO_SEEDS.items():
        p = tmp_path / f"{name}.json"
        p.write_text(json.dumps(make()))
        assert load(p) is not None


@pytest.mark.parametrize("name", sorted(IO_SEEDS))
@SETTINGS
@given(data=st.data())
def test_mutated_humanimation_files(name, data):
    make, load = IO_SEEDS[name]
    text = data.draw(st.one_of(mutated_json(make(), odd_values), st.text(max_size=40)))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"{name}.json"
        p.write_text(text)
        only_input_errors(load, p)
        if name == "tracks":
            only_input_errors(load_any_tracks, p)


HUGE_INT_CASES = [("tracks", ("fps",)), ("tracks", ("uv", 0, 0, 0)), ("tracks", ("confidence", 0, 0)),
                  ("motion", ("fps",)), ("motion", ("joints_cam", 0, 0, 0)), ("camera", ("K", 0, 0)),
                  ("camera", ("dist", 0)), ("skeleton", ("bone_lengths_m", "chest-neck"))]


@pytest.mark.parametrize("name,path", HUGE_INT_CASES)
def test_huge_integers_in_humanimation_files(tmp_path, name, path):
    make, load = IO_SEEDS[name]
    obj = _set(make(), path, 10**400)
    p = tmp_path / f"{name}.json"
    p.write_text(json.dumps(obj))
    only_input_errors(load, p)


# ---- commands: the exact message the user sees ----------------------------------------------

def _tracks_file(path, **changes):
    obj = seed_tracks_obj()
    obj.update(changes)
    path.write_text(json.dumps(obj))
    return path


def run_cli(capsys, args):
    code = main([str(a) for a in args])
    return code, capsys.readouterr().err


BAD_INPUTS = {
    "missing file": lambda d: (d / "missing.json", "input {p} does not exist"),
    "empty file": lambda d: (_write(d / "empty.json", ""), "input file {p} is empty"),
    "whitespace only": lambda d: (_write(d / "blank.json", "  \n"), "input file {p} is empty"),
    "truncated JSON": lambda d: (_write(d / "cut.json", '{"format": "humanimation/tracks@1", "uv": [[[1, 2'),
                                 "input file {p} is not valid JSON (line 1, column 50: Expecting ',' delimiter)"),
    "wrong format field": lambda d: (_tracks_file(d / "wrong.json", format="humanimation/motion@1"),
                                     "tracks file {p} has format 'humanimation/motion@1', expected "
                                     "'humanimation/tracks@1'"),
    "no format field": lambda d: (_write(d / "nofmt.json", json.dumps({k: v for k, v in seed_tracks_obj().items()
                                                                       if k != "format"})),
                                  "tracks file {p} has no 'format' field (expected 'humanimation/tracks@1')"),
    "unknown format": lambda d: (_write(d / "other.json", json.dumps({"format": "acme/pose@3"})),
                                 "{p} has format 'acme/pose@3', expected 'humanimation/tracks@1' or a keypoint "
                                 "file (give --input-format if it is one)"),
    "wrong number of joints": lambda d: (_tracks_file(d / "joints15.json", joint_names=list(JOINT_NAMES[:15])),
                                         "{p}: expected 16 joints, got 15"),
    "frame with 15 points": lambda d: (_tracks_file(d / "uv15.json", uv=[[[1.0, 2.0]] * 15]),
                                       "{p}: 'uv' frame 0 must list 16 joints, got 15"),
    "non-numeric coordinate": lambda d: (_tracks_file(d / "abc.json",
                                                      uv=[[["abc", 2.0]] + [[1.0, 2.0]] * 15]),
                                         "{p}: 'uv' frame 0, joint head: expected a number or null, got 'abc'"),
    "NaN string coordinate": lambda d: (_tracks_file(d / "nanstr.json", uv=[[[1.0, 2.0]] * 3 + [[1.0, "NaN"]]
                                                                             + [[1.0, 2.0]] * 12]),
                                        "{p}: 'uv' frame 0, joint abdomen: expected a number or null, got 'NaN'"),
    "OpenPose wrong keypoint count": lambda d: (_openpose_dir(d / "op60_json", 60),
                                                "{f}: 'pose_keypoints_2d' has 60 values; expected 54 (COCO-18) or "
                                                "75 (BODY_25, BODY_25B)"),
    "OpenPose non-numeric": lambda d: (_openpose_dir(d / "opabc_json", 75, bad=(3 * 6 + 1, "abc")),
                                       "{f} (frame 0), person 0, keypoint 6 (LElbow in BODY_25, RShoulder in BODY_25B): "
                                       "expected a number, got 'abc'"),
    "COCO 16 keypoints": lambda d: (_write(d / "coco16.json", json.dumps(
        [{"image_id": 0, "keypoints": [[1.0, 2.0]] * 16, "keypoint_scores": [1.0] * 16}])),
                                    "{p}: result 0 (frame 0): expected 17 keypoints (COCO layout), got 16"),
    "COCO huge number": lambda d: (_write(d / "cocoinf.json", '[{"image_id": 0, "category_id": 1, "keypoints": ['
                                          + ", ".join(["1e999"] + ["1.0"] * 50) + "]}]"),
                                   "{p}: result 0 (frame 0), keypoint nose: expected a finite number, got inf"),
    "DeepLabCut text cell": lambda d: (_dlc(d / "dlc.csv", (3, 4, "abc")),
                                       "{p}: line 4 (frame 0), body part left_shoulder, x: expected a number, got 'abc'"),
    "H36M 15 joints": lambda d: (_npz(d / "h15.npz", np.ones((4, 15, 2))),
                                 "{p}: 'keypoints' must have shape (frames, 17, 2) or (frames, 17, 3), got "
                                 "(4, 15, 2) (17 joints expected)"),
}


def _write(p, text):
    p.write_text(text)
    return p


def _openpose_dir(folder, n_values, bad=None):
    folder.mkdir()
    values = [10.0] * n_values
    if bad:
        values[bad[0]] = bad[1]
    (folder / "clip_000000000000_keypoints.json").write_text(json.dumps({"version": 1.3, "people": [
        {"pose_keypoints_2d": values}]}))
    return folder


def _dlc(p, bad):
    rows = seed_dlc_rows()
    rows[bad[0]][bad[1]] = bad[2]
    write_csv(p, rows)
    return p


def _npz(p, arr):
    np.savez(p, keypoints=arr)
    return p


def _expected(case, d):
    p, msg = BAD_INPUTS[case](d)
    f = next(iter(sorted(p.glob("*.json")))) if p.is_dir() else p
    return p, msg.format(p=p, f=f)


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_convert_bad_input_message(tmp_path, capsys, case):
    p, msg = _expected(case, tmp_path)
    code, err = run_cli(capsys, ["convert", p, "--image-size", *SIZE, "-o", tmp_path / "out.json"])
    assert (code, err) == (1, f"Error: {msg}\n")
    assert not (tmp_path / "out.json").exists()


@pytest.mark.parametrize("case", ["missing file", "empty file", "wrong format field", "wrong number of joints",
                                  "non-numeric coordinate", "OpenPose wrong keypoint count", "H36M 15 joints"])
def test_reconstruct_bad_input_message(tmp_path, capsys, case):
    pytest.importorskip("humanimation.reconstruct")
    p, msg = _expected(case, tmp_path)
    code, err = run_cli(capsys, ["reconstruct", p, "--height-m", "1.7", "-o", tmp_path / "m.json"])
    assert (code, err) == (1, f"Error: {msg}\n")


@pytest.mark.parametrize("height", ["0", "-1.7", "nan"])
def test_non_positive_height(tmp_path, capsys, height):
    good = save_tracks(tmp_path / "t.json", Tracks(*_rng_points(16)[:1], SIZE))
    code, err = run_cli(capsys, ["batch", tmp_path, "-o", tmp_path / "out", f"--height-m={height}", "--workers", "0"])
    assert (code, err) == (1, f"Error: --height-m must be a positive number of metres, got {float(height)}\n")
    if pytest.importorskip("humanimation.reconstruct"):
        code, err = run_cli(capsys, ["reconstruct", good, f"--height-m={height}", "-o", tmp_path / "m.json"])
        assert (code, err) == (1, f"Error: --height-m must be a positive number of metres, got {float(height)}\n")


@pytest.mark.parametrize("noise", ["-1", "nan", "inf"])
def test_negative_noise(tmp_path, capsys, noise):
    good = save_tracks(tmp_path / "t.json", Tracks(*_rng_points(16)[:1], SIZE))
    code, err = run_cli(capsys, ["reconstruct", good, "--height-m", "1.7", f"--noise-px={noise}", "-o", tmp_path / "m.json"])
    assert (code, err) == (1, f"Error: --noise-px must be a number of pixels, 0 or more, got {float(noise)}\n")
    assert not (tmp_path / "m.json").exists()


def test_batch_bad_inputs_fail_alone_and_are_named(tmp_path, capsys):
    """Every bad input of the table in one batch folder: each named in the summary, exit code 1."""
    src = tmp_path / "in"
    src.mkdir()
    expected = {}
    for case in BAD_INPUTS:
        if case == "missing file":
            continue
        p, msg = _expected(case, src)
        expected[p] = msg
    code = main(["batch", str(src), "-o", str(tmp_path / "out"), "--height-m", "1.7", "--workers", "0",
                 "--image-size", *map(str, SIZE), "--quiet"])
    out = capsys.readouterr().out
    assert code == 1
    assert out.startswith(f"0 done, 0 skipped (0 already done), {len(expected)} failed")
    for p, msg in expected.items():
        assert f"  {p}: {msg}\n" in out + "\n", (p, msg)


def test_batch_missing_source_and_output_is_a_file(tmp_path, capsys):
    code, err = run_cli(capsys, ["batch", tmp_path / "nope", "-o", tmp_path / "out", "--height-m", "1.7"])
    assert (code, err) == (1, f"Error: batch input {tmp_path / 'nope'} does not exist\n")
    (tmp_path / "f").write_text("x")
    code, err = run_cli(capsys, ["batch", tmp_path, "-o", tmp_path / "f", "--height-m", "1.7"])
    assert (code, err) == (1, f"Error: output folder {tmp_path / 'f'} is a file\n")
    code, err = run_cli(capsys, ["batch", tmp_path, "-o", tmp_path / "o"])
    assert (code, err) == (1, "Error: give the people's standing height with --height-m H (metres)\n")


def test_convert_bad_options(tmp_path, capsys):
    good = save_tracks(tmp_path / "t.json", Tracks(*_rng_points(16)[:1], SIZE))
    code, err = run_cli(capsys, ["convert", good, "--fps", "0", "-o", tmp_path / "o.json"])
    assert (code, err) == (1, "Error: --fps: fps must be a positive number, got 0.0\n")
    code, err = run_cli(capsys, ["convert", good, "--image-size", "0", "10", "-o", tmp_path / "o.json"])
    assert (code, err) == (1, "Error: --image-size: image size must be two positive whole numbers of pixels, "
                              "got [0, 10]\n")
    code, err = run_cli(capsys, ["convert", good, "--min-confidence", "2", "-o", tmp_path / "o.json"])
    assert (code, err) == (1, "Error: minimum confidence must be a number from 0 to 1, got 2.0\n")
