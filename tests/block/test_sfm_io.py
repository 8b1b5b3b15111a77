"""BAL and Bundler files into SfmProblem and back: the shared BAL problems with their
reference initial costs, round trips, and the exact message of every refusal."""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from ba.block.io.sfm import SfmFormatError, SfmProblem, SfmProblemError, read_bal, read_bundler, write_bal, write_bundler
from ba.block.io.text import TextFileError
from ba.conventions.rotation import exp_so3
from ba.errors import InputError, OutputError

REPO = Path(__file__).resolve().parents[2]
# the two problems shipped in datasets/bal; BA_BAL_DATA points elsewhere
BAL_DATA = Path(os.environ.get("BA_BAL_DATA", REPO / "datasets" / "bal"))
TRAFALGAR = BAL_DATA / "problem-21-11315-pre.txt"
LADYBUG = BAL_DATA / "problem-49-1800-pre-shrink.txt"
needs_bal = pytest.mark.skipif(not TRAFALGAR.is_file() or not LADYBUG.is_file(),
                               reason=f"the shared BAL problems are not at {BAL_DATA}")


def camera_frame_points(problem: SfmProblem) -> np.ndarray:
    """P = R X + t (M, 3) of every observation, BAL's camera frame (looks down -z)."""
    R = exp_so3(problem.rotation_vector_camera_from_world)[problem.observation_camera]
    X = problem.points_in_world[problem.observation_point]
    return np.einsum("mij,mj->mi", R, X) + problem.translation_camera_from_world[problem.observation_camera]


def bal_cost(problem: SfmProblem) -> float:
    """0.5 Σ r² of BAL's model, written out independently of the reader."""
    P = camera_frame_points(problem)
    p = -P[:, :2] / P[:, 2:3]
    norm2 = np.sum(p * p, axis=1)
    c = problem.observation_camera
    distortion = 1.0 + problem.k1[c] * norm2 + problem.k2[c] * norm2**2
    residual = problem.focal_px[c, None] * distortion[:, None] * p - problem.observation_xy_px
    return 0.5 * float(np.sum(residual**2))


def reference(name: str) -> dict:
    return json.loads((BAL_DATA / "reference.json").read_text())["problems"][name]


@needs_bal
def test_trafalgar_values_and_initial_cost() -> None:
    problem = read_bal(TRAFALGAR)
    ref = reference(TRAFALGAR.name)
    assert (problem.camera_count, problem.point_count, problem.observation_count) == (21, 11315, 36455)
    assert (ref["cameras"], ref["points"], ref["observations"]) == (21, 11315, 36455)
    assert problem.observation_camera[0] == 0 and problem.observation_point[0] == 0
    np.testing.assert_array_equal(problem.observation_xy_px[0], [1597.07, 473.37])
    np.testing.assert_array_equal(problem.points_in_world[-1],
                                  [-4.0293219749836723e-01, 2.9001798329494261e-01, -3.8793900522827331e+00])
    assert problem.colours_rgb is None and problem.image_names is None and bool(np.all(problem.registered))
    assert bal_cost(problem) == pytest.approx(ref["initial_cost"], rel=1e-10)
    assert int(np.sum(camera_frame_points(problem)[:, 2] > 0)) == 0


@needs_bal
def test_ladybug_values_initial_cost_and_points_behind() -> None:
    problem = read_bal(LADYBUG)
    ref = reference(LADYBUG.name)
    assert (problem.camera_count, problem.point_count, problem.observation_count) == (49, 1800, 10863)
    np.testing.assert_array_equal(problem.observation_xy_px[0], [-332.65, 262.09])
    np.testing.assert_array_equal(problem.observation_xy_px[-1], [-314.39, -145.02])
    np.testing.assert_array_equal(problem.rotation_vector_camera_from_world[0],
                                  [1.5741515942940262e-02, -1.2790936163850642e-02, -4.4008498081980789e-03])
    np.testing.assert_array_equal(problem.points_in_world[-1],
                                  [-5.8449003114767906e-01, -2.5533222972927971e-01, -2.4859904774693562e+00])
    assert bal_cost(problem) == pytest.approx(ref["initial_cost"], rel=1e-10)
    # BAL's model is defined behind the camera (P_z > 0); the reader keeps those observations
    assert int(np.sum(camera_frame_points(problem)[:, 2] > 0)) == ref["observations_behind_camera_at_start"] == 31


