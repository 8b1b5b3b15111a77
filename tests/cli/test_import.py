"""``ba import``: BAL, COLMAP and Bundler reconstructions through the command line into block
folders that ``ba validate`` accepts and ``ba adjust`` adjusts (Trafalgar to Ceres's final
cost), import -> export -> import to 1e-12, georeferencing by a gcp_list.txt, and every
refusal named with nothing written."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import ba
from ba.block.io import read_colmap
from ba.block.io.sfm import SfmProblem, write_bundler
from ba.block.model import Block
from ba.cli.main import main
from ba.conventions.rotation import exp_so3

REPO = Path(__file__).resolve().parents[2]
BAL = REPO / "datasets" / "bal"
TRAFALGAR = BAL / "problem-21-11315-pre.txt"


def adjusted(tmp_path: Path, block: Path, *extra: str) -> dict:
    """``ba adjust BLOCK`` (no covariances): its report.json."""
    report = tmp_path / f"{block.name}-report"
    assert main(["adjust", str(block), "--out", str(report), "--covariance", "none", "--quiet", *extra]) == 0
    return json.loads((report / "report.json").read_text(encoding="utf-8"))


def colmap_model(folder: Path, *, noise_px: float = 0.0, seed: int = 3) -> Path:
    """A small COLMAP model by pycolmap.synthesize_dataset (2 SIMPLE_RADIAL cameras, 10
    images, 60 points), its marks with Gaussian noise of ``noise_px``, written as text."""
    pycolmap = pytest.importorskip("pycolmap")
    options = pycolmap.SyntheticDatasetOptions()
    options.num_rigs, options.num_frames_per_rig, options.num_points3D = 2, 5, 60
    rec = pycolmap.synthesize_dataset(options)
    rng = np.random.default_rng(seed)
    for image in rec.images.values():
        for point in image.points2D:
            point.xy = point.xy + rng.normal(0.0, noise_px, 2)
    folder.mkdir()
    rec.write_text(str(folder))
    return folder


def bundler_scene(folder: Path, *, unplaced: bool = False) -> Path:
    """A Bundler v0.3 scene of 6 cameras 10 m from 80 points (noise 0.5 px) with its list.txt
    beside it; with ``unplaced`` a seventh camera that Bundler did not place (zeros)."""
    rng = np.random.default_rng(11)
    n, m = 6, 80
    X = np.column_stack([rng.uniform(-3, 3, m), rng.uniform(-3, 3, m), rng.uniform(-1.5, 1.5, m)])
    r = rng.normal(0.0, 0.08, (n, 3))
    t = np.column_stack([rng.uniform(-1, 1, (n, 2)), np.full(n, -10.0)])
    P = np.einsum("nij,mj->nmi", exp_so3(r), X) + t[:, None]
    xy = (900.0 * -P[..., :2] / P[..., 2:]).reshape(-1, 2) + rng.normal(0.0, 0.5, (n * m, 2))
    cam, pt = np.repeat(np.arange(n), m), np.tile(np.arange(m), n)
    focal = np.full(n, 900.0)
    registered = np.ones(n, dtype=bool)
    if unplaced:
        r, t, focal = np.vstack([r, np.zeros(3)]), np.vstack([t, np.zeros(3)]), np.append(focal, 0.0)
        registered = np.append(registered, False)
    problem = SfmProblem(r, t, focal, np.zeros(len(focal)), np.zeros(len(focal)), X, cam, pt, xy,
                         image_names=tuple(f"IMG_{i:02d}.jpg" for i in range(len(focal))), registered=registered)
    folder.mkdir()
    write_bundler(problem, folder / "bundle.out", folder / "list.txt")
    return folder / "bundle.out"


def test_bal_import_validate_adjust_reaches_ceres_final_cost(tmp_path, capsys):
    out = tmp_path / "trafalgar"
    assert main(["import", "bal", str(TRAFALGAR), "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    assert "BAL: 21 images (one RADIAL camera each: f, k1, k2 estimated), 11315 points, 36455 observations" in summary
    assert "observations of points behind their camera at the start: 0 (kept" in summary
    assert "image size: each image is the smallest even width" in summary
    assert f"ba adjust {out} --out {out}-report --datum inner" in summary
    assert main(["validate", str(out)]) == 0
    report = adjusted(tmp_path, out, "--datum", "inner")
    reference = json.loads((BAL / "reference.json").read_text(encoding="utf-8"))
    final = reference["problems"][TRAFALGAR.name]["final_cost"]
    assert 0.5 * report["sigma0"] ** 2 * report["redundancy"] == pytest.approx(final, abs=1e-6)


def test_colmap_import_validate_adjust(tmp_path, capsys):
    model = colmap_model(tmp_path / "sparse", noise_px=0.5)
    out = tmp_path / "block"
    assert main(["import", "colmap", str(model), "--out", str(out), "--sigma-px", "0.5"]) == 0
    summary = capsys.readouterr().out
    assert "COLMAP: 10 images, 2 camera(s) (SIMPLE_RADIAL 2), 60 points" in summary
    assert "(0.5, 0.5) is ba's corner origin, no shift" in summary
    assert main(["validate", str(out)]) == 0
    report = adjusted(tmp_path, out, "--datum", "inner")
    assert report["converged"]
    # marks with σ 0.5 px noise weighted with σ 0.5 px: σ0 in the chi-square band of r
    assert abs(report["sigma0"] - 1.0) < 4.0 / np.sqrt(2 * report["redundancy"])


def test_bundler_import_with_list_beside_validate_adjust(tmp_path, capsys):
    bundle = bundler_scene(tmp_path / "scene", unplaced=True)
    out = tmp_path / "block"
    assert main(["import", "bundler", str(bundle), "--out", str(out), "--sigma-px", "0.5", "--datum", "minimal"]) == 0
    summary = capsys.readouterr().out
    assert "cameras not placed by Bundler (no image): 6" in summary
    assert f"image names from {bundle.parent / 'list.txt'}" in summary
    assert "--datum minimal" in summary
    block = ba.read_block(out)
    assert block.images.name.tolist() == [f"IMG_{i:02d}.jpg" for i in range(6)]
    assert main(["validate", str(out)]) == 0
    report = adjusted(tmp_path, out, "--datum", "inner")
    assert report["converged"]
    assert abs(report["sigma0"] - 1.0) < 4.0 / np.sqrt(2 * report["redundancy"])


def assert_blocks_equal(a: Block, b: Block, *, tol: float = 1e-12) -> None:
    """The same images, cameras, points and marks to ``tol`` (relative to each array's scale)."""
    def close(x: np.ndarray, y: np.ndarray) -> None:
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        scale = max(1.0, float(np.max(np.abs(x), initial=0.0)))
        np.testing.assert_allclose(y, x, rtol=0, atol=tol * scale)

    assert a.images.id.tolist() == b.images.id.tolist() and a.images.name.tolist() == b.images.name.tolist()
    assert a.points.id.tolist() == b.points.id.tolist()
    close(a.images.center_in_object, b.images.center_in_object)
    close(a.M(), b.M())
    close(a.points.coordinates, b.points.coordinates)
    np.testing.assert_array_equal(a.observations.image, b.observations.image)
    np.testing.assert_array_equal(a.observations.point, b.observations.point)
    close(a.observations.pixel_px, b.observations.pixel_px)
    assert sorted(a.cameras) == sorted(b.cameras)
    for cid in a.cameras:
        assert a.cameras[cid].model == b.cameras[cid].model
        close(a.cameras[cid].params, b.cameras[cid].params)


@pytest.mark.parametrize("fmt", ["colmap", "bal", "bundler"])
def test_import_export_import_is_the_same_block(fmt, tmp_path):
    if fmt == "colmap":
        source = colmap_model(tmp_path / "sparse", noise_px=0.3)
    elif fmt == "bal":
        source = TRAFALGAR
    else:
        source = bundler_scene(tmp_path / "scene")
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["import", fmt, str(source), "--out", str(first)]) == 0
    exported = tmp_path / ("model" if fmt == "colmap" else "exported.txt")
    extra = ["--list", str(tmp_path / "list.txt")] if fmt == "bundler" else []
    assert main(["export", fmt, str(first), "--out", str(exported), *extra]) == 0
    extra = ["--list", str(tmp_path / "list.txt")] if fmt == "bundler" else []
    assert main(["import", fmt, str(exported), "--out", str(again), *extra]) == 0
    assert_blocks_equal(ba.read_block(first), ba.read_block(again))


