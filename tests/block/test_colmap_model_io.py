"""COLMAP sparse models <-> Block (``ba.block.io.read_colmap``, ``write_colmap``).

Round trips block -> COLMAP text / binary -> block for each of the six camera models, to
1e-12; a reconstruction made by pycolmap's ``synthesize_dataset`` read into a block whose
every mark is reprojected by ``ba.geometry.collinearity.project_opencv`` to pycolmap's own
projection (``Camera.img_from_cam``) within 1e-9 px: that proves the frames and the pixel
origin; and the refusals (camera models with no exact block camera, real rigs, missing,
truncated and malformed files, cameras with photogrammetric distortion).
"""

import dataclasses
import warnings

import numpy as np
import pytest

pycolmap = pytest.importorskip("pycolmap")

from ba.block.io import read_colmap, write_colmap  # noqa: E402
from ba.block.io.colmap import (  # noqa: E402
    COLMAP_ROTATION,
    ColmapConversionError,
    ColmapModelError,
    block_from_colmap_reconstruction,
    colmap_reconstruction_from_block,
    pinhole_params,
)
from ba.block.model import Block, Images, Observations, Points  # noqa: E402
from ba.conventions import rotation as rot  # noqa: E402
from ba.errors import BaError, InputWarning, OutputError  # noqa: E402
from ba.geometry.camera import InteriorOrientation, OpenCVCamera, PhotogrammetricDistortion  # noqa: E402
from ba.geometry.collinearity import project_opencv  # noqa: E402

#: parameters of each model in COLMAP's order, with distortion large enough to matter
MODEL_PARAMS = {
    "SIMPLE_PINHOLE": [1210.0, 511.3, 383.9],
    "PINHOLE": [1210.0, 1195.5, 511.3, 383.9],
    "SIMPLE_RADIAL": [1210.0, 511.3, 383.9, -0.08],
    "RADIAL": [1210.0, 511.3, 383.9, -0.08, 0.012],
    "OPENCV": [1210.0, 1195.5, 511.3, 383.9, -0.08, 0.012, 0.0011, -0.0007],
    "FULL_OPENCV": [1210.0, 1195.5, 511.3, 383.9, -0.08, 0.012, 0.0011, -0.0007, 0.003, 0.02, -0.004, 0.001],
}
SIZE_PX = (1024, 768)


