"""The two forms of Brown's lens distortion (radial K1..K3, decentering P1, P2), which go in
opposite directions.

``PhotogrammetricDistortion`` (DBAT "Backward (Photogrammetry) model 3", PhotoModeler)
    a *correction* of *measured* photo coordinates in mm: measured -> ideal, closed form;
    ideal -> measured by Newton iteration.
``OpenCVDistortion`` (OpenCV, COLMAP ``OPENCV``)
    a *distortion* of *ideal* normalised coordinates: ideal -> distorted, closed form;
    distorted -> ideal by Newton iteration.

Note that OpenCV's p1 and p2 trade places with P1 and P2 (the coefficient of ``2 x y`` in x is
P2 here, p1 there), and that OpenCV's y axis points down. Both inverses refuse a point
beyond the fold of the polynomial (``DistortionInversionError``, ``ba.geometry.camera.inversion``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ba.errors import InputError
from ba.geometry.camera.inversion import newton_inverse
from ba.geometry.checks import finite_float, float_array, points_2d, principal_point_rows

__all__ = ["CorrectionJacobians", "PhotogrammetricDistortion", "OpenCVDistortion", "opencv_distort",
           "opencv_distort_derivatives", "opencv_coefficient_derivatives", "opencv_radial_factor"]


def _radial_part(x: np.ndarray, y: np.ndarray, k1: float, k2: float, k3: float) -> tuple[np.ndarray, np.ndarray]:
    """``r² = x² + y²`` and the radial factor ``ρ = K1 r² + K2 r⁴ + K3 r⁶`` (N,), the part of
    Brown's polynomial that both forms share (the decentering terms differ between them)."""
    r2 = x * x + y * y
    return r2, r2 * (k1 + r2 * (k2 + r2 * k3))


def _radial_jacobian(x: np.ndarray, y: np.ndarray, k1: float, k2: float,
                     k3: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The share of ``(x (1 + ρ), y (1 + ρ))`` in the Jacobian d(f_x, f_y)/d(x, y): the
    diagonal ``1 + ρ + 2 x² ρ'`` and ``1 + ρ + 2 y² ρ'`` and the off-diagonal ``2 x y ρ'``,
    (N,) each, with ``ρ' = dρ/dr² = K1 + 2 K2 r² + 3 K3 r⁴``."""
    r2, radial = _radial_part(x, y, k1, k2, k3)
    d_radial_d_r2 = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3)
    return (1.0 + radial + 2.0 * x * x * d_radial_d_r2, 1.0 + radial + 2.0 * y * y * d_radial_d_r2,
            2.0 * x * y * d_radial_d_r2)


class CorrectionJacobians(NamedTuple):
    """The photogrammetric correction and its derivatives, for N points.

    correction_mm: (N, 2) ``(xc, yc)`` mm, ideal coordinates relative to the principal point.
    d_measured: (N, 2, 2) d(xc, yc)/d(x_meas, y_meas), dimensionless.
    d_principal_point: (N, 2, 2) d(xc, yc)/d(x0, y0), dimensionless (= -d_measured).
    d_distortion: (N, 2, 7) d(xc, yc)/d(parameters) in the order of
        ``PhotogrammetricDistortion.PARAMETER_NAMES``; units mm per parameter unit.
    """

    correction_mm: np.ndarray
    d_measured: np.ndarray
    d_principal_point: np.ndarray
    d_distortion: np.ndarray


