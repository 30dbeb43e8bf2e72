"""A person's bone lengths from their tracks and height (``sequence`` method, height only).

A height fixes the body's size, not its proportions: people, and mocap rigs,
differ from the anthropometric table bone by bone by 10-25 % (the shared CMU
rigs: legs 1.10-1.25 x the table, chest-neck 0.6-0.7 x).  Started from the
table's lengths, the near/far choices and the fit settle on a body 5-20 %
too small and too close (a too-short key triangle is placed too near), and
the fit does not climb out; started from the true lengths it keeps them.

The tracks tell the proportions: a bone's image is longest when it lies
parallel to the image plane, where ``|uv_c - uv_p| * Z / f`` is its length,
and otherwise shorter.  So, with the body's depth ``Z`` per frame (the key
triangle's, by P3P on the table's triangle: right up to the one scale the
triangle's assumed size gives every depth), a
percentile over the sequence of that quantity is each bone's length up to
one common factor; the factor is what makes the standing height's chain
(:data:`~.sequence.HEIGHT_CHAIN`) as long as the height says.  The 80th
percentile, not the maximum: the depths are off where the poses are, and
noise lengthens images (benchmarks/reconstruct.py, height only, 2 px, mean
root-relative MPJPE over the 8 cases, measured with the depths of a first
round of choices: 98th percentile 95 mm, 95th 92, 90th 87, 80th 84, 70th 96,
median 95).  A bone that never
lies parallel to the image (the shoulder width in a three-quarter view)
gives only a lower bound, so no bone is taken shorter than ``FLOOR`` x its
table length (at the common scale), nor a limb longer than ``CEILING`` x the
limbs' median ratio to the table (a track that slid off its joint), and the key triangle keeps the table's
shape (``KEY_SIDES``); the trunk's bones, whose points every rig places
differently and which a level camera sees nearly parallel, take their
median image length with a low floor (the head a higher one, ``HEAD_FLOOR``).
"""

from __future__ import annotations

import numpy as np

from ..calibrate.p3p import key_triangle_poses
from ..camera import Camera
from ..skeleton import BONE_KEYS, BONES, KEY_JOINTS, KEY_SIDES, Skeleton
from .sequence import LIMB_BONE_KEYS, TRUNK_BONES, chain_length_m

