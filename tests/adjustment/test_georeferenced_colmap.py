"""A georeferenced COLMAP reconstruction (issue 14): a synthetic scene whose truth is in UTM
(EPSG:32632, around 500000 E, 5000000 N), its COLMAP model in an arbitrary frame (the truth
moved by a similarity with scale, rotation and offset, as SfM gives it) with noisy marks and a
perturbed start, six GCPs in an ODM ``gcp_list.txt`` and four check points in a control CSV
with a marks CSV. read_colmap -> georeference -> the check points merged -> adjust with
control: every check point within 3σ of the truth."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ba import adjust
from ba.adjustment import AdjustOptions
from ba.block.georeference import georeference
from ba.block.io.colmap import read_colmap
from ba.block.io.control import read_control_csv, read_gcp_list, read_marks_csv, with_ground_control
from ba.geometry.similarity import Similarity
from ba.studies.agreement import SyntheticColmapSpec, synthetic_reconstruction

CRS = "EPSG:32632"
SIGMA_SURVEY_M = 0.01
SIGMA_MARK_PX = 0.3
SIGMA_PX = 0.5
#: the truth's frame from the model's: scale 30 (the unit cube of points becomes some 60 m),
#: an arbitrary rotation, a UTM offset
UTM_FROM_MODEL = Similarity(30.0, Rotation.from_euler("zyx", [37.0, -12.0, 8.0], degrees=True).as_matrix(),
                            np.array([500123.25, 5000456.75, 312.5]))


def _spread(xyz: np.ndarray, n: int) -> list[int]:
    """Rows of ``n`` points of ``xyz`` spread over it (farthest-point order from the first)."""
    rows = [int(np.argmax(np.linalg.norm(xyz - xyz.mean(axis=0), axis=1)))]
    while len(rows) < n:
        rows.append(int(np.argmax(np.min(np.linalg.norm(xyz[:, None] - xyz[rows][None], axis=2), axis=1))))
    return rows


def _texts(*values: float) -> list[str]:
    """Numbers as text that reads back as the same floats."""
    return [repr(float(v)) for v in values]


def _exact_marks(rec, point_id: int) -> list[tuple[str, np.ndarray]]:
    """(image name, (u, v) px corner origin) of every mark of point3D ``point_id``."""
    out = []
    for image_id in sorted(rec.images):
        image = rec.image(image_id)
        out += [(image.name, np.array(p.xy)) for p in image.points2D if p.has_point3D() and p.point3D_id == point_id]
    return out


def _scene(folder: Path, *, checks_in_model: bool = False) -> dict[str, np.ndarray]:
    """Write the model, gcp_list.txt, checks.csv and check_marks.csv into ``folder``; the true
    UTM coordinates of the GCPs and check points by id. ``checks_in_model``: the check points
    stay tie points of the model (by their COLMAP point ids, the keys of the truth), as an
    independent check of a run on the command line, which takes control from the GCP file."""
    spec = SyntheticColmapSpec(model="SIMPLE_RADIAL", n_images=10, n_points=150, sigma_px=SIGMA_PX, seed=5)
    exact = synthetic_reconstruction(SyntheticColmapSpec(**{**spec.__dict__, "sigma_px": 0.0, "center_noise": 0.0,
                                                            "point_noise": 0.0, "rotation_noise_rad": 0.0}))
    model = synthetic_reconstruction(spec)  # the same scene (seeded), noisy marks and start
    ids = sorted(exact.points3D)
    xyz = np.array([exact.point3D(j).xyz for j in ids])
    chosen = [ids[r] for r in _spread(xyz, 10)]
    rng = np.random.default_rng(11)
    truth: dict[str, np.ndarray] = {}
    gcp_lines, check_lines, mark_lines = [CRS], ["id,X,Y,Z,sX,sY,sZ"], ["image,point,x_px,y_px"]
    for k, pid in enumerate(chosen):
        name = f"GCP{k + 1}" if k < 6 else f"CHK{k - 5}"
        key = str(pid) if k >= 6 and checks_in_model else name
        truth[key] = UTM_FROM_MODEL.apply(exact.point3D(pid).xyz[None])[0]
        surveyed = truth[key] + rng.normal(scale=SIGMA_SURVEY_M, size=3)
        marks = _exact_marks(exact, pid)
        for i in sorted(rng.choice(len(marks), size=5, replace=False)):  # marked in five images each
            image, uv = marks[i][0], marks[i][1] + rng.normal(scale=SIGMA_MARK_PX, size=2)
            if k < 6:  # ODM's pixel (0, 0) is the centre of the first pixel: corner origin - 0.5
                gcp_lines.append(" ".join(_texts(*surveyed, *(uv - 0.5))) + f" {image} {name}")
            else:
                mark_lines.append(",".join([image, name, *_texts(*uv)]))
        if k >= 6:
            check_lines.append(",".join([name, *_texts(*surveyed, *[SIGMA_SURVEY_M] * 3)]))
        if k < 6 or not checks_in_model:
            model.delete_point3D(pid)  # a surveyed target is no tie point of the reconstruction
    (folder / "model").mkdir()
    model.write(str(folder / "model"))
    for fname, lines in (("gcp_list.txt", gcp_lines), ("checks.csv", check_lines), ("check_marks.csv", mark_lines)):
        (folder / fname).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return truth


@pytest.fixture(scope="module")
def georeferenced(tmp_path_factory):
    folder = tmp_path_factory.mktemp("georeferenced")
    truth = _scene(folder)
    block = read_colmap(folder / "model", sigma_px=SIGMA_PX)
    moved, fit = georeference(block, read_gcp_list(folder / "gcp_list.txt"), sigma_m=SIGMA_SURVEY_M,
                              mark_sigma_px=SIGMA_MARK_PX)
    checks = read_marks_csv(folder / "check_marks.csv", read_control_csv(folder / "checks.csv", crs=CRS))
    merged = with_ground_control(moved, checks, mark_sigma_px=SIGMA_MARK_PX).block
    role = np.where(np.isin(merged.points.id, checks.point_ids), "check", merged.points.role)
    controlled = merged.replace(points=replace(merged.points, role=role))
    return truth, block, fit, controlled, adjust(controlled, AdjustOptions(datum="control"))


def test_the_gcps_move_the_model_into_utm(georeferenced) -> None:
    _, block, fit, controlled, _ = georeferenced
    assert block.object_frame == "local" and controlled.object_frame == CRS and fit.crs == CRS
    assert sorted(fit.point_ids) == [f"GCP{k}" for k in range(1, 7)] and fit.warnings == ()
    assert fit.similarity.scale == pytest.approx(UTM_FROM_MODEL.scale, rel=1e-2)
    assert fit.rms_m < 0.5  # the GCPs intersected in the perturbed start, before any adjustment
    roles = dict(zip(controlled.points.id, controlled.points.role))
    assert [roles[f"GCP{k}"] for k in range(1, 7)] == ["control"] * 6
    assert [roles[f"CHK{k}"] for k in range(1, 5)] == ["check"] * 4


def test_the_adjustment_with_control_is_statistically_sound(georeferenced) -> None:
    _, _, _, _, result = georeferenced
    assert result.converged, result.reason
    # σ0² ~ χ²_r / r: within 4 standard deviations sqrt(2 / r) of 1
    assert abs(result.sigma0**2 - 1.0) < 4 * np.sqrt(2.0 / result.redundancy)


def _check_points_within_3_sigma(truth: dict[str, np.ndarray], result) -> None:
    pts = result.points
    lines = []
    for k in range(1, 5):
        row = int(np.flatnonzero(pts.id == f"CHK{k}")[0])
        error = pts.coordinates[row] - truth[f"CHK{k}"]
        sigma = np.sqrt(np.diag(pts.covariance[row]))
        lines.append(f"CHK{k}: error {np.round(error, 4)} m, σ {np.round(sigma, 4)} m, "
                     f"|error| / σ {np.round(np.abs(error) / sigma, 2)}")
        assert np.all(np.isfinite(sigma)) and np.all(sigma > 0)
        assert np.all(np.abs(error) < 3 * sigma), "\n".join(lines)
    print("\n".join(lines))


def test_the_check_points_are_within_3_sigma_of_the_truth(georeferenced) -> None:
    truth, _, _, _, result = georeferenced
    _check_points_within_3_sigma(truth, result)


def test_with_the_camera_calibrated_too(georeferenced) -> None:
    """The model's f and k1 estimated with the poses and points, as pycolmap refines them."""
    truth, _, _, controlled, _ = georeferenced
    result = adjust(controlled.replace(opencv_calibration=("f", "k1")), AdjustOptions(datum="control"))
    assert result.converged, result.reason
    _check_points_within_3_sigma(truth, result)


