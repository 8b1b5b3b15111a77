"""The two shipped BAL problems, imported as blocks and adjusted by the bulk solver as a free
network with f, k1, k2 of every image unknown, reach Ceres's final costs (datasets/bal/
reference.json), the points that start behind their camera kept as Ceres keeps them."""

import json
from pathlib import Path

import pytest

import ba
from ba.adjustment import AdjustOptions
from ba.block.io import read_bal_block

BAL = Path(__file__).resolve().parents[2] / "datasets" / "bal"
REFERENCE = json.loads((BAL / "reference.json").read_text())["problems"]


@pytest.mark.parametrize("name", sorted(REFERENCE))
@pytest.mark.parametrize("datum", ["inner", "minimal"])
def test_bal_problems_reach_ceres_final_cost(name, datum):
    block = read_bal_block(BAL / name)
    result = ba.adjust(block, AdjustOptions(datum=datum, covariance="none"))
    ref = REFERENCE[name]
    cost = 0.5 * result.sigma0**2 * result.redundancy  # σ 1 px: ½ Σ r², Ceres's cost
    assert cost == pytest.approx(ref["final_cost"], rel=1e-9)
    n_unknowns = 9 * ref["cameras"] + 3 * ref["points"] - 7  # pose, f, k1, k2 per image; the points; the datum
    assert result.redundancy == 2 * ref["observations"] - n_unknowns
    assert not result.to_dict()["residuals"]["rejected"]  # nothing rejected, the marks behind their camera included


def test_marks_behind_their_camera_are_kept_and_named():
    block = read_bal_block(BAL / "problem-49-1800-pre-shrink.txt")
    result = ba.adjust(block, AdjustOptions(datum="inner", covariance="none"))
    (warning,) = [w for w in result.warnings if "behind their camera" in w]
    assert warning.startswith("31 mark(s) of points that start behind their camera (point 47 in image 0, ")
    assert ": kept, as Ceres keeps them in BAL's problems" in warning
