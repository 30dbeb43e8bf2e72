"""Zero-lag Butterworth low-pass of joint trajectories, as biomechanics software does it.

A digital Butterworth low-pass of order ``order`` (default 4) with a cut-off
of ``cutoff_hz`` (default 6 Hz, the usual choice for gait; Winter 2009,
sec. 2.2.4.4) is run forward and backward (``scipy.signal.filtfilt``), which
doubles the effective order and removes the phase lag.  Each gap-free
segment of each joint is filtered on its own; segments too short for the
filter's padding are left as they are (and counted).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, filtfilt

from ..errors import InputError
from .runs import true_runs


def butterworth_lowpass(joints: np.ndarray, fps: float, *, cutoff_hz: float = 6.0,
                        order: int = 4) -> tuple[np.ndarray, int]:
    """Filtered copy of ``joints``.

    Parameters
    ----------
    joints : array, shape (N, J, 3), any unit; NaN for missing
    fps : sampling rate, frames per second
    cutoff_hz : cut-off frequency, Hz; must be below fps / 2
    order : filter order (per pass)

    Returns
    -------
    filtered : array, shape (N, J, 3)
    short_segments : number of (joint, segment) pieces too short to filter
    """
    if not (0 < cutoff_hz < fps / 2):
        raise InputError(f"Butterworth cut-off must be between 0 and fps/2 = {fps / 2:g} Hz, got {cutoff_hz:g}")
    if order < 1:
        raise InputError(f"Butterworth order must be >= 1, got {order}")
    b, a = butter(order, cutoff_hz / (fps / 2))
    pad = 3 * max(len(a), len(b))
    out = np.array(joints, dtype=float)
    short = 0
    finite = np.isfinite(out).all(axis=-1)
    for j in range(out.shape[1]):
        ok = finite[:, j]
        for start, stop in true_runs(ok):
            if stop - start <= pad:
                short += 1
                continue
            out[start:stop, j] = filtfilt(b, a, out[start:stop, j], axis=0)
    return out, short
