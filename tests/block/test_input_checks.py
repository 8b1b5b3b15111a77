"""Input at the door (issue 13): encodings, the manifest's types, implausible σ, files cut at
their end, marks just outside their image, and the same value checks on a block built in
Python (``ba.block.validation``), each with its exact message."""

from __future__ import annotations

import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_blockfile import EXAMPLE, TABLES, make_block

from ba.block import Block, BlockError, Images, Observations, Points
from ba.block.io import dbat
from ba.block.io.blockfile import BlockFormatError, read_block
from ba.block.io.text import TextFileError, utf8_text
from ba.block.validation import block_findings, block_value_problems, check_block
from ba.block.value_rules import SIGMA_BOUNDS, marks_outside
from ba.errors import InputError, InputWarning
from ba.geometry.camera import InteriorOrientation

IMAGES_WITH_NAME = ("image,camera,X0_m,Y0_m,Z0_m,omega_gon,phi_gon,kappa_gon,name\n"
                    "1001,dmc,500123.456,5400001.25,1500.0,0.1234,-0.0567,100.0,Café\n"
                    "1002,dmc,500723.456,5400002.5,1501.125,-0.25,0.0,99.875,b\n")


def errors_of(folder: Path) -> list[str]:
    """The problems of reading ``folder``, with the folder's path cut from the file names."""
    with pytest.raises(BlockFormatError) as info:
        read_block(folder)
    return [str(p).replace(str(folder) + "/", "") for p in info.value.problems]


def manifest(old: str, new: str) -> str:
    assert old in EXAMPLE
    return EXAMPLE.replace(old, new)


# --------------------------------------------------------------------------------------
# 1. encodings


def test_a_latin1_label_names_file_byte_and_line(tmp_path):
    folder = make_block(tmp_path / "b")
    (folder / "images.csv").write_bytes(IMAGES_WITH_NAME.encode("latin-1"))
    offset = IMAGES_WITH_NAME.encode("latin-1").index(b"\xe9")
    assert errors_of(folder) == [f"images.csv: byte {offset} (line 2): 0xE9 is not UTF-8; save the file as UTF-8"]


def test_utf8_with_a_byte_order_mark_reads_as_without(tmp_path):
    plain = make_block(tmp_path / "a", **{"images.csv": IMAGES_WITH_NAME})
    marked = make_block(tmp_path / "b", **{"images.csv": IMAGES_WITH_NAME})
    (marked / "images.csv").write_bytes(b"\xef\xbb\xbf" + IMAGES_WITH_NAME.encode("utf-8"))
    (marked / "block.toml").write_bytes(b"\xef\xbb\xbf" + EXAMPLE.encode("utf-8"))
    assert list(read_block(marked).images.name) == list(read_block(plain).images.name) == ["Café", "b"]


def test_manifest_and_utf16_files_are_named(tmp_path):
    folder = make_block(tmp_path / "b")
    (folder / "block.toml").write_bytes(EXAMPLE.replace("two photos", "deux photos é").encode("latin-1"))
    assert errors_of(folder) == ["block.toml: byte 42 (line 2): 0xE9 is not UTF-8; save the file as UTF-8"]
    (tmp_path / "u16.txt").write_bytes("id\n".encode("utf-16"))
    with pytest.raises(TextFileError, match=r"u16\.txt: byte 0 \(line 1\): 0xFF is not UTF-8; save the file as UTF-8"):
        utf8_text(tmp_path / "u16.txt")


def test_nul_bytes_utf16_without_its_mark_and_padding_are_named(tmp_path):
    (tmp_path / "le.csv").write_bytes("id,x\n".encode("utf-16-le"))
    with pytest.raises(TextFileError, match=r"le\.csv: byte 1 \(line 1\): a NUL byte \(0x00\): not a UTF-8 text"):
        utf8_text(tmp_path / "le.csv")
    folder = make_block(tmp_path / "b")
    data = (folder / "points.csv").read_bytes()
    (folder / "points.csv").write_bytes(data + b"\x00" * 8)
    line = data.count(b"\n") + 1
    assert errors_of(folder) == [f"points.csv: byte {len(data)} (line {line}): a NUL byte (0x00): "
                                 "not a UTF-8 text (UTF-16? a damaged copy?); save the file as UTF-8"]