def write_gcp_list(path: Path, block: Block, rows: list[int], *, crs: str = "EPSG:32633",
                   extra: str = "") -> np.ndarray:
    """A gcp_list.txt of the block points at ``rows`` moved by a known similarity (scale 2,
    30° about Z, into UTM 33N), marked where the block observes them (OpenSfM's pixel
    centre origin); returns their coordinates in the CRS."""
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    truth = np.array([500000.0, 4980000.0, 300.0]) + 2.0 * block.points.coordinates[rows] @ R.T
    obs = block.observations
    lines = [crs]
    for k, row in enumerate(rows):
        x, y, z = truth[k].tolist()
        for m in np.flatnonzero(obs.point == row):
            u, v = (obs.pixel_px[m] - 0.5).tolist()
            name = block.images.name[obs.image[m]]
            lines.append(f"{x!r} {y!r} {z!r} {u!r} {v!r} {name} gcp{k}")
    path.write_text("\n".join(lines) + "\n" + extra, encoding="utf-8")
    return truth


def test_gcp_georeferences_the_model_and_adjusts_with_control(tmp_path, capsys):
    model = colmap_model(tmp_path / "sparse")
    block = read_colmap(model)
    rows = [0, 5, 10, 20, 30, 40]
    gcp = tmp_path / "gcp_list.txt"
    # a GCP in one image only and a mark in an image the model does not have: named, not fatal
    lone = (block.observations.pixel_px[np.flatnonzero(block.observations.point == 50)[0]] - 0.5).tolist()
    truth = write_gcp_list(gcp, block, rows, extra=f"500000.0 4980000.0 300.0 {lone[0]!r} {lone[1]!r} "
                                                     f"{block.images.name[0]} lone\n"
                                                     "500001.0 4980001.0 301.0 10.0 10.0 not_in_model.png stray\n")
    out = tmp_path / "geo"
    # the command as it stands: the σ a gcp_list.txt does not state is assumed, and said
    assert main(["import", "colmap", str(model), "--out", str(out), "--gcp", str(gcp)]) == 0
    summary = capsys.readouterr().out
    assert f"GCP coordinates: {gcp} states no σ; 0.02 m assumed per component" in summary
    assert "georeferenced into EPSG:32633 by a similarity from 6 GCPs: scale 2" in summary
    assert "30.000000° about the axis (+0.000000, +0.000000, +1.000000)" in summary
    for k in range(6):
        assert f"GCP gcp{k}: residual" in summary
    assert "RMS of the GCP residuals: 0.0000 m" in summary
    assert "fewer than two images" in summary and "lone (1)" in summary
    assert "not_in_model.png" in summary
    assert f"ba adjust {out} --out {out}-report\n" in summary + "\n" and "--datum" not in summary.split("next:")[1]
    geo = ba.read_block(out)
    assert geo.object_frame == "EPSG:32633" and int(geo.points.is_control.sum()) == 8
    report = adjusted(tmp_path, out)
    assert report["converged"]
    adjusted_block = ba.read_block(tmp_path / "geo-report" / "block")
    index = {p: k for k, p in enumerate(adjusted_block.points.id)}
    got = adjusted_block.points.coordinates[[index[f"gcp{k}"] for k in range(6)]]
    np.testing.assert_allclose(got, truth, atol=1e-6)


