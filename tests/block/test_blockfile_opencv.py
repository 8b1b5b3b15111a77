"""Cameras in the OpenCV form and point colours in the block format: exact round trips for
every model in both pixel origins, every refusal with its file, line and field, a mixed block
refused on writing, and ``ba validate``'s listing of the cameras."""

import json
from pathlib import Path

import numpy as np
import pytest
from test_blockfile import EXAMPLE, TABLES, make_block
from test_blockfile_calibration import digest, errors, line_of

from ba.block.io.blockfile import block_files, read_block, write_block
from ba.block.model import Block, FileFormat, Images, Observations, Points
from ba.cli.main import main
from ba.errors import InputError
from ba.geometry.camera import OPENCV_MODELS, InteriorOrientation, OpenCVCamera

MODELS = "SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV"
OPENCV_PARAMETERS = "f, fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6"
MANIFEST = EXAMPLE.replace('pixel_origin = "corner"\n', 'pixel_origin = "corner"\ndistortion_model = "opencv"\n')
CAMERAS = ("camera,model,width_px,height_px,fx_px,fy_px,cx_px,cy_px,k1,k2\n"
           "dmc,RADIAL,7680,13824,10000.0,10000.0,3840.25,6912.5,-0.05,0.001\n")


def opencv_block(folder: Path, manifest: str = MANIFEST, cameras: str = CAMERAS, **tables) -> Path:
    return make_block(folder, manifest, **{"cameras.csv": cameras, **tables})


def every_model_block(rng: np.random.Generator, *, origin: str, colours: bool, calibration: tuple[str, ...]) -> Block:
    """Two cameras of every model with values that are not round (to see each bit come back),
    an image per camera and every point observed in every image."""
    cameras = {}
    for m, model in enumerate(OPENCV_MODELS):
        for k in range(2):
            values = {"f": 1000 + rng.random(), "fx": 1000 + rng.random(), "fy": 1001 + rng.random(),
                      "cx": 320 + rng.random(), "cy": 240 + rng.random()}
            params = [values.get(n, rng.normal(0, 0.01)) for n in OPENCV_MODELS[model]]
            cameras[f"{model.lower()}-{k}"] = OpenCVCamera.from_params(model, params, image_size_px=(640 + m, 480),
                                                                        pixel_origin="corner")
    n_img, n_pt = len(cameras), 5
    images = Images.build([f"i{k}" for k in range(n_img)], list(cameras), rng.normal(0, 10, (n_img, 3)),
                          rng.normal(0, 0.1, (n_img, 3)), name=[f"IMG_{k}.JPG" for k in range(n_img)])
    points = Points.build([f"p{k}" for k in range(n_pt)], coordinates=rng.normal(0, 5, (n_pt, 3)),
                          colour_rgb=rng.integers(0, 256, (n_pt, 3)) if colours else None)
    image, point = np.divmod(np.arange(n_img * n_pt), n_pt)
    obs = Observations.build(image, point, rng.uniform(1, 470, (n_img * n_pt, 2)), rng.uniform(0.3, 2, n_img * n_pt))
    return Block(cameras, images, points, obs, name="every model", opencv_calibration=calibration,
                 file_format=FileFormat(pixel_origin=origin, sigma_image=0.5))


def assert_same(a: Block, b: Block) -> None:
    assert list(a.cameras) == list(b.cameras)
    for cid, cam in a.cameras.items():
        back = b.cameras[cid]
        assert isinstance(back, OpenCVCamera) and back.pixel_origin == "corner"
        assert (back.model, back.image_size_px) == (cam.model, cam.image_size_px)
        np.testing.assert_allclose(back.intrinsics, cam.intrinsics, rtol=0, atol=1e-12, err_msg=cid)
    np.testing.assert_allclose(b.observations.pixel_px, a.observations.pixel_px, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.images.rotation_params, a.images.rotation_params, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.points.coordinates, a.points.coordinates, rtol=0, atol=1e-12)
    assert list(b.images.name) == list(a.images.name)
    if a.points.colour_rgb is None:
        assert b.points.colour_rgb is None
    else:
        assert b.points.colour_rgb is not None and b.points.colour_rgb.tolist() == a.points.colour_rgb.tolist()
    assert b.opencv_calibration == a.opencv_calibration and b.calibration == ()


# --------------------------------------------------------------------------------------
# round trips


@pytest.mark.parametrize("origin", ["corner", "center"])
@pytest.mark.parametrize("colours, calibration", [(False, ()), (True, ("f", "fx", "fy", "k1", "k2", "p2", "k6")),
                                                  (True, ())])
