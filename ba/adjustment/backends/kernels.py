"""Compiled kernels of the bulk solver (numba); without numba the solver runs the vectorised
numpy code of ``ba.adjustment.backends.bulk``.

numba is optional (``pip install ba[fast]``; about 200 MB with llvmlite). The projection is not
written here: the kernels are compiled from the per-observation pieces of
``ba.adjustment.backends.kernel_parts``, which compile ``ba.geometry.projection``'s pinhole and
OpenCV-distorted projections and their derivatives, the functions the numpy reference
(``mark_jacobians``) and the report use, so there is one model. The rest is the bookkeeping
that makes them fast: each observation's Jacobians summed straight into the normal equations
in one pass, the points' Schur complement assembled point by point into the images' system,
the back-substitution. Where it can, a kernel passes the width of an image's block (6: the
pose) and whether the projection is distorted as constants to the loop it inlines, so that
the common case compiles as if written for it. The kernels are compiled once and cached on
disk.

Conventions of ``ba.geometry.projection``: q = Rᵀ (X - X0) with R = R_object_from_camera,
``dq/dω = [q]×``, ``dq/dv = -I``, ``dq/dX = Rᵀ``; robust codes 0 none, 1 Huber, 2 Cauchy
(IRLS weights at the residual).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

from ba.adjustment.backends.kernel_parts import (
    HAVE_NUMBA,
    accumulate,
    add_border,
    distorted_jacobians,
    inline,
    intrinsics_columns,
    intrinsics_terms,
    jit,
    numba,
    observe,
    photogrammetric_terms,
    pinhole_jacobians,
    prange,
    robust_loss,
    spd_inverse3,
)

__all__ = ["HAVE_NUMBA", "ROBUST_CODES", "linearise", "cost", "mark_terms", "mark_checks", "schur_blocks", "back_substitute",
           "mark_cofactors", "threads", "warm_up"]

ROBUST_CODES = {"none": 0, "huber": 1, "cauchy": 2}


def _linearise(R, centers, points, image, point, ideal, inv_sigma, K, D, icols, robust, k_robust,
               A, g_pts, U, g_img, W, res, d_pp, d_dist, pixel_mm, cols, E, C, H, g_e):
    """Jacobians of every observation and their sums into the normal equations, in one pass:
    fills A (P,3,3), g_pts (P,3), U (n,d,d), g_img (n,d), W (N,3,d), res (N,2) (whitened,
    reweighted), and with self-calibration (``E.shape[2] > 0``) the cameras' blocks with the
    points E (P,3,m), with the images C (n,6,m), their own H (m,m) and g_e (m). d = 6 + the
    camera values that are unknowns of each image (``icols``; D: OpenCV's distortion, rows
    wherever d > 6). Returns Σ 2ρ."""
    d = U.shape[1]
    if D.shape[0] == 0:  # the pinhole and the poses alone: constants, the loops unrolled, no branch of the distortion
        return _linearise_marks(6, False, R, centers, points, image, point, ideal, inv_sigma, K, D, icols, robust,
                                k_robust, A, g_pts, U, g_img, W, res, d_pp, d_dist, pixel_mm, cols, E, C, H, g_e)
    if d == 6:
        return _linearise_marks(6, True, R, centers, points, image, point, ideal, inv_sigma, K, D, icols, robust,
                                k_robust, A, g_pts, U, g_img, W, res, d_pp, d_dist, pixel_mm, cols, E, C, H, g_e)
    return _linearise_marks(d, True, R, centers, points, image, point, ideal, inv_sigma, K, D, icols, robust,
                            k_robust, A, g_pts, U, g_img, W, res, d_pp, d_dist, pixel_mm, cols, E, C, H, g_e)


def _linearise_marks_py(d, distorted, R, centers, points, image, point, ideal, inv_sigma, K, D, icols, robust, k_robust,
                        A, g_pts, U, g_img, W, res, d_pp, d_dist, pixel_mm, cols, E, C, H, g_e):
    """The loop of ``_linearise`` with the width d of an image's block and whether the
    projection is ``distorted``, which ``_linearise`` passes as constants."""
    total = 0.0
    Jp = np.empty((2, 3))
    Jc = np.zeros((2, d))
    Je = np.empty((2, 10))
    Jk = np.empty((2, 12))
    calibrating = E.shape[2] > 0
    photogrammetric = d_pp.shape[0] > 0  # else the border's unknowns are cameras in the OpenCV form
    for o in range(len(image)):
        i, j = image[o], point[o]
        qx, qy, qz, rx, ry = observe(o, R, centers, points, image, point, ideal, inv_sigma, K, D, distorted)
        w, rho = robust_loss(rx * rx + ry * ry, robust, k_robust)
        total += rho
        sw = np.sqrt(w) * inv_sigma[o]
        if distorted:
            distorted_jacobians(o, R, i, qx, qy, qz, K, D, sw, Jp, Jc)
        else:
            pinhole_jacobians(o, R, i, qx, qy, qz, K, sw, Jp, Jc)
        if d > 6:
            intrinsics_columns(o, qx, qy, qz, K, D, sw, icols, Jk, Jc)
        rwx, rwy = rx * np.sqrt(w), ry * np.sqrt(w)
        res[o, 0], res[o, 1] = rwx, rwy
        accumulate(o, i, j, d, Jp, Jc, rwx, rwy, A, g_pts, U, g_img, W)
        if calibrating and photogrammetric:
            photogrammetric_terms(o, qx, qy, 1.0 / qz, sw, d_pp, d_dist, pixel_mm, Je)
            add_border(o, i, j, cols, Je, Jp, Jc, rwx, rwy, E, C, H, g_e)
        elif calibrating:
            intrinsics_terms(o, qx, qy, qz, K, D, sw, Jk)
            add_border(o, i, j, cols, Jk, Jp, Jc, rwx, rwy, E, C, H, g_e)
    return total


_linearise_marks = inline(_linearise_marks_py)


def _cost_marks_py(distorted, R, centers, points, image, point, ideal, inv_sigma, K, D, robust, k_robust):
    total = 0.0
    for o in range(len(image)):
        _, _, _, rx, ry = observe(o, R, centers, points, image, point, ideal, inv_sigma, K, D, distorted)
        total += robust_loss(rx * rx + ry * ry, robust, k_robust)[1]
    return total


_cost_marks = inline(_cost_marks_py)


def _cost(R, centers, points, image, point, ideal, inv_sigma, K, D, robust, k_robust):
    """Σ 2ρ of the whitened residuals (2 x the cost), as in ``_linearise`` (the distortion's
    branch a constant of each loop)."""
    if D.shape[0] > 0:
        return _cost_marks(True, R, centers, points, image, point, ideal, inv_sigma, K, D, robust, k_robust)
    return _cost_marks(False, R, centers, points, image, point, ideal, inv_sigma, K, D, robust, k_robust)


def _mark_checks(R, centers, points, image, point, ideal, inv_sigma, K, D, r2, depth):
    """Every observation's squared whitened residual r2 (N,) and the depth of its point in
    the camera frame (N,), > 0 in front: for the checks before and after the first step
    (each observation on its own, so the loop runs on every core)."""
    distorted = D.shape[0] > 0
    for o in prange(len(image)):
        _, _, qz, rx, ry = observe(o, R, centers, points, image, point, ideal, inv_sigma, K, D, distorted)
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
    distorted = D.shape[0] > 0
    for o in range(len(image)):
        qx, qy, qz, rx, ry = observe(o, R, centers, points, image, point, ideal, inv_sigma, K, D, distorted)
        if distorted:
            distorted_jacobians(o, R, image[o], qx, qy, qz, K, D, inv_sigma[o], Jp, Jc)
        else:
            pinhole_jacobians(o, R, image[o], qx, qy, qz, K, inv_sigma[o], Jp, Jc)
        if d > 6:
            intrinsics_columns(o, qx, qy, qz, K, D, inv_sigma[o], icols, Jk, Jc)
        res[o, 0], res[o, 1] = rx, ry
        Jp_all[o] = Jp
        Jc_all[o] = Jc


def _back_substitute_points_py(d, W, Ainv, g_pts, dc, starts, counts, image):
    """The loop of ``_back_substitute``, d the width of an image's block (a constant where the
    caller can pass one)."""
    P = len(starts)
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


_back_substitute_points = inline(_back_substitute_points_py)


def _back_substitute(W, Ainv, g_pts, dc, starts, counts, image):
    """δp_j = -A_j⁻¹ (g_j + Σ W_k δc_k) and Wδc (P, 3)."""
    if W.shape[2] == 6:  # the poses alone: the loops of a constant length, unrolled
        return _back_substitute_points(6, W, Ainv, g_pts, dc, starts, counts, image)
    return _back_substitute_points(W.shape[2], W, Ainv, g_pts, dc, starts, counts, image)


def _schur_point_py(j, d, W, g_pts, starts, counts, image, slot_of, B, Ainv, red, V, h):
    """Point j's share of ``_schur_blocks`` (its A_j⁻¹ already in Ainv[j]); d, the width of
    an image's block, is a constant where the caller passes one (the loops unrolled)."""
    s, m = starts[j], counts[j]
    if m > 0:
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


