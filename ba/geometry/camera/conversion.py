"""Conversion between the two distortion forms, by a least-squares fit over the image format.

The inverse of a Brown polynomial is not a Brown polynomial: a photogrammetric correction of
measured points and an OpenCV distortion of ideal ones cannot describe the same lens
exactly. The undistorted parts (principal distance, principal point, aspect) convert
exactly; the distortion coefficients are fitted linearly on a grid of pixels that covers the
format, edges included, and the fit returns its residual in pixels (``DistortionFit``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ba.conventions.frames import camera_from_photo, photo_from_camera
from ba.errors import InputError
from ba.geometry.camera.distortion import OpenCVDistortion, PhotogrammetricDistortion
from ba.geometry.camera.models import InteriorOrientation, OpenCVCamera
from ba.geometry.camera.pixels import check_pixel_origin, corner_offset_px
from ba.geometry.checks import float_pair

__all__ = ["DistortionFit", "opencv_camera_from_interior_orientation", "interior_orientation_from_opencv_camera",
           "normalised_from_ideal", "ideal_rays_on_grid", "lstsq_scaled", "pinhole_interior_orientation",
           "PINHOLE_PIXEL_WIDTH_MM"]


@dataclass(frozen=True)
class DistortionFit:
    """Result of converting one distortion form into the other by least squares.

    camera: the fitted ``OpenCVCamera`` or ``InteriorOrientation``.
    rms_px, max_px: RMS and maximum over the grid of the distance, in px of the measured image,
        between where the source and the fitted model put the image of the same ideal ray.
    n_points: number of grid points of the fit.
    """

    camera: OpenCVCamera | InteriorOrientation
    rms_px: float
    max_px: float
    n_points: int


def _format_grid_px(image_size_px: tuple[int, int], grid_points: tuple[int, int]) -> np.ndarray:
    """(n, 2) pixels in the corner convention on a regular grid that covers the format, edges included."""
    nu, nv = (int(g) for g in grid_points)
    if nu < 3 or nv < 3:
        raise InputError(f"grid_points: expected at least (3, 3), got {grid_points!r}")
    u, v = np.meshgrid(np.linspace(0.0, image_size_px[0], nu), np.linspace(0.0, image_size_px[1], nv))
    return np.stack([u.ravel(), v.ravel()], axis=-1)


def normalised_from_ideal(ideal_mm: np.ndarray, principal_distance_mm: float | np.ndarray) -> np.ndarray:
    """Ideal photo coordinates (n, 2) mm (relative to the principal point, y up) -> OpenCV's
    normalised camera coordinates (n, 2) (x right, y down): the photo vector (xc, yc, -c)
    turned into the camera frame by ``camera_from_photo``, divided by its z."""
    c = np.broadcast_to(-np.asarray(principal_distance_mm, dtype=float), len(ideal_mm))
    v = camera_from_photo(np.column_stack([ideal_mm, c]))
    return v[:, :2] / v[:, 2:3]


def ideal_rays_on_grid(interior: InteriorOrientation, grid_points: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """A ``grid_points`` grid of measured pixels (n, 2) over the format (corner origin, edges
    included) and the normalised camera coordinates (n, 2) of their ideal rays, the
    photogrammetric correction applied: what a fit of an OpenCV-like distortion maps back onto
    the pixels."""
    pixels_corner = _format_grid_px(interior.image_size_px, grid_points)
    corr = interior.distortion.correction(interior.photo_from_pixel(pixels_corner), interior.principal_point_mm)
    return pixels_corner, normalised_from_ideal(corr, interior.principal_distance_mm)


def lstsq_scaled(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Least squares with columns scaled to unit norm (the columns r², r⁴, r⁶ differ by decades)."""
    norms = np.linalg.norm(a, axis=0)
    norms[norms == 0.0] = 1.0
    sol, *_ = np.linalg.lstsq(a / norms, b, rcond=None)
    return sol / norms


