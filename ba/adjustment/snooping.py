"""Baarda's data snooping (issue 15): after the adjustment, the mark of largest 2-D test value
above its critical value at α0 (``ba.adjustment.statistics.reliability``) is removed (its σ
made nil, as the robust start rejects a mark: ``REJECTED_SIGMA_PX``) and the block readjusted
from the current solution, one mark at a time, until no mark is above the critical value or
``snooping_max`` marks are removed. A mark whose removal would leave its point with one ray,
or its image with fewer than ``MIN_MARKS_PER_IMAGE`` marks, is flagged instead of removed."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ba.adjustment.loop import Backend, LoopResult, levenberg_marquardt
from ba.adjustment.problem import Problem, State
from ba.adjustment.solve import backend_for
from ba.adjustment.statistics.counts import counts, residuals
from ba.adjustment.statistics.reliability import MarkTests, reliability_of
from ba.adjustment.statistics.solution import AtSolution

__all__ = ["MIN_MARKS_PER_IMAGE", "Removal", "Snooping", "data_snooping"]

#: the fewest marks an image keeps (a resection's three points, and one to test them)
MIN_MARKS_PER_IMAGE = 4


@dataclass(frozen=True)
class Removal:
    """A mark data snooping removed (or, ``removed`` False, flagged: its removal would leave
    its point or image undetermined): its row in the block's observations, its 2-D test value
    and w (u, v) when it was the largest, and the round it was found in (1, 2, ...)."""

    mark: int
    t2: float
    w: tuple[float, float]
    round: int
    removed: bool


@dataclass(frozen=True)
class Snooping:
    """The removals and flags in their order, and whether the cap stopped it."""

    removals: tuple[Removal, ...]
    capped: bool

    def removed_rows(self) -> np.ndarray:
        return np.array([r.mark for r in self.removals if r.removed], dtype=np.int64)


def _removable(problem: Problem, k: int) -> bool:
    """Whether mark k can go: its point keeps two rays and its image enough marks."""
    m = problem.marks
    kept = ~m.rejected()
    kept[k] = False
    rays = np.count_nonzero(kept & (m.point == m.point[k]))
    marks = np.count_nonzero(kept & (m.image == m.image[k]))
    return bool(rays >= 2 and marks >= MIN_MARKS_PER_IMAGE)


def _tests(problem: Problem, state: State) -> MarkTests | None:
    """The marks' tests at the solution ``state``, as the run's report makes them (None where
    the system is singular there)."""
    res_px, vtpv = residuals(problem, state)
    r = counts(problem).redundancy
    found = reliability_of(problem, state, AtSolution(problem, state), res_px, vtpv, r, math.sqrt(vtpv / r))
    return None if found is None else found.marks


def data_snooping(problem: Problem, state: State, log: Callable) -> tuple[Problem, Backend, LoopResult, Snooping]:
    """The snooping of ``problem`` from ``state`` (module docstring): the problem with the
    removed marks rejected, the backend and loop result of its last adjustment, and what was
    removed or flagged."""
    opts = problem.options
    cap = opts.snooping_max if opts.snooping_max is not None else max(1, math.ceil(0.01 * len(problem.marks)))
    removals: list[Removal] = []
    flagged: list[int] = []
    backend: Backend = backend_for(problem, state)
    loop = levenberg_marquardt(problem, backend, counts(problem).redundancy, log)
    while True:
        tests = _tests(problem, backend.state)
        if tests is None:
            return problem, backend, loop, Snooping(tuple(removals), False)
        t2 = np.where(np.isfinite(tests.t2), tests.t2, -np.inf)
        t2[flagged] = -np.inf
        k = int(np.argmax(t2))
        if not t2[k] > tests.t2_critical:
            return problem, backend, loop, Snooping(tuple(removals), False)
        removable = _removable(problem, k)
        if removable and sum(r.removed for r in removals) >= cap:
            return problem, backend, loop, Snooping(tuple(removals), True)
        removals.append(Removal(k, float(tests.t2[k]), (float(tests.w[k, 0]), float(tests.w[k, 1])),
                                1 + sum(r.removed for r in removals), removable))
        if not removable:
            flagged.append(k)
            continue
        problem = replace(problem, marks=problem.marks.rejecting(np.array([k])))
        backend = backend_for(problem, backend.state)
        loop = levenberg_marquardt(problem, backend, counts(problem).redundancy, log)
