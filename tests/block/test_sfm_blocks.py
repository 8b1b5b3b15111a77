"""BAL and Bundler problems as blocks and back: BAL's radial model against the OpenCV RADIAL
camera of the block, the shared BAL problems' initial costs through ba's own projection,
round trips to 1e-12, Bundler's names, colours and unplaced cameras, and the refusals."""

from __future__ import annotations

import dataclasses
import json
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from ba.block.io import read_bal_block, read_bundler_block, write_bal_block, write_bundler_block
from ba.block.io.sfm import (
    IMAGE_SIZE_RULE,
    SfmProblem,
    SfmProblemError,
    block_from_sfm,
    read_bal,
    read_bundler,
    sfm_from_block,
    sfm_import_summary,
    write_bundler,
)
from ba.block.model import Block, Points
from ba.conventions.frames import camera_from_photo
from ba.conventions.rotation import exp_so3
from ba.errors import InputError, InputWarning
from ba.geometry.camera import InteriorOrientation, OpenCVCamera
from ba.geometry.collinearity import project_opencv

REPO = Path(__file__).resolve().parents[2]
# the shared data beside the repository; BA_BAL_DATA and BA_GTSAM_DATA point elsewhere (a worktree)
BAL_DATA = Path(os.environ.get("BA_BAL_DATA", REPO.parent / "shared" / "data" / "bal"))
GTSAM_DATA = Path(os.environ.get("BA_GTSAM_DATA", REPO.parent / "shared" / "data" / "gtsam"))
PROBLEMS = [BAL_DATA / "problem-21-11315-pre.txt", BAL_DATA / "problem-49-1800-pre-shrink.txt"]
BALBIANELLO = GTSAM_DATA / "examples" / "Data" / "Balbianello.out"
needs_bal = pytest.mark.skipif(not all(p.is_file() for p in PROBLEMS), reason=f"no shared BAL problems at {BAL_DATA}")
needs_bundler = pytest.mark.skipif(not BALBIANELLO.is_file(), reason=f"no Balbianello.out at {BALBIANELLO}")


def bal_image_points(problem: SfmProblem) -> np.ndarray:
    """BAL's projection written out from its definition: f (1 + k1 |p|² + k2 |p|⁴) p on
    p = −P / P_z, P = R X + t (M, 2), origin at the image centre, y up."""
    c, j = problem.observation_camera, problem.observation_point
    R = exp_so3(problem.rotation_vector_camera_from_world)[c]
    P = np.einsum("mij,mj->mi", R, problem.points_in_world[j]) + problem.translation_camera_from_world[c]
    p = -P[:, :2] / P[:, 2:3]
    n2 = np.sum(p * p, axis=1)
    return (problem.focal_px[c] * (1.0 + problem.k1[c] * n2 + problem.k2[c] * n2**2))[:, None] * p


def block_pixels(block: Block) -> tuple[np.ndarray, np.ndarray]:
    """Every mark of ``block`` projected by ba, (M, 2) px, and (M,) in front: in front by
    ``project_opencv``; every mark by its camera's ``pixel_from_normalized`` of the normalised
    point (Xc/Zc, Yc/Zc), which BAL's model extends behind the camera."""
    obs, images = block.observations, block.images
    M, X0 = block.M(), images.center_in_object
    X = block.points.coordinates[obs.point]
    pixel, front = np.full((len(obs), 2), np.nan), np.zeros(len(obs), dtype=bool)
    for row, cid in enumerate(images.camera.tolist()):
        sel = obs.image == row
        camera = block.cameras[cid]
        assert isinstance(camera, OpenCVCamera)
        projected = project_opencv(X[sel], X0[row], M[row], camera=camera)
        Xc = camera_from_photo((X[sel] - X0[row]) @ M[row].T)
        pixel[sel] = camera.pixel_from_normalized(Xc[:, :2] / Xc[:, 2:3])
        front[sel] = projected.in_front
        np.testing.assert_allclose(projected.pixel_px[projected.in_front], pixel[sel][projected.in_front],
                                   rtol=0, atol=1e-9)
    return pixel, front


