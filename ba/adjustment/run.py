"""``adjust``: a block, adjusted, from the checks before solving to the typed result.

The phases, each a module of its own: the checks (``checks``), the start values (``start``),
the problem with its datum (``problem``, ``datum``), the Levenberg-Marquardt loop on the bulk
or gtsam backend (``loop``, ``solve``), the rank of a self-calibration, σ0 and the covariances
(``statistics``), and the result (``results``).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ba.adjustment.chart import singular_images, singular_reason, threshold_rad
from ba.adjustment.checks import block_problems
from ba.adjustment.datum import free_network_start, inner_datum, minimal_constraints
from ba.adjustment.diagnosis import run_findings
from ba.adjustment.errors import AdjustmentError
from ba.adjustment.loop import Backend, IterationRecord, LoopResult, levenberg_marquardt
from ba.adjustment.options import AdjustOptions, options_with
from ba.adjustment.plausibility import start_findings
from ba.adjustment.problem import Problem, State, build_problem, default_priors
from ba.adjustment.results.assemble import Outcome, assemble, reported_parameterisation
from ba.adjustment.results.types import AdjustmentResult
from ba.adjustment.robust_start import gross_marks, robust_start
from ba.adjustment.solve import backend_for, solve
from ba.adjustment.start import start_values
from ba.adjustment.statistics.counts import counts, residuals
from ba.adjustment.statistics.covariance import covariances, no_covariances
from ba.adjustment.statistics.rank import rank_analysis
from ba.adjustment.statistics.reliability import reliability_of
from ba.adjustment.statistics.solution import AtSolution
from ba.block.model import Block
from ba.block.validation import check_block
from ba.conventions import rotation as rot

if TYPE_CHECKING:
    from ba.adjustment.backends.bulk.normal import BulkMarks
    from ba.adjustment.snooping import Snooping

__all__ = ["adjust", "prepare", "finish", "peak_memory_mb"]


def peak_memory_mb() -> float:
    """The process's peak resident set size so far, MB (NaN where the platform has no getrusage)."""
    try:
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0  # bytes on macOS, KiB on Linux
    except (ImportError, OSError):  # pragma: no cover
        return float("nan")


def _log(options: AdjustOptions):
    def log(rec: IterationRecord) -> None:
        if options.progress:
            print(f"  iteration {rec.iteration:3d}: cost {rec.cost:.10g}  step {rec.step:.3g}  λ {rec.lam:.3g}  "
                  f"({rec.seconds:.2f} s, peak memory {peak_memory_mb():.0f} MB)", file=sys.stderr)

    return log


def prepare(block: Block, options: AdjustOptions) -> tuple[Problem, State]:
    """The problem of adjusting ``block`` and the state it starts from: the start values, the
    priors (with a free network's minimal constraints, and the start that agrees with them)."""
    start = start_values(block)
    priors = default_priors(block, options, start.centers, start.points)
    free = options.datum in ("minimal", "inner")
    if free:
        priors = minimal_constraints(priors, start.centers, start.M)
    try:
        problem, state = build_problem(block, options, start.centers, start.M, start.points, start.info, priors=priors)
    except ValueError as exc:  # the sensors' or the self-calibration's set-up, in words
        raise AdjustmentError(str(exc)) from None
    if free:
        state = free_network_start(problem, state)
    return problem, state


def _diagnose_singular(problem: Problem, state: State) -> tuple[list[int], str]:
    """Which images are at or near the singularity of the chart at the solution, and why.

    The run in the chart stopped at a rank defect; where it stopped depends on the start. The
    solution itself is found in the singularity-free chart (the manifold), from there, and the
    images within the threshold of the singularity there are the ones reported."""
    assert problem.chart is not None
    manifold = replace(problem, chart=None)
    _, backend = solve(manifold, state.with_(params=np.zeros((len(state.M), 0))))
    M = backend.state.M
    near, _ = singular_images(problem.chart, M, threshold_rad(problem.options.singular_threshold_gon))
    names = [str(problem.block.images.id[i]) for i in near]
    return near, singular_reason(problem.chart, names, M[near], at="the solution")


