"""Motion capture in front of a virtual camera: exact 3D truth and the 2D tracks it gives.

Placement (docs/mocap.md): the mocap world is Y up.  The camera is level
(horizontal optical axis, image rows along -Y), at the clip's mean chest
height, ``distance_m`` horizontally from the clip's mean abdomen position.
At ``yaw_deg = 0`` it looks at the subject's front at the first frame: the
facing direction is ``f = cross(l, Y)`` with ``l`` the horizontal part of
``(left_shoulder - right_shoulder) + (left_hip - right_hip)``.  ``yaw_deg``
turns the camera about the vertical axis through that centre, right-handed
about +Y (counter-clockwise seen from above).

Convention pin: the camera centre is ``target + d * (cos(yaw) f + sin(yaw) s)``
with ``s = cross(Y, f)`` the subject's left, so ``yaw_deg = 90`` puts the
camera on the subject's left side, looking at their left profile; at
``yaw_deg = 0`` the subject's left shoulder appears on the image's right.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..camera import Camera
from ..errors import InputError
from ..io import Tracks
from ..skeleton import JOINT_INDEX, MIRROR_OF, NUM_JOINTS, Skeleton, bone_lengths_from_joints
from .asf import read_asf_amc
from .bvh import read_bvh
from .rigs import MappedClip, map_clip

#: The shared BVH clips, relative to the shared data folder (:func:`shared_data_dir`).
SHARED_CLIPS: tuple[str, ...] = (
    "mocap/cmu_02_01_walk.bvh",
    "mocap/cmu_05_06_dance.bvh",
    "mocap/cmu_01_01_jump_hops_assimp.bvh",
    "mocap/cmu_131_01_walk_mj_style.bvh",
)

#: Environment variable that overrides where the shared data folder is.
SHARED_DATA_ENV = "HUMANIMATION_SHARED_DATA"

#: No joint may come closer than this to the camera plane (z-depth, metres);
#: the camera is pushed back along its axis until none does.
MIN_DEPTH_M = 0.5
#: Glitches (``synthesize(glitch_frac=...)``): each lasts this many frames (inclusive range) ...
GLITCH_FRAMES = (1, 3)
#: ... and is, at even odds, a left/right swap (the point marked on its mirror joint; joints
#: without one always take the offset) or an offset of this many pixels in a random direction.
GLITCH_OFFSET_PX = (40.0, 150.0)
#: Left/right swaps of a whole limb (``synthesize(swap_frac=...)``): the elbow and wrist, or the
#: knee and ankle, of the two sides exchange their labels for this many frames (inclusive range).
SWAP_FRAMES = (5, 60)
SWAP_LIMBS = (("elbow", "wrist"), ("knee", "ankle"))

_UP = np.array([0.0, 1.0, 0.0])


def shared_data_dir(project_root=None) -> Path:
    """The shared data folder (``../shared/data`` beside the project).

    Looked for, in order: ``$HUMANIMATION_SHARED_DATA``; ``project_root/../shared/data``
    when ``project_root`` is given; else ``../shared/data`` from the current
    directory and from the source tree this package was imported from.

    Raises
    ------
    InputError
        None of them exists (the message lists where it looked).
    """
    env = os.environ.get(SHARED_DATA_ENV)
    if env:
        p = Path(env)
        if not p.is_dir():
            raise InputError(f"{SHARED_DATA_ENV}={env} is not a folder")
        return p
    roots = [Path(project_root)] if project_root is not None else [
        Path.cwd(), Path(__file__).resolve().parents[2]]
    candidates = [r / ".." / "shared" / "data" for r in roots]
    for c in candidates:
        if c.is_dir():
            return c.resolve()
    raise InputError("shared data folder not found; looked in "
                     + ", ".join(str(c) for c in candidates) + f" (set {SHARED_DATA_ENV} to its path)")


def shared_clip_paths(project_root=None) -> list[Path]:
    """Absolute paths of :data:`SHARED_CLIPS`."""
    root = shared_data_dir(project_root)
    return [root / c for c in SHARED_CLIPS]


def load_mapped_clip(path, *, frames=None, asf_path=None) -> MappedClip:
    """A mocap file's motion on the 16 canonical joints, in metres, with the
    rig and unit used.

    ``.amc`` files are read with their ASF skeleton (``asf_path``, or found
    beside them by :func:`~humanimation.mocap.asf.find_asf`) in the ASF's
    declared unit; anything else is read as BVH (a file that does not start
    with HIERARCHY is refused with a message saying so).
    """
    p = Path(path)
    if p.suffix.lower() == ".asf":
        raise InputError(f"{p} is an ASF skeleton without motion: give its .amc motion file")
    if p.suffix.lower() == ".amc":
        clip = read_asf_amc(p, asf_path)
        unit_m, unit_name = clip.skeleton.unit_m, f"ASF unit (1/{clip.skeleton.length_unit:g} inch)"
    else:
        clip = read_bvh(p)
        unit_m, unit_name = None, "given"
    if clip.n_frames == 0:
        raise InputError(f"{p} has no frames of motion")
    return map_clip(clip, unit_m=unit_m, unit_name=unit_name, frames=frames)


def load_clip(path, *, frames=None, asf_path=None) -> tuple[np.ndarray, float]:
    """Read a mocap clip (BVH, or AMC with its ASF: :func:`load_mapped_clip`).

    Returns
    -------
    joints_world : array, shape (N, 16, 3), metres, the file's world frame (Y up)
    fps : frames per second
    """
    m = load_mapped_clip(path, frames=frames, asf_path=asf_path)
    return m.joints_world, m.fps


@dataclass
class SyntheticCase:
    """A clip seen by a virtual camera.

    Attributes
    ----------
    tracks : the 2D input: ``uv`` (N, 16, 2) pixels, NaN where removed;
        ``confidence`` (N, 16) 1 for present, 0 for removed
    camera : pinhole, no distortion, principal point at the image centre
    joints_cam : array, shape (N, 16, 3), metres, camera frame (OpenCV): the truth
    uv_true : array, shape (N, 16, 2), pixels: exact projections of ``joints_cam``
    skeleton : the clip's median bone lengths
    world2cam_R : array, shape (3, 3): ``joints_cam = joints_world @ R.T + t``
    world2cam_t : array, shape (3,), metres
    cam_center_world : array, shape (3,), metres, world frame
    target_world : array, shape (3,), metres: the point the camera looks at
        (mean abdomen x, z; mean chest height)
    facing_world : array, shape (3,), unit, horizontal: the subject's facing at ``facing_frame``
    facing_frame : the first frame with a usable left-right direction (normally 0)
    yaw_deg : camera yaw about the vertical axis through the target, degrees
    distance_m : distance from target to camera centre actually used
        (horizontal for a level camera)
    pushed_back_m : how far the camera was moved back so that every joint is
        at least :data:`MIN_DEPTH_M` deep (0 when not needed)
    in_image : array, shape (N, 16), bool: the exact projection falls inside
        the image (pixel centres -0.5 .. W-0.5, -0.5 .. H-0.5).  Points outside
        are still given in ``tracks``; a caller who wants them unseen removes them.
    pitch_deg : how far the camera looks down at the target, degrees (0 = level)
    glitched : array, shape (N, 16), bool: the points ``synthesize(glitch_frac=...)`` made
        glitches (all False without)
    swapped : array, shape (N, 16), bool: the points ``synthesize(swap_frac=...)`` gave the
        mirror joint's label (all False without)
    """

    tracks: Tracks
    camera: Camera
    joints_cam: np.ndarray
    uv_true: np.ndarray
    skeleton: Skeleton
    world2cam_R: np.ndarray
    world2cam_t: np.ndarray
    cam_center_world: np.ndarray
    target_world: np.ndarray
    facing_world: np.ndarray
    facing_frame: int
    yaw_deg: float
    distance_m: float
    pushed_back_m: float
    in_image: np.ndarray
    pitch_deg: float = 0.0
    glitched: np.ndarray | None = None
    swapped: np.ndarray | None = None

    def placement(self) -> dict:
        """The camera placement as JSON-ready numbers."""
        return {
            "world2cam_R": self.world2cam_R.tolist(), "world2cam_t_m": self.world2cam_t.tolist(),
            "cam_center_world_m": self.cam_center_world.tolist(), "target_world_m": self.target_world.tolist(),
            "facing_world": self.facing_world.tolist(), "facing_frame": self.facing_frame,
            "yaw_deg": self.yaw_deg, "pitch_deg": self.pitch_deg, "distance_m": self.distance_m, "pushed_back_m": self.pushed_back_m,
            "points_outside_image": int(np.size(self.in_image) - np.count_nonzero(self.in_image)),
        }


def _real(value) -> bool:
    """Whether ``value`` is a finite real number (not a bool, not a string)."""
    return not isinstance(value, bool) and isinstance(value, (int, float, np.number)) and bool(np.isfinite(value))


def _positive(name, value):
    if not _real(value) or value <= 0:
        raise InputError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def facing_direction(joints_world: np.ndarray) -> tuple[np.ndarray, int]:
    """The subject's horizontal facing direction at the first usable frame.

    Parameters
    ----------
    joints_world : array, shape (N, 16, 3), metres, Y up

    Returns
    -------
    (facing, frame) : unit vector, shape (3,), horizontal; the frame it was
        taken from: the first whose horizontal left-right vector
        (shoulders plus hips) is at least 5 cm long.
    """
    J = JOINT_INDEX
    lr = (joints_world[:, J["left_shoulder"]] - joints_world[:, J["right_shoulder"]]
          + joints_world[:, J["left_hip"]] - joints_world[:, J["right_hip"]])
    lr[:, 1] = 0.0
    norms = np.linalg.norm(lr, axis=-1)
    ok = np.flatnonzero(norms >= 0.05)
    if ok.size == 0:
        raise InputError("cannot tell which way the subject faces: shoulders and hips are never "
                         "level enough (their horizontal left-right span stays under 5 cm)")
    t = int(ok[0])
    f = np.cross(lr[t] / norms[t], _UP)
    return f / np.linalg.norm(f), t


def _add_glitches(uv: np.ndarray, frac: float, rng: np.random.Generator) -> np.ndarray:
    """Glitches into ``uv`` (N, 16, 2) pixels, in place (see :func:`synthesize`); returns
    the (N, 16) mask of the points changed."""
    clean = uv.copy()
    N = len(uv)
    glitched = np.zeros(uv.shape[:2], dtype=bool)
    for t, j in np.argwhere(rng.random(uv.shape[:2]) < frac):
        span = slice(t, min(N, t + int(rng.integers(GLITCH_FRAMES[0], GLITCH_FRAMES[1] + 1))))
        if j in MIRROR_OF and rng.random() < 0.5:
            uv[span, j] = clean[span, MIRROR_OF[j]]
        else:
            angle = rng.uniform(0.0, 2 * np.pi)
            uv[span, j] = clean[span, j] + rng.uniform(*GLITCH_OFFSET_PX) * np.array([np.cos(angle), np.sin(angle)])
        glitched[span, j] = True
    return glitched


def _add_swaps(uv: np.ndarray, frac: float, rng: np.random.Generator) -> np.ndarray:
    """Left/right swaps of whole limbs into ``uv`` (N, 16, 2) pixels, in place (see
    :func:`synthesize`); returns the (N, 16) mask of the points that carry the other side's label."""
    N = len(uv)
    swapped = np.zeros(uv.shape[:2], dtype=bool)
    for limb in SWAP_LIMBS:
        state = np.zeros(N, dtype=bool)
        for t in np.flatnonzero(rng.random(N) < frac):
            state[t:t + int(rng.integers(SWAP_FRAMES[0], SWAP_FRAMES[1] + 1))] = True
        for part in limb:
            r, l = JOINT_INDEX["right_" + part], JOINT_INDEX["left_" + part]
            uv[state, r], uv[state, l] = uv[state, l], uv[state, r]
            swapped[state, r] = swapped[state, l] = True
    return swapped


