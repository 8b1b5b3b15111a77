"""An ``AdjustmentResult`` made from a solved problem: the adjusted block (rotations in the
reported parameterisation, the estimates of every parameter block written into it), the
per-image, per-point and per-mark results, and the results of every kind."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ba.adjustment.loop import IterationRecord
from ba.adjustment.problem import Problem, State
from ba.adjustment.results.georeferencing import georeference
from ba.adjustment.results.residuals import ResidualStatistics, residual_statistics
from ba.adjustment.results.types import AdjustmentResult, ImageResults, JointCovariance, MarkResults, PointResults
from ba.adjustment.robust_loss import robust_weights
from ba.adjustment.statistics.covariance import BlockStatistics, Covariances
from ba.adjustment.statistics.rank import RankAnalysis
from ba.adjustment.statistics.reliability import Reliability
from ba.block.arrays import listed
from ba.block.model import Block
from ba.conventions import rotation as rot
from ba.geometry.rays import max_ray_angles

__all__ = ["Outcome", "reported_parameterisation", "assemble"]


@dataclass(frozen=True, eq=False)
class Outcome:
    """How a run ended and what it measured: ``converged``, ``reason``, ``iterations``,
    ``history``; the singular images' rows; σ0, the redundancy, the counts; the marks'
    residuals (N, 2) px; the covariances; the rank analysis; warnings; seconds by phase."""

    converged: bool
    reason: str
    iterations: int
    history: tuple[IterationRecord, ...]
    singular: tuple[int, ...]
    sigma0: float
    redundancy: int
    observations: dict[str, int]
    unknowns: dict[str, int]
    residuals_px: np.ndarray
    covariances: Covariances
    rank: RankAnalysis | None
    warnings: tuple[str, ...]
    seconds: dict
    reliability: Reliability | None = None


def reported_parameterisation(problem: Problem) -> rot.Parameterisation:
    """The parameterisation of the reported angles: the run's, else ``report_rotation``, else
    the block's own with the zero attitude asked for."""
    opts, block = problem.options, problem.block
    if problem.chart is not None:
        return problem.chart
    if opts.report_rotation:
        return rot.parameterisation(opts.report_rotation, zero=opts.zero)
    base = block.rotation.sequence if block.rotation.sequence is not None else block.rotation.kind
    return rot.parameterisation(base, zero=opts.zero or block.rotation.zero)


def _images(problem: Problem, state: State, par: rot.Parameterisation, covariance: np.ndarray,
            stats: ResidualStatistics) -> ImageResults:
    im, point_id = problem.block.images, problem.block.points.id
    with np.errstate(all="ignore"):
        params = rot.from_matrix(state.M, par, warn=False).reshape(len(state.M), par.size)
    dist = rot.singularity_distance(state.M, par) if par.kind != "quaternion" else np.full(len(state.M), np.inf)
    worst = np.where(stats.max_image_point >= 0, point_id[np.maximum(stats.max_image_point, 0)], "") if len(point_id) \
        else np.full(len(im.id), "")
    return ImageResults(im.id, im.camera, im.name, par, state.centers.copy(), params, covariance, dist,
                        stats.marks_per_image, stats.rms_image, stats.max_image, worst)


def _points(problem: Problem, state: State, covariance: np.ndarray, stats: ResidualStatistics) -> PointResults:
    pts = problem.block.points
    control = np.where(np.isfinite(problem.priors.point_sigma), state.points - pts.coordinates, np.nan)
    check = np.where(pts.is_check[:, None], state.points - pts.coordinates, np.nan)
    surveyed = np.where(pts.is_check[:, None], pts.coordinates, np.nan)
    m = problem.marks
    kept = ~m.rejected()
    rays = state.points[m.point[kept]] - state.centers[m.image[kept]]
    with np.errstate(invalid="ignore", divide="ignore"):
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    angle = np.degrees(max_ray_angles(rays, m.point[kept], len(pts), lines=True))
    return PointResults(pts.id, pts.role, pts.label, state.points.copy(), covariance, control, check, surveyed,
                        problem.block.rays_per_point(), stats.rms_point, stats.max_point, angle)


