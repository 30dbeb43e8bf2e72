"""Exports: world frame, BVH/glTF rigs checked by parsers we did not write, C3D/TRC/CSV/NPZ round trips."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import bvhio
import c3d
import numpy as np
import pygltflib
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from humanimation.errors import InputError
from humanimation.export import FORMATS, atomic_output, export_motion, prepare_motion
from humanimation.export.bvh import continuous_euler
from humanimation.export.rig import RIG, RIG_NAMES, RIG_TO_JOINT
from humanimation.export.synthetic import synthetic_motion
from humanimation.export.world import ANKLE_HEIGHT_FRACTION, estimate_world_frame
from humanimation.io import save_motion
from humanimation.skeleton import JOINT_INDEX, JOINT_NAMES, bone_key

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def walk():
    return synthetic_motion("walk_arc", n_frames=90, fps=30.0)


def _angle_deg(a, b):
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


# ---------------------------------------------------------------- world frame

def test_world_frame_pin_level_camera_facing_subject():
    # Convention pin (docs/conventions.md): level camera 1.6 m above the floor,
    # 4 m in front of a subject facing it.
    s = synthetic_motion("stand", n_frames=20, camera_pitch_deg=0.0, camera_roll_deg=0.0, heading_deg=0.0)
    w = estimate_world_frame(s.motion.joints_cam, bone_lengths_m=s.motion.bone_lengths_m)
    assert np.allclose(w.R_cam2world, np.diag([1.0, -1.0, -1.0]), atol=0.02)
    assert np.allclose(w.t_cam2world_m, [0.0, 1.6, 4.0], atol=0.03)   # origin: under the swaying mid-hip
    assert w.up_method == "camera"
    R = w.R_cam2world
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)


def test_world_frame_plane_from_a_turning_walk(walk):
    w = estimate_world_frame(walk.motion.joints_cam, bone_lengths_m=walk.motion.bone_lengths_m)
    assert w.up_method == "plane", w.reason
    up_true_cam = walk.R_truth2cam @ [0.0, 1.0, 0.0]
    assert _angle_deg(w.R_cam2world[1], up_true_cam) < 0.2
    J = w.to_world(walk.motion.joints_cam)
    ankles_y = J[:, [JOINT_INDEX["left_ankle"], JOINT_INDEX["right_ankle"]], 1].min(axis=1)
    # the supporting ankle sits at the ankle height above y = 0 in every frame
    assert np.allclose(ankles_y, ANKLE_HEIGHT_FRACTION * walk.height_m, atol=0.003)
    # facing: left-minus-right hip direction over the first 15 frames averages to +X
    lat = J[:15, JOINT_INDEX["left_hip"]] - J[:15, JOINT_INDEX["right_hip"]]
    lat = (lat / np.linalg.norm(lat, axis=1, keepdims=True)).mean(axis=0)
    horizontal = lat[[0, 2]] / np.linalg.norm(lat[[0, 2]])
    assert horizontal[0] > 0.98
    # origin under the first frame's mid-hip
    mid = 0.5 * (J[0, JOINT_INDEX["left_hip"]] + J[0, JOINT_INDEX["right_hip"]])
    assert np.allclose(mid[[0, 2]], 0.0, atol=1e-9)


def test_world_frame_line_walk_uses_body_axis_across_the_line():
    s = synthetic_motion("walk_line", n_frames=90, camera_roll_deg=6.0)
    w = estimate_world_frame(s.motion.joints_cam, bone_lengths_m=s.motion.bone_lengths_m)
    assert w.up_method == "line", w.reason
    assert _angle_deg(w.R_cam2world[1], s.R_truth2cam @ [0.0, 1.0, 0.0]) < 1.0
    # the camera's own up is 6 deg of roll away: not what was used
    assert _angle_deg([0, -1, 0], s.R_truth2cam @ [0.0, 1.0, 0.0]) > 5.0


def test_world_frame_standing_falls_back_on_camera_up():
    s = synthetic_motion("stand", n_frames=30)
    w = estimate_world_frame(s.motion.joints_cam)
    assert w.up_method == "camera"
    assert "span only" in w.reason
    assert np.allclose(w.R_cam2world[1], [0.0, -1.0, 0.0])


def test_world_frame_without_ankles_and_without_hips(walk):
    J = walk.motion.joints_cam.copy()
    J[:, [JOINT_INDEX["left_ankle"], JOINT_INDEX["right_ankle"]]] = np.nan
    w = estimate_world_frame(J)
    assert w.up_method == "camera" and "only 0 frames with a known ankle" in w.reason
    J[:, [JOINT_INDEX[n] for n in ("left_hip", "right_hip", "left_shoulder")]] = np.nan
    with pytest.raises(InputError, match="cannot find the facing direction"):
        estimate_world_frame(J)
    with pytest.raises(InputError, match="shape"):
        estimate_world_frame(np.zeros((3, 15, 3)))


# ---------------------------------------------------------------- BVH

def _bvh_positions(path, n_frames):
    """World positions of every rig joint per frame from bvhio's forward kinematics."""
    root = bvhio.readAsHierarchy(str(path))
    joints = {j.Name: j for j, _, _ in root.layout()}
    out = {name: np.zeros((n_frames, 3)) for name in joints}
    for f in range(n_frames):
        root.loadPose(f)
        for name, j in joints.items():
            out[name][f] = np.array(j.PositionWorld)
    return out


