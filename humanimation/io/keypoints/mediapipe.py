"""MediaPipe Pose landmarks (33, BlazePose), as JSON or CSV.

MediaPipe itself writes no file; what is read here is what its two Python
APIs give, dumped the usual ways (sources on docs/keypoints.md):

JSON
    - a list of frames, or ``{"frames": [...], "image_size": [W, H], "fps": 30}``
      (``image_width``/``image_height`` also accepted);
    - each frame one of: the 33 landmarks as a list of
      ``{"x", "y", "z", "visibility", "presence"}`` (Tasks API
      ``PoseLandmarkerResult.pose_landmarks[0]`` through ``dataclasses.asdict``);
      a list of such lists (all poses of the Tasks API: the most visible is kept);
      ``{"landmark": [...]}`` (``MessageToJson`` of the legacy
      ``results.pose_landmarks``); ``{"pose_landmarks": ...}`` or
      ``{"landmarks": ...}`` holding either; ``null`` or ``[]`` when no one was found.
CSV
    - long: one row per frame and landmark, columns ``frame, landmark, x, y``
      and optionally ``z, visibility, presence`` (``landmark`` an index 0-32 or a
      PoseLandmark name such as ``left_shoulder``);
    - wide: one row per frame, columns ``<landmark>_x, <landmark>_y`` (and
      ``_z``, ``_visibility``), ``<landmark>`` a name or an index, optional ``frame``.

Coordinates: MediaPipe's are normalised, x by the image width and y by its
height, 0 at the left/top edge.  Convention: u = x W - 0.5, v = y H - 0.5
(pixel centres at whole numbers, docs/conventions.md); x = 0.5 on a
1280-wide image is u = 639.5.  A file whose x or y go beyond [-1, 2] is
taken to hold pixels already.  Confidence is ``visibility`` (else
``presence``, else 1).  "left" is the person's left.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np

from ...checks import existing_file
from ...errors import InputError
from ._common import RawKeypoints, check_fps, check_image_size, number, pick_person
from ..jsonio import read_json
from .mapping import MEDIAPIPE33

K = MEDIAPIPE33.n_keypoints
NAMES = MEDIAPIPE33.keypoints
_NAME_INDEX = {n: i for i, n in enumerate(NAMES)}

#: Coordinates within this range are taken as normalised, beyond it as pixels.
NORMALISED_RANGE = (-1.0, 2.0)


def _landmark_list(lms, where: str) -> tuple[np.ndarray, np.ndarray]:
    """33 landmark objects -> xy (33, 2) as written, confidence (33,)."""
    if len(lms) != K:
        raise InputError(f"{where}: expected {K} MediaPipe landmarks, got {len(lms)}")
    xy = np.full((K, 2), np.nan)
    conf = np.ones(K)
    for j, lm in enumerate(lms):
        w = f"{where}, landmark {NAMES[j]}"
        if not isinstance(lm, dict):
            raise InputError(f"{w}: expected an object with 'x' and 'y', got {type(lm).__name__}")
        if "x" not in lm or "y" not in lm:
            raise InputError(f"{w}: no 'x'/'y'")
        xy[j] = number(lm["x"], w + ", x"), number(lm["y"], w + ", y")
        for key in ("visibility", "presence"):
            if lm.get(key) is not None:
                conf[j] = number(lm[key], f"{w}, {key}")
                break
    return xy, np.nan_to_num(conf, nan=0.0)


def _frame(fr, where: str, min_confidence: float):
    """One frame entry -> (xy (33, 2), conf (33,)) or None (no one found)."""
    if fr is None:
        return None
    if isinstance(fr, dict):
        for key in ("landmark", "pose_landmarks", "landmarks"):
            if key in fr:
                return _frame(fr[key], where, min_confidence)
        raise InputError(f"{where}: not MediaPipe landmarks (expected 'landmark', 'pose_landmarks' or 'landmarks')")
    if not isinstance(fr, list):
        raise InputError(f"{where}: expected a list of {K} landmarks, got {type(fr).__name__}")
    if not fr:
        return None
    if isinstance(fr[0], (list, dict)) and (isinstance(fr[0], list) or "landmark" in fr[0]):  # several poses
        poses = [p for p in (_frame(p, f"{where}, pose {i}", min_confidence) for i, p in enumerate(fr)) if p]
        best = pick_person([(xy, c) for xy, c in poses], min_confidence)
        return None if best is None else poses[best]
    return _landmark_list(fr, where)


def _read_json(path, min_confidence):
    obj = read_json(path, "MediaPipe file")
    size = fps = None
    if isinstance(obj, dict) and "frames" in obj:
        frames = obj["frames"]
        if obj.get("image_size") is not None:
            size = check_image_size(obj["image_size"], f"{path}: 'image_size'")
        elif obj.get("image_width") is not None or obj.get("image_height") is not None:
            size = check_image_size((obj.get("image_width"), obj.get("image_height")),
                                    f"{path}: 'image_width'/'image_height'")
        if obj.get("fps") is not None:
            fps = check_fps(obj["fps"], str(path))
    elif isinstance(obj, dict):
        frames = [obj]
    elif isinstance(obj, list) and obj and isinstance(obj[0], dict) and "x" in obj[0]:
        frames = [obj]                                   # the landmarks of one image
    else:
        frames = obj
    if not isinstance(frames, list):
        raise InputError(f"{path}: 'frames' must be a list, got {type(frames).__name__}")
    if not frames:
        raise InputError(f"{path}: MediaPipe file has no frames")
    xy = np.full((len(frames), K, 2), np.nan)
    conf = np.zeros((len(frames), K))
    for t, fr in enumerate(frames):
        got = _frame(fr, f"{path}: frame {t}", min_confidence)
        if got is not None:
            xy[t], conf[t] = got
    return xy, conf, size, fps


_FRAME_COLS = ("frame", "frame_index", "frame_idx", "frame_id", "frame_number")
_LANDMARK_COLS = ("landmark", "landmark_index", "landmark_id", "landmark_name", "keypoint", "name", "id")


def csv_number(value: str, where: str) -> float:
    """A CSV cell as a float: empty or "nan" is NaN (missing); anything else
    must be a finite number, or an InputError naming ``where``."""
    v = value.strip()
    if v == "" or v.lower() == "nan":
        return math.nan
    try:
        x = float(v)
    except ValueError:
        raise InputError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{where}: expected a finite number, got {value!r}")
    return x


def _landmark_id(value: str, where: str) -> int:
    v = value.strip().lower()
    if v in _NAME_INDEX:
        return _NAME_INDEX[v]
    if v.isdigit() and int(v) < K:
        return int(v)
    raise InputError(f"{where}: unknown landmark {value!r} (expected 0-{K - 1} or a name such as 'left_shoulder')")


def read_csv_rows(path, what: str) -> list[list[str]]:
    """All rows of a CSV file, with messages naming the file."""
    p = existing_file(path, what)
    try:
        with open(p, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if any(c.strip() for c in r)]
    except UnicodeDecodeError:
        raise InputError(f"{what} {p} is not a UTF-8 text file") from None
    except csv.Error as e:
        raise InputError(f"{what} {p} is not valid CSV: {e}") from None
    if not rows:
        raise InputError(f"{what} {p} is empty")
    return rows


def _read_csv(path):
    rows = read_csv_rows(path, "MediaPipe CSV file")
    header = [h.strip().lower() for h in rows[0]]
    body = rows[1:]
    if not body:
        raise InputError(f"{path}: MediaPipe CSV file has a header but no rows")
    col = {h: i for i, h in enumerate(header)}
    fcol = next((col[c] for c in _FRAME_COLS if c in col), None)
    lcol = next((col[c] for c in _LANDMARK_COLS if c in col), None)

    def get(row, i, where):
        if i >= len(row):
            raise InputError(f"{where}: the row has {len(row)} cells, expected {len(header)}")
        return row[i]

    if lcol is not None:                                       # long format
        for need in ("x", "y"):
            if need not in col:
                raise InputError(f"{path}: MediaPipe CSV has a landmark column but no '{need}' column")
        if fcol is None:
            raise InputError(f"{path}: MediaPipe CSV in long format needs a 'frame' column")
        ccol = col.get("visibility", col.get("presence"))
        entries = []
        for r, row in enumerate(body, start=2):
            where = f"{path}: line {r}"
            t = csv_number(get(row, fcol, where), where + ", frame")
            if (math.isnan(t) or t < 0 or t != int(t) or t > 10_000_000):
                raise InputError(f"{where}: frame must be a whole number >= 0, got {get(row, fcol, where)!r}")
            j = _landmark_id(get(row, lcol, where), where)
            where = f"{where} (frame {int(t)}), landmark {NAMES[j]}"
            x, y = csv_number(get(row, col["x"], where), where + ", x"), csv_number(get(row, col["y"], where), where + ", y")
            c = csv_number(get(row, ccol, where), where + ", visibility") if ccol is not None else 1.0
            entries.append((t, j, x, y, c))
        frames = sorted({int(e[0]) for e in entries})
        first = frames[0]
        n = frames[-1] - first + 1
        xy = np.full((n, K, 2), np.nan)
        conf = np.zeros((n, K))
        for t, j, x, y, c in entries:
            xy[int(t) - first, j] = x, y
            conf[int(t) - first, j] = np.nan_to_num(c, nan=0.0)
        return xy, conf

    pat = re.compile(r"^(.+?)_(x|y|z|visibility|presence)$")   # wide format
    cols = {}
    for i, h in enumerate(header):
        m = pat.match(h)
        if m:
            name = m.group(1)
            j = _NAME_INDEX.get(name, int(name) if name.isdigit() and int(name) < K else None)
            if j is not None:
                cols[(j, m.group(2))] = i
    missing = [NAMES[j] for j in range(K) if (j, "x") not in cols or (j, "y") not in cols]
    if missing:
        raise InputError(f"{path}: not a MediaPipe CSV: no x/y columns for landmarks {missing[:5]}"
                         f"{' ...' if len(missing) > 5 else ''} (expected 'left_shoulder_x', ... or "
                         f"columns 'frame, landmark, x, y')")
    xy = np.full((len(body), K, 2), np.nan)
    conf = np.ones((len(body), K))
    for t, row in enumerate(body):
        for j in range(K):
            where = f"{path}: line {t + 2} (frame {t}), landmark {NAMES[j]}"
            xy[t, j] = (csv_number(get(row, cols[(j, "x")], where), where + ", x"),
                        csv_number(get(row, cols[(j, "y")], where), where + ", y"))
            for key in ("visibility", "presence"):
                if (j, key) in cols:
                    conf[t, j] = csv_number(get(row, cols[(j, key)], where), f"{where}, {key}")
                    break
    return xy, np.nan_to_num(conf, nan=0.0)


def read_mediapipe(path, *, image_size=None, min_confidence: float = 0.3) -> RawKeypoints:
    """Read MediaPipe Pose landmarks from JSON or CSV.

    Parameters
    ----------
    image_size : (width, height) pixels, needed to turn normalised
        coordinates into pixels unless the file gives it (JSON only)

    Returns
    -------
    RawKeypoints with points (N, 33, 2) pixels.  When the coordinates are
    normalised and no image size is known, :class:`InputError`.
    """
    p = Path(path)
    if p.suffix.lower() == ".csv":
        xy, conf = _read_csv(p)
        size, fps = None, None
    else:
        xy, conf, size, fps = _read_json(p, min_confidence)
    if image_size is not None:
        size = check_image_size(image_size, "--image-size")
    finite = xy[np.isfinite(xy)]
    if finite.size == 0:
        raise InputError(f"{path}: no landmark in any frame")
    normalised = bool(np.all((finite >= NORMALISED_RANGE[0]) & (finite <= NORMALISED_RANGE[1])))
    if normalised:
        if size is None:
            from ._common import video_beside, video_size_fps
            video = video_beside(p)
            info = video_size_fps(video) if video else None
            if info is None:
                raise InputError(f"{path}: MediaPipe coordinates are normalised to the image; give its size "
                                 f"(--image-size WIDTH HEIGHT)")
            size, fps = info[0], fps or info[1]
        xy = xy * np.array(size, dtype=float) - 0.5
    return RawKeypoints(xy, np.clip(conf, 0.0, 1.0), MEDIAPIPE33, size, fps)
