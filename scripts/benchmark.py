"""ba against pycolmap's bundle adjuster on the same synthetic aerial block.

    python scripts/benchmark.py --images 100
    python scripts/benchmark.py --images 400 --repeat 3 --rotation omega-phi-kappa
    python scripts/benchmark.py --images 100 --solver ba      # one solver alone, with its peak memory
    python scripts/benchmark.py --roma                        # DBAT's Roma block, self-calibrating
    python scripts/benchmark.py --bal problem-21-11315-pre.txt --repeat 3   # Ceres on a BAL problem

The last line is ``ratio_to_pycolmap: R``, R = ba's solve time / pycolmap's solve time (with
``--roma``: ``roma_ratio_to_pycolmap: R``; with ``--bal``: Ceres's ``ceres_<solver>_seconds: X``
and ``ceres_final_cost: X``). What is run and how it is timed:
``ba.studies.benchmark`` (the logic lives there; this script parses, calls one function per
mode and prints the lines of its result).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ba.errors import BaError
from ba.studies.benchmark import (
    BA_SOLVERS,
    BAL_LINEAR_SOLVERS,
    BLOCK_SIZES,
    iteration_scaling,
    run_bal_benchmark,
    run_benchmark,
    run_one,
    run_roma_benchmark,
)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--images", type=int, default=100, choices=sorted(BLOCK_SIZES),
                   help="block size: 20 (2 x 10, 4,000 tie points), 100 (5 x 20, 20,000), 400 (10 x 40, 100,000)")
    p.add_argument("--rotation", default="manifold",
                   help="ba's rotation parameterisation (default manifold); another one is run beside the manifold "
                        "and its time ratio to it printed")
    p.add_argument("--seed", type=int, default=1, help="seed of the synthetic block (default 1)")
    p.add_argument("--repeat", type=int, default=1, help="runs of each solver, interleaved; the best is taken")
    p.add_argument("--colmap-threads", type=int, default=-1,
                   help="Ceres threads (-1, COLMAP's default: all cores above 50,000 residuals)")
    p.add_argument("--no-memory", action="store_true", help="skip the peak-memory runs (one subprocess per solver)")
    p.add_argument("--solver", choices=("ba", "colmap"),
                   help="run one solver alone in this process and print its figures and peak memory")
    p.add_argument("--path", choices=BA_SOLVERS, default="bulk",
                   help="ba's solver: the bulk solver (default) or gtsam's own elimination of the same graph")
    p.add_argument("--scaling", action="store_true",
                   help="measure ba's time per iteration from 5,000 to 340,000 observations and print the exponent")
    p.add_argument("--roma", action="store_true",
                   help="DBAT's Roma block (60 images, 90,561 marks) with self-calibration: ba (c, x0, y0, K1, K2) "
                        "against pycolmap with an OPENCV camera, from the same start; a reference of speed")
    p.add_argument("--roma-dir", default=None, help="the Roma block's directory (default datasets/roma)")
    p.add_argument("--roma-camera", choices=("OPENCV", "RADIAL"), default="OPENCV",
                   help="pycolmap's camera model with --roma: OPENCV (fx, fy, cx, cy, k1, k2, p1, p2; default) or "
                        "RADIAL (f, cx, cy, k1, k2: as many intrinsics as ba estimates)")
    p.add_argument("--bal", metavar="FILE", default=None,
                   help="a BAL problem (problem-N-M-pre.txt): Ceres in BAL's own model, single-threaded (pycolmap's "
                        "adjuster; pyceres where points lie behind a camera)")
    p.add_argument("--linear-solver", choices=BAL_LINEAR_SOLVERS, default="best",
                   help="Ceres's linear solver with --bal (default best: both, the faster counts)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    p = _parser()
    args = p.parse_args(argv)
    if args.repeat < 1 and not args.scaling:
        p.error("--repeat: expected at least 1")
    if args.bal:
        try:
            lines = run_bal_benchmark(args.bal, args.repeat, linear_solver=args.linear_solver).lines()
        except BaError as exc:  # a file that cannot be read, a missing pyceres: said, not a traceback
            p.exit(2, f"{p.prog}: error: {exc}\n")
    elif args.roma:
        lines = run_roma_benchmark(args.roma_dir, args.repeat, memory=not args.no_memory, model=args.roma_camera,
                                   colmap_threads=args.colmap_threads, ba_solver=args.path).lines()
    elif args.scaling:
        lines = iteration_scaling(args.seed, args.rotation, ba_solver=args.path).lines()
    elif args.solver:
        lines = run_one(args.solver, args.images, args.rotation, args.seed, args.repeat,
                        colmap_threads=args.colmap_threads, ba_solver=args.path).lines()
    else:
        lines = run_benchmark(args.images, args.rotation, args.seed, args.repeat, memory=not args.no_memory,
                              colmap_threads=args.colmap_threads, ba_solver=args.path).lines()
    for line in lines:
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
