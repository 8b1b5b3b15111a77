"""The projection model: object point -> camera frame -> image, written once.

Numpy only; no gtsam. Every projection of the package goes through the two functions at the
top of this module: the collinearity equations in photo coordinates (``ba.geometry.collinearity``),
the image observations of the adjustment in pixels (this module's ``mark_jacobians``, the
bulk solver's numba kernels, which compile these same functions, and the report's
residuals), and the OpenCV form (its normalised coordinates).

The model, in the camera frame of ``ba.conventions.frames`` (x right, y down, z forward):

    q = R_object_from_cameraᵀ (X - X0)                      the point in the camera frame
    u = u0 + fx qx / qz,   v = v0 + fy qy / qz               ``perspective``

With ``(fx, fy, u0, v0) = (c, -c, x0, y0)`` this is the collinearity equation of the textbooks
in photo coordinates (mm), ``x = x0 - c q1/q3``, ``y = y0 - c q2/q3`` with ``q_photo =
R_camera_from_photo q``; with ``(fx, fy, u0, v0) = (c/pw, c/ph, W/2 + x0/pw, H/2 - y0/ph)``
(``pinhole_px``) it gives pixels with the corner origin (u right, v down); with ``(1, 1, 0, 0)``
it gives the normalised coordinates that OpenCV's distortion takes. A point with ``qz <= 0``
is behind the camera.

Increments are gtsam's ``Pose3`` tangent ``ξ = (ω, v)`` in the camera frame (``R Exp(ω)``,
``X0 + R v``): ``dq/dω = [q]×``, ``dq/dv = -I``, ``dq/dX = Rᵀ``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ba.conventions.frames import rotation_object_from_camera
from ba.conventions.rotation import skew
from ba.geometry.camera import Camera, OpenCVCamera
from ba.geometry.camera.distortion import (
    opencv_coefficient_derivatives,
    opencv_distort,
    opencv_distort_derivatives,
    opencv_radial_factor,
)

__all__ = [
    "perspective",
    "perspective_derivatives",
    "perspective_jacobian",
    "distorted_perspective",
    "distorted_perspective_derivatives",
    "distorted_perspective_jacobian",
    "intrinsics_jacobian",
    "pinhole_px",
    "corrected_marks_px",
    "camera_points",
    "MarkJacobians",
    "mark_jacobians",
]


# --------------------------------------------------------------------------------------
# the model, element by element: these two functions take numbers or arrays alike, and the
# numba kernels of the bulk solver compile them as they are (ba.adjustment.backends.kernels)


def perspective(qx, qy, qz, fx, fy, u0, v0):
    """``(u0 + fx qx/qz, v0 + fy qy/qz)``: the image of the camera-frame point (qx, qy, qz)."""
    inv_z = 1.0 / qz
    return u0 + fx * (qx * inv_z), v0 + fy * (qy * inv_z)


def perspective_derivatives(qx, qy, qz, fx, fy):
    """The non-zero derivatives of ``perspective`` with respect to q:
    ``(du/dqx, du/dqz, dv/dqy, dv/dqz) = (fx/qz, -fx qx/qz², fy/qz, -fy qy/qz²)``."""
    inv_z = 1.0 / qz
    return fx * inv_z, -fx * qx * inv_z * inv_z, fy * inv_z, -fy * qy * inv_z * inv_z


def distorted_perspective(qx, qy, qz, fx, fy, u0, v0, k1, k2, p1, p2, k3, k4, k5, k6):
    """``(u0 + fx xd, v0 + fy yd)``: the image of the camera-frame point through OpenCV's
    distortion ``(xd, yd)`` of its normalised coordinates ``(qx/qz, qy/qz)``
    (``ba.geometry.camera.opencv_distort``); with every coefficient 0 it is ``perspective``."""
    inv_z = 1.0 / qz
    xd, yd = opencv_distort(qx * inv_z, qy * inv_z, k1, k2, p1, p2, k3, k4, k5, k6)
    return u0 + fx * xd, v0 + fy * yd


def distorted_perspective_derivatives(qx, qy, qz, fx, fy, k1, k2, p1, p2, k3, k4, k5, k6):
    """The derivatives of ``distorted_perspective`` with respect to q, all six:
    ``(du/dqx, du/dqy, du/dqz, dv/dqx, dv/dqy, dv/dqz)``, through d(xd, yd)/d(xn, yn) and
    ``dxn/dq = (1, 0, -xn)/qz``, ``dyn/dq = (0, 1, -yn)/qz``."""
    inv_z = 1.0 / qz
    xn, yn = qx * inv_z, qy * inv_z
    a, b, c, d = opencv_distort_derivatives(xn, yn, k1, k2, p1, p2, k3, k4, k5, k6)
    fu, fv = fx * inv_z, fy * inv_z
    return fu * a, fu * b, -fu * (a * xn + b * yn), fv * c, fv * d, -fv * (c * xn + d * yn)


def distorted_perspective_jacobian(qx: np.ndarray, qy: np.ndarray, qz: np.ndarray, fx, fy, D: np.ndarray) -> np.ndarray:
    """(N, 2, 3) d(u, v)/d(qx, qy, qz) of ``distorted_perspective`` with the (N, 8)
    coefficients D = (k1, k2, p1, p2, k3, k4, k5, k6)."""
    d = distorted_perspective_derivatives(qx, qy, qz, fx, fy, *D.T)
    return np.stack(np.broadcast_arrays(*d), axis=-1).reshape(len(qx), 2, 3)


def intrinsics_jacobian(qx: np.ndarray, qy: np.ndarray, qz: np.ndarray, fx, fy, D: np.ndarray) -> np.ndarray:
    """(N, 2, 12) d(u, v)/d(fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6) of
    ``distorted_perspective`` (the order of ``ba.geometry.camera.INTRINSICS``)."""
    xn, yn = qx / qz, qy / qz
    k1, k2, p1, p2, k3, k4, k5, k6 = D.T
    xd, yd = opencv_distort(xn, yn, k1, k2, p1, p2, k3, k4, k5, k6)
    s = opencv_radial_factor(xn, yn, k1, k2, k3, k4, k5, k6)
    dc = np.stack(np.broadcast_arrays(*opencv_coefficient_derivatives(xn, yn, k4, k5, k6, s)), axis=-1).reshape(-1, 8, 2)
    out = np.zeros((len(qx), 2, 12))
    out[:, 0, 0], out[:, 1, 1], out[:, 0, 2], out[:, 1, 3] = xd, yd, 1.0, 1.0
    out[:, 0, 4:] = np.asarray(fx)[..., None] * dc[:, :, 0]
    out[:, 1, 4:] = np.asarray(fy)[..., None] * dc[:, :, 1]
    return out


def perspective_jacobian(qx: np.ndarray, qy: np.ndarray, qz: np.ndarray, fx, fy) -> np.ndarray:
    """(N, 2, 3) d(u, v)/d(qx, qy, qz) of ``perspective`` for (N,) camera-frame points:
    ``perspective_derivatives`` in their places, zeros elsewhere."""
    du_dx, du_dz, dv_dy, dv_dz = perspective_derivatives(qx, qy, qz, fx, fy)
    d_q = np.zeros((len(qx), 2, 3))
    d_q[:, 0, 0], d_q[:, 0, 2], d_q[:, 1, 1], d_q[:, 1, 2] = du_dx, du_dz, dv_dy, dv_dz
    return d_q


# --------------------------------------------------------------------------------------
# cameras and marks


def pinhole_px(camera: Camera) -> tuple[float, float, float, float]:
    """``(fx, fy, u0, v0)`` in pixels of a camera, the corner origin.

    Photogrammetric: ``x - x0 = c X/Z`` and ``y - y0 = -c Y/Z`` for a camera-frame point
    (X, Y, Z) (y down in the camera frame, up in the photo frame), and ``u = W/2 + x/pw``,
    ``v = H/2 - y/ph``. OpenCV form: its (fx, fy, cx, cy) in the corner origin.
    """
    if isinstance(camera, OpenCVCamera):
        cam = camera.with_pixel_origin("corner")
        return (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px)
    pw, ph = camera.pixel_size_mm
    c = camera.principal_distance_mm
    x0, y0 = camera.principal_point_mm
    return (c / pw, c / ph, camera.image_size_px[0] / 2 + x0 / pw, camera.image_size_px[1] / 2 - y0 / ph)


def corrected_marks_px(camera: Camera, pixel_px: np.ndarray) -> np.ndarray:
    """Measured marks (N, 2) px, corner origin, freed of the camera's distortion: the ideal
    image points of its pinhole (``pinhole_px``), px. Photogrammetric: DBAT's correction of
    the *measured* point (closed form). OpenCV form: its distortion inverted (Newton)."""
    pixel_px = np.asarray(pixel_px, dtype=float)
    if isinstance(camera, OpenCVCamera):
        if not np.any(camera.distortion.coefficients != 0):
            return pixel_px.copy()
        cam = camera.with_pixel_origin("corner")
        xn = cam.normalized_from_pixel(pixel_px)
        return np.column_stack([cam.fx_px * xn[:, 0] + cam.cx_px, cam.fy_px * xn[:, 1] + cam.cy_px])
    if not np.any(camera.distortion.parameters != 0):
        return pixel_px.copy()
    photo = camera.photo_from_pixel(pixel_px)
    return camera.pixel_from_photo(camera.ideal_from_measured(photo))  # the principal point plus the correction


def camera_points(R_photo_from_object: np.ndarray, centers_in_object: np.ndarray, points_in_object: np.ndarray,
                  image: np.ndarray, point: np.ndarray) -> np.ndarray:
    """``q = R_object_from_cameraᵀ (X - X0)`` (N, 3) m of every observation (image[k], point[k])
    of images with ``M = R_photo_from_object`` (I, 3, 3) and centres (I, 3), points (P, 3)."""
    R = rotation_object_from_camera(R_photo_from_object)[image]
    return _in_camera(R, centers_in_object, points_in_object, image, point)


def _in_camera(R_object_from_camera: np.ndarray, centers_in_object: np.ndarray, points_in_object: np.ndarray,
               image: np.ndarray, point: np.ndarray) -> np.ndarray:
    """``camera_points`` with the (N, 3, 3) rotations of the observations' images given."""
    return np.einsum("nji,nj->ni", R_object_from_camera, points_in_object[point] - centers_in_object[image])


