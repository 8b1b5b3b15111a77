"""Ceres on the shared BAL problems (ba.studies.benchmark.ceres_bal): the costs of
../shared/data/bal/reference.json reproduced, pycolmap's refusal of points behind a camera,
BAL's numpy cost and its Jacobians, and the --bal mode of scripts/benchmark.py."""

from __future__ import annotations

import io
import json
import os
import runpy
import sys
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pycolmap", reason="the BAL benchmark runs Ceres through pycolmap")
pytest.importorskip("pyceres", reason="the BAL benchmark needs pyceres (pip install 'ba[benchmark]')")

from ba.block.io.sfm import SfmProblem, read_bal  # noqa: E402
from ba.studies.benchmark.ceres_bal import (  # noqa: E402
    BehindCameraError,
    CeresBalError,
    bal_cost,
    behind_camera,
    snavely_jacobians,
    solve_bal,
    solve_bal_pyceres,
    solve_bal_pycolmap,
)

ROOT = Path(__file__).resolve().parents[2]
# the two problems shipped in datasets/bal (as tests/block/test_sfm_io.py); BA_BAL_DATA points elsewhere
BAL = Path(os.environ.get("BA_BAL_DATA", ROOT / "datasets" / "bal"))
TRAFALGAR = BAL / "problem-21-11315-pre.txt"
LADYBUG = BAL / "problem-49-1800-pre-shrink.txt"
pytestmark = pytest.mark.skipif(not (BAL / "reference.json").is_file(), reason=f"{BAL} not present")


def _reference(path: Path) -> dict:
    return json.loads((BAL / "reference.json").read_text())["problems"][path.name]


@pytest.fixture(scope="module")
def trafalgar() -> SfmProblem:
    return read_bal(TRAFALGAR)


@pytest.fixture(scope="module")
def ladybug() -> SfmProblem:
    return read_bal(LADYBUG)


@pytest.mark.parametrize("linear_solver", ["dense_schur", "sparse_schur"])
def test_pycolmap_reproduces_the_trafalgar_reference(trafalgar, linear_solver):
    ref = _reference(TRAFALGAR)
    run = solve_bal_pycolmap(trafalgar, linear_solver=linear_solver)
    assert run.path == "pycolmap" and run.threads == 1 and run.linear_solver == linear_solver.upper()
    assert run.termination == "CONVERGENCE" and run.timing_reference
    assert run.initial_cost == pytest.approx(ref["initial_cost"], rel=1e-10)
    assert run.final_cost == pytest.approx(ref["final_cost"], rel=1e-8)
    assert run.iterations == ref["iterations"]
    # the solution read back in BAL's conventions has the cost Ceres reports, by numpy
    assert bal_cost(run.solution) == pytest.approx(run.final_cost, rel=1e-10)
    assert not behind_camera(run.solution).any()


def test_pycolmap_refuses_the_ladybug_subset_with_the_count(ladybug):
    assert int(behind_camera(ladybug).sum()) == _reference(LADYBUG)["observations_behind_camera_at_start"] == 31
    with pytest.raises(BehindCameraError, match=r"^31 observations of points behind their camera at the start"):
        solve_bal_pycolmap(ladybug)


def test_pyceres_reproduces_the_ladybug_reference(ladybug):
    ref = _reference(LADYBUG)
    run = solve_bal(ladybug, linear_solver="sparse_schur")  # points behind a camera: pyceres
    assert run.path == "pyceres" and not run.timing_reference and run.threads == 1
    assert run.linear_solver == "SPARSE_SCHUR" and run.termination == "CONVERGENCE"
    assert run.initial_cost == pytest.approx(ref["initial_cost"], rel=1e-10)
    assert run.final_cost == pytest.approx(ref["final_cost"], rel=1e-8)
    assert run.iterations == ref["iterations"]
    assert bal_cost(run.solution) == pytest.approx(run.final_cost, rel=1e-10)


def test_numpy_cost_is_the_references_initial_cost(trafalgar, ladybug):
    assert bal_cost(trafalgar) == pytest.approx(_reference(TRAFALGAR)["initial_cost"], rel=1e-10)
    assert bal_cost(ladybug) == pytest.approx(_reference(LADYBUG)["initial_cost"], rel=1e-10)


