"""The pieces the bulk solver's numba kernels (``ba.adjustment.backends.kernels``) are compiled
from: per observation its point in the camera frame and whitened residual through the pinhole
or OpenCV's distortion (``observe``), the robust loss, its Jacobians with respect to the point,
the pose and the camera's values, and its sums into the normal equations and their border.
Each is inlined into the kernels (numba's inlining at the level of its IR: no call per
observation); without numba they are the Python functions themselves.

The projection is not written here: these compile ``ba.geometry.projection``'s functions and
``ba.geometry.camera.distortion``'s OpenCV model, the ones the numpy reference uses.
"""

from __future__ import annotations

import types
from typing import Any

import numpy as np

from ba.geometry.camera.distortion import (
    opencv_coefficient_derivatives,
    opencv_distort,
    opencv_distort_derivatives,
    opencv_radial_factor,
)
from ba.geometry.projection import (
    distorted_perspective,
    distorted_perspective_derivatives,
    perspective,
    perspective_derivatives,
)

__all__ = ["HAVE_NUMBA", "numba", "jit", "inline", "prange", "calling_compiled", "spd_inverse3", "observe", "robust_loss",
           "pinhole_jacobians", "distorted_jacobians", "intrinsics_terms", "intrinsics_columns", "photogrammetric_terms",
           "add_border", "accumulate"]

try:  # pragma: no cover - depends on the installation
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None  # type: ignore[assignment]
    HAVE_NUMBA = False

def jit(function: Any, *, parallel: bool = False) -> Any:
    """``function`` compiled (cached on disk) where numba is installed, else as it is
    (``parallel``: its ``prange`` loops on every core).

    numpy's error model: a division by zero gives inf or NaN, as in numpy, not Python's
    ZeroDivisionError; the callers check what the kernels return for finiteness and name the
    images and points (``ba.adjustment.backends.bulk.reduced.SingularPoints``)."""
    return numba.njit(cache=True, error_model="numpy", parallel=parallel)(function) if HAVE_NUMBA else function


def inline(function: Any) -> Any:
    """A small function the kernels call per observation, compiled into them (numba's inlining
    at the level of its IR: no call per observation)."""
    return numba.njit(cache=True, inline="always", error_model="numpy")(function) if HAVE_NUMBA else function


# numba's parallel range where numba is installed (the loops that run on every core), else range
prange = numba.prange if HAVE_NUMBA else range

_perspective = inline(perspective)
_perspective_derivatives = inline(perspective_derivatives)


def calling_compiled(function: Any, **compiled: Any) -> Any:
    """A copy of ``function`` whose globals ``compiled`` name the compiled versions of the
    functions it calls: numba resolves a function's globals when it compiles it, and cannot
    call a Python function (the projection through the distortion calls the distortion)."""
    names = dict(function.__globals__)
    names.update(compiled)
    return types.FunctionType(function.__code__, names, function.__name__, function.__defaults__, function.__closure__)


_opencv_distort = inline(opencv_distort)
_opencv_distort_derivatives = inline(opencv_distort_derivatives)
_radial_factor = inline(opencv_radial_factor)
_coefficient_derivatives = inline(opencv_coefficient_derivatives)
_distorted = inline(calling_compiled(distorted_perspective, opencv_distort=_opencv_distort))
_distorted_derivatives = inline(calling_compiled(distorted_perspective_derivatives,
                                                   opencv_distort_derivatives=_opencv_distort_derivatives))


