"""The command line: help text, and bad input met with 'Error: ...' and exit code 1."""

import json

import numpy as np
import pytest

from humanimation.cli import build_parser, main
from humanimation.io import Tracks, save_tracks


def test_every_command_has_help_with_an_example():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert {"reconstruct", "demo"} <= set(sub.choices)
    for name, p in sub.choices.items():
        assert p.description, name
        assert p.epilog and p.epilog.startswith("Example:"), name


@pytest.fixture
def tracks_file(tmp_path):
    uv = np.tile(np.linspace(100, 500, 32).reshape(16, 2), (5, 1, 1))
    p = tmp_path / "t.json"
    save_tracks(p, Tracks(uv, (640, 480), 30.0))
    return p


def _run(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("content,message", [
    (None, "does not exist"),
    ("", "is empty"),
    ('{"format": "other@2"}', "has format 'other@2', expected 'humanimation/tracks@1'"),
    ('{"format": "humanimation/tracks@1", "joint_names": ["head"], "image_size": [4, 4], "uv": [[]]}',
     "expected 16 joints, got 1"),
])
def test_reconstruct_bad_tracks(tmp_path, capsys, content, message):
    p = tmp_path / "in.json"
    if content is not None:
        p.write_text(content)
    code, err = _run(capsys, ["reconstruct", str(p), "--height-m", "1.7", "-o", str(tmp_path / "m.json")])
    assert code == 1 and err.startswith("Error: ") and message in err and "Traceback" not in err
    assert not (tmp_path / "m.json").exists()


def test_reconstruct_non_numeric_coordinate(tmp_path, capsys, tracks_file):
    d = json.loads(tracks_file.read_text())
    d["uv"][2][4] = ["x", 3]
    tracks_file.write_text(json.dumps(d))
    code, err = _run(capsys, ["reconstruct", str(tracks_file), "--height-m", "1.7", "-o", str(tmp_path / "m.json")])
    assert code == 1
    assert "'uv' frame 2, joint right_shoulder: expected a number or null, got 'x'" in err


@pytest.mark.parametrize("h", ["0", "-1.8"])
def test_reconstruct_non_positive_height(tmp_path, capsys, tracks_file, h):
    code, err = _run(capsys, ["reconstruct", str(tracks_file), "--height-m", h, "-o", str(tmp_path / "m.json")])
    assert code == 1 and "Error: --height-m must be a positive number of metres" in err


def test_reconstruct_keeps_an_existing_output(tmp_path, capsys, tracks_file):
    out = tmp_path / "m.json"
    out.write_text("precious")
    code, err = _run(capsys, ["reconstruct", str(tracks_file), "--height-m", "1.7", "-o", str(out)])
    assert code == 1 and "already exists (use --force to overwrite)" in err
    assert out.read_text() == "precious"


def test_reconstruct_writes_a_motion(tmp_path, capsys):
    from humanimation.demo import demo_dir
    from humanimation.io import load_motion
    out = tmp_path / "m.json"
    code, err = _run(capsys, ["reconstruct", str(demo_dir() / "tracks.json"), "--camera",
                              str(demo_dir() / "camera.json"), "--height-m", "1.7", "--method", "global",
                              "-o", str(out)])
    assert code == 0, err
    m = load_motion(out)
    assert m.joints_cam.shape == (343, 16, 3) and m.method == "global"
    assert f"wrote {out}: 343 frames, method global, mean reprojection error 0.00 px" in err
    # an error of exactly 0 px (one frame, every joint on its ray) is 0.00, not "nan"; no error is nan
    from humanimation.commands.reconstruct import summary_line
    m.diagnostics["reprojection_px_mean"] = 0.0
    assert summary_line("x.json", m).endswith("mean reprojection error 0.00 px")
    m.diagnostics["reprojection_px_mean"] = None
    assert summary_line("x.json", m).endswith("mean reprojection error nan px")


def test_reconstruct_without_a_camera_says_which_focal_it_used(tmp_path):
    from humanimation.commands.reconstruct import focal_line
    from humanimation.mocap.synthetic import load_mapped_clip, shared_data_dir, synthesize
    from humanimation.reconstruct import reconstruct
    clip = load_mapped_clip(shared_data_dir() / "mocap" / "cmu_02_01_walk.bvh")
    case = synthesize(clip.joints_world[:40], clip.fps, yaw_deg=30.0)
    m = reconstruct(case.tracks, height_m=clip.standing_height_m)
    assert m.diagnostics["focal_estimated"]
    assert focal_line(m) == f"no camera file: focal length estimated {m.camera.focal_px:.0f} px " \
                            "(a person is a weak ruler: give a camera file when you can)"
    m.diagnostics.update(focal_estimated=False, focal_rejected="the estimate moved the chain")
    assert focal_line(m) == f"no camera file: focal length held at the default {m.camera.focal_px:.0f} px: the estimate moved the chain"
    m = reconstruct(case.tracks, camera=case.camera, height_m=clip.standing_height_m)
    assert focal_line(m) is None
    m = reconstruct(case.tracks, method="global", skeleton=case.skeleton)
    assert focal_line(m) == "no camera file: focal length 1088 px, the default (0.85 x the larger image side)"


def test_reconstruct_says_what_it_cleaned_off_the_tracks(tmp_path, capsys):
    from humanimation.commands.reconstruct import cleaning_line
    from humanimation.io import load_motion, save_camera, save_tracks
    from humanimation.mocap.synthetic import load_mapped_clip, shared_data_dir, synthesize
    clip = load_mapped_clip(shared_data_dir() / "mocap" / "cmu_02_01_walk.bvh")
    case = synthesize(clip.joints_world[:120], clip.fps, yaw_deg=60.0, noise_px=2.0, glitch_frac=0.01,
                      swap_frac=0.01, rng=1)
    save_tracks(tmp_path / "t.json", case.tracks)
    save_camera(tmp_path / "c.json", case.camera)
    assert main(["reconstruct", str(tmp_path / "t.json"), "--camera", str(tmp_path / "c.json"), "--height-m", "1.7",
                 "-o", str(tmp_path / "m.json"), "--quiet"]) == 0
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if x.startswith("tracks cleaned: ")]
    assert len(line) == 1 and "glitches lifted as missing points (" in line[0]
    assert "left/right swaps exchanged back (knees " in line[0]
    m = load_motion(tmp_path / "m.json")
    assert line[0] == cleaning_line(m)
    assert m.diagnostics["glitches"]["points"] > 0 and m.diagnostics["swaps"]["frames_per_pair"]
    m.diagnostics.update(glitches={"per_joint": {}}, swaps={"frames_per_pair": {}})
    assert cleaning_line(m) is None
    m.diagnostics.update(glitches={"per_joint": {"head": 1}})
    assert cleaning_line(m) == "tracks cleaned: 1 glitch lifted as missing points (head 1)"


