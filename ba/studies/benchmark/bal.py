"""The BAL benchmark: a BAL problem (``ba.block.io.sfm.read_bal``) solved by Ceres in BAL's own
model (``ceres_bal``), single-threaded, with each linear solver asked for, and by ``ba`` from
the same start (``read_bal_block``: a free network, f, k1, k2 of every image unknowns, the
bulk solver, one thread), and the lines ``scripts/benchmark.py --bal FILE`` prints.

Each solver's runs are a ``CeresBalRun`` in ``BalBenchmarkResult.ceres``, ba's a ``BaBalRun``.
ba's time is its whole ``adjust()`` call (the start values, the checks and the free network's
minimal datum included: its start already iterates), Ceres's the solve from the built problem;
the ratio is ``bal_ratio_to_ceres``, ba's time over Ceres's fastest.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from ba.adjustment import AdjustmentResult, AdjustOptions, adjust
from ba.adjustment.backends import kernels
from ba.block.io.sfm import SfmProblem, block_from_sfm, read_bal
from ba.studies.benchmark.ceres_bal import LINEAR_SOLVERS, CeresBalError, CeresBalRun, behind_camera, solve_bal
from ba.studies.benchmark.solver_run import fastest

__all__ = ["BAL_LINEAR_SOLVERS", "BaBalRun", "BalBenchmarkResult", "run_ba_bal", "run_bal_benchmark"]

#: ``--linear-solver``: one of Ceres's Schur solvers, or ``best``: both, the faster one counts
BAL_LINEAR_SOLVERS = (*LINEAR_SOLVERS, "best")


@dataclass(frozen=True)
class BaBalRun:
    """ba's adjustment of a BAL problem: the best whole ``adjust()`` time (s) of ``repeat``,
    every run's, the best run's own parts (``AdjustmentResult.seconds``), its final cost
    ½ Σ r² (px², σ 1 px: ½ σ0² r), σ0, the redundancy and the iterations of its main solve."""

    seconds_adjust: float
    adjust_times: tuple[float, ...]
    seconds: dict[str, float]
    final_cost: float
    sigma0: float
    redundancy: int
    iterations: int
    threads: int = 1


def run_ba_bal(problem: SfmProblem, repeat: int = 1) -> BaBalRun:
    """``ba.adjust`` of the BAL problem as ``ba import bal`` makes it (free network, inner
    datum, no covariance), best of ``repeat``, single-threaded, the kernels loaded first."""
    block = block_from_sfm(problem)
    options = AdjustOptions(datum="inner", covariance="none")
    kernels.warm_up()

    def attempt() -> tuple[AdjustmentResult, float]:
        t0 = time.perf_counter()
        res = adjust(block, options)
        return res, time.perf_counter() - t0

    with kernels.threads(1):
        (res, best), times = fastest(repeat, attempt, lambda out: out[1])
    return BaBalRun(best, times, dict(res.seconds), 0.5 * res.sigma0**2 * res.redundancy, res.sigma0, res.redundancy,
                    res.iterations)


@dataclass(frozen=True, eq=False)
class BalBenchmarkResult:
    """The BAL benchmark on one problem.

    path: the BAL file; problem: what was read from it; behind_camera: the observations of
    points behind their camera at the start (then Ceres is pyceres with a Python cost, not
    timed). ceres: Ceres's run per linear solver, in the order asked for; ba: ba's.
    """

    path: Path
    problem: SfmProblem
    behind_camera: int
    ceres: tuple[CeresBalRun, ...]
    ba: BaBalRun

    @property
    def ceres_best(self) -> CeresBalRun:
        """Ceres's fastest run (its final cost is the reference)."""
        return min(self.ceres, key=lambda run: run.seconds_solve)

    def _problem_lines(self) -> list[str]:
        p = self.problem
        return [f"bal problem: {self.path.name}, {p.camera_count} cameras, {p.point_count} points, "
                f"{p.observation_count} observations, {self.behind_camera} of points behind their camera at the start"]

    def _ceres_lines(self) -> list[str]:
        out = []
        for run in self.ceres:
            out.append(f"ceres ({run.path}, {run.linear_solver}, {run.threads} thread): cost {run.initial_cost:.10g} -> "
                       f"{run.final_cost:.12g} in {run.iterations} iterations, {run.termination}: {run.message}")
            if run.timing_reference:
                times = ", ".join(f"{s:.3f}" for s in run.solve_times)
                out.append(f"ceres_{run.linear_solver.lower()}_seconds: {run.seconds_solve:.4f}  (runs: {times})")
            else:
                out.append(f"ceres {run.linear_solver.lower()} not timed: BAL's cost in Python through pyceres (COLMAP's "
                           "adjuster cannot take points behind the camera), a reference of the final cost only")
        out.append(f"ceres_final_cost: {self.ceres_best.final_cost:.12g}")
        return out

    def _ba_lines(self) -> list[str]:
        run, ceres = self.ba, self.ceres_best
        times = ", ".join(f"{s:.3f}" for s in run.adjust_times)
        parts = ", ".join(f"{k} {v:.3f}" for k, v in run.seconds.items() if v)
        out = [f"ba (bulk, {run.threads} thread, free network, f k1 k2 per image): cost -> {run.final_cost:.12g}, "
               f"sigma0 {run.sigma0:.6f}, r {run.redundancy}, {run.iterations} iterations of the main solve",
               f"ba_adjust_seconds: {run.seconds_adjust:.4f}  (runs: {times}; best run: {parts})",
               f"ba_final_cost: {run.final_cost:.12g}",
               f"ba_cost_relative_to_ceres: {(run.final_cost - ceres.final_cost) / ceres.final_cost:.3g}"]
        if ceres.timing_reference:
            out.append(f"bal_ratio_to_ceres: {run.seconds_adjust / ceres.seconds_solve:.3f}")
        else:
            out.append("bal_ratio_to_ceres: none (Ceres not timed on this problem)")
        return out

    def lines(self) -> list[str]:
        """The printed lines: the problem, Ceres's runs, ba's, ``bal_ratio_to_ceres: R`` last."""
        return self._problem_lines() + self._ceres_lines() + self._ba_lines()


def run_bal_benchmark(path: str | os.PathLike[str], repeat: int = 1, *,
                      linear_solver: str = "best") -> BalBenchmarkResult:
    """Read the BAL file ``path`` and solve it with Ceres (``ceres_bal.solve_bal``), best of
    ``repeat`` solves per linear solver (``dense_schur``, ``sparse_schur`` or ``best``: both)."""
    if linear_solver not in BAL_LINEAR_SOLVERS:
        raise CeresBalError(f"linear_solver {linear_solver!r}: expected one of {', '.join(BAL_LINEAR_SOLVERS)}")
    problem = read_bal(path)
    solvers = LINEAR_SOLVERS if linear_solver == "best" else (linear_solver,)
    ceres = tuple(solve_bal(problem, linear_solver=name, repeat=repeat) for name in solvers)
    return BalBenchmarkResult(Path(path), problem, int(behind_camera(problem).sum()), ceres, run_ba_bal(problem, repeat))
