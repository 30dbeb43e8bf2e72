"""Human3.6M-style 17-joint 2D keypoints in a NumPy ``.npz``.

Read: one array of shape (N, 17, 2) (pixels) or (N, 17, 3) (pixels and a
confidence), under the key ``keypoints``, ``positions_2d``, ``poses_2d``,
``keypoints_2d``, ``kps2d`` or ``joints_2d`` (else the only array of that
shape in the file).  Optional keys: ``image_size`` ([W, H]) or
``res_w``/``res_h`` (VideoPose3D's camera fields), ``fps``, and ``layout``
("h36m", the default, or "coco" for VideoPose3D custom-video files, whose
17 points are in COCO order).

Not read: pickled Python objects (VideoPose3D's dataset files
``data_2d_h36m_*.npz`` hold a dict of subjects and actions that way).
Unpickling a file can run code, so such a file is refused with a message
saying how to extract one sequence: ``np.savez(out, keypoints=arr)``.
"""

from __future__ import annotations

import zipfile

import numpy as np

from ...checks import existing_file
from ...errors import InputError
from ._common import RawKeypoints, check_fps, check_image_size
from .mapping import COCO17, H36M17

KEYS = ("keypoints", "positions_2d", "poses_2d", "keypoints_2d", "kps2d", "joints_2d")


def _scalar(arr, key, path):
    a = np.asarray(arr)
    if a.dtype.kind not in "iuf" or a.size != 1:
        raise InputError(f"{path}: '{key}' must be one number, got an array of shape {a.shape} ({a.dtype})")
    return float(a.ravel()[0])


def read_h36m(path, *, min_confidence: float = 0.3) -> RawKeypoints:
    """Read a 17-joint npz (module doc).  Returns points (N, 17, 2) pixels."""
    p = existing_file(path, "keypoint file")
    if p.stat().st_size == 0:
        raise InputError(f"npz file {p} is empty")
    try:
        data = np.load(p, allow_pickle=False)
    except ValueError as e:
        raise InputError(f"{p}: cannot read as .npz ({e})") from None
    except (OSError, EOFError, zipfile.BadZipFile) as e:
        raise InputError(f"{p}: not a readable .npz file ({e})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise InputError(f"{p}: a single .npy array, not an .npz with named arrays (expected key 'keypoints')")
    with data:
        try:
            arrays = {k: data[k] for k in data.files}
        except ValueError as e:
            if "pickle" in str(e).lower():
                raise InputError(f"{p}: holds pickled Python objects (like VideoPose3D's dataset files), which "
                                 f"are not loaded because unpickling can run code; save one sequence as a plain "
                                 f"array: np.savez(out, keypoints=arr)") from None
            raise InputError(f"{p}: cannot read an array ({e})") from None
        except (OSError, EOFError, zipfile.BadZipFile) as e:
            raise InputError(f"{p}: damaged .npz file ({e})") from None
    key = next((k for k in KEYS if k in arrays), None)
    if key is None:
        shaped = [k for k, a in arrays.items() if a.ndim == 3 and a.shape[1] == 17 and a.shape[2] in (2, 3)]
        if len(shaped) != 1:
            raise InputError(f"{p}: no keypoint array (expected one of the keys {list(KEYS)}); "
                             f"keys in the file: {sorted(arrays)}")
        key = shaped[0]
    arr = arrays[key]
    if arr.dtype.kind not in "iuf":
        raise InputError(f"{p}: '{key}' must hold numbers, got dtype {arr.dtype}")
    if arr.ndim == 4 and arr.shape[0] == 1:
        arr = arr[0]
    if arr.ndim != 3 or arr.shape[1] != 17 or arr.shape[2] not in (2, 3):
        raise InputError(f"{p}: '{key}' must have shape (frames, 17, 2) or (frames, 17, 3), got {arr.shape}"
                         + (" (17 joints expected)" if arr.ndim == 3 and arr.shape[1] != 17 else ""))
    if arr.shape[0] == 0:
        raise InputError(f"{p}: '{key}' has no frames")
    arr = arr.astype(float)
    bad = np.argwhere(np.isinf(arr))
    if bad.size:
        t, j = bad[0][:2]
        raise InputError(f"{p}: '{key}' frame {t}, joint {H36M17.keypoints[j]}: not a finite number ({arr[t, j]})")
    pts = arr[..., :2]
    conf = arr[..., 2] if arr.shape[2] == 3 else np.where(np.all(np.isfinite(pts), axis=-1), 1.0, 0.0)
    layout = H36M17
    if "layout" in arrays:
        name = str(arrays["layout"]).lower()
        if name not in ("h36m", "coco"):
            raise InputError(f"{p}: 'layout' must be 'h36m' or 'coco', got {name!r}")
        layout = COCO17 if name == "coco" else H36M17
    size = None
    if "image_size" in arrays:
        size = check_image_size(np.asarray(arrays["image_size"]).ravel().tolist(), f"{p}: 'image_size'")
    elif "res_w" in arrays and "res_h" in arrays:
        size = check_image_size((_scalar(arrays["res_w"], "res_w", p), _scalar(arrays["res_h"], "res_h", p)),
                                f"{p}: 'res_w'/'res_h'")
    fps = check_fps(_scalar(arrays["fps"], "fps", p), str(p)) if "fps" in arrays else None
    return RawKeypoints(pts, np.clip(np.nan_to_num(conf, nan=0.0), 0.0, 1.0), layout, size, fps)
