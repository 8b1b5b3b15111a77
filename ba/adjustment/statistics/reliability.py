"""The tests of the observations and their reliability, from the residuals' cofactors
(``ba.adjustment.statistics.redundancy``), for the image marks (issue 15): in every
adjustment on the bulk path with covariances, without IMU and GNSS observations for now.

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
from typing import TYPE_CHECKING, Any

import numpy as np

from ba.adjustment.problem import Problem, State
from ba.adjustment.statistics.solution import AtSolution

if TYPE_CHECKING:  # the cofactors load the bulk solver: imported where they are computed
    from ba.adjustment.statistics.redundancy import ResidualCofactors

__all__ = ["ALPHA0", "BETA0", "GLOBAL_ALPHA", "GlobalTest", "MarkTests", "Reliability", "delta0", "global_test",
           "mark_tests", "reliability_of"]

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
    per coordinate; ``delta0`` and ``alpha0`` of the B-method; ``mdb_effect_m`` (N,) the larger
    of the two MDBs' effects on the mark's point, m (external reliability); NaN for a
    coordinate with no redundancy (q ≤ 0: not controlled by the others)."""

    redundancy: np.ndarray
    w: np.ndarray
    tau: np.ndarray
    t2: np.ndarray
    mdb_px: np.ndarray
    delta0: float
    alpha0: float
    mdb_effect_m: np.ndarray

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
        # an MDB of δ0 / sqrt(q) whitened units in a coordinate moves the point by it times the gain
        effect = np.nanmax(np.linalg.norm(cofactors.point_gain, axis=2) * d0 / root, axis=1)
    return MarkTests(q, w, w / sigma0, t2, mdb, d0, alpha0, effect)


@dataclass(frozen=True, eq=False)
class Reliability:
    """What the tests of an adjustment found: the marks' ``MarkTests``, the ``GlobalTest``,
    Σ r_i over all observations (the redundancy, a check), the seconds it took, and where the
    run snooped, its ``ba.adjustment.snooping.Snooping``."""

    marks: MarkTests
    global_test: GlobalTest
    redundancy_sum: float
    seconds: float
    snooping: Any = None

    def failing(self) -> np.ndarray:
        """(N,) bool: the marks whose 2-D test is above its critical value at α0."""
        with np.errstate(invalid="ignore"):
            return np.asarray(self.marks.t2 > self.marks.t2_critical)

    def largest(self, count: int = 10) -> np.ndarray:
        """The rows of the ``count`` marks of largest 2-D test value, largest first."""
        t2 = np.where(np.isfinite(self.marks.t2), self.marks.t2, -np.inf)
        order = np.argsort(-t2, kind="stable")[:count]
        return order[np.isfinite(t2[order])]

    def warning(self, image_id: np.ndarray, point_id: np.ndarray) -> str | None:
        """The warning of a failed global test, naming the marks of largest test value."""
        g = self.global_test
        if g.passed:
            return None
        head = (f"the global test of the variance factor fails: vᵀPv {g.vtpv:.1f} with r {g.redundancy} is "
                f"{'above' if g.vtpv > g.upper else 'below'} its {1 - g.alpha:.0%} bounds {g.lower:.1f} … {g.upper:.1f} "
                f"(σ0 {np.sqrt(g.vtpv / g.redundancy):.4f})")
        if g.vtpv < g.lower:  # no blunder makes vᵀPv small: the a-priori σ are larger than the scatter
            return head + ": the observations' a-priori σ are larger than their residuals say"
        named = ", ".join(f"point {point_id[k]} in image {image_id[k]} (T {self.marks.t2[k]:.1f})" for k in self.largest(5))
        return (head + f": blunders, or a-priori σ smaller than the scatter; {int(self.failing().sum())} mark(s) fail "
                f"their 2-D test at α0 {self.marks.alpha0:g}" + (f", the largest: {named}" if named else ""))

    def to_dict(self, image_id: np.ndarray, point_id: np.ndarray) -> dict:
        """report.json's ``reliability``: the global test, the B-method's constants, the marks
        of largest test value and the weakest marks (smallest redundancy numbers)."""
        t, g = self.marks, self.global_test

        def mark(k: int) -> dict:
            return {"image": str(image_id[k]), "point": str(point_id[k]), "t2": _num(t.t2[k]),
                    "w": [_num(x) for x in t.w[k]], "redundancy": [_num(x) for x in t.redundancy[k]],
                    "mdb_px": [_num(x) for x in t.mdb_px[k]], "mdb_effect_m": _num(t.mdb_effect_m[k])}

        weakest = np.argsort(np.nan_to_num(np.min(t.redundancy, axis=1), nan=np.inf), kind="stable")[:10]
        return {"global_test": {"vtpv": _num(g.vtpv), "redundancy": g.redundancy, "alpha": g.alpha,
                                "lower": _num(g.lower), "upper": _num(g.upper), "passed": g.passed},
                "alpha0": t.alpha0, "beta0": BETA0, "delta0": _num(t.delta0), "w_critical": _num(t.w_critical),
                "t2_critical": _num(t.t2_critical), "marks_failing": int(self.failing().sum()),
                "redundancy_sum": _num(self.redundancy_sum), "largest": [mark(int(k)) for k in self.largest()],
                "weakest": [mark(int(k)) for k in weakest],
                "largest_effect": [mark(int(k)) for k in np.argsort(-np.nan_to_num(t.mdb_effect_m, nan=-np.inf),
                                                                    kind="stable")[:10]],
                **({"snooping": {"capped": self.snooping.capped, "removed": [
                    {"image": str(image_id[r.mark]), "point": str(point_id[r.mark]), "t2": _num(r.t2),
                     "w": [_num(x) for x in r.w], "round": r.round, "removed": r.removed}
                    for r in self.snooping.removals]}} if self.snooping is not None else {})}


def _num(x: float) -> float | None:
    """A JSON number, None for NaN or inf."""
    x = float(x)
    return x if np.isfinite(x) else None


def reliability_of(problem: Problem, state: State, at: AtSolution, residuals_px: np.ndarray, vtpv: float,
                   redundancy: int, sigma0: float, snooping: Any = None) -> Reliability | None:
    """The ``Reliability`` of ``problem`` solved at ``state`` (``at``: its normal equations
    there; the marks' ``residuals_px`` (N, 2), ``vtpv``, ``redundancy``, ``sigma0`` of the run,
    as ``ba.adjustment.statistics.counts.residuals`` gives them), None where it is not computed
    (the gtsam path, IMU or GNSS observations, a reduced system that is not positive definite)."""
    import time

    from ba.adjustment.statistics.redundancy import residual_cofactors

    if problem.options.solver != "bulk" or problem.terms or at.reduced[1] is None:
        return None
    t0 = time.perf_counter()
    cof = residual_cofactors(problem, state, at)
    opts = problem.options
    sigma_px = problem.marks.sigma_px
    tests = mark_tests(cof, residuals_px / sigma_px[:, None], sigma_px, sigma0, alpha0=opts.alpha0, beta0=opts.beta0)
    return Reliability(tests, global_test(vtpv, redundancy), cof.total(), time.perf_counter() - t0, snooping)
