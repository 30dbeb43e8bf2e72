"""Tracking the 16 joints through a video from the user's keyframes.

A forward pass (:class:`~.passes.TrackingPass`) runs from frame 0 through
the whole video; at every later keyframe the user's points replace the
tracked ones.  Between two keyframes a backward pass runs from the later
keyframe to the earlier one, and the two are blended per joint and frame,
each weighted by its confidence and by its closeness in time to the
keyframe it started from (re-tracking between keyframes).  A joint a
pass loses is predicted (carried with its parent) for a few frames, with
low confidence; lost longer, and where no pass has it, it is missing (NaN,
confidence 0).

Flow runs on a downscaled grey copy of each frame (``flow_scale``); all
results are returned in full-resolution pixels, (u, v) = (column, row),
origin at the centre of the top-left pixel.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
from tqdm import tqdm

from ..errors import InputError
from ..io.annotations import Annotations
from ..io.jsonio import write_json_atomic
from ..io.tracks import Tracks
from ..skeleton import NUM_JOINTS
from .background import median_background, sample_indices
from .passes import LOST_CODES, STATUS, STATUS_NAMES, PassSettings, TrackingPass

#: Frames taller or wider than this are downscaled for flow (by a power of two).
AUTO_SCALE_MAX_SIDE_PX = 1100


@dataclass(frozen=True)
class TrackOptions:
    """How to track.

    flow_scale : working scale for flow (0.5 = half resolution); None picks
        the largest power of two 1/2^k that brings the longer image side to
        at most :data:`AUTO_SCALE_MAX_SIDE_PX`
    agree_px : forward and backward results closer than this (full-res
        pixels) are averaged; farther apart, the better-weighted one wins
    passes : settings of each pass (working-scale pixels)
    """

    flow_scale: float | None = None
    agree_px: float = 6.0
    passes: PassSettings = field(default_factory=PassSettings)


@dataclass
class TrackResult:
    """Tracks plus how each point came about.

    Attributes
    ----------
    tracks : Tracks, full-resolution pixels, NaN where missing; confidence in [0, 1]
    status : array, shape (N, 16), int codes into :data:`STATUS_NAMES`
    flow_scale : working scale used for flow
    seconds : wall time of tracking, decoding included
    cpu_seconds : CPU time of this process during tracking (all its threads),
        decoding included: unlike wall time, not inflated by other load
    """

    tracks: Tracks
    status: np.ndarray
    flow_scale: float
    seconds: float
    cpu_seconds: float = float("nan")

    @property
    def frames_per_s(self) -> float:
        return self.tracks.n_frames / self.seconds if self.seconds > 0 else float("inf")

    @property
    def frames_per_cpu_s(self) -> float:
        """Frames per second of CPU time (per core when OpenCV runs on one thread)."""
        return self.tracks.n_frames / self.cpu_seconds if self.cpu_seconds > 0 else float("inf")

    def to_dict(self) -> dict:
        out = self.tracks.to_dict()
        out["status"] = [[STATUS_NAMES[c] for c in row] for row in self.status]
        out["tracker"] = {"method": "humanimation.track (pyramidal LK + forward-backward + NCC + background check + skeleton checks + torso and limb bands as regions + short skeleton prediction + re-acquisition by an album of each joint's looks)",
                          "flow_scale": self.flow_scale}
        return out

    def longest_loss(self) -> np.ndarray:
        """Shape (16,): the most consecutive frames each joint was missing."""
        missing = ~np.all(np.isfinite(self.tracks.uv), axis=-1)
        return longest_runs(missing)


def longest_runs(mask: np.ndarray) -> np.ndarray:
    """For mask shape (N, J) bool: the longest run of True per column, shape (J,) int."""
    best = np.zeros(mask.shape[1], int)
    run = np.zeros(mask.shape[1], int)
    for row in mask:
        run = np.where(row, run + 1, 0)
        best = np.maximum(best, run)
    return best


def save_track_result(path, result: TrackResult, *, force: bool = True):
    """Write the tracks file (``humanimation/tracks@1`` plus per-point ``status``)."""
    return write_json_atomic(path, result.to_dict(), force=force)


def auto_flow_scale(image_size: tuple[int, int]) -> float:
    scale = 1.0
    while max(image_size) * scale > AUTO_SCALE_MAX_SIDE_PX:
        scale /= 2
    return scale


def to_work(uv_px: np.ndarray, scale: float) -> np.ndarray:
    """Full-resolution pixels -> working pixels (pixel centres map to pixel centres)."""
    return (np.asarray(uv_px, float) + 0.5) * scale - 0.5


def from_work(uv_work: np.ndarray, scale: float) -> np.ndarray:
    return (np.asarray(uv_work, float) + 0.5) / scale - 0.5


def _work_image(frame: np.ndarray, scale: float) -> np.ndarray:
    gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    if scale == 1.0:
        return np.ascontiguousarray(gray)
    h, w = gray.shape
    return cv2.resize(gray, (int(round(w * scale)), int(round(h * scale))), interpolation=cv2.INTER_AREA)


def background_model(frame_at: Callable[[int], np.ndarray], n_frames: int, scale: float) -> np.ndarray:
    """Static background at working scale: the median of evenly spaced frames.

    ``frame_at(t)`` returns frame t, (H, W) uint8 grey or (H, W, 3) uint8 RGB;
    the result is (H * scale, W * scale) uint8 (:mod:`.background`).
    """
    return median_background([_work_image(frame_at(int(t)), scale) for t in sample_indices(n_frames)])


def uses_background(settings: PassSettings) -> bool:
    """Whether a pass with ``settings`` uses the background model: the background check, the
    silhouette (:mod:`.silhouette`) or the parts' foreground test (:mod:`.regions`)."""
    return settings.background.enabled or settings.silhouette.enabled or settings.regions.enabled


