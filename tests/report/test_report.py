"""The report of an adjustment (ba.report) and ``ba adjust`` (ba.cli.adjust), on DBAT's
Strasbourg block: the JSON schema, angles in the requested sequence and unit, DBAT's check
point differences, σ0 and residual statistics, CSV tables with units, atomic writing, and
the exit codes."""

import csv
import dataclasses
import hashlib
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import ba.report as report
from ba import AdjustOptions, adjust
from ba.adjustment.results.provenance import input_provenance
from ba.block.io.atomic import OutputExistsError
from ba.block.io.blockfile import read_block, write_block
from ba.cli.main import main
from ba.conventions import rotation as rot
from ba.conventions.units import rad_from

REPO = Path(__file__).resolve().parents[2]
SXB = REPO / "datasets" / "strasbourg"
RING = REPO / "datasets" / "synthetic-terrestrial-ring"
REFERENCE = json.loads((SXB / "reference.json").read_text(encoding="utf-8"))
DBAT = REFERENCE["results"]["dbat"]
DBAT_EO = {e["image"]: e for e in DBAT["exterior_orientation"]["images"]}


def _has_initial() -> bool:
    try:
        import ba.adjustment.initial  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def sxb_folder(tmp_path_factory) -> Path:
    """The shipped Strasbourg block; where ba.initial (resection) is not there yet, a copy
    with DBAT's exterior orientation perturbed by a few metres and 0.5° as approximations."""
    if _has_initial():
        return SXB
    block = read_block(SXB)
    order = [DBAT_EO[i] for i in block.images.id]
    rng = np.random.default_rng(4)
    centers = np.array([[e["X0_m"], e["Y0_m"], e["Z0_m"]] for e in order]) + rng.normal(0.0, 3.0, (len(order), 3))
    angles_deg = np.array([[e["omega_deg"], e["phi_deg"], e["kappa_deg"]] for e in order]) + rng.normal(0.0, 0.5, (len(order), 3))
    images = dataclasses.replace(block.images, center_in_object=centers, rotation_params=rad_from(angles_deg, "deg"))
    folder = tmp_path_factory.mktemp("sxb") / "strasbourg-approximate"
    write_block(block.replace(images=images), folder)
    return folder


@pytest.fixture(scope="module")
def sxb_block(sxb_folder):
    return read_block(sxb_folder)


@pytest.fixture(scope="module")
def sxb_result(sxb_block):
    return adjust(sxb_block, AdjustOptions())


@pytest.fixture(scope="module")
def sxb_report(sxb_result, sxb_folder, tmp_path_factory) -> Path:
    return report.write_report(sxb_result, tmp_path_factory.mktemp("rep") / "out", source=sxb_folder)


def _json(folder: Path) -> dict:
    return json.loads((folder / "report.json").read_text(encoding="utf-8"))


