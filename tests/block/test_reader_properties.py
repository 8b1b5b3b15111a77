"""Property-based tests of the block-folder reader (hypothesis): whatever the files hold,
``read_block`` returns a block that ``check_block`` accepts, or raises a ``BaError`` whose
message names a file of the folder; never any other exception.

Valid blocks (small: 2-4 images, 4-8 points, every convention of the format) are written and
read back, and must give the same arrays. Corrupted blocks start from one valid block and
change one file: bytes inserted, deleted, replaced; a cut at any position; another encoding;
fields swapped; cells replaced by huge, tiny, NaN, infinite or non-numbers; wrong TOML types;
empty, missing, duplicated headers.

Examples per run (the ``slow`` set in brackets): round trip 40 (2,000), corrupted tables 80
(4,000), corrupted manifest 60 (2,000); with the DBAT readers of
``test_reader_properties_dbat.py`` 100 (3,000), the slow set generates 11,000 files.
"""

from __future__ import annotations

import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import strategies as st
from reader_mutations import byte_mutations, other_encodings, property_test

from ba.block import Block, FileFormat, GnssPositions, Images, ImuAttitudes, Mountings, Observations, Points
from ba.block.io.blockfile import read_block, write_block
from ba.block.validation import check_block
from ba.conventions import rotation as rot
from ba.errors import BaError
from ba.geometry.camera import InteriorOrientation, PhotogrammetricDistortion

# --------------------------------------------------------------------------------------
# valid blocks


PARAMETERISATIONS = ["omega-phi-kappa", "kappa-phi-omega", "phi-omega-kappa", "omega-phi-omega", "rodrigues",
                     "quaternion", "rotation-vector"]


@st.composite
def valid_blocks(draw: st.DrawFn) -> Block:
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    par = rot.parameterisation(draw(st.sampled_from(PARAMETERISATIONS)), zero=draw(st.sampled_from(["aerial", "terrestrial"])))
    fmt = FileFormat(draw(st.sampled_from(["deg", "gon", "rad"])), draw(st.sampled_from(["pixel", "photo"])),
                     draw(st.sampled_from(["corner", "center"])), draw(st.sampled_from([0.3, 1.0, 2.5])))
    n_img, n_pt = draw(st.integers(2, 4)), draw(st.integers(4, 8))
    width, height = draw(st.sampled_from([(640, 480), (6000, 4000), (7680, 13824)]))
    cam = InteriorOrientation(principal_distance_mm=float(rng.uniform(5, 150)),
                              principal_point_mm=(float(rng.normal(0, 0.05)), float(rng.normal(0, 0.05))),
                              image_size_px=(width, height), pixel_size_mm=(0.004, 0.004),
                              distortion=PhotogrammetricDistortion(k1_per_mm2=float(rng.normal(0, 1e-4))))
    M = rot.to_matrix(rng.normal(0, 0.4, (n_img, 3)), "opk")
    sigma_center = np.where(rng.random((n_img, 3)) < 0.3, 0.05, np.nan)
    images = Images.build([f"I{k}" for k in range(n_img)], ["cam"] * n_img, rng.uniform(-1e3, 1e3, (n_img, 3)),
                          rot.from_matrix(M, par, warn=False), k=par.size, sigma_center=sigma_center,
                          name=[draw(st.sampled_from(["", "é.jpg", "a b.JPG", "x"])) for _ in range(n_img)])
    roles = rng.choice(["tie", "control", "check"], n_pt)
    coords = rng.uniform(-500, 500, (n_pt, 3))
    sigma = np.where((roles == "control")[:, None], rng.uniform(0.01, 0.05, (n_pt, 3)), np.nan)
    labels = [draw(st.text(st.characters(blacklist_categories=["Cs", "Cc"], blacklist_characters=",\"#"), max_size=6))
              .strip() for _ in range(n_pt)]
    points = Points.build([f"P{k}" for k in range(n_pt)], roles, coords, sigma, labels)
    img, pt = np.meshgrid(np.arange(n_img), np.arange(n_pt), indexing="ij")
    pixels = rng.uniform(0, 1, (n_img * n_pt, 2)) * [width, height]
    obs = Observations.build(img.ravel(), pt.ravel(), pixels, rng.choice([0.5, 1.0, fmt.sigma_image], n_img * n_pt))
    return Block({"cam": cam}, images, points, obs, rotation=par, name="hypothesis", file_format=fmt)