def failed(capsys, argv: list[str], out: Path, status: int = 1) -> str:
    """Run ``ba`` expecting ``status``, nothing at ``out`` and no traceback: the stderr."""
    assert main(argv) == status
    err = capsys.readouterr().err
    assert not out.exists() and not list(out.parent.glob(f".{out.name}.*"))
    # one error line, or (an input whose problems are listed) FILE:LINE: lines, as ba validate prints them
    assert "Traceback" not in err
    assert err.startswith("error: ") or re.match(r"\S+:\d+: ", err), err
    return err


def test_each_format_refuses_bad_input_by_name_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    truncated = tmp_path / "truncated.txt"
    truncated.write_text("\n".join(TRAFALGAR.read_text(encoding="utf-8").splitlines()[:-10]) + "\n", encoding="utf-8")
    err = failed(capsys, ["import", "bal", str(truncated), "--out", str(out)], out)
    assert f"{truncated}: the header says 21 cameras and 11315 points" in err and "the file has 34124" in err

    (tmp_path / "empty").mkdir()
    err = failed(capsys, ["import", "colmap", str(tmp_path / "empty"), "--out", str(out)], out)
    assert "not a COLMAP sparse model: no cameras, images, points3D" in err

    model = colmap_model(tmp_path / "sparse")
    cameras = model / "cameras.txt"
    cameras.write_text(cameras.read_text(encoding="utf-8").replace("SIMPLE_RADIAL", "SIMPLE_RADIAL_FISHEYE"),
                       encoding="utf-8")
    err = failed(capsys, ["import", "colmap", str(model), "--out", str(out)], out)
    assert "SIMPLE_RADIAL_FISHEYE" in err and "camera 1" in err

    good = colmap_model(tmp_path / "good")
    gcp = tmp_path / "gcp_list.txt"
    write_gcp_list(gcp, read_colmap(good), [0, 5, 10], crs="EPSG:999999")
    err = failed(capsys, ["import", "colmap", str(good), "--out", str(out), "--gcp", str(gcp), "--gcp-sigma-m", "0"], out)
    assert f"{gcp}:1:" in err and "EPSG:999999" in err

    lines = gcp.read_text(encoding="utf-8").splitlines()
    gcp.write_text("\n".join(["EPSG:32633"] + [" ".join(line.split()[:5] + [f"elsewhere{i}.png", line.split()[6]])
                                               for i, line in enumerate(lines[1:])]) + "\n", encoding="utf-8")
    err = failed(capsys, ["import", "colmap", str(good), "--out", str(out), "--gcp", str(gcp), "--gcp-sigma-m", "0"], out)
    assert "0 usable GCP(s)" in err and "not in the block" in err and "elsewhere0.png" in err

    bundle = bundler_scene(tmp_path / "scene")
    (bundle.parent / "list.txt").write_text("one.jpg\n", encoding="utf-8")
    err = failed(capsys, ["import", "bundler", str(bundle), "--out", str(out)], out)
    assert "list.txt: has 1 image names" in err and "6 cameras" in err