def _reconstruct_walk(tmp_path, capsys, prefix, frames, height_m, **view):
    """The 02 walk's first ``frames`` frames synthesized with ``view`` (2 px), reconstructed by the
    command line with the camera and ``height_m``: (case, motion, the stderr lines starting with ``prefix``)."""
    from humanimation.io import load_motion, save_camera, save_tracks
    from humanimation.mocap.synthetic import load_mapped_clip, shared_data_dir, synthesize
    clip = load_mapped_clip(shared_data_dir() / "mocap" / "cmu_02_01_walk.bvh")
    case = synthesize(clip.joints_world[:frames], clip.fps, noise_px=2.0, **view)
    save_tracks(tmp_path / "t.json", case.tracks)
    save_camera(tmp_path / "c.json", case.camera)
    assert main(["reconstruct", str(tmp_path / "t.json"), "--camera", str(tmp_path / "c.json"),
                 "--height-m", str(height_m), "-o", str(tmp_path / "m.json"), "--quiet"]) == 0
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith(prefix)]
    return case, load_motion(tmp_path / "m.json"), lines


def test_reconstruct_says_which_floor_it_held_the_feet_to(tmp_path, capsys):
    from humanimation.commands.reconstruct import floor_line
    case, m, line = _reconstruct_walk(tmp_path, capsys, "floor: ", 240, 1.7, yaw_deg=60.0, rng=1)
    assert len(line) == 1 and line[0] == floor_line(m)
    # the camera's true height above the plane through the planted ankles
    n_true = case.world2cam_R @ np.array([0.0, 1.0, 0.0])
    planted = np.array(m.diagnostics["planted"], bool)
    above_m = -np.median(case.joints_cam[planted] @ n_true)
    assert -m.diagnostics["floor"]["offset_m"] == pytest.approx(above_m, abs=0.1)
    assert f"the camera {-m.diagnostics['floor']['offset_m']:.2f} m above it" in line[0]
    m.diagnostics["floor"] = {"used": False, "reason": "the planted feet stay in one place (spread 0.05 m)"}
    assert floor_line(m) is None