@dataclass(frozen=True, kw_only=True)
class PhotogrammetricDistortion:
    """Brown correction of *measured* photo coordinates (DBAT model 3, PhotoModeler): measured -> ideal.

    With ``(x0, y0)`` the principal point and ``(x, y)`` a measured point in photo coordinates
    (mm, format centre, x right, y up):

        x̄ = x - x0,  ȳ = y - y0                       relative to the principal point
        xa = (1 + as) x̄ + sk ȳ,  ya = ȳ              affinity (DBAT), before the lens terms
        r² = xa² + ya²
        xc = xa (1 + K1 r² + K2 r⁴ + K3 r⁶) + P1 (r² + 2 xa²) + 2 P2 xa ya
        yc = ya (1 + K1 r² + K2 r⁴ + K3 r⁶) + P2 (r² + 2 ya²) + 2 P1 xa ya

    ``(xc, yc)`` are the ideal (distortion-free) coordinates relative to the principal point;
    the collinearity equations predict them as ``(-c q1/q3, -c q2/q3)``. (DBAT's NOTES write
    x0, y0 for x̄, ȳ; here x0, y0 is always the principal point.)

    Fields: ``k1_per_mm2`` (K1, mm^-2), ``k2_per_mm4`` (K2, mm^-4), ``k3_per_mm6`` (K3, mm^-6),
    ``p1_per_mm`` (P1, mm^-1), ``p2_per_mm`` (P2, mm^-1), ``aspect_offset`` (DBAT's "off-unit
    aspect" ``as``, dimensionless; DBAT's camera XML stores ``<aspect>`` as 1 - as) and
    ``skew`` (DBAT's ``sk``, dimensionless). All default to 0 (no correction).
    """

    k1_per_mm2: float = 0.0
    k2_per_mm4: float = 0.0
    k3_per_mm6: float = 0.0
    p1_per_mm: float = 0.0
    p2_per_mm: float = 0.0
    aspect_offset: float = 0.0
    skew: float = 0.0

    PARAMETER_NAMES: ClassVar[tuple[str, ...]] = (
        "k1_per_mm2", "k2_per_mm4", "k3_per_mm6", "p1_per_mm", "p2_per_mm", "aspect_offset", "skew",
    )

    def __post_init__(self) -> None:
        for name in self.PARAMETER_NAMES:
            object.__setattr__(self, name, finite_float(type(self).__name__, name, getattr(self, name)))
        if self.aspect_offset <= -1.0:
            raise InputError(
                f"PhotogrammetricDistortion.aspect_offset: expected > -1 (x scale 1 + as must be "
                f"positive), got {self.aspect_offset!r}"
            )

    @property
    def parameters(self) -> np.ndarray:
        """(7,) the parameters in the order of ``PARAMETER_NAMES``."""
        return np.array([getattr(self, n) for n in self.PARAMETER_NAMES])

    @classmethod
    def from_parameters(cls, values: ArrayLike) -> PhotogrammetricDistortion:
        """Inverse of ``parameters``: (7,) values in the order of ``PARAMETER_NAMES``."""
        values = float_array("values", values, (len(cls.PARAMETER_NAMES),))
        return cls(**dict(zip(cls.PARAMETER_NAMES, values.tolist())))

    def affine_coordinates(self, measured_mm: ArrayLike,
                           principal_point_mm: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(x̄, ȳ, xa, ya)``, (N,) mm each: measured photo coordinates (N, 2) mm relative to
        the principal point (2,) or (N, 2) mm, and after the affinity (class docstring)."""
        xy = points_2d("measured_mm", measured_mm)
        pp = principal_point_rows("principal_point_mm", principal_point_mm, len(xy))
        xbar = xy[:, 0] - pp[:, 0]
        ybar = xy[:, 1] - pp[:, 1]
        return xbar, ybar, (1.0 + self.aspect_offset) * xbar + self.skew * ybar, ybar

    def _lens(self, xa: np.ndarray, ya: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Brown terms on affine-corrected coordinates relative to the principal point."""
        r2, radial = _radial_part(xa, ya, self.k1_per_mm2, self.k2_per_mm4, self.k3_per_mm6)
        xc = xa * (1.0 + radial) + self.p1_per_mm * (r2 + 2.0 * xa * xa) + 2.0 * self.p2_per_mm * xa * ya
        yc = ya * (1.0 + radial) + self.p2_per_mm * (r2 + 2.0 * ya * ya) + 2.0 * self.p1_per_mm * xa * ya
        return xc, yc

    def _lens_jacobian(self, xa: np.ndarray, ya: np.ndarray) -> np.ndarray:
        """(N, 2, 2) d(xc, yc)/d(xa, ya)."""
        p1, p2 = self.p1_per_mm, self.p2_per_mm
        dx, dy, cross = _radial_jacobian(xa, ya, self.k1_per_mm2, self.k2_per_mm4, self.k3_per_mm6)
        jac = np.empty(xa.shape + (2, 2))
        jac[:, 0, 0] = dx + 6.0 * p1 * xa + 2.0 * p2 * ya
        jac[:, 0, 1] = cross + 2.0 * p1 * ya + 2.0 * p2 * xa
        jac[:, 1, 0] = cross + 2.0 * p2 * xa + 2.0 * p1 * ya
        jac[:, 1, 1] = dy + 6.0 * p2 * ya + 2.0 * p1 * xa
        return jac

    def correction(self, measured_mm: ArrayLike, principal_point_mm: ArrayLike) -> np.ndarray:
        """Measured photo coordinates -> ideal coordinates relative to the principal point.

        measured_mm: (N, 2) mm, photo coordinates. principal_point_mm: (2,) or (N, 2) ``(x0, y0)`` mm.
        Returns (N, 2) ``(xc, yc)`` mm (formula in the class docstring).
        """
        _, _, xa, ya = self.affine_coordinates(measured_mm, principal_point_mm)
        return np.stack(self._lens(xa, ya), axis=-1)

    def ideal_from_measured(self, measured_mm: ArrayLike, principal_point_mm: ArrayLike) -> np.ndarray:
        """Measured -> ideal photo coordinates, closed form: ``(x0 + xc, y0 + yc)``, (N, 2) mm."""
        xy = points_2d("measured_mm", measured_mm)
        pp = principal_point_rows("principal_point_mm", principal_point_mm, len(xy))
        return pp + self.correction(xy, pp)

    def correction_jacobians(self, measured_mm: ArrayLike, principal_point_mm: ArrayLike) -> CorrectionJacobians:
        """The correction ``(xc, yc)`` with its analytic derivatives (see ``CorrectionJacobians``).

        Chain: d(xc, yc)/d(x, y) = L A with L = d(xc, yc)/d(xa, ya) and A = [[1 + as, sk], [0, 1]];
        d/d(x0, y0) = -L A; d/d(as) = L[:, 0] x̄; d/d(sk) = L[:, 0] ȳ;
        d/dK_i = (xa, ya) r^(2i); d/dP1 = (r² + 2xa², 2 xa ya); d/dP2 = (2 xa ya, r² + 2ya²).
        """
        xbar, ybar, xa, ya = self.affine_coordinates(measured_mm, principal_point_mm)
        xc, yc = self._lens(xa, ya)
        lens = self._lens_jacobian(xa, ya)
        affine = np.array([[1.0 + self.aspect_offset, self.skew], [0.0, 1.0]])
        d_measured = lens @ affine
        r2 = xa * xa + ya * ya
        d_dist = np.empty(xa.shape + (2, 7))
        d_dist[:, 0, 0], d_dist[:, 1, 0] = xa * r2, ya * r2
        d_dist[:, 0, 1], d_dist[:, 1, 1] = xa * r2**2, ya * r2**2
        d_dist[:, 0, 2], d_dist[:, 1, 2] = xa * r2**3, ya * r2**3
        d_dist[:, 0, 3], d_dist[:, 1, 3] = r2 + 2.0 * xa * xa, 2.0 * xa * ya
        d_dist[:, 0, 4], d_dist[:, 1, 4] = 2.0 * xa * ya, r2 + 2.0 * ya * ya
        d_dist[:, :, 5] = lens[:, :, 0] * xbar[:, None]
        d_dist[:, :, 6] = lens[:, :, 0] * ybar[:, None]
        return CorrectionJacobians(np.stack([xc, yc], axis=-1), d_measured, -d_measured, d_dist)

    def measured_from_ideal(self, ideal_mm: ArrayLike, principal_point_mm: ArrayLike, *, tol_mm: float = 1e-12,
                            max_iterations: int = 30) -> np.ndarray:
        """Ideal -> measured photo coordinates: the inverse of ``ideal_from_measured``.

        ideal_mm: (N, 2) mm, ideal (distortion-free) photo coordinates, e.g. the collinearity
        projection ``(x0 - c q1/q3, y0 - c q2/q3)``. principal_point_mm: (2,) or (N, 2).
        Returns (N, 2) mm, measured photo coordinates ``m`` with
        ``max(|ideal_from_measured(m) - ideal|) <= tol_mm`` per point, found by Newton's method
        on the lens terms (start: no distortion) and then the exact inverse of the affinity.
        Non-finite input rows give NaN rows. Raises ``DistortionInversionError`` if a point has
        not converged after ``max_iterations`` (the correction is not invertible there).
        """
        ideal = points_2d("ideal_mm", ideal_mm)
        pp = principal_point_rows("principal_point_mm", principal_point_mm, len(ideal))
        xa, ya = newton_inverse(self._lens, self._lens_jacobian, ideal - pp, tol=tol_mm, max_iterations=max_iterations,
                                what="ideal -> measured inversion of the photogrammetric correction", inputs=ideal,
                                name="ideal_mm", unit="mm")
        xbar = (xa - self.skew * ya) / (1.0 + self.aspect_offset)
        return pp + np.stack([xbar, ya], axis=-1)


# --------------------------------------------------------------------------------------
# OpenCV's model element by element: these functions take numbers or arrays alike, and the
# bulk solver's numba kernels compile them as they are (one model for the numpy reference,
# the kernels and the report)


def opencv_distort(xn, yn, k1, k2, p1, p2, k3, k4, k5, k6):
    """``(xd, yd)`` of the ideal normalised point (xn, yn) (formula in ``OpenCVDistortion``)."""
    r2 = xn * xn + yn * yn
    s = (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = xn * s + 2.0 * p1 * xn * yn + p2 * (r2 + 2.0 * xn * xn)
    yd = yn * s + p1 * (r2 + 2.0 * yn * yn) + 2.0 * p2 * xn * yn
    return xd, yd


def opencv_distort_derivatives(xn, yn, k1, k2, p1, p2, k3, k4, k5, k6):
    """``d(xd, yd)/d(xn, yn)`` of ``opencv_distort``: ``(dxd/dxn, dxd/dyn, dyd/dxn, dyd/dyn)``."""
    r2 = xn * xn + yn * yn
    num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6))
    s = num / den
    # ds/d(r²) by the quotient rule; r² changes by 2 xn dxn + 2 yn dyn
    ds = ((k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3)) * den - num * (k4 + r2 * (2.0 * k5 + 3.0 * r2 * k6))) / (den * den)
    cross = 2.0 * xn * yn * ds + 2.0 * p1 * xn + 2.0 * p2 * yn
    return (s + 2.0 * xn * xn * ds + 2.0 * p1 * yn + 6.0 * p2 * xn, cross,
            cross, s + 2.0 * yn * yn * ds + 6.0 * p1 * yn + 2.0 * p2 * xn)