def track(frames, annotations: Annotations, *, n_frames: int, image_size: tuple[int, int], fps: float,
          options: TrackOptions | None = None, progress: bool = True,
          background: np.ndarray | None = None) -> TrackResult:
    """Track the annotated joints through a sequence of frames.

    Parameters
    ----------
    frames : iterable of images, each (H, W) uint8 grey or (H, W, 3) uint8
        RGB, frames 0, 1, ... in order (for example
        ``FrameSource.frames(gray=True)``); when it is a sequence (a list),
        the background model is built from it
    annotations : keyframes; frame 0 places all 16 joints
    n_frames : number of frames to track (the iterable may be longer)
    image_size : (W, H) pixels of the frames
    fps : frames per second, stored in the tracks
    options : :class:`TrackOptions`
    progress : show a tqdm progress bar
    background : static background model, working scale, (H, W) uint8
        (:func:`background_model`); None: built from ``frames`` if it is a
        sequence (and something uses it: :func:`uses_background`), else no
        background check, no silhouette, parts without the foreground test

    Returns
    -------
    TrackResult
    """
    opts = options or TrackOptions()
    if n_frames <= 0:
        raise InputError("nothing to track: the video has no frames")
    annotations.check_fits(image_size, None, "tracking")
    keyframes = [t for t in annotations.frames if t < n_frames]
    later = keyframes[1:]
    scale = opts.flow_scale or auto_flow_scale(image_size)
    if not (0 < scale <= 1):
        raise InputError(f"flow scale must be in (0, 1], got {scale}")

    uv = np.full((n_frames, NUM_JOINTS, 2), np.nan)      # working pixels until the end
    conf = np.zeros((n_frames, NUM_JOINTS))
    status = np.full((n_frames, NUM_JOINTS), STATUS["lost"], dtype=np.int16)
    fwd = TrackingPass(opts.passes)
    segment: list[np.ndarray] = []   # working images since the last keyframe, kept for the backward pass
    seg_start = 0
    t0, c0 = time.perf_counter(), time.process_time()
    if background is None and uses_background(opts.passes) and isinstance(frames, Sequence) and len(frames):
        background = background_model(frames.__getitem__, min(n_frames, len(frames)), scale)
    fwd.set_background(background)
    count = 0
    with tqdm(total=n_frames, desc="tracking", unit="frame", disable=not progress, leave=False) as bar:
        for t, frame in enumerate(frames):
            if t >= n_frames:
                break
            if t == 0 and (frame.shape[1], frame.shape[0]) != tuple(image_size):
                raise InputError(f"frames are {frame.shape[1]}x{frame.shape[0]} px, expected "
                                 f"{image_size[0]}x{image_size[1]}")
            img = _work_image(frame, scale)
            if t == 0:
                uv0, _ = annotations.points(0)
                fwd.start(img, to_work(uv0, scale))
                uv[0], conf[0], status[0] = fwd.output(), 1.0, STATUS["keyframe"]
            else:
                uv[t], conf[t], status[t] = fwd.step(img)
            if later and t == later[0]:
                later.pop(0)
                uvk, named = annotations.points(t)
                uvk_w = to_work(uvk, scale)
                segment.append(img)
                _backward(segment, seg_start, uvk_w, uv, conf, status, opts, scale, fwd.background)
                fwd.correct(img, uvk_w, named)
                placed = named & np.isfinite(uvk[:, 0])
                hidden = named & ~placed
                uv[t, placed], conf[t, placed], status[t, placed] = uvk_w[placed], 1.0, STATUS["keyframe"]
                uv[t, hidden], conf[t, hidden], status[t, hidden] = np.nan, 0.0, STATUS["hidden_by_user"]
                segment, seg_start = [img], t
            elif later:
                segment.append(img)
            count += 1
            bar.update(1)
    if count < n_frames:
        raise InputError(f"the video gave {count} frames, {n_frames} expected")
    seconds, cpu_seconds = time.perf_counter() - t0, time.process_time() - c0
    uv_px = from_work(uv, scale)
    conf[~np.all(np.isfinite(uv_px), axis=-1)] = 0.0
    tracks = Tracks(uv_px, tuple(image_size), float(fps), np.clip(conf, 0, 1))
    return TrackResult(tracks, status, scale, seconds, cpu_seconds)


