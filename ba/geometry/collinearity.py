"""The collinearity equations, vectorised over observations, with analytic Jacobians.

Numpy only; no gtsam. Frames and symbols as in the README's Conventions section:

    q = M (X - X0),    M = R_photo_from_object = R^T,  R = R_object_from_photo
    x = x0 - c q1 / q3,    y = y0 - c q2 / q3          (photo coordinates, mm)

X: ``points_in_object`` (N, 3) m; X0: ``center_in_object`` (N, 3) m, the perspective centre;
c: principal distance, mm; (x0, y0): principal point, mm. The camera looks along -z of the
photo frame, so a point with ``q3 >= 0`` is behind the camera (or in the plane of the
perspective centre): it is flagged in the ``in_front`` mask and its coordinates and
derivatives are NaN; it is never projected.

Rotation increment (fixed by ``ba.rotation``): a right perturbation in the photo frame,
``R(p + dp) = R(p) Exp(dtheta)`` with ``dtheta = J(p) dp``, so ``M_new = Exp(-dtheta) M ~ (I - [dtheta]x) M``
and ``dq/d(dtheta) = [q]x``. Derivatives w.r.t. the parameters p of a parameterisation are
``d_rotation @ J(p)`` (``chain_rotation_jacobian``).

Observation models
------------------
* ``project``: ideal photo coordinates (no distortion).
* ``photogrammetric_residuals``: DBAT/PhotoModeler style, residual = projection - correction
  of the measured point, in mm (``ba.geometry.camera.PhotogrammetricDistortion``).
* ``predict_measured``: projection, then the ideal -> measured inverse of the correction.
* ``project_opencv``: object -> camera frame (``R_CAMERA_FROM_PHOTO``) -> normalised ->
  OpenCV distortion -> pixels (``ba.geometry.camera.OpenCVCamera``).

Every function takes per-observation arrays; ``gather_observations`` builds them from
per-image and per-point arrays and integer index arrays.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ba.conventions.frames import R_CAMERA_FROM_PHOTO
from ba.conventions.rotation import check_rotation_matrix, skew
from ba.geometry.camera import InteriorOrientation, OpenCVCamera
from ba.geometry.checks import float_array, index_array, principal_point_rows
from ba.geometry.projection import perspective, perspective_jacobian

__all__ = [
    "ObservationGeometry",
    "Projection",
    "ProjectionJacobians",
    "PhotogrammetricResidualJacobians",
    "MeasuredPredictionJacobians",
    "Residuals",
    "PixelProjection",
    "OpenCVProjectionJacobians",
    "gather_observations",
    "project",
    "project_with_jacobians",
    "project_observations",
    "chain_rotation_jacobian",
    "rotation_parameter_jacobian",
    "photogrammetric_residuals",
    "photogrammetric_residuals_with_jacobians",
    "predict_measured",
    "predict_measured_with_jacobians",
    "opencv_pose_from_photo_pose",
    "photo_pose_from_opencv_pose",
    "project_opencv",
    "project_opencv_with_jacobians",
]

# largest |M^T M - I| accepted for a rotation matrix (matrices typed from 6-decimal listings pass)
ROTATION_TOLERANCE = 1e-5


class ObservationGeometry(NamedTuple):
    """Per-observation arrays: points_in_object (N, 3) m, center_in_object (N, 3) m,
    R_photo_from_object (N, 3, 3). Unpack into any projection function."""

    points_in_object: np.ndarray
    center_in_object: np.ndarray
    R_photo_from_object: np.ndarray


class Projection(NamedTuple):
    """photo_mm: (N, 2) photo coordinates, mm (NaN where not in front). in_front: (N,) bool."""

    photo_mm: np.ndarray
    in_front: np.ndarray


class ProjectionJacobians(NamedTuple):
    """Ideal projection and derivatives of (x, y) mm; NaN rows where ``in_front`` is False.

    d_rotation (N, 2, 3) mm/rad w.r.t. dtheta; d_center (N, 2, 3) mm/m w.r.t. X0;
    d_point (N, 2, 3) mm/m w.r.t. X; d_interior (N, 2, 3) w.r.t. (c, x0, y0), mm/mm.
    """

    photo_mm: np.ndarray
    in_front: np.ndarray
    d_rotation: np.ndarray
    d_center: np.ndarray
    d_point: np.ndarray
    d_interior: np.ndarray


class PhotogrammetricResidualJacobians(NamedTuple):
    """DBAT-style residual ``projection - correction(measured)`` (N, 2) mm and its derivatives.

    d_rotation, d_center, d_point, d_interior as in ``ProjectionJacobians`` (d_interior w.r.t.
    (c, x0, y0)); d_distortion (N, 2, 7) w.r.t. ``PhotogrammetricDistortion.PARAMETER_NAMES``.
    """

    residual_mm: np.ndarray
    in_front: np.ndarray
    d_rotation: np.ndarray
    d_center: np.ndarray
    d_point: np.ndarray
    d_interior: np.ndarray
    d_distortion: np.ndarray


class MeasuredPredictionJacobians(NamedTuple):
    """Predicted measured photo coordinates (N, 2) mm and derivatives (as in
    ``PhotogrammetricResidualJacobians``), by the implicit function theorem."""

    measured_mm: np.ndarray
    in_front: np.ndarray
    d_rotation: np.ndarray
    d_center: np.ndarray
    d_point: np.ndarray
    d_interior: np.ndarray
    d_distortion: np.ndarray


class Residuals(NamedTuple):
    """residual_mm: (N, 2) mm (NaN where not in front). in_front: (N,) bool."""

    residual_mm: np.ndarray
    in_front: np.ndarray


class PixelProjection(NamedTuple):
    """pixel_px: (N, 2) px in the camera's ``pixel_origin`` (NaN where not in front). in_front: (N,)."""

    pixel_px: np.ndarray
    in_front: np.ndarray


