"""DeepLabCut CSV: three (or four) header rows, then one row per frame.

Format (DeepLabCut docs, "Analyze videos" output and ``CollectedData_*.csv``)::

    scorer,     DLC_resnet50_humanMay1shuffle1_100000, DLC_..., DLC_..., ...
    [individuals, person1, person1, person1, ...]          (multi-animal projects)
    bodyparts,  nose, nose, nose, shoulder1, ...
    coords,     x, y, likelihood, x, y, likelihood, ...
    0,          512.3, 230.1, 0.998, ...

Leading index columns (the frame number, or ``labeled-data, video, image``
in labelled-data files) are the cells left of the first ``x``.  Labelled
data has no likelihood column: a labelled point counts as confidence 1.
Coordinates are pixels; empty cells are missing points.  With several
individuals the most confident/largest per frame is kept.

Body part names are the user's own, so they are mapped onto this
project's vocabulary (:data:`.mapping.GENERIC_PARTS`) by a table:
:func:`default_bodypart_table` (documented on docs/keypoints.md), or a
``bodypart_map`` given by the user (a dict, or a JSON file of
``{"dlc name": "our name"}``; an empty string ignores a part).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from ...errors import InputError
from ._common import RawKeypoints, pick_person
from .mapping import GENERIC, GENERIC_PARTS
from .mediapipe import csv_number, read_csv_rows

#: DeepLabCut's "full_human" model-zoo body parts (DeeperCut/LSP order, where
#: "1" is the person's right and "2" the left).
FULL_HUMAN = {
    "ankle1": "right_ankle", "knee1": "right_knee", "hip1": "right_hip",
    "hip2": "left_hip", "knee2": "left_knee", "ankle2": "left_ankle",
    "wrist1": "right_wrist", "elbow1": "right_elbow", "shoulder1": "right_shoulder",
    "shoulder2": "left_shoulder", "elbow2": "left_elbow", "wrist2": "left_wrist",
    "chin": "chin", "forehead": "forehead",
}

_PARTS = ("shoulder", "elbow", "wrist", "hip", "knee", "ankle", "eye", "ear")
_OTHER = {"nose": "nose", "neck": "neck", "head": "head", "headcenter": "head", "headcentre": "head",
          "headtop": "head_top", "topofhead": "head_top", "top": "head_top", "crown": "head_top",
          "upperneck": "upper_neck", "chin": "chin", "forehead": "forehead", "thorax": "neck"}


def _squash(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", name.lower())


def default_bodypart_table() -> dict[str, str]:
    """Squashed DLC body part name (lower case, letters and digits only) -> our name.

    For each side and part: ``right_shoulder``, ``RightShoulder``,
    ``r_shoulder``, ``RShoulder``, ``shoulder_right``, ``shoulder_r``,
    ``shoulderR`` (all squash to one of five spellings); plus the
    :data:`FULL_HUMAN` names and nose, neck, head, head_top, chin,
    forehead, upper_neck.
    """
    table = {}
    for part in _PARTS:
        for side in ("right", "left"):
            ours = f"{side}_{part}"
            for spelling in (f"{side}{part}", f"{side[0]}{part}", f"{part}{side}", f"{part}{side[0]}"):
                table[spelling] = ours
    table.update(_OTHER)
    table.update(FULL_HUMAN)
    return table


def _user_table(bodypart_map) -> dict[str, str]:
    if isinstance(bodypart_map, (str, Path)):
        p = Path(bodypart_map)
        try:
            obj = json.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError(f"body part map {p} does not exist") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise InputError(f"body part map {p} is not a readable JSON object: {e}") from None
        bodypart_map = obj
        where = str(p)
    else:
        where = "body part map"
    if not isinstance(bodypart_map, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                     for k, v in bodypart_map.items()):
        raise InputError(f"{where}: must be an object of DeepLabCut name -> our name")
    bad = sorted(v for v in bodypart_map.values() if v and v not in GENERIC_PARTS)
    if bad:
        raise InputError(f"{where}: unknown target names {bad} (expected some of {list(GENERIC_PARTS)})")
    return {_squash(k): v for k, v in bodypart_map.items()}


def _header_row(rows, label: str):
    for i, r in enumerate(rows[:4]):
        if r and r[0].strip().lower() == label:
            return i
    return None


def read_deeplabcut(path, *, bodypart_map=None, min_confidence: float = 0.3) -> RawKeypoints:
    """Read a DeepLabCut CSV.

    Parameters
    ----------
    bodypart_map : dict or path of a JSON file, DLC body part -> name in
        :data:`.mapping.GENERIC_PARTS` ("" to ignore); entries override the
        default table

    Returns
    -------
    RawKeypoints with the generic layout, points (N, K, 2) pixels.
    """
    rows = read_csv_rows(path, "DeepLabCut CSV file")
    i_scorer, i_parts, i_coords = (_header_row(rows, x) for x in ("scorer", "bodyparts", "coords"))
    if i_scorer is None or i_parts is None or i_coords is None:
        raise InputError(f"{path}: not a DeepLabCut CSV (expected header rows 'scorer', 'bodyparts', 'coords')")
    i_indiv = _header_row(rows, "individuals")
    coords = [c.strip().lower() for c in rows[i_coords]]
    parts = rows[i_parts]
    indiv = rows[i_indiv] if i_indiv is not None else None
    first = next((i for i, c in enumerate(coords) if c == "x"), None)
    if first is None:
        raise InputError(f"{path}: the 'coords' row has no 'x' column")
    table = default_bodypart_table()
    if bodypart_map is not None:
        table.update(_user_table(bodypart_map))
    # column groups: (individual, our name) -> {"x": col, "y": col, "likelihood": col}
    groups: dict[tuple[str, str], dict[str, int]] = {}
    for c in range(first, len(coords)):
        kind = coords[c]
        if kind not in ("x", "y", "likelihood"):
            raise InputError(f"{path}: 'coords' row, column {c + 1}: expected x, y or likelihood, got {kind!r}")
        if c >= len(parts):
            raise InputError(f"{path}: the 'bodyparts' row is shorter than the 'coords' row")
        dlc_name = parts[c].strip()
        ours = table.get(_squash(dlc_name))
        if not ours:
            continue
        who = indiv[c].strip() if indiv is not None and c < len(indiv) else ""
        groups.setdefault((who, ours), {})[kind] = c
    names = GENERIC.keypoints
    needed = ("right_shoulder", "left_shoulder", "right_hip", "left_hip")
    found = {ours for _, ours in groups}
    lacking = [n for n in needed if n not in found]
    if lacking:
        raise InputError(f"{path}: no DeepLabCut body part maps onto {lacking}; body parts in the file: "
                         f"{sorted(set(p.strip() for p in parts[first:]))}. Give a map with --bodypart-map "
                         f"(JSON: {{\"dlc name\": \"right_shoulder\", ...}})")
    for (who, ours), g in groups.items():
        if "x" not in g or "y" not in g:
            raise InputError(f"{path}: body part for {ours} ({who or 'single'}) lacks an x or y column")
    individuals = sorted({who for who, _ in groups})
    body = rows[max(i_scorer, i_parts, i_coords, i_indiv or 0) + 1:]
    if not body:
        raise InputError(f"{path}: DeepLabCut CSV has header rows but no frames")
    n, k = len(body), len(names)
    pts = np.full((n, k, 2), np.nan)
    conf = np.zeros((n, k))
    col_of = {n_: i for i, n_ in enumerate(names)}
    header_lines = len(rows) - len(body)
    for t, row in enumerate(body):
        cands = []
        for who in individuals:
            p = np.full((k, 2), np.nan)
            c = np.zeros(k)
            for (w, ours), g in groups.items():
                if w != who:
                    continue
                where = f"{path}: line {header_lines + t + 1} (frame {t}), body part {ours}"
                vals = {}
                for kind, ci in g.items():
                    cell = row[ci].strip() if ci < len(row) else ""
                    vals[kind] = csv_number(cell, f"{where}, {kind}")
                j = col_of[ours]
                p[j] = vals["x"], vals["y"]
                present = np.all(np.isfinite(p[j]))
                c[j] = (vals["likelihood"] if "likelihood" in vals else 1.0) if present else 0.0
            cands.append((p, np.nan_to_num(c, nan=0.0)))
        best = pick_person(cands, min_confidence)
        pts[t], conf[t] = cands[best]
    return RawKeypoints(pts, np.clip(conf, 0.0, 1.0), GENERIC)
