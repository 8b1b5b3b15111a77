"""Compiled kernels of the bulk solver (numba); without numba the solver runs the vectorised
numpy code of ``ba.adjustment.backends.bulk``.

numba is optional (``pip install ba[fast]``; about 200 MB with llvmlite). The projection is not
written here: the kernels compile ``ba.geometry.projection.perspective`` and
``perspective_derivatives``, the functions the numpy reference (``mark_jacobians``) and the
report use, so there is one model. The rest is the bookkeeping that makes them fast: each
observation's Jacobians summed straight into the normal equations in one pass, the points'
Schur complement assembled point by point into the images' system, the back-substitution.
The kernels are compiled once and cached on disk.

Conventions of ``ba.geometry.projection``: q = Rᵀ (X - X0) with R = R_object_from_camera,
``dq/dω = [q]×``, ``dq/dv = -I``, ``dq/dX = Rᵀ``; robust codes 0 none, 1 Huber, 2 Cauchy
(IRLS weights at the residual).
"""

from __future__ import annotations

import contextlib
import types
from collections.abc import Iterator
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

try:  # pragma: no cover - depends on the installation
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None  # type: ignore[assignment]
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "ROBUST_CODES", "linearise", "cost", "mark_terms", "mark_checks", "schur_blocks", "back_substitute",
           "threads", "warm_up"]

ROBUST_CODES = {"none": 0, "huber": 1, "cauchy": 2}


def _jit(function: Any, *, parallel: bool = False) -> Any:
    """``function`` compiled (cached on disk) where numba is installed, else as it is
    (``parallel``: its ``_prange`` loops on every core).

    numpy's error model: a division by zero gives inf or NaN, as in numpy, not Python's
    ZeroDivisionError; the callers check what the kernels return for finiteness and name the
    images and points (``ba.adjustment.backends.bulk.reduced.SingularPoints``)."""
    return numba.njit(cache=True, error_model="numpy", parallel=parallel)(function) if HAVE_NUMBA else function


def _inline(function: Any) -> Any:
    """A small function the kernels call per observation, compiled into them (numba's inlining
    at the level of its IR: no call per observation)."""
    return numba.njit(cache=True, inline="always", error_model="numpy")(function) if HAVE_NUMBA else function


# numba's parallel range where numba is installed (the loops that run on every core), else range
_prange = numba.prange if HAVE_NUMBA else range

_perspective = _inline(perspective)
_perspective_derivatives = _inline(perspective_derivatives)


def _calling_compiled(function: Any, **compiled: Any) -> Any:
    """A copy of ``function`` whose globals ``compiled`` name the compiled versions of the
    functions it calls: numba resolves a function's globals when it compiles it, and cannot
    call a Python function (the projection through the distortion calls the distortion)."""
    names = dict(function.__globals__)
    names.update(compiled)
    return types.FunctionType(function.__code__, names, function.__name__, function.__defaults__, function.__closure__)