class OpenCVProjectionJacobians(NamedTuple):
    """OpenCV-form projection (N, 2) px and derivatives, px per unit.

    d_rotation (N, 2, 3) w.r.t. dtheta (photo frame, as everywhere); d_center, d_point (N, 2, 3)
    px/m; d_intrinsics (N, 2, 4) w.r.t. (fx, fy, cx, cy); d_distortion (N, 2, 8) w.r.t.
    (k1, k2, p1, p2, k3, k4, k5, k6).
    """

    pixel_px: np.ndarray
    in_front: np.ndarray
    d_rotation: np.ndarray
    d_center: np.ndarray
    d_point: np.ndarray
    d_intrinsics: np.ndarray
    d_distortion: np.ndarray


# ---------------------------------------------------------------------------------------------
# inputs


def _rotations(name: str, value, n: int, checked: bool = False) -> np.ndarray:
    """(3, 3) or (n, 3, 3) rotation matrices, checked (unless the caller has), broadcast to (n, 3, 3)."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3, 3) and arr.shape != (n, 3, 3):
        raise ValueError(f"{name}: expected shape (3, 3) or (N, 3, 3) with N = {n}, got {arr.shape}")
    if arr.size and not checked:
        check_rotation_matrix(arr, name=name, tolerance=ROTATION_TOLERANCE)  # a RotationError is a ValueError
    return np.broadcast_to(arr, (n, 3, 3))


def _geometry(points_in_object, center_in_object, R_photo_from_object, checked: bool = False):
    points = float_array("points_in_object", points_in_object, (None, 3))
    n = len(points)
    center = np.asarray(center_in_object, dtype=float)
    if center.shape == (3,):
        center = np.broadcast_to(center, (n, 3))
    elif center.shape != (n, 3):
        raise ValueError(f"center_in_object: expected shape (3,) or (N, 3) with N = {n}, got {center.shape}")
    M = _rotations("R_photo_from_object", R_photo_from_object, n, checked)
    q = np.einsum("nij,nj->ni", M, points - center)
    return M, q


def _principal_distance(value, n: int) -> np.ndarray:
    c = np.asarray(value, dtype=float)
    if c.shape == ():
        c = np.broadcast_to(c, (n,))
    elif c.shape != (n,):
        raise ValueError(f"principal_distance_mm: expected a number or shape (N,) with N = {n}, got {c.shape}")
    bad = np.flatnonzero(~(c > 0.0) | ~np.isfinite(c))
    if bad.size:
        raise ValueError(f"principal_distance_mm: expected positive finite values, got {float(c[bad[0]])!r}"
                         + (f" at index {bad[0]}" if np.ndim(value) else ""))
    return c


def _camera_frame(q):
    """(in_front (N,), qx, qy, qz): the photo-frame points q (N, 3) in the camera frame
    (``ba.conventions.frames``: y and z change sign), qz NaN where the point is not in front
    (q3 >= 0: behind the camera or in its principal plane), so that nothing is projected there."""
    in_front = q[:, 2] < 0.0
    return in_front, q[:, 0], -q[:, 1], np.where(in_front, -q[:, 2], np.nan)


def _geometry_jacobians(d_q, M, q):
    """From d(out)/dq (N, k, 3) to the derivatives w.r.t. dtheta, X0 and X (each (N, k, 3))."""
    d_point = d_q @ M
    return d_q @ skew(q), -d_point, d_point


def gather_observations(points_in_object, centers_in_object, R_photo_from_object, *, image_index,
                        point_index) -> ObservationGeometry:
    """Per-image and per-point arrays -> per-observation arrays.

    points_in_object: (P, 3) m. centers_in_object: (I, 3) m, the X0 of each image.
    R_photo_from_object: (I, 3, 3), the M of each image. image_index, point_index: (N,)
    integers (0-based rows of the arrays above), observation k is point ``point_index[k]`` on
    image ``image_index[k]``. Returns ``ObservationGeometry`` of (N, 3), (N, 3), (N, 3, 3).
    """
    points = float_array("points_in_object", points_in_object, (None, 3))
    centers = float_array("centers_in_object", centers_in_object, (None, 3))
    M = float_array("R_photo_from_object", R_photo_from_object, (None, 3, 3))
    if len(M) != len(centers):
        raise ValueError(f"R_photo_from_object: expected shape (I, 3, 3) with I = {len(centers)} "
                         f"(one per row of centers_in_object), got {M.shape}")
    img = index_array("image_index", image_index, len(centers), "centers_in_object")
    pts = index_array("point_index", point_index, len(points), "points_in_object")
    if img.shape != pts.shape:
        raise ValueError(f"point_index: expected shape {img.shape} like image_index, got {pts.shape}")
    return ObservationGeometry(points[pts], centers[img], M[img])


# ---------------------------------------------------------------------------------------------
# ideal projection


def project(points_in_object, center_in_object, R_photo_from_object, *, principal_distance_mm,
            principal_point_mm) -> Projection:
    """Collinearity: object points -> ideal photo coordinates.

    points_in_object: (N, 3) m. center_in_object: (3,) or (N, 3) m, X0.
    R_photo_from_object: (3, 3) or (N, 3, 3), M. principal_distance_mm: c, number or (N,).
    principal_point_mm: (x0, y0), (2,) or (N, 2).
    Returns ``Projection(photo_mm (N, 2), in_front (N,))`` with ``x = x0 - c q1/q3``,
    ``y = y0 - c q2/q3``, ``q = M (X - X0)``; rows with ``q3 >= 0`` are NaN and not in front.
    """
    _, q = _geometry(points_in_object, center_in_object, R_photo_from_object)
    n = len(q)
    c = _principal_distance(principal_distance_mm, n)
    pp = principal_point_rows("principal_point_mm", principal_point_mm, n)
    in_front, qx, qy, qz = _camera_frame(q)
    x, y = perspective(qx, qy, qz, c, -c, pp[:, 0], pp[:, 1])  # (c, -c, x0, y0): photo coordinates, mm
    return Projection(np.column_stack([x, y]), in_front)


def project_with_jacobians(points_in_object, center_in_object, R_photo_from_object, *, principal_distance_mm,
                           principal_point_mm, rotations_checked: bool = False) -> ProjectionJacobians:
    """``project`` and its analytic derivatives (``ProjectionJacobians``).

    With u = 1/q3: d(x, y)/dq = [[-c u, 0, c q1 u²], [0, -c u, c q2 u²]];
    dq/dX = M, dq/dX0 = -M, dq/d(dtheta) = [q]x; d(x, y)/dc = (-q1 u, -q2 u);
    d(x, y)/d(x0, y0) = I. ``rotations_checked``: the caller has checked the matrices
    (``ba.rotation.check_rotation_matrix``) and they are not checked again (an iteration that
    evaluates the same images many times).
    """
    M, q = _geometry(points_in_object, center_in_object, R_photo_from_object, rotations_checked)
    n = len(q)
    c = _principal_distance(principal_distance_mm, n)
    pp = principal_point_rows("principal_point_mm", principal_point_mm, n)
    in_front, qx, qy, qz = _camera_frame(q)
    x, y = perspective(qx, qy, qz, c, -c, pp[:, 0], pp[:, 1])
    # d(x, y)/dq_photo = d(x, y)/dq_camera R_camera_from_photo; the flip is diagonal, so the
    # product scales the columns (and keeps a NaN of a point not in front in its own entries)
    d_q = perspective_jacobian(qx, qy, qz, c, -c) * np.diagonal(R_CAMERA_FROM_PHOTO)
    d_rotation, d_center, d_point = _geometry_jacobians(d_q, M, q)
    d_interior = np.zeros((n, 2, 3))
    xn, yn = perspective(qx, qy, qz, 1.0, 1.0, 0.0, 0.0)
    d_interior[:, :, 0] = np.column_stack([xn, -yn])  # d(x, y)/dc = (-q1/q3, -q2/q3)
    d_interior[:, 0, 1] = d_interior[:, 1, 2] = 1.0
    d_interior[~in_front] = np.nan
    return ProjectionJacobians(np.column_stack([x, y]), in_front, d_rotation, d_center, d_point, d_interior)


def project_observations(points_in_object, centers_in_object, R_photo_from_object, *, image_index, point_index,
                         principal_distance_mm, principal_point_mm) -> Projection:
    """``project`` for observations given by index arrays (see ``gather_observations``).

    principal_distance_mm: a number or (I,) one per image; principal_point_mm: (2,) or (I, 2).
    """
    geom = gather_observations(points_in_object, centers_in_object, R_photo_from_object,
                               image_index=image_index, point_index=point_index)
    n_images = len(np.asarray(centers_in_object))
    img = np.asarray(image_index, dtype=np.intp)
    c = np.asarray(principal_distance_mm, dtype=float)
    if c.shape == (n_images,):
        c = c[img]
    elif c.shape != ():
        raise ValueError(f"principal_distance_mm: expected a number or shape (I,) with I = {n_images}, got {c.shape}")
    pp = np.asarray(principal_point_mm, dtype=float)
    if pp.ndim == 2:  # one per image; (2,) is one for all
        pp = float_array("principal_point_mm", pp, (n_images, 2))[img]
    return project(*geom, principal_distance_mm=c, principal_point_mm=pp)


# ---------------------------------------------------------------------------------------------
# rotation parameters


def chain_rotation_jacobian(d_rotation, tangent_jacobian) -> np.ndarray:
    """Derivatives w.r.t. dtheta -> derivatives w.r.t. the parameters p of a parameterisation.

    d_rotation: (N, m, 3), derivatives w.r.t. the rotation increment dtheta (rad).
    tangent_jacobian: (3, k) or (N, 3, k), J(p) with dtheta = J(p) dp (from
    ``ba.rotation.tangent_jacobian``). Returns (N, m, k) = d_rotation @ J.
    """
    d = np.asarray(d_rotation, dtype=float)
    if d.ndim != 3 or d.shape[-1] != 3:
        raise ValueError(f"d_rotation: expected shape (N, m, 3), got {d.shape}")
    j = np.asarray(tangent_jacobian, dtype=float)
    if not (j.ndim == 2 and j.shape[0] == 3 or j.ndim == 3 and j.shape[:2] == (len(d), 3)):
        raise ValueError(f"tangent_jacobian: expected shape (3, k) or (N, 3, k) with N = {len(d)}, got {j.shape}")
    return d @ j


def rotation_parameter_jacobian(d_rotation, params, parameterisation, *, unit="rad", zero=None) -> np.ndarray:
    """``chain_rotation_jacobian`` with J from ``ba.rotation.tangent_jacobian(params, parameterisation,
    unit=unit, zero=zero)``; params (k,) or (N, k) as that function takes them (one row per
    observation; ``zero=None`` lets ``ba.rotation`` choose, aerial for a name). Returns (N, m, k),
    derivatives per ``unit`` of the parameters."""
    from ba.conventions.rotation import tangent_jacobian  # imported here: the geometry core does not need it

    return chain_rotation_jacobian(d_rotation, tangent_jacobian(params, parameterisation, unit=unit, zero=zero))


# ---------------------------------------------------------------------------------------------
# photogrammetric distortion (DBAT, PhotoModeler)


def _interior(interior) -> InteriorOrientation:
    if not isinstance(interior, InteriorOrientation):
        raise TypeError(f"interior: expected an InteriorOrientation, got {type(interior).__name__}")
    return interior


def photogrammetric_residuals(measured_mm, points_in_object, center_in_object, R_photo_from_object, *,
                              interior: InteriorOrientation) -> Residuals:
    """DBAT-style residuals: projection minus the correction of the measured point.

    measured_mm: (N, 2) measured photo coordinates, mm (``interior.photo_from_pixel`` of the marks).
    Geometry as in ``project``. Returns ``(residual_mm (N, 2), in_front (N,))`` with
    ``residual = (-c q1/q3, -c q2/q3) - (xc, yc)``, (xc, yc) the correction of
    ``ba.geometry.camera.PhotogrammetricDistortion`` (relative to the principal point). Divide by the
    pixel size for pixels. NaN where not in front.
    """
    return Residuals(*photogrammetric_residuals_with_jacobians(
        measured_mm, points_in_object, center_in_object, R_photo_from_object, interior=interior)[:2])


def photogrammetric_residuals_with_jacobians(measured_mm, points_in_object, center_in_object, R_photo_from_object,
                                             *, interior: InteriorOrientation) -> PhotogrammetricResidualJacobians:
    """``photogrammetric_residuals`` and their derivatives (``PhotogrammetricResidualJacobians``).

    The geometric and c derivatives are those of ``project_with_jacobians``; the principal point
    enters only through the correction: d/d(x0, y0) = -d(xc, yc)/d(x0, y0); d/d(distortion) =
    -d(xc, yc)/d(distortion).
    """
    interior = _interior(interior)
    measured = float_array("measured_mm", measured_mm, (None, 2))
    proj = project_with_jacobians(points_in_object, center_in_object, R_photo_from_object,
                                  principal_distance_mm=interior.principal_distance_mm,
                                  principal_point_mm=interior.principal_point_mm)
    if len(measured) != len(proj.photo_mm):
        raise ValueError(f"measured_mm: expected shape (N, 2) with N = {len(proj.photo_mm)} "
                         f"(one per row of points_in_object), got {measured.shape}")
    corr = interior.distortion.correction_jacobians(measured, interior.principal_point_mm)
    residual = proj.photo_mm - np.asarray(interior.principal_point_mm) - corr.correction_mm
    d_interior = proj.d_interior.copy()
    d_interior[:, :, 1:] = -corr.d_principal_point
    d_interior[~proj.in_front] = np.nan
    d_distortion = -corr.d_distortion
    d_distortion[~proj.in_front] = np.nan
    return PhotogrammetricResidualJacobians(residual, proj.in_front, proj.d_rotation, proj.d_center, proj.d_point,
                                            d_interior, d_distortion)


def predict_measured(points_in_object, center_in_object, R_photo_from_object, *, interior: InteriorOrientation,
                     tol_mm: float = 1e-12, max_iterations: int = 30) -> Projection:
    """Where a point should be measured: projection, then the ideal -> measured inverse.

    Returns ``Projection(photo_mm (N, 2), in_front (N,))``: measured photo coordinates in mm
    (``interior.pixel_from_photo`` for pixels), NaN where not in front. The inverse is the
    Newton iteration of ``PhotogrammetricDistortion.measured_from_ideal`` (tolerance ``tol_mm``).
    """
    interior = _interior(interior)
    ideal = project(points_in_object, center_in_object, R_photo_from_object,
                    principal_distance_mm=interior.principal_distance_mm,
                    principal_point_mm=interior.principal_point_mm)
    measured = interior.measured_from_ideal(ideal.photo_mm, tol_mm=tol_mm, max_iterations=max_iterations)
    return Projection(measured, ideal.in_front)


def predict_measured_with_jacobians(points_in_object, center_in_object, R_photo_from_object, *,
                                    interior: InteriorOrientation, tol_mm: float = 1e-12,
                                    max_iterations: int = 30) -> MeasuredPredictionJacobians:
    """``predict_measured`` and its derivatives (``MeasuredPredictionJacobians``).

    The measured point m solves ``correction(m; x0, y0, distortion) = (-c q1/q3, -c q2/q3)``; with
    ``C = d correction/dm`` (2x2): dm/d(geometry, c) = C^-1 d(projection)/d(.),
    dm/d(x0, y0, distortion) = -C^-1 d(correction)/d(.).
    """
    interior = _interior(interior)
    proj = project_with_jacobians(points_in_object, center_in_object, R_photo_from_object,
                                  principal_distance_mm=interior.principal_distance_mm,
                                  principal_point_mm=interior.principal_point_mm)
    measured = interior.measured_from_ideal(proj.photo_mm, tol_mm=tol_mm, max_iterations=max_iterations)
    corr = interior.distortion.correction_jacobians(measured, interior.principal_point_mm)
    c_inv = np.full_like(corr.d_measured, np.nan)
    f = proj.in_front
    c_inv[f] = np.linalg.inv(corr.d_measured[f])
    d_interior = np.empty_like(proj.d_interior)
    d_interior[:, :, :1] = c_inv @ proj.d_interior[:, :, :1]
    d_interior[:, :, 1:] = -c_inv @ corr.d_principal_point
    return MeasuredPredictionJacobians(measured, f, c_inv @ proj.d_rotation, c_inv @ proj.d_center,
                                       c_inv @ proj.d_point, d_interior, -c_inv @ corr.d_distortion)


# ---------------------------------------------------------------------------------------------
# OpenCV form


def opencv_pose_from_photo_pose(R_photo_from_object, center_in_object) -> tuple[np.ndarray, np.ndarray]:
    """(M, X0) -> OpenCV's extrinsics: ``X_camera = R_camera_from_object X + t_camera_from_object``.

    R_photo_from_object: (3, 3) or (N, 3, 3). center_in_object: (3,) or (N, 3) m.
    Returns ``R_camera_from_object = R_CAMERA_FROM_PHOTO @ M`` and ``t = -R_camera_from_object @ X0`` (m),
    the (R, tvec) of ``cv2.projectPoints`` (``cv2.Rodrigues(R)`` for rvec) and COLMAP's
    ``cam_from_world``.
    """
    M = np.asarray(R_photo_from_object, dtype=float)
    single = M.shape == (3, 3)
    M = _rotations("R_photo_from_object", M, 1 if single else len(M))
    center = np.asarray(center_in_object, dtype=float)
    if center.shape != ((3,) if single else (len(M), 3)):
        raise ValueError(f"center_in_object: expected shape {(3,) if single else (len(M), 3)} "
                         f"like R_photo_from_object, got {center.shape}")
    R_camera_from_object = R_CAMERA_FROM_PHOTO @ (M[0] if single else M)
    t = -np.einsum("...ij,...j->...i", R_camera_from_object, center)
    return R_camera_from_object, t


def photo_pose_from_opencv_pose(R_camera_from_object, t_camera_from_object) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of ``opencv_pose_from_photo_pose``: returns (M = R_CAMERA_FROM_PHOTO @ R, X0 = -R^T t)."""
    R = np.asarray(R_camera_from_object, dtype=float)
    t = np.asarray(t_camera_from_object, dtype=float)
    M = R_CAMERA_FROM_PHOTO @ R  # R_CAMERA_FROM_PHOTO is its own inverse
    center = -np.einsum("...ji,...j->...i", R, t)
    return M, center


