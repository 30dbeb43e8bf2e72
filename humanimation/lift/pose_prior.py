"""A pose prior learned from motion capture: how likely a bone's direction is
in the body's frame.

For each limb and the spine and neck, the unit direction of the bone
(parent joint -> joint) in a body frame of :mod:`.limits` -- the trunk frame
for the arms, spine and neck, the pelvis frame for the legs -- and, for the
second bone of a limb (forearm, shank), that of the bone above it too: one
density for the pair.  Left bones are mirrored onto the right (their
``right`` coordinate negated), so both sides share one table.  The density
is a Gaussian kernel estimate over every direction of the training frames
(bandwidth ``BANDWIDTH`` on the unit vectors' coordinates).  A candidate's
cost is ``-WEIGHT x log p``: of its bone alone (upper arm, thigh, spine,
neck), or, charged on the lower joint, of the pair (upper arm + forearm,
thigh + shank: the upper joint then costs nothing, and the choices, which
add up a group's joints, see the pair's density once); floored at the
density ``FLOOR`` so that one odd pose costs at most ``-WEIGHT log FLOOR``.

The log density is tabulated on a grid of each direction's two angles about
the body's right axis (:func:`angles`: elevation toward ``right``, azimuth
from ``down`` toward ``forward`` -- hanging and swinging limbs sit far from
the grid's poles), ``GRID_DEG`` apart for one bone and ``PAIR_GRID_DEG`` for
a pair (a 4-D table), and read by (multi)linear interpolation: evaluating the
kernel sum itself at every candidate made the whole method 3x slower (113
against 334 frames/s at 10 000 frames).

The tables ship in ``humanimation/data/pose_prior/pose_prior.npz``, built by
:func:`build` from the three CMU clips of ``shared/data/mocap/asfamc/``
(charleston, lambada, zombie walk: 4 244 frames at 120 fps, every 4th taken)
-- none of the four clips ``benchmarks/reconstruct.py`` measures on
(``python -m humanimation.lift.pose_prior OUT.npz`` rebuilds it; its README
carries CMU's acknowledgement).  It adds to the hand-written joint limits
and posture prior of :mod:`.limits` in the ``global`` and ``sequence``
methods' choices; the ``seed`` method does not use it.

Measured (benchmarks/reconstruct.py, the 4 shared BVH clips x yaw 0 / 60,
mean root-relative MPJPE of the 8 cases, mm, without / with; side = the
fraction of joint-frames on the wrong side of their parent): exact 2D exact
lengths 28.2 / 27.4 (worst 84.7 / 74.8, side 0.070 / 0.057); 2 px exact
lengths 43.4 / 40.7 (side 0.165 / 0.129); 5 px 62.8 / 64.1 (worse); height
only 2 px 58.7 / 57.8 (side 0.190 / 0.156), noise seed 1 59.9 / 58.1; no
camera 59.0 / 58.3; 20 % missing 63.5 / 62.5; camera 20 deg down, 2 px, exact
lengths 39.7 / 40.4, height only 83.5 / 85.7 (worse).  benchmarks/track.py's
2D reference lifted with the height: cam01 100.2 / 108.4, cam02 129.0 / 131.1
(worse) -- numbers that move by 15 mm with small changes of the tables: with
a random 1 500 of the directions per kind (and a head table) cam01 gave 93.4.
With a head table (see ``_SPEC``) 5 px gives 61.3 and 20 deg down 38.3, the
synthetic heads being the same rigs' skull bases as the training's.  Kernel
sums evaluated directly (no grid, 1 500 directions): 2 px exact lengths 40.2;
bandwidth 0.1 / 0.25: 41.0 / 41.3; weight 0.25 / 1 / 2: 41.9 / 46.7 / 45.4.
Weight 0.75 with the hips' directions added: height only 56.3, exact lengths
2 px 40.2, but the 2D reference lifted 108.5 / 144.1 (with the 1 500-direction
tables): the rigs' own habits start to show.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.ndimage import map_coordinates

from ..skeleton import JOINT_INDEX as J
from ..skeleton import JOINT_NAMES, PARENTS
from .limits import pelvis_frame, trunk_frame

#: Kernel bandwidth, in the units of the unit vectors' coordinates.
BANDWIDTH = 0.15
#: Weight of -log p in the choices' dimensionless costs.
WEIGHT = 0.5
#: Density floor (relative to a kernel's peak): the most one bone can cost is -WEIGHT log FLOOR.
FLOOR = 1e-6
#: Grid spacing of the tables, degrees: one bone's direction / a pair's.
GRID_DEG = 5.0
PAIR_GRID_DEG = 15.0

PRIOR_PATH = Path(__file__).resolve().parents[1] / "data" / "pose_prior" / "pose_prior.npz"

#: joint -> (body frame, the joint whose bone is the one above, or None)
#: (No head: where its centre sits depends on who marks it -- the CMU rigs' skull
#: base, a detector's head centre 34 degrees further forward -- and a table
#: learned from the rigs charged the Pose2Sim clip's true heads 4 per frame; the
#: hand-written cone of :mod:`.limits` covers both.  Measured with / without the
#: head's table: the 2D reference lifted, cam02 138.4 / 131.1 mm, cam01 93.4 /
#: 93.4; benchmarks/reconstruct.py 2 px, height only 57.8 / 57.8, exact lengths
#: 41.1 / 41.3.)
_SPEC: dict[int, tuple[str, int | None]] = {J["abdomen"]: ("trunk", None), J["neck"]: ("trunk", None)}
for _s in ("right", "left"):
    _SPEC[J[f"{_s}_elbow"]] = ("trunk", None)
    _SPEC[J[f"{_s}_wrist"]] = ("trunk", J[f"{_s}_elbow"])
    _SPEC[J[f"{_s}_knee"]] = ("pelvis", None)
    _SPEC[J[f"{_s}_ankle"]] = ("pelvis", J[f"{_s}_knee"])


def kind(joint: int) -> str:
    """The table a joint's bone uses: its name without the side ("wrist", "neck")."""
    return JOINT_NAMES[joint].replace("right_", "").replace("left_", "")


