"""The normal equations of one linearisation, in bulk.

Per iteration, with ``J_p``, ``J_c`` the whitened Jacobians of an image observation
(``ba.geometry.projection.mark_jacobians``, or the compiled kernels of
``ba.adjustment.backends.kernels``, which compile the same projection):

    A_j = Σ J_pᵀJ_p + prior,   U_i = Σ J_cᵀJ_c + priors,   W = J_pᵀJ_c (per observation),

plus the observation terms (IMU, GNSS: ``ba.adjustment.observations``) and the a-priori
observations of the extra unknowns, whose blocks border the images' (C, H, g_extra); the
unknowns of a mark model (the interior orientation) share every mark with its point (E).
Coordinates: per image gtsam's ``Pose3`` tangent ``ξ = (ω, v)`` (``R Exp(ω)``, ``X0 + R v``,
camera frame), per point its coordinates, per extra unknown its block's step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ba.adjustment.backends import kernels
from ba.adjustment.backends.bulk.structure import Structure
from ba.adjustment.parameters.base import MarkModel, MarkTerms
from ba.adjustment.parameters.opencv_cameras import OpenCVCameras
from ba.adjustment.problem import Problem, State
from ba.adjustment.robust_loss import rho, robust_weights
from ba.conventions.frames import rotation_object_from_camera
from ba.conventions.rotation import log_so3, skew
from ba.geometry.projection import mark_jacobians

__all__ = ["CameraColumns", "BulkMarks", "LinearSystem", "linearise", "cost", "mark_jacobian_blocks"]


@dataclass(frozen=True, eq=False)
class CameraColumns:
    """The cameras in the OpenCV form whose values are unknowns (``OpenCVCameras``), on the
    bulk path: ``attached``, the values of each camera are columns of its one image's block,
    else they border the images' system. Per mark, in the structure's order, the column of
    each of its camera's values (N, 12) (-1 held) in its image's block, or among the block's
    unknowns where not attached; the columns per image beyond the pose (``k``), the
    columns no unknown fills (n, k) bool (a unit diagonal holds them at 0), and where each
    unknown of the block's step sits, in its order: ``places`` (image row, column; attached);
    the block ``cameras``, its index ``block`` and its ``offset`` among the extra unknowns (it
    is the last block), and ``rows``: the marks of estimated cameras in the structure's order
    and their camera rows, for the pinholes and distortions of a state."""

    attached: bool
    columns: np.ndarray
    k: int
    unused: np.ndarray
    places: np.ndarray
    cameras: OpenCVCameras
    block: int
    offset: int
    rows: tuple[np.ndarray, np.ndarray]

    @classmethod
    def of(cls, problem: Problem, order: np.ndarray) -> CameraColumns | None:
        b = problem.camera_block
        if b is None:
            return None
        cams = problem.blocks[b]
        assert isinstance(cams, OpenCVCameras) and b == len(problem.blocks) - 1
        position = np.empty(len(order), dtype=np.int64)
        position[order] = np.arange(len(order))  # the structure's row of each of the block's marks
        marks = cams.estimated_marks()
        rows = (position[marks], cams.mark_camera[marks])
        columns = np.ascontiguousarray(cams.mark_columns(in_image=cams.attached)[order])
        k = cams.per_image
        places = cams.image_places() if cams.attached else np.zeros((0, 2), dtype=np.int64)
        unused = np.ones((problem.n_images, k), dtype=bool)
        unused[places[:, 0], places[:, 1] - 6] = False
        return cls(cams.attached, columns, k, unused, places, cams, b, problem.layout.offsets[b], rows)

    def at(self, state: State, K: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, D) of the marks (structure's order) with the estimated cameras' values at ``state``."""
        return self.cameras.mark_values(state.extras[self.block], K, D, self.rows)