def test_arguments_that_do_not_go_together_and_refused_outputs_exit_2(tmp_path, capsys):
    out = tmp_path / "out"
    cases = [
        (["import", "bal", str(TRAFALGAR), "--out", str(out), "--list", "l.txt"], "--list is an option of bundler"),
        (["import", "bal", str(TRAFALGAR), "--out", str(out), "--gcp-control", "c.csv"], "go together"),
        (["import", "bal", str(TRAFALGAR), "--out", str(out), "--calibrate", "f,bogus"], "'bogus' is none of them"),
        (["import", "bal", str(TRAFALGAR), "--out", str(out), "--gcp-crs", "EPSG:32633"], "which is not given"),
        (["import", "bal", str(TRAFALGAR), "--out", str(out), "--gcp", "g.txt", "--gcp-sigma-m", "1", "--datum",
          "inner"], "leave --datum out"),
        (["import", "bal", str(TRAFALGAR), "--out", str(BAL)], "contains the input"),
        (["import", "bal", str(TRAFALGAR), "--out", str(out), "--sigma-px", "0"], "not a positive number"),
    ]
    for argv, message in cases:
        err = failed(capsys, argv, out if argv[4] != str(BAL) else tmp_path / "never", status=2)
        assert message in err, (argv, err)
    assert sorted(p.name for p in BAL.iterdir()) == ["README.md", "problem-21-11315-pre.txt",
                                                      "problem-49-1800-pre-shrink.txt", "reference.json"]