def _coords(d: np.ndarray, frame, mirror: bool) -> np.ndarray:
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    c = np.stack([np.einsum("...i,...i->...", d, axis) for axis in frame], axis=-1)
    if mirror:
        c[..., 0] = -c[..., 0]
    return c


def features(joint: int, cand_cam: np.ndarray, joints_cam: np.ndarray) -> np.ndarray:
    """Direction features of candidate positions of ``joint``.

    cand_cam : (..., 3) metres, camera frame; joints_cam : (..., 16, 3) metres
    with the body frame's joints, the parent and the upper bone placed.
    Returns (..., 3) -- the bone's unit direction as (right, up, forward) in
    the body frame, mirrored for left joints -- or (..., 6) with the upper
    bone's first when the joint has one.  NaN where undefined.
    """
    which, upper = _SPEC[joint]
    frame = trunk_frame(joints_cam) if which == "trunk" else pelvis_frame(joints_cam)
    mirror = JOINT_NAMES[joint].startswith("left_")
    c = _coords(cand_cam - joints_cam[..., PARENTS[joint], :], frame, mirror)
    if upper is None:
        return c
    cu = _coords(joints_cam[..., upper, :] - joints_cam[..., PARENTS[upper], :], frame, mirror)
    cu, c = np.broadcast_arrays(cu, c)
    return np.concatenate([cu, c], axis=-1)


def angles(c: np.ndarray) -> np.ndarray:
    """(..., 2) radians (elevation toward +right in [-pi/2, pi/2], azimuth from
    down toward forward in [-pi, pi)) of unit (right, up, forward) coordinates (..., 3)."""
    el = np.arcsin(np.clip(c[..., 0], -1.0, 1.0))
    az = np.arctan2(c[..., 2], -c[..., 1])
    return np.stack([el, az], axis=-1)


