"""The tests of the observations and their reliability, from the residuals' cofactors
(``ba.adjustment.statistics.redundancy``), for the image marks (issue 15; not yet in the
report).

With the residuals whitened (v / σ, so that P = I) and ``q = (Q_vv)_ii`` the redundancy number
of a coordinate:

* Baarda's w-test (σ0 known a priori, 1): ``w = v / sqrt(q)``, standard normal for a good
  observation; Pope's τ-test (σ0 estimated): ``τ = v / (σ0 sqrt(q))``;
* the 2-D test of a mark as one observation: ``T = vᵀ Q_vv,k⁻¹ v``, χ² with 2 degrees of
  freedom for a good mark (its 2 x 2 block of ``Q_vv``);
* the minimal detectable blunder of a coordinate (internal reliability), in pixels:
  ``∇ = δ0 σ / sqrt(q)``, with ``δ0`` the non-centrality that a test at level α0 detects with
  power β0 (4.13 for α0 = 0.001, β0 = 0.80);
* the global test of the variance factor: ``vᵀPv`` against χ² with r degrees of freedom at α.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ba.adjustment.statistics.redundancy import ResidualCofactors

__all__ = ["ALPHA0", "BETA0", "GLOBAL_ALPHA", "GlobalTest", "MarkTests", "delta0", "global_test", "mark_tests"]

#: the level of the test of each observation and the power a blunder of the size of its
#: minimal detectable one is found with (Baarda's B-method)
ALPHA0, BETA0 = 0.001, 0.80
#: the level of the global test of the variance factor
GLOBAL_ALPHA = 0.05


def delta0(alpha0: float = ALPHA0, beta0: float = BETA0) -> float:
    """The non-centrality ``δ0 = z(1 - α0/2) + z(β0)`` of the one-dimensional test at level α0
    (two-sided) detected with power β0: 4.13 for 0.001 and 0.80."""
    from scipy import stats

    return float(stats.norm.ppf(1.0 - alpha0 / 2.0) + stats.norm.ppf(beta0))


@dataclass(frozen=True)
class GlobalTest:
    """The global test of the variance factor: ``vtpv`` with ``redundancy`` degrees of freedom
    against the two-sided χ² bounds at level ``alpha``; ``passed`` when within them."""

    vtpv: float
    redundancy: int
    alpha: float
    lower: float
    upper: float

    @property
    def passed(self) -> bool:
        return self.lower <= self.vtpv <= self.upper


def global_test(vtpv: float, redundancy: int, alpha: float = GLOBAL_ALPHA) -> GlobalTest:
    """``GlobalTest`` of ``vtpv`` (Σ of the squared whitened residuals) with r degrees of freedom."""
    from scipy import stats

    lower, upper = stats.chi2.ppf([alpha / 2.0, 1.0 - alpha / 2.0], redundancy)
    return GlobalTest(float(vtpv), int(redundancy), float(alpha), float(lower), float(upper))


@dataclass(frozen=True, eq=False)
class MarkTests:
    """Per mark, in the order of the block's observations: ``redundancy`` (N, 2) of u and v,
    ``w`` (N, 2) Baarda's and ``tau`` (N, 2) Pope's statistic per coordinate, ``t2`` (N,) the
    2-D statistic (χ², 2 degrees of freedom), ``mdb_px`` (N, 2) the minimal detectable blunder
    per coordinate; ``delta0`` and ``alpha0`` of the B-method; NaN for a coordinate with no
    redundancy (q ≤ 0: not controlled by the others)."""

    redundancy: np.ndarray
    w: np.ndarray
    tau: np.ndarray
    t2: np.ndarray
    mdb_px: np.ndarray
    delta0: float
    alpha0: float

    @property
    def w_critical(self) -> float:
        """The critical value of |w| at level α0 (two-sided)."""
        from scipy import stats

        return float(stats.norm.ppf(1.0 - self.alpha0 / 2.0))

    @property
    def t2_critical(self) -> float:
        """The critical value of the 2-D statistic at level α0."""
        from scipy import stats

        return float(stats.chi2.ppf(1.0 - self.alpha0, 2))


def mark_tests(cofactors: ResidualCofactors, residual_whitened: np.ndarray, sigma_px: np.ndarray, sigma0: float, *,
               alpha0: float = ALPHA0, beta0: float = BETA0) -> MarkTests:
    """The ``MarkTests`` of the marks with whitened residuals (N, 2) (v / σ) and σ (N,) px."""
    q = cofactors.mark_redundancy
    v = np.asarray(residual_whitened, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.where(q > 0, np.sqrt(np.where(q > 0, q, 1.0)), np.nan)
        w = v / root
        d0 = delta0(alpha0, beta0)
        mdb = d0 * np.asarray(sigma_px, dtype=float)[:, None] / root
        # vᵀ Q_vv,k⁻¹ v of each mark's 2 x 2 block (NaN where the block is singular)
        Q = cofactors.marks
        det = Q[:, 0, 0] * Q[:, 1, 1] - Q[:, 0, 1] * Q[:, 1, 0]
        quad = (Q[:, 1, 1] * v[:, 0] ** 2 - (Q[:, 0, 1] + Q[:, 1, 0]) * v[:, 0] * v[:, 1] + Q[:, 0, 0] * v[:, 1] ** 2)
        t2 = np.where(det > 0, quad / np.where(det > 0, det, 1.0), np.nan)
    return MarkTests(q, w, w / sigma0, t2, mdb, d0, alpha0)
