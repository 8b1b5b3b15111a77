"""The BAL benchmark: a BAL problem (``ba.block.io.sfm.read_bal``) solved by Ceres in BAL's own
model (``ceres_bal``), single-threaded, with each linear solver asked for, and the lines
``scripts/benchmark.py --bal FILE`` prints.

Each solver's runs are a ``CeresBalRun`` in ``BalBenchmarkResult.ceres``; a second solver on
the same problem is one more field of the result, filled in ``run_bal_benchmark``, and its
lines beside Ceres's in ``lines``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ba.block.io.sfm import SfmProblem, read_bal
from ba.studies.benchmark.ceres_bal import LINEAR_SOLVERS, CeresBalError, CeresBalRun, behind_camera, solve_bal

__all__ = ["BAL_LINEAR_SOLVERS", "BalBenchmarkResult", "run_bal_benchmark"]

#: ``--linear-solver``: one of Ceres's Schur solvers, or ``best``: both, the faster one counts
BAL_LINEAR_SOLVERS = (*LINEAR_SOLVERS, "best")


@dataclass(frozen=True, eq=False)
class BalBenchmarkResult:
    """The BAL benchmark on one problem.

    path: the BAL file; problem: what was read from it; behind_camera: the observations of
    points behind their camera at the start (then Ceres is pyceres with a Python cost, not
    timed). ceres: Ceres's run per linear solver, in the order asked for.
    """

    path: Path
    problem: SfmProblem
    behind_camera: int
    ceres: tuple[CeresBalRun, ...]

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

    def lines(self) -> list[str]:
        """The printed lines: the problem, then Ceres's runs, ``ceres_final_cost: X`` last."""
        return self._problem_lines() + self._ceres_lines()


def run_bal_benchmark(path: str | os.PathLike[str], repeat: int = 1, *,
                      linear_solver: str = "best") -> BalBenchmarkResult:
    """Read the BAL file ``path`` and solve it with Ceres (``ceres_bal.solve_bal``), best of
    ``repeat`` solves per linear solver (``dense_schur``, ``sparse_schur`` or ``best``: both)."""
    if linear_solver not in BAL_LINEAR_SOLVERS:
        raise CeresBalError(f"linear_solver {linear_solver!r}: expected one of {', '.join(BAL_LINEAR_SOLVERS)}")
    problem = read_bal(path)
    solvers = LINEAR_SOLVERS if linear_solver == "best" else (linear_solver,)
    ceres = tuple(solve_bal(problem, linear_solver=name, repeat=repeat) for name in solvers)
    return BalBenchmarkResult(Path(path), problem, int(behind_camera(problem).sum()), ceres)
