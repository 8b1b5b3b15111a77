"""The projection through OpenCV's distortion (``distorted_perspective``): the same model as
``OpenCVCamera``, the pinhole where the coefficients are 0, and its derivatives against
central differences."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ba.geometry.camera import OpenCVCamera, OpenCVDistortion
from ba.geometry.projection import (
    camera_points,
    distorted_perspective,
    intrinsics_jacobian,
    mark_jacobians,
    perspective,
)

INTR = np.array([1500.0, 1480.0, 1000.5, 750.25, -0.15, 0.04, 1e-3, -2e-3, 0.01, 0.05, -0.02, 0.01])


def _scene(rng, n=80):
    M = Rotation.random(3, random_state=rng).as_matrix()
    X0 = rng.uniform(-5, 5, size=(3, 3))
    image = rng.integers(0, 3, size=n)
    # points in front of their camera, within ±0.5 of the axis in normalised coordinates
    v = np.column_stack([rng.uniform(-0.5, 0.5, size=(n, 2)), -np.ones(n)])  # photo frame: the camera looks along -z
    X = X0[image] + np.einsum("nji,nj->ni", M[image], v) * rng.uniform(5, 30, size=(n, 1))
    return M, X0, X, image, np.arange(n)


def test_the_same_model_as_the_opencv_camera():
    rng = np.random.default_rng(1)
    M, X0, X, image, point = _scene(rng)
    cam = OpenCVCamera(fx_px=INTR[0], fy_px=INTR[1], cx_px=INTR[2], cy_px=INTR[3], image_size_px=(2000, 1500),
                       pixel_origin="corner", distortion=OpenCVDistortion.from_coefficients(INTR[4:]))
    q = camera_points(M, X0, X, image, point)
    u, v = distorted_perspective(q[:, 0], q[:, 1], q[:, 2], *INTR)
    expected = cam.pixel_from_normalized(q[:, :2] / q[:, 2:])
    np.testing.assert_allclose(np.column_stack([u, v]), expected, rtol=0, atol=1e-9)
    zero = np.r_[INTR[:4], np.zeros(8)]
    assert np.array_equal(np.column_stack(distorted_perspective(*q.T, *zero)), np.column_stack(perspective(*q.T, *INTR[:4])))


@pytest.mark.parametrize("distorted", [False, True])
def test_jacobians_against_central_differences(distorted):
    rng = np.random.default_rng(2)
    M, X0, X, image, point = _scene(rng)
    n = len(point)
    K = np.tile(INTR[:4], (n, 1))
    D = np.tile(INTR[4:], (n, 1)) if distorted else None
    marks = rng.uniform(0, 1500, size=(n, 2))
    sigma = rng.uniform(0.5, 2.0, size=n)

    def res(X=X, K=K, D=D):
        return mark_jacobians(M, X0, X, image, point, marks, sigma, K, distortion=D, residual_only=True).residual

    jac = mark_jacobians(M, X0, X, image, point, marks, sigma, K, distortion=D, with_intrinsics=True)
    h = 1e-5
    for a in range(3):
        e = np.zeros((n, 3))
        e[:, a] = h
        num = (res(X=X + e) - res(X=X - e)) / (2 * h)
        np.testing.assert_allclose(jac.d_point[:, :, a], num, rtol=1e-6, atol=1e-6)
    full = np.column_stack([K, D if D is not None else np.zeros((n, 8))])
    for t in range(12):
        step = 1e-3 if t < 4 else 1e-7
        e = np.zeros(12)
        e[t] = step
        plus, minus = full + e, full - e
        num = (res(K=plus[:, :4], D=plus[:, 4:]) - res(K=minus[:, :4], D=minus[:, 4:])) / (2 * step)
        np.testing.assert_allclose(jac.d_intrinsics[:, :, t], num, rtol=1e-6, atol=1e-6 * np.abs(num).max())
    q = camera_points(M, X0, X, image, point)
    assert intrinsics_jacobian(*q.T, K[:, 0], K[:, 1], np.zeros((n, 8))).shape == (n, 2, 12)