def _spd_inverse3_py(A, j, Ainv):
    """Ainv[j] = A[j]⁻¹ for a symmetric positive definite 3 x 3 block, by Cholesky
    (A = L Lᵀ, A⁻¹ = L⁻ᵀ L⁻¹): stable for the ill-conditioned blocks of narrow-angle points."""
    l00 = np.sqrt(A[j, 0, 0])
    l10 = A[j, 1, 0] / l00
    l20 = A[j, 2, 0] / l00
    l11 = np.sqrt(A[j, 1, 1] - l10 * l10)
    l21 = (A[j, 2, 1] - l20 * l10) / l11
    l22 = np.sqrt(A[j, 2, 2] - l20 * l20 - l21 * l21)
    m00, m11, m22 = 1.0 / l00, 1.0 / l11, 1.0 / l22  # M = L⁻¹, lower triangular
    m10 = -l10 * m00 * m11
    m21 = -l21 * m11 * m22
    m20 = -(l20 * m00 + l21 * m10) * m22
    Ainv[j, 0, 0] = m00 * m00 + m10 * m10 + m20 * m20
    Ainv[j, 0, 1] = m10 * m11 + m20 * m21
    Ainv[j, 0, 2] = m20 * m22
    Ainv[j, 1, 1] = m11 * m11 + m21 * m21
    Ainv[j, 1, 2] = m21 * m22
    Ainv[j, 2, 2] = m22 * m22
    Ainv[j, 1, 0], Ainv[j, 2, 0], Ainv[j, 2, 1] = Ainv[j, 0, 1], Ainv[j, 0, 2], Ainv[j, 1, 2]


spd_inverse3 = inline(_spd_inverse3_py)


def _mark_py(o, R, centers, points, image, point, ideal, inv_sigma, K, D, distorted):
    """Observation o: its point in the camera frame (qx, qy, qz) and its whitened residual
    (projection - mark) / σ (rx, ry); through OpenCV's distortion D[o] (k1 ... k6) where
    ``distorted`` (a problem with cameras in the OpenCV form), else the pinhole. The callers
    pass ``distorted`` as a constant where they can, so that the other branch is compiled away."""
    i, j = image[o], point[o]
    dx = points[j, 0] - centers[i, 0]
    dy = points[j, 1] - centers[i, 1]
    dz = points[j, 2] - centers[i, 2]
    qx = R[i, 0, 0] * dx + R[i, 1, 0] * dy + R[i, 2, 0] * dz
    qy = R[i, 0, 1] * dx + R[i, 1, 1] * dy + R[i, 2, 1] * dz
    qz = R[i, 0, 2] * dx + R[i, 1, 2] * dy + R[i, 2, 2] * dz
    if distorted:
        u, v = _distorted(qx, qy, qz, K[o, 0], K[o, 1], K[o, 2], K[o, 3], D[o, 0], D[o, 1], D[o, 2], D[o, 3], D[o, 4],
                          D[o, 5], D[o, 6], D[o, 7])
    else:
        u, v = _perspective(qx, qy, qz, K[o, 0], K[o, 1], K[o, 2], K[o, 3])
    return qx, qy, qz, (u - ideal[o, 0]) * inv_sigma[o], (v - ideal[o, 1]) * inv_sigma[o]


observe = inline(_mark_py)


def _robust_py(r2, robust, k):
    """(IRLS weight, 2ρ) of a whitened residual of squared length r2 (gtsam's mEstimators)."""
    if robust == 1:
        rn = np.sqrt(r2)
        if rn > k:
            return k / rn, 2.0 * k * rn - k * k
        return 1.0, r2
    if robust == 2:
        return 1.0 / (1.0 + r2 / (k * k)), k * k * np.log1p(r2 / (k * k))
    return 1.0, r2


robust_loss = inline(_robust_py)