def _distance_stats(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """RMS and maximum of the distances between the rows of two (n, 2) point sets."""
    d = np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])
    return float(np.sqrt(np.mean(d * d))), float(np.max(d))


def opencv_camera_from_interior_orientation(interior: InteriorOrientation, *, pixel_origin: str,
                                            grid_points: tuple[int, int] = (41, 41)) -> DistortionFit:
    """Fit an ``OpenCVCamera`` to an ``InteriorOrientation`` (photogrammetric correction).

    The undistorted part is exact: ``fx = c / ((1 + as) pixel_width)``, ``fy = c / pixel_height``,
    ``cx = width/2 + x0/pixel_width - offset``, ``cy = height/2 - y0/pixel_height - offset``,
    offset = 0 ("corner") or 0.5 ("center" = OpenCV). The skew ``sk`` has no OpenCV
    counterpart and shows in the residual. On a ``grid_points`` grid of measured pixels over
    the format the photogrammetric correction gives ideal rays, in normalised camera
    coordinates ``(xn, yn) = (xc / c, -yc / c)`` (``R_CAMERA_FROM_PHOTO``); ``(k1, k2, p1, p2, k3)``
    are fitted linearly so that the OpenCV model maps them back onto the measured pixels.
    The two models are inverse in direction (correction of measured points vs distortion of
    ideal ones), so the fit is approximate; its residual is returned (``DistortionFit``).
    """
    pixel_origin = check_pixel_origin(pixel_origin)
    off = corner_offset_px(pixel_origin)
    c = interior.principal_distance_mm
    (w, h), (pw, ph) = interior.image_size_px, interior.pixel_size_mm
    x0, y0 = interior.principal_point_mm
    fx = c / ((1.0 + interior.distortion.aspect_offset) * pw)
    fy = c / ph
    cx = 0.5 * w + x0 / pw - off
    cy = 0.5 * h - y0 / ph - off

    pixels_corner, normalised = ideal_rays_on_grid(interior, grid_points)
    xn, yn = normalised[:, 0], normalised[:, 1]
    target = pixels_corner - off

    r2 = xn * xn + yn * yn
    n = len(xn)
    a = np.zeros((2 * n, 5))
    a[:n] = fx * np.column_stack([xn * r2, xn * r2**2, 2 * xn * yn, r2 + 2 * xn * xn, xn * r2**3])
    a[n:] = fy * np.column_stack([yn * r2, yn * r2**2, r2 + 2 * yn * yn, 2 * xn * yn, yn * r2**3])
    b = np.concatenate([target[:, 0] - cx - fx * xn, target[:, 1] - cy - fy * yn])
    coeffs = lstsq_scaled(a, b)
    camera = OpenCVCamera(fx_px=fx, fy_px=fy, cx_px=cx, cy_px=cy, image_size_px=interior.image_size_px,
                          pixel_origin=pixel_origin, distortion=OpenCVDistortion.from_coefficients(coeffs))
    rms, mx = _distance_stats(camera.pixel_from_normalized(np.column_stack([xn, yn])), target)
    return DistortionFit(camera, rms, mx, n)


