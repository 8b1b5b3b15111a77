"""``ba export``: the exterior orientations and the points of a block, or of a report's
adjusted block, in other programs' formats; read back, they are the block's."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ba
from ba.block.io.orientations import read_metashape_orientations, read_pix4d_orientations
from ba.block.io.ply import read_points_ply, write_points_ply
from ba.cli.main import main

DATASETS = Path(__file__).resolve().parents[2] / "datasets"
SMALL = DATASETS / "synthetic-aerial-small"


def test_orientations_and_points_of_a_block_read_back(tmp_path, capsys):
    block = ba.read_block(SMALL)
    assert main(["export", "pix4d", str(SMALL), "--out", str(tmp_path / "p.txt")]) == 0
    assert main(["export", "metashape", str(SMALL), "--out", str(tmp_path / "m.txt"), "--rotation", "kappa-phi-omega",
                 "--unit", "gon"]) == 0
    assert main(["export", "ply", str(SMALL), "--out", str(tmp_path / "points.ply")]) == 0
    out = capsys.readouterr().out
    assert f"the orientations of {len(block.images)} image(s), centres in {block.object_frame}" in out
    for eo in (read_pix4d_orientations(tmp_path / "p.txt", crs=block.object_frame),
               read_metashape_orientations(tmp_path / "m.txt", rotation="kappa-phi-omega", unit="gon",
                                           crs=block.object_frame)):
        assert eo.image_names == tuple(block.images.id)  # the synthetic images have no names: their ids
        np.testing.assert_allclose(eo.M_photo_from_object, block.M(), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(eo.centers_in_crs, block.images.center_in_object)
    xyz, colours = read_points_ply(tmp_path / "points.ply")
    np.testing.assert_array_equal(xyz, block.points.coordinates)
    assert colours is None


def test_an_existing_file_the_block_folder_and_a_missing_folder_are_refused(tmp_path, capsys):
    (tmp_path / "p.txt").write_text("mine\n", encoding="utf-8")
    assert main(["export", "pix4d", str(SMALL), "--out", str(tmp_path / "p.txt")]) == 2
    assert (tmp_path / "p.txt").read_text(encoding="utf-8") == "mine\n"
    assert main(["export", "ply", str(SMALL), "--out", str(SMALL / "points.ply")]) == 2
    assert not (SMALL / "points.ply").exists()
    assert main(["export", "ply", str(SMALL), "--out", str(tmp_path / "no" / "p.ply")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [f"error: ba export: --out {tmp_path / 'p.txt'}: exists (choose another file, or --overwrite)",
                   f"error: ba export: --out {SMALL / 'points.ply'}: lies inside the input {SMALL}, which ba does not "
                   "change",
                   f"error: ba export: --out {tmp_path / 'no' / 'p.ply'}: its folder {tmp_path / 'no'} does not exist"]
    assert main(["export", "pix4d", str(SMALL), "--out", str(tmp_path / "p.txt"), "--overwrite"]) == 0


def test_ply_with_colours_round_trips(tmp_path):
    xyz = np.array([[1.0, 2.0, 3.0], [0.1, -0.2, 1e6 + 0.3]])
    write_points_ply(tmp_path / "c.ply", xyz, [[255, 0, 10], [1, 2, 3]])
    back, rgb = read_points_ply(tmp_path / "c.ply")
    np.testing.assert_array_equal(back, xyz)
    assert rgb is not None and rgb.tolist() == [[255, 0, 10], [1, 2, 3]]


def test_colmap_bal_and_bundler_of_a_report_folder_read_back(tmp_path, capsys):
    from ba.block.io import read_bal_block, read_bundler_block, read_colmap
    from ba.block.io.sfm import read_bundler

    assert main(["import", "bal", str(DATASETS / "bal" / "problem-49-1800-pre-shrink.txt"), "--out",
                 str(tmp_path / "block")]) == 0
    report = tmp_path / "report"
    assert main(["adjust", str(tmp_path / "block"), "--out", str(report), "--datum", "inner", "--covariance", "none",
                 "--quiet"]) == 0
    adjusted = ba.read_block(report / "block")
    assert main(["export", "colmap", str(report), "--out", str(tmp_path / "model"), "--binary"]) == 0
    assert main(["export", "bal", str(report), "--out", str(tmp_path / "adjusted.txt")]) == 0
    assert main(["export", "bundler", str(report), "--out", str(tmp_path / "bundle.out")]) == 0
    out = capsys.readouterr().out
    assert "a COLMAP model, binary (.bin): 49 camera(s), 49 image(s), 1800 points" in out
    assert "a BAL problem of 49 camera(s), 1800 points, 10863 observations" in out
    assert sorted(p.name for p in (tmp_path / "model").iterdir()) == [".ba-output", "cameras.bin", "frames.bin",
                                                                      "images.bin", "points3D.bin", "rigs.bin"]
    for block in (read_colmap(tmp_path / "model"), read_bal_block(tmp_path / "adjusted.txt"),
                  read_bundler_block(tmp_path / "bundle.out")):
        np.testing.assert_allclose(block.points.coordinates, adjusted.points.coordinates, rtol=0, atol=1e-9)
        np.testing.assert_allclose(block.images.center_in_object, adjusted.images.center_in_object, rtol=0, atol=1e-9)
    assert read_bundler(tmp_path / "bundle.out").image_names is None


def test_scene_exports_refuse_what_they_cannot_write_and_write_nothing(tmp_path, capsys):
    assert main(["export", "bal", str(SMALL), "--out", str(tmp_path / "p.txt")]) == 1
    assert main(["export", "colmap", str(SMALL), "--out", str(tmp_path / "m"), "--list", "l.txt"]) == 2
    assert main(["export", "bal", str(SMALL), "--out", str(tmp_path / "p.txt"), "--binary"]) == 2
    assert main(["export", "bundler", str(SMALL), "--out", str(tmp_path / "b.out"), "--list", str(tmp_path / "b.out")]) == 2
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine\n", encoding="utf-8")
    assert main(["export", "colmap", str(SMALL), "--out", str(tmp_path / "mine"), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "error: ba export: camera " in err and "photogrammetric" in err
    assert "--list is an option of bundler, not of colmap" in err
    assert "--binary is an option of colmap, not of bal" in err
    assert "is the --out file" in err
    assert "is not an output folder of ba export" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]
    assert (tmp_path / "mine" / "notes.txt").read_text(encoding="utf-8") == "mine\n"


def test_ply_of_a_block_with_colours_has_them(tmp_path, capsys):
    """A block with point colours (COLMAP's, Bundler's) exports them in its PLY."""
    block = ba.read_block(SMALL)
    rgb = np.arange(3 * len(block.points)).reshape(-1, 3) % 256
    points = ba.block.Points.build(block.points.id, block.points.role, block.points.coordinates, block.points.sigma,
                                   block.points.label, colour_rgb=rgb)
    coloured = tmp_path / "coloured"
    from ba.block.io.blockfile import write_block

    write_block(block.replace(points=points), coloured)
    assert main(["export", "ply", str(coloured), "--out", str(tmp_path / "p.ply")]) == 0
    assert "with their colours" in capsys.readouterr().out
    xyz, colours = read_points_ply(tmp_path / "p.ply")
    known = np.all(np.isfinite(block.points.coordinates), axis=1)
    assert colours is not None and np.array_equal(colours, rgb[known])
    np.testing.assert_allclose(xyz, block.points.coordinates[known], rtol=1e-15)
