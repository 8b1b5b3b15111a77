"""Observations and unknowns by group, the redundancy, the residuals and σ0.

A component held fixed (σ 0) is neither an observation nor an unknown; σ0 = √(vᵀPv / r) over
all observations, vᵀPv without robust weights."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ba.adjustment.parameters.base import MarkModel
from ba.adjustment.problem import Problem, State
from ba.conventions import rotation as rot
from ba.conventions.frames import rotation_object_from_camera
from ba.geometry.projection import camera_points, mark_jacobians

__all__ = ["Tally", "counts", "mark_residuals", "mark_checks", "residuals"]


@dataclass(frozen=True)
class Tally:
    """Observations and unknowns by group (the report's names, in the report's order) and the
    redundancy, observations minus unknowns."""

    observations: dict[str, int]
    unknowns: dict[str, int]

    @property
    def redundancy(self) -> int:
        return sum(self.observations.values()) - sum(self.unknowns.values())


def counts(problem: Problem) -> Tally:
    """The observations and unknowns of ``problem``."""
    p = problem.priors
    ps, cs, rs = p.point_sigma, p.center_sigma, p.rotation_sigma
    obs = {"image coordinates": 2 * int(np.count_nonzero(~problem.marks.rejected())),
           "control coordinates": int(np.count_nonzero(np.isfinite(ps) & (ps > 0))),
           "exterior orientation": int(np.count_nonzero(np.isfinite(cs) & (cs > 0))
                                       + np.count_nonzero(np.isfinite(rs) & (rs > 0)))}
    fixed_eo = int(np.count_nonzero(cs == 0) + np.count_nonzero(rs == 0))
    unk = {"exterior orientation": 6 * problem.n_images - fixed_eo,
           "object points": 3 * problem.n_points - int(np.count_nonzero(ps == 0))}
    for term in problem.terms:
        c = term.counts()
        obs.update(c.observations)
        unk.update(c.unknowns)
    for blk in problem.blocks:
        c = blk.counts()
        obs.update(c.observations)
        unk.update(c.unknowns)
    return Tally(obs, unk)


def mark_residuals(problem: Problem, state: State) -> np.ndarray:
    """(N, 2) (projection - measurement) / σ of every mark (after the correction of the
    measured point), u right, v down."""
    m, b = problem.marks, problem.mark_block
    with np.errstate(divide="ignore", invalid="ignore"):
        if b is not None:
            model = problem.blocks[b]
            assert isinstance(model, MarkModel)
            return model.residuals_whitened(problem, state, state.extras[b])
        t = problem.mark_terms(state)
        return mark_jacobians(state.M, state.centers, state.points, m.image, m.point, t.ideal_px, m.sigma_px, t.K,
                              distortion=t.distortion,
                              residual_only=True).residual


def mark_checks(problem: Problem, state: State) -> tuple[np.ndarray, np.ndarray]:
    """(N,) the squared whitened residual and (N,) the depth in the camera frame (m, > 0 in
    front) of every mark at ``state``, for the checks before the solve and after its first
    step: by the bulk solver's compiled kernel where it runs (a hundredth of the numpy
    projection's time), else by numpy."""
    from ba.adjustment.backends import kernels

    m, opts = problem.marks, problem.options
    if opts.solver == "bulk" and opts.kernels and kernels.HAVE_NUMBA:
        t = problem.mark_terms(state)
        R = rotation_object_from_camera(state.M)
        return kernels.mark_checks(R, state.centers, state.points, m.image, m.point, t.ideal_px, m.sigma_px, t.K,
                                   D=t.distortion)
    r = mark_residuals(problem, state)
    q = camera_points(state.M, state.centers, state.points, m.image, m.point)
    return np.sum(r * r, axis=1), q[:, 2]


def residuals(problem: Problem, state: State) -> tuple[np.ndarray, float]:
    """The marks' residuals (N, 2) px (projection - measurement) and vᵀPv, the weighted square
    sum of all observations (for σ0)."""
    whitened = mark_residuals(problem, state)
    res = whitened * problem.marks.sigma_px[:, None]
    vtpv = float(np.sum(whitened**2))
    p = problem.priors
    sel = np.isfinite(p.point_sigma) & (p.point_sigma > 0)
    vtpv += float(np.sum(((state.points - p.point)[sel] / p.point_sigma[sel]) ** 2))
    sel = np.isfinite(p.center_sigma) & (p.center_sigma > 0)
    vtpv += float(np.sum(((state.centers - p.center)[sel] / p.center_sigma[sel]) ** 2))
    has = np.all(np.isfinite(p.rotation_sigma), axis=1) & np.all(p.rotation_sigma > 0, axis=1)
    if np.any(has):
        # the rotation prior's residual: the rotation vector of M_prior Mᵀ, in the photo frame
        d = rot.from_matrix(np.einsum("nij,nkj->nik", p.rotation[has], state.M[has]), "rotation-vector", warn=False)
        vtpv += float(np.sum((d / p.rotation_sigma[has]) ** 2))
    vtpv += sum(2.0 * term.cost(problem, state) for term in problem.terms)
    for b, blk in enumerate(problem.blocks):
        r = blk.prior(state.extras[b]).residual
        vtpv += float(r @ r)
    return res, vtpv