def test_reconstruct_says_how_far_the_camera_looks_down_when_the_person_travels(tmp_path, capsys):
    from humanimation.commands.reconstruct import view_line
    _, m, line = _reconstruct_walk(tmp_path, capsys, "view: ", 300, 1.5, pitch_deg=20.0, rng=0)
    e = m.diagnostics["travel_elevation_deg"]
    assert e == pytest.approx(20.0, abs=1.5)
    assert len(line) == 1 and line[0] == view_line(m)
    assert line[0].startswith(f"view: the camera looks {e:.1f} deg down, read from the person's travel")
    m.diagnostics.update(travel_elevation_deg=-3.04, travel_depth_sd_m=0.71)
    assert view_line(m) == "view: the camera looks 3.0 deg up (taken as level), read from the person's travel (depth spread 0.71 m)"
    m.diagnostics.update(travel_elevation_deg=None, travel_depth_sd_m=0.2)   # nobody travelled: nothing said
    assert view_line(m) is None


def test_demo_writes_its_files(tmp_path, capsys):
    code = main(["demo", "-o", str(tmp_path / "d"), "--clip", "cmu-walk", "--method", "global", "--no-movie"])
    out = capsys.readouterr().out
    assert code == 0
    for name in ("motion.json", "sheet.png", "skeleton.bvh"):
        assert (tmp_path / "d" / name).stat().st_size > 1000
    assert "humanimation view" in out.strip().splitlines()[-1]


def test_reconstruct_with_butterworth_records_it(tmp_path, capsys):
    from humanimation.demo import demo_dir
    from humanimation.io import load_motion
    out = tmp_path / "m.json"
    code = main(["reconstruct", str(demo_dir() / "tracks.json"), "--camera", str(demo_dir() / "camera.json"),
                 "--height-m", "1.7", "--butterworth-hz", "6", "-o", str(out)])
    assert code == 0
    d = load_motion(out).diagnostics
    assert d["butterworth"]["cutoff_hz"] == 6.0 and d["parameters"]["accel_m_s2"] > 0
    assert d["parameters"]["pose_prior_weight"] == 0.5 and d["parameters"]["head_free_deg"] == 22.5
    code, err = _run(capsys, ["reconstruct", str(demo_dir() / "tracks.json"), "--height-m", "1.7",
                              "--butterworth-hz", "200", "-o", str(tmp_path / "n.json"), "--camera",
                              str(demo_dir() / "camera.json")])
    assert code == 1 and "Butterworth cut-off must be between 0 and fps/2" in err


@pytest.mark.parametrize("command", ["reconstruct", "batch", "run", "demo"])
def test_an_unknown_method_fails_before_any_work(tmp_path, capsys, command):
    from humanimation.demo import demo_dir
    tracks = demo_dir() / "tracks.json"
    out = tmp_path / "out"
    argv = {"reconstruct": ["reconstruct", str(tracks), "--height-m", "1.7", "-o", str(out)],
            "batch": ["batch", str(tracks), "--height-m", "1.7", "-o", str(out)],
            "run": ["run", "clip.mp4", "--annotations", "clip.annotations.json", "-o", str(out)],
            "demo": ["demo", "-o", str(out)]}[command]
    code, err = _run(capsys, argv + ["--method", "best"])
    assert code == 1
    assert err.strip().splitlines()[-1] == "Error: unknown method 'best' (choose from sequence, global, seed, or default)"
    assert not out.exists()