def _marks(problem: Problem, residuals_px: np.ndarray) -> MarkResults:
    block, m = problem.block, problem.marks
    stats = residual_statistics(m.image, m.point, residuals_px, len(block.images), len(block.points))
    rejected = m.rejected()
    with np.errstate(invalid="ignore"):
        weight = robust_weights(problem.options, np.hypot(*(residuals_px / m.sigma_px[:, None]).T))
    weight = np.ones(len(m)) if weight is None else np.nan_to_num(weight, nan=1.0)
    weight[rejected] = 0.0
    return MarkResults(m.image, m.point, block.images.id[m.image], block.points.id[m.point], residuals_px,
                       block.observations.sigma_px, stats, rejected, weight)


def _adjusted_block(problem: Problem, state: State, images: ImageResults, converged: bool, statistics) -> Block:
    """The adjusted block: centres, rotations in the reported parameterisation (the a-priori σ
    stay with it; the rotation's only where its parameters do), point coordinates, and what
    the parameter blocks and the observation terms write into it."""
    block = problem.block
    par = images.parameterisation
    sigma_rot = block.images.sigma_rotation if par == block.rotation else np.full((len(images), par.size), np.nan)
    im = replace(block.images, center_in_object=images.center_in_object.copy(), rotation_params=images.rotation_params,
                 sigma_center=block.images.sigma_center.copy(), sigma_rotation=np.array(sigma_rot, dtype=float))
    adjusted = block.replace(images=im, points=replace(block.points, coordinates=state.points.copy()), rotation=par)
    for b, blk in enumerate(problem.blocks):
        adjusted = blk.adjusted_block(adjusted, state.extras[b])
    if converged:
        for term in problem.terms:
            adjusted = term.adjusted_block(adjusted, problem, state, statistics)
    return adjusted


def _joint(problem: Problem, covs: Covariances) -> JointCovariance | None:
    if covs.joint is None:
        return None
    return JointCovariance(covs.joint, tuple(problem.unknown_labels()))


def assemble(problem: Problem, state: State, outcome: Outcome, *, peak_memory_mb: float,
             par_out: rot.Parameterisation | None = None) -> AdjustmentResult:
    """The result of ``problem`` solved at ``state`` (``Outcome``: how the run ended)."""
    par = par_out or reported_parameterisation(problem)
    covs = outcome.covariances
    marks = _marks(problem, outcome.residuals_px)
    stats = marks.statistics
    images = _images(problem, state, par, covs.images, stats)

    def statistics(b: int) -> BlockStatistics:
        return covs.block(problem, state, b, outcome.sigma0, outcome.redundancy)

    warnings = list(outcome.warnings)
    points = _points(problem, state, covs.points, stats)
    weak = np.flatnonzero((points.rays >= 2) & (points.max_angle_deg < problem.options.weak_angle_deg))
    if len(weak):
        warnings.append(f"{len(weak)} point(s) are weakly intersected, their rays at most "
                        f"{problem.options.weak_angle_deg:g}° apart ({listed(points.id[weak], 10)}): their coordinates "
                        "are poorly determined along the rays")
    parameter_results: list = []
    for b, blk in enumerate(problem.blocks):
        parameter_results += blk.result(problem, state, state.extras[b], statistics(b))
        warnings += blk.notes(state.extras[b])
    term_results = [r for term in problem.terms for r in term.result(problem, state)]
    return AdjustmentResult(
        block=_adjusted_block(problem, state, images, outcome.converged, statistics), input_block=problem.block,
        options=problem.options, parameterisation=par, converged=outcome.converged, reason=outcome.reason,
        iterations=outcome.iterations, history=outcome.history, sigma0=outcome.sigma0, redundancy=outcome.redundancy,
        observations=outcome.observations, unknowns=outcome.unknowns, images=images,
        points=points, marks=marks,
        parameters=tuple(parameter_results), observation_results=tuple(term_results), rank=outcome.rank,
        singular_images=tuple(str(problem.block.images.id[i]) for i in outcome.singular), warnings=tuple(warnings),
        start=dict(problem.start), seconds=dict(outcome.seconds), peak_memory_mb=peak_memory_mb,
        normal_condition=covs.normal_condition, joint_covariance=_joint(problem, covs),
        georeferencing=georeference(problem.block, problem.options.datum, state.points) if outcome.converged else None,
        reliability=outcome.reliability)