def _grid_axes(step_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centre elevations and azimuths, radians."""
    d = np.radians(step_deg)
    el = -np.pi / 2 + d * (np.arange(int(round(180 / step_deg))) + 0.5)
    az = -np.pi + d * (np.arange(int(round(360 / step_deg))) + 0.5)
    return el, az


def _unit_from_angles(el: np.ndarray, az: np.ndarray) -> np.ndarray:
    """Inverse of :func:`angles`: (..., 3) unit (right, up, forward)."""
    return np.stack([np.sin(el), -np.cos(el) * np.cos(az), np.cos(el) * np.sin(az)], axis=-1)


def _kernel_log_density(F: np.ndarray, S: np.ndarray) -> np.ndarray:
    """log of the mean Gaussian kernel (peak 1) at features F (P, D) over samples S (M, D), in chunks."""
    out = np.empty(len(F))
    for i in range(0, len(F), 4096):
        # |x - s|^2 = |x|^2 + |s|^2 - 2 x.s, with |x|^2 = |s|^2 = D / 3 for D/3 unit vectors
        d2 = np.maximum(2.0 * (F.shape[1] / 3) - 2.0 * (F[i:i + 4096] @ S.T), 0.0)
        out[i:i + 4096] = np.log(np.mean(np.exp(-d2 / (2 * BANDWIDTH ** 2)), axis=1) + FLOOR)
    return out


def build(joints_world: list[np.ndarray]) -> dict[str, np.ndarray]:
    """The prior's tables from motion capture.

    joints_world : list of (N, 16, 3) metres, any frame (directions are taken in
    the body's own frames).  Returns {kind: log density on the grid}: shape
    (E, A) for one bone, (E, A, E, A) for a pair (upper bone first), float32.
    """
    X = np.concatenate([np.asarray(x, dtype=float) for x in joints_world])
    pooled: dict[str, list[np.ndarray]] = {}
    for j in _SPEC:
        F = features(j, X[:, j], X)
        pooled.setdefault(kind(j), []).append(F[np.isfinite(F).all(axis=-1)])
    out = {}
    for k, parts in pooled.items():
        S = np.concatenate(parts)
        if S.shape[1] == 3:
            el, az = _grid_axes(GRID_DEG)
            cells = _unit_from_angles(*np.meshgrid(el, az, indexing="ij"))
            out[k] = _kernel_log_density(cells.reshape(-1, 3), S).reshape(len(el), len(az)).astype(np.float32)
        else:
            el, az = _grid_axes(PAIR_GRID_DEG)
            u = _unit_from_angles(*np.meshgrid(el, az, indexing="ij")).reshape(-1, 3)
            pairs = np.concatenate([np.repeat(u, len(u), axis=0), np.tile(u, (len(u), 1))], axis=1)
            out[k] = _kernel_log_density(pairs, S).reshape(len(el), len(az), len(el), len(az)).astype(np.float32)
    return out


@lru_cache(maxsize=1)
def tables() -> dict[str, np.ndarray]:
    """The shipped tables (:data:`PRIOR_PATH`), float64."""
    with np.load(PRIOR_PATH) as z:
        return {k: z[k].astype(float) for k in z.files}


@lru_cache(maxsize=1)
def _padded_tables() -> dict[str, np.ndarray]:
    """The shipped tables with one more cell on both ends of every axis: wrapped
    around for azimuths, the edge cell repeated for elevations.  Linear
    interpolation on them at (grid coordinate + 1) is the table's own
    interpolation, the azimuths periodic and the elevations clamped."""
    out = {}
    for k, t in tables().items():
        for axis in range(t.ndim):                # (elevation, azimuth[, elevation, azimuth])
            width = [(0, 0)] * t.ndim
            width[axis] = (1, 1)
            t = np.pad(t, width, mode="wrap" if axis % 2 else "edge")
        out[k] = t
    return out


def _log_density(F: np.ndarray, kind_name: str) -> np.ndarray:
    """Interpolated log density of features F (..., 3 or 6) in the table ``kind_name``
    (multilinear, by :func:`scipy.ndimage.map_coordinates`); NaN stays NaN."""
    table = _padded_tables()[kind_name]
    shape = F.shape[:-1]
    F2 = F.reshape(-1, F.shape[-1])
    out = np.full(len(F2), np.nan)
    ok = np.isfinite(F2).all(axis=-1)
    if ok.any():
        step = np.radians(GRID_DEG if table.ndim == 2 else PAIR_GRID_DEG)
        coords = []
        for b in range(F2.shape[1] // 3):
            a = angles(F2[ok, 3 * b:3 * b + 3])
            # cell-centre grid coordinates (elevation from -pi/2, azimuth from -pi), + 1 for the padding
            coords.append((a[:, 0] + np.pi / 2) / step + 0.5)
            coords.append((a[:, 1] + np.pi) / step + 0.5)
        out[ok] = map_coordinates(table, np.stack(coords), order=1, mode="nearest", prefilter=False)
    return out.reshape(shape)


#: Joints whose bone is the upper one of a pair: their cost is carried by the
#: pair's lower joint (which is in the same group of the choices), so they cost 0.
_UPPER_OF_PAIR = {u for _, u in _SPEC.values() if u is not None}
#: The joints :func:`costs` charges (a pair's lower joint, a lone bone's joint), in index order.
CHARGED_JOINTS: tuple[int, ...] = tuple(sorted(j for j in _SPEC if j not in _UPPER_OF_PAIR))


def pair_upper(joint: int) -> int | None:
    """The upper joint of the pair ``joint`` is the lower joint of (elbow for a wrist, knee for
    an ankle), or None."""
    spec = _SPEC.get(joint)
    return None if spec is None else spec[1]


def costs(joint: int, cand_cam: np.ndarray, joints_cam: np.ndarray) -> np.ndarray:
    """Dimensionless cost of candidate positions of ``joint``.

    cand_cam : (N, C, 3) metres, camera frame (C candidates per frame);
    joints_cam : (N, 16, 3) metres, the joints placed so far.
    Returns (N, C): ``-WEIGHT log p`` of the joint's bone -- for the lower joint
    of a pair (wrist, ankle) of the pair (upper bone as placed), the upper
    bone's own where the lower one is unseen; 0 for the pair's upper joint
    (elbow, knee: the pair's cost is charged on its lower joint,
    and the choices add a group's joints up) and joints without a table.
    """
    zero = np.zeros(cand_cam.shape[:-1])
    if joint not in CHARGED_JOINTS or WEIGHT == 0:
        return zero
    X = joints_cam[:, None]                              # (N, 1, 16, 3): broadcast over candidates
    lp = _log_density(features(joint, cand_cam, X), kind(joint))
    upper = pair_upper(joint)
    if upper is not None:
        alone = ~np.isfinite(lp)
        if alone.any():
            up = _log_density(features(upper, X[..., upper, :], X), kind(upper))
            lp = np.where(alone, np.broadcast_to(up, lp.shape), lp)
    return -WEIGHT * np.nan_to_num(lp, nan=0.0)


def main(argv=None) -> int:
    """Rebuild the shipped tables from the shared ASF/AMC clips: ``python -m humanimation.lift.pose_prior OUT.npz``."""
    import argparse

    from ..mocap.synthetic import load_mapped_clip, shared_data_dir

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("out", type=Path)
    args = ap.parse_args(argv)
    paths = sorted((shared_data_dir() / "mocap" / "asfamc").glob("*.amc"))
    clips = [load_mapped_clip(p).joints_world[::4] for p in paths]
    np.savez_compressed(args.out, **build(clips))
    print(f"{args.out}: {', '.join(p.name for p in paths)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