@dataclass(frozen=True, eq=False)
class BulkMarks:
    """The marks in the structure's order (sorted by point): their σ (N,) px, the fixed
    marks (N, 2), pinholes (N, 4) and OpenCV distortions (N, 8) or None, and for a mark model
    the columns of its unknowns (N, 10) and the pixel size (N, 2) mm of every mark, for
    cameras whose values are unknowns of their images their ``CameraColumns``; what the
    iteration reads again and again, sorted once."""

    structure: Structure
    sigma_px: np.ndarray
    ideal_px: np.ndarray
    K: np.ndarray
    distortion: np.ndarray | None
    columns: np.ndarray | None
    pixel_mm: np.ndarray | None
    cameras: CameraColumns | None
    use_kernels: bool

    @classmethod
    def of(cls, problem: Problem) -> BulkMarks:
        m = problem.marks
        st = Structure.of(m.image, m.point, problem.n_images, problem.n_points, width=6 + problem.camera_columns)
        o = st.order
        cameras = CameraColumns.of(problem, o)
        columns = pixel = None
        b = problem.mark_model
        if b is not None:
            model = problem.blocks[b]
            assert isinstance(model, MarkModel)
            columns = np.ascontiguousarray(model.mark_columns()[o])
            pixel = np.ascontiguousarray(model.mark_pixel_mm()[o])
        D = None if m.distortion is None else np.ascontiguousarray(m.distortion[o])
        return cls(st, m.sigma_px[o], m.ideal_px[o], m.K[o], D, columns, pixel, cameras,
                   bool(problem.options.kernels and kernels.HAVE_NUMBA))

    def at(self, problem: Problem, state: State, *, with_derivatives: bool = False):
        """(marks (N, 2), K (N, 4), D (N, 8) or None, derivatives or None) in the structure's
        order at ``state``."""
        if problem.mark_model is None:
            if self.cameras is None or self.distortion is None:  # (cameras in the OpenCV form have a distortion)
                return self.ideal_px, self.K, self.distortion, None
            return (self.ideal_px, *self.cameras.at(state, self.K, self.distortion), None)
        t = problem.mark_terms(state, with_derivatives=with_derivatives)
        o = self.structure.order
        derivatives = (t.d_principal_point[o], t.d_distortion[o]) if t.d_principal_point is not None and \
            t.d_distortion is not None else None
        return t.ideal_px[o], t.K[o], None if t.distortion is None else t.distortion[o], derivatives


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """The normal equations of one linearisation: the points' blocks A (P, 3, 3) and
    g_points (P, 3), the images' U (n, 6, 6) and g_images (n, 6), W (N, 3, 6) per observation
    (in the structure's order), the cost ½ Σ r² at the linearisation point, and the extra
    unknowns' blocks C (n, 6, m), H (m, m), g_extra (m) (None without extra unknowns) and E
    (P, 3, m) with the points (None unless a mark model has unknowns)."""

    marks: BulkMarks
    A: np.ndarray
    W: np.ndarray
    U: np.ndarray
    g_points: np.ndarray
    g_images: np.ndarray
    cost: float
    C: np.ndarray | None
    H: np.ndarray | None
    g_extra: np.ndarray | None
    E: np.ndarray | None
    linear_solver: str
    extra_size: int

    @property
    def structure(self) -> Structure:
        return self.marks.structure

    @property
    def width(self) -> int:
        """The size of an image's block: 6, the pose, and the cameras' values that are
        unknowns of their images (``CameraColumns``)."""
        return self.U.shape[1]

    @property
    def pose_W(self) -> np.ndarray:
        """(N, 3, 6) W of the poses alone."""
        return self.W[:, :, :6]

    @property
    def point_extra(self) -> np.ndarray | None:
        """(P, 3, m) the points' blocks with all extra unknowns in the order of the step (the
        border's E, then the cameras' values that are unknowns of their images, summed from
        W by point), None where no extra unknown shares marks with the points."""
        cameras = self.marks.cameras
        if cameras is None or not cameras.attached:
            return self.E
        st = self.structure
        out = np.zeros((st.n_points, 3, self.extra_size))
        if self.E is not None:
            out[:, :, :cameras.offset] = self.E
        column_of = np.full((st.n_images, self.width), -1, dtype=np.int64)
        column_of[cameras.places[:, 0], cameras.places[:, 1]] = cameras.offset + np.arange(len(cameras.places))
        m = self.extra_size
        for t in range(6, self.width):
            col = column_of[st.image, t]
            sel = col >= 0
            for a in range(3):  # summed by point
                out[:, a, :] += np.bincount(st.point[sel] * m + col[sel], weights=self.W[sel, a, t],
                                            minlength=st.n_points * m).reshape(st.n_points, m)
        return out

    @property
    def n_images(self) -> int:
        return self.structure.n_images

    @property
    def use_kernels(self) -> bool:
        return self.marks.use_kernels


