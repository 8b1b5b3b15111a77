"""The two camera models: the photogrammetric interior orientation and OpenCV's pinhole camera.

``InteriorOrientation``
    principal distance c and principal point (x0, y0) in mm in photo coordinates, the pixel
    grid, and a ``PhotogrammetricDistortion`` (a correction of measured coordinates). An
    image point is the photo-frame vector ``(x - x0, y - y0, -c)``.
``OpenCVCamera``
    fx, fy, cx, cy in pixels in an explicit ``pixel_origin``, and an ``OpenCVDistortion`` of
    ideal normalised camera coordinates ``(Xc/Zc, Yc/Zc)`` (x right, y down, z forward).

Conversions between the two are fits (``ba.geometry.camera.conversion``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ba.errors import InputError
from ba.geometry.camera.distortion import OpenCVDistortion, PhotogrammetricDistortion
from ba.geometry.camera.opencv_models import DEFAULT_MODEL, INTRINSICS, intrinsic_index, model_parameters
from ba.geometry.camera.pixels import (
    check_pixel_origin,
    corner_offset_px,
    photo_from_pixel,
    pixel_from_photo,
    principal_point_from_dbat,
)
from ba.geometry.checks import finite_float, float_array, float_pair, image_size_pair, points_2d, positive_float

__all__ = ["InteriorOrientation", "OpenCVCamera"]


@dataclass(frozen=True, kw_only=True)
class InteriorOrientation:
    """Interior orientation of a photogrammetric camera (photo coordinates in mm).

    principal_distance_mm: c, mm, > 0.
    principal_point_mm: (x0, y0) mm in photo coordinates (format centre, x right, y up). From
        DBAT's or PhotoModeler's (px, py) (top-left corner, y down) use ``from_dbat`` or
        ``principal_point_from_dbat``.
    image_size_px: (width_px, height_px), whole pixels.
    pixel_size_mm: (pixel_width_mm, pixel_height_mm), > 0.
    distortion: ``PhotogrammetricDistortion``, the correction of measured coordinates
        (default: none).
    """

    principal_distance_mm: float
    principal_point_mm: tuple[float, float]
    image_size_px: tuple[int, int]
    pixel_size_mm: tuple[float, float]
    distortion: PhotogrammetricDistortion = field(default_factory=PhotogrammetricDistortion)

    def __post_init__(self) -> None:
        owner = type(self).__name__
        object.__setattr__(self, "principal_distance_mm",
                           positive_float(owner, "principal_distance_mm", self.principal_distance_mm))
        object.__setattr__(self, "principal_point_mm",
                           float_pair(owner, "principal_point_mm", self.principal_point_mm, positive=False))
        object.__setattr__(self, "image_size_px", image_size_pair(owner, "image_size_px", self.image_size_px))
        object.__setattr__(self, "pixel_size_mm",
                           float_pair(owner, "pixel_size_mm", self.pixel_size_mm, positive=True))
        if not isinstance(self.distortion, PhotogrammetricDistortion):
            raise TypeError(
                f"{owner}.distortion: expected a PhotogrammetricDistortion (a correction of measured "
                f"photo coordinates in mm), got {type(self.distortion).__name__}; an OpenCV model "
                f"distorts ideal normalised coordinates instead: convert it with "
                f"interior_orientation_from_opencv_camera"
            )

    @classmethod
    def from_dbat(cls, *, principal_distance_mm: float, pp_from_top_left_mm: tuple[float, float],
                  image_size_px: tuple[int, int], pixel_size_mm: tuple[float, float],
                  distortion: PhotogrammetricDistortion | None = None) -> InteriorOrientation:
        """Build from DBAT's camera values: ``pp_from_top_left_mm`` = DBAT's (px, py), y down.

        DBAT converts pixels with one pixel size for both axes; pass (sz, sz) to match it.
        """
        io = cls(principal_distance_mm=principal_distance_mm, principal_point_mm=(0.0, 0.0),
                 image_size_px=image_size_px, pixel_size_mm=pixel_size_mm,
                 distortion=distortion if distortion is not None else PhotogrammetricDistortion())
        pp = principal_point_from_dbat(pp_from_top_left_mm, format_size_mm=io.format_size_mm)
        return cls(principal_distance_mm=io.principal_distance_mm, principal_point_mm=pp,
                   image_size_px=io.image_size_px, pixel_size_mm=io.pixel_size_mm, distortion=io.distortion)

    @property
    def format_size_mm(self) -> tuple[float, float]:
        """(W_mm, H_mm) = image size in px times pixel size."""
        return (self.image_size_px[0] * self.pixel_size_mm[0], self.image_size_px[1] * self.pixel_size_mm[1])

    def photo_from_pixel(self, pixel_px: ArrayLike, *, pixel_origin: str = "corner") -> np.ndarray:
        """(N, 2) px -> (N, 2) mm photo coordinates; see the module function ``photo_from_pixel``."""
        return photo_from_pixel(pixel_px, image_size_px=self.image_size_px, pixel_size_mm=self.pixel_size_mm,
                                pixel_origin=pixel_origin)

    def pixel_from_photo(self, photo_mm: ArrayLike, *, pixel_origin: str = "corner") -> np.ndarray:
        """(N, 2) mm photo coordinates -> (N, 2) px; see the module function ``pixel_from_photo``."""
        return pixel_from_photo(photo_mm, image_size_px=self.image_size_px, pixel_size_mm=self.pixel_size_mm,
                                pixel_origin=pixel_origin)

    def ideal_from_measured(self, measured_mm: ArrayLike) -> np.ndarray:
        """(N, 2) measured photo coordinates mm -> (N, 2) ideal photo coordinates mm (closed form)."""
        return self.distortion.ideal_from_measured(measured_mm, self.principal_point_mm)

    def measured_from_ideal(self, ideal_mm: ArrayLike, *, tol_mm: float = 1e-12, max_iterations: int = 30) -> np.ndarray:
        """(N, 2) ideal photo coordinates mm -> (N, 2) measured photo coordinates mm (Newton)."""
        return self.distortion.measured_from_ideal(ideal_mm, self.principal_point_mm, tol_mm=tol_mm,
                                                   max_iterations=max_iterations)


@dataclass(frozen=True, kw_only=True)
class OpenCVCamera:
    """A pinhole camera with OpenCV's distortion, in pixels: ``u = fx xd + cx``, ``v = fy yd + cy``.

    fx_px, fy_px: focal lengths, px, > 0. cx_px, cy_px: principal point, px, in the convention
    ``pixel_origin`` names, which is required: "center" for OpenCV (first pixel centre at
    (0, 0)), "corner" for COLMAP (first pixel centre at (0.5, 0.5), as this package's pixels).
    image_size_px: (width_px, height_px). distortion: ``OpenCVDistortion`` of ideal normalised
    coordinates (default none). No skew: ``cv2.projectPoints`` ignores K[0, 1]. model: which
    values are parameters, by COLMAP's names (``OPENCV_MODELS``; default FULL_OPENCV, all of
    them): the others must be 0, and a model with one focal length needs fx = fy.
    """

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    image_size_px: tuple[int, int]
    pixel_origin: str
    distortion: OpenCVDistortion = field(default_factory=OpenCVDistortion)
    model: str = DEFAULT_MODEL

    INTRINSIC_NAMES: ClassVar[tuple[str, ...]] = ("fx_px", "fy_px", "cx_px", "cy_px")

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("fx_px", "fy_px"):
            object.__setattr__(self, name, positive_float(owner, name, getattr(self, name)))
        for name in ("cx_px", "cy_px"):
            object.__setattr__(self, name, finite_float(owner, name, getattr(self, name)))
        object.__setattr__(self, "image_size_px", image_size_pair(owner, "image_size_px", self.image_size_px))
        check_pixel_origin(self.pixel_origin)
        if not isinstance(self.distortion, OpenCVDistortion):
            raise TypeError(
                f"{owner}.distortion: expected an OpenCVDistortion (distortion of ideal normalised "
                f"coordinates), got {type(self.distortion).__name__}; convert a photogrammetric "
                f"correction with opencv_camera_from_interior_orientation"
            )
        names = model_parameters(self.model)
        if "f" in names and self.fx_px != self.fy_px:
            raise InputError(f"{owner}: model {self.model} has one focal length, got fx_px = {self.fx_px!r} "
                             f"and fy_px = {self.fy_px!r}")
        unused = [n for n in OpenCVDistortion.PARAMETER_NAMES if n not in names and getattr(self.distortion, n) != 0]
        if unused:
            got = getattr(self.distortion, unused[0])
            raise InputError(f"{owner}: model {self.model} has no {', '.join(unused)} "
                             f"(its parameters are {', '.join(names)}), got {unused[0]} = {got!r}")

    @classmethod
    def from_camera_matrix(cls, camera_matrix: ArrayLike, dist_coeffs: ArrayLike, *,
                           image_size_px: tuple[int, int], pixel_origin: str) -> OpenCVCamera:
        """From OpenCV's 3x3 ``cameraMatrix`` and ``distCoeffs`` (k1, k2, p1, p2[, k3])."""
        k = float_array("camera_matrix", camera_matrix, (3, 3))
        if k[0, 1] != 0.0 or k[1, 0] != 0.0 or np.any(k[2] != (0.0, 0.0, 1.0)):
            raise InputError(f"camera_matrix: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {k.tolist()}")
        return cls(fx_px=k[0, 0], fy_px=k[1, 1], cx_px=k[0, 2], cy_px=k[1, 2], image_size_px=image_size_px,
                   pixel_origin=pixel_origin, distortion=OpenCVDistortion.from_coefficients(dist_coeffs))

    @classmethod
    def from_params(cls, model: str, params: ArrayLike, *, image_size_px: tuple[int, int],
                    pixel_origin: str) -> OpenCVCamera:
        """From the parameters of ``model`` in COLMAP's order (``OPENCV_MODELS``)."""
        names = model_parameters(model)
        p = float_array("params", params, (len(names),))
        value = dict(zip(INTRINSICS, np.zeros(len(INTRINSICS)).tolist()))
        for name, v in zip(names, p.tolist()):
            for k in intrinsic_index(name):
                value[INTRINSICS[k]] = v
        return cls(fx_px=value["fx"], fy_px=value["fy"], cx_px=value["cx"], cy_px=value["cy"], image_size_px=image_size_px,
                   pixel_origin=pixel_origin, model=model,
                   distortion=OpenCVDistortion(**{n: value[n] for n in OpenCVDistortion.PARAMETER_NAMES}))

    @property
    def params(self) -> np.ndarray:
        """The parameters of its model in COLMAP's order (``OPENCV_MODELS``)."""
        value = self.intrinsics
        return np.array([value[intrinsic_index(n)[0]] for n in model_parameters(self.model)])

    @property
    def intrinsics(self) -> np.ndarray:
        """(12,) every value in the order of ``INTRINSICS``: fx, fy, cx, cy px, then k1, k2,
        p1, p2, k3, k4, k5, k6."""
        return np.concatenate([[self.fx_px, self.fy_px, self.cx_px, self.cy_px], self.distortion.coefficients])

    @property
    def camera_matrix(self) -> np.ndarray:
        """(3, 3) ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` px, principal point in ``pixel_origin``."""
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]])

    def with_pixel_origin(self, pixel_origin: str) -> OpenCVCamera:
        """The same camera with its principal point expressed in the other pixel convention."""
        shift = corner_offset_px(self.pixel_origin) - corner_offset_px(pixel_origin)
        return OpenCVCamera(fx_px=self.fx_px, fy_px=self.fy_px, cx_px=self.cx_px + shift, cy_px=self.cy_px + shift,
                            image_size_px=self.image_size_px, pixel_origin=pixel_origin, distortion=self.distortion,
                            model=self.model)

    def pixel_from_normalized(self, normalized: ArrayLike) -> np.ndarray:
        """Ideal normalised (N, 2) -> distorted pixels (N, 2) px in ``pixel_origin``."""
        d = self.distortion.distort(normalized)
        return np.stack([self.fx_px * d[:, 0] + self.cx_px, self.fy_px * d[:, 1] + self.cy_px], axis=-1)

    def pixel_from_normalized_jacobians(self, normalized: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pixels and derivatives: ``(pixel_px (N, 2), d_normalized (N, 2, 2) px,
        d_intrinsics (N, 2, 4) w.r.t. (fx, fy, cx, cy), d_distortion (N, 2, 8) px w.r.t.
        (k1, k2, p1, p2, k3, k4, k5, k6))``."""
        d, d_norm, d_coef = self.distortion.distort_jacobians(normalized)
        scale = np.array([self.fx_px, self.fy_px])[None, :, None]
        pixel = np.stack([self.fx_px * d[:, 0] + self.cx_px, self.fy_px * d[:, 1] + self.cy_px], axis=-1)
        d_intr = np.zeros(d.shape[:1] + (2, 4))
        d_intr[:, 0, 0] = d[:, 0]
        d_intr[:, 1, 1] = d[:, 1]
        d_intr[:, 0, 2] = 1.0
        d_intr[:, 1, 3] = 1.0
        return pixel, scale * d_norm, d_intr, scale * d_coef

    def normalized_from_pixel(self, pixel_px: ArrayLike, *, tol: float = 1e-14, max_iterations: int = 30) -> np.ndarray:
        """Distorted pixels (N, 2) in ``pixel_origin`` -> ideal normalised (N, 2) (Newton, see ``undistort``)."""
        uv = points_2d("pixel_px", pixel_px)
        d = np.stack([(uv[:, 0] - self.cx_px) / self.fx_px, (uv[:, 1] - self.cy_px) / self.fy_px], axis=-1)
        return self.distortion.undistort(d, tol=tol, max_iterations=max_iterations)