def _columns(block: Block) -> dict[str, np.ndarray]:
    """Every array of the images, points and observations, by ``table.field`` (the optional
    ones, as points.colour_rgb, where they are there)."""
    return {f"{t}.{n}": getattr(getattr(block, t), n) for t in ("images", "points", "observations")
            for n in getattr(block, t).__dataclass_fields__ if getattr(getattr(block, t), n) is not None}


def _same_arrays(a: Block, b: Block) -> None:
    back = _columns(b)
    assert set(back) == set(_columns(a))
    texts = {k: v for k, v in _columns(a).items() if v.dtype == object}
    assert {k: list(v) for k, v in texts.items()} == {k: list(back[k]) for k in texts}
    for key, values in _columns(a).items():
        if key not in texts:
            np.testing.assert_allclose(values, back[key], rtol=1e-13, atol=1e-12, equal_nan=True, err_msg=key)


def _round_trip(block: Block) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = write_block(block, Path(tmp) / "b")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            back = read_block(folder)
        _same_arrays(block, back)
        assert back.cameras == block.cameras
        assert check_block(back) == []


test_round_trip, test_round_trip_slow = property_test(40, 2000, valid_blocks(), _round_trip)


# --------------------------------------------------------------------------------------
# corrupted blocks


def _base_block(sensors: bool) -> Block:
    """One valid block with every optional column; ``sensors``: with IMU, GNSS, a mounting
    and a self-calibration (the start of each corruption)."""
    rng = np.random.default_rng(7)
    cam = InteriorOrientation(principal_distance_mm=35.0, principal_point_mm=(0.01, -0.02), image_size_px=(6000, 4000),
                              pixel_size_mm=(0.0039, 0.0039), distortion=PhotogrammetricDistortion(k1_per_mm2=1e-4))
    n_img, n_pt = 3, 5
    images = Images.build(["a", "b", "c"], ["cam"] * n_img, rng.uniform(-100, 100, (n_img, 3)) + [0, 0, 500],
                          rng.normal(0, 0.1, (n_img, 3)), sigma_center=np.full((n_img, 3), 0.05),
                          sigma_rotation=np.full((n_img, 3), 0.001), name=["a.jpg", "b.jpg", "c.jpg"])
    points = Points.build(["p1", "p2", "p3", "p4", "p5"], ["control", "control", "check", "tie", "tie"],
                          rng.uniform(-50, 50, (n_pt, 3)), [[0.01, 0.01, 0.02]] * 2 + [[np.nan] * 3] * 3,
                          ["one", "two", "", "", "Zürich"])
    img, pt = np.meshgrid(np.arange(n_img), np.arange(n_pt), indexing="ij")
    obs = Observations.build(img.ravel(), pt.ravel(), rng.uniform(100, 3900, (n_img * n_pt, 2)) + [1000, 0],
                             rng.choice([0.5, 1.0], n_img * n_pt))
    block = Block({"cam": cam}, images, points, obs, name="base", file_format=FileFormat("deg"))
    if not sensors:
        return block
    imu = ImuAttitudes(np.arange(n_img), rng.normal(0, 0.5, (n_img, 3)), np.full((n_img, 3), 1e-4),
                       rot.parameterisation("kappa-phi-omega"))
    gnss = GnssPositions(np.arange(n_img), rng.uniform(-1e3, 1e3, (n_img, 3)), np.full((n_img, 3), 0.05))
    mounting = Mountings.build(["cam"], np.zeros((1, 3)), np.full((1, 3), 0.01), [[0.1, 0.2, 0.3]], np.full((1, 3), 0.01))
    return block.replace(imu=imu, gnss=gnss, mounting=mounting, calibration=("c", "x0", "y0", "k1"),
                         camera_sigma={"cam": np.array([0.01, 0.005, 0.005] + [np.nan] * 7)})


def _base_files(sensors: bool) -> dict[str, bytes]:
    with tempfile.TemporaryDirectory() as tmp:
        folder = write_block(_base_block(sensors), Path(tmp) / "b")
        return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


BASES = [_base_files(False), _base_files(True)]
NASTY_CELLS = ["", "nan", "NaN", "inf", "-inf", "1e309", "1e300", "-1e300", "1e-300", "0", "-1", "-0", "abc", "1,5", "0x10",
               "9" * 400, "1e-5", "  ", "\"", "\"a,b\"", "é", "∞", "1_000", "+5", ".5", "5.", "1e", "--1"]
