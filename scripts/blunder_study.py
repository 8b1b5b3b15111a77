"""Plant blunders in shipped blocks and see what data snooping finds (issue 15).

    python scripts/blunder_study.py                       # the synthetic aerial and facade blocks, seeds 1-3
    python scripts/blunder_study.py datasets/strasbourg --seeds 1 2 3 4 5

Per block: one blunder of each size (3, 5, 8, 12, 20, 50 σ) per seed in marks of points with
three or more rays, in a random direction; the table of sizes planted, detectable (at least
1.5 times the mark's minimal detectable blunder) and found by ``ba adjust --snooping``; the
good marks removed with and without the blunders; σ0 before and after. The logic is
``ba.studies.blunders``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import ba
from ba.studies.blunders import blunder_study

DEFAULT = ("datasets/synthetic-aerial-small", "datasets/synthetic-terrestrial-facade")


def main() -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("blocks", nargs="*", default=DEFAULT, help="block folders (default: two synthetic blocks)")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="the seeds (default 1 2 3)")
    args = p.parse_args()
    for folder in args.blocks:
        study = blunder_study(ba.read_block(folder), Path(folder).name, seeds=args.seeds)
        print("\n".join(study.lines()))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