#: The percentile of a bone's image length x depth / focal taken as its length.
PERCENTILE = 80.0
#: No bone is made shorter than this fraction of its table length (at the common
#: scale).  Measured with the key triangle's table shape (height only, 2 px, mean
#: of the 8 cases): 1.0 85.1 mm, 0.9 75.4, 0.8 71.3, 0.7 and 0.6 71.2 (no limb
#: of the shared clips falls below 0.7: every limb lies parallel to the image
#: at some time); 0.8 keeps a margin for a bone that never does.
FLOOR = 0.8
#: Nor longer than this many times the median ratio of the limbs' tracked lengths to their
#: table lengths: a bone's image is never longer than the bone, but a track that slid off
#: its joint is (the demo's forearms, their wrists tracked onto the background and the
#: trunk: 3.2 x and 1.2 x the table, the fitted skeleton's 2.9 x and 2.7 x, each forearm
#: then pointing at the camera to fit its image).  People and rigs differ from the table
#: by 10-25 % bone by bone (the shared CMU rigs' legs 1.10-1.25 x).
CEILING = 1.25
#: The trunk's points lie where each rig or annotator puts them, and the spine
#: is seen nearly parallel to the image by a level camera: its own length is taken.
TRUNK_FLOOR = 0.5
TRUNK_PERCENTILE = 50.0
#: ... but the head (neck to head centre) is a trunk bone whose length people and rigs agree
#: on: 0.98-1.16 x the table on the seven shared CMU clips (four rigs), 1.04 on the Pose2Sim
#: subject.  Seen by a camera the person leans toward, its image is short in every frame
#: (Pose2Sim cam02: its median 0.77 x the table), and a head taken that short was placed
#: beside the neck instead of in front of it (on the wrong side in 76 % of the frames).  So it
#: is never taken shorter than HEAD_FLOOR x the table, below every rig's.  Measured
#: (benchmarks/track.py's 2D reference lifted with the height, root-relative / camera-frame
#: MPJPE): cam02 118.8 / 165.4 -> 108.4 / 109.5 mm, cam01 unchanged (82.5); on the mocap
#: benchmark no clip's head reaches the floor (session 14).
HEAD_FLOOR = 0.9
HEAD_BONE = "neck-head"
#: The key triangle keeps the table's shape (at the common scale) unless it was
#: seen from the front: it is seen foreshortened in every other view, and P3P's
#: tilt is sensitive to its shape.  Measured (benchmarks/reconstruct.py, height
#: only, mean of the 8 cases), the tracks' sides floored at 0.9 x the table / the
#: table's shape: 2 px 81.9 / 75.4 mm, exact 2D 76.3 / 66.1, 5 px 103.4 / 89.8, no
#: camera 82.2 / 76.1, 20 % missing 87.6 / 79.3 -- but seen from the front the
#: tracks' shape is right and the table's is not (02 walk yaw 0: 70 / 101).  So
#: the tracks' triangle is taken when its shoulder width reaches FRONTAL_WIDTH x
#: the table's in the depth scale the table's triangle sets (seen square-on in
#: at least a fifth of the frames): table only / this rule, floor 0.8, 2 px
#: 71.3 / 68.9 (walk yaw 0 100 / 66, dance yaw 0 89 / 99), exact 2D 65.0 / 59.4,
#: 5 px 90.4 / 87.7, no camera 72.2 / 70.7, 20 % missing 75.5 / 74.0, noise seed 1
#: 75.3 / 73.5.  Choosing by the choices' pose cost or the fit's reprojection
#: error was tried: neither tells the two apart.
FRONTAL_WIDTH = 0.97
#: The bones that stay near vertical while a person is upright: the shanks through
#: stance and swing (the thighs swing through the image plane, the shanks hardly)
#: and the spine (chest-abdomen).  A camera that looks down at an upright person by
#: an angle e never sees them longer than cos(e) of their length, so their image
#: lengths are divided by cos(e) when the view's elevation is known
#: (``elevation_deg``).  With exact 2D and the true depths, the shanks' 80th
#: percentile is 1.00 of their length seen level and 0.83-0.87 seen 20 deg down,
#: the spine's median 1.00 and 0.95 (the other bones 0.88-1.00).  Measured
#: (benchmarks/reconstruct.py --height-only, 2 px, mean root-relative MPJPE of the 8
#: cases, elevation from the choices' key triangle, applied where it reads >= 10 deg;
#: none / the shanks / the shanks and the spine): 10 deg down 67.7 / 66.3 / 66.5,
#: 20 deg down 85.7 / 78.8 / 76.6 (noise seed 1 79.0 / 76.6 / 70.7), 30 deg down
#: 91.1 / 83.5 / 74.4; the Pose2Sim 2D reference, cam02 (reads 16 deg) 131.1 / 128.1 /
#: 121.4, cam01 (reads 5 deg) not corrected.  The whole height chain or both leg
#: bones instead: 91.3 and 94.9 at 20 deg down (the thighs come parallel to the
#: image; the head leans forward; the hip bones lie across).
UPRIGHT_BONES = ("right_knee-right_ankle", "left_knee-left_ankle", "chest-abdomen")


def key_triangle_depth_m(uv: np.ndarray, camera: Camera, skeleton: Skeleton) -> np.ndarray:
    """Shape (N,), metres: each frame's depth of the key triangle's centroid, the
    median over its P3P poses (they differ in tilt, hardly in distance); NaN
    where it has none."""
    poses = key_triangle_poses(uv[:, list(KEY_JOINTS)], np.array(skeleton.key_triangle_m()), camera)
    z = poses.points_cam[..., 2].mean(axis=-1)                    # (N, 4)
    z = np.where(poses.valid & np.isfinite(z), z, np.nan)
    out = np.full(len(z), np.nan)
    some = np.isfinite(z).any(axis=1)
    out[some] = np.nanmedian(z[some], axis=1)
    return out