def _backward(segment, seg_start, uvk_w, uv, conf, status, opts: TrackOptions, scale: float,
              background: np.ndarray | None) -> None:
    """Track from the keyframe at the end of ``segment`` back to its start; blend into uv/conf/status."""
    t_end = seg_start + len(segment) - 1
    if not np.isfinite(uvk_w[:, 0]).any() or len(segment) < 3:
        return
    bw = TrackingPass(opts.passes, background)
    # The backward pass knows the whole skeleton at the keyframe (user points,
    # forward results elsewhere) for its constraints, but only re-tracks the
    # joints the user placed there.
    start = np.where(np.isfinite(uvk_w), uvk_w, uv[t_end])
    bw.start(segment[-1], np.where(np.isfinite(uvk_w), uvk_w, np.nan))
    bw.take_key_geometry(start)
    agree_w = opts.agree_px * scale
    span = t_end - seg_start
    for i in range(len(segment) - 2, 0, -1):
        t = seg_start + i
        uv_b, conf_b, st_b = bw.step(segment[i])
        for j in np.flatnonzero(np.isfinite(uvk_w[:, 0])):
            f_ok = np.isfinite(uv[t, j, 0])
            b_ok = np.isfinite(uv_b[j, 0])
            if not b_ok:
                continue
            wb = conf_b[j] * (t - seg_start) / span
            if not f_ok:
                uv[t, j], conf[t, j], status[t, j] = uv_b[j], conf_b[j], st_b[j]
                continue
            wf = conf[t, j] * (t_end - t) / span
            if wf + wb <= 0:
                continue
            if np.linalg.norm(uv[t, j] - uv_b[j]) <= agree_w:
                uv[t, j] = (wf * uv[t, j] + wb * uv_b[j]) / (wf + wb)
                conf[t, j] = (wf * conf[t, j] + wb * conf_b[j]) / (wf + wb)
                status[t, j] = STATUS["blended"]
            elif wb > wf:
                uv[t, j], conf[t, j], status[t, j] = uv_b[j], 0.5 * conf_b[j], st_b[j]
            else:
                conf[t, j] *= 0.5


def track_source(source, annotations: Annotations, *, options: TrackOptions | None = None,
                 progress: bool = True, max_frames: int | None = None) -> TrackResult:
    """:func:`track` on a :class:`~humanimation.video.FrameSource` (video or image folder)."""
    n = source.n_frames if max_frames is None else min(max_frames, source.n_frames)
    annotations.check_fits(source.image_size, None, source.info.path)
    if annotations.frames[-1] >= source.n_frames:
        raise InputError(f"{source.info.path}: keyframe {annotations.frames[-1]} is past the video's "
                         f"last frame {source.n_frames - 1}")
    opts = options or TrackOptions()
    background = None
    if uses_background(opts.passes):
        scale = opts.flow_scale or auto_flow_scale(source.image_size)
        if not (0 < scale <= 1):
            raise InputError(f"flow scale must be in (0, 1], got {scale}")
        background = background_model(lambda t: source.frame(t, gray=True), n, scale)
    return track(source.frames(0, n, gray=True), annotations, n_frames=n, image_size=source.image_size,
                 fps=source.fps, options=opts, progress=progress, background=background)


__all__ = ["track", "track_source", "TrackOptions", "TrackResult", "save_track_result", "longest_runs", "background_model",
           "LOST_CODES", "STATUS_NAMES"]
