"""Georeferencing by ground control: a synthetic block with OpenCV cameras in an arbitrary
frame, its GCPs surveyed in the true one; the similarity is recovered to 1e-9, the moved block
reprojects its marks unchanged, and the warnings and the error name the GCPs and images."""

from __future__ import annotations

import numpy as np
import pytest

from ba.block.georeference import GeoreferenceError, georeference
from ba.block.io.control import GroundControl
from ba.block.model import Block, Images, Observations, Points
from ba.conventions import rotation as rot
from ba.conventions.rotation import exp_so3
from ba.geometry.camera import OpenCVCamera
from ba.geometry.collinearity import project_opencv
from ba.geometry.similarity import Similarity

# model -> true frame: what georeference has to find
TRUE_FROM_MODEL = Similarity(2.5, exp_so3([0.3, -0.2, 1.1]), [512_000.0, 5_400_000.0, 310.0])
CAMERA = OpenCVCamera.from_params("RADIAL", (1000.0, 512.0, 384.0, -0.08, 0.01), image_size_px=(1024, 768),
                                  pixel_origin="corner")
GCP_MODEL = np.array([[-3.0, -2.5, 0.3], [3.2, -2.0, -0.4], [2.8, 3.1, 0.5], [-2.6, 2.9, -0.2], [0.2, 0.1, 0.8]])


def looking_at(centre: np.ndarray, target: np.ndarray) -> np.ndarray:
    """M = R_photo_from_object of a camera at ``centre`` looking at ``target`` (the photo
    frame's −z towards it), photo x across object y."""
    z = (centre - target) / np.linalg.norm(centre - target)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.array([x, np.cross(z, x), z])


