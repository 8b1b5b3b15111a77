"""``ba adjust --snooping``: a planted blunder removed and listed in outliers.csv, and the
options of the tests refused where they are no probabilities (issue 15)."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from ba.block.io.blockfile import write_block
from ba.cli.main import main

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "adjustment"))
from opencv_scene import opencv_scene  # noqa: E402  (the engine tests' synthetic scene)


def _blunder_block(folder: Path):
    """Write the synthetic scene with its true cameras, marks of noise σ 0.5 px and mark 100
    moved by 25 σ into ``folder``; its observations."""
    _, truth = opencv_scene(estimate=())
    obs = truth.observations
    marks = obs.pixel_px + np.random.default_rng(8).normal(scale=0.5, size=obs.pixel_px.shape)
    marks[100, 1] += 25 * 0.5
    write_block(truth.replace(observations=type(obs).build(obs.image, obs.point, marks, 0.5)), folder)
    return obs


def test_snooping_removes_a_planted_blunder_and_lists_it(tmp_path, capsys):
    obs = _blunder_block(tmp_path / "blk")
    out = tmp_path / "report"
    assert main(["adjust", str(tmp_path / "blk"), "--out", str(out), "--datum", "minimal", "--snooping", "--quiet"]) == 0
    rows = list(csv.DictReader((out / "outliers.csv").open(encoding="utf-8")))
    assert (rows[0]["image"], rows[0]["point"], rows[0]["removed"]) == (f"img{obs.image[100]}", f"p{obs.point[100]}", "yes")
    assert float(rows[0]["t2"]) > 100
    capsys.readouterr()
    assert main(["adjust", str(tmp_path / "blk"), "--out", str(tmp_path / "r2"), "--alpha", "1.5"]) == 2
    assert "--alpha: expected a probability between 0 and 1, got 1.5" in capsys.readouterr().err


def test_a_robust_loss_reports_its_final_weights(tmp_path):
    """Huber's loss down-weights the planted blunder: report.json's robust lists it first with
    its weight k / |v/σ|, residuals.csv has every mark's weight, and the σ0 of the marks kept at
    full weight is that of the noise."""
    import json

    obs = _blunder_block(tmp_path / "blk")
    out = tmp_path / "report"
    assert main(["adjust", str(tmp_path / "blk"), "--out", str(out), "--datum", "minimal", "--robust", "huber",
                 "--quiet"]) == 0
    robust = json.loads((out / "report.json").read_text(encoding="utf-8"))["robust"]
    assert robust["loss"] == "huber" and robust["down_weighted"] >= 1
    first = robust["marks"][0]
    assert (first["image"], first["point"]) == (f"img{obs.image[100]}", f"p{obs.point[100]}") and first["weight"] < 0.2
    rows = {(r["image"], r["point"]): r for r in csv.DictReader((out / "residuals.csv").open(encoding="utf-8"))}
    r = rows[(first["image"], first["point"])]
    length = float(r["residual_px"]) / float(r["sigma_px"])
    assert abs(float(r["weight"]) - 3.0 / length) < 1e-12  # Huber's weight k / |v/σ|, k = 3
    assert abs(robust["sigma0_full_weight"] - 1.0) < 0.05
