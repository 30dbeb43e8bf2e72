"""One tracking pass: the 16 joints followed frame by frame in one direction.

A pass holds, per joint, a working-scale position, whether it is seen
(``alive``), its templates and its velocity.  Each :meth:`TrackingPass.step`
runs Lucas-Kanade forward and backward, verifies appearance against the
templates, applies the skeleton's 2D constraints, and tries to re-acquire
lost joints by template search near where their neighbours say they
should be, and lost wrists and ankles on the person's silhouette
(:mod:`.silhouette`).  Everything here is in working-scale pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..skeleton import LIMB_BONES, NUM_JOINTS, PARENTS, ROOT_FIRST
from .appearance import TemplateBank, ncc, search
from .background import BackgroundSettings, background_scores, on_background
from .constraints import SkeletonLimits, body_size_px, bone_lengths, check_step, torso_height_px
from .flow import FlowSettings, lk_forward_backward
from . import regions
from .regions import RegionSettings
from . import silhouette
from .silhouette import SilhouetteSettings

#: Status codes of a joint in a frame, stored in the tracks file by name.
STATUS_NAMES: tuple[str, ...] = (
    "tracked",          # followed from the previous frame, checks passed
    "keyframe",         # placed by the user on this frame
    "recovered",        # lost before, found again by template search or on the silhouette
    "blended",          # forward and backward passes agreed and were averaged
    "lost_flow",        # Lucas-Kanade failed or the forward-backward error was too large
    "lost_appearance",  # the patch no longer looks like the joint's templates (occlusion)
    "lost_jump",        # it moved implausibly far in one frame
    "lost_bone",        # a bone to it changed length implausibly
    "lost_edge",        # it left the image
    "lost_background",  # it slid onto the static background (looks like the background model there)
    "hidden_by_user",   # a keyframe marked it as not visible
    "lost",             # still lost since an earlier frame
)
STATUS = {name: i for i, name in enumerate(STATUS_NAMES)}
LOST_CODES = frozenset(i for i, n in enumerate(STATUS_NAMES) if n.startswith("lost") or n == "hidden_by_user")

_CHILDREN = [[c for c in range(NUM_JOINTS) if PARENTS[c] == j] for j in range(NUM_JOINTS)]


#: Index into :func:`~.constraints.bone_lengths` of the bone ending at each joint (-1 at the root).
_BONE_OF = np.cumsum([PARENTS[j] >= 0 for j in range(NUM_JOINTS)]) - 1


@dataclass(frozen=True)
class PassSettings:
    """Thresholds of one pass (working-scale pixels; scores are NCC in [-1, 1]).

    fb_max_px : forward-backward error above which a joint is lost
    fb_sigma_px : scale of the forward-backward term of the confidence
    ncc_min : best template score below which a joint is lost (occluded)
    ncc_update : score above which the recent template is replaced
    recover_ncc : score a template search needs to re-acquire a lost joint (0.85: on
        bare skin or a uniform sleeve a template matches beside its joint, and a joint
        re-acquired in the wrong place is then tracked on, confidently wrong, while the
        3D stage fills a missing stretch from the joint's parent; docs/tracking.md,
        session 18)
    recover_frac : search radius as a fraction of the body size
    patch_px : template side
    velocity_damping : fraction of last displacement used as the next guess
    predict_frames : a lost joint's predicted position is output for this many
        frames (low confidence), then it is missing until found again
    predict_conf : confidence of a prediction on its first lost frame,
        falling linearly to 0 over ``predict_frames``
    reach : a predicted joint stays within this factor of its keyframe bone
        length from its parent
    album_size : earlier looks of each joint kept for re-acquiring it (0: the
        keyframe template only); a look is kept when the joint was tracked with
        confidence above ``album_conf`` and no kept look (nor the keyframe's)
        matches it at NCC ``album_novelty`` or more (:class:`~.appearance.TemplateBank`)
    background : when a tracked point counts as lying on the static
        background (used when the pass has a background model)
    regions : how the torso and the limb bones are followed as regions
        (:mod:`.regions`)
    min_limb_frac : a limb bone (upper arm, forearm, thigh, shank) is never
        shorter in the image than this fraction of its length at the last
        keyframe: a lower joint that came nearer is pushed back out along the
        bone.  On a uniform limb (a sleeve, a body suit, bare skin) the joint's
        window slides along the limb, where neither flow nor appearance can tell
        (the aperture problem); true foreshortening below it is rarer.  Only
        when the points are a body (``regions.enabled``); 0: off
    """

    flow: FlowSettings = field(default_factory=FlowSettings)
    limits: SkeletonLimits = field(default_factory=SkeletonLimits)
    fb_max_px: float = 2.0
    fb_sigma_px: float = 1.0
    ncc_min: float = 0.5
    ncc_update: float = 0.8
    recover_ncc: float = 0.85
    recover_frac: float = 0.08
    patch_px: int = 21
    velocity_damping: float = 0.5
    predict_frames: int = 10
    predict_conf: float = 0.2
    reach: float = 1.2
    album_size: int = 8
    album_conf: float = 0.9
    album_novelty: float = 0.9
    background: BackgroundSettings = field(default_factory=BackgroundSettings)
    regions: RegionSettings = field(default_factory=RegionSettings)
    min_limb_frac: float = 0.85
    silhouette: SilhouetteSettings = field(default_factory=SilhouetteSettings)


#: The limb ends looked for on the silhouette (:mod:`.silhouette`) when lost: wrists and ankles
#: (with the elbows and knees too, the Pose2Sim cam01's elbows went astray from a wrong shoulder:
#: docs/tracking.md, session 20).
SILHOUETTE_JOINTS = frozenset(c for p, c in LIMB_BONES if p in {lower for _, lower in LIMB_BONES})


class TrackingPass:
    """State of one pass; see the module docstring.

    ``background`` is the static background model, (H, W) uint8 at working
    scale (:func:`~.background.median_background`), or None: no background check.
    After each step, ``bg_score`` and ``key_score`` (shape (16,), NaN where
    not computed) hold the scores of :func:`~.background.background_scores`.
    """

    def __init__(self, settings: PassSettings, background: np.ndarray | None = None):
        self.s = settings
        self.uv = np.full((NUM_JOINTS, 2), np.nan)
        self.alive = np.zeros(NUM_JOINTS, bool)
        self.hidden = np.zeros(NUM_JOINTS, bool)
        self.vel = np.zeros((NUM_JOINTS, 2))
        self.templates = TemplateBank(NUM_JOINTS, settings.patch_px, settings.album_size, settings.album_novelty)
        self.key_lengths = np.full(len(bone_lengths(self.uv)), np.nan)
        #: the torso's image height at the last keyframe (:func:`~.constraints.torso_height_px`)
        self.key_torso_px = float("nan")
        self.body_px = 0.0
        self.img = None
        self.lost_frames = np.zeros(NUM_JOINTS, int)
        self.predicted = np.zeros(NUM_JOINTS, bool)
        self.set_background(background)
        self.bg_score = np.full(NUM_JOINTS, np.nan)
        self.key_score = np.full(NUM_JOINTS, np.nan)
        #: per limb bone (index into LIMB_BONES): its band's patch when its lower joint was last seen
        self.band_patches: dict[int, np.ndarray] = {}
        #: whether the last step moved the joints with the torso's motion
        self.torso_followed = False

    def set_background(self, background: np.ndarray | None) -> None:
        """Take the static background model, (H, W) uint8 at working scale, or None."""
        #: the model, used by the parts' foreground test and the silhouette; ``background``: by
        #: the background check
        self.background_model = background
        self.background = background if self.s.background.enabled else None
        self._bg_blurred = None if background is None else silhouette.blurred(background)

    def _on_background(self, j: int, img: np.ndarray, uv: np.ndarray) -> bool:
        """Whether joint ``j`` at ``uv`` (working px) looks like the background model there; records the scores."""
        if self.background is None or self.templates.key[j] is None:
            return False
        self.bg_score[j], self.key_score[j] = background_scores(img, self.background, uv, self.templates.key[j],
                                                                   self.s.patch_px)
        return on_background(self.bg_score[j], self.key_score[j], self.s.background)

    def start(self, img: np.ndarray, uv_key: np.ndarray, hidden: np.ndarray | None = None) -> None:
        """Begin on keyframe image ``img`` (H, W) uint8 with joints ``uv_key`` (16, 2) (NaN: not tracked)."""
        self.img = img
        self.correct(img, uv_key, np.isfinite(uv_key[:, 0]) | (hidden if hidden is not None else False))

    def correct(self, img: np.ndarray, uv_key: np.ndarray, named: np.ndarray) -> None:
        """Apply a keyframe on the current image: named joints with a point are reset
        there (new keyframe template), named joints with NaN become hidden."""
        for j in np.flatnonzero(named):
            if np.all(np.isfinite(uv_key[j])):
                self.uv[j] = uv_key[j]
                self.alive[j] = True
                self.hidden[j] = False
                self.vel[j] = 0
                self.lost_frames[j] = 0
                self.templates.set_key(j, img, uv_key[j])
            else:
                self.alive[j] = False
                self.hidden[j] = True
            self.predicted[j] = False
        if np.isfinite(self.uv[:, 0]).any():
            self.take_key_geometry(self.uv)

    def take_key_geometry(self, uv: np.ndarray) -> None:
        """The keyframe's image geometry from points ``uv`` (16, 2) working px (NaN: not placed):
        the bone lengths it has (the others kept), the body size (never smaller) and the torso's
        height (kept where it has none), which the skeleton's checks measure against."""
        lengths = bone_lengths(uv)
        fresh = np.isfinite(lengths)
        self.key_lengths[fresh] = lengths[fresh]
        self.body_px = max(self.body_px, body_size_px(uv))
        torso = torso_height_px(uv)
        if np.isfinite(torso):
            self.key_torso_px = torso

    def output(self) -> np.ndarray:
        """Current positions, shape (16, 2): seen or predicted; NaN where missing."""
        return np.where((self.alive | self.predicted)[:, None], self.uv, np.nan)

    def _keep_in_reach(self, j: int) -> None:
        """Pull a predicted joint back onto the circle of ``reach`` x its keyframe bone length around its parent."""
        p = PARENTS[j]
        if p < 0 or not np.all(np.isfinite(self.uv[p])):
            return
        length = self.key_lengths[_BONE_OF[j]]
        d = self.uv[j] - self.uv[p]
        n = float(np.hypot(*d))
        limit = self.s.reach * length
        if np.isfinite(limit) and n > limit > 0:
            self.uv[j] = self.uv[p] + d * (limit / n)

    def step(self, img: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Track into the next image (grey (H, W) uint8, working scale).

        Returns
        -------
        uv : array, shape (16, 2), working pixels, NaN where lost
        confidence : array, shape (16,), in [0, 1] (0 where lost)
        status : array, shape (16,), int codes into :data:`STATUS_NAMES`
        """
        s = self.s
        h, w = img.shape[:2]
        status = np.full(NUM_JOINTS, STATUS["lost"], dtype=np.int16)
        status[self.hidden] = STATUS["hidden_by_user"]
        conf = np.zeros(NUM_JOINTS)
        self.bg_score[:] = np.nan
        self.key_score[:] = np.nan
        uv_prev = self.uv.copy()
        img_prev = self.img
        was_alive = self.alive.copy()

        # 1. Lucas-Kanade, forward and back, for seen joints and for lost ones
        #    (followed tentatively from where their neighbours put them: they may come back).
        #    The parts' corners (step 6) go in the same Lucas-Kanade call: one pair of pyramids.
        cand = np.flatnonzero(np.isfinite(uv_prev[:, 0]) & ~self.hidden)
        polygons = self._part_polygons(uv_prev, was_alive) if s.regions.enabled else []
        corners = regions.parts_corners(img_prev, polygons, s.regions, self.background_model)
        points0 = np.concatenate([uv_prev[cand]] + [c for c in corners if c is not None])
        uv_new = uv_prev.copy()
        fb = np.full(NUM_JOINTS, np.inf)
        score = np.full(NUM_JOINTS, np.nan)
        part_p1, part_fb = np.zeros((0, 2)), np.zeros(0)
        if len(points0):
            guess = np.concatenate([uv_prev[cand] + s.velocity_damping * self.vel[cand], points0[cand.size:]])
            p1, fb_c, ok = lk_forward_backward(img_prev, img, points0, guess, s.flow)
            part_p1, part_fb = p1[cand.size:], fb_c[cand.size:]
            p1, fb_c, ok = p1[:cand.size], fb_c[:cand.size], ok[:cand.size]
            uv_new[cand], fb[cand] = p1, fb_c
            for k, j in enumerate(cand):
                if not ok[k] or fb_c[k] > s.fb_max_px:
                    status[j] = STATUS["lost_flow"] if was_alive[j] else STATUS["lost"]
                    continue
                if not (0 <= p1[k, 0] <= w - 1 and 0 <= p1[k, 1] <= h - 1):
                    status[j] = STATUS["lost_edge"] if was_alive[j] else STATUS["lost"]
                    continue
                # 2. Appearance against the keyframe and recent templates (occlusion shows here).
                key, recent = self.templates.score(j, img, p1[k])
                score[j] = np.nan if np.isnan(key) and np.isnan(recent) else np.nanmax([key, recent])
                if np.isfinite(score[j]) and score[j] < s.ncc_min:
                    status[j] = STATUS["lost_appearance"] if was_alive[j] else STATUS["lost"]
                elif self._on_background(j, img, p1[k]):
                    # 2b. Slid onto the still background: flow and templates agree, the body is not there.
                    status[j] = STATUS["lost_background"] if was_alive[j] else STATUS["lost"]
                else:
                    status[j] = STATUS["tracked"] if was_alive[j] else STATUS["recovered"]
        alive = np.isin(status, (STATUS["tracked"], STATUS["recovered"]))

        # 3. The skeleton's constraints.
        jump, bone = check_step(uv_prev, uv_new, alive, score, self.key_lengths, self.body_px, s.limits)
        status[jump] = STATUS["lost_jump"]
        status[bone] = STATUS["lost_bone"]
        alive &= ~(jump | bone)

        # 4. Confidence: appearance x forward-backward agreement.
        sc = np.where(np.isfinite(score), np.clip(score, 0, 1), 0.5)
        conf[alive] = (sc * np.exp(-(np.where(np.isfinite(fb), fb, 0.0) / s.fb_sigma_px) ** 2))[alive]
        conf[status == STATUS["recovered"]] *= 0.7
        self.vel[alive] = uv_new[alive] - uv_prev[alive]
        self.uv[alive] = uv_new[alive]
        for j in np.flatnonzero(alive & (conf > s.ncc_update)):
            self.templates.update_recent(j, img, self.uv[j])
            if conf[j] > s.album_conf:
                self.templates.remember(j, img, self.uv[j])

        # 5. Lost joints are predicted: carried along rigidly with their parent
        #    (the bone keeps its last image vector), else with the mean motion
        #    of their seen neighbours; kept within reach of the parent.  Then
        #    they are searched for with their templates (not when occluded this
        #    frame: the occluder is in the way), else a wrist or ankle on the
        #    silhouette about its seen parent.
        lost = ~alive & ~self.hidden & np.isfinite(self.uv[:, 0])
        fg_cache: list = []
        for j in ROOT_FIRST:
            if not lost[j]:
                continue
            par = PARENTS[j]
            if par >= 0 and not self.hidden[par] and np.all(np.isfinite(self.uv[par])):
                self.uv[j] = uv_prev[j] + (self.uv[par] - uv_prev[par])
            else:
                nb = [k for k in _CHILDREN[j] if alive[k]]
                if nb:
                    self.uv[j] += np.mean([self.uv[k] - uv_prev[k] for k in nb], axis=0)
            self._keep_in_reach(j)
            self.vel[j] = 0
            occluded = status[j] == STATUS["lost_appearance"]
            if self.templates.key[j] is not None and not occluded and self._found_by_template(j, img, conf):
                alive[j] = True
                status[j] = STATUS["recovered"]
            elif (not occluded or s.silhouette.when_occluded) and self._found_on_silhouette(j, img, uv_prev, alive,
                                                                                            fg_cache):
                alive[j] = True
                status[j] = STATUS["recovered"]
                conf[j] = s.silhouette.confidence
        self.lost_frames = np.where(alive, 0, self.lost_frames + 1)
        predicted = ~alive & ~self.hidden & np.isfinite(self.uv[:, 0]) & (self.lost_frames <= s.predict_frames)
        conf[predicted] = s.predict_conf * (1 - self.lost_frames[predicted] / (s.predict_frames + 1))
        self.predicted = predicted
        self.alive = alive
        self.img = img

        # 6. The parts the joints belong to: torso and limb bones followed as regions.
        if s.regions.enabled:
            self._follow_parts(img_prev, img, uv_prev, was_alive, polygons,
                               regions.fit_parts(corners, part_p1, part_fb, s.regions))
            self._keep_limbs_long()
            self._carry_with_torso(conf)
        return self.output(), conf, status

    def _carry_with_torso(self, conf: np.ndarray) -> None:
        """Output the torso's lost joints past ``predict_frames`` while the torso is followed with
        at least ``torso_carry_min_seen`` of its members seen (their confidence ``torso_carry_conf``)."""
        r = self.s.regions
        if r.torso_carry_min_seen <= 0 or not self.torso_followed:
            return
        if self.alive[list(regions.TORSO_MEMBERS)].sum() < r.torso_carry_min_seen:
            return
        for j in regions.TORSO_MEMBERS:
            if not (self.alive[j] or self.hidden[j] or self.predicted[j]) and np.all(np.isfinite(self.uv[j])):
                self.predicted[j] = True
                conf[j] = r.torso_carry_conf

    def _found_by_template(self, j: int, img: np.ndarray, conf: np.ndarray) -> bool:
        """Search for lost joint ``j`` around its predicted place with its keyframe template and
        album looks; when one matches at ``recover_ncc`` (and not on the background), move it
        there, set its confidence and return True."""
        s = self.s
        radius = max(int(round(s.recover_frac * self.body_px)), s.flow.win_px)
        # the best match over the keyframe template and the album's looks (flat ones score NaN)
        hits = [h for h in (search(img, t, self.uv[j], radius) for t in self.templates.looks(j)) if np.isfinite(h[1])]
        found, best = max(hits, key=lambda h: h[1]) if hits else (np.full(2, np.nan), float("nan"))
        if not (np.isfinite(best) and best >= s.recover_ncc) or self._on_background(j, img, found):
            return False
        self.uv[j] = found
        if s.album_size > 0:
            # re-acquired, maybe by an album look: the recent template takes the look it has now
            self.templates.update_recent(j, img, found)
        conf[j] = 0.7 * best
        return True

    def _found_on_silhouette(self, j: int, img: np.ndarray, uv_prev: np.ndarray, alive: np.ndarray,
                             fg_cache: list) -> bool:
        """Look for lost limb end ``j`` on the silhouette (:mod:`.silhouette`) about its seen parent;
        when found (and not on the background), move it there and return True.  ``fg_cache``
        holds this frame's foreground mask once made."""
        ss = self.s.silhouette
        par = PARENTS[j]
        if not ss.enabled or self._bg_blurred is None or j not in SILHOUETTE_JOINTS or not alive[par]:
            return False
        key_len = self.key_lengths[_BONE_OF[j]]
        vec = uv_prev[j] - uv_prev[par]
        n = float(np.hypot(*vec))
        if not (np.isfinite(key_len) and np.isfinite(n) and n > 0):
            return False
        vec = vec * (np.clip(n, ss.min_length_frac * key_len, ss.max_length_frac * key_len) / n)
        if not fg_cache:
            fg_cache.append(silhouette.foreground_mask(img, self._bg_blurred, ss))
        torso = regions.torso_polygon(self.uv, 1.0)
        found = silhouette.find_limb_end(fg_cache[0], self.uv[par], vec, ss, torso)
        if found is None or self._on_background(j, img, found):
            return False
        self.uv[j] = found
        self.templates.update_recent(j, img, found)
        return True

    def _keep_limbs_long(self) -> None:
        """Push each limb bone's lower joint out to ``min_limb_frac`` x the bone's keyframe
        length from its upper joint, along the bone, where it came nearer (parents first).
        The keyframe lengths are scaled by the torso's image height now against at the keyframe
        (a body walking away from the camera shrinks in the image), never up: a torso that
        looks longer than at the keyframe leaves them."""
        frac = self.s.min_limb_frac
        if frac <= 0:
            return
        scale = torso_height_px(self.uv) / self.key_torso_px
        scale = min(scale, 1.0) if np.isfinite(scale) else 1.0
        for upper, lower in LIMB_BONES:
            if self.hidden[lower] or not np.all(np.isfinite(self.uv[[upper, lower]])):
                continue
            shortest = frac * scale * self.key_lengths[_BONE_OF[lower]]
            d = self.uv[lower] - self.uv[upper]
            n = float(np.hypot(*d))
            if np.isfinite(shortest) and 0 < n < shortest:
                self.uv[lower] = self.uv[upper] + d * (shortest / n)

    def _move_with_part(self, j: int, predicted_uv: np.ndarray, snap_px: float) -> None:
        """Joint ``j`` where its part's motion puts it: a seen joint only if it
        strayed farther than ``snap_px``; a lost one that is still placed always."""
        if self.hidden[j] or not np.all(np.isfinite(self.uv[j])):
            return
        if not self.alive[j] or np.hypot(*(self.uv[j] - predicted_uv)) > snap_px:
            self.uv[j] = predicted_uv

    def _part_polygons(self, uv_prev: np.ndarray, was_seen: np.ndarray) -> list:
        """The parts in the previous frame: the torso's polygon, then each limb bone's band (or None).

        ``uv_prev`` (16, 2) working px: the joints in the previous frame, seen or predicted;
        ``was_seen`` (16,) bool: which were seen (a limb band needs its upper joint seen)."""
        r = self.s.regions
        polygons = [regions.torso_polygon(uv_prev, r.torso_shrink)]
        for upper, lower in LIMB_BONES:
            ends = r.limbs and was_seen[upper] and np.all(np.isfinite(uv_prev[[upper, lower]]))
            polygons.append(regions.limb_band(uv_prev[upper], uv_prev[lower], r) if ends else None)
        return polygons

    def _follow_parts(self, img_prev: np.ndarray, img: np.ndarray, uv_prev: np.ndarray, was_seen: np.ndarray,
                      polygons: list, motions: list) -> None:
        """Move the joints with the torso and limb bones (:mod:`.regions`), parents first.

        ``polygons`` : :meth:`_part_polygons` of ``uv_prev`` and ``was_seen``; ``motions`` :
        each part's similarity from ``img_prev`` to ``img`` (:func:`.regions.fit_parts`)."""
        r = self.s.regions
        torso, *limbs = motions
        members = [j for j in regions.TORSO_MEMBERS if np.all(np.isfinite(uv_prev[j]))]
        self.torso_followed = torso is not None and self._coherent(torso, uv_prev, members)
        if self.torso_followed:
            for j in members:
                self._move_with_part(j, regions.apply(torso, uv_prev[j]), r.torso_snap_px)
        for b, ((upper, lower), band, A) in enumerate(zip(LIMB_BONES, polygons[1:], limbs)):
            if A is None:
                continue
            if was_seen[lower]:
                self.band_patches[b] = regions.band_patch(img_prev, band)
            elif not self._band_unchanged(b, img, regions.apply(A, band)):
                continue                 # something else is in front of the band now
            if self._coherent(A, uv_prev, [upper]):
                self._move_with_part(lower, regions.apply(A, uv_prev[lower]), r.limb_snap_px)

    def _band_unchanged(self, b: int, img: np.ndarray, band: np.ndarray) -> bool:
        """Whether limb bone ``b``'s band (4, 2) working px in ``img`` looks as when its lower joint
        was last seen (NCC >= ``band_min_ncc``; a flat band or none stored: False)."""
        stored = self.band_patches.get(b)
        if stored is None:
            return False
        score = ncc(stored, regions.band_patch(img, band))
        return bool(score >= self.s.regions.band_min_ncc)      # NaN (flat) fails

    def _coherent(self, A: np.ndarray, uv_prev: np.ndarray, members: list) -> bool:
        """Whether the seen ``members`` moved with the part's motion ``A``: their
        median distance from where it puts them is within ``coherence_px`` (no
        seen member: True).  Points that are not a body (independent patches)
        fail this, and their part is not used."""
        seen = [j for j in members if self.alive[j] and np.all(np.isfinite(self.uv[j]))]
        if not seen:
            return True
        d = np.hypot(*(self.uv[seen] - regions.apply(A, uv_prev[seen])).T)
        return bool(np.median(d) <= self.s.regions.coherence_px)