def _mark_jacobians_py(o, R, i, qx, qy, qz, K, sw, Jp, Jc):
    """The Jacobians of observation o (on image i), whitened by ``sw``: Jp (2, 3) w.r.t. the
    point, Jc (2, 6) w.r.t. the image's (ω, v)."""
    du_dx, du_dz, dv_dy, dv_dz = _perspective_derivatives(qx, qy, qz, K[o, 0], K[o, 1])
    a00, a02, a11, a12 = du_dx * sw, du_dz * sw, dv_dy * sw, dv_dz * sw
    for c in range(3):  # d/dX = (dpixel/dq) Rᵀ
        Jp[0, c] = a00 * R[i, c, 0] + a02 * R[i, c, 2]
        Jp[1, c] = a11 * R[i, c, 1] + a12 * R[i, c, 2]
    # d/dω = (dpixel/dq) [q]×, [q]× = [[0, -qz, qy], [qz, 0, -qx], [-qy, qx, 0]]
    Jc[0, 0] = a02 * -qy
    Jc[0, 1] = a00 * -qz + a02 * qx
    Jc[0, 2] = a00 * qy
    Jc[1, 0] = a11 * qz + a12 * -qy
    Jc[1, 1] = a12 * qx
    Jc[1, 2] = a11 * -qx
    # d/dv = -(dpixel/dq)
    Jc[0, 3], Jc[0, 4], Jc[0, 5] = -a00, 0.0, -a02
    Jc[1, 3], Jc[1, 4], Jc[1, 5] = 0.0, -a11, -a12


pinhole_jacobians = inline(_mark_jacobians_py)


def _distorted_jacobians_py(o, R, i, qx, qy, qz, K, D, sw, Jp, Jc):
    """``pinhole_jacobians`` through OpenCV's distortion, whose d(pixel)/dq is full (2 x 3)."""
    d0, d1, d2, e0, e1, e2 = _distorted_derivatives(qx, qy, qz, K[o, 0], K[o, 1], D[o, 0], D[o, 1], D[o, 2], D[o, 3],
                                                    D[o, 4], D[o, 5], D[o, 6], D[o, 7])
    d0, d1, d2, e0, e1, e2 = d0 * sw, d1 * sw, d2 * sw, e0 * sw, e1 * sw, e2 * sw
    for c in range(3):  # d/dX = (dpixel/dq) Rᵀ
        Jp[0, c] = d0 * R[i, c, 0] + d1 * R[i, c, 1] + d2 * R[i, c, 2]
        Jp[1, c] = e0 * R[i, c, 0] + e1 * R[i, c, 1] + e2 * R[i, c, 2]
    # d/dω = (dpixel/dq) [q]×, d/dv = -(dpixel/dq)
    Jc[0, 0], Jc[0, 1], Jc[0, 2] = d1 * qz - d2 * qy, d2 * qx - d0 * qz, d0 * qy - d1 * qx
    Jc[1, 0], Jc[1, 1], Jc[1, 2] = e1 * qz - e2 * qy, e2 * qx - e0 * qz, e0 * qy - e1 * qx
    Jc[0, 3], Jc[0, 4], Jc[0, 5] = -d0, -d1, -d2
    Jc[1, 3], Jc[1, 4], Jc[1, 5] = -e0, -e1, -e2


distorted_jacobians = inline(_distorted_jacobians_py)


def _intrinsics_terms_py(o, qx, qy, qz, K, D, sw, Je):
    """Je (2, 12): the derivatives of observation o, whitened by ``sw``, with respect to its
    camera's values fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6 (the OpenCV form)."""
    xn, yn = qx / qz, qy / qz
    k1, k2, p1, p2, k3, k4, k5, k6 = D[o, 0], D[o, 1], D[o, 2], D[o, 3], D[o, 4], D[o, 5], D[o, 6], D[o, 7]
    xd, yd = _opencv_distort(xn, yn, k1, k2, p1, p2, k3, k4, k5, k6)
    s = _radial_factor(xn, yn, k1, k2, k3, k4, k5, k6)
    dc = _coefficient_derivatives(xn, yn, k4, k5, k6, s)
    fu, fv = K[o, 0] * sw, K[o, 1] * sw
    Je[0, 0], Je[1, 0] = xd * sw, 0.0
    Je[0, 1], Je[1, 1] = 0.0, yd * sw
    Je[0, 2], Je[1, 2] = sw, 0.0
    Je[0, 3], Je[1, 3] = 0.0, sw
    for t in range(8):
        Je[0, 4 + t], Je[1, 4 + t] = fu * dc[2 * t], fv * dc[2 * t + 1]


intrinsics_terms = inline(_intrinsics_terms_py)


