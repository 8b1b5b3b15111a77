"""The cofactors of the residuals and the redundancy numbers, in bulk (issue 15's foundation).

With the observations whitened (each divided by its σ, so that P = I), the residuals'
cofactor matrix is ``Q_vv = I - J Q_xx Jᵀ`` with ``Q_xx = N⁻¹``. Only its diagonal blocks are
needed (2 x 2 per image mark, 1 x 1 per component of a prior), and those follow from the
points' Schur complement without forming ``Q_vv`` or the whole ``Q_xx``: with ``Σ`` the
inverse of the reduced system of the images' poses and the extra unknowns (``AtSolution``),
point j's own block ``Q_jj = A_j⁻¹ + A_j⁻¹ B_j Σ B_jᵀ A_j⁻¹`` and its cross blocks
``Q_j,· = -A_j⁻¹ B_j Σ``, ``B_j = Σ_k [W_k | E_k]`` over its marks. A mark k on image i of point
j with Jacobians Jc (pose), Jp (point), Je (extra unknowns) has

    h_k = [Jc Je] Σ_(i,e)(i,e) [Jc Je]ᵀ + Jp Q_jj Jpᵀ + 2 sym(Jp Q_j,(i,e) [Jc Je]ᵀ),

``Q_vv,k = I - h_k``, and the redundancy numbers of its two coordinates are the diagonal of
``Q_vv,k``. The redundancy numbers of all observations, the stand-in priors of held
components included, sum to the redundancy of the problem with those priors.

The bulk path without IMU and GNSS terms; the graph path and the terms are to come.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ba.adjustment.backends.bulk.normal import mark_jacobian_blocks
from ba.adjustment.backends.bulk.structure import observation_pairs
from ba.adjustment.errors import AdjustmentError
from ba.adjustment.problem import Problem, State
from ba.adjustment.statistics.solution import AtSolution
from ba.conventions.frames import rotation_object_from_camera

__all__ = ["ResidualCofactors", "residual_cofactors"]


@dataclass(frozen=True, eq=False)
class ResidualCofactors:
    """The diagonal blocks of the whitened residuals' cofactor matrix: ``marks`` (N, 2, 2) in
    the order of the block's observations, ``points`` (P, 3) and ``centers`` (n, 3) and
    ``rotations`` (n, 3) of the priors (NaN where a component has none); the redundancy
    numbers are their diagonals (``mark_redundancy`` (N, 2) ...). ``point_gain`` (N, 2, 3) m
    per unit of whitened residual: how each coordinate of a mark moves its point (the point's
    rows of ``Q_xx Jᵀ``), for the effect of a blunder on it (external reliability)."""

    marks: np.ndarray
    points: np.ndarray
    centers: np.ndarray
    rotations: np.ndarray
    point_gain: np.ndarray

    @property
    def mark_redundancy(self) -> np.ndarray:
        """(N, 2) the redundancy numbers of the marks' u and v."""
        return np.diagonal(self.marks, axis1=1, axis2=2).copy()

    def total(self) -> float:
        """Σ r_i over every observation that has one (the priors' stand-ins included)."""
        parts = (self.mark_redundancy, self.points, self.centers, self.rotations)
        return float(sum(np.nansum(p) for p in parts))


def residual_cofactors(problem: Problem, state: State, at: AtSolution | None = None) -> ResidualCofactors:
    """The ``ResidualCofactors`` of ``problem`` at its solution ``state`` (bulk path)."""
    if problem.terms:
        raise AdjustmentError("the redundancy numbers of IMU and GNSS observations are not computed yet")
    at = at or AtSolution(problem, state)
    _, Sigma = at.reduced
    if Sigma is None:
        raise AdjustmentError("the reduced normal equations are not positive definite at the solution")
    ls = at.system
    st = ls.structure
    n6 = 6 * problem.n_images
    Jp, Jc, Je = mark_jacobian_blocks(problem, state, ls.marks)  # (N, 2, 3), (N, 2, 6), (N, 2, m)
    G = np.concatenate([Jc, Je], axis=2)  # a mark's columns among the images' and extra unknowns
    cols = np.concatenate([6 * st.image[:, None] + np.arange(6)[None, :],
                           np.broadcast_to(n6 + np.arange(Je.shape[2]), (len(st.image), Je.shape[2]))], axis=1)
    if ls.use_kernels:
        from ba.adjustment.backends import kernels

        h, Qjj, Kp = kernels.mark_cofactors(Jp, G, cols, Sigma, np.linalg.inv(ls.A), st.point_starts, st.point_counts)
    else:
        h, Qjj, Kp = _mark_cofactors_numpy(Jp, G, cols, Sigma, ls.A, st)
    marks, gain = np.empty_like(h), np.empty_like(Kp)
    marks[st.order] = np.eye(2)[None] - h  # back into the block's order
    gain[st.order] = Kp
    points, centers, rotations = _prior_cofactors(problem, state, Sigma, Qjj)
    return ResidualCofactors(marks, points, centers, rotations, gain)