def marks(centres: np.ndarray, M: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every point projected exactly into every image: image rows, point rows, pixels."""
    image, point, pixel = [], [], []
    for i in range(len(centres)):
        projected = project_opencv(points, centres[i], M[i], camera=CAMERA)
        assert projected.in_front.all()
        image += [i] * len(points)
        point += list(range(len(points)))
        pixel.append(projected.pixel_px)
    return np.array(image), np.array(point), np.concatenate(pixel)


def model_block() -> Block:
    """6 images 10 m above a field of 40 points, in the model frame, marks exact."""
    rng = np.random.default_rng(4)
    angle = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    centres = np.column_stack([4 * np.cos(angle), 4 * np.sin(angle), np.full(6, 10.0)])
    M = np.array([looking_at(c, np.zeros(3)) for c in centres])
    points = np.column_stack([rng.uniform(-4, 4, (40, 2)), rng.uniform(-1, 1, 40)])
    image, point, pixel = marks(centres, M, points)
    par = rot.parameterisation("rotation-vector")
    ids = [f"i{k}" for k in range(6)]
    images = Images.build(ids, ["c"] * 6, centres, rot.from_matrix(M, par), name=[f"img{k}.jpg" for k in range(6)])
    return Block(cameras={"c": CAMERA}, images=images, points=Points.build([str(j) for j in range(40)], coordinates=points),
                 observations=Observations.build(image, point, pixel, 1.0), rotation=par)


def ground_control(block: Block, *, extra: bool = False, first: int = 5) -> GroundControl:
    """GCPs g0.. surveyed in the true frame, marked exactly in every image (by name); with
    ``extra``, g5 marked in one image only and a mark in an image the block does not have."""
    centres, M = block.images.center_in_object, block.M()
    model = GCP_MODEL[:first]
    image, point, pixel = marks(centres, M, model)
    names = block.images.name[image].tolist()
    ids = [f"g{j}" for j in range(first)]
    point_ids = [ids[j] for j in point]
    xyz = TRUE_FROM_MODEL.apply(model)
    if extra:
        one = project_opencv(np.array([[1.0, -1.0, 0.0]]), centres[2], M[2], camera=CAMERA).pixel_px
        ids.append("g5")
        xyz = np.vstack([xyz, TRUE_FROM_MODEL.apply(np.array([[1.0, -1.0, 0.0]]))])
        names += ["img2.jpg", "elsewhere.jpg"]
        point_ids += ["g5", "g0"]
        pixel = np.vstack([pixel, one, [[100.0, 100.0]]])
    n, m = len(ids), len(names)
    return GroundControl(np.array(ids, dtype=object), xyz, np.ones((n, 3), dtype=bool), np.full((n, 3), 0.02),
                         "EPSG:32632", np.array(names, dtype=object), np.array(point_ids, dtype=object), pixel,
                         np.full(m, np.nan))


def test_georeference_recovers_the_similarity_and_moves_the_whole_block() -> None:
    block = model_block()
    moved, fit = georeference(block, ground_control(block))
    s = fit.similarity
    assert s.scale == pytest.approx(TRUE_FROM_MODEL.scale, rel=1e-9)
    np.testing.assert_allclose(s.R_target_from_source, TRUE_FROM_MODEL.R_target_from_source, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.translation_m, TRUE_FROM_MODEL.translation_m, rtol=1e-9)
    assert fit.rms_m < 1e-6 and np.all(np.abs(fit.residuals_m) < 1e-6) and fit.warnings == ()
    assert fit.point_ids.tolist() == ["g0", "g1", "g2", "g3", "g4"] and fit.crs == "EPSG:32632"
    assert moved.object_frame == "EPSG:32632" and moved.rotation.name == "rotation-vector"
    # centres, points and rotations all moved (to 1e-8 m at 5e6 m: the rounding of the
    # translation), and the marks reproject as they were
    np.testing.assert_allclose(moved.images.center_in_object, TRUE_FROM_MODEL.apply(block.images.center_in_object),
                               rtol=0, atol=1e-8)
    ties = moved.points.role == "tie"
    np.testing.assert_allclose(moved.points.coordinates[ties], TRUE_FROM_MODEL.apply(block.points.coordinates),
                               rtol=0, atol=1e-8)
    obs = moved.observations
    for i in range(len(moved.images)):
        sel = obs.image == i
        again = project_opencv(moved.points.coordinates[obs.point[sel]], moved.images.center_in_object[i], moved.M()[i],
                               camera=CAMERA).pixel_px
        np.testing.assert_allclose(again, obs.pixel_px[sel], rtol=0, atol=1e-6)
    # the GCPs are control points with their σ and their marks
    control = moved.points.is_control
    assert moved.points.id[control].tolist() == ["g0", "g1", "g2", "g3", "g4"]
    np.testing.assert_array_equal(moved.points.sigma[control], 0.02)
    assert len(obs) == len(block.observations) + 5 * 6
    assert "RMS of the GCP residuals" in fit.lines()[-1] and fit.to_dict()["crs"] == "EPSG:32632"


def test_georeference_names_a_gcp_in_one_image_and_an_image_not_in_the_block() -> None:
    block = model_block()
    moved, fit = georeference(block, ground_control(block, extra=True))
    assert fit.point_ids.tolist() == ["g0", "g1", "g2", "g3", "g4"]
    assert any("not in the block" in w and "elsewhere.jpg" in w for w in fit.warnings)
    assert any("fewer than two images" in w and "g5 (1)" in w for w in fit.warnings)
    assert "g5" in moved.points.id[moved.points.is_control].tolist()  # kept as control, not dropped
    assert fit.similarity.scale == pytest.approx(TRUE_FROM_MODEL.scale, rel=1e-9)


def test_georeference_with_two_gcps_is_refused_by_name() -> None:
    block = model_block()
    with pytest.raises(GeoreferenceError, match=r"2 usable GCP\(s\) \(g0, g1\); a similarity needs at least 3"):
        georeference(block, ground_control(block, first=2))


def test_georeference_refuses_gcps_with_the_ids_of_block_points() -> None:
    block = model_block()
    gcp = ground_control(block)
    renamed = GroundControl(np.array(["0", "1", "2", "3", "4"], dtype=object), gcp.points_in_crs, gcp.controlled,
                            gcp.sigma_in_crs, gcp.crs, gcp.mark_images,
                            np.array([p[1:] for p in gcp.mark_point_ids], dtype=object), gcp.marks_px, gcp.mark_sigma_px)
    with pytest.raises(GeoreferenceError, match="GCPs 0, 1, 2, 3, 4: the block has points of the same ids"):
        georeference(block, renamed)