def project_opencv(points_in_object, center_in_object, R_photo_from_object, *, camera: OpenCVCamera) -> PixelProjection:
    """OpenCV-form projection: object -> camera frame -> normalised -> distorted -> pixels.

    Geometry as in ``project`` (photogrammetric M and X0). ``X_camera = R_CAMERA_FROM_PHOTO q``,
    ``q = M (X - X0)``; ``(xn, yn) = (Xc/Zc, Yc/Zc)``; OpenCV distortion; ``u = fx xd + cx``,
    ``v = fy yd + cy`` in ``camera.pixel_origin``. Returns ``PixelProjection(pixel_px (N, 2),
    in_front (N,))``; in front means Zc > 0 (q3 < 0); other rows are NaN.
    """
    return PixelProjection(*project_opencv_with_jacobians(points_in_object, center_in_object, R_photo_from_object,
                                                           camera=camera)[:2])


def project_opencv_with_jacobians(points_in_object, center_in_object, R_photo_from_object, *,
                                  camera: OpenCVCamera) -> OpenCVProjectionJacobians:
    """``project_opencv`` and its derivatives (``OpenCVProjectionJacobians``).

    d(xn, yn)/dXc = [[1/Zc, 0, -Xc/Zc²], [0, 1/Zc, -Yc/Zc²]], dXc/dq = R_CAMERA_FROM_PHOTO, then
    as ``project_with_jacobians``; the rotation increment dtheta is the photo-frame one.
    """
    if not isinstance(camera, OpenCVCamera):
        raise TypeError(f"camera: expected an OpenCVCamera, got {type(camera).__name__}")
    M, q = _geometry(points_in_object, center_in_object, R_photo_from_object)
    in_front, qx, qy, qz = _camera_frame(q)
    xn, yn = perspective(qx, qy, qz, 1.0, 1.0, 0.0, 0.0)  # the normalised coordinates (X/Z, Y/Z)
    pixel, d_norm, d_intr, d_dist = camera.pixel_from_normalized_jacobians(np.column_stack([xn, yn]))
    d_q = d_norm @ perspective_jacobian(qx, qy, qz, 1.0, 1.0) @ R_CAMERA_FROM_PHOTO
    d_rotation, d_center, d_point = _geometry_jacobians(d_q, M, q)
    return OpenCVProjectionJacobians(pixel, in_front, d_rotation, d_center, d_point, d_intr, d_dist)