def assert_same(a: SfmProblem, b: SfmProblem, *, tolerance: float = 0.0) -> None:
    for field in dataclasses.fields(SfmProblem):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if x is None or y is None or isinstance(x, tuple):
            assert x == y, field.name
        elif x.dtype.kind == "f":
            np.testing.assert_allclose(x, y, rtol=0, atol=tolerance, err_msg=field.name)
        else:
            np.testing.assert_array_equal(x, y, err_msg=field.name)


@needs_bal
@pytest.mark.parametrize("source", [TRAFALGAR, LADYBUG], ids=["trafalgar", "ladybug"])
def test_bal_round_trip_is_exact_and_byte_stable(source: Path, tmp_path: Path) -> None:
    problem = read_bal(source)
    write_bal(problem, tmp_path / "a.txt")
    again = read_bal(tmp_path / "a.txt")
    assert_same(problem, again)
    write_bal(again, tmp_path / "b.txt")
    assert (tmp_path / "a.txt").read_bytes() == (tmp_path / "b.txt").read_bytes()


@needs_bal
def test_bundler_round_trip_with_list_txt(tmp_path: Path) -> None:
    names = tuple(f"image {i:02d}.jpg"[6:] for i in range(21))
    problem = dataclasses.replace(read_bal(TRAFALGAR), image_names=names)
    write_bundler(problem, tmp_path / "bundle.out", tmp_path / "list.txt")
    again = read_bundler(tmp_path / "bundle.out", tmp_path / "list.txt")
    assert again.image_names == names
    assert again.colours_rgb is not None and bool(np.all(again.colours_rgb == 255))
    expected = dataclasses.replace(problem, colours_rgb=again.colours_rgb, observation_key=again.observation_key)
    assert_same(expected, again, tolerance=1e-12)
    write_bundler(again, tmp_path / "bundle2.out", tmp_path / "list2.txt")
    assert_same(again, read_bundler(tmp_path / "bundle2.out", tmp_path / "list2.txt"), tolerance=1e-12)
    assert (tmp_path / "list.txt").read_text() == (tmp_path / "list2.txt").read_text()