def test_every_model_round_trips(tmp_path, origin, colours, calibration):
    block = every_model_block(np.random.default_rng(14), origin=origin, colours=colours, calibration=calibration)
    out = write_block(block, tmp_path / "out")
    back = read_block(out)
    assert_same(block, back)
    assert back.file_format.pixel_origin == origin
    assert digest(write_block(back, tmp_path / "out2")) == digest(out)  # byte for byte the second time


def test_the_file_has_the_principal_point_in_its_pixel_origin(tmp_path):
    corner = read_block(opencv_block(tmp_path / "corner"))
    center = read_block(opencv_block(tmp_path / "center", MANIFEST.replace('"corner"', '"center"')))
    # OpenCV's first pixel centre is (0, 0), the block's (0.5, 0.5): the same numbers are 0.5 px apart
    assert (corner.cameras["dmc"].cx_px, center.cameras["dmc"].cx_px) == (3840.25, 3840.75)
    assert (corner.cameras["dmc"].cy_px, center.cameras["dmc"].cy_px) == (6912.5, 6913.0)
    assert block_files(center)["cameras.csv"] == block_files(corner)["cameras.csv"] == CAMERAS


def test_written_cameras_have_a_distortion_column_only_where_a_camera_has_a_value(tmp_path):
    cameras = ("camera,model,width_px,height_px,fx_px,fy_px,cx_px,cy_px,k1,k2,p1,p2,k3,k4,k5,k6,name\n"
               "a,PINHOLE,7680,13824,10000.0,10001.0,3840.0,6912.0,,,,,,,,,\n"
               "dmc,SIMPLE_RADIAL,7680,13824,10000.0,10000.0,3840.0,6912.0,-0.05,0,,,0.0,,,,wide\n")
    text = block_files(read_block(opencv_block(tmp_path / "b", cameras=cameras)))["cameras.csv"]
    assert text == ("camera,model,width_px,height_px,fx_px,fy_px,cx_px,cy_px,k1\n"
                    "a,PINHOLE,7680,13824,10000.0,10001.0,3840.0,6912.0,\n"
                    "dmc,SIMPLE_RADIAL,7680,13824,10000.0,10000.0,3840.0,6912.0,-0.05\n")


def test_estimate_all_is_every_parameter_of_the_cameras_models(tmp_path):
    cameras = CAMERAS + "wide,PINHOLE,7680,13824,5000.0,5000.5,3840.0,6912.0,,\n"
    b = read_block(opencv_block(tmp_path / "b", MANIFEST + '\n[calibration]\nestimate = "all"\n', cameras))
    assert b.opencv_calibration == ("f", "fx", "fy", "cx", "cy", "k1", "k2")
    text = block_files(b)["block.toml"]
    assert text.splitlines()[-1] == 'estimate = ["f", "fx", "fy", "cx", "cy", "k1", "k2"]'
    assert 'distortion_model = "opencv"' in text.splitlines()


def test_points_carry_colours_through_the_photogrammetric_form_too(tmp_path):
    points = TABLES["points.csv"].splitlines()
    points = [points[0] + ",label,red,green,blue"] + [f"{row},x{k},{k},{2 * k},255" for k, row in enumerate(points[1:])]
    b = read_block(make_block(tmp_path / "b", **{"points.csv": "\n".join(points) + "\n"}))
    assert b.points.colour_rgb is not None and b.points.colour_rgb[:, 1].tolist() == [0, 2, 4, 6, 8, 10, 12]
    written = block_files(b)["points.csv"].splitlines()
    assert written[0] == points[0] and [r.split(",")[-4:] for r in written] == [r.split(",")[-4:] for r in points]


# --------------------------------------------------------------------------------------
# refusals on reading