def opencv_block(model, seed=5):
    """A block of two cameras of ``model`` (ids 3 and 8), five images with ids that are not
    1 ... N and their names, 40 coloured points with ids from 100 in steps of 7, and the marks
    of every point in every image (image by image), exact projections."""
    rng = np.random.default_rng(seed)
    params = np.array(MODEL_PARAMS[model])
    cams = {"3": OpenCVCamera.from_params(model, params, image_size_px=SIZE_PX, pixel_origin="corner"),
            "8": OpenCVCamera.from_params(model, params * np.r_[1.01, np.ones(len(params) - 1)], image_size_px=SIZE_PX,
                                          pixel_origin="corner")}
    n, p = 5, 40
    centers = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(9, 11, n)])
    angles = np.column_stack([rng.uniform(-0.2, 0.2, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    par = rot.parameterisation("omega-phi-kappa")
    images = Images.build(["2", "5", "11", "12", "40"], ["3", "8", "3", "8", "3"], centers, angles,
                          name=[f"img_{k:03d}.jpg" for k in range(n)])
    xyz = np.column_stack([rng.uniform(-3, 3, p), rng.uniform(-3, 3, p), rng.uniform(-1, 1, p)])
    points = Points.build([str(100 + 7 * j) for j in range(p)], coordinates=xyz,
                          colour_rgb=rng.integers(0, 256, (p, 3)))
    M = images.M(par)
    rows, pts, px = [], [], []
    for i in range(n):
        proj = project_opencv(xyz, centers[i], M[i], camera=cams[images.camera[i]])
        assert proj.in_front.all()
        rows += [i] * p
        pts += list(range(p))
        px.append(proj.pixel_px)
    obs = Observations.build(rows, pts, np.vstack(px), 0.5)
    return Block(cameras=cams, images=images, points=points, observations=obs, rotation=par)


def assert_same_block(got, want, tol=1e-12):
    """Cameras, ids, names, poses (centres and M), points, colours and marks equal to ``tol``."""
    assert list(got.cameras) == list(want.cameras)
    for cid, cam in want.cameras.items():
        assert got.cameras[cid].model == cam.model
        np.testing.assert_allclose(got.cameras[cid].params, cam.params, rtol=0, atol=tol)
        assert got.cameras[cid].image_size_px == cam.image_size_px
    for column in ("id", "camera", "name"):
        assert getattr(got.images, column).tolist() == getattr(want.images, column).tolist()
    np.testing.assert_allclose(got.images.center_in_object, want.images.center_in_object, rtol=0, atol=tol)
    np.testing.assert_allclose(got.M(), want.M(), rtol=0, atol=tol)
    assert got.points.id.tolist() == want.points.id.tolist()
    np.testing.assert_allclose(got.points.coordinates, want.points.coordinates, rtol=0, atol=tol)
    np.testing.assert_array_equal(got.points.colour_rgb, want.points.colour_rgb)
    np.testing.assert_array_equal(got.observations.image, want.observations.image)
    np.testing.assert_array_equal(got.observations.point, want.observations.point)
    np.testing.assert_allclose(got.observations.pixel_px, want.observations.pixel_px, rtol=0, atol=tol)


@pytest.mark.parametrize("model", list(MODEL_PARAMS))
@pytest.mark.parametrize("binary", [False, True], ids=["text", "binary"])
def test_round_trip_per_model(tmp_path, model, binary):
    block = opencv_block(model)
    write_colmap(block, tmp_path / "model", binary=binary)
    suffix = ".bin" if binary else ".txt"
    assert {f.name for f in (tmp_path / "model").iterdir()} == {f"{n}{suffix}" for n in
                                                                ("cameras", "images", "points3D", "rigs", "frames")}
    back = read_colmap(tmp_path / "model", sigma_px=0.5)
    assert_same_block(back, block)
    assert back.rotation.name == COLMAP_ROTATION
    np.testing.assert_array_equal(back.observations.sigma_px, 0.5)
    assert np.isnan(back.points.sigma).all() and (back.points.role == "tie").all()
    # the second round trip keeps the rotation parameters themselves
    write_colmap(back, tmp_path / "again", binary=not binary)
    again = read_colmap(tmp_path / "again", sigma_px=0.5)
    assert_same_block(again, back)
    np.testing.assert_allclose(again.images.rotation_params, back.images.rotation_params, rtol=0, atol=1e-12)


def test_written_ids_are_the_blocks(tmp_path):
    rec = colmap_reconstruction_from_block(opencv_block("OPENCV"))
    assert sorted(rec.cameras) == [3, 8] and sorted(rec.rigs) == [3, 8]
    assert sorted(rec.images) == [2, 5, 11, 12, 40] and sorted(rec.frames) == [2, 5, 11, 12, 40]
    assert rec.image(11).name == "img_002.jpg" and rec.image(11).camera_id == 3
    assert min(rec.points3D) == 100 and rec.point3D(107).track.length() == 5


def synthetic(model, **options):
    opts = pycolmap.SyntheticDatasetOptions()
    opts.num_rigs = 2
    opts.num_cameras_per_rig = 1
    opts.num_frames_per_rig = 4
    opts.num_points3D = 60
    opts.camera_model_id = getattr(pycolmap.CameraModelId, model)
    opts.camera_params = MODEL_PARAMS.get(model, [])
    for name, value in options.items():
        setattr(opts, name, value)
    return pycolmap.synthesize_dataset(opts)


@pytest.mark.parametrize("model", list(MODEL_PARAMS))
def test_synthetic_reconstruction_reprojects_like_pycolmap(model):
    rec = synthetic(model)
    block = block_from_colmap_reconstruction(rec)
    obs = block.observations
    assert len(obs) == rec.compute_num_observations()  # the points2D without a 3D point are left out
    assert sum(rec.image(i).num_points2D() for i in rec.images) > len(obs)
    M = block.M()
    ours = np.full((len(obs), 2), np.nan)
    theirs = np.full((len(obs), 2), np.nan)
    for i, image_id in enumerate(block.images.id):
        image = rec.image(int(image_id))
        sel = obs.image == i
        xyz = block.points.coordinates[obs.point[sel]]
        camera = block.cameras[block.images.camera[i]]
        assert camera.model == model and block.images.camera[i] == str(image.camera_id)
        proj = project_opencv(xyz, block.images.center_in_object[i], M[i], camera=camera)
        assert proj.in_front.all()
        ours[sel] = proj.pixel_px
        theirs[sel] = image.camera.img_from_cam(image.cam_from_world() * xyz)
    assert np.isfinite(theirs).all()
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9)
    # synthesize_dataset's marks are exact projections: the block's marks are where ba projects
    np.testing.assert_allclose(obs.pixel_px, ours, rtol=0, atol=1e-9)
    colours = np.array([rec.point3D(int(j)).color for j in block.points.id])
    np.testing.assert_array_equal(block.points.colour_rgb, colours)


def test_fisheye_model_is_refused_by_name(tmp_path):
    rec = synthetic("OPENCV_FISHEYE", camera_params=[1210.0, 1195.5, 511.3, 383.9, 0.01, 0.002, 0.0, 0.0])
    with pytest.raises(ColmapConversionError, match=r"camera 1 is COLMAP's OPENCV_FISHEYE .*SIMPLE_PINHOLE.*FULL_OPENCV"):
        block_from_colmap_reconstruction(rec)
    rec.write_text(str(tmp_path))
    with pytest.raises(ColmapConversionError, match=rf"{tmp_path}: camera 1 is COLMAP's OPENCV_FISHEYE"):
        read_colmap(tmp_path)


def test_real_rig_is_refused_by_name():
    rec = synthetic("PINHOLE", num_rigs=1, num_cameras_per_rig=2)
    with pytest.raises(ColmapConversionError, match=r"rig 1 has 2 sensors \(CAMERA 1, CAMERA 2\)"):
        block_from_colmap_reconstruction(rec)


def test_missing_and_empty_folders_are_named(tmp_path):
    with pytest.raises(ColmapModelError, match=rf"{tmp_path / 'nowhere'}: no such folder"):
        read_colmap(tmp_path / "nowhere")
    with pytest.raises(ColmapModelError, match=rf"{tmp_path}: not a COLMAP sparse model: no cameras, images, points3D"):
        read_colmap(tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(ColmapModelError, match="not a folder"):
        read_colmap(tmp_path / "file")


@pytest.mark.parametrize("name", ["points3D.bin", "images.bin", "cameras.bin"])
def test_truncated_binary_file_names_the_folder(tmp_path, name):
    write_colmap(opencv_block("RADIAL"), tmp_path, binary=True)
    data = (tmp_path / name).read_bytes()
    (tmp_path / name).write_bytes(data[: len(data) // 2])
    with pytest.raises(ColmapModelError, match=rf"{tmp_path}: pycolmap cannot read the model") as info:
        read_colmap(tmp_path)
    assert isinstance(info.value, BaError) and isinstance(info.value, ValueError)


def test_malformed_text_line_names_the_file_line_and_field(tmp_path):
    write_colmap(opencv_block("PINHOLE"), tmp_path)
    text = (tmp_path / "cameras.txt").read_text().replace(" PINHOLE 1024 768 ", " PINHOLE 1024 768 abc ", 1)
    (tmp_path / "cameras.txt").write_text(text)
    with pytest.raises(ColmapModelError, match=rf"{tmp_path / 'cameras.txt'}:4: field PARAMS\[0\]: 'abc' is not a number"):
        read_colmap(tmp_path)


def test_bad_sigma_is_refused(tmp_path):
    write_colmap(opencv_block("PINHOLE"), tmp_path)
    with pytest.raises(ValueError, match="sigma_px"):
        read_colmap(tmp_path, sigma_px=0.0)


def photogrammetric_block(distortion):
    """``opencv_block`` with its cameras replaced by photogrammetric ones (marks kept)."""
    block = opencv_block("PINHOLE")
    io = InteriorOrientation(principal_distance_mm=24.2, pixel_size_mm=(0.02, 0.02), image_size_px=SIZE_PX,
                             principal_point_mm=(0.03, -0.05), distortion=distortion)
    return block.replace(cameras={"3": io, "8": io})


def test_photogrammetric_camera_without_distortion_is_pinhole(tmp_path):
    block = photogrammetric_block(PhotogrammetricDistortion())
    write_colmap(block, tmp_path)
    back = read_colmap(tmp_path)
    for cid in ("3", "8"):
        assert back.cameras[cid].model == "PINHOLE"
        np.testing.assert_allclose(back.cameras[cid].params, pinhole_params(block.cameras[cid]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.observations.pixel_px, block.observations.pixel_px, rtol=0, atol=1e-12)


def test_photogrammetric_distortion_is_refused_and_nothing_written(tmp_path):
    block = photogrammetric_block(PhotogrammetricDistortion(k1_per_mm2=1e-5))
    with pytest.raises(ColmapConversionError, match=r"camera '3' is photogrammetric with distortion.*OpenCV form.*"
                                                    r"opencv_camera_from_interior_orientation"):
        write_colmap(block, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_block_without_poses_or_coordinates_is_refused(tmp_path):
    block = opencv_block("PINHOLE")
    centers = block.images.center_in_object.copy()
    centers[2] = np.nan
    no_pose = block.replace(images=dataclasses.replace(block.images, center_in_object=centers))
    with pytest.raises(ColmapConversionError, match=r"1 image\(s\) without exterior orientation \(11\): every image "):
        write_colmap(no_pose, tmp_path / "a")
    xyz = block.points.coordinates.copy()
    xyz[1] = np.nan
    no_xyz = block.replace(points=Points.build(block.points.id, coordinates=xyz))
    with pytest.raises(ColmapConversionError, match=r"1 point\(s\) without coordinates \(107\): every COLMAP point3D"):
        write_colmap(no_xyz, tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_ids_that_are_not_colmap_ids_are_numbered(tmp_path):
    block = opencv_block("SIMPLE_RADIAL")
    im = block.images
    renamed = block.replace(images=Images.build([f"IMG_{k}" for k in range(len(im))], im.camera, im.center_in_object,
                                                im.rotation_params, name=[""] * len(im)))
    with pytest.warns(InputWarning, match="image id 'IMG_0' is not a COLMAP id"):
        write_colmap(renamed, tmp_path)
    back = read_colmap(tmp_path)
    assert back.images.id.tolist() == ["1", "2", "3", "4", "5"]
    assert back.images.name.tolist() == [f"IMG_{k}" for k in range(len(im))]
    assert back.points.id.tolist() == block.points.id.tolist()


@pytest.mark.parametrize("camera_id", ["007", "²", "4294967295", "-1", "cam"])
def test_camera_ids_that_are_not_plain_numbers_are_numbered(camera_id):
    block = opencv_block("PINHOLE")
    cams = {camera_id: block.cameras["3"], "8": block.cameras["8"]}
    images = dataclasses.replace(block.images, camera=np.where(block.images.camera == "3", camera_id, "8").astype(object))
    with pytest.warns(InputWarning, match=f"camera id '{camera_id}' is not a COLMAP id"):
        rec = colmap_reconstruction_from_block(block.replace(cameras=cams, images=images))
    assert sorted(rec.cameras) == [1, 2]


def test_block_ids_are_kept_without_warning(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_colmap(opencv_block("OPENCV"), tmp_path)


def test_write_onto_a_file_is_refused(tmp_path):
    (tmp_path / "model").write_text("")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        write_colmap(opencv_block("PINHOLE"), tmp_path / "model")