def test_bvh_forward_kinematics_by_bvhio_reproduces_the_motion(walk, tmp_path):
    path = tmp_path / "walk.bvh"
    result = export_motion(walk.motion, "bvh", path)
    prep = prepare_motion(walk.motion)
    pos = _bvh_positions(path, prep.n_frames)
    assert set(pos) == set(RIG_NAMES)
    err = max(np.max(np.linalg.norm(pos[name] - prep.joints_world[:, JOINT_INDEX[ours]], axis=1))
              for name, ours in RIG_TO_JOINT.items())
    assert err < 1e-3, f"bvhio FK error {err * 1000:.4f} mm"
    assert result.fk_error_max_m < 1e-6
    assert len(RIG_TO_JOINT) == 16 and set(RIG_TO_JOINT.values()) == set(JOINT_NAMES)


def test_bvh_layout_names_channels_rest_pose_and_timing(walk, tmp_path):
    path = tmp_path / "walk.bvh"
    export_motion(walk.motion, "bvh", path)
    bvh = bvhio.readAsBvh(str(path))
    assert bvh.FrameCount == 90
    assert bvh.FrameTime == pytest.approx(1 / 30, abs=1e-10)
    layout = {j.Name: j for j, _, _ in bvh.Root.layout()}
    for name in ("Hips", "Spine", "Chest", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
                 "RightShoulder", "RightArm", "RightForeArm", "RightHand", "LeftUpLeg", "LeftLeg", "LeftFoot",
                 "RightUpLeg", "RightLeg", "RightFoot"):
        assert name in layout
    assert bvh.Root.Name == "Hips"
    assert bvh.Root.Channels[:3] == ["Xposition", "Yposition", "Zposition"] and len(bvh.Root.Channels) == 6
    for name, j in layout.items():
        if name != "Hips":
            assert len(j.Channels) == 3 and all(c.endswith("rotation") for c in j.Channels), name
    # rest pose: the person's bone lengths, T-pose, left = +X, toes forward = +Z, metres
    L = walk.motion.bone_lengths_m
    assert np.linalg.norm(layout["LeftLeg"].Offset) == pytest.approx(L[bone_key("left_hip", "left_knee")], abs=1e-6)
    assert np.linalg.norm(layout["RightHand"].Offset) == pytest.approx(
        L[bone_key("right_elbow", "right_wrist")], abs=1e-6)
    assert layout["LeftForeArm"].Offset.x > 0.2 and layout["RightForeArm"].Offset.x < -0.2
    assert layout["LeftFoot"].EndSite.z > 0.1
    assert layout["Head"].EndSite.y > 0.05
    text = path.read_text()
    assert text.count("End Site") == 5
    # root height channel: the abdomen's height in metres (about 1 m for a 1.75 m figure)
    assert 0.9 < bvh.Root.Keyframes[0].Position.y < 1.15