def _priors(problem: Problem, state: State, R: np.ndarray):
    """Whitened residuals and Jacobians of the priors: points (P, 3) diagonal; images:
    centre (N, 3) rows w.r.t. v, rotation (N, 3) rows w.r.t. ω."""
    p = problem.priors
    s = p.point_sigma  # points: r = (X - prior) / σ on the controlled components
    sig = np.where(s > 0, s, p.fixed_sigma_m)
    has = np.isfinite(s)
    r_pt = np.where(has, (state.points - np.where(has, p.point, 0.0)) / sig, 0.0)
    w_pt = np.where(has, 1.0 / sig, 0.0)
    s = p.center_sigma  # centres: r = (C - prior) / σ, dC = R v
    sig = np.where(s > 0, s, p.fixed_sigma_m)
    has = np.isfinite(s)
    r_c = np.where(has, (state.centers - np.where(has, p.center, 0.0)) / sig, 0.0)
    J_c = np.where(has, 1.0 / sig, 0.0)[:, :, None] * R
    # rotations: r = Log(R_priorᵀ R) / σ (gtsam's PriorFactorPose3), d/dω ≈ Jr⁻¹(e) ≈ I + ½[e]×
    s = p.rotation_sigma
    has_r = np.all(np.isfinite(s), axis=1)
    r_r, J_r = np.zeros((len(R), 3)), np.zeros((len(R), 3, 3))
    if np.any(has_r):
        sig = np.where(s[has_r] > 0, s[has_r], p.fixed_sigma_rad)
        e = log_so3(np.swapaxes(rotation_object_from_camera(p.rotation[has_r]), 1, 2) @ R[has_r])
        r_r[has_r] = e / sig
        J_r[has_r] = (np.eye(3) + 0.5 * skew(e)) / sig[:, :, None]
    return r_pt, w_pt, r_c, J_c, r_r, J_r


def _scatter(d_intrinsics: np.ndarray, columns: np.ndarray, width: int) -> np.ndarray:
    """(N, 2, width) the marks' derivatives with respect to their cameras' values (N, 2, 12)
    put into the columns ``columns`` (N, 12) (-1 held; f's fx and fy add into one)."""
    out = np.zeros(d_intrinsics.shape[:2] + (width,))
    rows = np.arange(len(out))
    for t in range(columns.shape[1]):  # a mark has one column per value
        sel = columns[:, t] >= 0
        out[rows[sel], :, columns[sel, t]] += d_intrinsics[sel, :, t]
    return out


def _with_camera_columns(jac: Any, cameras: CameraColumns | None) -> np.ndarray:
    """(N, 2, 6 + k) the image's columns of every mark: the pose's, then its camera's values
    that are unknowns of its image, in their columns (``CameraColumns``)."""
    assert jac.d_pose is not None
    if cameras is None:
        return jac.d_pose
    out = _scatter(jac.d_intrinsics, cameras.columns, 6 + cameras.k)
    out[:, :, :6] = jac.d_pose
    return out