def test_overwrite_replaces_only_a_block_of_ba_import(tmp_path, capsys):
    out = tmp_path / "out"
    bundle = bundler_scene(tmp_path / "scene")
    assert main(["import", "bundler", str(bundle), "--out", str(out)]) == 0
    assert main(["import", "bundler", str(bundle), "--out", str(out)]) == 2
    assert main(["import", "bundler", str(bundle), "--out", str(out), "--overwrite"]) == 0
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine\n", encoding="utf-8")
    assert main(["import", "bundler", str(bundle), "--out", str(mine), "--overwrite"]) == 2
    assert (mine / "notes.txt").read_text(encoding="utf-8") == "mine\n"
    assert "is not an output folder of ba import" in capsys.readouterr().err


def test_calibrate_chooses_the_camera_parameters_ba_adjust_estimates(tmp_path, capsys):
    out = tmp_path / "bal"
    assert main(["import", "bal", str(TRAFALGAR), "--out", str(out), "--calibrate", "f,k1"]) == 0
    assert "camera parameters estimated by ba adjust (--calibrate): f, k1" in capsys.readouterr().out
    assert ba.read_block(out).opencv_calibration == ("f", "k1")
    model = colmap_model(tmp_path / "sparse")
    cam = next(iter(read_colmap(model).cameras.values()))
    assert main(["import", "colmap", str(model), "--out", str(tmp_path / "all"), "--calibrate", "all"]) == 0
    assert set(ba.read_block(tmp_path / "all").opencv_calibration) == set(ba.geometry.camera.model_parameters(cam.model))
    capsys.readouterr()
    err = failed(capsys, ["import", "bal", str(TRAFALGAR), "--out", str(tmp_path / "p1"), "--calibrate", "f,p1"],
                 tmp_path / "p1")
    assert ("--calibrate: inconsistent block: OpenCV calibration parameter 'p1' is a parameter of no camera's model "
            "(RADIAL)") in err


def test_malformed_colmap_text_model_is_named_by_line_and_field_and_nothing_written(tmp_path, capsys):
    model = colmap_model(tmp_path / "sparse")
    cameras = model / "cameras.txt"
    cameras.write_text(cameras.read_text(encoding="utf-8").replace(" 1024 768 ", " 1024 abc ", 1), encoding="utf-8")
    out = tmp_path / "out"
    err = failed(capsys, ["import", "colmap", str(model), "--out", str(out)], out)
    assert f"{cameras}:4: field HEIGHT: 'abc' is not a whole number from 1 to 2147483647" in err
    assert f"{model}: not a valid COLMAP text model (1 problem(s))" in err


def test_adjust_calibrate_takes_the_parameters_of_the_imported_cameras(tmp_path, capsys):
    out = tmp_path / "bal"
    assert main(["import", "bal", str(TRAFALGAR), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["adjust", str(out), "--out", str(tmp_path / "r"), "--calibrate", "c", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "error: ba adjust: --calibrate: 'c' is not one of the parameters of the cameras' models (f, cx, cy, k1, k2)" in err
    assert not (tmp_path / "r").exists()
