import numpy as np
import pytest

from humanimation.camera import Camera, matrix_to_rotvec, rotvec_to_matrix
from humanimation.errors import InputError

K = np.array([[1000.0, 0, 640], [0, 1000.0, 360], [0, 0, 1]])


def test_convention_pin_projection():
    cam = Camera(K, (1280, 720))
    np.testing.assert_allclose(cam.project([0.5, -0.25, 2.0]), [890.0, 235.0])
    ray = cam.rays(np.array([890.0, 235.0]))
    np.testing.assert_allclose(ray, np.array([0.5, -0.25, 2.0]) / np.linalg.norm([0.5, -0.25, 2.0]))
    # principal point is the optical axis; x right, y down
    np.testing.assert_allclose(cam.rays(np.array([640.0, 360.0])), [0, 0, 1])
    assert cam.project([1.0, 0, 5])[0] > 640 and cam.project([0, 1.0, 5])[1] > 360


def test_behind_camera_has_no_image():
    cam = Camera(K, (1280, 720))
    uv = cam.project(np.array([[0, 0, -1.0], [0, 0, 0.0], [0, 0, 1.0]]))
    assert np.isnan(uv[0]).all() and np.isnan(uv[1]).all() and np.isfinite(uv[2]).all()


@pytest.mark.parametrize("dist", [None, [0.1, -0.05, 0.001, -0.002, 0.01]])
def test_project_unproject_round_trip(dist):
    rng = np.random.default_rng(0)
    cam = Camera(K, (1280, 720), dist)
    P = rng.uniform([-1, -1, 2], [1, 1, 6], size=(50, 3))
    uv = cam.project(P)
    rays = cam.rays(uv)
    s = np.linalg.norm(P, axis=1)
    np.testing.assert_allclose(rays * s[:, None], P, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)
    # batched shapes survive
    assert cam.rays(uv.reshape(5, 10, 2)).shape == (5, 10, 3)


def test_distortion_matches_opencv():
    import cv2
    dist = np.array([0.1, -0.05, 0.001, -0.002, 0.01])
    cam = Camera(K, (1280, 720), dist)
    P = np.array([[0.3, -0.2, 2.0], [-0.5, 0.4, 3.0]])
    uv_cv, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), K, dist)
    np.testing.assert_allclose(cam.project(P), uv_cv.reshape(-1, 2), atol=1e-9)


def test_missing_pixels_stay_missing():
    cam = Camera(K, (1280, 720), [0.1, 0, 0, 0, 0])
    r = cam.rays(np.array([[np.nan, np.nan], [640, 360]]))
    assert np.isnan(r[0]).all() and np.isfinite(r[1]).all()


def test_default_camera():
    cam = Camera.default((1280, 720))
    assert cam.focal_px == pytest.approx(0.85 * 1280)
    np.testing.assert_allclose(cam.K[:2, 2], [639.5, 359.5])


def test_bad_cameras():
    with pytest.raises(InputError, match="3x3"):
        Camera(np.eye(2), (10, 10))
    with pytest.raises(InputError, match="focal lengths must be positive"):
        Camera(np.diag([-1.0, 1, 1]), (10, 10))
    with pytest.raises(InputError, match="dist must be 4 or 5"):
        Camera(K, (10, 10), [1, 2, 3])
    with pytest.raises(InputError, match="image size must be positive"):
        Camera.default((0, 10))


def test_rotvec_convention():
    # a rotation vector is unit axis x angle: +90 deg about z takes x to y
    R = rotvec_to_matrix(np.array([0, 0, np.pi / 2]))
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(matrix_to_rotvec(R), [0, 0, np.pi / 2])