def mark_jacobian_blocks(problem: Problem, state: State, bm: BulkMarks) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The whitened Jacobians of every mark at ``state``, in the structure's order, in the
    order of the step of the statistics: (Jp (N, 2, 3) of its point, Jc (N, 2, 6) of its
    image's pose, Je (N, 2, m) of all extra unknowns: the mark model's and the cameras' in the
    OpenCV form at their spans, 0 elsewhere); no robust weights."""
    st = bm.structure
    ideal, K, D, der = bm.at(problem, state, with_derivatives=True)
    jac = mark_jacobians(state.M, state.centers, state.points, st.image, st.point, ideal, bm.sigma_px, K, distortion=D,
                         with_intrinsics=bm.cameras is not None)
    assert jac.d_point is not None and jac.d_pose is not None
    Je = np.zeros((len(st.image), 2, problem.layout.size))
    b = problem.mark_model
    if b is not None:
        model = problem.blocks[b]
        assert isinstance(model, MarkModel) and der is not None
        Je[:, :, problem.layout.span(b)] = model.mark_jacobian(st.order, jac.residual, MarkTerms(ideal, K, *der))
    if bm.cameras is not None:
        assert jac.d_intrinsics is not None
        columns = bm.cameras.cameras.mark_columns(in_image=False)[st.order]  # among the block's own unknowns
        span = problem.layout.span(bm.cameras.block)
        Je[:, :, span] = _scatter(jac.d_intrinsics, columns, span.stop - span.start)
    return jac.d_point, jac.d_pose, Je


def _marks_numpy(problem: Problem, state: State, bm: BulkMarks):
    """The marks' blocks by the vectorised numpy reference: (A, g_pts, U, g_img, W, cost, io)."""
    st = bm.structure
    ideal, K, D, der = bm.at(problem, state, with_derivatives=True)

    def jacobians(weights):
        return mark_jacobians(state.M, state.centers, state.points, st.image, st.point, ideal, bm.sigma_px, K, weights=weights,
                              distortion=D, with_intrinsics=bm.cameras is not None)

    jac = jacobians(None)
    norm = np.linalg.norm(jac.residual, axis=1)
    w = robust_weights(problem.options, norm)
    if w is not None:  # IRLS: the weights at the linearisation point, as gtsam's robust models
        jac = jacobians(w)
    assert jac.d_point is not None and jac.d_pose is not None
    cameras = bm.cameras if bm.cameras is not None and bm.cameras.attached else None
    Jp, Jc, r = jac.d_point, _with_camera_columns(jac, cameras), jac.residual
    JpT, JcT = np.swapaxes(Jp, 1, 2), np.swapaxes(Jc, 1, 2)
    A = st.by_point.sum(JpT @ Jp)
    g_pts = st.by_point.sum((JpT @ r[:, :, None])[:, :, 0])
    U = st.by_image.sum(JcT @ Jc)
    g_img = st.by_image.sum((JcT @ r[:, :, None])[:, :, 0])
    total = 0.5 * float(np.sum(rho(problem.options, norm)))
    io = None
    b = problem.mark_model
    Je = None
    if b is not None:
        model = problem.blocks[b]
        assert isinstance(model, MarkModel) and der is not None
        Je = model.mark_jacobian(st.order, r, MarkTerms(ideal, K, *der), weights=w)  # (N, 2, m_io)
    elif bm.cameras is not None and not bm.cameras.attached:
        Je = _scatter(jac.d_intrinsics, bm.cameras.columns, problem.layout.sizes[bm.cameras.block])
    if Je is not None:
        io = (st.by_point.sum(JpT @ Je), st.by_image.sum(JcT @ Je), np.einsum("nki,nkj->ij", Je, Je),
              np.einsum("nki,nk->i", Je, r))
    return A, g_pts, U, g_img, JpT @ Jc, total, io


def _marks_compiled(problem: Problem, state: State, bm: BulkMarks, R: np.ndarray):
    """The marks' blocks by the compiled kernel, in one pass: (A, g_pts, U, g_img, W, cost, io)."""
    st, opts = bm.structure, problem.options
    ideal, K, D, der = bm.at(problem, state, with_derivatives=True)
    if bm.cameras is not None and not bm.cameras.attached:
        A, g_pts, U, g_img, W, _, twice, io = kernels.linearise(
            R, state.centers, state.points, st.image, st.point, ideal, bm.sigma_px, K, opts.robust, opts.robust_threshold,
            problem.n_points, calibration=(None, None, None, bm.cameras.columns, problem.layout.sizes[bm.cameras.block]), D=D)
        return A, g_pts, U, g_img, W, 0.5 * twice, io
    if der is None:
        intrinsics = None if bm.cameras is None else (bm.cameras.columns, bm.cameras.k)
        A, g_pts, U, g_img, W, _, twice = kernels.linearise(R, state.centers, state.points, st.image, st.point, ideal,
                                                          bm.sigma_px, K, opts.robust, opts.robust_threshold, problem.n_points,
                                                          D=D, intrinsics=intrinsics)
        return A, g_pts, U, g_img, W, 0.5 * twice, None
    assert bm.columns is not None and bm.pixel_mm is not None and problem.mark_model is not None
    size = problem.blocks[problem.mark_model].size
    A, g_pts, U, g_img, W, _, twice, (E, C, H, g_e) = kernels.linearise(
        R, state.centers, state.points, st.image, st.point, ideal, bm.sigma_px, K, opts.robust, opts.robust_threshold,
        problem.n_points, calibration=(der[0], der[1], bm.pixel_mm, bm.columns, size), D=D)
    return A, g_pts, U, g_img, W, 0.5 * twice, (E, C, H, g_e)


def border_size(problem: Problem) -> int:
    """The extra unknowns that border the images' system: all but the cameras' values that
    are unknowns of their images (the last block, ``CameraColumns``)."""
    b = problem.camera_block
    return problem.layout.size if b is None or not problem.camera_columns else problem.layout.offsets[b]  # (the last)