def test_on_the_command_line_import_with_gcps_then_adjust(tmp_path, capsys) -> None:
    """``ba import colmap MODEL --gcp gcp_list.txt --out BLOCK`` then ``ba adjust BLOCK``: the
    GCPs control the adjustment, and four surveyed points that stayed tie points of the model
    come out within 3σ of their truth (their σ from the report's points.csv)."""
    import csv

    from ba.cli.main import main

    truth = _scene(tmp_path, checks_in_model=True)
    block, report = tmp_path / "block", tmp_path / "report"
    assert main(["import", "colmap", str(tmp_path / "model"), "--gcp", str(tmp_path / "gcp_list.txt"), "--gcp-sigma-m",
                 str(SIGMA_SURVEY_M), "--sigma-px", str(SIGMA_PX), "--out", str(block)]) == 0
    summary = capsys.readouterr().out
    assert f"georeferenced into {CRS} by a similarity from 6 GCPs" in summary
    assert main(["adjust", str(block), "--out", str(report), "--quiet"]) == 0
    rows = {r["point"]: r for r in csv.DictReader((report / "points.csv").open(encoding="utf-8"))}
    assert [rows[f"GCP{k}"]["role"] for k in range(1, 7)] == ["control"] * 6
    for pid, true in truth.items():
        if pid.startswith("GCP"):
            continue
        r = rows[pid]
        error = np.array([float(r[c]) for c in ("X_m", "Y_m", "Z_m")]) - true
        sigma = np.array([float(r[c]) for c in ("sigma_X_m", "sigma_Y_m", "sigma_Z_m")])
        assert np.all(sigma > 0) and np.all(np.abs(error) < 3 * sigma), (pid, error, sigma)