def test_a_missing_folder_a_file_and_an_empty_manifest_are_named(tmp_path):
    assert [str(p) for p in _problems(tmp_path / "nowhere")] == [
        f"{tmp_path / 'nowhere'}: no such folder: a block is a folder with a block.toml manifest"]
    (tmp_path / "notes.txt").write_text("x", encoding="utf-8")
    assert [str(p) for p in _problems(tmp_path / "notes.txt")] == [
        f"{tmp_path / 'notes.txt'}: not a folder: a block is a folder with a block.toml manifest"]
    folder = make_block(tmp_path / "b")
    (folder / "block.toml").write_text("\n", encoding="utf-8")
    assert errors_of(folder) == ['block.toml: empty: a manifest has at least format = "ba-block/1" and the [files] it names']
    with pytest.raises(BlockError, match=r"read_block: expected the path of a block folder, got 5 \(int\)"):
        read_block(5)  # type: ignore[arg-type]


def _problems(folder: Path) -> list:
    with pytest.raises(BlockFormatError) as info:
        read_block(folder)
    return list(info.value.problems)


def test_dbat_files_share_the_decoding(tmp_path):
    p = tmp_path / "marks.txt"
    p.write_bytes("# Marké\n317, 1, 5007.6667, 7275.6667\n".encode("latin-1"))
    with pytest.raises(dbat.DbatFormatError, match=r"marks\.txt: byte 6 \(line 1\): 0xE9 is not UTF-8; save the file as UTF-8"):
        dbat.read_marks(p, format="id,im,x,y")


# --------------------------------------------------------------------------------------
# 2. the manifest's types


@pytest.mark.parametrize("old, new, expected", [
    ('rotation = "omega-phi-kappa"', "rotation = 5",
     "block.toml:9: key conventions.rotation: expected a string, got 5 (an integer)"),
    ('rotation = "omega-phi-kappa"', "rotation = { a = 1 }",
     "block.toml:9: key conventions.rotation: expected a string, got {'a': 1} (a table)"),
    ("sigma_image_px = 0.5", "sigma_image_px = [1, 2]",
     "block.toml:16: key defaults.sigma_image_px: expected a finite number, got [1, 2] (an array)"),
    ("sigma_image_px = 0.5", "sigma_image_px = inf",
     "block.toml:16: key defaults.sigma_image_px: expected a finite number, got inf (a float)"),
    ("sigma_image_px = 0.5", "sigma_image_px = nan",
     "block.toml:16: key defaults.sigma_image_px: expected a finite number, got nan (a float)"),
    ("sigma_image_px = 0.5", "sigma_image_px = true",
     "block.toml:16: key defaults.sigma_image_px: expected a finite number, got True (a boolean)"),
    ("sigma_image_px = 0.5", "sigma_image_px = 1e-300",
     "block.toml:16: key defaults.sigma_image_px: 1e-300: a σ outside 0.0001 .. 1e+04 px is not plausible"),
    ('axes = ["east", "north", "up"]', 'axes = [["east"], "north", "up"]',
     "block.toml:6: key object_frame.axes: expected an array of strings, got [['east'], 'north', 'up'] (an array)"),
    ('cameras = "cameras.csv"', "cameras = 1979-05-27",
     "block.toml:19: key files.cameras: expected a string, got datetime.date(1979, 5, 27) (a date)"),
    ('rotation = "omega-phi-kappa"', 'rotation = "omega-phi-kappa"\nrotaton = "x"',
     "block.toml:10: key conventions.rotaton: unknown key; [conventions] takes angle_unit, distortion_model, "
     "image_coordinates, pixel_origin, rotation, zero; did you mean 'rotation'?"),
    ('rotation = "omega-phi-kappa"', "rotation = omega", "block.toml:9: not valid TOML: Invalid value (at line 9, column 12)"),
])
def test_every_manifest_key_is_type_checked(tmp_path, old, new, expected):
    assert errors_of(make_block(tmp_path / "b", manifest(old, new))) == [expected]