def _extras(problem: Problem, state: State, io, U: np.ndarray, g_img: np.ndarray, n_points: int):
    """The extra unknowns' blocks (C, H, g_extra, E) and their cost: the mark model's (io, at
    its span), the observation terms' (whose image blocks go into U, g_img) and the blocks'
    priors; (None, None, None, None, cost) without extra unknowns in the border."""
    m_all, m = problem.layout.size, border_size(problem)
    total = 0.0
    C, H, g_e = np.zeros((problem.n_images, 6, m_all)), np.zeros((m_all, m_all)), np.zeros(m_all)
    E = None
    if io is not None:  # the mark model's, or the cameras' in the OpenCV form that border the system
        b = problem.mark_model if problem.mark_model is not None else problem.camera_block
        assert b is not None
        span = problem.layout.span(b)
        E = np.zeros((n_points, 3, m))
        E[:, :, span], C[:, :, span], H[span, span], g_e[span] = io
    for term in problem.terms:
        part = term.linearise(problem, state)
        U[:, :6, :6] += part.U
        g_img[:, :6] += part.g
        C += part.C
        H += part.H
        g_e += part.g_extra
        total += part.cost
    if m == 0:
        return None, None, None, None, total
    C, H, g_e = C[:, :, :m], H[:m, :m], g_e[:m]
    if U.shape[1] > 6:  # the border sees the images' poses only
        C = np.concatenate([C, np.zeros((len(C), U.shape[1] - 6, m))], axis=1)
    bordering = problem.blocks[:problem.camera_block] if problem.camera_columns else problem.blocks
    for b, blk in enumerate(bordering):
        prior = blk.prior(state.extras[b])
        if len(prior.residual):
            span = problem.layout.span(b)
            H[span, span] += prior.jacobian.T @ prior.jacobian
            g_e[span] += prior.jacobian.T @ prior.residual
            total += 0.5 * float(prior.residual @ prior.residual)
    return C, H, g_e, E, total


def linearise(problem: Problem, state: State, bm: BulkMarks) -> LinearSystem:
    """Linearise every observation at ``state``: the normal equations (``LinearSystem``)."""
    R = rotation_object_from_camera(state.M)
    if bm.use_kernels:
        A, g_pts, U, g_img, W, total, io = _marks_compiled(problem, state, bm, R)
    else:
        A, g_pts, U, g_img, W, total, io = _marks_numpy(problem, state, bm)
    r_pt, w_pt, r_c, J_c, r_r, J_r = _priors(problem, state, R)
    A[:, [0, 1, 2], [0, 1, 2]] += w_pt**2
    g_pts += w_pt * r_pt
    U[:, 3:6, 3:6] += np.einsum("nki,nkj->nij", J_c, J_c)
    g_img[:, 3:6] += np.einsum("nki,nk->ni", J_c, r_c)
    U[:, :3, :3] += np.einsum("nki,nkj->nij", J_r, J_r)
    g_img[:, :3] += np.einsum("nki,nk->ni", J_r, r_r)
    total += 0.5 * float(np.sum(r_pt**2) + np.sum(r_c**2) + np.sum(r_r**2))
    C, H, g_e, E, extra_cost = _extras(problem, state, io, U, g_img, problem.n_points)
    if bm.cameras is not None and bm.cameras.attached:  # the columns of an image's block no unknown fills stay at 0
        i, t = np.nonzero(bm.cameras.unused)
        U[i, 6 + t, 6 + t] += 1.0
    return LinearSystem(bm, A, W, U, g_pts, g_img, total + extra_cost, C, H, g_e, E, problem.options.linear_solver,
                        problem.layout.size)


def cost(problem: Problem, state: State, bm: BulkMarks) -> float:
    """½ Σ (whitened residual)² of all observations at ``state`` (robust: ½ Σ 2ρ)."""
    st, opts = bm.structure, problem.options
    R = rotation_object_from_camera(state.M)
    ideal, K, D, _ = bm.at(problem, state)
    if bm.use_kernels:
        total = 0.5 * kernels.cost(R, state.centers, state.points, st.image, st.point, ideal, bm.sigma_px, K,
                                   opts.robust, opts.robust_threshold, D=D)
    else:
        jac = mark_jacobians(state.M, state.centers, state.points, st.image, st.point, ideal, bm.sigma_px, K,
                             residual_only=True, distortion=D)
        total = 0.5 * float(np.sum(rho(opts, np.linalg.norm(jac.residual, axis=1))))
    r_pt, _, r_c, _, r_r, _ = _priors(problem, state, R)
    total += sum(term.cost(problem, state) for term in problem.terms)
    for b, blk in enumerate(problem.blocks):
        r = blk.prior(state.extras[b]).residual
        total += 0.5 * float(r @ r)
    return total + 0.5 * float(np.sum(r_pt**2) + np.sum(r_c**2) + np.sum(r_r**2))