def test_snavely_jacobians_against_central_differences():
    rng = np.random.default_rng(7)
    n = 4
    r, t = rng.normal(0, 0.6, (n, 3)), rng.normal(0, 1, (n, 3)) + [0, 0, -6]
    camera = np.column_stack([rng.uniform(400, 600, n), rng.normal(0, 0.1, n), rng.normal(0, 0.05, n)])
    X = rng.normal(0, 1, 3)
    _, d_camera, d_point = snavely_jacobians(r, t, camera, X)
    blocks = np.hstack([r, t, camera])

    def predicted(blocks_: np.ndarray, X_: np.ndarray) -> np.ndarray:
        return snavely_jacobians(blocks_[:, 0:3], blocks_[:, 3:6], blocks_[:, 6:9], X_)[0]

    h = 1e-6
    for k in range(9):
        step = np.zeros_like(blocks)
        step[:, k] = h * max(1.0, float(np.abs(blocks[:, k]).max()))
        numeric = (predicted(blocks + step, X) - predicted(blocks - step, X)) / (2 * step[:, k:k + 1])
        np.testing.assert_allclose(d_camera[:, :, k], numeric, rtol=1e-6, atol=1e-6 * 600)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        numeric = (predicted(blocks, X + e) - predicted(blocks, X - e)) / (2 * h)
        np.testing.assert_allclose(d_point[:, :, k], numeric, rtol=1e-6, atol=1e-6 * 600)


def _small(problem: SfmProblem, cameras: int) -> SfmProblem:
    """The observations of the first ``cameras`` cameras of ``problem``, points seen twice or more."""
    keep = problem.observation_camera < cameras
    counts = np.bincount(problem.observation_point[keep], minlength=problem.point_count)
    keep &= counts[problem.observation_point] >= 2
    points, point_index = np.unique(problem.observation_point[keep], return_inverse=True)
    return SfmProblem(problem.rotation_vector_camera_from_world[:cameras], problem.translation_camera_from_world[:cameras],
                      problem.focal_px[:cameras], problem.k1[:cameras], problem.k2[:cameras],
                      problem.points_in_world[points], problem.observation_camera[keep], point_index,
                      problem.observation_xy_px[keep])


def test_both_paths_reach_the_same_cost_where_both_apply(trafalgar):
    """BAL's Python cost through pyceres and COLMAP's C++ cost reach the same minimum (a
    subset of Trafalgar, no point behind a camera), each's solution costs what it reports."""
    small = _small(trafalgar, 3)
    colmap = solve_bal_pycolmap(small)
    ceres = solve_bal_pyceres(small)
    assert ceres.initial_cost == pytest.approx(colmap.initial_cost, rel=1e-10)
    assert ceres.final_cost == pytest.approx(colmap.final_cost, rel=1e-8)
    assert colmap.final_cost < 0.1 * colmap.initial_cost


def test_solution_is_the_problem_with_the_adjusted_values(trafalgar):
    small = _small(trafalgar, 3)
    run = solve_bal_pycolmap(small)
    s = run.solution
    np.testing.assert_array_equal(s.observation_xy_px, small.observation_xy_px)
    np.testing.assert_array_equal(s.observation_camera, small.observation_camera)
    assert not np.allclose(s.points_in_world, small.points_in_world)
    with pytest.raises(ValueError):
        s.focal_px[0] = 1.0


def test_unknown_linear_solver_is_refused(trafalgar):
    with pytest.raises(CeresBalError, match="linear_solver 'cholesky': expected one of dense_schur, sparse_schur"):
        solve_bal_pycolmap(trafalgar, linear_solver="cholesky")


def _script(*argv: str) -> str:
    out = io.StringIO()
    old = sys.argv
    sys.argv = ["benchmark.py", *argv]
    try:
        with redirect_stdout(out), pytest.raises(SystemExit) as stop:
            runpy.run_path(str(ROOT / "scripts" / "benchmark.py"), run_name="__main__")
    finally:
        sys.argv = old
    assert stop.value.code == 0
    return out.getvalue()


def test_script_prints_the_ceres_and_ba_lines(tmp_path):
    small = tmp_path / "small.txt"
    from ba.block.io.sfm import write_bal

    write_bal(_small(read_bal(TRAFALGAR), 3), small)
    lines = _script("--bal", str(small), "--linear-solver", "best").splitlines()
    keys = [line.split(":")[0] for line in lines if ": " in line and " " not in line.split(":")[0]]
    assert keys == ["ceres_dense_schur_seconds", "ceres_sparse_schur_seconds", "ceres_final_cost", "ba_adjust_seconds",
                    "ba_final_cost", "ba_cost_relative_to_ceres", "bal_ratio_to_ceres"]
    value = {line.split(": ")[0]: line.split(": ")[1].split()[0] for line in lines if ": " in line}
    ceres = solve_bal_pycolmap(read_bal(small)).final_cost
    assert float(value["ceres_final_cost"]) == pytest.approx(ceres, rel=1e-8)
    # ba reaches Ceres's cost on the same problem from the same start
    assert float(value["ba_final_cost"]) == pytest.approx(ceres, rel=1e-8)
    assert float(value["bal_ratio_to_ceres"]) > 0


def test_script_says_what_is_wrong_with_a_missing_file(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        sys.argv, old = ["benchmark.py", "--bal", str(tmp_path / "missing.txt")], sys.argv
        try:
            runpy.run_path(str(ROOT / "scripts" / "benchmark.py"), run_name="__main__")
        finally:
            sys.argv = old
    assert stop.value.code == 2
    assert "missing.txt: cannot be read" in capsys.readouterr().err