def synthesize(joints_world, fps, *, yaw_deg=0.0, pitch_deg=0.0, distance_m=4.5, focal_px=1000.0, image_size=(1280, 720),
               noise_px=0.0, missing_frac=0.0, glitch_frac=0.0, swap_frac=0.0, rng=None) -> SyntheticCase:
    """Put a mocap clip in front of a virtual camera and make its 2D tracks.

    Parameters
    ----------
    joints_world : array, shape (N, 16, 3), metres, world frame with Y up
    fps : frames per second (> 0)
    yaw_deg : camera yaw about the vertical axis through the subject, degrees
        (module docstring: 90 = the subject's left side)
    pitch_deg : camera elevation, degrees: the camera is raised on a sphere
        about the target and looks down at it by this angle (0 = level, the
        image's v axis along the world's down; lab and surveillance cameras
        look down 10-30 degrees)
    distance_m : camera distance from the target (the mean abdomen position at chest height;
        horizontal when ``pitch_deg`` is 0)
    focal_px : focal length, pixels (fx = fy)
    image_size : (width, height), pixels; the principal point is at the centre
    noise_px : standard deviation of Gaussian noise added to each pixel coordinate
    missing_frac : fraction of the N x 16 points removed at random (NaN, confidence 0)
    glitch_frac : fraction of the N x 16 points where a glitch starts, as a detector makes
        them (:data:`GLITCH_FRAMES`, :data:`GLITCH_OFFSET_PX`); recorded in ``glitched``
    swap_frac : for each limb (arms, legs: :data:`SWAP_LIMBS`), the fraction of frames where a
        left/right swap of that limb starts (:data:`SWAP_FRAMES` long); recorded in ``swapped``
    rng : seed or Generator, normalised with ``np.random.default_rng``

    Returns
    -------
    SyntheticCase
    """
    X = np.asarray(joints_world, dtype=float)
    if X.ndim != 3 or X.shape[1:] != (NUM_JOINTS, 3) or X.shape[0] == 0:
        raise InputError(f"joints_world must have shape (N, {NUM_JOINTS}, 3) with N >= 1, got {X.shape}")
    if not np.all(np.isfinite(X)):
        t, j = np.argwhere(~np.all(np.isfinite(X), axis=-1))[0]
        raise InputError(f"joints_world is not finite at frame {t}, joint {j}")
    fps = _positive("fps", fps)
    distance_m = _positive("distance_m", distance_m)
    focal_px = _positive("focal_px", focal_px)
    if not _real(yaw_deg):
        raise InputError(f"yaw_deg must be a finite number of degrees, got {yaw_deg!r}")
    if not _real(pitch_deg) or abs(pitch_deg) >= 80:
        raise InputError(f"pitch_deg must be a number of degrees between -80 and 80, got {pitch_deg!r}")
    if not _real(noise_px) or noise_px < 0:
        raise InputError(f"noise_px must be a non-negative number of pixels, got {noise_px!r}")
    if not _real(missing_frac) or not 0 <= missing_frac <= 1:
        raise InputError(f"missing_frac must be a fraction between 0 and 1, got {missing_frac!r}")
    if not _real(glitch_frac) or not 0 <= glitch_frac <= 1:
        raise InputError(f"glitch_frac must be a fraction between 0 and 1, got {glitch_frac!r}")
    if not _real(swap_frac) or not 0 <= swap_frac <= 1:
        raise InputError(f"swap_frac must be a fraction between 0 and 1, got {swap_frac!r}")
    try:
        w, h = (int(v) for v in image_size)
    except (TypeError, ValueError):
        raise InputError(f"image_size must be (width, height) in pixels, got {image_size!r}") from None
    if w <= 0 or h <= 0:
        raise InputError(f"image_size must be positive, got {image_size!r}")
    rng = np.random.default_rng(rng)

    J = JOINT_INDEX
    facing, facing_frame = facing_direction(X)
    left = np.cross(_UP, facing)
    target = np.array([X[:, J["abdomen"], 0].mean(), X[:, J["chest"], 1].mean(), X[:, J["abdomen"], 2].mean()])
    yaw = np.radians(float(yaw_deg))
    pitch = np.radians(float(pitch_deg))
    out_dir = np.cos(yaw) * facing + np.sin(yaw) * left   # target -> camera, horizontal unit
    out_dir = np.cos(pitch) * out_dir + np.sin(pitch) * _UP  # raised by the pitch
    z_cam = -out_dir
    y_cam = -_UP - np.dot(-_UP, z_cam) * z_cam             # image down: world down, orthogonal to the axis
    y_cam = y_cam / np.linalg.norm(y_cam)
    x_cam = np.cross(y_cam, z_cam)
    R = np.stack([x_cam, y_cam, z_cam])                   # rows: camera axes in world
    center = target + distance_m * out_dir
    depth = (X - center) @ z_cam
    pushed = max(0.0, MIN_DEPTH_M - float(depth.min()))
    center = center + pushed * out_dir                    # moving back along the axis adds to every depth
    t = -R @ center
    joints_cam = X @ R.T + t

    camera = Camera.from_focal(focal_px, (w, h))
    uv_true = camera.project(joints_cam)
    uv = uv_true.copy()
    if noise_px > 0:
        uv += rng.normal(0.0, noise_px, size=uv.shape)
    glitched = _add_glitches(uv, float(glitch_frac), rng) if glitch_frac > 0 else np.zeros(uv.shape[:2], bool)
    swapped = _add_swaps(uv, float(swap_frac), rng) if swap_frac > 0 else np.zeros(uv.shape[:2], bool)
    confidence = np.ones(uv.shape[:2])
    n_missing = int(round(float(missing_frac) * confidence.size))
    if n_missing:
        gone = rng.choice(confidence.size, size=n_missing, replace=False)
        confidence.flat[gone] = 0.0
        uv.reshape(-1, 2)[gone] = np.nan

    return SyntheticCase(
        tracks=Tracks(uv, (w, h), fps, confidence), camera=camera, joints_cam=joints_cam, uv_true=uv_true,
        skeleton=Skeleton(bone_lengths_from_joints(X)), world2cam_R=R, world2cam_t=t,
        cam_center_world=center, target_world=target, facing_world=facing, facing_frame=facing_frame,
        yaw_deg=float(yaw_deg), distance_m=distance_m + pushed, pushed_back_m=pushed,
        in_image=((uv_true[..., 0] >= -0.5) & (uv_true[..., 0] <= w - 0.5)
                  & (uv_true[..., 1] >= -0.5) & (uv_true[..., 1] <= h - 0.5)),
        pitch_deg=float(pitch_deg), glitched=glitched, swapped=swapped,
    )