def lengths_from_projections(uv: np.ndarray, depth_m: np.ndarray, camera: Camera, prior: Skeleton,
                             chain: dict[str, float], elevation_deg: float = 0.0) -> tuple[Skeleton, dict]:
    """Bone lengths with the prior's chain length and the tracks' proportions.

    Parameters
    ----------
    uv : (N, 16, 2) pixels (low-passed if noisy; NaN for missing)
    depth_m : (N,) metres: the body's depth per frame (:func:`key_triangle_depth_m`
        on the prior's key triangle: right up to one common factor); NaN where unknown
    camera : intrinsics
    prior : the table's lengths for the person's height
    chain : weight per bone key of the height's chain
    elevation_deg : how far the camera looks down at the person, degrees (0: level;
        only a positive value changes anything): the :data:`UPRIGHT_BONES`' image
        lengths are divided by its cosine

    Returns
    -------
    (skeleton, diagnostics) : diagnostics give the common factor, per bone the
        ratio to the prior, and the bones set by their floor (or the table).
    """
    f = camera.focal_px
    upright = 1.0 / np.cos(np.radians(np.clip(elevation_deg, 0.0, 80.0)))
    seen = {}
    for (p, c), key in zip(BONES, BONE_KEYS):
        length = np.linalg.norm(uv[:, c] - uv[:, p], axis=-1) * depth_m / f
        if key in UPRIGHT_BONES:
            length = length * upright
        length = length[np.isfinite(length)]
        q = TRUNK_PERCENTILE if key in TRUNK_BONES else PERCENTILE
        seen[key] = float(np.percentile(length, q)) if length.size else np.nan
    L0 = prior.bone_lengths_m
    floor = {b: HEAD_FLOOR if b == HEAD_BONE else TRUNK_FLOOR if b in TRUNK_BONES else FLOOR for b in BONE_KEYS}
    # each bone: what the tracks show, at least its floor x its table length
    # (the table's where it is never seen); all then scaled by the one factor k
    # that gives the height's chain the table's summed length
    unit = {b: max(seen[b], floor[b] * L0[b]) if np.isfinite(seen[b]) else L0[b] for b in BONE_KEYS}
    # ... and at most CEILING x the limbs' median ratio to the table (a slid track)
    limbs = [b for b in LIMB_BONE_KEYS if np.isfinite(seen[b])]
    capped = []
    if limbs:
        top = CEILING * float(np.median([unit[b] / L0[b] for b in limbs]))
        capped = [b for b in limbs if unit[b] > top * L0[b]]
        unit.update({b: top * L0[b] for b in capped})
    width = "right_shoulder-left_shoulder"
    frontal = (all(np.isfinite(seen[b]) for b in KEY_SIDES) and seen[width] >= FRONTAL_WIDTH * L0[width])
    # the key triangle: the tracks' when seen from the front, else the table's shape; its two
    # chest-shoulder sides equal either way (the chest is on the midline; measured, 20 deg
    # down, height only, 2 px: 75.3 -> 69.7 mm, docs/methods.md session 13)
    unit.update({b: seen[b] if frontal else L0[b] for b in KEY_SIDES})
    sides = [b for b in KEY_SIDES if b != width]
    unit.update({b: float(np.mean([unit[c] for c in sides])) for b in sides})
    k = chain_length_m(L0, chain) / chain_length_m(unit, chain)
    out = {b: k * unit[b] for b in BONE_KEYS}
    diag = {"scale": float(k), "elevation_deg": float(elevation_deg),
            "ratio_to_table": {b: round(out[b] / L0[b], 3) for b in BONE_KEYS},
            "key_triangle": "seen from the front: the tracks'" if frontal else "the table's shape",
            "from_table": [b for b in BONE_KEYS if (b in KEY_SIDES and not frontal) or not np.isfinite(seen[b])],
            "floored": [b for b in BONE_KEYS if b not in KEY_SIDES and b not in capped and np.isfinite(seen[b])
                        and unit[b] != seen[b]],
            "capped": capped}
    return Skeleton(out), diag