def test_a_section_written_as_a_value(tmp_path):
    text = manifest("[defaults]\nsigma_image_px = 0.5\n", "")
    text = text.replace('name = "two photos"', 'name = "two photos"\ndefaults = 0.5')
    assert errors_of(make_block(tmp_path / "b", text)) == [
        "block.toml:3: key defaults: [defaults] is a section: expected a table, got 0.5 (a float)"]


def test_a_sensor_sigma_default_is_bounded(tmp_path):
    text = EXAMPLE.replace('observations = "observations.csv"', 'observations = "observations.csv"\ngnss = "gnss.csv"')
    text += "\n[gnss]\nsigma_default_m = 1e300\n"
    gnss = "image,X_m,Y_m,Z_m\n1001,500123.456,5400001.25,1500.0\n"
    found = errors_of(make_block(tmp_path / "b", text, **{"gnss.csv": gnss}))
    assert "block.toml:26: key gnss.sigma_default_m: 1e+300: a σ outside 1e-06 .. 1e+05 m is not plausible" in found


# --------------------------------------------------------------------------------------
# 3. σ plausible


def test_implausible_sigma_in_the_tables(tmp_path):
    obs = TABLES["observations.csv"].replace("1001,A3,7000.0,13000.0,1.0", "1001,A3,7000.0,13000.0,1e-300")
    assert errors_of(make_block(tmp_path / "a", **{"observations.csv": obs})) == [
        "observations.csv:4: column sigma_px: 1e-300: a σ outside 0.0001 .. 1e+04 px is not plausible"]
    pts = TABLES["points.csv"].replace("0.02,0.02,0.04", "1e300,0.02,0.04")
    assert errors_of(make_block(tmp_path / "b", **{"points.csv": pts})) == [
        "points.csv:2: column sigma_X_m: 1e300: a σ outside 1e-06 .. 1e+05 m is not plausible"]
    images = TABLES["images.csv"].replace("image,camera,X0_m,Y0_m,Z0_m,omega_gon,phi_gon,kappa_gon",
                                          "image,camera,X0_m,Y0_m,Z0_m,omega_gon,phi_gon,kappa_gon,sigma_omega_gon")
    images = images.replace("100.0\n", "100.0,500\n").replace("99.875\n", "99.875,0\n")
    assert errors_of(make_block(tmp_path / "c", **{"images.csv": images})) == [
        "images.csv:2: column sigma_omega_gon: 500: a σ outside 6.37e-08 .. 400 gon is not plausible"]


def test_sigma_bounds_table():
    assert SIGMA_BOUNDS["px"] == (1e-4, 1e4) and SIGMA_BOUNDS["m"] == (1e-6, 1e5)
    assert SIGMA_BOUNDS["deg"][1] == 360.0 and SIGMA_BOUNDS["gon"][1] == 400.0


# --------------------------------------------------------------------------------------
# 4. a file that may be cut


def test_a_cut_last_line_with_fewer_fields_is_an_error(tmp_path):
    obs = TABLES["observations.csv"].rstrip("\n")[:-len("1300.0,2400.0,")]
    assert errors_of(make_block(tmp_path / "b", **{"observations.csv": obs})) == [
        "observations.csv:13: has 3 fields, the header has 5: the file does not end in a newline, it may have been cut"]


CUT_TABLE = "image,point,x_px,y_px\n1001,A1,3840.5,6912.25\n1001,A2,1000.125,2000.0\n1002,A1,3800.0,6900.0\n1002,7,4100.0,95"


def test_a_cut_last_number_is_read_with_a_warning(tmp_path):
    folder = make_block(tmp_path / "b", **{"observations.csv": CUT_TABLE})
    with pytest.warns(InputWarning) as record:
        read_block(folder)
    assert [str(w.message).replace(str(folder) + "/", "") for w in record] == [
        "observations.csv:5: column y_px: '95' has 2 digits where every other row has at least 5, and the file does not "
        "end in a newline: it may have been cut"]


