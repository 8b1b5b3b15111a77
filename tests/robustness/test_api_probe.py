"""Issue 13: the Python API probed with the bad values of the corruption suite.

``ba.read_block`` on bad folders, ``ba.adjust`` on blocks built or edited in Python
(``Block.replace``, ``dataclasses.replace``) and on bad options, ``AdjustOptions`` with bad
values. Each call must raise a ``ba.errors.BaError`` (never TypeError, AttributeError,
ZeroDivisionError, KeyError, ...) whose message names the image or point id, the file, or the
option; ``adjust()`` checks a block made in Python as the reader checks a file.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from edits import BLOCK, DATASETS, edits, regex_text, replace_text

import ba
from ba import AdjustOptions
from ba.block.model import Block
from ba.errors import BaError

AER = "synthetic-aerial-small"
#: the options of every probe of a block: no covariance, to be quick where a check is missing
QUICK = AdjustOptions(covariance="none")


@pytest.fixture(scope="module")
def block() -> Block:
    return ba.read_block(DATASETS / AER)


def _row(ids: np.ndarray, name: str) -> int:
    return int(np.flatnonzero(ids == name)[0])


def _mark(block: Block, image: str, point: str) -> int:
    obs = block.observations
    i, p = _row(block.images.id, image), _row(block.points.id, point)
    return int(np.flatnonzero((obs.image == i) & (obs.point == p))[0])


def _set(block: Block, table: str, name: str, index: tuple[int, ...] | int, value: float) -> Block:
    """``block`` with ``block.<table>.<name>[index] = value`` (the array copied)."""
    old = getattr(block, table)
    array = np.array(getattr(old, name), dtype=float, copy=True)
    array[index] = value
    return block.replace(**{table: dataclasses.replace(old, **{name: array})})


def _point(block: Block, point: str, name: str, column: int, value: float) -> Block:
    return _set(block, "points", name, (_row(block.points.id, point), column), value)


def _image(block: Block, image: str, name: str, column: int, value: float) -> Block:
    return _set(block, "images", name, (_row(block.images.id, image), column), value)


def _obs(block: Block, image: str, point: str, name: str, value: float, column: int | None = None) -> Block:
    row = _mark(block, image, point)
    return _set(block, "observations", name, row if column is None else (row, column), value)


def _without_marks(block: Block, keep: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> Block:
    obs = block.observations
    k = keep(obs.image, obs.point)
    return block.replace(observations=dataclasses.replace(obs, image=obs.image[k], point=obs.point[k],
                                                          pixel_px=obs.pixel_px[k], sigma_px=obs.sigma_px[k]))


def _no_marks_of_image(block: Block, image: str) -> Block:
    i = _row(block.images.id, image)
    return _without_marks(block, lambda img, _pt: img != i)


def _one_ray(block: Block, point: str) -> Block:
    p = _row(block.points.id, point)
    first = int(np.flatnonzero(block.observations.point == p)[0])
    rows = np.arange(len(block.observations))
    return _without_marks(block, lambda _img, pt: (pt != p) | (rows == first))


def _camera(block: Block, **changes: Any) -> Block:
    return block.replace(cameras={cid: dataclasses.replace(cam, **changes) for cid, cam in block.cameras.items()})


INF, NAN = math.inf, math.nan

#: (id, the call on the aerial block, what the message must name): ``adjust()`` of an edited block
BLOCK_PROBES: list[tuple[str, Callable[[Block], Any], str]] = [
    ("control-sigma-negative", lambda b: _point(b, "GCP001", "sigma", 0, -0.02), "GCP001"),
    ("control-sigma-1e-300", lambda b: _point(b, "GCP001", "sigma", 2, 1e-300), "GCP001"),
    ("control-sigma-inf", lambda b: _point(b, "GCP001", "sigma", 1, INF), "GCP001"),
    ("control-coordinate-inf", lambda b: _point(b, "GCP001", "coordinates", 0, INF), "GCP001"),
    ("control-coordinate-nan-with-sigma", lambda b: _point(b, "GCP001", "coordinates", 2, NAN), "GCP001"),
    ("control-coordinate-1e300", lambda b: _point(b, "GCP002", "coordinates", 1, 1e300), "GCP002"),
    ("tie-start-inf", lambda b: _point(b, "T000011", "coordinates", 2, INF), "T000011"),
    ("tie-start-1e300", lambda b: _point(b, "T000011", "coordinates", 2, 1e300), "T000011"),
    ("image-X0-inf", lambda b: _image(b, "S01_001", "center_in_object", 0, INF), "S01_001"),
    ("image-X0-1e300", lambda b: _image(b, "S01_001", "center_in_object", 0, 1e300), "S01_001"),
    ("image-omega-inf", lambda b: _image(b, "S01_002", "rotation_params", 0, INF), "S01_002"),
    ("image-sigma-X0-negative", lambda b: _image(b, "S01_003", "sigma_center", 0, -1.0), "S01_003"),
    ("image-sigma-omega-nan-inf", lambda b: _image(b, "S01_003", "sigma_rotation", 1, INF), "S01_003"),
    ("mark-nan", lambda b: _obs(b, "S01_001", "GCP001", "pixel_px", NAN, 0), "S01_001.*GCP001|GCP001.*S01_001"),
    ("mark-inf", lambda b: _obs(b, "S01_001", "GCP001", "pixel_px", INF, 1), "S01_001.*GCP001|GCP001.*S01_001"),
    ("mark-far-outside", lambda b: _obs(b, "S01_001", "GCP001", "pixel_px", 1e6, 0), "S01_001.*GCP001|GCP001.*S01_001"),
    ("mark-sigma-negative", lambda b: _obs(b, "S01_001", "GCP002", "sigma_px", -0.5), "S01_001.*GCP002|GCP002.*S01_001"),
    ("mark-sigma-zero", lambda b: _obs(b, "S01_001", "GCP002", "sigma_px", 0.0), "S01_001.*GCP002|GCP002.*S01_001"),
    ("mark-sigma-nan", lambda b: _obs(b, "S01_001", "GCP002", "sigma_px", NAN), "S01_001.*GCP002|GCP002.*S01_001"),
    ("mark-sigma-1e-300", lambda b: _obs(b, "S01_001", "GCP002", "sigma_px", 1e-300), "S01_001.*GCP002|GCP002.*S01_001"),
    ("image-without-marks", lambda b: _no_marks_of_image(b, "S02_004"), "S02_004"),
    ("tie-one-ray", lambda b: _one_ray(b, "T000011"), "T000011"),
    ("no-marks-at-all", lambda b: _without_marks(b, lambda img, _pt: img < 0), r"observ|marks"),
    ("camera-c-negative", lambda b: _camera(b, principal_distance_mm=-100.5), r"principal_distance|\bc\b|cam"),
    ("camera-c-inf", lambda b: _camera(b, principal_distance_mm=INF), r"principal_distance|\bc\b|cam"),
    ("camera-pixel-zero", lambda b: _camera(b, pixel_size_mm=(0.0, 0.0046)), r"pixel_size|cam"),
    ("camera-size-text", lambda b: _camera(b, image_size_px=("17310", 11310)), r"image_size|cam"),
]


@pytest.mark.parametrize(("edit", "names"), [(e, n) for _i, e, n in BLOCK_PROBES], ids=[i for i, _e, _n in BLOCK_PROBES])
def test_adjust_of_an_edited_block(block: Block, edit: Callable[[Block], Any], names: str) -> None:
    with pytest.raises(BaError, match=names):
        ba.adjust(edit(block), QUICK)


#: (id, the keyword changes to adjust(), the option the message must name)
OPTION_PROBES: list[tuple[str, dict[str, Any], str]] = [
    ("unknown-keyword", {"rotaton": "manifold"}, "rotaton"),
    ("max-iterations-text", {"max_iterations": "10"}, "max_iterations"),
    ("max-iterations-zero", {"max_iterations": 0}, "max_iterations"),
    ("max-iterations-fraction", {"max_iterations": 1.5}, "max_iterations"),
    ("tolerance-negative", {"tolerance": -1.0}, "tolerance"),
    ("tolerance-nan", {"tolerance": NAN}, "tolerance"),
    ("robust-threshold-zero", {"robust_threshold": 0.0}, "robust_threshold"),
    ("robust-name", {"robust": "tukey"}, "robust"),
    ("rotation-int", {"rotation": 5}, "rotation"),
    ("unit-grad", {"unit": "grad"}, "unit"),
    ("datum-none", {"datum": None}, "datum"),
    ("calibrate-unknown", {"calibrate": ("c", "q")}, "calibrate"),
    ("covariance-all", {"covariance": "all"}, "covariance"),
    ("solver-int", {"solver": 3}, "solver"),
    ("progress-text", {"progress": "yes"}, "progress"),
    ("singular-threshold-negative", {"singular_threshold_gon": -1.0}, "singular_threshold_gon"),
]


@pytest.mark.parametrize(("changes", "option"), [(c, o) for _i, c, o in OPTION_PROBES], ids=[i for i, _c, _o in OPTION_PROBES])
def test_adjust_with_bad_options(block: Block, changes: dict[str, Any], option: str) -> None:
    with pytest.raises(BaError, match=option):
        ba.adjust(block, QUICK, **changes)


@pytest.mark.parametrize(("changes", "option"), [(c, o) for _i, c, o in OPTION_PROBES], ids=[i for i, _c, _o in OPTION_PROBES])
def test_adjust_options_refuse_bad_values(changes: dict[str, Any], option: str) -> None:
    with pytest.raises(BaError, match=option):
        AdjustOptions(**changes)


@pytest.mark.parametrize(("arguments", "names"), [
    pytest.param(("fast",), r"options|AdjustOptions", id="options-a-string"),
    pytest.param((5,), r"options|AdjustOptions", id="options-an-int"),
    pytest.param(({"max_iterations": 5},), r"options|AdjustOptions", id="options-a-dict"),
], )
def test_adjust_with_options_of_a_wrong_type(block: Block, arguments: tuple[Any, ...], names: str) -> None:
    with pytest.raises(BaError, match=names):
        ba.adjust(block, *arguments)


@pytest.mark.parametrize("not_a_block", [
    pytest.param(str(DATASETS / AER), id="a-path"),
    pytest.param(None, id="none"),
    pytest.param({"images": []}, id="a-dict"),
])
def test_adjust_of_something_not_a_block(not_a_block: Any) -> None:
    with pytest.raises(BaError, match=r"[Bb]lock"):
        ba.adjust(not_a_block, QUICK)


def _copy(tmp_path: Path) -> Path:
    shutil.copytree(DATASETS / AER, tmp_path / BLOCK, ignore=shutil.ignore_patterns("truth"))
    return tmp_path / BLOCK


def _bytes(name: str, change: Callable[[bytes], bytes]) -> Callable[[Path], None]:
    def edit(work: Path) -> None:
        path = work / BLOCK / name
        path.write_bytes(change(path.read_bytes()))

    return edit


#: (id, the edit of the copy, what the message must name): ``read_block`` of a bad folder
READ_PROBES: list[tuple[str, Callable[[Path], None], str]] = [
    ("latin1-camera-id", _bytes("cameras.csv", lambda b: b.replace(b"\ncam,", b"\nc\xe9m,")), r"cameras\.csv"),
    ("utf16-manifest", _bytes("block.toml", lambda b: b.decode().encode("utf-16")), r"block\.toml"),
    ("rotation-int", replace_text("block.toml", 'rotation = "omega-phi-kappa"', "rotation = 5"), r"block\.toml.*rotation"),
    ("sigma-image-inf", replace_text("block.toml", "sigma_image_px = 0.5", "sigma_image_px = inf"),
     r"block\.toml.*sigma_image_px"),
    ("defaults-scalar", edits(regex_text("block.toml", r"^\[defaults\]\n#.*\nsigma_image_px = 0.5\n", ""),
                              replace_text("block.toml", 'format = "ba-block/1"\n', 'format = "ba-block/1"\ndefaults = 0.5\n')),
     r"block\.toml.*defaults"),
    ("observations-empty", _bytes("observations.csv", lambda b: b""), r"observations\.csv"),
]


@pytest.mark.parametrize(("edit", "names"), [(e, n) for _i, e, n in READ_PROBES], ids=[i for i, _e, _n in READ_PROBES])
def test_read_block_of_a_bad_folder(tmp_path: Path, edit: Callable[[Path], None], names: str) -> None:
    _copy(tmp_path)
    edit(tmp_path)
    with pytest.raises(BaError, match=names):
        ba.read_block(tmp_path / BLOCK)


@pytest.mark.parametrize(("where", "names"), [
    pytest.param("nowhere", "nowhere", id="no-such-folder"),
    pytest.param("notes.txt", r"notes\.txt", id="a-file"),
    pytest.param(123, "123", id="an-int"),
    pytest.param(None, r"None|folder|path", id="none"),
])
def test_read_block_of_no_block(tmp_path: Path, where: Any, names: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("my notes\n", encoding="utf-8")
    with pytest.raises(BaError, match=names):
        ba.read_block(where)