def _reported_near_singularity(problem: Problem, state: State, par_out: rot.Parameterisation) -> list[str]:
    """A manifold run reported in a sequence: the images whose reported angles are near its singularity."""
    if problem.chart is not None or par_out.kind == "quaternion":
        return []
    near = np.flatnonzero(rot.singularity_distance(state.M, par_out) < threshold_rad(problem.options.singular_threshold_gon))
    if not len(near):
        return []
    return [f"the angles of {len(near)} image(s) ({', '.join(problem.block.images.id[near][:10])}) are reported in "
            f"{par_out}, at or near its singularity: only the sum or difference of the first and third angle is meaningful there"]


def finish(problem: Problem, state: State, loop: LoopResult, graph, seconds: dict,
           added: tuple[int, float] = (0, 0.0), marks: BulkMarks | None = None,
           notes: tuple[str, ...] = (), start: State | None = None, snooping: Snooping | None = None) -> AdjustmentResult:
    """The rank, σ0, the covariances and the result of ``problem`` solved at ``state``
    (``loop``: how the iteration ended; ``graph``: (the gtsam graph context, its values) on the
    gtsam path, else None; ``added``: the dimension and the vᵀPv of factors added to the graph
    by a user, ``ba.adjustment.graph``; ``marks``: the bulk solver's structure of the marks,
    where the run has one; ``notes``: what the checks before the solve found, for the
    warnings; ``start``: where the run started, for the diagnosis of a run that ended badly)."""
    converged, reason, singular = loop.converged, loop.reason, list(loop.singular)
    if singular:
        singular, reason = _diagnose_singular(problem, state)
    opts = problem.options
    if opts.datum == "inner" and (opts.covariance == "none" or not converged):
        state, _ = inner_datum(problem, state)  # (otherwise the covariances do it, after the S-transformation)
    t0 = time.perf_counter()
    at = AtSolution(problem, state, marks)
    rank = rank_analysis(problem, at)
    if rank is not None and rank.defect:
        converged, reason = False, rank.reason()
    if rank is not None:
        seconds["rank"] = time.perf_counter() - t0
    tally = counts(problem)
    if added[0]:
        tally.observations["added factors"] = added[0]
    res_px, vtpv = residuals(problem, state)
    vtpv += added[1]
    redundancy = tally.redundancy
    sigma0 = math.sqrt(vtpv / redundancy) if redundancy > 0 else float("nan")
    par_out = reported_parameterisation(problem)
    reliability = None
    if converged and opts.covariance != "none":  # (before the covariances: its state is the solver's datum's)
        with np.errstate(all="ignore"):
            reliability = reliability_of(problem, state, at, res_px, vtpv, redundancy, sigma0, snooping)
        if reliability is not None:
            seconds["reliability"] = reliability.seconds
    if converged:
        if opts.progress and opts.covariance != "none":
            print(f"  covariances ({opts.covariance})", file=sys.stderr)
        with np.errstate(all="ignore"):
            covs, state = covariances(problem, state, at, sigma0, par_out, graph)
    else:
        covs = no_covariances(problem, par_out.size)
    seconds["covariance"] = covs.seconds
    warnings = list(notes) + ([reason] if not converged else []) + _reported_near_singularity(problem, state, par_out)
    failed = reliability.warning(problem.block.images.id[problem.marks.image], problem.block.points.id[problem.marks.point]) \
        if reliability is not None else None
    if failed:
        warnings.insert(0, failed)  # first: the run's statistics do not hold
    if start is not None:
        warnings += run_findings(problem, start, state, converged, reason, sigma0, res_px)
    outcome = Outcome(converged, reason, loop.iterations, tuple(loop.history), tuple(singular), sigma0, redundancy,
                      tally.observations, tally.unknowns, res_px, covs, rank, tuple(warnings), seconds, reliability)
    return assemble(problem, state, outcome, peak_memory_mb=peak_memory_mb(), par_out=par_out)


def checked_options(block: Block, options: AdjustOptions | None, changes: dict) -> AdjustOptions:
    """The options of a run of ``block``: ``options`` with the keyword ``changes`` applied and
    the solver the camera model needs (the OpenCV form is gtsam's Cal3DS2); raises
    ``BlockError`` for values the block reader would refuse (``ba.block.validation``: a block
    built or edited in Python is checked as a file is) and ``AdjustmentError`` for a block
    that no solver can adjust (``ba.adjustment.checks``)."""
    return _opened(block, options, changes)[0]