_schur_point = inline(_schur_point_py)


def _schur_points_py(d, W, A, g_pts, starts, counts, image, slot_of, B, Ainv, red):
    """The loop of ``_schur_blocks`` over the points, d the width of an image's block (a constant
    where ``_schur_blocks`` can pass one)."""
    V = np.empty((3, d))
    h = np.empty(3)
    for j in range(len(starts)):
        spd_inverse3(A, j, Ainv)
        _schur_point(j, d, W, g_pts, starts, counts, image, slot_of, B, Ainv, red, V, h)


_schur_points = inline(_schur_points_py)


def _schur_blocks(W, A, g_pts, starts, counts, image, slot_of, B, Ainv, red):
    """The points' Schur complement, the inverses of their 3 x 3 blocks and the reduced
    right-hand side in one pass: fills the blocks of Σ_j W_jᵀ A_j⁻¹ W_j that can be non-zero,
    B (slots, d, d), block (i, j), i <= j, at ``slot_of[i, j]`` (the image pairs that share a
    point, and i = j); Ainv (P, 3, 3); red (n, d) = Σ_j W_jᵀ A_j⁻¹ g_j. A_j is symmetric
    positive definite. W (N, 3, d) is sorted by point (starts, counts)."""
    if W.shape[2] == 6:  # the poses alone: the loops of a constant length, unrolled
        _schur_points(6, W, A, g_pts, starts, counts, image, slot_of, B, Ainv, red)
    else:
        _schur_points(W.shape[2], W, A, g_pts, starts, counts, image, slot_of, B, Ainv, red)