def test_continuous_euler_survives_full_turns_and_gimbal_lock():
    # Angles that turn twice around and whose middle angle swings past 90 degrees
    # (where scipy's principal solution flips): the written angles must be the
    # continuous ones we started from.
    t = np.linspace(0, 1, 201)
    truth = np.stack([720 * t - 30, 125 * np.sin(np.pi * t) - 7, 40 * np.sin(5 * t)], axis=1)
    assert np.min(np.abs(truth[:, 1] - 90)) > 0.5
    for order in ("ZYX", "ZXY", "YXZ"):
        R = Rotation.from_euler(order, truth, degrees=True).as_matrix()
        e = continuous_euler(R, order)
        assert np.allclose(Rotation.from_euler(order, e, degrees=True).as_matrix(), R, atol=1e-9)
        assert np.allclose(e, truth, atol=1e-6), order


def test_bvh_fills_short_gaps_and_reports_them(walk, tmp_path):
    m = synthetic_motion("walk_arc", n_frames=40).motion
    m.joints_cam[10:13, JOINT_INDEX["left_wrist"]] = np.nan
    result = export_motion(m, "bvh", tmp_path / "gap.bvh")
    assert result.filled_frames == {"left_wrist": 3}
    pos = _bvh_positions(tmp_path / "gap.bvh", 40)
    prep = prepare_motion(m)
    ok = np.ones(40, bool)
    ok[10:13] = False
    assert np.max(np.linalg.norm(pos["LeftHand"][ok] - prep.joints_world[ok, JOINT_INDEX["left_wrist"]],
                                 axis=1)) < 1e-3


def test_rig_twist_follows_the_knee_plane(walk):
    # The thigh's X axis (rest hinge axis) stays on the knee's bend normal when the knee bends.
    prep = prepare_motion(walk.motion)
    rm = prep.rig
    k = RIG_NAMES.index("LeftUpLeg")
    G = np.eye(3)[None].repeat(prep.n_frames, 0)
    chain = []
    j = k
    while j >= 0:
        chain.append(j)
        j = RIG[j].parent
    for j in reversed(chain):
        G = G @ rm.local_R[:, j]
    P = prep.joints_world
    thigh = P[:, JOINT_INDEX["left_knee"]] - P[:, JOINT_INDEX["left_hip"]]
    shank = P[:, JOINT_INDEX["left_ankle"]] - P[:, JOINT_INDEX["left_knee"]]
    n = np.cross(thigh, shank)
    sin = np.linalg.norm(n, axis=1) / np.linalg.norm(thigh, axis=1) / np.linalg.norm(shank, axis=1)
    bent = sin > np.sin(np.radians(20))
    assert bent.sum() > 10
    x_axis = G[:, :, 0]
    cos = np.sum(x_axis[bent] * n[bent], axis=1) / np.linalg.norm(n[bent], axis=1)
    assert np.all(cos > 0.9999)


# ---------------------------------------------------------------- glTF

def _gltf_arrays(doc, acc_index):
    acc = doc.accessors[acc_index]
    view = doc.bufferViews[acc.bufferView]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc.type]
    assert acc.componentType == pygltflib.FLOAT
    data = np.frombuffer(doc.binary_blob(), dtype="<f4", count=acc.count * width,
                         offset=view.byteOffset + (acc.byteOffset or 0))
    return data.reshape(acc.count, width).astype(float)