BUNDLE = """# Bundle file v0.3
3 2
500 -0.1 0.01
1 0 0
0 1 0
0 0 1
0 0 -5
0 0 0
0 0 0
0 0 0
0 0 0
0 0 0
600 0 0
0 0 1
0 1 0
-1 0 0
1 2 3
0.5 0.25 1
10 20 30
2 0 7 12.5 -3.25 2 8 1.5 2.5
-1 0 2
255 0 128
1 0 9 -4 4.5
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_bundler_small_file_with_an_unregistered_camera(tmp_path: Path) -> None:
    bundle = write(tmp_path, "bundle.out", BUNDLE)
    names = write(tmp_path, "list.txt", "a.jpg 0 500\nb.jpg\n\nc.jpg 0 600\n")
    problem = read_bundler(bundle, names)
    assert problem.image_names == ("a.jpg", "b.jpg", "c.jpg")
    np.testing.assert_array_equal(problem.registered, [True, False, True])
    np.testing.assert_array_equal(problem.focal_px, [500, 0, 600])
    np.testing.assert_allclose(exp_so3(problem.rotation_vector_camera_from_world[2]),
                               [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)
    np.testing.assert_array_equal(problem.observation_point, [0, 0, 1])
    np.testing.assert_array_equal(problem.observation_camera, [0, 2, 0])
    np.testing.assert_array_equal(problem.observation_key, [7, 8, 9])
    np.testing.assert_array_equal(problem.observation_xy_px, [[12.5, -3.25], [1.5, 2.5], [-4, 4.5]])
    np.testing.assert_array_equal(problem.colours_rgb, [[10, 20, 30], [255, 0, 128]])
    assert problem.colours_rgb is not None and problem.colours_rgb.dtype == np.uint8
    write_bundler(problem, tmp_path / "out.out", tmp_path / "out.txt")
    assert_same(problem, read_bundler(tmp_path / "out.out", tmp_path / "out.txt"), tolerance=1e-12)
    with pytest.raises(SfmProblemError, match=r"^cameras 1 are not registered"):
        write_bal(problem, tmp_path / "x.txt")
    assert not (tmp_path / "x.txt").exists()


BAL = "2 2 3\n0 0 1.5 -2.5\n1 0 3 4\n1 1 -1 1e-3\n" + "\n".join(["0.1", "0", "0", "0", "0", "-3", "500", "0", "0"] * 2
                                                               + ["1", "2", "3", "4", "5", "6"]) + "\n"


def test_bal_small_file(tmp_path: Path) -> None:
    problem = read_bal(write(tmp_path, "problem.txt", BAL))
    np.testing.assert_array_equal(problem.observation_camera, [0, 1, 1])
    np.testing.assert_array_equal(problem.observation_point, [0, 0, 1])
    np.testing.assert_array_equal(problem.observation_xy_px, [[1.5, -2.5], [3, 4], [-1, 1e-3]])
    np.testing.assert_array_equal(problem.rotation_vector_camera_from_world, [[0.1, 0, 0]] * 2)
    np.testing.assert_array_equal(problem.points_in_world, [[1, 2, 3], [4, 5, 6]])
    assert not problem.focal_px.flags.writeable


def edited(text: str, **changes: str) -> str:
    """``text`` with line N replaced by ``changes["lN"]``."""
    lines = text.splitlines()
    for key, value in changes.items():
        lines[int(key[1:]) - 1] = value
    return "\n".join(lines) + "\n"


def bal_lines(**changes: str) -> str:
    return edited(BAL, **changes)


def refusal(read: Callable[[Path], SfmProblem], path: Path, line: int | None) -> str:
    """The message of ``read(path)``'s SfmFormatError without its ``FILE:LINE: `` prefix."""
    with pytest.raises(SfmFormatError) as caught:
        read(path)
    assert isinstance(caught.value, InputError) and isinstance(caught.value, ValueError)
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    assert str(caught.value).startswith(where), str(caught.value)
    return str(caught.value)[len(where):]


@pytest.mark.parametrize(("text", "line", "message"), [
    ("", None, "is empty: expected the header 'cameras points observations'"),
    (bal_lines(l1="2 2"), 1, "the header: expected 3 numbers (cameras points observations), got 2"),
    (bal_lines(l1="2 2 3.0"), 1, "observations: '3.0' is not a whole number"),
    (bal_lines(l1="2 -2 3"), 1, "points: -2 is negative"),
    (bal_lines(l1="2 2 4"), None, "the header says 4 observations, the file has 3"),
    (bal_lines(l1="2 2 2"), None, "the header says 2 observations, the file has 3"),
    (bal_lines(l1="2 3 3"), None, "the header says 3 points, the file has 2 (after 2 cameras of 9 numbers)"),
    (bal_lines(l1="3 2 3"), None, "the header says 3 cameras and 2 points, that is 9 × 3 + 3 × 2 = 33 numbers "
                                  "after the observations; the file has 24"),
    (bal_lines(l3="1 0 3"), 3, "an observation: expected 4 fields (camera point x y), got 3"),
    (bal_lines(l3="1 0 3 four"), 3, "y: 'four' is not a number"),
    (bal_lines(l3="1 0 3 1_0"), 3, "y: '1_0' is not a number"),
    (bal_lines(l4="1 1 nan 0"), 4, "x: 'nan' is not a finite number"),
    (bal_lines(l3="2 0 3 4"), 3, "camera: 2 is out of range: the header says 2 cameras (0 to 1)"),
    (bal_lines(l4="1 -1 3 4"), 4, "point: -1 is out of range: the header says 2 points (0 to 1)"),
    (bal_lines(l2="0.0 0 1.5 -2.5"), 2, "camera: '0.0' is not a whole number"),
    (bal_lines(l11="inf"), 11, "f of camera 0: 'inf' is not a finite number"),
    (bal_lines(l22="1e400"), 22, "k2 of camera 1: '1e400' is not a finite number"),
    (bal_lines(l28="six"), 28, "Z of point 1: 'six' is not a number"),
])
def test_bal_errors_name_file_line_and_field(tmp_path: Path, text: str, line: int | None, message: str) -> None:
    assert refusal(read_bal, write(tmp_path, "problem.txt", text), line) == message