@pytest.mark.parametrize("row, column, message", [
    ("dmc,FISHEYE,7680,13824,10000.0,10000.0,3840.0,6912.0,0,0", "model",
     f"'FISHEYE' is not one of the OpenCV-form models ({MODELS})"),
    ("dmc,SIMPLE_RADIAL,7680,13824,10000.0,10001.0,3840.0,6912.0,0.1,", "fy_px",
     "10001.0: model SIMPLE_RADIAL has one focal length f, so fy_px must equal fx_px (10000.0)"),
    ("dmc,PINHOLE,7680,13824,10000.0,10000.0,3840.0,6912.0,,0.01", "k2",
     "0.01: model PINHOLE has no k2 (its parameters are fx, fy, cx, cy): leave the cell empty or 0, or choose a model "
     "that has it"),
    ("dmc,RADIAL,7680,13824,-10000.0,-10000.0,3840.0,6912.0,,", "fx_px", "-10000.0: expected a positive number"),
    ("dmc,RADIAL,7680.5,13824,10000.0,10000.0,3840.0,6912.0,,", "width_px", "7680.5: expected a whole number"),
    ("dmc,RADIAL,7680,13824,10000.0,10000.0,,6912.0,,", "cx_px", "empty: a value is needed here"),
    ("dmc,RADIAL,7680,13824,10000.0,10000.0,3840.0,6912.0,nan,", "k1",
     "'nan': expected a finite number (leave the cell empty for an unknown value)"),
])
def test_a_bad_camera_row_is_refused_with_line_and_column(tmp_path, row, column, message):
    folder = opencv_block(tmp_path / "b", cameras=CAMERAS.splitlines()[0] + "\n" + row + "\n")
    assert f"{folder / 'cameras.csv'}:2: column {column}: {message}" in errors(folder)


def test_sigma_columns_are_refused_in_the_opencv_form(tmp_path):
    cameras = CAMERAS.replace("k2\n", "k2,sigma_fx_px\n").replace("0.001\n", "0.001,0.5\n")
    folder = opencv_block(tmp_path / "b", cameras=cameras)
    assert errors(folder) == [f"{folder / 'cameras.csv'}:1: column sigma_fx_px: a-priori σ of the calibration "
                              "parameters are not supported for cameras in the OpenCV form (distortion_model = "
                              "\"opencv\") yet: remove the column"]


def test_photo_coordinates_are_refused_with_opencv_cameras(tmp_path):
    manifest = MANIFEST.replace('image_coordinates = "pixel"', 'image_coordinates = "photo"').replace(
        "sigma_image_px", "sigma_image_mm").replace("0.5", "0.005")
    folder = opencv_block(tmp_path / "b", manifest)
    line = line_of(manifest, "image_coordinates")
    assert errors(folder) == [f"{folder / 'block.toml'}:{line}: key conventions.image_coordinates: 'photo' coordinates "
                              "(mm from the format centre) need a pixel size, which cameras in the OpenCV form "
                              "(distortion_model = \"opencv\") do not have: give the observations in pixels "
                              "(image_coordinates = \"pixel\")"]


def test_an_unknown_distortion_model_is_refused(tmp_path):
    manifest = MANIFEST.replace('"opencv"', '"fisheye"')
    folder = opencv_block(tmp_path / "b", manifest)
    assert errors(folder) == [f"{folder / 'block.toml'}:{line_of(manifest, 'distortion_model')}: key "
                              "conventions.distortion_model: 'fisheye' is not one of photogrammetric, opencv"]


@pytest.mark.parametrize("estimate, message", [
    ('["f", "c"]', f"unknown parameter 'c' (did you mean 'f'?); the parameters are {OPENCV_PARAMETERS}"),
    ('["k1", "k1"]', "'k1' is named twice"),
    ('["f", "p1"]', "'p1' is a parameter of none of the cameras' models (RADIAL has f, cx, cy, k1, k2)"),
])
def test_calibration_names_are_checked_against_the_opencv_form(tmp_path, estimate, message):
    manifest = MANIFEST + f"\n[calibration]\nestimate = {estimate}\n"
    folder = opencv_block(tmp_path / "b", manifest)
    assert errors(folder) == [f"{folder / 'block.toml'}:{line_of(manifest, 'estimate')}: key calibration.estimate: "
                              f"{message}"]


@pytest.mark.parametrize("header, row, column, message", [
    ("red,green", "1,2", "blue", "missing: a colour is the three columns red, green, blue (or none of them)"),
    ("red,green,blue", "1,2,", "blue", "empty: with the columns red, green, blue every point has a colour (leave the "
                                       "three columns out for a block without colours)"),
    ("red,green,blue", "1,256,3", "green", "'256': expected a whole number 0-255"),
    ("red,green,blue", "1.5,2,3", "red", "'1.5': expected a whole number 0-255"),
    ("red,green,blue", "-1,2,3", "red", "'-1': expected a whole number 0-255"),
])
def test_bad_colours_are_refused(tmp_path, header, row, column, message):
    points = ("point,role,X_m,Y_m,Z_m,sigma_X_m,sigma_Y_m,sigma_Z_m," + header + "\n"
              + "".join(f"{r},{'9,9,9' if header.count(',') == 2 else '9,9'}\n" for r in TABLES["points.csv"].splitlines()[1:4])
              + TABLES["points.csv"].splitlines()[4] + "," + row + "\n"
              + "".join(f"{r},{'9,9,9' if header.count(',') == 2 else '9,9'}\n" for r in TABLES["points.csv"].splitlines()[5:]))
    folder = make_block(tmp_path / "b", **{"points.csv": points})
    line = 1 if message.startswith("missing") else 5
    assert errors(folder) == [f"{folder / 'points.csv'}:{line}: column {column}: {message}"]