def opencv_coefficient_derivatives(xn, yn, k4, k5, k6, s):
    """``d(xd, yd)/d(k1, k2, p1, p2, k3, k4, k5, k6)`` of ``opencv_distort`` as 16 values, x
    then y of each coefficient in that order; ``s`` is the radial factor num/den."""
    r2 = xn * xn + yn * yn
    inv = 1.0 / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    r4, r6 = r2 * r2, r2 * r2 * r2
    return (xn * r2 * inv, yn * r2 * inv, xn * r4 * inv, yn * r4 * inv,
            2.0 * xn * yn, r2 + 2.0 * yn * yn, r2 + 2.0 * xn * xn, 2.0 * xn * yn,
            xn * r6 * inv, yn * r6 * inv,
            -xn * s * r2 * inv, -yn * s * r2 * inv, -xn * s * r4 * inv, -yn * s * r4 * inv,
            -xn * s * r6 * inv, -yn * s * r6 * inv)


def opencv_radial_factor(xn, yn, k1, k2, k3, k4, k5, k6):
    """The radial factor ``s = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)``."""
    r2 = xn * xn + yn * yn
    return (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))


@dataclass(frozen=True, kw_only=True)
class OpenCVDistortion:
    """OpenCV/COLMAP Brown distortion of *ideal normalised* coordinates: ideal -> distorted.

    With ``(xn, yn) = (Xc/Zc, Yc/Zc)`` in the camera frame (x right, y down, z forward),
    ``r² = xn² + yn²`` and the radial factor
    ``s = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)`` (OpenCV's rational
    model; k4 = k5 = k6 = 0 is the polynomial one, COLMAP's ``OPENCV``):

        xd = xn s + 2 p1 xn yn + p2 (r² + 2 xn²)
        yd = yn s + p1 (r² + 2 yn²) + 2 p2 xn yn

    All coefficients are dimensionless. ``coefficients`` gives them in OpenCV's order
    ``(k1, k2, p1, p2, k3, k4, k5, k6)``, which is also the order of ``PARAMETER_NAMES``.
    """

    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0
    k4: float = 0.0
    k5: float = 0.0
    k6: float = 0.0

    PARAMETER_NAMES: ClassVar[tuple[str, ...]] = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")

    def __post_init__(self) -> None:
        for name in self.PARAMETER_NAMES:
            object.__setattr__(self, name, finite_float(type(self).__name__, name, getattr(self, name)))

    @property
    def coefficients(self) -> np.ndarray:
        """(8,) ``(k1, k2, p1, p2, k3, k4, k5, k6)``, OpenCV's ``distCoeffs`` order."""
        return np.array([getattr(self, n) for n in self.PARAMETER_NAMES])

    @property
    def is_rational(self) -> bool:
        """Whether the denominator's k4, k5, k6 are in use."""
        return bool(self.k4 or self.k5 or self.k6)

    @classmethod
    def from_coefficients(cls, coefficients: ArrayLike) -> OpenCVDistortion:
        """From OpenCV's ``distCoeffs`` ``(k1, k2, p1, p2[, k3[, k4, k5, k6]])``; the thin-prism
        and tilt terms are refused."""
        c = np.asarray(coefficients, dtype=float).ravel()
        if c.shape not in ((4,), (5,), (8,)):
            raise InputError(
                f"coefficients: expected (k1, k2, p1, p2), (k1, k2, p1, p2, k3) or (k1, k2, p1, p2, k3, k4, k5, k6), "
                f"got {c.size} values; OpenCV's thin-prism and tilt terms are not supported"
            )
        return cls(**dict(zip(cls.PARAMETER_NAMES, c.tolist())))

    def distort(self, normalized: ArrayLike) -> np.ndarray:
        """Ideal normalised (N, 2) ``(xn, yn)`` -> distorted normalised (N, 2) ``(xd, yd)``."""
        xy = points_2d("normalized", normalized)
        return np.stack(self._distort(xy[:, 0], xy[:, 1]), axis=-1)

    def _distort(self, xn: np.ndarray, yn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return opencv_distort(xn, yn, *self.coefficients)

    def _jacobian_normalized(self, xn: np.ndarray, yn: np.ndarray) -> np.ndarray:
        """(N, 2, 2) d(xd, yd)/d(xn, yn)."""
        d = opencv_distort_derivatives(xn, yn, *self.coefficients)
        return np.stack(np.broadcast_arrays(*d), axis=-1).reshape(np.shape(xn) + (2, 2))

    def distort_jacobians(self, normalized: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distorted points and derivatives.

        Returns ``(distorted (N, 2), d_normalized (N, 2, 2) = d(xd, yd)/d(xn, yn),
        d_coefficients (N, 2, 8) = d(xd, yd)/d(k1, k2, p1, p2, k3, k4, k5, k6))``, all
        dimensionless.
        """
        xy = points_2d("normalized", normalized)
        xn, yn = xy[:, 0], xy[:, 1]
        s = opencv_radial_factor(xn, yn, self.k1, self.k2, self.k3, self.k4, self.k5, self.k6)
        d = opencv_coefficient_derivatives(xn, yn, self.k4, self.k5, self.k6, s)
        d_coef = np.stack(np.broadcast_arrays(*d), axis=-1).reshape(len(xn), 8, 2).transpose(0, 2, 1)
        return np.stack(self._distort(xn, yn), axis=-1), self._jacobian_normalized(xn, yn), d_coef

    def undistort(self, distorted: ArrayLike, *, tol: float = 1e-14, max_iterations: int = 30) -> np.ndarray:
        """Distorted normalised (N, 2) -> ideal normalised (N, 2), the inverse of ``distort``.

        Newton's method from the distorted point, until ``max(|distort(ideal) - distorted|) <= tol``
        per point (normalised units; 1e-14 is 1e-10 px at a focal length of 10,000 px).
        Non-finite rows give NaN rows. Raises ``DistortionInversionError`` if a point has not
        converged after ``max_iterations`` or only beyond the fold of the polynomial.
        """
        target = points_2d("distorted", distorted)
        xn, yn = newton_inverse(self._distort, self._jacobian_normalized, target, tol=tol,
                                max_iterations=max_iterations, what="distorted -> ideal inversion of the OpenCV distortion",
                                inputs=target, name="distorted", unit="(normalised)")
        return np.stack([xn, yn], axis=-1)