def test_glb_read_back_names_times_and_forward_kinematics(walk, tmp_path):
    path = tmp_path / "walk.glb"
    export_motion(walk.motion, "gltf", path)
    prep = prepare_motion(walk.motion)
    doc = pygltflib.GLTF2.load_binary(str(path))
    names = [n.name for n in doc.nodes]
    assert names[:len(RIG_NAMES)] == list(RIG_NAMES)
    assert {"Head_end", "LeftHand_end", "RightFoot_end"} <= set(names)
    mesh_node = names.index("StickFigure")
    assert doc.nodes[mesh_node].skin == 0 and doc.nodes[mesh_node].mesh == 0
    assert len(doc.skins) == 1 and doc.skins[0].joints == [i for i in range(len(names)) if i != mesh_node]
    assert len(doc.animations) == 1
    anim = doc.animations[0]
    n = prep.n_frames
    T = np.array([nd.translation or [0, 0, 0] for nd in doc.nodes], float)[None].repeat(n, 0)
    Q = np.array([nd.rotation or [0, 0, 0, 1] for nd in doc.nodes], float)[None].repeat(n, 0)
    paths = set()
    for ch in anim.channels:
        smp = anim.samplers[ch.sampler]
        assert smp.interpolation == "LINEAR"
        times = _gltf_arrays(doc, smp.input)[:, 0]
        assert len(times) == n and np.allclose(times, np.arange(n) / 30.0, atol=1e-6)
        out = _gltf_arrays(doc, smp.output)
        (T if ch.target.path == "translation" else Q)[:, ch.target.node] = out
        paths.add((names[ch.target.node], ch.target.path))
    assert ("Hips", "translation") in paths and ("LeftForeArm", "rotation") in paths
    # forward kinematics of the animated node transforms
    parent = {c: i for i, nd in enumerate(doc.nodes) for c in (nd.children or [])}
    G = np.zeros((n, len(doc.nodes), 3, 3))
    P = np.zeros((n, len(doc.nodes), 3))
    for i in range(len(doc.nodes)):   # parents come first in our node order
        R = Rotation.from_quat(Q[:, i]).as_matrix()
        if i in parent:
            G[:, i] = G[:, parent[i]] @ R
            P[:, i] = P[:, parent[i]] + np.einsum("nij,nj->ni", G[:, parent[i]], T[:, i])
        else:
            G[:, i], P[:, i] = R, T[:, i]
    err = max(np.max(np.linalg.norm(P[:, names.index(r)] - prep.joints_world[:, JOINT_INDEX[o]], axis=1))
              for r, o in RIG_TO_JOINT.items())
    assert err < 1e-3, f"glTF FK error {err * 1000:.4f} mm"
    extras = doc.scenes[0].extras["humanimation"]
    assert np.allclose(extras["R_cam2world"], prep.world.R_cam2world, atol=1e-8)
    assert extras["n_frames"] == n
    # rest pose stands on the floor: the lowest rest tip is at y = 0
    ibm = _gltf_arrays(doc, doc.skins[0].inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    rest_y = -ibm[:, 1, 3]
    assert rest_y.min() == pytest.approx(0.0, abs=1e-6)
    # the stick-figure mesh, skinned as a viewer would (joint matrix @ inverse bind matrix @ vertex),
    # passes through every joint in every 10th frame
    prim = doc.meshes[0].primitives[0]
    verts = _gltf_arrays(doc, prim.attributes.POSITION)
    acc = doc.accessors[prim.attributes.JOINTS_0]
    assert acc.componentType == pygltflib.UNSIGNED_SHORT
    view = doc.bufferViews[acc.bufferView]
    vjoint = np.frombuffer(doc.binary_blob(), "<u2", acc.count * 4, view.byteOffset).reshape(-1, 4)[:, 0]
    assert np.allclose(_gltf_arrays(doc, prim.attributes.WEIGHTS_0), [1, 0, 0, 0])
    skin_joints = np.array(doc.skins[0].joints)
    for f in range(0, n, 10):
        M = np.tile(np.eye(4), (len(skin_joints), 1, 1))
        M[:, :3, :3], M[:, :3, 3] = G[f, skin_joints], P[f, skin_joints]
        skinned = np.einsum("vij,vj->vi", (M @ ibm)[vjoint], np.c_[verts, np.ones(len(verts))])[:, :3]
        for r, o in RIG_TO_JOINT.items():
            d = np.linalg.norm(skinned - prep.joints_world[f, JOINT_INDEX[o]], axis=1).min()
            assert d < 1e-3, (f, r, d)


# ---------------------------------------------------------------- point formats

def _with_gap(kind="walk_line", n=30):
    m = synthetic_motion(kind, n_frames=n).motion
    m.joints_cam[5, JOINT_INDEX["abdomen"]] = np.nan
    return m


@pytest.mark.filterwarnings("ignore:No analog data found")   # the reader notes our (intended) lack of analog data
def test_c3d_read_back_labels_rate_and_millimetres(tmp_path):
    m = _with_gap()
    export_motion(m, "c3d", tmp_path / "m.c3d")
    prep = prepare_motion(m)
    with open(tmp_path / "m.c3d", "rb") as f:
        r = c3d.Reader(f)
        assert [s.strip() for s in r.point_labels] == list(JOINT_NAMES)
        assert r.point_rate == pytest.approx(30.0)
        assert r.get("POINT:UNITS").string_value.strip() == "mm"
        assert r.frame_count == 30
        cam2world = r.get("HUMANIMATION:CAM2WORLD").float_array
        frames = [pts.copy() for _, pts, _ in r.read_frames()]
    assert np.allclose(cam2world, prep.world.cam2world, atol=1e-6)
    pts = np.stack(frames)                                       # (N, 16, 5)
    valid = pts[:, :, 3] >= 0
    assert not valid[5, JOINT_INDEX["abdomen"]] and valid.sum() == 30 * 16 - 1
    expected_mm = prep.joints_world * 1000.0
    assert np.allclose(pts[valid][:, :3], expected_mm[valid], atol=0.01)


def test_trc_parses_back(tmp_path):
    m = _with_gap()
    export_motion(m, "trc", tmp_path / "m.trc")
    prep = prepare_motion(m)
    lines = (tmp_path / "m.trc").read_text().split("\n")
    assert lines[0].split("\t") == ["PathFileType", "4", "(X/Y/Z)", "m.trc"]
    header = dict(zip(lines[1].split("\t"), lines[2].split("\t")))
    assert header == {"DataRate": "30", "CameraRate": "30", "NumFrames": "30", "NumMarkers": "16", "Units": "m",
                      "OrigDataRate": "30", "OrigDataStartFrame": "1", "OrigNumFrames": "30"}
    names = [c for c in lines[3].split("\t")[2:] if c]
    assert names == list(JOINT_NAMES)
    assert lines[4].split("\t")[2:5] == ["X1", "Y1", "Z1"] and lines[4].split("\t")[-1] == "Z16"
    data = np.genfromtxt(tmp_path / "m.trc", delimiter="\t", skip_header=6)
    assert data.shape == (30, 2 + 48)
    assert np.array_equal(data[:, 0], np.arange(1, 31))
    assert np.allclose(data[:, 1], np.arange(30) / 30, atol=1e-6)
    assert np.allclose(data[:, 2:], prep.joints_world.reshape(30, 48), atol=1e-6, equal_nan=True)
    assert np.isnan(data[5, 2 + 3 * JOINT_INDEX["abdomen"]])


def test_csv_rows_units_and_round_trip(tmp_path):
    m = _with_gap()
    export_motion(m, "csv", tmp_path / "m.csv")
    prep = prepare_motion(m)
    with open(tmp_path / "m.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["frame", "time_s", "joint", "x_world_m", "y_world_m", "z_world_m",
                             "x_cam_m", "y_cam_m", "z_cam_m"]
    assert len(rows) == 30 * 16
    row = rows[7 * 16 + JOINT_INDEX["left_knee"]]
    assert row["frame"] == "7" and row["joint"] == "left_knee" and float(row["time_s"]) == pytest.approx(7 / 30)
    assert [float(row[c]) for c in ("x_world_m", "y_world_m", "z_world_m")] == pytest.approx(
        prep.joints_world[7, JOINT_INDEX["left_knee"]], abs=1e-6)
    assert [float(row[c]) for c in ("x_cam_m", "y_cam_m", "z_cam_m")] == pytest.approx(
        m.joints_cam[7, JOINT_INDEX["left_knee"]], abs=1e-6)
    gap = rows[5 * 16 + JOINT_INDEX["abdomen"]]
    assert gap["x_world_m"] == "" and gap["z_cam_m"] == ""


def test_npz_round_trip(tmp_path):
    m = _with_gap()
    export_motion(m, "npz", tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz") as z:
        assert list(z["joint_names"]) == list(JOINT_NAMES)
        assert float(z["fps"]) == 30.0
        assert np.array_equal(z["joints_cam"], m.joints_cam, equal_nan=True)
        h = np.concatenate([z["joints_cam"], np.ones((30, 16, 1))], axis=2)
        assert np.allclose((h @ z["cam2world"].T)[..., :3], z["joints_world"], equal_nan=True)
        assert np.isnan(z["joints_world"][5, JOINT_INDEX["abdomen"]]).all()
        assert str(z["up_method"]) in ("plane", "line", "camera")


# ---------------------------------------------------------------- errors and atomic writes

def test_unknown_format_and_mismatched_suffix(walk, tmp_path):
    msg = r"unknown export format 'fbx' \(choose one of bvh, gltf, c3d, trc, csv, npz\)"
    with pytest.raises(InputError, match=msg):
        export_motion(walk.motion, "fbx", tmp_path / "a.fbx")
    with pytest.raises(InputError, match="the suffix .bvh is for bvh, but the format is c3d"):
        export_motion(walk.motion, "c3d", tmp_path / "a.bvh")
    with pytest.raises(InputError, match="binary; name the file with .glb"):
        export_motion(walk.motion, "gltf", tmp_path / "a.gltf")
    assert list(tmp_path.iterdir()) == []


def test_existing_output_needs_force(walk, tmp_path):
    out = tmp_path / "a.csv"
    out.write_text("keep me")
    with pytest.raises(InputError, match="already exists"):
        export_motion(walk.motion, "csv", out)
    assert out.read_text() == "keep me"
    export_motion(walk.motion, "csv", out, force=True)
    assert out.read_text().startswith("frame,time_s,joint")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]


def test_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "x.bvh"
    with pytest.raises(RuntimeError):
        with atomic_output(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("disk full")
    assert list(tmp_path.iterdir()) == []   # no x.bvh, no temporary file
    with atomic_output(tmp_path / "new" / "x.bvh") as tmp:   # missing folders are created
        tmp.write_text("done")
    assert (tmp_path / "new" / "x.bvh").read_text() == "done"
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="is a file"):
        with atomic_output(tmp_path / "file" / "x.bvh"):
            pass


def test_joint_missing_everywhere(tmp_path):
    m = synthetic_motion("walk_arc", n_frames=20).motion
    m.joints_cam[:, JOINT_INDEX["right_wrist"]] = np.nan
    with pytest.raises(InputError, match="joint right_wrist is missing in every frame"):
        export_motion(m, "bvh", tmp_path / "a.bvh")
    assert not (tmp_path / "a.bvh").exists()
    export_motion(m, "csv", tmp_path / "a.csv")   # point formats keep the gap
    assert (tmp_path / "a.csv").exists()


def test_bad_fps_and_empty_motion(walk, tmp_path):
    m = synthetic_motion("walk_arc", n_frames=10).motion
    m.fps = 0.0
    with pytest.raises(InputError, match="fps must be a positive number"):
        export_motion(m, "npz", tmp_path / "a.npz")
    m.fps, m.joints_cam = 30.0, np.zeros((0, 16, 3))
    with pytest.raises(InputError, match="no frames"):
        export_motion(m, "npz", tmp_path / "a.npz")


# ---------------------------------------------------------------- command line

class _Run:
    def __init__(self, code, out, err):
        self.returncode, self.stdout, self.stderr = code, out, err


@pytest.fixture
def cli(capsys):
    """Run ``humanimation export ...`` in-process through the real command line."""
    from humanimation.cli import main

    def run(*args):
        code = main(["export", *map(str, args)])
        out, err = capsys.readouterr()
        return _Run(code, out, err)
    return run


def test_cli_exports_every_format_and_reports_errors(walk, tmp_path, cli):
    mfile = tmp_path / "m.json"
    save_motion(mfile, walk.motion)
    for fmt, suffixes in FORMATS.items():
        out = tmp_path / f"m{suffixes[0]}"
        r = cli(mfile, "--format", fmt, "-o", out)
        assert r.returncode == 0, r.stderr
        assert out.exists() and r.stdout.startswith(f"wrote {out}: {fmt}, 90 frames at 30 fps")
    r = cli(mfile, "--format", "bvh", "-o", tmp_path / "m.bvh")
    assert r.returncode == 1
    assert r.stderr.strip() == f"Error: {tmp_path / 'm.bvh'} already exists (use --force to overwrite)"
    assert cli(mfile, "--format", "bvh", "-o", tmp_path / "m.bvh", "--force").returncode == 0
    r = cli(tmp_path / "none.json", "--format", "bvh", "-o", tmp_path / "n.bvh")
    assert r.returncode == 1 and r.stderr.strip() == f"Error: motion file {tmp_path / 'none.json'} does not exist"
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    r = cli(bad, "--format", "bvh", "-o", tmp_path / "n.bvh")
    assert r.returncode == 1 and r.stderr.startswith(f"Error: motion file {bad} is not valid JSON")
    r = cli(mfile, "--format", "fbx", "-o", tmp_path / "n.fbx")
    assert r.returncode == 1 and r.stderr.strip() == ("Error: unknown export format 'fbx' "
                                                      "(choose one of bvh, gltf, c3d, trc, csv, npz)")
    assert not (tmp_path / "n.bvh").exists() and not (tmp_path / "n.fbx").exists()


def test_cli_takes_the_format_from_the_file_ending(walk, tmp_path, cli):
    mfile = tmp_path / "m.json"
    save_motion(mfile, walk.motion)
    for fmt, suffixes in FORMATS.items():
        out = tmp_path / f"auto{suffixes[0]}"
        r = cli(mfile, "-o", out)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith(f"wrote {out}: {fmt}, 90 frames")
    r = cli(mfile, "-o", tmp_path / "m.txt")
    assert r.returncode == 1 and r.stderr.startswith(f"Error: cannot tell the format of {tmp_path / 'm.txt'} "
                                                     "from its ending .txt; give --format")
    r = cli(mfile, "--format", "bvh")                  # a command line that does not parse: 1, not argparse's 2
    assert r.returncode == 1
    assert r.stderr.startswith("Error: the following arguments are required: -o/--output\nusage: humanimation export")
    assert not (tmp_path / "m.txt").exists()


def test_cli_help_has_an_example():
    r = subprocess.run([sys.executable, "-m", "humanimation", "export", "--help"], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=ROOT, timeout=60)
    assert r.returncode == 0 and "Example: humanimation export" in r.stdout


# ---------------------------------------------------------------- invariance and real motion capture

@settings(max_examples=8, deadline=None)
@given(rotvec=arrays(np.float64, 3, elements=st.floats(-1.0, 1.0)),
       shift=arrays(np.float64, 3, elements=st.floats(-2.0, 2.0)))
def test_world_joints_do_not_depend_on_where_the_camera_was(walk, rotvec, shift):
    # Moving the camera rigidly changes joints_cam but not the world the feet define.
    R = Rotation.from_rotvec(rotvec).as_matrix()
    m = walk.motion
    moved = type(m)(m.joints_cam @ R.T + shift, m.fps, m.camera, m.method, dict(m.bone_lengths_m))
    a, b = prepare_motion(m), prepare_motion(moved)
    assert a.world.up_method == b.world.up_method == "plane"
    assert np.allclose(a.joints_world, b.joints_world, atol=1e-6)
    assert b.rig.fk_error_max_m < 1e-9


def test_real_mocap_walk_exports_within_its_bone_length_changes(tmp_path):
    mocap = pytest.importorskip("humanimation.mocap")
    clip = mocap.synthetic.shared_data_dir(ROOT) / "mocap" / "cmu_02_01_walk.bvh"
    J, fps = mocap.load_clip(clip)
    case = mocap.synthesize(J[:240], fps, yaw_deg=30.0)
    from humanimation.io import Motion
    from humanimation.skeleton import bone_lengths_from_joints
    m = Motion(case.joints_cam, fps, case.camera, "mocap", bone_lengths_from_joints(case.joints_cam))
    result = export_motion(m, "bvh", tmp_path / "cmu.bvh")
    prep = prepare_motion(m)
    assert _angle_deg(prep.world.R_cam2world[1], case.world2cam_R @ [0.0, 1.0, 0.0]) < 2.0
    pos = _bvh_positions(tmp_path / "cmu.bvh", 240)
    err = np.stack([np.linalg.norm(pos[r] - prep.joints_world[:, JOINT_INDEX[o]], axis=1)
                    for r, o in RIG_TO_JOINT.items()])
    # the mapped CMU spine bends (chest-abdomen changes by ~2 mm): the rig is rigid, so
    # its error is bounded by that change, and on average far below it
    assert err.max() <= result.bone_deviation_max_m + 1e-4
    assert err.mean() < 1e-3


def test_a_bone_that_changes_length_moves_only_its_own_end(tmp_path):
    # A reconstruction's bone lengths are soft: lengthen the right upper arm by 3 cm in
    # frames 10-19 (elbow and wrist pushed along it). A rigid rig cannot follow; the error
    # must stay at that bone's end instead of spreading down the chain or to other limbs.
    m = synthetic_motion("walk_arc", n_frames=30).motion
    J = m.joints_cam
    rs, re_, rw = (JOINT_INDEX[n] for n in ("right_shoulder", "right_elbow", "right_wrist"))
    d = J[10:20, re_] - J[10:20, rs]
    push = 0.03 * d / np.linalg.norm(d, axis=1, keepdims=True)
    J[10:20, re_] += push
    J[10:20, rw] += push
    prep = prepare_motion(m)
    rm = prep.rig
    from humanimation.export.rig import forward_kinematics, rig_points
    err = np.linalg.norm(forward_kinematics(rm.local_R, rm.root_m, rm.rest.offsets_m)
                         - rig_points(prep.joints_world), axis=-1)        # (N, J)
    col = {name: RIG_NAMES.index(name) for name in ("RightForeArm", "RightHand")}
    assert np.allclose(err[10:20, col["RightForeArm"]], 0.03, atol=1e-9)      # the elbow: exactly the change
    assert np.all(err[10:20, col["RightHand"]] < 0.03)                      # the wrist: less
    others = np.delete(err, list(col.values()), axis=1)
    assert others.max() < 1e-9 and np.delete(err, np.arange(10, 20), axis=0).max() < 1e-9
    assert rm.bone_deviation_max_m == pytest.approx(0.03, abs=1e-9)