def _mark_cofactors_numpy(Jp, G, cols, Sigma, A, st) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h (N, 2, 2), Q_jj (P, 3, 3), Kp (N, 2, 3)) as ``kernels.mark_cofactors``, vectorised
    over the pairs of marks of a point (the numpy reference)."""
    B = np.swapaxes(Jp, 1, 2) @ G  # B_k = Jpᵀ G_k (3 x q): the mark's share of its point's row of N
    Ainv = np.linalg.inv(A)
    k_all, l_all = observation_pairs(st.point, len(A))
    T = np.zeros(B.shape)  # T_k = Σ_{k' of the same point} B_k' Σ[cols_k', cols_k]
    for s in range(0, len(k_all), 200_000):
        k, l_ = k_all[s:s + 200_000], l_all[s:s + 200_000]
        np.add.at(T, l_, B[k] @ Sigma[cols[k][:, :, None], cols[l_][:, None, :]])
    Qjj = Ainv + Ainv @ st.by_point.sum(T @ np.swapaxes(B, 1, 2)) @ Ainv
    cross = -Ainv[st.point] @ T  # (N, 3, q)
    own = Sigma[cols[:, :, None], cols[:, None, :]]  # (N, q, q)
    h = G @ own @ np.swapaxes(G, 1, 2) + Jp @ Qjj[st.point] @ np.swapaxes(Jp, 1, 2)
    c = Jp @ cross @ np.swapaxes(G, 1, 2)
    Kp = np.swapaxes(Qjj[st.point] @ np.swapaxes(Jp, 1, 2) + cross @ np.swapaxes(G, 1, 2), 1, 2)
    return h + c + np.swapaxes(c, 1, 2), Qjj, Kp


def _prior_cofactors(problem: Problem, state: State, Sigma: np.ndarray, Qjj: np.ndarray):
    """(points (P, 3), centres (n, 3), rotations (n, 3)): 1 - h of each prior's component,
    NaN where there is none (the whitened Jacobians of ``ba.adjustment.backends.bulk.normal``)."""
    p = problem.priors
    n = problem.n_images
    sig = np.where(p.point_sigma > 0, p.point_sigma, p.fixed_sigma_m)
    points = np.where(np.isfinite(p.point_sigma), 1.0 - np.diagonal(Qjj, axis1=1, axis2=2) / sig**2, np.nan)
    R = rotation_object_from_camera(state.M)
    S6 = Sigma[:6 * n, :6 * n].reshape(n, 6, n, 6)[np.arange(n), :, np.arange(n), :]  # (n, 6, 6)
    sig = np.where(p.center_sigma > 0, p.center_sigma, p.fixed_sigma_m)
    J = R / sig[:, :, None]  # rows of the centre's prior w.r.t. v: dC = R v
    h = np.einsum("nij,njk,nik->ni", J, S6[:, 3:, 3:], J)
    centers = np.where(np.isfinite(p.center_sigma), 1.0 - h, np.nan)
    rotations = np.full((n, 3), np.nan)
    has = np.all(np.isfinite(p.rotation_sigma), axis=1)
    if np.any(has):
        from ba.conventions.rotation import log_so3, skew

        sig = np.where(p.rotation_sigma[has] > 0, p.rotation_sigma[has], p.fixed_sigma_rad)
        e = log_so3(np.swapaxes(rotation_object_from_camera(p.rotation[has]), 1, 2) @ R[has])
        Jr = (np.eye(3) + 0.5 * skew(e)) / sig[:, :, None]
        rotations[has] = 1.0 - np.einsum("nij,njk,nik->ni", Jr, S6[has, :3, :3], Jr)
    return points, centers, rotations