def bundle_lines(**changes: str) -> str:
    return edited(BUNDLE, **changes)


@pytest.mark.parametrize(("text", "line", "message"), [
    (bundle_lines(l1="# Bundle file v0.4"), 1, "expected the header '# Bundle file v0.3', got '# Bundle file v0.4'"),
    (bundle_lines(l2="3"), 2, "expected the counts 'cameras points' after the header"),
    (bundle_lines(l2="4 2"), None, "the header says 4 cameras and 2 points, that is 5 × 4 + 3 × 2 = 26 lines "
                                    "after it; the file has 21"),
    (bundle_lines(l2="3 3"), None, "the header says 3 points, the file has 2 (after 3 cameras of 5 lines, 3 lines "
                                   "per point)"),
    (bundle_lines(l5="0 1"), 5, "camera 0: expected 3 numbers (R21 R22 R23), got 2"),
    (bundle_lines(l7="0 0 x"), 7, "t3 of camera 0: 'x' is not a number"),
    (bundle_lines(l5="0 2 0"), 4, "R of camera 0: M is not orthonormal: max |M^T M - I| = 3 exceeds the "
                                  "tolerance 1e-06"),
    (bundle_lines(l18="0.5 0.25"), 18, "point 0: expected 3 numbers (X Y Z), got 2"),
    (bundle_lines(l19="10 20 300"), 19, "blue of point 0: 300 is outside 0 to 255"),
    (bundle_lines(l19="10 20.5 30"), 19, "green of point 0: '20.5' is not a whole number"),
    (bundle_lines(l20="2 0 7 12.5 -3.25 2 8 1.5"), 20, "view list of point 0: says 2 views, that is 9 numbers "
                                                       "(the count, then camera key x y per view), got 8"),
    (bundle_lines(l20="2 0 7 12.5 -3.25 3 8 1.5 2.5"), 20, "camera of view 1 of point 0: 3 is out of range: the "
                                                           "header says 3 cameras (0 to 2)"),
    (bundle_lines(l23="1 1 9 -4 4.5"), 23, "camera of view 0 of point 1: camera 1 is not registered (all zeros) "
                                           "but is seen"),
    (bundle_lines(l23="1 0 9 -4 -inf"), 23, "y of view 0 of point 1: '-inf' is not a finite number"),
    (bundle_lines(l23="1 0 9.5 -4 4"), 23, "key of view 0 of point 1: '9.5' is not a whole number"),
])
def test_bundler_errors_name_file_line_and_field(tmp_path: Path, text: str, line: int | None, message: str) -> None:
    assert refusal(read_bundler, write(tmp_path, "bundle.out", text), line) == message


def test_list_txt_with_another_number_of_names(tmp_path: Path) -> None:
    bundle = write(tmp_path, "bundle.out", BUNDLE)
    names = write(tmp_path, "list.txt", "a.jpg\nb.jpg\n")
    with pytest.raises(SfmFormatError) as caught:
        read_bundler(bundle, names)
    assert str(caught.value) == f"{names}: has 2 image names, {bundle} has 3 cameras"