# --------------------------------------------------------------------------------------
# refusals on writing


def test_a_block_with_cameras_of_both_forms_is_refused_on_writing(tmp_path):
    block = read_block(opencv_block(tmp_path / "b"))
    photo = InteriorOrientation(principal_distance_mm=120.0, principal_point_mm=(0.0, 0.0), image_size_px=(7680, 13824),
                                pixel_size_mm=(0.012, 0.012))
    mixed = block.replace(cameras={**block.cameras, "film": photo})
    with pytest.raises(InputError, match=r"^camera 'dmc' is in the OpenCV form \(RADIAL\) and camera 'film' in the "
                                         r"photogrammetric form: a block folder holds cameras of one form"):
        write_block(mixed, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    with pytest.raises(InputError, match=r"^camera 'dmc' is in the OpenCV form: image_coordinates = \"photo\" needs a "
                                         r"pixel size"):
        block_files(block, FileFormat(image_coordinates="photo"))
    with pytest.raises(InputError, match=r"^calibration c, k1: these are parameters of the photogrammetric form"):
        block_files(block.replace(calibration=("c", "k1")))


# --------------------------------------------------------------------------------------
# ba validate


def test_validate_lists_the_opencv_cameras(tmp_path, capsys):
    cameras = CAMERAS + "wide,FULL_OPENCV,7680,13824,5000.0,5000.5,3840.0,6912.0,0.01,,,,,,,0.002\n"
    cameras = cameras.replace("k1,k2\n", "k1,k2,p1,p2,k3,k4,k5,k6\n").replace("0.001\n", "0.001,,,,,,\n")
    manifest = MANIFEST + '\n[calibration]\nestimate = ["f", "k1", "k6"]\n'
    folder = opencv_block(tmp_path / "b", manifest, cameras)
    assert main(["validate", str(folder)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1:4] == [
        "  cameras: 2 (2 in the OpenCV form)",
        "    camera dmc: RADIAL, 7680 x 13824 px, f 10000 px, cx 3840.25 px, cy 6912.5 px (corner origin); k1 -0.05, "
        "k2 0.001",
        "    camera wide: FULL_OPENCV, 7680 x 13824 px, fx 5000 px, fy 5000.5 px, cx 3840 px, cy 6912 px (corner origin); "
        "k1 0.01, k6 0.002",
    ]
    at = out.index("  calibration ([calibration] estimate): f, k1, k6")
    assert out[at + 1:at + 3] == ["    camera dmc: 2 free (f, k1)", "    camera wide: 2 free (k1, k6)"]
    assert main(["validate", str(folder), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["opencv_cameras"]["wide"] == {"model": "FULL_OPENCV", "image_size_px": [7680, 13824], "fx_px": 5000.0,
                                                 "fy_px": 5000.5, "cx_px": 3840.0, "cy_px": 6912.0,
                                                 "distortion": {"k1": 0.01, "k6": 0.002}}
    assert summary["calibration"]["estimate"] == ["f", "k1", "k6"]


def test_validate_of_a_photogrammetric_block_does_not_change(tmp_path, capsys):
    assert main(["validate", str(make_block(tmp_path / "b")), "--json"]) == 0
    assert "opencv_cameras" not in json.loads(capsys.readouterr().out)


def test_a_cameras_table_of_the_other_form_says_which_form_it_is(tmp_path):
    folder = make_block(tmp_path / "a", **{"cameras.csv": CAMERAS})
    assert errors(folder)[-1] == (f"{folder / 'cameras.csv'}:1: model, fx_px, fy_px, cx_px, cy_px, k1, k2: these are the "
                                  "columns of cameras in the OpenCV form: state distortion_model = \"opencv\" in "
                                  "block.toml [conventions]")
    folder = opencv_block(tmp_path / "b", cameras=TABLES["cameras.csv"])
    found = errors(folder)
    assert found[-1] == (f"{folder / 'cameras.csv'}:1: c_mm, x0_mm, y0_mm, pixel_width_mm, pixel_height_mm, k1_per_mm2: "
                         "these are the columns of photogrammetric cameras, and block.toml says distortion_model = "
                         "\"opencv\"")
    assert not any("sigma_" in e for e in found)  # the σ columns of the other form are not offered