def random_problem(seed: int, *, behind: bool = True) -> SfmProblem:
    """4 cameras about the origin looking at it along −z, 30 points near it, k1 and k2 of
    real lenses; with ``behind`` points 0 and 1 move behind camera 0, the only one that sees
    them."""
    rng = np.random.default_rng(seed)
    n, p = 4, 30
    r = rng.normal(scale=0.3, size=(n, 3))
    t = np.column_stack([rng.normal(scale=0.5, size=(n, 2)), -rng.uniform(8, 12, n)])
    X = rng.normal(scale=1.5, size=(p, 3))
    if behind:  # P = R X + t with P_z > 0: behind camera 0
        P_behind = np.array([[0.3, 0.2, 2.0], [-0.4, 0.1, 3.0]])
        X[:2] = (P_behind - t[0]) @ exp_so3(r[0])
    cam, pt = np.repeat(np.arange(n), p), np.tile(np.arange(p), n)
    seen = (cam == 0) | (pt >= 2)  # the points behind camera 0 are near the other cameras: only 0 sees them
    cam, pt = cam[seen], pt[seen]
    problem = SfmProblem(rotation_vector_camera_from_world=r, translation_camera_from_world=t,
                         focal_px=rng.uniform(400, 900, n), k1=rng.normal(scale=0.1, size=n),
                         k2=rng.normal(scale=0.02, size=n), points_in_world=X, observation_camera=cam,
                         observation_point=pt, observation_xy_px=np.zeros((len(cam), 2)))
    return dataclasses.replace(problem, observation_xy_px=bal_image_points(problem))


def test_bal_radial_model_is_opencv_radial_of_the_normalised_point() -> None:
    problem = random_problem(7)
    block = block_from_sfm(problem)
    pixel, front = block_pixels(block)
    assert int(np.count_nonzero(~front)) == 2  # behind camera 0: BAL's model, still projected
    scale = np.max(np.abs(block.observations.pixel_px))
    np.testing.assert_allclose(pixel, block.observations.pixel_px, rtol=0, atol=1e-12 * scale)
    assert all(isinstance(c, OpenCVCamera) and c.model == "RADIAL" for c in block.cameras.values())
    cam = block.cameras["2"]
    assert isinstance(cam, OpenCVCamera)
    np.testing.assert_array_equal(cam.params, [problem.focal_px[2], cam.image_size_px[0] / 2,
                                               cam.image_size_px[1] / 2, problem.k1[2], problem.k2[2]])
    assert block.opencv_calibration == ("f", "k1", "k2") and block.rotation.name == "rotation-vector"
    # M = R (BAL's camera frame is the photo frame), X0 = −Rᵀ t
    np.testing.assert_allclose(block.M()[1], exp_so3(problem.rotation_vector_camera_from_world[1]), atol=1e-15)
    np.testing.assert_allclose(block.M()[1] @ block.images.center_in_object[1],
                               -problem.translation_camera_from_world[1], atol=1e-13)
    summary = sfm_import_summary(problem, source="BAL")
    assert summary.observations_behind_camera == 2 and summary.images == 4 and summary.unplaced_cameras == ()
    assert any("behind their camera at the start: 2" in line for line in summary.lines())


def test_image_size_rule_even_and_every_mark_inside() -> None:
    problem = random_problem(3, behind=False)
    block = block_from_sfm(problem)
    for row, cid in enumerate(block.images.camera.tolist()):
        cam = block.cameras[cid]
        assert isinstance(cam, OpenCVCamera)
        w, h = cam.image_size_px
        uv = block.observations.pixel_px[block.observations.image == row]
        assert w % 2 == 0 and h % 2 == 0 and (cam.cx_px, cam.cy_px) == (w / 2, h / 2)
        assert np.all((uv >= 0) & (uv <= (w, h)))
        assert np.any(uv[:, 0] < 1) or np.any(uv[:, 0] > w - 1)  # smallest: a mark within a pixel of an edge
    assert "smallest even" in IMAGE_SIZE_RULE