def test_files_that_are_not_utf8_or_missing(tmp_path: Path) -> None:
    latin = tmp_path / "problem.txt"
    latin.write_bytes(b"1 1 1\n0 0 1 \xe9\n")
    with pytest.raises(TextFileError, match=r"byte 12 \(line 2\): 0xE9 is not UTF-8"):
        read_bal(latin)
    with pytest.raises(TextFileError, match="cannot be read"):
        read_bundler(tmp_path / "missing.out")


def test_sfm_problem_refuses_bad_arrays() -> None:
    good = dict(rotation_vector_camera_from_world=np.zeros((1, 3)), translation_camera_from_world=np.zeros((1, 3)),
                focal_px=[500.0], k1=[0.0], k2=[0.0], points_in_world=np.zeros((1, 3)),
                observation_camera=[0], observation_point=[0], observation_xy_px=[[1.0, 2.0]])
    SfmProblem(**good)  # type: ignore[arg-type]
    cases = [(dict(observation_point=[1]), "observation_point: index 1 is out of range 0 to 0"),
             (dict(observation_camera=[0.0]), "observation_camera: expected integers, got dtype float64"),
             (dict(k1=[np.nan]), "k1: has NaN or infinite elements, expected finite numbers"),
             (dict(observation_xy_px=[1.0, 2.0]), "observation_xy_px: expected shape (M, 2) with M = 1 (observations, "
                                                  "the length of observation_camera), got (2,)"),
             (dict(colours_rgb=np.zeros((1, 3))), "colours_rgb: expected dtype uint8, got float64"),
             (dict(image_names=("a", "b")), "image_names: 2 names for 1 cameras"),
             (dict(points_in_world=[1.0, 2.0, 3.0]), "points_in_world: expected shape (P, 3) with P = 3 (points, the "
                                                     "length of points_in_world), got (3,)"),
             (dict(k2=[0.0, 0.0]), "k2: expected shape (N,) with N = 1 (cameras, the length of focal_px), got (2,)"),
             (dict(focal_px=["f"]), "focal_px: expected numbers of dtype float64: could not convert string to "
                                    "float: 'f'")]
    for change, message in cases:
        with pytest.raises(SfmProblemError) as caught:
            SfmProblem(**{**good, **change})  # type: ignore[arg-type]
        assert str(caught.value) == message


def test_bundler_rotations_near_180_degrees_and_edge_writes(tmp_path: Path) -> None:
    axis = np.array([[1.0, 2.0, -2.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]) / np.array([[3.0], [1.0], [1.0]])
    angle = np.array([np.pi - 1e-9, np.pi / 2, 1e-12])
    problem = SfmProblem(rotation_vector_camera_from_world=axis * angle[:, None],
                         translation_camera_from_world=np.arange(9.0).reshape(3, 3), focal_px=[400.0, 500.0, 600.0],
                         k1=[0.0, -0.1, 0.2], k2=[0.0, 0.01, 0.0], points_in_world=np.ones((2, 3)),
                         observation_camera=[2, 0, 1], observation_point=[1, 0, 0],
                         observation_xy_px=[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    write_bundler(problem, tmp_path / "bundle.out")
    again = read_bundler(tmp_path / "bundle.out")
    np.testing.assert_allclose(exp_so3(again.rotation_vector_camera_from_world),
                               exp_so3(problem.rotation_vector_camera_from_world), rtol=0, atol=1e-12)
    # the view lists group the observations by point, keeping their order within a point
    np.testing.assert_array_equal(again.observation_point, [0, 0, 1])
    np.testing.assert_array_equal(again.observation_camera, [0, 1, 2])
    np.testing.assert_array_equal(again.observation_key, [1, 2, 0])
    with pytest.raises(SfmProblemError, match=r"list.txt: the problem has no image names to write$"):
        write_bundler(problem, tmp_path / "b.out", tmp_path / "list.txt")
    with pytest.raises(OutputError, match=r"missing/x.txt: cannot be written"):
        write_bal(problem, tmp_path / "missing" / "x.txt")
    empty = read_bal(write(tmp_path, "empty.txt", "0 0 0\n"))
    assert (empty.camera_count, empty.point_count, empty.observation_count) == (0, 0, 0)