_opencv_distort = _inline(opencv_distort)
_opencv_distort_derivatives = _inline(opencv_distort_derivatives)
_radial_factor = _inline(opencv_radial_factor)
_coefficient_derivatives = _inline(opencv_coefficient_derivatives)
_distorted = _inline(_calling_compiled(distorted_perspective, opencv_distort=_opencv_distort))
_distorted_derivatives = _inline(_calling_compiled(distorted_perspective_derivatives,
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


_spd_inverse3 = _inline(_spd_inverse3_py)


def _mark_py(o, R, centers, points, image, point, ideal, inv_sigma, K, D):
    """Observation o: its point in the camera frame (qx, qy, qz) and its whitened residual
    (projection - mark) / σ (rx, ry); through OpenCV's distortion D[o] (k1 ... k6) where D has
    rows (a problem with cameras in the OpenCV form), else the pinhole."""
    i, j = image[o], point[o]
    dx = points[j, 0] - centers[i, 0]
    dy = points[j, 1] - centers[i, 1]
    dz = points[j, 2] - centers[i, 2]
    qx = R[i, 0, 0] * dx + R[i, 1, 0] * dy + R[i, 2, 0] * dz
    qy = R[i, 0, 1] * dx + R[i, 1, 1] * dy + R[i, 2, 1] * dz
    qz = R[i, 0, 2] * dx + R[i, 1, 2] * dy + R[i, 2, 2] * dz
    if D.shape[0] > 0:
        u, v = _distorted(qx, qy, qz, K[o, 0], K[o, 1], K[o, 2], K[o, 3], D[o, 0], D[o, 1], D[o, 2], D[o, 3], D[o, 4],
                          D[o, 5], D[o, 6], D[o, 7])
    else:
        u, v = _perspective(qx, qy, qz, K[o, 0], K[o, 1], K[o, 2], K[o, 3])
    return qx, qy, qz, (u - ideal[o, 0]) * inv_sigma[o], (v - ideal[o, 1]) * inv_sigma[o]


_mark = _inline(_mark_py)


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


_robust = _inline(_robust_py)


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


_mark_jacobians = _inline(_mark_jacobians_py)


def _distorted_jacobians_py(o, R, i, qx, qy, qz, K, D, sw, Jp, Jc):
    """``_mark_jacobians`` through OpenCV's distortion, whose d(pixel)/dq is full (2 x 3)."""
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


_distorted_jacobians = _inline(_distorted_jacobians_py)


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


_intrinsics_terms = _inline(_intrinsics_terms_py)


def _intrinsics_columns_py(o, qx, qy, qz, K, D, sw, icols, Je, Jc):
    """The derivatives of observation o with respect to its camera's values that are unknowns
    of its image (``icols[o]``: the column in the image's block of each of fx ... k6, -1 where
    held; fx and fy share a column where the model has one focal length), into Jc's columns
    6 and up."""
    for c in range(6, Jc.shape[1]):
        Jc[0, c] = 0.0
        Jc[1, c] = 0.0
    _intrinsics_terms(o, qx, qy, qz, K, D, sw, Je)
    for t in range(12):
        c = icols[o, t]
        if c >= 0:
            Jc[0, c] += Je[0, t]
            Jc[1, c] += Je[1, t]


_intrinsics_columns = _inline(_intrinsics_columns_py)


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


_photogrammetric_terms = _inline(_photogrammetric_terms_py)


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


_add_border = _inline(_add_border_py)


def _linearise(R, centers, points, image, point, ideal, inv_sigma, K, D, icols, robust, k_robust,
               A, g_pts, U, g_img, W, res, d_pp, d_dist, pixel_mm, cols, E, C, H, g_e):
    """Jacobians of every observation and their sums into the normal equations, in one pass:
    fills A (P,3,3), g_pts (P,3), U (n,d,d), g_img (n,d), W (N,3,d), res (N,2) (whitened,
    reweighted), and with self-calibration (``E.shape[2] > 0``) the cameras' blocks with the
    points E (P,3,m), with the images C (n,6,m), their own H (m,m) and g_e (m). d = 6 + the
    camera values that are unknowns of each image (``icols``; D: OpenCV's distortion).
    Returns Σ 2ρ."""
    total = 0.0
    d = U.shape[1]
    Jp = np.empty((2, 3))
    Jc = np.zeros((2, d))
    Je = np.empty((2, 10))
    Jk = np.empty((2, 12))
    calibrating = E.shape[2] > 0
    photogrammetric = d_pp.shape[0] > 0  # else the border's unknowns are cameras in the OpenCV form
    distorted = D.shape[0] > 0
    for o in range(len(image)):
        i, j = image[o], point[o]
        qx, qy, qz, rx, ry = _mark(o, R, centers, points, image, point, ideal, inv_sigma, K, D)
        w, rho = _robust(rx * rx + ry * ry, robust, k_robust)
        total += rho
        sw = np.sqrt(w) * inv_sigma[o]
        if distorted:
            _distorted_jacobians(o, R, i, qx, qy, qz, K, D, sw, Jp, Jc)
        else:
            _mark_jacobians(o, R, i, qx, qy, qz, K, sw, Jp, Jc)
        if d > 6:
            _intrinsics_columns(o, qx, qy, qz, K, D, sw, icols, Jk, Jc)
        rwx, rwy = rx * np.sqrt(w), ry * np.sqrt(w)
        res[o, 0], res[o, 1] = rwx, rwy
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
        if calibrating and photogrammetric:
            _photogrammetric_terms(o, qx, qy, 1.0 / qz, sw, d_pp, d_dist, pixel_mm, Je)
            _add_border(o, i, j, cols, Je, Jp, Jc, rwx, rwy, E, C, H, g_e)
        elif calibrating:
            _intrinsics_terms(o, qx, qy, qz, K, D, sw, Jk)
            _add_border(o, i, j, cols, Jk, Jp, Jc, rwx, rwy, E, C, H, g_e)
    return total


def _cost(R, centers, points, image, point, ideal, inv_sigma, K, D, robust, k_robust):
    """Σ 2ρ of the whitened residuals (2 x the cost), as in ``_linearise``."""
    total = 0.0
    for o in range(len(image)):
        _, _, _, rx, ry = _mark(o, R, centers, points, image, point, ideal, inv_sigma, K, D)
        total += _robust(rx * rx + ry * ry, robust, k_robust)[1]
    return total


def _mark_checks(R, centers, points, image, point, ideal, inv_sigma, K, D, r2, depth):
    """Every observation's squared whitened residual r2 (N,) and the depth of its point in
    the camera frame (N,), > 0 in front: for the checks before and after the first step
    (each observation on its own, so the loop runs on every core)."""
    for o in _prange(len(image)):
        _, _, qz, rx, ry = _mark(o, R, centers, points, image, point, ideal, inv_sigma, K, D)
        r2[o] = rx * rx + ry * ry
        depth[o] = qz


def _mark_terms(R, centers, points, image, point, ideal, inv_sigma, K, D, icols, res, Jp_all, Jc_all):
    """Every observation's whitened residual res (N, 2) and Jacobians Jp_all (N, 2, 3),
    Jc_all (N, 2, d), as ``_linearise`` computes them (no robust weights): for the tests of
    the kernels against the numpy reference."""
    Jp = np.empty((2, 3))
    d = Jc_all.shape[2]
    Jc = np.zeros((2, d))
    Jk = np.empty((2, 12))
    for o in range(len(image)):
        qx, qy, qz, rx, ry = _mark(o, R, centers, points, image, point, ideal, inv_sigma, K, D)
        if D.shape[0] > 0:
            _distorted_jacobians(o, R, image[o], qx, qy, qz, K, D, inv_sigma[o], Jp, Jc)
        else:
            _mark_jacobians(o, R, image[o], qx, qy, qz, K, inv_sigma[o], Jp, Jc)
        if d > 6:
            _intrinsics_columns(o, qx, qy, qz, K, D, inv_sigma[o], icols, Jk, Jc)
        res[o, 0], res[o, 1] = rx, ry
        Jp_all[o] = Jp
        Jc_all[o] = Jc


def _back_substitute(W, Ainv, g_pts, dc, starts, counts, image):
    """δp_j = -A_j⁻¹ (g_j + Σ W_k δc_k) and Wδc (P, 3)."""
    P = len(starts)
    d = W.shape[2]
    dp = np.zeros((P, 3))
    Wdc = np.zeros((P, 3))
    for j in range(P):
        s, m = starts[j], counts[j]
        for a in range(m):
            k = s + a
            c = image[k]
            for r in range(3):
                acc = 0.0
                for q in range(d):
                    acc += W[k, r, q] * dc[c, q]
                Wdc[j, r] += acc
        for r in range(3):
            dp[j, r] = -(Ainv[j, r, 0] * (g_pts[j, 0] + Wdc[j, 0]) + Ainv[j, r, 1] * (g_pts[j, 1] + Wdc[j, 1])
                         + Ainv[j, r, 2] * (g_pts[j, 2] + Wdc[j, 2]))
    return dp, Wdc


def _schur_blocks(W, A, g_pts, starts, counts, image, slot_of, B, Ainv, red):
    """The points' Schur complement, the inverses of their 3 x 3 blocks and the reduced
    right-hand side in one pass: fills the blocks of Σ_j W_jᵀ A_j⁻¹ W_j that can be non-zero,
    B (slots, d, d), block (i, j), i <= j, at ``slot_of[i, j]`` (the image pairs that share a
    point, and i = j); Ainv (P, 3, 3); red (n, d) = Σ_j W_jᵀ A_j⁻¹ g_j. A_j is symmetric
    positive definite. W (N, 3, d) is sorted by point (starts, counts)."""
    d = W.shape[2]
    V = np.empty((3, d))
    h = np.empty(3)
    for j in range(len(starts)):
        _spd_inverse3(A, j, Ainv)
        s, m = starts[j], counts[j]
        if m == 0:
            continue
        Aj = Ainv[j]
        for r in range(3):
            h[r] = Aj[r, 0] * g_pts[j, 0] + Aj[r, 1] * g_pts[j, 1] + Aj[r, 2] * g_pts[j, 2]
        for q in range(m):
            k = s + q
            ik = image[k]
            for r in range(3):
                for cc in range(d):
                    V[r, cc] = Aj[r, 0] * W[k, 0, cc] + Aj[r, 1] * W[k, 1, cc] + Aj[r, 2] * W[k, 2, cc]
            for cc in range(d):
                red[ik, cc] += W[k, 0, cc] * h[0] + W[k, 1, cc] * h[1] + W[k, 2, cc] * h[2]
            for q2 in range(m):
                l_ = s + q2
                il = image[l_]
                if il > ik:
                    continue
                slot = slot_of[il, ik]
                for r in range(d):
                    w0, w1, w2 = W[l_, 0, r], W[l_, 1, r], W[l_, 2, r]
                    for cc in range(d):
                        B[slot, r, cc] += w0 * V[0, cc] + w1 * V[1, cc] + w2 * V[2, cc]


_linearise_compiled = _jit(_linearise)
_cost_compiled = _jit(_cost)
_mark_terms_compiled = _jit(_mark_terms)
_mark_checks_compiled = _jit(_mark_checks, parallel=True)
_back_substitute_compiled = _jit(_back_substitute)
_schur_blocks_compiled = _jit(_schur_blocks)


def _c(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a)


_NO_DISTORTION = np.zeros((0, 8))
_NO_COLUMNS = np.zeros((0, 12), dtype=np.int64)


def _distortion(D: np.ndarray | None) -> np.ndarray:
    return _NO_DISTORTION if D is None else _c(D)


def linearise(R, centers, points, image, point, ideal, sigma, K, robust, k_robust, n_points, calibration=None, *,
              D=None, intrinsics=None):
    """The compiled ``_linearise``: (A, g_pts, U, g_img, W, res, 2 x cost of the observations),
    and with ``calibration`` = (d_pp, d_dist, pixel_mm, cols, m) also (E, C, H, g_e): the
    photogrammetric self-calibration (cols (N, 10)), or with d_pp of no rows the cameras in the
    OpenCV form that border the system (cols (N, 12) over fx ... k6; D required).
    D: (N, 8) OpenCV's distortion of each mark, or None for the pinhole; intrinsics:
    (icols (N, 12), k) the columns 6 ... 6 + k - 1 of each image's block that its camera's
    values are (``_intrinsics_columns``; D required), or None."""
    n_images, N = len(centers), len(image)
    icols, k = (_NO_COLUMNS, 0) if intrinsics is None else (np.ascontiguousarray(intrinsics[0], dtype=np.int64),
                                                            int(intrinsics[1]))
    d = 6 + k
    A, g_pts = np.zeros((n_points, 3, 3)), np.zeros((n_points, 3))
    U, g_img = np.zeros((n_images, d, d)), np.zeros((n_images, d))
    W, res = np.empty((N, 3, d)), np.empty((N, 2))
    if calibration is None:
        d_pp, d_dist, pixel_mm = np.zeros((0, 2, 2)), np.zeros((0, 2, 7)), np.zeros((0, 2))
        cols, m = np.zeros((0, 10), dtype=np.int64), 0
    else:
        d_pp, d_dist, pixel_mm, cols, m = calibration
        d_pp, d_dist, pixel_mm = (np.zeros((0, 2, 2)) if d_pp is None else d_pp, np.zeros((0, 2, 7)) if d_dist is None
                                  else d_dist, np.zeros((0, 2)) if pixel_mm is None else pixel_mm)
    E, C = np.zeros((n_points if m else 0, 3, m)), np.zeros((n_images if m else 0, 6, m))
    H, g_e = np.zeros((m, m)), np.zeros(m)
    total = _linearise_compiled(_c(R), _c(centers), _c(points), image, point, _c(ideal), 1.0 / sigma, _c(K), _distortion(D),
                                icols, ROBUST_CODES[robust], float(k_robust), A, g_pts, U, g_img, W, res,
                                _c(d_pp), _c(d_dist), _c(pixel_mm), np.ascontiguousarray(cols, dtype=np.int64), E, C, H, g_e)
    if calibration is None:
        return A, g_pts, U, g_img, W, res, total
    return A, g_pts, U, g_img, W, res, total, (E, C, H, g_e)


def cost(R, centers, points, image, point, ideal, sigma, K, robust, k_robust, *, D=None) -> float:
    """The compiled ``_cost``: Σ 2ρ (2 x the cost of the image observations)."""
    return _cost_compiled(_c(R), _c(centers), _c(points), image, point, _c(ideal), 1.0 / sigma, _c(K), _distortion(D),
                          ROBUST_CODES[robust], float(k_robust))


def mark_checks(R, centers, points, image, point, ideal, sigma, K, *, D=None) -> tuple[np.ndarray, np.ndarray]:
    """The compiled ``_mark_checks``: (squared whitened residuals (N,), depths (N,) m)."""
    N = len(image)
    r2, depth = np.empty(N), np.empty(N)
    _mark_checks_compiled(_c(R), _c(centers), _c(points), image, point, _c(ideal), 1.0 / sigma, _c(K), _distortion(D),
                          r2, depth)
    return r2, depth


def mark_terms(R, centers, points, image, point, ideal, sigma, K, *, D=None, intrinsics=None):
    """The compiled ``_mark_terms``: (res (N, 2), Jp (N, 2, 3), Jc (N, 2, 6 + k))."""
    N = len(image)
    icols, k = (_NO_COLUMNS, 0) if intrinsics is None else (np.ascontiguousarray(intrinsics[0], dtype=np.int64),
                                                            int(intrinsics[1]))
    res, Jp, Jc = np.empty((N, 2)), np.empty((N, 2, 3)), np.empty((N, 2, 6 + k))
    _mark_terms_compiled(_c(R), _c(centers), _c(points), image, point, _c(ideal), 1.0 / sigma, _c(K), _distortion(D), icols,
                         res, Jp, Jc)
    return res, Jp, Jc


def back_substitute(W, Ainv, g_pts, dc, starts, counts, image):
    """The compiled ``_back_substitute``: (δp, Wδc)."""
    return _back_substitute_compiled(W, Ainv, _c(g_pts), _c(dc), starts, counts, image)


def schur_blocks(W, A, g_pts, starts, counts, image, slot_of, n_slots):
    """The compiled ``_schur_blocks``: (B, Ainv, red)."""
    d = W.shape[2]
    B = np.zeros((n_slots, d, d))
    Ainv = np.empty_like(A)
    red = np.zeros((slot_of.shape[0], d))
    _schur_blocks_compiled(_c(W), _c(A), _c(g_pts), starts, counts, _c(image), slot_of, B, Ainv, red)
    return B, Ainv, red


@contextlib.contextmanager
def threads(n: int) -> Iterator[None]:
    """The parallel kernels on ``n`` threads inside the block (numba's thread count; nothing
    without numba), e.g. a single-threaded benchmark."""
    if not HAVE_NUMBA:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(n, before)))
    try:
        yield
    finally:
        numba.set_num_threads(before)