def _intrinsics_columns_py(o, qx, qy, qz, K, D, sw, icols, Je, Jc):
    """The derivatives of observation o with respect to its camera's values that are unknowns
    of its image (``icols[o]``: the column in the image's block of each of fx ... k6, -1 where
    held; fx and fy share a column where the model has one focal length), into Jc's columns
    6 and up."""
    for c in range(6, Jc.shape[1]):
        Jc[0, c] = 0.0
        Jc[1, c] = 0.0
    intrinsics_terms(o, qx, qy, qz, K, D, sw, Je)
    for t in range(12):
        c = icols[o, t]
        if c >= 0:
            Jc[0, c] += Je[0, t]
            Jc[1, c] += Je[1, t]


intrinsics_columns = inline(_intrinsics_columns_py)


def _photogrammetric_terms_py(o, qx, qy, qz_inv, sw, d_pp, d_dist, pixel_mm, Je):
    """Je (2, 10): the derivatives of observation o, whitened by ``sw``, with respect to its
    camera's ten photogrammetric parameters (self-calibration), from the derivatives of the
    correction of its mark d_pp (N, 2, 2) and d_dist (N, 2, 7) and its pixel size pixel_mm
    (N, 2). r_u = (c X/Z - xc)/pw, r_v = (c Y/Z + yc)/ph."""
    su, sv = sw / pixel_mm[o, 0], sw / pixel_mm[o, 1]
    Je[0, 0], Je[1, 0] = qx * qz_inv * su, qy * qz_inv * sv  # c
    for t in range(2):  # x0, y0: only through the correction
        Je[0, 1 + t], Je[1, 1 + t] = -d_pp[o, 0, t] * su, d_pp[o, 1, t] * sv
    for t in range(7):
        Je[0, 3 + t], Je[1, 3 + t] = -d_dist[o, 0, t] * su, d_dist[o, 1, t] * sv


photogrammetric_terms = inline(_photogrammetric_terms_py)


def _add_border_py(o, i, j, cols, Je, Jp, Jc, rwx, rwy, E, C, H, g_e):
    """The blocks of the cameras' unknowns that border the images' system, of observation o
    with its derivatives Je (2, t) with respect to its camera's parameters: ``cols[o]`` the
    column of each among the unknowns (-1: not estimated; two parameters may share one)."""
    for t in range(Je.shape[1]):
        ct = cols[o, t]
        if ct < 0:
            continue
        e0, e1 = Je[0, t], Je[1, t]
        g_e[ct] += e0 * rwx + e1 * rwy
        for a in range(3):
            E[j, a, ct] += Jp[0, a] * e0 + Jp[1, a] * e1
        for a in range(6):
            C[i, a, ct] += Jc[0, a] * e0 + Jc[1, a] * e1
        for t2 in range(Je.shape[1]):
            c2 = cols[o, t2]
            if c2 >= 0:
                H[ct, c2] += e0 * Je[0, t2] + e1 * Je[1, t2]


add_border = inline(_add_border_py)


def _accumulate_py(o, i, j, d, Jp, Jc, rwx, rwy, A, g_pts, U, g_img, W):
    """Observation o's Jacobians Jp (2, 3), Jc (2, d) and reweighted residual summed into the
    normal equations (its point j, its image i)."""
    for a in range(3):
        g_pts[j, a] += Jp[0, a] * rwx + Jp[1, a] * rwy
        for b in range(3):
            A[j, a, b] += Jp[0, a] * Jp[0, b] + Jp[1, a] * Jp[1, b]
        for b in range(d):
            W[o, a, b] = Jp[0, a] * Jc[0, b] + Jp[1, a] * Jc[1, b]
    for a in range(d):
        g_img[i, a] += Jc[0, a] * rwx + Jc[1, a] * rwy
        for b in range(d):
            U[i, a, b] += Jc[0, a] * Jc[0, b] + Jc[1, a] * Jc[1, b]


accumulate = inline(_accumulate_py)
