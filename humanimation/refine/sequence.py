"""Joint nonlinear least squares over a whole sequence (issue 3).

Unknowns
--------
* every joint of every frame as a point on (or near) its camera ray:
  ``X = exp(z) * m / |m|`` with ``m = ((uv + e - c) / f, 1)``: ``z`` the log
  ray length (so no joint can pass behind the camera: the mirror through
  the camera centre is excluded by construction) and ``e`` (pixels) the
  offset of the fitted point from the tracked pixel;
* one log length per bone (the 15 tree bones and the shoulder width);
* when planted ankles are given and travel (:mod:`.floor`), the floor plane: its
  normal's two tilts from its start and its offset (camera frame, metres);
* optionally the log focal length (square pixels, fixed principal point).

Residuals (each divided by its scale, so all are dimensionless)
---------------------------------------------------------------
* reprojection ``e / sigma_px``, weighted by sqrt(confidence); points that
  are missing get only a weak ``e / MISSING_SIGMA_PX`` pull;
* bone-length constancy ``(|X_c - X_p| / L - 1) / sigma`` with
  ``BONE_SIGMA`` for limbs, a looser ``KEY_SIGMA`` for the key triangle's
  sides and the trunk (real shoulders shrug), the loosest ``SPINE_SIGMA``
  for the spine (chest -> abdomen: it flexes);
* smoothness: each joint's acceleration ``X[t+1] - 2 X[t] + X[t-1]``
  divided by ``S * accel_sigma`` with ``S`` the body's own scale (the
  prior's scale times exp(median change of log bone length):
  :meth:`_Problem.body_scale`, a function of the unknowns): a residual in
  metres would be cheaper on a smaller body and collapse it toward the
  camera (METHOD.md, "the scale gauge");
* prior on each bone's log length (``length_prior_sigma``) and, when the
  lengths come from a height, on the summed length of the standing
  height's chain (``HEIGHT_CHAIN``, ``HEIGHT_CHAIN_SIGMA``): the terms that
  set the scale; each limb bone held within ``LIMB_STRETCH_LOG`` of its
  prior (farther costs steeply: a slid track must not grow a bone); a soft left/right symmetry of the paired bones
  (``SYMMETRY_SIGMA``: real people and mocap rigs differ left to right by
  a few per cent, so it is not imposed exactly); and on the log focal
  length when it is free;
* the planted ankles' distances to the floor plane over ``FLOOR_SIGMA_M``
  (Cauchy's loss), and a prior on the plane's tilts from its start;
* the learned pose prior of the choices (:mod:`humanimation.lift.pose_prior`) on
  each limb's pair of bones, charged on its lower joint (wrists, ankles):
  ``sqrt(POSE_PRIOR_W x cost + POSE_PRIOR_FLOOR)``, its Jacobian by forward
  differences in the ray lengths of the joint and the bones it hangs from.

Solved by Levenberg-Marquardt on the sparse Jacobian (exact but for the pose
prior's rows, :meth:`_Problem._prior`) with a banded
Cholesky per iteration (:mod:`.solver`), soft-L1 loss on the reprojection
and acceleration residuals, stopped after ``MAX_ITER`` iterations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..camera import Camera
from ..lift import pose_prior
from ..skeleton import BONE_KEYS, BONES, KEY_SIDES, NUM_JOINTS, PARENTS, Skeleton
from .solver import solve_banded_lm
from .floor import FloorPoints, floor_points

BONE_SIGMA = 0.01
KEY_SIGMA = 0.04
#: The spine's bone (chest -> abdomen) is not rigid: the spine flexes and extends
#: between the two points, and its length over time is only loosely constant
#: (relative sigma of its frame-to-frame length, against BONE_SIGMA for a limb and
#: KEY_SIGMA for the key triangle's sides and the other trunk bones).  On the shared
#: dance the chest-abdomen distance runs 0.120-0.193 m (median 0.121, cv 18 %); held
#: at KEY_SIGMA it bent the whole body toward the camera to keep the spine short.
#: Measured (benchmarks/reconstruct.py, mean root-relative mm of the 8 cases, exact
#: 2D and lengths) with 0.04 / 0.08 / 0.15 / 0.25 / 0.4: 27.4 / 26.2 / 24.1 / 24.6 /
#: 24.5 (dance yaw 0 and 60: 61.3 / 74.8 -> 53.7 / 60.0 at 0.15).  Under noise it is
#: within the benchmark's spread (about +-1 mm): 2 px lengths 40.7 -> 40.8, height
#: only 2 px 49.0 -> 49.1, no camera 49.2 -> 49.6, 20 % missing 53.5 -> 52.8; the
#: ASF/AMC clips exact 21.8 -> 21.9, height only 78.4 -> 78.9; the Pose2Sim 2D
#: reference lifted 79.4 / 121.4 -> 80.0 / 121.9 (docs/methods.md, session 9).
SPINE_SIGMA = 0.15
TRUNK_BONES = ("chest-abdomen", "neck-head", "chest-neck")
#: The limbs' bones (and the pelvis'): every bone but the trunk's and the key triangle's sides.
LIMB_BONE_KEYS: tuple[str, ...] = tuple(k for k in BONE_KEYS if k not in TRUNK_BONES and k not in KEY_SIDES)
LENGTH_PRIOR_SIGMA = 0.10      # limb lengths from a height and anthropometric fractions
#: trunk points are defined differently by every rig and annotator (where is the
#: chest, the neck, the abdomen?), so their lengths from a height are loose guesses
TRUNK_PRIOR_SIGMA = 0.30
KNOWN_LENGTH_SIGMA = 0.01      # bone lengths the user measured
FOCAL_PRIOR_SIGMA = 0.7
MISSING_SIGMA_PX = 200.0
ROBUST_SCALE = 1.5          # residuals beyond this many sigmas grow linearly (soft-L1)
#: Typical joint acceleration, m/s^2 (relative to the body scale ~0.25 m); larger
#: ones (impacts, fast turns) cost linearly (soft-L1).  Measured (benchmarks/reconstruct.py,
#: mean root-relative MPJPE of the 8 cases, 4 iterations) with 100 / 50 / 25 / 12.5:
#: height only 2 px 84.4 / 81.9 / 81.2 / 80.3 mm; lengths given 2 px 54.0 / 51.2 / 49.1 / 48.3,
#: 5 px 73.7 / 69.2 / 67.3 (25), exact 2D 34.7 / 34.2 / 34.6 (25); on real footage (the
#: Pose2Sim 2D reference lifted, 60 fps) 100 / 50 / 25: cam01 171 / 167 / 204 (the head
#: thrown off), cam02 160 / 158 / 150.  50 is kept: the mocap is smooth at 120 fps, and
#: real motion is not always.
ACCEL_M_S2 = 50.0


SYMMETRY_SIGMA = 0.04
#: A limb bone's fitted length may leave its prior (the tracks' proportions) by up to this
#: log factor freely (beyond the length prior's own pull); farther, each unit of log
#: length costs 1 / LIMB_STRETCH_SIGMA.
LIMB_STRETCH_LOG = float(np.log(1.15))
LIMB_STRETCH_SIGMA = 0.01
#: A joint said to stand on the floor (a planted ankle) lies this far (metres) from one
#: plane shared by the whole sequence, the plane's pose being three more unknowns
#: (its normal's two tilts from the start's, and its offset).  Its loss is Cauchy's, at
#: ROBUST_SCALE sigmas: a point far off the plane -- a heel raised, a foot resting on its
#: toes, which the image shows as still as a planted one -- stops pulling the leg, where
#: soft-L1's pull stayed constant.  Measured (session 20, benchmarks/battery.py, mean
#: root-relative mm of the 8 cases, soft-L1 / Cauchy): exact 2D 23.3 / 22.3 (the dance
#: 48.0 / 44.9 at yaw 0, 45.7 / 40.6 at 60), height only 48.3 / 48.6, lengths given 39.5 /
#: 39.6, 20 % missing 51.0 / 50.8, no camera 50.6 / 50.3, noise seed 1 49.3 / 48.8, 5 px
#: 64.3 / 64.5, 30 fps 64.8 / 64.3, --occlude 1 55.3 / 55.6, 10 / 20 / 30 deg down 56.4 /
#: 53.0 / 60.4 -> 56.1 / 52.4 / 59.7, the ASF/AMC clips 53.7 / 53.3 (10 / 20 deg down
#: 64.2 / 71.5 -> 63.8 / 71.3).
FLOOR_SIGMA_M = 0.04
#: Prior on the floor normal's tilt away from its start (radians, each of two axes).
FLOOR_TILT_SIGMA = 0.2
#: ... about the line the planted feet lie along, when they do (a straight walk): the points
#: do not tell that roll, the body's up does, so more tightly.
FLOOR_ROLL_SIGMA = 0.05
#: Levenberg-Marquardt iterations.  With the reprojection sigma at the white
#: noise, further iterations cost accuracy (session 4, 4 / 6 / 8: height only 2 px
#: 84.4 / 86.4 / 87.8 mm; lengths 2 px 54.0 / 55.2) and 4 were used; with it at 3 x
#: (:data:`~.pipeline.SIGMA_FACTOR`, session 5) they help, then level off
#: (benchmarks/reconstruct.py, mean root-relative mm, 2 / 4 / 6 / 8 / 16 iterations:
#: lengths 2 px 45.4 / 43.7 / 43.4 / 43.4 / 43.6; height only 2 px - / 59.8 / 58.9 /
#: 58.6 / 58.5).  6: at 8 the height-only method runs 258-304 frames/s (speed.py),
#: below the 300 asked; at 6 369-460.  Also at 6 (vs 4): exact 2D 27.7 -> 28.2, 5 px
#: 64.4 -> 62.9, no camera 60.1 -> 58.8, 20 % missing 65.7 -> 64.1.
MAX_ITER = 6
#: Weight of the pose prior in the fit (:mod:`humanimation.lift.pose_prior`, the learned
#: density of a limb's two bone directions the choices use too): per scored joint
#: (PRIOR_JOINTS) and frame the residual sqrt(POSE_PRIOR_W x cost + POSE_PRIOR_FLOOR); 0: no term.
POSE_PRIOR_W = 0.05
POSE_PRIOR_FLOOR = 0.01
#: Finite-difference step of its Jacobian, in z (log ray length).
POSE_PRIOR_STEP_Z = 1e-4

#: The bones a standing height is the sum of: ankle to head centre along one
#: leg (both legs at half weight), the pelvis, the spine, the neck.  Only their
#: sum is known from a height, not each one: people and rigs differ from the
#: table bone by bone by 10-25 % (the shared CMU rigs: legs 1.10-1.25 x,
#: chest-neck 0.6-0.7 x), while the sum is the height (``HEIGHT_CHAIN_SIGMA``).
HEIGHT_CHAIN: dict[str, float] = {
    "neck-head": 1.0, "chest-neck": 1.0, "chest-abdomen": 1.0,
    "abdomen-right_hip": 0.5, "abdomen-left_hip": 0.5,
    "right_hip-right_knee": 0.5, "left_hip-left_knee": 0.5,
    "right_knee-right_ankle": 0.5, "left_knee-left_ankle": 0.5,
}
HEIGHT_CHAIN_SIGMA = 0.02


def chain_length_m(lengths_m, chain: dict[str, float] = HEIGHT_CHAIN) -> float:
    """The weighted sum of ``chain`` (default :data:`HEIGHT_CHAIN`) over bone lengths
    ``lengths_m`` ({bone key: metres}), metres."""
    return float(sum(w * lengths_m[k] for k, w in chain.items()))


#: The joints the pose prior scores in the fit: the limbs' lower joints (wrists, ankles),
#: each charged for its pair's density (upper arm + forearm, thigh + shank), and, per
#: joint, the joints whose unknowns its residual is differentiated by (itself, its parent,
#: its grandparent).  Not the spine and the neck: trunk points are defined differently by
#: every rig and annotator (see TRUNK_PRIOR_SIGMA), and with them the Pose2Sim 2D reference
#: lifted went 79.2 / 124.1 -> 80.5 / 132.7 mm (limbs alone: 79.9 / 123.5).
PRIOR_JOINTS: tuple[int, ...] = tuple(k for k in pose_prior.CHARGED_JOINTS if pose_prior.pair_upper(k) is not None)
PRIOR_DEPS: dict[int, tuple[int, ...]] = {k: (k, PARENTS[k], PARENTS[PARENTS[k]]) for k in PRIOR_JOINTS}
GROUP_NAMES: tuple[str, ...] = BONE_KEYS
BONE_GROUP = np.arange(len(BONE_KEYS))
#: The groups (here: bones) of LIMB_BONE_KEYS, whose stretch from the prior is bounded.
LIMB_GROUPS = np.array([BONE_KEYS.index(k) for k in LIMB_BONE_KEYS])
#: (right bone, left bone) index pairs for the symmetry prior.
SYMMETRIC_PAIRS = np.array([(b, BONE_KEYS.index(k.replace("right_", "left_"))) for b, k in enumerate(BONE_KEYS)
                            if "right_" in k and "left_" not in k])
BONE_P = np.array([p for p, _ in BONES])
BONE_C = np.array([c for _, c in BONES])
BONE_SIGMAS = np.array([SPINE_SIGMA if k == "chest-abdomen" else KEY_SIGMA if k in KEY_SIDES or k in TRUNK_BONES
                        else BONE_SIGMA for k in BONE_KEYS])


@dataclass
class RefineResult:
    """Outcome of :func:`refine_sequence`.

    joints_cam : (N, 16, 3) metres, camera frame
    skeleton : estimated bone lengths
    focal_px : estimated (or given) focal length, pixels
    camera : the camera with that focal length
    success, reason, iterations, cost : the solver's outcome
    reprojection_px : mean distance of the fitted joints' images to the seen tracks, pixels
    bone_cv : mean over bones of the std/mean of their length over frames
    floor : the floor term: ``used``, and why not (``reason``), or the points held to it,
        how its normal started (``start``: "plane" / "line"), the fitted plane
        (``normal_cam``: unit, camera frame, pointing up; ``offset_m``: n . X on the
        plane), its turn from the start (``tilt_deg``) and the points' distances to it
        (``distance_m_p50`` / ``_p90``)
    """

    joints_cam: np.ndarray
    skeleton: Skeleton
    focal_px: float
    camera: Camera
    success: bool
    reason: str
    iterations: int
    cost: float
    reprojection_px: float
    bone_cv: float
    floor: dict


class _Problem:
    def __init__(self, uv_obs, weight, camera, skeleton_prior, fps, sigma_px, estimate_focal, accel_m_s2,
                 length_sigma=0.08, from_height=False, floor: FloorPoints | None = None,
                 prior_w: float = 0.0):
        self.prior_w = float(prior_w)
        # per bone: the trunk's lengths are looser guesses than the limbs' when from a height
        trunk = np.array([k in TRUNK_BONES for k in BONE_KEYS])
        self.length_sigma = np.where(trunk & (length_sigma >= LENGTH_PRIOR_SIGMA),
                                     TRUNK_PRIOR_SIGMA, length_sigma)
        self.N = uv_obs.shape[0]
        self.uv = uv_obs                       # (N, 16, 2) pixels, filled (interpolated where missing)
        self.w = weight                        # (N, 16) reprojection weight (1/px)
        self.c = camera.K[:2, 2].copy()
        self.f0 = camera.focal_px
        self.estimate_focal = estimate_focal
        g0 = np.zeros(len(GROUP_NAMES))
        cnt = np.zeros(len(GROUP_NAMES))
        for b, key in enumerate(BONE_KEYS):
            g0[BONE_GROUP[b]] += np.log(skeleton_prior.bone_lengths_m[key])
            cnt[BONE_GROUP[b]] += 1
        self.g0 = g0 / cnt
        self.scale0 = float(np.exp(self.g0.mean()))      # the prior's body scale, metres
        # the standing height's chain (HEIGHT_CHAIN): its summed length is the prior's
        self.from_height = bool(from_height)
        self.chain_w = np.array([HEIGHT_CHAIN.get(k, 0.0) for k in GROUP_NAMES])
        self.chain_idx = np.flatnonzero(self.chain_w)
        self.log_chain0 = float(np.log(self.chain_w @ np.exp(self.g0)))
        self.dt = 1.0 / fps
        # acceleration per frame^2 relative to the body scale S (~ mean bone length)
        self.accel_rel = accel_m_s2 * self.dt ** 2 / self.scale0
        self.nz = self.N * NUM_JOINTS
        self.ne = self.nz * 2
        self.ng = len(GROUP_NAMES)
        # the floor: (frame, joint) of the points on it, the normal's start n0 (pointing up,
        # camera frame) with two directions u1, u2 to tilt it by, and the offset's start
        self.floor = floor
        self.nfl = 0 if floor is None else 3
        if floor is not None:
            n0 = floor.normal0 / np.linalg.norm(floor.normal0)
            # the tilts: along the points' line (free-ish) and the roll about it (held), or any two
            a = floor.along if floor.along is not None else (
                np.array([1.0, 0.0, 0.0]) if abs(n0[0]) < 0.9 else np.array([0.0, 1.0, 0.0]))
            u1 = a - (a @ n0) * n0
            u1 /= np.linalg.norm(u1)
            self.floor_basis = (n0, u1, np.cross(n0, u1))
            self.floor_tilt_sigma = np.array([FLOOR_TILT_SIGMA, FLOOR_TILT_SIGMA if floor.along is None
                                              else FLOOR_ROLL_SIGMA])
        self.i_floor = self.nz + self.ne + self.ng      # the floor's unknowns: two tilts, the offset
        self.n_params = self.i_floor + self.nfl + (1 if estimate_focal else 0)
        self._build_structure()

    def floor_normal(self, x):
        """The floor's unit normal (3,) and its derivatives (3, 2) by the two tilts."""
        n0, u1, u2 = self.floor_basis
        a, b = x[self.i_floor:self.i_floor + 2]
        m = n0 + a * u1 + b * u2
        nm = np.linalg.norm(m)
        n = m / nm
        P = (np.eye(3) - np.outer(n, n)) / nm
        return n, np.stack([P @ u1, P @ u2], axis=1)

    # parameter vector: [z (N,16), e (N,16,2), g (G), floor (3: two tilts, offset)?, logf?]
    def split(self, x):
        z = x[:self.nz].reshape(self.N, NUM_JOINTS)
        e = x[self.nz:self.nz + self.ne].reshape(self.N, NUM_JOINTS, 2)
        g = x[self.nz + self.ne:self.nz + self.ne + self.ng]
        logf = x[-1] if self.estimate_focal else np.log(self.f0)
        return z, e, g, logf

    def points(self, x):
        """X (N,16,3) (also dX/dz, since X = exp(z) n), dX/de (N,16,3,2), dX/dlogf (N,16,3)."""
        z, e, g, logf = self.split(x)
        f = np.exp(logf)
        mxy = (self.uv + e - self.c) / f
        m = np.concatenate([mxy, np.ones(mxy.shape[:-1] + (1,))], axis=-1)
        norm = np.linalg.norm(m, axis=-1, keepdims=True)
        n = m / norm
        r = np.exp(z)[..., None]
        X = r * n
        # dX/dm = r (I - n n^T) / |m|
        P = (np.eye(3) - n[..., :, None] * n[..., None, :]) * (r / norm)[..., None]
        dXde = P[..., :, :2] / f
        dm_dlogf = np.concatenate([-mxy, np.zeros(mxy.shape[:-1] + (1,))], axis=-1)
        dXdf = np.einsum("...ij,...j->...i", P, dm_dlogf)
        return X, dXde, dXdf

    def _build_structure(self):
        N, J = self.N, NUM_JOINTS
        B = len(BONES)
        zi = np.arange(self.nz).reshape(N, J)
        ei = self.nz + np.arange(self.ne).reshape(N, J, 2)
        gi = self.nz + self.ne + np.arange(self.ng)
        fi = self.n_params - 1
        rows, cols = [], []
        r0 = 0
        # 1. reprojection: residual (t, j, a) depends on e[t, j, a]
        n1 = N * J * 2
        rows.append(np.arange(n1)); cols.append(ei.ravel())
        r0 += n1
        # 2. bones: residual (t, b) on z, e of parent and child, g of its group, logf
        self.r_bone = r0
        rb = r0 + np.arange(N * B).reshape(N, B)
        for joints in (BONE_P, BONE_C):
            rows.append(rb.ravel()); cols.append(zi[:, joints].ravel())
            rows.append(np.repeat(rb.ravel(), 2)); cols.append(ei[:, joints].reshape(-1))
        rows.append(rb.ravel()); cols.append(np.broadcast_to(gi[BONE_GROUP], (N, B)).ravel())
        if self.estimate_focal:
            rows.append(rb.ravel()); cols.append(np.full(N * B, fi))
        r0 += N * B
        # 3. accelerations: residual (t, j, a), t = 1..N-2, on z, e of t-1, t, t+1 (joint j), all g, logf
        self.r_acc = r0
        T = max(N - 2, 0)
        ra = r0 + np.arange(T * J * 3).reshape(T, J, 3)
        for k in (0, 1, 2):
            rows.append(ra.ravel()); cols.append(np.repeat(zi[k:k + T].ravel(), 3))
            rows.append(np.repeat(ra.ravel(), 2))
            cols.append(np.broadcast_to(ei[k:k + T][:, :, None, :], (T, J, 3, 2)).reshape(-1))
        rows.append(np.repeat(ra.ravel(), self.ng)); cols.append(np.tile(gi, T * J * 3))
        if self.estimate_focal:
            rows.append(ra.ravel()); cols.append(np.full(T * J * 3, fi))
        r0 += T * J * 3
        # 4. length priors
        self.r_len = r0
        rows.append(r0 + np.arange(self.ng)); cols.append(gi)
        r0 += self.ng
        # 4a. the limbs' lengths held within LIMB_STRETCH of their prior
        self.limb_groups = LIMB_GROUPS
        rows.append(r0 + np.arange(len(self.limb_groups))); cols.append(gi[self.limb_groups])
        r0 += len(self.limb_groups)
        # 4b. left/right symmetry
        ns = len(SYMMETRIC_PAIRS)
        rows.append(np.repeat(r0 + np.arange(ns), 2)); cols.append(gi[SYMMETRIC_PAIRS].ravel())
        r0 += ns
        # 4c. the standing height's chain
        if self.from_height:
            rows.append(np.full(len(self.chain_idx), r0)); cols.append(gi[self.chain_idx])
            r0 += 1
        # 5. focal prior
        if self.estimate_focal:
            self.r_foc = r0
            rows.append(np.array([r0])); cols.append(np.array([fi]))
            r0 += 1
        # 6. the floor: residual k on z, e of its point, the plane's three unknowns, logf;
        #    then the prior on the normal's two tilts
        self.r_floor = r0
        if self.floor is not None:
            ft, fj = self.floor.frames, self.floor.joints
            K = len(ft)
            fl = self.i_floor + np.arange(3)
            rk = r0 + np.arange(K)
            rows.append(rk); cols.append(zi[ft, fj])
            rows.append(np.repeat(rk, 2)); cols.append(ei[ft, fj].reshape(-1))
            rows.append(np.repeat(rk, 3)); cols.append(np.tile(fl, K))
            if self.estimate_focal:
                rows.append(rk); cols.append(np.full(K, fi))
            r0 += K
            rows.append(r0 + np.arange(2)); cols.append(fl[:2])
            r0 += 2
        # 7. the pose prior: residual (t, k) per scored joint k, on z of k and of the
        #    joints its pair hangs from (:meth:`_prior`)
        self.r_prior = r0
        if self.prior_w > 0:
            rp = r0 + np.arange(N * len(PRIOR_JOINTS)).reshape(N, len(PRIOR_JOINTS))
            for i, k in enumerate(PRIOR_JOINTS):
                for j in PRIOR_DEPS[k]:
                    rows.append(rp[:, i]); cols.append(zi[:, j])
            r0 += N * len(PRIOR_JOINTS)
        self.n_res = r0
        self.rows = np.concatenate(rows)
        self.cols = np.concatenate(cols)
        # the Jacobian's entries in column-major (CSC) order, found once: each
        # evaluation then only permutes its values (no sort, no duplicate search).
        # scipy's conversion sorts each column's few rows (no global sort): the
        # entries' own numbers ride along as the values and come out as the order.
        nnz = len(self.rows)
        order = sp.coo_matrix((np.arange(nnz, dtype=float), (self.rows, self.cols)),
                              shape=(self.n_res, self.n_params)).tocsc()
        if order.nnz != nnz:
            raise AssertionError("the Jacobian structure lists an entry twice")
        self.csc_order = order.data.astype(np.int64)
        self.csc_indices = order.indices.astype(np.int32)
        self.csc_indptr = order.indptr.astype(np.int32)

    def _csc(self, vals):
        """The Jacobian (n_res, n_params) from its values in structure order."""
        return sp.csc_matrix((vals[self.csc_order], self.csc_indices, self.csc_indptr),
                             shape=(self.n_res, self.n_params))

    def body_scale(self, g):
        """The scale accelerations are measured in: (S metres, d log S / d g (ng,)).

        S = scale0 * exp(median over bones of (g - g0)): it follows the body when
        the body grows or shrinks as a whole (moving along the rays), so shrinking
        toward the camera does not make accelerations cheaper; but one bone, or a
        few, cannot move it.  Any bone can be lengthened almost for free by turning
        it into depth, and a larger S makes every acceleration cheaper: with the
        mean instead of the median the fit grew the loosely known bones (walk, yaw
        60, 2 px, height only: chest-neck 2.85 x its true length, shoulder width
        1.40 x, forearms 1.40 x; with the median 1.54, 1.07, 1.23 x, their priors
        1.59, 0.93, 1.20 x).
        """
        d = g - self.g0
        order = np.argsort(d, kind="stable")
        n = len(d)
        dlogS = np.zeros(n)
        if n % 2:
            dlogS[order[n // 2]] = 1.0
        else:
            dlogS[order[n // 2 - 1]] = dlogS[order[n // 2]] = 0.5
        return self.scale0 * float(np.exp(dlogS @ d)), dlogS

    def _prior(self, X, dXdz, with_jac):
        """The pose prior's residuals (N x len(PRIOR_JOINTS), frame-major) and, with_jac,
        their Jacobian values in structure order.

        Per scored joint k the cost is evaluated at X and, in the same batch, with the ray
        length (z) of each of PRIOR_DEPS[k] stepped (forward differences).  Left out: the
        body frame's turn with the other side's shoulder or hip, and the derivatives by the
        pixel offsets e: the reprojection term holds e to a pixel or
        so, which turns a bone by a fraction of a degree, while z turns it into depth; with
        them the fit gave the same errors and ran 1.4 x slower at 10 000 frames.
        """
        N = X.shape[0]
        res = np.empty((N, len(PRIOR_JOINTS)))
        vals = []
        for i, k in enumerate(PRIOR_JOINTS):
            deps = PRIOR_DEPS[k] if with_jac else ()
            Xs = np.repeat(X[None], 1 + len(deps), axis=0)               # (V, N, 16, 3)
            for n_, j in enumerate(deps):
                Xs[1 + n_, :, j] += POSE_PRIOR_STEP_Z * dXdz[:, j]
            flat = Xs.reshape(-1, NUM_JOINTS, 3)
            cost = pose_prior.costs(k, flat[:, k][:, None], flat)[:, 0].reshape(len(Xs), N)
            r = np.sqrt(self.prior_w * np.maximum(cost, 0.0) + POSE_PRIOR_FLOOR)
            res[:, i] = r[0]
            vals.extend((r[1:] - r[0]) / POSE_PRIOR_STEP_Z)
        return res.ravel(), vals

    def residuals(self, x, with_jac=False):
        N, J = self.N, NUM_JOINTS
        z, e, g, logf = self.split(x)
        X, dXde, dXdf = self.points(x)
        dXdz = X                                                        # X = exp(z) n
        L = np.exp(g)[BONE_GROUP]                                       # (B,)
        res = []
        vals = []
        # 1. reprojection
        res.append((e * self.w[..., None]).ravel())
        vals.append(np.broadcast_to(self.w[..., None], (N, J, 2)).ravel())
        # 2. bones
        d = X[:, BONE_C] - X[:, BONE_P]                                 # (N, B, 3)
        ln = np.linalg.norm(d, axis=-1)
        s = BONE_SIGMAS
        res.append(((ln / L - 1) / s).ravel())
        if with_jac:
            u = d / np.where(ln > 0, ln, 1.0)[..., None]
            gradX = u / (L * s)[None, :, None]                         # d res / d X_c ; parent: minus
            for joints, sign in ((BONE_P, -1.0), (BONE_C, 1.0)):
                vals.append((sign * np.einsum("tbi,tbi->tb", gradX, dXdz[:, joints])).ravel())
                vals.append((sign * np.einsum("tbi,tbia->tba", gradX, dXde[:, joints])).reshape(-1))
            vals.append((-(ln / L) / s).ravel())
            if self.estimate_focal:
                vals.append((np.einsum("tbi,tbi->tb", gradX, dXdf[:, BONE_C])
                             - np.einsum("tbi,tbi->tb", gradX, dXdf[:, BONE_P])).ravel())
        # 3. accelerations, relative to the body scale S (:meth:`body_scale`)
        S, dlogS = self.body_scale(g)
        scale = 1.0 / (S * self.accel_rel)
        if N >= 3:
            acc = X[2:] - 2 * X[1:-1] + X[:-2]                          # (T, J, 3)
            ra = acc * scale
            res.append(ra.ravel())
            if with_jac:
                T = N - 2
                for k, coef in ((0, 1.0), (1, -2.0), (2, 1.0)):
                    vals.append((coef * scale * dXdz[k:k + T]).ravel())
                    vals.append((coef * scale * dXde[k:k + T]).reshape(-1))
                vals.append((ra.reshape(-1, 1) * -dlogS).ravel())
                if self.estimate_focal:
                    vals.append((scale * (dXdf[2:] - 2 * dXdf[1:-1] + dXdf[:-2])).ravel())
        # 4. length prior
        res.append((g - self.g0) / self.length_sigma)
        vals.append(np.broadcast_to(1.0 / self.length_sigma, (self.ng,)).copy())
        d = g[self.limb_groups] - self.g0[self.limb_groups]
        over = np.maximum(np.abs(d) - LIMB_STRETCH_LOG, 0.0)
        res.append(over / LIMB_STRETCH_SIGMA)
        vals.append(np.sign(d) * (over > 0) / LIMB_STRETCH_SIGMA)
        res.append((g[SYMMETRIC_PAIRS[:, 0]] - g[SYMMETRIC_PAIRS[:, 1]]) / SYMMETRY_SIGMA)
        vals.append(np.tile([1.0 / SYMMETRY_SIGMA, -1.0 / SYMMETRY_SIGMA], len(SYMMETRIC_PAIRS)))
        if self.from_height:
            parts = self.chain_w * np.exp(g)
            res.append(np.array([(np.log(parts.sum()) - self.log_chain0) / HEIGHT_CHAIN_SIGMA]))
            vals.append(parts[self.chain_idx] / (parts.sum() * HEIGHT_CHAIN_SIGMA))
        # 5. focal prior
        if self.estimate_focal:
            res.append(np.array([(logf - np.log(self.f0)) / FOCAL_PRIOR_SIGMA]))
            vals.append(np.array([1.0 / FOCAL_PRIOR_SIGMA]))
        # 6. the floor
        if self.floor is not None:
            ft, fj = self.floor.frames, self.floor.joints
            o = self.i_floor
            n, dn = self.floor_normal(x)
            P = X[ft, fj]                                               # (K, 3)
            res.append((P @ n - x[o + 2]) / FLOOR_SIGMA_M)
            if with_jac:
                vals.append((dXdz[ft, fj] @ n) / FLOOR_SIGMA_M)
                vals.append((np.einsum("kia,i->ka", dXde[ft, fj], n) / FLOOR_SIGMA_M).reshape(-1))
                vals.append((np.column_stack([P @ dn, -np.ones(len(ft))]) / FLOOR_SIGMA_M).reshape(-1))
                if self.estimate_focal:
                    vals.append((dXdf[ft, fj] @ n) / FLOOR_SIGMA_M)
            res.append(x[o:o + 2] / self.floor_tilt_sigma)
            vals.append(1.0 / self.floor_tilt_sigma)
        # 7. the pose prior
        if self.prior_w > 0:
            res_p, vals_p = self._prior(X, dXdz, with_jac)
            res.append(res_p)
            vals.extend(vals_p)
        r = np.concatenate(res)
        if not with_jac:
            return r
        return r, self._csc(np.concatenate(vals))


def _fill_missing(uv: np.ndarray, init_uv: np.ndarray) -> np.ndarray:
    out = uv.copy()
    bad = ~np.isfinite(out)
    out[bad] = init_uv[bad]
    return out


def refine_sequence(joints_init: np.ndarray, uv: np.ndarray, camera: Camera, skeleton_prior: Skeleton, *,
                    fps: float, confidence: np.ndarray | None = None, sigma_px: float = 2.0,
                    estimate_focal: bool = False, accel_m_s2: float = ACCEL_M_S2,
                    length_prior_sigma: float = LENGTH_PRIOR_SIGMA, from_height: bool = False,
                    floor: np.ndarray | None = None,
                    max_iter: int = MAX_ITER, on_iteration=None) -> RefineResult:
    """Refine a lifted sequence against its tracks.

    Parameters
    ----------
    joints_init : (N, 16, 3) metres, camera frame: the start (every joint finite, z > 0)
    uv : (N, 16, 2) pixels, NaN for missing points
    camera : intrinsics (principal point kept; focal estimated if ``estimate_focal``)
    skeleton_prior : bone lengths the prior is centred on
    fps : frames per second
    confidence : (N, 16) in [0, 1] or None
    sigma_px : expected 2D noise, pixels (sets the reprojection weight)
    floor : optional (N, 16) bool, the joints that stand on the floor (planted ankles):
        they are held near one plane, fitted too (``FLOOR_SIGMA_M``); fewer than
        ``MIN_FLOOR_POINTS`` of them, or points all in one place, and there is no floor term
    on_iteration : optional callable ``(iteration, max_iter)``, called by the solver
    """
    uv = np.asarray(uv, dtype=float)
    N = uv.shape[0]
    X0 = np.asarray(joints_init, dtype=float)
    seen = np.all(np.isfinite(uv), axis=-1)
    conf = np.ones((N, NUM_JOINTS)) if confidence is None else np.nan_to_num(np.asarray(confidence, float))
    w = np.where(seen, np.sqrt(np.clip(conf, 0, 1)) / sigma_px, 1.0 / MISSING_SIGMA_PX)
    init_uv = camera.project(X0)
    base_uv = _fill_missing(uv, init_uv)
    floor_pts, floor_how = floor_points(floor, X0, uv)
    prob = _Problem(base_uv, w, camera, skeleton_prior, fps, sigma_px, estimate_focal, accel_m_s2,
                    length_prior_sigma, from_height, floor_pts, POSE_PRIOR_W)
    # start: ray length of the start joints; offsets that make the start point's pixel
    z0 = np.log(np.linalg.norm(X0, axis=-1))
    e0 = np.where(seen[..., None], np.nan_to_num(init_uv - base_uv), 0.0)
    g0 = prob.g0.copy()
    fl0 = [] if floor_pts is None else [np.array([0.0, 0.0, floor_pts.offset0])]
    x0 = np.concatenate([z0.ravel(), e0.ravel(), g0] + fl0
                        + ([np.array([np.log(camera.focal_px)])] if estimate_focal else []))

    N16 = N * NUM_JOINTS
    # frame by frame (z, e_u, e_v per joint): a residual couples frames at most 2 apart,
    # and across frames only a joint with itself, so the normal matrix's half-bandwidth
    # is two frames' worth of unknowns plus one joint's.
    local_order = np.stack([np.arange(N16), prob.nz + 2 * np.arange(N16), prob.nz + 2 * np.arange(N16) + 1],
                           axis=1).ravel()
    global_idx = np.arange(prob.nz + prob.ne, prob.n_params)
    per_frame = 3 * NUM_JOINTS
    # soft-L1 on reprojection (outlying tracks) and accelerations (impacts, fast turns)
    robust = np.zeros(prob.n_res, dtype=bool)
    robust[:2 * N16] = True
    robust[prob.r_acc:prob.r_len] = True
    # Cauchy on the floor's points (a foot on its toes stops pulling)
    cauchy = np.zeros(prob.n_res, dtype=bool)
    if floor_pts is not None:
        cauchy[prob.r_floor:prob.r_floor + len(floor_pts.frames)] = True
    sol = solve_banded_lm(lambda x: prob.residuals(x, with_jac=True), x0, local_order=local_order,
                          global_idx=global_idx, bandwidth=2 * per_frame + 2, robust_rows=robust,
                          f_scale=ROBUST_SCALE, max_iter=max_iter, on_iteration=on_iteration, cauchy_rows=cauchy)
    X = prob.points(sol.x)[0]
    z, e, g, logf = prob.split(sol.x)
    lengths = {k: float(np.exp(g[BONE_GROUP[b]])) for b, k in enumerate(BONE_KEYS)}
    f = float(np.exp(logf))
    K = camera.K.copy()
    K[0, 0] = K[1, 1] = f
    cam = Camera(K, camera.image_size, camera.dist)
    if floor_pts is None:
        floor_info = {"used": False, "reason": floor_how}
    else:
        n_fit, _ = prob.floor_normal(sol.x)
        d_fit = float(sol.x[prob.i_floor + 2])
        dist = np.abs(X[floor_pts.frames, floor_pts.joints] @ n_fit - d_fit)
        floor_info = {"used": True, "points": int(len(floor_pts.frames)), "start": floor_how,
                      "normal_cam": [round(float(v), 5) for v in n_fit], "offset_m": round(d_fit, 4),
                      "tilt_deg": round(float(np.degrees(np.arccos(np.clip(n_fit @ floor_pts.normal0, -1, 1)))), 2),
                      "distance_m_p50": round(float(np.median(dist)), 4),
                      "distance_m_p90": round(float(np.percentile(dist, 90)), 4)}
    reproj = np.linalg.norm(cam.project(X) - uv, axis=-1)
    ln = np.linalg.norm(X[:, BONE_C] - X[:, BONE_P], axis=-1)
    return RefineResult(
        joints_cam=X, skeleton=Skeleton(lengths), focal_px=f, camera=cam, success=bool(sol.success),
        reason=sol.reason, iterations=int(sol.iterations), cost=float(sol.cost),
        reprojection_px=float(np.nanmean(reproj[seen])) if seen.any() else float("nan"),
        bone_cv=float(np.mean(ln.std(axis=0) / ln.mean(axis=0))), floor=floor_info)