def _mark_cofactors(Jp, G, cols, Sigma, Ainv, starts, counts, h, Qjj, Kp):
    """The marks' h_k = (J Q_xx Jᵀ)_kk (N, 2, 2), the points' Q_jj (P, 3, 3) and Kp (N, 2, 3)
    the rows of point j of Q_xx J_kᵀ (what a unit of each coordinate's whitened residual moves
    its point by: Q_jj Jpᵀ + X Gᵀ) from the
    images' and extra unknowns' joint cofactors ``Sigma`` (``ba.adjustment.statistics.redundancy``):
    per point its marks' B_k = Jp_kᵀ G_k, T_k = Σ_k' B_k' Σ[cols_k', cols_k], Q_jj = A⁻¹ + A⁻¹
    (Σ_k T_k B_kᵀ) A⁻¹ and the cross block X_k = -A⁻¹ T_k. Jp (N, 2, 3), G (N, 2, q), cols
    (N, q), sorted by point (starts, counts). Buffers of the longest track, no allocation per
    point."""
    q = G.shape[2]
    mmax = 0
    for j in range(len(counts)):
        mmax = max(mmax, counts[j])
    B = np.empty((mmax, 3, q))
    T = np.empty((mmax, 3, q))
    X = np.empty((3, q))
    M = np.empty((3, 3))
    AM = np.empty((3, 3))
    for j in range(len(starts)):
        s, m = starts[j], counts[j]
        for a in range(m):
            for r in range(3):
                for c in range(q):
                    B[a, r, c] = Jp[s + a, 0, r] * G[s + a, 0, c] + Jp[s + a, 1, r] * G[s + a, 1, c]
                    T[a, r, c] = 0.0
        for a in range(m):  # T_a = Σ_b B_b Σ[cols_b, cols_a]
            for b in range(m):
                for c in range(q):
                    ca = cols[s + a, c]
                    for t in range(q):
                        sv = Sigma[cols[s + b, t], ca]
                        for r in range(3):
                            T[a, r, c] += B[b, r, t] * sv
        for r in range(3):  # M = Σ_a T_a B_aᵀ
            for c in range(3):
                acc = 0.0
                for a in range(m):
                    for t in range(q):
                        acc += T[a, r, t] * B[a, c, t]
                M[r, c] = acc
        for r in range(3):  # Q_jj = A⁻¹ + A⁻¹ M A⁻¹
            for c in range(3):
                AM[r, c] = Ainv[j, r, 0] * M[0, c] + Ainv[j, r, 1] * M[1, c] + Ainv[j, r, 2] * M[2, c]
        for r in range(3):
            for c in range(3):
                Qjj[j, r, c] = Ainv[j, r, c] + AM[r, 0] * Ainv[j, 0, c] + AM[r, 1] * Ainv[j, 1, c] + AM[r, 2] * Ainv[j, 2, c]
        for a in range(m):
            k = s + a
            for r in range(3):  # X = -A⁻¹ T_a
                for c in range(q):
                    X[r, c] = -(Ainv[j, r, 0] * T[a, 0, c] + Ainv[j, r, 1] * T[a, 1, c] + Ainv[j, r, 2] * T[a, 2, c])
            for u in range(2):
                for v in range(u, 2):
                    acc = 0.0
                    for r in range(q):  # G Σ Gᵀ
                        gr = G[k, u, r]
                        for c in range(q):
                            acc += gr * Sigma[cols[k, r], cols[k, c]] * G[k, v, c]
                    for r in range(3):  # Jp Q_jj Jpᵀ and the cross terms Jp X Gᵀ + G Xᵀ Jpᵀ
                        for c in range(3):
                            acc += Jp[k, u, r] * Qjj[j, r, c] * Jp[k, v, c]
                        for c in range(q):
                            acc += Jp[k, u, r] * X[r, c] * G[k, v, c] + Jp[k, v, r] * X[r, c] * G[k, u, c]
                    h[k, u, v] = acc
                    h[k, v, u] = acc
            for u in range(2):
                for r in range(3):
                    acc = 0.0
                    for c in range(3):
                        acc += Qjj[j, r, c] * Jp[k, u, c]
                    for c in range(q):
                        acc += X[r, c] * G[k, u, c]
                    Kp[k, u, r] = acc


_linearise_compiled = jit(_linearise)
_cost_compiled = jit(_cost)
_mark_terms_compiled = jit(_mark_terms)
_mark_checks_compiled = jit(_mark_checks, parallel=True)
_back_substitute_compiled = jit(_back_substitute)
_schur_blocks_compiled = jit(_schur_blocks)
_mark_cofactors_compiled = jit(_mark_cofactors)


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
    values are (``intrinsics_columns``; D required), or None."""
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


def mark_cofactors(Jp, G, cols, Sigma, Ainv, starts, counts):
    """The compiled ``_mark_cofactors``: (h (N, 2, 2), Q_jj (P, 3, 3), Kp (N, 2, 3))."""
    h, Qjj, Kp = np.empty((len(Jp), 2, 2)), np.empty((len(starts), 3, 3)), np.empty((len(Jp), 2, 3))
    _mark_cofactors_compiled(_c(Jp), _c(G), np.ascontiguousarray(cols, dtype=np.int64), _c(Sigma), _c(Ainv), starts,
                             counts, h, Qjj, Kp)
    return h, Qjj, Kp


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
