"""ba against COLMAP's bundle adjuster (pycolmap): on synthetic aerial blocks and on DBAT's
Roma block with self-calibration.

``run_benchmark`` generates the block in memory (``ba.studies.synth``), runs ``ba.adjust``
and pycolmap's Ceres bundle adjuster from the same start in one process, timing each, and
compares the two solutions; ``scripts/benchmark.py`` parses the arguments and prints the
result's lines.

The setup both solvers run identically:

* the block: ``generate_aerial`` with the default camera (no distortion), control on the
  perimeter, the observed block's perturbed approximate exterior orientation (5 m, 1°) and tie
  coordinates (2 m) as the start, image noise 0.5 px;
* control: pycolmap's adjuster has no weighted point priors, so the control points are held
  fixed in both: generated with σ = 0 (their surveyed coordinates are then the true ones), a
  constant point3D in COLMAP, a fixed control point in ``ba`` (its prior at 1e-7 m); the datum
  is by control in both (COLMAP's own gauge fixing is off). Check points are free points in
  both;
* the same model: pinhole cameras held constant, every observation with the same σ, no
  robust loss; COLMAP's residuals are pixels, ``ba``'s pixels / σ, the same minimum;
* both converged tightly: ``ba`` at its default tolerance, pycolmap at a function, gradient
  and parameter tolerance of 1e-12 and at most 200 iterations.

Timing: ``ba``'s solve is ``AdjustmentResult.seconds["solve"]`` (the Levenberg-Marquardt loop
from the built graph to the adjusted values), numba's kernels warmed up first; its graph
building (``prepare`` + ``graph``) is reported apart. pycolmap's solve is
``adjuster.solve()``; building the reconstruction and setting up the adjuster (the Ceres
problem) are reported apart. Neither building time is in the ratio. Each solver's peak memory
is measured in a fresh subprocess: the peak resident set size during the run (model building
and solve) above the resident set size before it, with the block already in memory (Linux:
``/proc/self/clear_refs`` resets the peak).

``run_roma_benchmark`` times a real block with self-calibration: DBAT's Roma block
(``datasets/roma``, 60 images, 90561 marks, Canon EOS 5D Mark II), c, x0, y0, K1, K2 estimated,
DBAT's datum of the block (image 1's exterior orientation and image 19's Y0 held). Both
solvers start from the block's approximate exterior orientation and the forward intersection
``ba.adjust`` starts from (``ba.adjustment.run.prepare``); pycolmap from the block's start
camera fitted into COLMAP's ``OPENCV`` model (``ba.block.io.colmap.colmap_camera_fit``: the
form conversion of ``ba.geometry.camera``, without k3), refining focal lengths, principal
point and k1, k2, p1, p2, with image 1's pose constant and COLMAP's ``TWO_CAMS_FROM_WORLD``
gauge holding one translation component of image 19 for the scale (COLMAP cannot hold one
object coordinate of a centre). The distortion models differ (a correction of measured
coordinates against a distortion of ideal ones, 5 against 8 intrinsics), so the solutions are
not the same: this is a reference of speed; the centres are compared after a similarity fit
(the datums differ too).

The package, one idea per module (the public names are imported from
``ba.studies.benchmark`` itself, each loaded on first use, so that the memory measurement's
child process imports no more than its solver needs):

* ``blocks``: the synthetic blocks and their counts; ``roma_block``: the Roma block, the start
  both solvers take on it, its counts and DBAT's σ0;
* ``solver_run``: ``SolverRun`` and the best of repeated runs; ``rms``: the RMS of a solution
  by ``ba``'s collinearity equations;
* ``ba_runs``, ``colmap_runs``: each solver's runs on both blocks;
* ``differences``: how far apart two solutions are;
* ``synthetic``, ``synthetic_result``: the synthetic benchmark and its result and lines;
  ``roma``, ``roma_result``: the Roma benchmark and its result and lines; ``printed``: the
  pieces of lines both print;
* ``ceres_bal``: Ceres's solution of a BAL problem in BAL's own model (pycolmap's adjuster,
  or pyceres where points lie behind a camera); ``bal``: the BAL benchmark and its lines;
* ``memory``: the peak memory in fresh subprocesses; ``scaling``: the time per iteration
  against the number of observations.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ba.studies.benchmark.ba_runs import BA_SOLVERS, ba_options, run_ba, run_roma_ba
    from ba.studies.benchmark.bal import BAL_LINEAR_SOLVERS, BalBenchmarkResult, run_bal_benchmark
    from ba.studies.benchmark.blocks import BLOCK_SIZES, benchmark_block
    from ba.studies.benchmark.colmap_runs import run_colmap, run_roma_colmap
    from ba.studies.benchmark.differences import CENTER_TOLERANCE_M, compare_solutions, similarity_differences
    from ba.studies.benchmark.memory import BenchmarkError, measure_memory, measure_roma_memory
    from ba.studies.benchmark.rms import measured_rms_px, reprojection_rms_px
    from ba.studies.benchmark.roma import run_roma_benchmark
    from ba.studies.benchmark.roma_block import ROMA_DIR, roma_start
    from ba.studies.benchmark.roma_result import RomaBenchmarkResult
    from ba.studies.benchmark.scaling import SCALING_SIZES, ScalingResult, iteration_scaling
    from ba.studies.benchmark.solver_run import SolverRun
    from ba.studies.benchmark.synthetic import OneSolverResult, run_benchmark, run_one
    from ba.studies.benchmark.synthetic_result import BenchmarkResult

#: public name -> the module of the package that defines it
_MODULE_OF = {
    **dict.fromkeys(("BA_SOLVERS", "ba_options", "run_ba", "run_roma_ba"), "ba_runs"),
    **dict.fromkeys(("BAL_LINEAR_SOLVERS", "BalBenchmarkResult", "run_bal_benchmark"), "bal"),
    **dict.fromkeys(("BLOCK_SIZES", "benchmark_block"), "blocks"),
    **dict.fromkeys(("run_colmap", "run_roma_colmap"), "colmap_runs"),
    **dict.fromkeys(("CENTER_TOLERANCE_M", "compare_solutions", "similarity_differences"), "differences"),
    **dict.fromkeys(("BenchmarkError", "measure_memory", "measure_roma_memory"), "memory"),
    **dict.fromkeys(("measured_rms_px", "reprojection_rms_px"), "rms"),
    "run_roma_benchmark": "roma",
    **dict.fromkeys(("ROMA_DIR", "roma_start"), "roma_block"),
    "RomaBenchmarkResult": "roma_result",
    **dict.fromkeys(("SCALING_SIZES", "ScalingResult", "iteration_scaling"), "scaling"),
    "SolverRun": "solver_run",
    **dict.fromkeys(("OneSolverResult", "run_benchmark", "run_one"), "synthetic"),
    "BenchmarkResult": "synthetic_result",
}

__all__ = [
    "BAL_LINEAR_SOLVERS",
    "BA_SOLVERS",
    "BLOCK_SIZES",
    "BalBenchmarkResult",
    "BenchmarkError",
    "BenchmarkResult",
    "CENTER_TOLERANCE_M",
    "OneSolverResult",
    "ROMA_DIR",
    "RomaBenchmarkResult",
    "SCALING_SIZES",
    "ScalingResult",
    "SolverRun",
    "ba_options",
    "benchmark_block",
    "compare_solutions",
    "iteration_scaling",
    "measure_memory",
    "measure_roma_memory",
    "measured_rms_px",
    "reprojection_rms_px",
    "roma_start",
    "run_ba",
    "run_bal_benchmark",
    "run_benchmark",
    "run_colmap",
    "run_one",
    "run_roma_ba",
    "run_roma_benchmark",
    "run_roma_colmap",
    "similarity_differences",
]


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'ba.studies.benchmark' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"ba.studies.benchmark.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_MODULE_OF))
