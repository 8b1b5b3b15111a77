"""The block format: exact round trips of every table, and every validation error with its
file, line and column."""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ba.block.io.blockfile import BlockFormatError, block_files, read_block, write_block
from ba.block.model import Block, FileFormat, GnssPositions, Images, ImuAttitudes, Observations, Points
from ba.block.summary import summarise
from ba.cli.main import main
from ba.conventions import rotation as rot
from ba.geometry.camera import InteriorOrientation, PhotogrammetricDistortion

EXAMPLE = """\
format = "ba-block/1"
name = "two photos"

[object_frame]
name = "local"
axes = ["east", "north", "up"]

[conventions]
rotation = "omega-phi-kappa"
zero = "aerial"
angle_unit = "gon"
image_coordinates = "pixel"
pixel_origin = "corner"

[defaults]
sigma_image_px = 0.5

[files]
cameras = "cameras.csv"
images = "images.csv"
points = "points.csv"
observations = "observations.csv"
"""

TABLES = {
    "cameras.csv": "camera,c_mm,x0_mm,y0_mm,width_px,height_px,pixel_width_mm,pixel_height_mm,k1_per_mm2\n"
                   "dmc,120.0,0.003,-0.0125,7680,13824,0.012,0.012,-1.5e-06\n",
    "images.csv": "image,camera,X0_m,Y0_m,Z0_m,omega_gon,phi_gon,kappa_gon\n"
                  "1001,dmc,500123.456,5400001.25,1500.0,0.1234,-0.0567,100.0\n"
                  "1002,dmc,500723.456,5400002.5,1501.125,-0.25,0.0,99.875\n",
    "points.csv": "point,role,X_m,Y_m,Z_m,sigma_X_m,sigma_Y_m,sigma_Z_m\n"
                  "A1,control,500400.123,5400100.456,210.789,0.02,0.02,0.04\n"
                  "A2,control,500500.0,5400200.0,,0.03,0.03,\n"
                  "A3,control,,,212.5,,,0.05\n"
                  "A4,control,500450.0,5400150.0,215.0,0,0,0\n"
                  "C1,check,500455.5,5400160.25,211.0,,,\n"
                  "7,tie,,,,,,\n"
                  "8,tie,500410.0,5400110.0,200.0,,,\n",
    "observations.csv": "image,point,x_px,y_px,sigma_px\n"
                        "1001,A1,3840.5,6912.25,\n"
                        "1001,A2,100.125,200.0,\n"
                        "1001,A3,7000.0,13000.0,1.0\n"
                        "1001,A4,1234.5,2345.5,\n"
                        "1001,C1,2000.0,3000.0,\n"
                        "1001,7,4000.0,5000.0,0.75\n"
                        "1001,8,10.0,20.0,\n"
                        "1002,A1,3800.0,6900.0,\n"
                        "1002,7,4100.0,5100.0,\n"
                        "1002,8,50.0,60.0,\n"
                        "1002,C1,2100.0,3100.0,\n"
                        "1002,A4,1300.0,2400.0,\n",
}


def make_block(folder: Path, manifest: str = EXAMPLE, **tables) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "block.toml").write_text(manifest)
    for name, text in {**TABLES, **tables}.items():
        (folder / name).write_text(text)
    return folder


