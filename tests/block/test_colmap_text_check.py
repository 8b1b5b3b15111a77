"""The check of a COLMAP text model before pycolmap reads it: each kind of problem with its
exact message (file, line, field); a good model of every camera model passes unchanged."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ba.block.io.colmap import ColmapModelError, read_colmap
from ba.block.io.colmap.text_check import text_model_problems

pycolmap = pytest.importorskip("pycolmap")


@pytest.fixture
def model(tmp_path: Path) -> Path:
    """2 SIMPLE_RADIAL cameras, 4 images, 5 points3D, written as text by pycolmap."""
    options = pycolmap.SyntheticDatasetOptions()
    options.num_rigs, options.num_frames_per_rig, options.num_points3D = 2, 2, 5
    folder = tmp_path / "m"
    folder.mkdir()
    pycolmap.synthesize_dataset(options).write_text(str(folder))
    return folder


def edit_line(folder: Path, name: str, line: int, change) -> None:
    lines = (folder / name).read_text(encoding="utf-8").split("\n")
    lines[line - 1] = change(lines[line - 1])
    (folder / name).write_text("\n".join(lines), encoding="utf-8")


def field_set(folder: Path, name: str, line: int, index: int, text: str) -> None:
    def change(old: str) -> str:
        parts = old.split(" ")
        parts[index] = text
        return " ".join(parts)
    edit_line(folder, name, line, change)


def messages(folder: Path) -> list[str]:
    return [str(p).replace(f"{folder}/", "") for p in text_model_problems(folder)]


def test_good_model_has_no_problems(model):
    assert messages(model) == []


@pytest.mark.parametrize("text, field, what", [
    ("abc", "WIDTH", "'abc' is not a whole number from 1 to 2147483647"),
    ("nan", "PARAMS[0]", "'nan' is not finite: every number of a COLMAP model is a finite number"),
    ("inf", "PARAMS[0]", "'inf' is not finite: every number of a COLMAP model is a finite number"),
    ("1_280", "PARAMS[0]", "'1_280' is not a number"),
])
def test_malformed_camera_field(model, text, field, what):
    index = {"WIDTH": 2, "PARAMS[0]": 4}[field]
    field_set(model, "cameras.txt", 4, index, text)
    assert messages(model) == [f"cameras.txt:4: field {field}: {what}"]


def test_model_name_and_number_of_params(model):
    field_set(model, "cameras.txt", 4, 1, "SIMPLE_RADIALS")
    edit_line(model, "cameras.txt", 5, lambda s: s + " 0.1")
    got = messages(model)
    assert got[0].startswith("cameras.txt:4: field MODEL: 'SIMPLE_RADIALS' is not one of COLMAP's camera models (")
    assert got[1:] == ["cameras.txt:5: field PARAMS: 5 values, COLMAP's SIMPLE_RADIAL model has 4"]


def test_nan_in_pose_and_point(model):
    field_set(model, "images.txt", 5, 5, "NaN")
    field_set(model, "points3D.txt", 4, 2, "-inf")
    assert messages(model) == [
        "images.txt:5: field TX: 'NaN' is not finite: every number of a COLMAP model is a finite number",
        "points3D.txt:4: field Y: '-inf' is not finite: every number of a COLMAP model is a finite number"]


def test_unknown_camera_and_duplicate_ids(model):
    field_set(model, "images.txt", 5, 8, "7")
    field_set(model, "points3D.txt", 5, 0, "1")
    got = messages(model)
    assert "points3D.txt:5: field POINT3D_ID: point3D 1 again (first at line 4): ids are unique" in got
    assert "images.txt:5: field CAMERA_ID: camera 7 (of image 1) is not in cameras.txt" in got


def test_header_count(model):
    edit_line(model, "points3D.txt", 3, lambda s: s.replace("Number of points: 5", "Number of points: 6"))
    assert messages(model) == ["points3D.txt:3: the header says 6 points, the file has 5"]


def test_odd_track(model):
    edit_line(model, "points3D.txt", 4, lambda s: s + " 3")
    assert messages(model) == ["points3D.txt:4: field TRACK: 9 values, not a whole number of (IMAGE_ID POINT2D_IDX) "
                               "groups"]


def test_unknown_track_image(model):
    field_set(model, "points3D.txt", 5, 8, "9")
    assert messages(model)[0] == "points3D.txt:5: field IMAGE_ID: image 9 (in the track of point3D 2) is not in images.txt"


def test_unknown_point3D_of_a_point2D(model):
    edit_line(model, "images.txt", 6, lambda s: s.replace(" 3 ", " 77 ", 1))
    assert any(re.fullmatch(r"images.txt:6: field POINT3D_ID of POINTS2D\[(\d+)\]: point2D \1 of image 1 is of "
                            r"point3D 77, which is not in points3D.txt", m) for m in messages(model))


def test_point2D_index_beyond_the_image(model):
    field_set(model, "points3D.txt", 4, 9, "99")
    got = messages(model)
    assert re.fullmatch(r"points3D.txt:4: field POINT2D_IDX: 99 is beyond the \d+ points2D of image 1 "
                        r"\(POINT2D_IDX 0 to \d+\)", got[0])


def test_second_image_line_missing_at_the_end(model):
    text = (model / "images.txt").read_text(encoding="utf-8").rstrip("\n")
    (model / "images.txt").write_text(text.rsplit("\n", 1)[0] + "\n", encoding="utf-8")
    assert messages(model)[0] == ("images.txt:11: image 4 has no second line (POINTS2D[] as X Y POINT3D_ID, blank "
                                  "for none) at the end of the file: an image is two lines")


def test_read_colmap_raises_with_the_problems(model):
    field_set(model, "cameras.txt", 4, 2, "abc")
    with pytest.raises(ColmapModelError) as info:
        read_colmap(model)
    assert [str(p) for p in info.value.problems] == [
        f"{model / 'cameras.txt'}:4: field WIDTH: 'abc' is not a whole number from 1 to 2147483647"]
    assert str(info.value).endswith(f"{model}: not a valid COLMAP text model (1 problem(s))")


@pytest.mark.parametrize("name, size", [("SIMPLE_PINHOLE", 3), ("PINHOLE", 4), ("SIMPLE_RADIAL", 4), ("RADIAL", 5),
                                        ("OPENCV", 8), ("FULL_OPENCV", 12)])
def test_every_camera_model_passes(model, name, size):
    params = ["1280", "1280", "512", "384"][: 1 if size == 3 or name.startswith("SIMPLE") else 2] + ["512", "384"]
    params += ["0.01"] * (size - len(params))
    for line in (4, 5):
        edit_line(model, "cameras.txt", line, lambda s: " ".join([*s.split()[:1], name, *s.split()[2:4], *params]))
    assert messages(model) == []
    assert next(iter(read_colmap(model).cameras.values())).model == name