class MarkJacobians(NamedTuple):
    """Whitened image observations: residual (N, 2) ``(projection - mark) / σ`` (times √w with
    robust weights w), d_point (N, 2, 3) w.r.t. the object point, d_pose (N, 2, 6) w.r.t. the
    image's tangent (ω, v); d_point and d_pose are None for residuals only. d_intrinsics
    (N, 2, 12) w.r.t. the camera's values in the order of ``ba.geometry.camera.INTRINSICS``,
    where asked."""

    residual: np.ndarray
    d_point: np.ndarray | None
    d_pose: np.ndarray | None
    d_intrinsics: np.ndarray | None = None


def mark_jacobians(R_photo_from_object, centers_in_object, points_in_object, image, point, marks_px, sigma_px, K, *,
                   weights=None, residual_only: bool = False, distortion: np.ndarray | None = None,
                   with_intrinsics: bool = False) -> MarkJacobians:
    """The image observations (marks_px (N, 2), σ (N,) px) of points on images, projected by
    ``perspective`` with each observation's pinhole K (N, 4) = (fx, fy, u0, v0), or with
    ``distortion`` (N, 8) by ``distorted_perspective``, whitened, with their Jacobians
    (``MarkJacobians``). weights: (N,) robust weights (IRLS), or None."""
    R = rotation_object_from_camera(R_photo_from_object)[image]
    q = _in_camera(R, centers_in_object, points_in_object, image, point)
    qx, qy, qz = q[:, 0], q[:, 1], q[:, 2]
    fx, fy = K[:, 0], K[:, 1]
    if distortion is None:
        u, v = perspective(qx, qy, qz, fx, fy, K[:, 2], K[:, 3])
    else:
        u, v = distorted_perspective(qx, qy, qz, fx, fy, K[:, 2], K[:, 3], *distortion.T)
    w = 1.0 / sigma_px if weights is None else np.sqrt(weights) / sigma_px
    residual = np.column_stack([u - marks_px[:, 0], v - marks_px[:, 1]]) * w[:, None]
    if residual_only:
        return MarkJacobians(residual, None, None)
    if distortion is None:
        d_q = perspective_jacobian(qx, qy, qz, fx, fy) * w[:, None, None]
    else:
        d_q = distorted_perspective_jacobian(qx, qy, qz, fx, fy, distortion) * w[:, None, None]
    d_point = d_q @ np.swapaxes(R, 1, 2)
    d_pose = np.concatenate([d_q @ skew(q), -d_q], axis=2)
    d_intr = None
    if with_intrinsics:
        D = distortion if distortion is not None else np.zeros((len(qx), 8))
        d_intr = intrinsics_jacobian(qx, qy, qz, fx, fy, D) * w[:, None, None]
    return MarkJacobians(residual, d_point, d_pose, d_intr)