def warm_up() -> None:
    """Load (or compile, the first time on a machine) every kernel an adjustment runs on a
    tiny problem, so that a process pays this once, before its first adjustment (as it pays
    for an import); ``mark_terms``, which only the tests call, is left to its first call."""
    if not HAVE_NUMBA:
        return
    R = np.eye(3)[None].copy()
    centers = np.array([[0.0, 0.0, -10.0]])
    points = np.zeros((1, 3))
    image = point = np.zeros(1, dtype=np.int64)
    ideal, sigma = np.zeros((1, 2)), np.ones(1)
    K = np.array([[100.0, 100.0, 0.0, 0.0]])
    for robust in ROBUST_CODES:
        A, g, U, gi, W, _, _ = linearise(R, centers, points, image, point, ideal, sigma, K, robust, 1.0, 1)
        cost(R, centers, points, image, point, ideal, sigma, K, robust, 1.0)
    mark_checks(R, centers, points, image, point, ideal, sigma, K)
    D = np.zeros((1, 8))
    cost(R, centers, points, image, point, ideal, sigma, K, "none", 1.0, D=D)
    mark_checks(R, centers, points, image, point, ideal, sigma, K, D=D)
    icols = np.array([[6, 6, -1, -1, 7, 8, -1, -1, -1, -1, -1, -1]], dtype=np.int64)
    for robust in ROBUST_CODES:
        linearise(R, centers, points, image, point, ideal, sigma, K, robust, 1.0, 1, D=D, intrinsics=(icols, 3))
    linearise(R, centers, points, image, point, ideal, sigma, K, "none", 1.0, 1, D=D,
              calibration=(None, None, None, np.array([[0, 0, -1, -1, 1, 2, -1, -1, -1, -1, -1, -1]]), 3))
    cols = np.arange(10, dtype=np.int64)[None]
    linearise(R, centers, points, image, point, ideal, sigma, K, "none", 1.0, 1,
              calibration=(np.zeros((1, 2, 2)), np.zeros((1, 2, 7)), np.full((1, 2), 0.01), cols, 10))
    starts, counts = np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64)
    _, Ainv, _ = schur_blocks(W, A + np.eye(3), g, starts, counts, image, np.zeros((1, 1), dtype=np.int64), 1)
    back_substitute(W, Ainv, g, np.zeros((1, 6)), starts, counts, image)