def digest(folder: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


# --------------------------------------------------------------------------------------
# reading and round trips


def test_example_reads_with_units_converted_at_the_boundary(tmp_path):
    b = read_block(make_block(tmp_path / "b"))
    assert list(b.cameras) == ["dmc"]
    cam = b.cameras["dmc"]
    assert cam.principal_distance_mm == 120.0 and cam.principal_point_mm == (0.003, -0.0125)
    assert cam.distortion.k1_per_mm2 == -1.5e-06
    assert list(b.images.id) == ["1001", "1002"]
    np.testing.assert_allclose(b.images.rotation_params[0], np.array([0.1234, -0.0567, 100.0]) * math.pi / 200, rtol=1e-15)
    assert b.rotation.name == "omega-phi-kappa" and b.rotation.zero == "aerial"
    assert b.file_format.angle_unit == "gon" and b.file_format.axes == ("east", "north", "up")
    pts = b.points
    assert list(pts.role) == ["control"] * 4 + ["check", "tie", "tie"]
    assert np.isnan(pts.coordinates[1, 2]) and np.isnan(pts.sigma[2, 0])
    np.testing.assert_array_equal(pts.sigma[3], [0, 0, 0])
    obs = b.observations
    assert len(obs) == 12
    np.testing.assert_array_equal(obs.sigma_px[:3], [0.5, 0.5, 1.0])  # the manifest's default where empty
    np.testing.assert_array_equal(obs.pixel_px[0], [3840.5, 6912.25])
    np.testing.assert_allclose(b.M()[1], rot.to_matrix([-0.25, 0.0, 99.875], "opk", unit="gon"), atol=1e-15)


def _cells(text: str) -> list[dict]:
    lines = [ln for ln in text.splitlines() if ln]
    header = lines[0].split(",")
    return [dict(zip(header, (c.strip() for c in ln.split(",")))) for ln in lines[1:]]


def _same_cell(a: str, b: str) -> bool:
    if a == b:
        return True
    try:
        return float(a) == float(b)  # 120.0 and 120 are the same value, to the last bit
    except ValueError:
        return False


def test_round_trip_is_exact(tmp_path):
    src = make_block(tmp_path / "src")
    b = read_block(src)
    out = write_block(b, tmp_path / "out")
    for name in TABLES:  # every value comes back as it was in the file, to the last bit
        original, written = _cells(TABLES[name]), _cells((out / name).read_text())
        assert len(original) == len(written)
        for row_a, row_b in zip(original, written):
            for col, value in row_a.items():
                if name == "observations.csv" and col == "sigma_px" and value == "":
                    value = "0.5"  # the manifest's default is written out
                assert _same_cell(value, row_b[col]), (name, col, value, row_b[col])
    b2 = read_block(out)
    out2 = write_block(b2, tmp_path / "out2")
    assert digest(out) == digest(out2)  # write(read(write(b))) == write(b), byte for byte
    _assert_same_block(b, b2)


def test_observation_sigma_round_trip(tmp_path):
    b = read_block(make_block(tmp_path / "src"))
    out = write_block(b, tmp_path / "out")
    lines = (out / "observations.csv").read_text().splitlines()
    assert lines[0] == "image,point,x_px,y_px,sigma_px"
    assert lines[1] == "1001,A1,3840.5,6912.25,0.5"
    assert lines[3] == "1001,A3,7000.0,13000.0,1.0"
    np.testing.assert_array_equal(read_block(out).observations.sigma_px, b.observations.sigma_px)


def _assert_same_block(a: Block, b: Block):
    assert list(a.cameras) == list(b.cameras)
    for k in a.cameras:
        assert a.cameras[k] == b.cameras[k]
    _assert_same_block_within(a, b, rtol=1e-15, atol=0.0)
    assert a.rotation == b.rotation and a.object_frame == b.object_frame and a.name == b.name


def _random_block(rng, par, *, with_extras=True) -> Block:
    cam = InteriorOrientation(principal_distance_mm=rng.uniform(20, 150), principal_point_mm=tuple(rng.normal(0, 0.01, 2)),
                              image_size_px=(6000, 4000), pixel_size_mm=(0.0039, 0.0039),
                              distortion=PhotogrammetricDistortion(k1_per_mm2=rng.normal(0, 1e-4), p2_per_mm=rng.normal(0, 1e-6)))
    n_img, n_pt = 6, 40
    M = rot.to_matrix(rng.normal(0, 0.5, (n_img, 3)), "opk")
    sigma_center = np.full((n_img, 3), 0.05)
    sigma_center[0] = 0.0  # image 0 held fixed, image 1 with no prior on Z0
    sigma_center[1, 2] = np.nan
    images = Images.build([f"IMG_{k:04d}" for k in range(n_img)], ["cam"] * n_img, rng.uniform(-1e3, 1e3, (n_img, 3)),
                          rot.from_matrix(M, par), k=par.size, name=[f"DSC{k:05d}.JPG" for k in range(n_img)],
                          sigma_center=sigma_center, sigma_rotation=np.full((n_img, par.size), 1e-3))
    roles = rng.choice(["tie", "control", "check"], n_pt)
    coords = rng.uniform(-500, 500, (n_pt, 3))
    coords[roles == "tie"][::2] = np.nan
    sigma = np.where((roles == "control")[:, None], rng.uniform(0.01, 0.05, (n_pt, 3)), np.nan)
    points = Points.build([str(1000 + k) for k in range(n_pt)], roles, coords, sigma, [f"label {k}" for k in range(n_pt)])
    img, pt = np.meshgrid(np.arange(n_img), np.arange(n_pt), indexing="ij")
    obs = Observations.build(img.ravel(), pt.ravel(), rng.uniform(0, 4000, (n_img * n_pt, 2)),
                             rng.choice([0.5, 1.0, 1.7], n_img * n_pt))
    imu = gnss = None
    if with_extras:
        ipar = rot.parameterisation("kappa-phi-omega")
        imu = ImuAttitudes(np.arange(n_img), rng.normal(0, 0.5, (n_img, 3)), np.full((n_img, 3), 1e-4), ipar)
        gnss = GnssPositions(np.arange(n_img), rng.uniform(-1e3, 1e3, (n_img, 3)), np.full((n_img, 3), 0.05))
    return Block({"cam": cam}, images, points, obs, rotation=par, name="random", imu=imu, gnss=gnss)


@pytest.mark.parametrize("par_name", ["omega-phi-kappa", "kappa-phi-kappa", "rodrigues", "quaternion", "rotation-vector"])
@pytest.mark.parametrize("fmt", [FileFormat("deg"), FileFormat("gon", "photo"), FileFormat("rad", "pixel", "center", 0.7)])
def test_round_trip_of_every_table_and_convention(tmp_path, par_name, fmt):
    rng = np.random.default_rng(len(par_name))
    par = rot.parameterisation(par_name, zero="terrestrial" if "kappa-phi" in par_name else "aerial")
    b = _random_block(rng, par).replace(file_format=fmt)
    out = write_block(b, tmp_path / "out")
    b2 = read_block(out)
    _assert_same_block_within(b, b2, rtol=1e-14)
    assert b2.file_format.angle_unit == fmt.angle_unit and b2.file_format.image_coordinates == fmt.image_coordinates
    np.testing.assert_allclose(b2.imu.angles, b.imu.angles, rtol=1e-14)
    np.testing.assert_allclose(b2.gnss.position_in_object, b.gnss.position_in_object, rtol=1e-15)
    assert b2.imu.parameterisation.name == "kappa-phi-omega"
    out2 = write_block(b2, tmp_path / "out2")
    assert digest(out) == digest(out2)


def _assert_same_block_within(a, b, rtol, atol=1e-12):
    for tab in ("images", "points", "observations"):
        ta, tb = getattr(a, tab), getattr(b, tab)
        for fld in ta.__dataclass_fields__:
            va, vb = getattr(ta, fld), getattr(tb, fld)
            if va is None or vb is None:  # an optional column (points.colour_rgb)
                assert va is None and vb is None, (tab, fld)
            elif va.dtype == object:
                assert list(va) == list(vb), (tab, fld)
            else:
                np.testing.assert_allclose(va, vb, rtol=rtol, atol=atol, equal_nan=True, err_msg=f"{tab}.{fld}")


def test_inputs_are_not_modified_and_output_is_atomic(tmp_path, monkeypatch):
    src = make_block(tmp_path / "src")
    before = digest(src)
    b = read_block(src)
    assert digest(src) == before
    # an existing, non-empty output is refused, and a failed write leaves nothing behind
    with pytest.raises(FileExistsError, match="not empty"):
        write_block(b, src)
    assert digest(src) == before
    import ba.block.io.blockfile.writer as bf

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(bf, "manifest_text", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        write_block(b, tmp_path / "new")
    assert not (tmp_path / "new").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["src"]


# --------------------------------------------------------------------------------------
# validation errors, each with file, line and column


def _errors(folder: Path) -> list[str]:
    with pytest.raises(BlockFormatError) as info:
        read_block(folder)
    return [str(p) for p in info.value.problems]


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


CASES = [
    # (file, old text, new text, expected message: FILE:LINE: field ...)
    ("block.toml", 'pixel_origin = "corner"', 'pixel_origin = "corner"\nhandedness = "right"',
     "block.toml:14: key conventions.handedness: unknown key; [conventions] takes"),
    ("block.toml", 'name = "two photos"', 'name = "two photos"\nauthor = "me"',
     "block.toml:3: key author: unknown key"),
    ("block.toml", 'axes = ["east", "north", "up"]', 'axes = ["north", "east", "up"]',
     "block.toml:6: key object_frame.axes: north, east, up is a left-handed frame"),
    ("block.toml", 'angle_unit = "gon"', 'angle_unit = "grad"',
     "block.toml:11: key conventions.angle_unit: 'grad' is not one of rad, deg, gon"),
    ("block.toml", 'rotation = "omega-phi-kappa"', 'rotation = "xyz"',
     "block.toml:9: key conventions.rotation: unknown rotation parameterisation 'xyz'"),
    ("block.toml", 'format = "ba-block/1"', 'format = "ba-block/9"',
     "block.toml:1: key format: expected format = \"ba-block/1\""),
    ("images.csv", "omega_gon", "omega_deg",
     "images.csv:1: column omega_deg: unit deg is inconsistent with the block: expected omega_gon"),
    ("observations.csv", "x_px", "x_mm",
     "observations.csv:1: column x_mm: unit mm is inconsistent with the block: expected x_px"),
    ("points.csv", "sigma_Z_m", "sigma_Z_ft",
     "points.csv:1: column sigma_Z_ft: unit ft is inconsistent with the block: expected sigma_Z_m"),
    ("images.csv", ",kappa_gon", ",kappa_gon,colour", "images.csv:1: column colour: unknown column"),
    ("points.csv", "point,role,", "point,", "points.csv:1: column role: missing"),
    ("images.csv", "1002,dmc", "1001,dmc", "images.csv:3: column image: duplicate image id '1001' (first on line 2)"),
    ("points.csv", "8,tie", "7,tie", "points.csv:8: column point: duplicate point id '7' (first on line 7)"),
    ("observations.csv", "1002,7,", "1003,7,", "observations.csv:10: column image: unknown image id '1003'"),
    ("observations.csv", "1002,8,", "1002,99,", "observations.csv:11: column point: unknown point id '99'"),
    ("observations.csv", "1002,8,50.0", "1002,7,50.0",
     "observations.csv:11: column point: point '7' is observed twice in image '1002' (first on line 10)"),
    ("images.csv", "1002,dmc", "1002,ucx", "images.csv:3: column camera: unknown camera id 'ucx'"),
    ("points.csv", "500400.123", "nan", "points.csv:2: column X_m: 'nan': expected a finite number"),
    ("observations.csv", "3840.5", "NaN", "observations.csv:2: column x_px: 'NaN': expected a finite number"),
    ("observations.csv", "3840.5", "", "observations.csv:2: column x_px: empty: a value is needed here"),
    ("observations.csv", "3840.5", "99999", "observations.csv:2: column x_px: (99999.0, 6912.25) lies outside the image"),
    ("observations.csv", "4000.0,5000.0,0.75", "4000.0,5000.0,-1",
     "observations.csv:7: column sigma_px: -1: expected a positive number"),
    ("cameras.csv", "120.0", "-120.0", "cameras.csv:2: column c_mm: -120.0: expected a positive number"),
    ("cameras.csv", ",7680,", ",7680.5,", "cameras.csv:2: column width_px: 7680.5: expected a whole number"),
    ("points.csv", "A1,control", "A1,contrl", "points.csv:2: column role: 'contrl' is not one of tie, control, check"),
    ("points.csv", "C1,check,500455.5", "C1,check,",
     "points.csv:6: column X_m: a check point needs all three surveyed coordinates"),
    ("points.csv", "7,tie,,,,,,", "7,tie,,,,0.1,,", "points.csv:7: column sigma_X_m: a tie point has no surveyed coordinates"),
    ("points.csv", "A2,control,500500.0,5400200.0,,0.03,0.03,", "A2,control,500500.0,5400200.0,,,,",
     "points.csv:3: column sigma_X_m: a control point needs σ of at least one coordinate"),
    ("points.csv", "A1,control,500400.123", "A1,control,", "points.csv:2: column X_m: empty, but its σ is given"),
    ("images.csv", "1500.0,", ",", "images.csv:2: column X0_m: a projection centre is given whole"),
    ("images.csv", "1002,dmc,500723.456", "1002,dmc,500723.456,1", "images.csv:3: column None"),
]


@pytest.mark.parametrize("fname, old, new, expected", CASES, ids=[c[3].split(":")[0] + ":" + c[3].split(": ")[1] for c in CASES])
def test_each_validation_error_names_file_line_and_column(tmp_path, fname, old, new, expected):
    folder = make_block(tmp_path / "b")
    path = folder / fname
    path.write_text(_edit(path.read_text(), old, new))
    before = digest(folder)
    errors = _errors(folder)
    assert digest(folder) == before  # inputs are never modified
    if expected.endswith("column None"):  # a row with a field too many: file and line, no column
        assert any(e.startswith(str(folder / "images.csv") + ":3: has 9 fields, the header has 8") for e in errors), errors
        return
    assert any(e.startswith(str(folder / expected.split(":")[0])) and expected.split(":", 1)[1] in e for e in errors), errors


def test_exterior_orientation_priors_per_component(tmp_path):
    images = ("image,camera,X0_m,Y0_m,Z0_m,omega_gon,phi_gon,kappa_gon,sigma_X0_m,sigma_Y0_m,sigma_Z0_m,name\n"
              "1001,dmc,500123.456,5400001.25,1500.0,0.1234,-0.0567,100.0,0,0,0,DSC_1001.JPG\n"
              "1002,dmc,500723.456,5400002.5,1501.125,-0.25,0.0,99.875,,0.5,,DSC_1002.JPG\n")
    b = read_block(make_block(tmp_path / "b", **{"images.csv": images}))
    np.testing.assert_array_equal(b.images.sigma_center[0], [0, 0, 0])  # fixed
    assert np.isnan(b.images.sigma_center[1, 0]) and b.images.sigma_center[1, 1] == 0.5
    assert list(b.images.name) == ["DSC_1001.JPG", "DSC_1002.JPG"]
    out = write_block(b, tmp_path / "out")
    for row_a, row_b in zip(_cells(images), _cells((out / "images.csv").read_text())):
        assert row_a.keys() == row_b.keys() and all(_same_cell(row_a[k], row_b[k]) for k in row_a)
    bad = images.replace("1002,dmc,500723.456,5400002.5,1501.125", "1002,dmc,,,")
    errors = _errors(make_block(tmp_path / "c", **{"images.csv": bad}))
    assert any(e.endswith("images.csv:3: column sigma_Y0_m: σ of a projection centre that is not given") for e in errors), errors


def test_missing_manifest_and_table(tmp_path):
    folder = make_block(tmp_path / "b")
    (folder / "points.csv").unlink()
    assert any("points.csv: missing" in e for e in _errors(folder))
    (folder / "block.toml").unlink()
    assert any("block.toml: missing" in e for e in _errors(folder))


def test_errors_are_all_collected(tmp_path):
    folder = make_block(tmp_path / "b")
    p = folder / "points.csv"
    p.write_text(_edit(_edit(p.read_text(), "A1,control", "A1,contrl"), "500400.123", "x"))
    errors = _errors(folder)
    assert len(errors) == 2
    assert any("'x' is not a number" in e for e in errors) and any("'contrl' is not one of" in e for e in errors)


def test_validate_command(tmp_path, capsys):
    folder = make_block(tmp_path / "b")
    assert main(["validate", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "images: 2" in out and "control: 1 fixed, 1 full, 1 height, 1 planimetric" in out and "1 check" in out
    assert main(["validate", str(folder), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["valid"] and summary["observations"] == 12
    assert summary["rays_per_point"] == {"1": 2, "2": 5}
    # A2 and A3 have one ray, but their planimetric or height control determines the rest
    assert summary["points_that_cannot_be_determined"] == {}
    p = folder / "points.csv"
    p.write_text(_edit(p.read_text(), "A1,control", "A1,contrl"))
    assert main(["validate", str(folder)]) == 1
    err = capsys.readouterr().err
    assert f"{folder / 'points.csv'}:2: column role: 'contrl' is not one of" in err


def test_summary_finds_images_that_cannot_be_oriented(tmp_path):
    obs = "image,point,x_px,y_px,sigma_px\n1001,A1,1,1,\n1001,7,2,2,\n1001,8,3,3,\n1002,A1,1,1,\n1002,7,2,2,\n"
    b = read_block(make_block(tmp_path / "b", **{"observations.csv": obs}))
    s = summarise(b)
    assert s.unorientable == {
        "1001": "only 2 of its 3 points are control points or seen in another image, at least 3 are needed",
        "1002": "2 observed point(s), at least 3 are needed",
    }
    assert "8" in s.undetermined and s.undetermined["8"].startswith("one ray")


def test_block_files_describe_their_conventions(tmp_path):
    b = read_block(make_block(tmp_path / "b"))
    text = block_files(b)["block.toml"]
    for needle in ('rotation = "omega-phi-kappa"', 'zero = "aerial"', 'angle_unit = "gon"', 'image_coordinates = "pixel"',
                   'pixel_origin = "corner"', "sigma_image_px = 0.5", 'axes = ["east", "north", "up"]'):
        assert needle in text