@pytest.mark.parametrize("text", [CUT_TABLE + "\n", CUT_TABLE.replace(",95", ",9525.5")])
def test_no_warning_for_a_complete_file(tmp_path, text):
    folder = make_block(tmp_path / "b", **{"observations.csv": text})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_block(folder)


# --------------------------------------------------------------------------------------
# 5. marks outside the format


def test_marks_slightly_outside_are_kept_with_one_warning(tmp_path):
    obs = TABLES["observations.csv"].replace("1001,A1,3840.5,6912.25,", "1001,A1,-2.5,6912.25,")
    obs = obs.replace("1002,A1,3800.0,6900.0,", "1002,A1,3800.0,13900.0,")
    folder = make_block(tmp_path / "b", **{"observations.csv": obs})
    with pytest.warns(InputWarning) as record:
        block = read_block(folder)
    assert [str(w.message).replace(str(folder) + "/", "") for w in record] == [
        "2 marks outside the image format by at most 1% of its larger side (at least 3 px), kept: image '1001' point 'A1' "
        "(observations.csv:2); image '1002' point 'A1' (observations.csv:9)"]
    assert block.observations.pixel_px[0].tolist() == [-2.5, 6912.25]


def test_marks_far_outside_are_errors(tmp_path):
    obs = TABLES["observations.csv"].replace("1001,A1,3840.5,6912.25,", "1001,A1,-200.5,6912.25,")
    assert errors_of(make_block(tmp_path / "b", **{"observations.csv": obs})) == [
        "observations.csv:2: column x_px: (-200.5, 6912.25) lies outside the image of camera 'dmc' (7680 x 13824 px) by more "
        "than 1% of its larger side (at least 3 px)"]


def test_the_margin_is_one_percent_and_at_least_three_pixels():
    size = [[100, 50], [100, 50], [6000, 4000], [6000, 4000], [6000, 4000]]
    slightly, far = marks_outside([[-3.0, 0], [103.5, 0], [6060, 10], [6060.5, 10], [np.nan, 1]], size)
    assert slightly.tolist() == [True, False, True, False, False] and far.tolist() == [False, True, False, True, False]


# --------------------------------------------------------------------------------------
# 6. a block built in Python


def python_block(n_images: int = 3, n_points: int = 4) -> Block:
    cam = InteriorOrientation(principal_distance_mm=50.0, principal_point_mm=(0.0, 0.0), image_size_px=(6000, 4000),
                              pixel_size_mm=(0.005, 0.005))
    img, pt = np.meshgrid(np.arange(n_images), np.arange(n_points), indexing="ij")
    rng = np.random.default_rng(3)
    return Block({"c": cam}, Images.build([f"i{k}" for k in range(n_images)], ["c"] * n_images,
                                          rng.normal(0, 10, (n_images, 3)), np.zeros((n_images, 3))),
                 Points.build([f"p{k}" for k in range(n_points)], None, rng.normal(0, 10, (n_points, 3))),
                 Observations.build(img.ravel(), pt.ravel(), rng.uniform(10, 3990, (img.size, 2)), 1.0))


def edited(block: Block, *, pixel: dict[int, list[float]] | None = None, sigma: dict[int, float] | None = None,
           center: dict[int, list[float]] | None = None, point_sigma: dict[int, list[float]] | None = None) -> Block:
    obs, im, pts = block.observations, block.images, block.points
    px, s, c, ps = obs.pixel_px.copy(), obs.sigma_px.copy(), im.center_in_object.copy(), pts.sigma.copy()
    for k, v in (pixel or {}).items():
        px[k] = v
    for k, v in (sigma or {}).items():
        s[k] = v
    for k, v in (center or {}).items():
        c[k] = v
    for k, v in (point_sigma or {}).items():
        ps[k] = v
    return block.replace(observations=Observations.build(obs.image, obs.point, px, s),
                         images=Images.build(im.id, im.camera, c, im.rotation_params),
                         points=Points.build(pts.id, pts.role, pts.coordinates, ps))