def assert_close(a: SfmProblem, b: SfmProblem, *, rtol: float = 1e-12) -> None:
    for name in ("rotation_vector_camera_from_world", "translation_camera_from_world", "focal_px", "k1", "k2",
                 "points_in_world", "observation_xy_px"):
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(y, x, rtol=0, atol=rtol * max(float(np.max(np.abs(x), initial=0.0)), 1e-300),
                                   err_msg=name)
    for name in ("observation_camera", "observation_point", "registered"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert (a.colours_rgb is None) == (b.colours_rgb is None) and a.image_names == b.image_names
    if a.colours_rgb is not None:
        np.testing.assert_array_equal(a.colours_rgb, b.colours_rgb)


@needs_bal
@pytest.mark.parametrize("source", PROBLEMS, ids=["trafalgar", "ladybug"])
def test_shared_bal_problems_cost_and_round_trip(source: Path, tmp_path: Path) -> None:
    ref = json.loads((BAL_DATA / "reference.json").read_text())["problems"][source.name]
    problem = read_bal(source)
    block = read_bal_block(source)
    assert (len(block.images), len(block.points), len(block.observations)) == (ref["cameras"], ref["points"],
                                                                                 ref["observations"])
    pixel, front = block_pixels(block)
    cost = 0.5 * float(np.sum((pixel - block.observations.pixel_px) ** 2))
    assert cost == pytest.approx(ref["initial_cost"], rel=1e-10)
    behind = ref.get("observations_behind_camera_at_start", 0)
    assert int(np.count_nonzero(~front)) == behind
    assert sfm_import_summary(problem, source="BAL").observations_behind_camera == behind
    assert_close(problem, sfm_from_block(block))
    write_bal_block(block, tmp_path / "again.txt")
    assert_close(problem, read_bal(tmp_path / "again.txt"))


def bundler_with_unplaced_camera() -> SfmProblem:
    problem = random_problem(11, behind=False)
    keep = problem.observation_camera != 2  # Bundler's camera 2 was not placed: no observations
    return dataclasses.replace(problem, registered=np.array([True, True, False, True]),
                               focal_px=np.where(np.arange(4) == 2, 0.0, problem.focal_px),
                               observation_camera=problem.observation_camera[keep],
                               observation_point=problem.observation_point[keep],
                               observation_xy_px=problem.observation_xy_px[keep],
                               observation_key=np.arange(int(keep.sum())),
                               colours_rgb=np.arange(90, dtype=np.uint8).reshape(30, 3),
                               image_names=("a.jpg", "b.jpg", "c.jpg", "d.jpg"))


def test_bundler_block_names_colours_and_unplaced_camera(tmp_path: Path) -> None:
    write_bundler(bundler_with_unplaced_camera(), tmp_path / "bundle.out", tmp_path / "list.txt")
    problem = read_bundler(tmp_path / "bundle.out", tmp_path / "list.txt")  # the views grouped by point, as written
    block = read_bundler_block(tmp_path / "bundle.out", tmp_path / "list.txt")
    assert block.images.id.tolist() == ["0", "1", "3"] and block.images.name.tolist() == ["a.jpg", "b.jpg", "d.jpg"]
    assert block.points.colour_rgb is not None and problem.colours_rgb is not None
    np.testing.assert_array_equal(block.points.colour_rgb, problem.colours_rgb)
    summary = sfm_import_summary(problem, source="Bundler")
    assert summary.unplaced_cameras == (2,) and summary.images == 3
    assert any("not placed by Bundler (no image): 2" in line for line in summary.lines())
    pixel, front = block_pixels(block)
    assert front.all()
    np.testing.assert_allclose(pixel, block.observations.pixel_px, rtol=0, atol=1e-9)
    # the unplaced camera has no image, so the export has 3 cameras; the rest is the same
    write_bundler_block(block, tmp_path / "again.out", tmp_path / "again.txt")
    again = read_bundler(tmp_path / "again.out", tmp_path / "again.txt")
    placed = np.array([0, 1, 3])
    renumbered = np.array([0, 1, -1, 2])
    expected = dataclasses.replace(
        problem, rotation_vector_camera_from_world=problem.rotation_vector_camera_from_world[placed],
        translation_camera_from_world=problem.translation_camera_from_world[placed], focal_px=problem.focal_px[placed],
        k1=problem.k1[placed], k2=problem.k2[placed], registered=np.ones(3, dtype=bool),
        observation_camera=renumbered[problem.observation_camera], image_names=("a.jpg", "b.jpg", "d.jpg"))
    assert_close(expected, again)  # Bundler's key indices are not kept


@needs_bundler
def test_balbianello_bundler_round_trip(tmp_path: Path) -> None:
    problem = read_bundler(BALBIANELLO)
    names = tuple(f"image{i:02d}.jpg" for i in range(problem.camera_count))
    (tmp_path / "list.txt").write_text("".join(f"{n} 0 1000.0\n" for n in names))
    block = read_bundler_block(BALBIANELLO, tmp_path / "list.txt")
    assert block.images.name.tolist() == list(names) and block.points.colour_rgb is not None
    write_bundler_block(block, tmp_path / "bundle.out", tmp_path / "names.txt")
    again = read_bundler(tmp_path / "bundle.out", tmp_path / "names.txt")
    assert_close(dataclasses.replace(problem, image_names=names), again)
    pixel, _ = block_pixels(block)
    bal_pixels = block_from_sfm(dataclasses.replace(problem, observation_xy_px=bal_image_points(problem)))
    np.testing.assert_allclose(pixel, bal_pixels.observations.pixel_px, rtol=0, atol=1e-9)


def opencv_block(**camera: object) -> Block:
    block = block_from_sfm(random_problem(5, behind=False))
    cam = block.cameras["0"]
    assert isinstance(cam, OpenCVCamera)
    return block.replace(cameras={**block.cameras, "0": dataclasses.replace(cam, **camera)}, opencv_calibration=())


def test_sfm_from_block_refusals_name_the_ids() -> None:
    block = block_from_sfm(random_problem(5, behind=False))
    io = InteriorOrientation(principal_distance_mm=5.0, principal_point_mm=(0.0, 0.0), image_size_px=(100, 100),
                             pixel_size_mm=(0.01, 0.01))
    with pytest.raises(SfmProblemError, match="camera '0' is photogrammetric"):
        sfm_from_block(block.replace(cameras={**block.cameras, "0": io}, opencv_calibration=()))
    with pytest.raises(SfmProblemError, match=r"camera '0' \(PINHOLE\).*fx = 500.0, fy = 501.0"):
        sfm_from_block(opencv_block(model="PINHOLE", fx_px=500.0, fy_px=501.0,
                                    distortion=dataclasses.replace(block.cameras["0"].distortion, k1=0.0, k2=0.0)))
    cam = block.cameras["0"]
    assert isinstance(cam, OpenCVCamera)
    with pytest.raises(SfmProblemError, match=r"camera '0' \(OPENCV\).*p1 = 0.001"):
        sfm_from_block(opencv_block(model="OPENCV", distortion=dataclasses.replace(cam.distortion, p1=0.001)))
    centres = block.images.center_in_object.copy()
    centres[1] = np.nan
    with pytest.raises(SfmProblemError, match="images 1: not oriented"):
        sfm_from_block(block.replace(images=dataclasses.replace(block.images, center_in_object=centres)))
    xyz = block.points.coordinates.copy()
    xyz[[3, 4]] = np.nan
    with pytest.raises(SfmProblemError, match="points 3, 4: no coordinates"):
        sfm_from_block(block.replace(points=dataclasses.replace(block.points, coordinates=xyz)))
    pts = block.points
    roles = np.where(np.arange(len(pts)) == 0, "control", "tie")
    with pytest.warns(InputWarning, match="points 0: BAL and Bundler have no control"):
        sfm_from_block(block.replace(points=Points.build(pts.id, roles, pts.coordinates, np.full((len(pts), 3), 0.1))))
    for bad in (0.0, -1.0, float("nan"), "1"):
        with pytest.raises(InputError, match="sigma_px: expected a positive number"):
            block_from_sfm(random_problem(5), sigma_px=bad)  # type: ignore[arg-type]


def test_observation_of_an_unplaced_camera_is_refused_by_id() -> None:
    problem = dataclasses.replace(random_problem(5, behind=False), registered=np.array([True, False, True, True]))
    with pytest.raises(SfmProblemError, match=r"observation 30 \(point 2\) is in camera 1, which is not placed"):
        block_from_sfm(problem)


def test_rotation_not_a_rotation_vector_still_exports() -> None:
    problem = random_problem(9, behind=False)
    block = block_from_sfm(problem)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        opk = block.with_rotations(block.M(), "omega-phi-kappa")
    assert_close(problem, sfm_from_block(opk), rtol=1e-10)