def interior_orientation_from_opencv_camera(camera: OpenCVCamera, *, pixel_size_mm: tuple[float, float],
                                            grid_points: tuple[int, int] = (41, 41)) -> DistortionFit:
    """Fit an ``InteriorOrientation`` (photogrammetric correction) to an ``OpenCVCamera``.

    pixel_size_mm: (pixel_width_mm, pixel_height_mm), which OpenCV does not know. The
    undistorted part is exact: ``c = fy pixel_height``, ``as = fy pixel_height / (fx pixel_width) - 1``,
    ``sk = 0``, ``x0 = (cx_corner - width/2) pixel_width``, ``y0 = (height/2 - cy_corner) pixel_height``.
    On a grid of measured pixels the OpenCV model is inverted to ideal rays, and
    (K1, K2, K3, P1, P2) are fitted linearly so that the correction of the measured points
    gives those rays. The residual (``DistortionFit``) is measured in the image: the fitted
    model's ideal -> measured inverse against the grid pixels.
    """
    owner = "interior_orientation_from_opencv_camera"
    pw, ph = float_pair(owner, "pixel_size_mm", pixel_size_mm, positive=True)
    off = corner_offset_px(camera.pixel_origin)
    w, h = camera.image_size_px
    c = camera.fy_px * ph
    aspect_offset = camera.fy_px * ph / (camera.fx_px * pw) - 1.0
    pp = ((camera.cx_px + off - 0.5 * w) * pw, (0.5 * h - camera.cy_px - off) * ph)
    linear = InteriorOrientation(principal_distance_mm=c, principal_point_mm=pp, image_size_px=(w, h),
                                 pixel_size_mm=(pw, ph),
                                 distortion=PhotogrammetricDistortion(aspect_offset=aspect_offset))

    pixels_corner = _format_grid_px(camera.image_size_px, grid_points)
    normalized = camera.normalized_from_pixel(pixels_corner - off)
    in_photo = photo_from_camera(np.column_stack([normalized, np.ones(len(normalized))]))
    ideal_rel = -c * in_photo[:, :2] / in_photo[:, 2:3]  # (xc, yc): the ray (xc, yc, -c) in the photo frame
    measured = linear.photo_from_pixel(pixels_corner)
    _, _, xa, ya = linear.distortion.affine_coordinates(measured, pp)

    r2 = xa * xa + ya * ya
    n = len(xa)
    a = np.zeros((2 * n, 5))
    a[:n] = np.column_stack([xa * r2, xa * r2**2, xa * r2**3, r2 + 2 * xa * xa, 2 * xa * ya])
    a[n:] = np.column_stack([ya * r2, ya * r2**2, ya * r2**3, 2 * xa * ya, r2 + 2 * ya * ya])
    b = np.concatenate([ideal_rel[:, 0] - xa, ideal_rel[:, 1] - ya])
    k1, k2, k3, p1, p2 = lstsq_scaled(a, b)
    interior = InteriorOrientation(
        principal_distance_mm=c, principal_point_mm=pp, image_size_px=(w, h), pixel_size_mm=(pw, ph),
        distortion=PhotogrammetricDistortion(k1_per_mm2=k1, k2_per_mm4=k2, k3_per_mm6=k3, p1_per_mm=p1,
                                             p2_per_mm=p2, aspect_offset=aspect_offset))
    back = interior.pixel_from_photo(interior.measured_from_ideal(ideal_rel + np.asarray(pp)))
    rms, mx = _distance_stats(back, pixels_corner)
    return DistortionFit(interior, rms, mx, n)


#: the pixel width (mm) of the pinhole interior orientation that stands for a camera in the
#: OpenCV form, which has no pixel size: any value gives the same rays
PINHOLE_PIXEL_WIDTH_MM = 0.001


def pinhole_interior_orientation(camera: OpenCVCamera) -> InteriorOrientation:
    """The photogrammetric interior orientation with the pinhole of ``camera`` and no
    distortion: ``c / pw = fx``, ``c / ph = fy``, the principal point at (cx, cy) (exact up to
    rounding; the pixel width is ``PINHOLE_PIXEL_WIDTH_MM``, the pixel height c / fy). With the
    marks undistorted by ``camera`` it gives the same rays: what the start values and the
    checks of the start take, which work in photo coordinates."""
    cam = camera.with_pixel_origin("corner")
    pw = PINHOLE_PIXEL_WIDTH_MM
    c = cam.fx_px * pw
    ph = c / cam.fy_px
    w, h = cam.image_size_px
    return InteriorOrientation(principal_distance_mm=c, principal_point_mm=((cam.cx_px - w / 2) * pw, -(cam.cy_px - h / 2) * ph),
                               image_size_px=cam.image_size_px, pixel_size_mm=(pw, ph))
