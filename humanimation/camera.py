"""Pinhole camera with optional OpenCV distortion: projection and rays.

Convention (docs/conventions.md): OpenCV camera frame (x right, y down,
z forward), metres; pixels (u, v) = (column, row) with the origin at the
centre of the top-left pixel.

Convention pin: with ``K = [[1000, 0, 640], [0, 1000, 360], [0, 0, 1]]``
the point (0.5, -0.25, 2.0) m projects to pixel (890, 235); pixel
(890, 235) back-projects to the unit ray (0.5, -0.25, 2) / 2.0766.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from .errors import InputError

#: Focal length assumed when no camera is given, as a multiple of the
#: larger image side: about 61 degrees across the long side, the middle of
#: the cameras people film people with (phone main cameras, 26-28 mm
#: equivalent: 0.72-0.78; the shared Pose2Sim calibration: 0.875; webcams
#: and camcorders 0.8-1.0).  COLMAP's 1.2 (a start value for
#: self-calibration, 45 degrees) put subjects filmed with such cameras 1.5 x
#: too far: camera-frame error 1.7 m against 0.26 m on the benchmark without a
#: camera file (root-relative error unchanged).
DEFAULT_FOCAL_FACTOR = 0.85


@dataclass(frozen=True)
class Camera:
    """Intrinsics of one camera.

    Attributes
    ----------
    K : array, shape (3, 3), pixels
        ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``.
    image_size : (int, int)
        (width, height) in pixels.
    dist : array, shape (5,) or None
        OpenCV distortion (k1, k2, p1, p2, k3); None for none.
    """

    K: np.ndarray
    image_size: tuple[int, int]
    dist: np.ndarray | None = None

    def __post_init__(self):
        K = np.asarray(self.K, dtype=float)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise InputError(f"camera K must be a finite 3x3 matrix, got shape {K.shape}")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise InputError(f"camera focal lengths must be positive, got fx={K[0, 0]}, fy={K[1, 1]}")
        object.__setattr__(self, "K", K)
        w, h = self.image_size
        object.__setattr__(self, "image_size", (int(w), int(h)))
        if self.dist is not None:
            d = np.asarray(self.dist, dtype=float).ravel()
            if d.shape not in ((4,), (5,)) or not np.all(np.isfinite(d)):
                raise InputError(f"camera dist must be 4 or 5 finite numbers (k1, k2, p1, p2[, k3]), got {d.shape}")
            d = np.concatenate([d, np.zeros(5 - d.size)])
            object.__setattr__(self, "dist", None if not np.any(d) else d)

    @classmethod
    def default(cls, image_size: tuple[int, int]) -> "Camera":
        """Camera assumed when none is given: square pixels, principal point at
        the image centre, focal = :data:`DEFAULT_FOCAL_FACTOR` x the larger side."""
        w, h = (int(x) for x in image_size)
        if w <= 0 or h <= 0:
            raise InputError(f"image size must be positive, got {image_size}")
        return cls.from_focal(DEFAULT_FOCAL_FACTOR * max(w, h), (w, h))

    @classmethod
    def from_focal(cls, focal_px: float, image_size: tuple[int, int]) -> "Camera":
        """Square pixels of ``focal_px`` pixels, principal point at the image centre."""
        w, h = image_size
        return cls(np.array([[focal_px, 0, (w - 1) / 2], [0, focal_px, (h - 1) / 2], [0, 0, 1.0]]), (w, h))

    @property
    def focal_px(self) -> float:
        """Mean of fx and fy, pixels."""
        return 0.5 * (self.K[0, 0] + self.K[1, 1])

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixels of camera-frame points.

        Parameters
        ----------
        points_cam : array, shape (..., 3), metres, camera frame

        Returns
        -------
        uv : array, shape (..., 2), pixels.  NaN for points with z <= 0
            (behind or on the camera plane): they have no image.
        """
        P = np.asarray(points_cam, dtype=float)
        z = P[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = np.where(z > 0, P[..., 0] / z, np.nan)
            yn = np.where(z > 0, P[..., 1] / z, np.nan)
        if self.dist is not None:
            xn, yn = _distort(xn, yn, self.dist)
        K = self.K
        return np.stack([K[0, 0] * xn + K[0, 1] * yn + K[0, 2], K[1, 1] * yn + K[1, 2]], axis=-1)

    def normalized(self, uv: np.ndarray) -> np.ndarray:
        """Undistorted normalised image coordinates (x/z, y/z) of pixels.

        uv : shape (..., 2), pixels -> shape (..., 2), unitless.  NaN stays NaN.
        """
        uv = np.asarray(uv, dtype=float)
        if self.dist is None:
            K = self.K
            y = (uv[..., 1] - K[1, 2]) / K[1, 1]
            x = (uv[..., 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
            return np.stack([x, y], axis=-1)
        flat = uv.reshape(-1, 1, 2)
        ok = np.all(np.isfinite(flat), axis=-1).ravel()
        out = np.full((flat.shape[0], 2), np.nan)
        if ok.any():
            out[ok] = _undistort_points(flat[ok], self.K, self.dist)
        return out.reshape(uv.shape)

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit ray directions through pixels.

        uv : shape (..., 2), pixels -> shape (..., 3), unit vectors, camera
        frame, z > 0.  A point on the ray at ray length s (metres from the
        camera centre) has z-depth ``s * ray[..., 2]``.
        """
        xy = self.normalized(uv)
        d = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def to_dict(self) -> dict:
        out = {"K": self.K.tolist(), "image_size": list(self.image_size)}
        if self.dist is not None:
            out["dist"] = self.dist.tolist()
        return out


_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)


def _undistort_points(uv_px: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """OpenCV's iterative undistortion to convergence: (M, 1, 2) pixels -> (M, 2) normalised.

    OpenCV 4 names the variant with a stopping criterion ``undistortPointsIter``;
    OpenCV 5 gives ``undistortPoints`` the criterion argument.
    """
    if hasattr(cv2, "undistortPointsIter"):
        out = cv2.undistortPointsIter(uv_px, K, dist, None, None, _CRITERIA)
    else:
        out = cv2.undistortPoints(uv_px, K, dist, criteria=_CRITERIA)
    return out.reshape(-1, 2)


def _distort(x, y, dist):
    """OpenCV's radial-tangential model (k1, k2, p1, p2, k3) on normalised coordinates."""
    k1, k2, p1, p2, k3 = dist
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd, yd


def rotvec_to_matrix(rotvec: np.ndarray) -> np.ndarray:
    """Rotation vector (unit axis x angle, radians), shape (..., 3) -> matrix, shape (..., 3, 3)."""
    rotvec = np.asarray(rotvec, dtype=float)
    return Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(rotvec.shape[:-1] + (3, 3))


def matrix_to_rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation matrix, shape (..., 3, 3) -> rotation vector, shape (..., 3), radians."""
    R = np.asarray(R, dtype=float)
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(R.shape[:-2] + (3,))