NASTY_TOML = ["0.5", "5", "true", "[1, 2]", "{ a = 1 }", "inf", "nan", "-inf", "\"x\"", "[]", "\"\"", "1e300", "1e-300",
              "0", "-1", "[\"a\", 1]", "1979-05-27", "\"deg\"", "\"pixel\"", "\"omega-phi-kappa\""]


def _table_mutation(data: bytes, draw: st.DrawFn) -> bytes | None:
    """One change of a CSV table's bytes; None deletes the file."""
    kind = draw(st.sampled_from(["bytes", "bytes", "bytes", "bytes", "encoding", "swap", "cell", "header", "empty",
                                 "missing", "no-newline"]))
    if kind == "bytes":
        return draw(byte_mutations(data))
    if kind == "encoding":
        return draw(other_encodings(data.decode("utf-8", "replace").replace("a", "é", 1)))
    lines = data.decode("utf-8", "replace").split("\n")  # a second change may meet a first one's bytes
    if kind in ("swap", "cell"):
        row = draw(st.integers(0, max(len(lines) - 2, 0)))
        cells = lines[row].split(",")
        i, j = draw(st.integers(0, len(cells) - 1)), draw(st.integers(0, len(cells) - 1))
        if kind == "swap":
            cells[i], cells[j] = cells[j], cells[i]
        else:
            cells[i] = draw(st.sampled_from(NASTY_CELLS))
        lines[row] = ",".join(cells)
    elif kind == "header":
        lines.insert(draw(st.integers(0, len(lines) - 1)), lines[0])
    elif kind == "empty":
        return b""
    elif kind == "missing":
        return None
    else:
        return data.rstrip(b"\n")
    return "\n".join(lines).encode("utf-8")


@st.composite
def corrupted_tables(draw: st.DrawFn) -> dict[str, bytes | None]:
    files: dict[str, bytes | None] = dict(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 2))):
        name = draw(st.sampled_from(sorted(n for n in files if n.endswith(".csv"))))
        data = files[name]
        files[name] = _table_mutation(data if data else b"x\n", draw)
    return files


@st.composite
def corrupted_manifests(draw: st.DrawFn) -> dict[str, bytes | None]:
    files: dict[str, bytes | None] = dict(draw(st.sampled_from(BASES)))
    lines = (files["block.toml"] or b"").decode("utf-8").split("\n")
    keyed = [k for k, s in enumerate(lines) if "=" in s and not s.startswith("#")]
    kind = draw(st.sampled_from(["value", "value", "top-level", "unknown", "duplicate", "bytes", "encoding", "section"]))
    k = draw(st.sampled_from(keyed))
    key = lines[k].split("=")[0].strip()
    if kind == "value":
        lines[k] = f"{key} = {draw(st.sampled_from(NASTY_TOML))}"
    elif kind == "top-level":
        top = draw(st.sampled_from(["defaults", "conventions", "files", "imu", "gnss", "calibration", key]))
        lines.insert(1, f"{top} = {draw(st.sampled_from(NASTY_TOML))}")
    elif kind == "unknown":
        lines.insert(k + 1, f"{key}s = {draw(st.sampled_from(NASTY_TOML))}")
    elif kind == "duplicate":
        lines.insert(k + 1, lines[k])
    elif kind == "section":
        lines.insert(draw(st.integers(0, len(lines))), draw(st.sampled_from(["[defaults]", "[imu]", "[gnss]", "[x]",
                                                                               "[[files]]", "[conventions.rotation]"])))
    data = "\n".join(lines).encode("utf-8")
    if kind == "bytes":
        data = draw(byte_mutations(data))
    elif kind == "encoding":
        data = draw(other_encodings(data.decode("utf-8").replace("name = \"base\"", "name = \"café\"")))
    files["block.toml"] = data
    return files


def _read_corrupted(files: dict[str, bytes | None]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "b"
        folder.mkdir()
        for name, data in files.items():
            if data is not None:
                (folder / name).write_bytes(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                block = read_block(folder)
            except BaError as exc:
                assert str(folder) in str(exc), str(exc)
                return
            assert isinstance(block, Block)
            check_block(block)  # what the reader accepts, the checks of a Python block accept
        shutil.rmtree(folder)


test_corrupted_tables, test_corrupted_tables_slow = property_test(80, 4000, corrupted_tables(), _read_corrupted)
test_corrupted_manifest, test_corrupted_manifest_slow = property_test(60, 2000, corrupted_manifests(), _read_corrupted)