def _opened(block: Block, options: AdjustOptions | None, changes: dict) -> tuple[AdjustOptions, tuple[str, ...]]:
    """``checked_options`` and the block's warnings (marks just outside their image; a run
    that the camera model moves to another solver than the one asked for)."""
    if not isinstance(block, Block):
        raise AdjustmentError(f"block: expected a ba.Block (ba.read_block(folder)), got {type(block).__name__}")
    warnings = tuple(check_block(block, built=True))  # Block.__post_init__ checked how its arrays fit together
    asked = options_with(options, changes)
    opened = replace(asked, solver=asked.solver_for(block))
    if opened.solver != asked.solver:
        warnings += (f"camera model {opened.camera_model}: the self-calibration runs on the {opened.solver} path "
                     f"(gtsam's Cal3DS2), not the {asked.solver} solver",)
    problems = block_problems(block, opened)
    if problems:
        raise AdjustmentError("; ".join(problems))
    return opened, warnings


def adjust(block: Block, options: AdjustOptions | None = None, **changes) -> AdjustmentResult:
    """Adjust ``block`` as ``options`` say, with the keyword ``changes`` applied to them (the
    fields of ``AdjustOptions``: ``adjust(block, solver="gtsam")``, or
    ``adjust(block, options, max_iterations=1)``); an unknown keyword is refused.

    Raises ``AdjustmentError`` before any solving for a block that cannot be adjusted (no
    datum, an image with too few points, a point with one ray), naming what is wrong.
    """
    options, block_warnings = _opened(block, options, changes)
    t_start = time.perf_counter()
    with np.errstate(all="ignore"):  # a start beyond any coordinates is named by the findings
        problem, state = prepare(block, options)
    findings = start_findings(problem, state)
    if findings.errors:
        raise AdjustmentError("; ".join(findings.errors))
    t_prep = time.perf_counter()
    problem, backend, loop, notes, t_graph = _solve(problem, state, block_warnings + findings.warnings)
    snooping = None
    if options.snooping:
        if options.solver != "bulk" or problem.terms:
            raise AdjustmentError("data snooping runs on the bulk solver without IMU and GNSS observations for now")
        if loop.converged:
            from ba.adjustment.snooping import data_snooping  # (it loads the bulk solver)

            problem, backend, loop, snooping = data_snooping(problem, backend.state, _log(options))
    t_solve = time.perf_counter()
    from ba.adjustment.backends.bulk.solver import BulkBackend

    if isinstance(backend, BulkBackend):
        # the bulk solver's structure of the marks is part of its solve (as pycolmap's problem set-up is of its)
        seconds = {"prepare": t_prep - t_start, "graph": 0.0, "solve": t_solve - t_prep}
        return finish(problem, backend.state, loop, None, seconds, marks=backend.marks, notes=notes, start=state,
                      snooping=snooping)
    seconds = {"prepare": t_prep - t_start, "graph": t_graph, "solve": t_solve - t_prep - t_graph}
    return finish(problem, backend.state, loop, _graph_of(backend), seconds, notes=notes, start=state)


def _solve(problem: Problem, state: State,
           notes: tuple[str, ...]) -> tuple[Problem, Backend, LoopResult, tuple[str, ...], float]:
    """The iteration from ``state``, with the robust start where the first step finds gross
    marks (``ba.adjustment.robust_start``): the problem (its rejected marks marked), the
    backend at the end, how the iteration ended, the warnings and the seconds the first
    backend took to build."""
    options = problem.options
    redundancy = counts(problem).redundancy
    t0 = time.perf_counter()
    backend = backend_for(problem, state)  # the factor graph, or the bulk solver's structure of the marks
    t_graph = time.perf_counter() - t0
    gross: list[int] = []

    def test(reached: State) -> bool:
        gross.append(len(gross_marks(problem, reached)))
        return gross[-1] > 0

    robust = options.robust_start and options.robust == "none"
    loop = levenberg_marquardt(problem, backend, redundancy, _log(options), after_first=test if robust else None)
    if loop.stopped:
        restart = robust_start(problem, state, gross[-1], redundancy, _log(options))
        notes += restart.notes
        if len(restart.rejected):
            problem = replace(problem, marks=problem.marks.rejecting(restart.rejected))
            redundancy = counts(problem).redundancy
        backend = backend_for(problem, restart.state)
        loop = levenberg_marquardt(problem, backend, redundancy, _log(options))
    return problem, backend, loop, notes, t_graph


def _graph_of(backend):
    """(the gtsam graph, its values) of the gtsam backend."""
    return backend.graph, backend.values