def _csv(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


# --------------------------------------------------------------------------------------
# report.json


def test_report_json_has_the_schema_of_issue_4(sxb_report):
    d = _json(sxb_report)
    assert d["schema"] == "ba-report/1"
    for key, kind in [("sigma0", float), ("sigma0_px", float), ("redundancy", int), ("converged", bool), ("reason", str),
                      ("iterations", int), ("history", list), ("rotation", str), ("zero", str), ("unit", str),
                      ("angles_parameterisation", dict), ("observations", dict), ("unknowns", dict), ("images", list),
                      ("points", list), ("control_points", list), ("check_points", list), ("check_point_rms", dict),
                      ("singular_images", list), ("warnings", list), ("provenance", dict), ("timings_s", dict)]:
        assert isinstance(d[key], kind), key
    assert d["converged"] is True and d["rotation"] == "manifold" and d["zero"] == "aerial" and d["unit"] == "deg"
    assert d["angles_parameterisation"] == {"name": "omega-phi-kappa", "zero": "aerial", "parameters": ["omega", "phi", "kappa"],
                                            "angular": True, "unit": "deg", "matrix": "M = R_photo_from_object"}
    assert d["observations"] == {"image_coordinates": 2392, "control_coordinates": 42, "exterior_orientation": 0, "total": 2434}
    assert d["unknowns"] == {"exterior_orientation": 30, "object_points": 1143, "total": 1173}
    assert all(set(h) == {"iteration", "cost", "step", "lambda"} for h in d["history"]) and len(d["history"]) == d["iterations"]
    assert [e["name"] for e in d["images"]] == ["1", "2", "3", "4", "5"]
    for e in d["images"]:
        assert e["file"] == DBAT_EO[e["name"]]["name"]
        for key in ("center", "angles", "sigma_center", "sigma_angles"):
            assert len(e[key]) == 3 and all(isinstance(v, float) for v in e[key]), key
        # ω–Y0 ≈ −100 % and φ–X0 ≈ +100 % in every photo, as DBAT prints
        pairs = {tuple(c["parameters"]): c["r"] for c in e["correlations"]}
        assert set(pairs) == {("X0", "phi"), ("Y0", "omega")}
        assert pairs["X0", "phi"] > 0.99 and pairs["Y0", "omega"] < -0.99
    assert len(d["points"]) == 381 and {"id", "role", "X", "Y", "Z", "sigma", "rays", "rms_px"} <= set(d["points"][0])
    assert [c["id"] for c in d["check_points"]] == ["410", "351"]
    assert all({"id", "dX", "dY", "dZ"} <= set(c) for c in d["check_points"])
    assert len(d["control_points"]) == 14 and d["singular_images"] == [] and d["angles_near_singularity"] == []
    assert any("correlated above 95 %" in w for w in d["warnings"])
    prov = d["provenance"]
    assert prov["ba_version"] and prov["gtsam_version"] and prov["numpy_version"] == np.__version__
    assert prov["options"]["rotation"] == "manifold" and prov["input"]["files"].keys() >= {"block.toml", "observations.csv"}
    assert "NaN" not in (sxb_report / "report.json").read_text(encoding="utf-8")


def test_sigma0_redundancy_and_eo_are_dbats(sxb_result, sxb_report):
    d = _json(sxb_report)
    assert round(d["sigma0"], 4) == DBAT["sigma0"] and d["redundancy"] == DBAT["redundancy"]
    assert round(d["sigma0_px"], 6) == pytest.approx(DBAT["sigma0_px"], abs=2e-6)
    cmp = report.reference_differences(sxb_result, REFERENCE)
    assert len(cmp["images"]) == 5
    for e in cmp["images"]:
        assert np.max(np.abs(e["d_center_m"])) < 5e-5  # 0.05 mm
        assert np.max(np.abs(e["d_angles"])) < 2e-6  # deg
        assert np.allclose(e["center_sigma_ratio"], 1.0, atol=0.01) and np.allclose(e["angle_sigma_ratio"], 1.0, atol=0.01)


def test_check_point_differences_agree_with_dbats_report(sxb_report):
    d = _json(sxb_report)
    got = {c["id"]: [round(c[k], 3) for k in ("dX", "dY", "dZ")] for c in d["check_points"]}
    assert got == {"351": [0.167, 0.008, -0.459], "410": [0.096, -0.296, 0.136]}
    assert round(d["check_point_rms"]["xyz"], 3) == 0.421  # DBAT: "RMS: 0.421 ou (from 2 items)"
    assert round(d["control_point_rms"]["xyz"], 3) == 0.035  # DBAT: "RMS: 0.035 ou (from 14 items)"
    ref = {c["point"]: c for c in DBAT["control_points"]}
    for c in d["control_points"]:
        assert [round(v, 3) for v in (c["dX"], c["dY"], c["dZ"])] == pytest.approx(ref[c["id"]]["difference_m"], abs=1.01e-3)
        assert c["surveyed"] == ref[c["id"]]["prior_m"]
    text = (sxb_report / "report.txt").read_text(encoding="utf-8")
    assert "351   B4.6     0.167    0.008   -0.459    0.488" in text
    assert "410   B3.11    0.096   -0.296    0.136    0.340" in text
    assert "XYZ 0.421 m (from 2 points)" in text


def test_residual_and_precision_statistics_are_dbats(sxb_report):
    d = _json(sxb_report)
    r, ref = d["residuals"], DBAT["residuals"]
    assert round(r["overall_rms_px"], 3) == ref["overall_point_rms_px"]
    assert (round(r["max_mark"]["value_px"], 3), r["max_mark"]["point"], r["max_mark"]["image"]) == (2.729, "563", "5")
    for key in ("min_point_rms", "max_point_rms"):
        assert {**r[key], "value_px": round(r[key]["value_px"], 3)} == ref[key]
    for key in ("min_image_rms", "max_image_rms"):
        assert {**r[key], "value_px": round(r[key]["value_px"], 3)} == ref[key]
    p = d["point_precision"]  # DBAT: total σ 0.052 (422) to 0.64 (65265); max σX 0.18, σY 0.095, σZ 0.61
    assert (round(p["min_total_sigma"]["value"], 3), p["min_total_sigma"]["point"]) == (0.052, "422")
    assert (round(p["max_total_sigma"]["value"], 2), p["max_total_sigma"]["point"]) == (0.64, "65265")
    assert (round(p["max_sigma_X"]["value"], 2), p["max_sigma_X"]["point"]) == (0.18, "65265")
    assert (round(p["max_sigma_Y"]["value"], 3), p["max_sigma_Y"]["point"]) == (0.095, "65297")
    assert (round(p["max_sigma_Z"]["value"], 2), p["max_sigma_Z"]["point"]) == (0.61, "65561")
    assert p["points_with_correlation_above_95"] == 0
    by_id = {e["name"]: e for e in d["images"]}
    assert by_id["2"]["points"] == 262 and by_id["5"]["points"] == 189 and by_id["5"]["max_residual_point"] == "563"


def test_report_text_carries_what_a_photogrammetrist_signs(sxb_report):
    text = (sxb_report / "report.txt").read_text(encoding="utf-8")
    for line in ["      Sigma0:              1.1786", "      Redundancy:          1261",
                 "      Unknowns:            1173 (30 exterior orientation, 1143 object points)",
                 "      Observations:        2434 (2392 image coordinates, 42 control coordinates, 0 exterior orientation)",
                 "      Rank:                ok", "      Singular images:     none",
                 "      Overall RMS:         1.101 px over 1196 marks",
                 "      Largest mark:        2.729 px (point 563 on image 5)"]:
        assert line + "\n" in text, line
    assert "Sigma0 (pixels):     0.589299 " in text and "Input SHA-256:" in text and "gtsam 4." in text
    # every EO value ± σ, as DBAT prints them (photo 1: omega 0.829772 ± 0.0209 deg, Xc 999660.940086 ± 0.465)
    assert "omega =           0.829772 deg ± 0.0209 deg" in text
    assert "kappa =         -89.914549 deg ± 0.00234 deg" in text
    assert "X0    =      999660.940086 m   ± 0.465 m" in text
    assert "correlations over 95 %: X0–phi +99.9 %, Y0–omega -100.0 %" in text
    assert len(re.findall(r"^      Image \d \(", text, flags=re.M)) == 5
    # 381 points listed: one line each, none of the statistics-only form
    assert "\n      65265 tie " in text and "all are in points.csv" not in text


def test_large_blocks_list_statistics_and_the_worst_points(sxb_result):
    d = sxb_result.to_dict()
    full = report.text_from_dict(d)
    short = report.text_from_dict(d, max_points=100, worst=5)
    assert "381 points: all are in points.csv; the 5 with the largest RMS residual:" in short
    assert len(short.splitlines()) < len(full.splitlines()) - 300
    worst_rms = short.split("largest RMS residual:")[1].splitlines()[2]
    assert worst_rms.split()[0] == "590"  # DBAT's largest point RMS, 1.956 px


def test_the_typed_results_give_their_parts_of_report_json(sxb_result):
    d = sxb_result.to_dict(unit="gon")
    assert sxb_result.images.to_dict("gon") == d["images"]
    assert sxb_result.points.to_dict() == d["points"]
    assert sxb_result.marks.to_dict() == d["residuals"]
    # the arrays behind them: DBAT's largest point RMS is point 590's, 1.956 px
    points = sxb_result.points
    worst = int(np.nanargmax(points.rms_px))
    assert points.id[worst] == "590" and points.rms_px[worst] == pytest.approx(1.956, abs=5e-4)
    images, marks = sxb_result.images, sxb_result.marks
    assert images.marks.sum() == len(marks)
    for i in range(len(images)):
        mine = marks.image == i
        assert images.rms_px[i] == pytest.approx(np.sqrt(np.mean(marks.length_px[mine] ** 2)), rel=1e-12)
        k = np.flatnonzero(mine)[np.argmax(marks.length_px[mine])]
        assert images.max_residual_px[i] == marks.length_px[k] and images.max_residual_point[i] == marks.point_id[k]


# --------------------------------------------------------------------------------------
# units and parameterisations


def test_angles_in_the_requested_sequence_and_unit(sxb_folder, tmp_path, capsys):
    out = tmp_path / "kpo"
    assert main(["adjust", str(sxb_folder), "--out", str(out), "--rotation", "kappa-phi-omega", "--unit", "gon", "--quiet"]) == 0
    d = _json(out)
    assert d["rotation"] == "kappa-phi-omega" and d["unit"] == "gon"
    assert d["angles_parameterisation"]["parameters"] == ["kappa", "phi", "omega"]
    for e in d["images"]:
        ref = DBAT_EO[e["name"]]
        expected = rot.convert([ref["omega_deg"], ref["phi_deg"], ref["kappa_deg"]], "omega-phi-kappa", "kappa-phi-omega",
                               unit="deg")
        expected_gon = np.asarray(expected) * 400 / 360
        assert e["angles"] == pytest.approx(expected_gon, abs=3e-6)  # DBAT's 1e-6° digits, in gon
        assert 0 < e["sigma_angles"][0] < 0.01  # κ is the best determined angle, a few mgon
    rows = _csv(out / "images.csv")
    assert list(rows[0])[6:9] == ["kappa_gon", "phi_gon", "omega_gon"]
    assert float(rows[0]["kappa_gon"]) == d["images"][0]["angles"][0]
    text = (out / "report.txt").read_text(encoding="utf-8")
    k1 = d["images"][0]["angles"][0]
    assert f"kappa = {k1:>18.6f} gon ± " in text and "Exterior orientation (kappa-phi-omega, aerial zero; angles in gon" in text
    # the adjusted block is written in the run's sequence and unit
    assert "rotation = \"kappa-phi-omega\"" in (out / "block" / "block.toml").read_text(encoding="utf-8")
    assert "angle_unit = \"gon\"" in (out / "block" / "block.toml").read_text(encoding="utf-8")


def test_sigma_of_angles_follow_the_unit(sxb_result):
    deg = sxb_result.to_dict(unit="deg")
    gon = sxb_result.to_dict(unit="gon")
    rad = sxb_result.to_dict(unit="rad")
    for a, b, c in zip(deg["images"], gon["images"], rad["images"]):
        assert np.allclose(np.array(a["angles"]) * 400 / 360, b["angles"], rtol=1e-14, atol=1e-14)
        assert np.allclose(np.array(a["sigma_angles"]) * 400 / 360, b["sigma_angles"], rtol=1e-14)
        assert np.allclose(np.radians(a["sigma_angles"]), c["sigma_angles"], rtol=1e-14)
        assert a["center"] == b["center"] and a["sigma_center"] == b["sigma_center"]


def test_a_non_angle_parameterisation_reports_its_parameters(sxb_block):
    d = adjust(sxb_block, AdjustOptions(rotation="quaternion", unit="gon")).to_dict()
    ap = d["angles_parameterisation"]
    assert ap["name"] == "quaternion" and ap["parameters"] == ["w", "x", "y", "z"] and not ap["angular"] and ap["unit"] is None
    for e in d["images"]:
        assert len(e["angles"]) == 4 and np.linalg.norm(e["angles"]) == pytest.approx(1.0, abs=1e-12)
        ref = DBAT_EO[e["name"]]
        M = rot.to_matrix([ref["omega_deg"], ref["phi_deg"], ref["kappa_deg"]], "omega-phi-kappa", unit="deg")
        assert rot.to_matrix(e["angles"], "quaternion") == pytest.approx(M, abs=1e-7)
    assert "dimensionless parameters" in report.text_from_dict(d)


# --------------------------------------------------------------------------------------
# CSV tables and the adjusted block


def test_csv_tables_parse_and_carry_units(sxb_report):
    units = ("_m", "_px", "_deg")
    unitless = {"image", "name", "camera", "point", "role", "label", "points", "rays", "normalised_residual",
                "redundancy_x", "redundancy_y", "w_x", "w_y", "t2"}  # the tests of each mark: dimensionless
    images, points, residuals = (_csv(sxb_report / n) for n in ("images.csv", "points.csv", "residuals.csv"))
    assert len(images) == 5 and len(points) == 381 and len(residuals) == 1196
    for rows in (images, points, residuals):
        for col in rows[0]:
            assert col in unitless or col.endswith(units), col
    columns = ["image", "point", "x_residual_px", "y_residual_px", "residual_px", "sigma_px", "normalised_residual"]
    tests = ["redundancy_x", "redundancy_y", "w_x", "w_y", "t2", "mdb_x_px", "mdb_y_px", "mdb_effect_m"]  # each mark's (issue 15)
    assert list(residuals[0]) == columns + tests
    # the redundancy numbers of the marks and of the control points' coordinates sum to the
    # redundancy; w = v / (σ sqrt(r_i)) of each coordinate
    marks = sum(float(r["redundancy_x"]) + float(r["redundancy_y"]) for r in residuals)
    reliability = json.loads((sxb_report / "report.json").read_text(encoding="utf-8"))["reliability"]
    assert reliability["redundancy_sum"] == pytest.approx(1261, abs=1e-8) and 1200 < marks < 1261
    r0 = residuals[0]
    assert float(r0["w_x"]) == pytest.approx(float(r0["x_residual_px"]) / float(r0["sigma_px"])
                                             / math.sqrt(float(r0["redundancy_x"])), rel=1e-9)
    assert {"X0_m", "omega_deg", "sigma_omega_deg", "sigma_Z0_m", "rms_px"} <= set(images[0])
    assert {"X_m", "sigma_Z_m", "rays", "rms_px", "dX_m"} <= set(points[0])
    for r in residuals:
        x, y, length, s, n = (float(r[k]) for k in columns[2:7])
        assert math.hypot(x, y) == pytest.approx(length, rel=1e-12) and n == pytest.approx(length / s, rel=1e-12)
    lengths2 = np.array([float(r["residual_px"]) ** 2 for r in residuals])
    assert math.sqrt(lengths2.mean()) == pytest.approx(1.101, abs=5e-4)
    p351 = next(p for p in points if p["point"] == "351")
    assert [round(float(p351[k]), 3) for k in ("dX_m", "dY_m", "dZ_m")] == [0.167, 0.008, -0.459]
    assert float(next(p for p in points if p["point"] == "65231")["dX_m"] or "nan") != 0  # a tie point: empty
    assert next(p for p in points if p["point"] == "65231")["dX_m"] == ""


def test_the_adjusted_block_adjusts_again_to_the_same_result(sxb_report, sxb_result):
    again_block = read_block(sxb_report / "block")
    original = read_block(SXB)
    ctrl = original.points.role != "tie"
    # the observations are as they were: surveyed control and check coordinates, their σ, the marks
    assert np.array_equal(again_block.points.coordinates[ctrl], original.points.coordinates[ctrl])
    assert np.array_equal(again_block.points.sigma, original.points.sigma, equal_nan=True)
    assert np.array_equal(again_block.observations.pixel_px, original.observations.pixel_px)
    again = adjust(again_block, AdjustOptions())
    assert again.converged and again.sigma0 == pytest.approx(sxb_result.sigma0, rel=1e-9)
    assert np.allclose(again.points.check_differences_m, sxb_result.points.check_differences_m, atol=1e-7, equal_nan=True)
    assert np.allclose(again.block.images.center_in_object, sxb_result.block.images.center_in_object, atol=1e-6)


def test_the_report_is_the_same_on_every_run_but_its_date_and_timings(sxb_result, sxb_folder, tmp_path):
    a = report.write_report(sxb_result, tmp_path / "a", source=sxb_folder)
    b = report.write_report(sxb_result, tmp_path / "b", source=sxb_folder)
    da, db = _json(a), _json(b)
    for d in (da, db):
        del d["provenance"]["created"], d["timings_s"]
    assert da == db
    for name in ("images.csv", "points.csv", "residuals.csv", "block/images.csv", "block/points.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name

    def body(p):
        return [line for line in (p / "report.txt").read_text(encoding="utf-8").splitlines()
                if "Created:" not in line and "Execution times:" not in line]

    assert body(a) == body(b)


def test_input_hash_is_the_sha256sum_listing(sxb_folder):
    prov = input_provenance(sxb_folder)
    assert sorted(prov["files"]) == ["block.toml", "cameras.csv", "images.csv", "observations.csv", "points.csv"]
    listing = "".join(f"{hashlib.sha256((Path(sxb_folder) / n).read_bytes()).hexdigest()}  {n}\n" for n in sorted(prov["files"]))
    assert prov["sha256"] == hashlib.sha256(listing.encode()).hexdigest()


# --------------------------------------------------------------------------------------
# atomic writing


def test_an_existing_output_is_refused_unless_overwrite(sxb_result, tmp_path, sxb_folder, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(OutputExistsError):
        report.write_report(sxb_result, out)
    assert main(["adjust", str(sxb_folder), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "exists and is not empty" in err and "iteration" not in err  # refused before any solving
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    # a folder that is not a report folder (no .ba-output) is not replaced, even with overwrite (issue 13)
    with pytest.raises(OutputExistsError, match="is not an output folder of ba adjust"):
        report.write_report(sxb_result, out, overwrite=True)
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    (out / "keep.txt").unlink()
    report.write_report(sxb_result, out)
    report.write_report(sxb_result, out, overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == sorted(n.rstrip("/") for n in report.REPORT_FILES)
    # an empty folder is fine
    (tmp_path / "empty").mkdir()
    report.write_report(sxb_result, tmp_path / "empty")


def test_a_failure_leaves_nothing(sxb_result, tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise OSError("disk full")

    import ba.report.files

    monkeypatch.setattr(ba.report.files, "write_block_files", fail)
    with pytest.raises(OSError, match="disk full"):
        report.write_report(sxb_result, tmp_path / "new")
    assert list(tmp_path.iterdir()) == []  # neither the folder nor a temporary one
    old = tmp_path / "old"
    old.mkdir()
    (old / "report.txt").write_text("the previous report")
    (old / ".ba-output").write_text(report.files.REPORT_MARKER.text())  # a report folder: overwrite may replace it
    with pytest.raises(OSError, match="disk full"):
        report.write_report(sxb_result, old, overwrite=True)
    assert [p.name for p in tmp_path.iterdir()] == ["old"] and (old / "report.txt").read_text() == "the previous report"
    assert sorted(p.name for p in old.iterdir()) == [".ba-output", "report.txt"]


# --------------------------------------------------------------------------------------
# ba adjust: exit codes


def test_cli_converged_exits_0_with_a_summary(sxb_folder, tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["adjust", str(sxb_folder), "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "converged after" in cap.out and "sigma0 1.1786" in cap.out and "redundancy 1261" in cap.out
    assert "check points: 2, RMS dX 0.136 dY 0.210 dZ 0.338 m, XYZ 0.421 m" in cap.out
    assert "singular images: none" in cap.out
    assert "iteration   1:" in cap.err  # the iteration log on stderr
    assert _json(out)["provenance"]["input"]["folder"] == str(sxb_folder)
    assert main(["adjust", str(sxb_folder), "--out", str(tmp_path / "quiet"), "--quiet"]) == 0
    assert "iteration" not in capsys.readouterr().err


def test_cli_bad_block_exits_1_with_file_and_line(tmp_path, capsys):
    bad = tmp_path / "bad"
    shutil.copytree(SXB, bad)
    text = (bad / "images.csv").read_text(encoding="utf-8")
    (bad / "images.csv").write_text(text.replace("omega_deg", "omega_gon"), encoding="utf-8")
    assert main(["adjust", str(bad), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert f"{bad}/images.csv:1: column omega_gon: unit gon is inconsistent with the block" in err
    assert "not a valid block (1 problem(s))" in err
    assert not (tmp_path / "out").exists()


def test_cli_block_that_cannot_be_adjusted_exits_1(sxb_folder, tmp_path, capsys):
    block = read_block(sxb_folder)
    roles = np.where(block.points.role == "control", "tie", block.points.role)
    sigma = np.where((roles == "tie")[:, None], np.nan, block.points.sigma)
    free = block.replace(points=dataclasses.replace(block.points, role=roles, sigma=sigma))
    write_block(free, tmp_path / "free")
    assert main(["adjust", str(tmp_path / "free"), "--out", str(tmp_path / "out"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ba adjust: ") and "datum defect" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_cli_not_converged_exits_3_and_writes_the_report(tmp_path, capsys):
    out = tmp_path / "ring"
    assert main(["adjust", str(RING), "--out", str(out), "--rotation", "omega-phi-kappa", "--quiet"]) == 3
    cap = capsys.readouterr()
    assert "NOT CONVERGED" in cap.out and "singular images: R01, R09" in cap.out
    d = _json(out)
    assert d["converged"] is False and "rank defect" in d["reason"] and d["singular_images"] == ["R01", "R09"]
    assert d["images"][0]["sigma_center"] == [None, None, None]
    text = (out / "report.txt").read_text(encoding="utf-8")
    assert "NOT CONVERGED" in text.splitlines()[1] and "Rank:                defect" in text
    # the same ring with the terrestrial definition of phi-omega-kappa converges
    assert main(["adjust", str(RING), "--out", str(tmp_path / "pok"), "--rotation", "phi-omega-kappa",
                 "--zero", "terrestrial", "--quiet"]) == 0
    assert _json(tmp_path / "pok")["zero"] == "terrestrial"
    # a manifold run reports in the block's sequence (omega-phi-kappa), counted from the zero asked for
    assert main(["adjust", str(RING), "--out", str(tmp_path / "mf"), "--zero", "terrestrial", "--quiet"]) == 0
    d = _json(tmp_path / "mf")
    assert d["rotation"] == "manifold" and d["angles_parameterisation"]["name"] == "omega-phi-kappa"
    assert d["zero"] == "terrestrial"
    assert d["angles_near_singularity"] == ["R01", "R09"]  # the views along ±X: φ = ±100 gon, still
    # or in the sequence asked for: phi-omega-kappa from the terrestrial zero has every level view at ω ≈ 0
    assert main(["adjust", str(RING), "--out", str(tmp_path / "mf2"), "--zero", "terrestrial",
                 "--report-rotation", "phi-omega-kappa", "--quiet"]) == 0
    d = _json(tmp_path / "mf2")
    assert d["rotation"] == "manifold" and d["angles_parameterisation"]["parameters"] == ["phi", "omega", "kappa"]
    assert d["angles_near_singularity"] == [] and all(abs(e["angles"][1]) < 2 for e in d["images"])
    assert any("are reported in omega-phi-kappa" in w for w in _json(tmp_path / "mf")["warnings"])


def test_cli_iteration_limit_exits_3(sxb_folder, tmp_path, capsys):
    out = tmp_path / "one"
    assert main(["adjust", str(sxb_folder), "--out", str(out), "--max-iterations", "1", "--quiet"]) == 3
    d = _json(out)
    assert d["converged"] is False and d["iterations"] == 1 and "not converged" in d["reason"]
    assert "NOT CONVERGED" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--rotation", "xyz"], "--rotation: 'xyz' is not one of manifold"),
    (["--unit", "grad"], "argument --unit: invalid choice"),
    (["--max-iterations", "0"], "--max-iterations: expected at least 1"),
    (["--robust-threshold", "-1"], "is not a positive number"),
    (["--report-rotation", "nope"], "--report-rotation: unknown rotation parameterisation"),
])
def test_cli_bad_arguments_exit_2_in_one_line(argv, message, tmp_path, capsys):
    assert main(["adjust", str(SXB), "--out", str(tmp_path / "out")] + argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_points_carry_the_largest_angle_between_their_rays(sxb_report):
    """points.csv's max_angle_deg: the largest angle between two rays of the point as lines, by
    hand from the adjusted centres and coordinates of images.csv and points.csv."""
    images = {r["image"]: np.array([float(r[k]) for k in ("X0_m", "Y0_m", "Z0_m")]) for r in _csv(sxb_report / "images.csv")}
    points = {r["point"]: r for r in _csv(sxb_report / "points.csv")}
    marks = _csv(sxb_report / "residuals.csv")
    p = "317"
    X = np.array([float(points[p][k]) for k in ("X_m", "Y_m", "Z_m")])
    rays = [(X - images[m["image"]]) / np.linalg.norm(X - images[m["image"]]) for m in marks if m["point"] == p]
    by_hand = max(np.degrees(np.arccos(min(1.0, abs(float(a @ b))))) for i, a in enumerate(rays) for b in rays[i + 1:])
    assert float(points[p]["max_angle_deg"]) == pytest.approx(by_hand, abs=1e-9)
