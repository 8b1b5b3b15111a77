"""The study of planted blunders (issue 15's must-show): on a shipped synthetic block, data
snooping finds every blunder of at least 1.5 times its minimal detectable size, removes at
most 0.5 % of the good marks, and σ0 returns to that of the block without blunders."""

from __future__ import annotations

from pathlib import Path

import ba
from ba.studies.blunders import blunder_study, plant_blunders

DATASETS = Path(__file__).resolve().parents[2] / "datasets"


def test_snooping_finds_the_detectable_blunders_of_a_shipped_block():
    block = ba.read_block(DATASETS / "synthetic-aerial-small")
    study = blunder_study(block, "synthetic-aerial-small", seeds=(1, 2))
    for run in study.runs:
        assert all(f for d, f in zip(run.detectable, run.found) if d)
        assert run.found[-1] and run.detectable[-1]  # the 50 σ blunder
        assert run.false_removed_clean <= 0.005 * run.marks and run.false_removed <= 0.005 * run.marks
        assert abs(run.sigma0_snooped - run.sigma0_clean) < 0.01 < run.sigma0_planted - run.sigma0_clean
    assert study.lines()[1].startswith("size (σ) | planted")
    moved = plant_blunders(block, [0, 5], [10.0, 20.0], seed=3)
    d = moved.observations.pixel_px - block.observations.pixel_px
    size_sigma = (d**2).sum(axis=1) ** 0.5 / block.observations.sigma_px
    assert abs(size_sigma[0] - 10) < 1e-9 and abs(size_sigma[5] - 20) < 1e-9 and size_sigma[1] == 0
