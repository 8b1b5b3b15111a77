"""Covariances of the adjusted unknowns, scaled by σ0² (as DBAT reports them).

The images' and extra unknowns' joint covariance is the inverse of the reduced normal matrix
at the solution (bulk) or gtsam's joint marginal (graph); each point's follows in bulk
(``ba.adjustment.statistics.precision``), with the terms of the unknowns it shares marks with
(the interior orientation). A free network with inner constraints is S-transformed
(``ba.adjustment.datum``). A component held by the datum (σ 0 a priori) has σ 0: the solver
holds it by a stand-in prior (``FIXED_FRACTION``), whose tiny σ is not reported.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ba.adjustment.chart import condition_number, image_covariances, parameter_map
from ba.adjustment.datum import inner_constraints, inner_datum
from ba.adjustment.errors import AdjustmentError
from ba.adjustment.problem import Problem, State
from ba.adjustment.statistics.precision import point_covariances
from ba.adjustment.statistics.solution import AtSolution
from ba.conventions import rotation as rot
from ba.conventions.frames import rotation_object_from_camera

__all__ = ["BlockStatistics", "Covariances", "covariances", "no_covariances"]


@dataclass(frozen=True, eq=False)
class BlockStatistics:
    """What a parameter block's result needs: its unknowns' covariance (size, size) scaled by
    σ0² (None: not computed), their covariance with each image's [X0, rotation increment in
    the photo frame] (n, 6, size) scaled and those σ (n, 6), σ0, the redundancy, and the
    threshold of a correlation worth reporting."""

    covariance: np.ndarray | None
    eo_cross: np.ndarray | None
    eo_sigma: np.ndarray | None
    sigma0: float
    redundancy: int
    threshold: float = 0.95


@dataclass(frozen=True, eq=False)
class Covariances:
    """images (n, 3 + k, 3 + k): [X0, Y0, Z0, parameters] in m and rad, scaled; points
    (P, 3, 3) m², scaled; NaN where not computed. extra (m, m) the extra unknowns', scaled;
    image_extra (6n, m) and image_blocks (n, 6, 6) unscaled, of the images' tangents; joint
    (6n + m, 6n + m) scaled, with ``covariance="full"`` only."""

    images: np.ndarray
    points: np.ndarray
    extra: np.ndarray | None
    image_extra: np.ndarray | None
    image_blocks: np.ndarray | None
    joint: np.ndarray | None
    normal_condition: float
    seconds: float

    def block(self, problem: Problem, state: State, b: int, sigma0: float, redundancy: int,
              threshold: float = 0.95) -> BlockStatistics:
        """The statistics of parameter block ``b`` (``BlockStatistics``)."""
        if self.extra is None:
            return BlockStatistics(None, None, None, sigma0, redundancy, threshold)
        span = problem.layout.span(b)
        eo_cross = eo_sigma = None
        if self.image_blocks is not None and self.image_extra is not None:
            n = problem.n_images
            T = parameter_map(state.M, None)  # [X0, increment] from (ω_cam, v)
            eo_cov = sigma0**2 * (T @ self.image_blocks @ np.swapaxes(T, 1, 2))
            eo_sigma = np.sqrt(np.maximum(np.diagonal(eo_cov, axis1=1, axis2=2), 0.0))
            eo_cross = sigma0**2 * np.einsum("nij,njk->nik", T, self.image_extra[:, span].reshape(n, 6, -1))
        return BlockStatistics(self.extra[span, span], eo_cross, eo_sigma, sigma0, redundancy, threshold)


def no_covariances(problem: Problem, k: int) -> Covariances:
    """The covariances of a run that computes none (NaN; ``k`` rotation parameters per image)."""
    n, P = problem.n_images, problem.n_points
    return Covariances(np.full((n, 3 + k, 3 + k), np.nan), np.full((P, 3, 3), np.nan), None, None, None, None,
                       float("nan"), 0.0)


def _held_to_zero(problem: Problem, images: np.ndarray, points: np.ndarray) -> None:
    """The rows and columns of the components held by the datum set to 0 (in place)."""
    if problem.options.datum == "inner":
        return  # the S-transformation has taken the minimal constraints out
    p = problem.priors
    for i, j in zip(*np.nonzero(p.held_center_components())):
        images[i, j, :] = images[i, :, j] = 0.0
    for i in np.flatnonzero(p.held_rotations()):
        images[i, 3:, :] = images[i, :, 3:] = 0.0
    for j, a in zip(*np.nonzero(p.held_point_components())):
        points[j, a, :] = points[j, :, a] = 0.0


def _points(problem: Problem, at: AtSolution, Sigma: np.ndarray, marginals: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """(Σ_jj (P, 3, 3), A⁻¹) unscaled, from the images' and extra unknowns' joint covariance."""
    n6 = 6 * problem.n_images
    if not all(blk.bulk() for blk in problem.blocks):  # a model of its own (the OpenCV form): gtsam's marginals
        from ba.adjustment.backends.graph.solver import point_marginals

        if problem.options.datum == "inner":
            raise AdjustmentError("the OpenCV form takes no inner-constraint datum")
        return point_marginals(marginals[0], problem, marginals[1]), None
    ls = at.system
    st = ls.structure
    W, E = ls.pose_W, ls.point_extra
    Spp, Ainv = point_covariances(ls.A, W, st.image, st.point, Sigma[:n6, :n6])
    if E is not None:
        # the unknowns seen by every mark: Σ_jj += A⁻¹ (Q Eᵀ + E Qᵀ + E Σ_ee Eᵀ) A⁻¹,
        # Q_j = Σ_k W_k Σ_ce(image k)
        Sce = Sigma[:n6, n6:].reshape(problem.n_images, 6, -1)
        Q = st.by_point.sum(W @ Sce[st.image])  # (P, 3, m)
        extra = Q @ np.swapaxes(E, 1, 2)
        extra = extra + np.swapaxes(extra, 1, 2) + E @ Sigma[n6:, n6:] @ np.swapaxes(E, 1, 2)
        Spp = Spp + Ainv @ extra @ Ainv
    return Spp, Ainv


def _joint(problem: Problem, state: State, at: AtSolution, graph: Any) -> tuple[np.ndarray, Any]:
    """The joint covariance of the images and extra unknowns (unscaled) and gtsam's marginals
    (None on the bulk path)."""
    if graph is not None:
        from ba.adjustment.backends.graph.solver import joint_covariance

        g, values = graph
        Sigma, marginals = joint_covariance(g, problem, values)
        return Sigma, (g, marginals)
    _, inverse = at.reduced
    if inverse is None:
        raise np.linalg.LinAlgError("the reduced normal equations are not positive definite at the solution")
    return inverse, None


def covariances(problem: Problem, state: State, at: AtSolution, sigma0: float, par_out: rot.Parameterisation,
                graph: Any = None) -> tuple[Covariances, State]:
    """The covariances of ``problem`` at its solution ``state`` (``Covariances``), and the
    state (moved into the inner datum for ``datum="inner"``). ``graph``: (the gtsam graph,
    its values) on the gtsam path."""
    opts = problem.options
    if opts.covariance == "none":
        return no_covariances(problem, par_out.size), state
    t0 = time.perf_counter()
    n, n6 = problem.n_images, 6 * problem.n_images
    Sigma, marginals = _joint(problem, state, at, graph)
    Sigma_cc = Sigma[:n6, :n6]
    m = problem.layout.size
    extra = sigma0**2 * Sigma[n6:, n6:] if m else None
    image_extra = Sigma[:n6, n6:] if m else None
    image_blocks = Sigma_cc.reshape(n, 6, n, 6)[np.arange(n), :, np.arange(n), :]
    need_points = opts.covariance in ("full", "points") or opts.datum == "inner"
    Spp, Ainv = _points(problem, at, Sigma, marginals) if need_points else (None, None)
    if opts.datum == "inner":
        assert Ainv is not None  # (the OpenCV form, whose points come from gtsam, takes no inner datum)
        ls = at.system
        Sigma_cc, Spp = inner_constraints(state.centers, state.points, rotation_object_from_camera(state.M), Sigma_cc, Spp,
                                          Ainv, ls.pose_W, ls.structure.image, ls.structure.point)
        # the solution moves into the inner datum by a similarity (scale s, rotation Rm): the
        # tangent's ω is in the camera frame, which turns with the block, v scales by s, and
        # the points' covariance turns and scales with them
        state, sim = inner_datum(problem, state)
        sv = np.tile(np.r_[np.ones(3), np.full(3, sim.scale)], n)
        Sigma_cc = Sigma_cc * np.outer(sv, sv)
        if Spp is not None:
            Rm = sim.R_target_from_source
            Spp = sim.scale**2 * (Rm @ Spp @ Rm.T)
    images = sigma0**2 * image_covariances(state.M, Sigma_cc, par_out)
    cond = condition_number(state.M, Sigma_cc, par_out if problem.chart is not None else None) \
        if opts.condition_number else float("nan")
    points = np.full((problem.n_points, 3, 3), np.nan)
    if opts.covariance in ("full", "points") and Spp is not None:
        points = sigma0**2 * Spp
    _held_to_zero(problem, images, points)
    joint = sigma0**2 * Sigma if opts.covariance == "full" else None
    return Covariances(images, points, extra, image_extra, image_blocks, joint, cond, time.perf_counter() - t0), state