def test_a_good_block_passes():
    assert block_value_problems(python_block()) == [] and check_block(python_block()) == []


def test_python_block_problems_name_the_ids():
    bad = edited(python_block(), pixel={1: [np.inf, 3.0], 2: [9000.0, 10.0]}, sigma={5: -1.0, 6: 1e-300},
                 center={0: [np.inf, 0.0, 0.0]}, point_sigma={2: [0.01, -0.5, np.nan]})
    assert block_value_problems(bad) == [
        "images.center_in_object of 'i0': expected finite numbers (NaN where not known)",
        "points.sigma of 'p2': is negative",
        "observations.pixel_px of 'image i0 point p1': expected finite numbers",
        "observations.sigma_px of 'image i1 point p1': is negative",
        "observations.sigma_px of 'image i1 point p2': is outside 0.0001 .. 1e+04 px",
        "observations.pixel_px of 'image i0 point p1', 'image i0 point p2': far outside the image format",
    ]
    with pytest.raises(BlockError, match=r"^the block has 6 problems:\nimages.center_in_object of 'i0'") as info:
        check_block(bad)
    assert str(info.value).endswith("\n... and 1 more") and isinstance(info.value, InputError)


def test_python_block_warnings_for_marks_slightly_outside():
    block = edited(python_block(), pixel={0: [-2.0, 5.0], 3: [6001.0, 5.0]})
    assert check_block(block) == ["2 marks outside the image format by at most 1% of its larger side (at least 3 px), "
                                  "kept: image i0 point p0; image i0 point p3"]
    assert block_findings(block).problems == ()


def test_check_block_is_cheap_on_a_large_block():
    n_images, n_points = 400, 250
    block = python_block(n_images, n_points)  # 100,000 observations
    assert len(block.observations) == 100_000
    check_block(block)
    start = time.perf_counter()
    for _ in range(5):
        check_block(block)
    per_check = (time.perf_counter() - start) / 5
    assert per_check < 0.1, per_check  # ~10 ms here; a loose bound for a loaded machine


# --------------------------------------------------------------------------------------
# 7. the other readers


def test_dbat_xml_faults_name_the_line(tmp_path):
    p = tmp_path / "cam.xml"
    p.write_text('<?xml version="1.0" encoding="utf-8"?>\n<document>\n<cameras><camera>\n</cameras>\n')
    with pytest.raises(dbat.DbatFormatError, match=r"cam\.xml:4: not well-formed XML: mismatched tag: line 4, column 2"):
        dbat.read_camera_xml(p)


def test_dbat_unforeseen_faults_name_the_file(tmp_path):
    p = tmp_path / "2dpts.txt"
    p.write_text("Object Point ID,Photo #,X (pixels),Y (pixels),Residual X,Residual Y,Residual Vector\n317,one,1,2,3,4,5\n")
    with pytest.raises(dbat.DbatFormatError, match=r"2dpts\.txt: does not read as this kind of file \(ValueError: invalid "
                                                  r"literal for int\(\) with base 10: 'one'\)"):
        dbat.read_pm_mark_residuals(p)
    with pytest.raises(dbat.DbatFormatError, match=r"absent\.txt: cannot be read: No such file or directory"):
        dbat.read_image_list(tmp_path / "absent.txt")


def test_tables_made_without_build_are_named_not_a_traceback():
    block = python_block()
    for change, expected in [
        ({"images": replace(block.images, rotation_params=[[0.0, 0.0, 0.0]] * 3)},
         "images.rotation_params: expected a numeric array of shape (3, 3), got list"),
        ({"cameras": {"c": 5}}, "camera 'c': expected an InteriorOrientation or an OpenCVCamera, got int"),
        ({"observations": "x"}, "observations: expected Observations, got str"),
        ({"observations": replace(block.observations, image=block.observations.image.astype(float))},
         "observations.image: expected an integer array of shape (12,), got shape (12,) of float64"),
    ]:
        with pytest.raises(BlockError) as info:
            block.replace(**change)
        assert str(info.value) == f"inconsistent block: {expected}"
