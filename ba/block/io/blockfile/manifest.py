"""``block.toml``, the manifest of a block folder: every convention stated explicitly.

Reading parses the TOML, refuses unknown sections and keys (listing the ones allowed),
checks the values of ``[object_frame]``, ``[conventions]``, ``[defaults]`` and ``[files]``
and of the optional sections (``manifest_sections``), and gives the ``Manifest`` the tables
are read with. Writing states the block's conventions with a comment on each.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ba.block.io.blockfile.columns import OPENCV_CALIBRATION_ALIASES
from ba.block.io.blockfile.manifest_keys import (
    FORMAT,
    MANIFEST,
    MANIFEST_KEYS,
    MANIFEST_TYPES,
    OPTIONAL_FILES,
    REQUIRED_FILES,
    ManifestText,
    toml_string,
    type_problem,
)
from ba.block.io.blockfile.manifest_sections import (
    GnssSpec,
    ImuSpec,
    MountingSpec,
    calibration_section,
    check_calibration,
    check_gnss,
    check_imu,
    check_mounting,
    gnss_section,
    imu_section,
    mounting_section,
)
from ba.block.io.blockfile.number_text import float_texts
from ba.block.io.blockfile.problems import ReadLog
from ba.block.io.text import TextFileError, utf8_text
from ba.block.model import AXIS_DIRECTIONS, OPENCV_CALIBRATION_PARAMETERS, Block, FileFormat
from ba.conventions import rotation as rot
from ba.conventions.units import ANGLE_UNITS

__all__ = ["Manifest", "read_manifest", "manifest_text"]


@dataclass(frozen=True, eq=False)
class Manifest:
    """What a valid manifest says: the block's name, the object frame's name, the rotation
    parameterisation of images.csv, the file format, the table of each role of ``[files]``
    (``"cameras"`` -> ``"cameras.csv"``, ...), the specs of the optional sections (None where
    absent) and the interior orientation parameters estimated (names of
    ``CALIBRATION_PARAMETERS``, or of ``OPENCV_CALIBRATION_PARAMETERS`` where the
    ``distortion_model`` is ``"opencv"``: then ``calibration_all`` says whether they are
    ``"all"``, every parameter of the cameras' models, and ``calibration_line`` is the line of
    ``[calibration] estimate``, for the reader's messages about the cameras' models)."""

    name: str
    object_frame: str
    rotation: rot.Parameterisation
    file_format: FileFormat
    files: dict[str, str]
    imu: ImuSpec | None
    gnss: GnssSpec | None
    mounting: MountingSpec | None
    calibration: tuple[str, ...]
    distortion_model: str = "photogrammetric"
    calibration_all: bool = False
    calibration_line: int | None = None


def read_manifest(log: ReadLog) -> Manifest | None:
    """The manifest of ``log.folder``, checked; None where the tables cannot be read with it
    (the problems say why)."""
    m = _parse(log)
    if m is None:
        return None
    _check_keys(m)
    if m.data.get("format") != FORMAT and "format" not in m.refused:
        m.add(m.line(None, "format"), "format", f"expected format = \"{FORMAT}\", got {m.data.get('format')!r}")
    frame_name = m.get("object_frame", "name", "local")
    axes = m.get("object_frame", "axes", [])
    axes_ok = _object_frame(m, axes)
    par, unit, fmt = _conventions(m, axes_ok)
    model = _distortion_model(m)
    files = _files(m)
    imu = check_imu(m, frame_name, axes, axes_ok) if "imu" in files else None
    gnss = check_gnss(m) if "gnss" in files else None
    mounting = check_mounting(m, unit) if "mounting" in files else None
    if model == "opencv":
        calibration = check_calibration(m, OPENCV_CALIBRATION_PARAMETERS, OPENCV_CALIBRATION_ALIASES)
    else:
        calibration = check_calibration(m)
    if par is None or fmt is None or model is None or any(k not in files for k in REQUIRED_FILES):
        return None
    return Manifest(str(m.data.get("name", "")), str(frame_name), par, fmt, files, imu, gnss, mounting, calibration,
                    model, m.section("calibration").get("estimate") == "all", m.line("calibration", "estimate"))


def _distortion_model(m: ManifestText) -> str | None:
    """``[conventions] distortion_model``: the form of cameras.csv, ``photogrammetric`` (c, x0,
    y0 in mm, a pixel size) or ``opencv`` (fx, fy, cx, cy in px); None where it is wrong, or
    where it cannot go with the image coordinates (reported)."""
    model = m.get("conventions", "distortion_model", "photogrammetric", choices=("photogrammetric", "opencv"))
    if "distortion_model" in m.section("conventions") and model != m.section("conventions")["distortion_model"]:
        return None  # not one of the choices: reported
    if model == "opencv" and m.section("conventions").get("image_coordinates") == "photo":
        m.add(m.line("conventions", "image_coordinates"), "conventions.image_coordinates",
              "'photo' coordinates (mm from the format centre) need a pixel size, which cameras in the OpenCV form "
              "(distortion_model = \"opencv\") do not have: give the observations in pixels (image_coordinates = "
              "\"pixel\")")
        return None
    return str(model)


def _parse(log: ReadLog) -> ManifestText | None:
    path = log.folder / MANIFEST
    name = str(path)
    if not log.folder.exists():
        log.add(str(log.folder), None, None, "no such folder: a block is a folder with a block.toml manifest")
        return None
    if not log.folder.is_dir():
        log.add(str(log.folder), None, None, "not a folder: a block is a folder with a block.toml manifest")
        return None
    if not path.is_file():
        log.add(name, None, None, "missing: a block folder has a block.toml manifest")
        return None
    try:
        text = utf8_text(path)
    except TextFileError as exc:
        log.add(name, exc.line, None, exc.detail)
        return None
    if not text.strip():
        log.add(name, None, None, "empty: a manifest has at least format = \"ba-block/1\" and the [files] it names")
        return None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        log.add(name, int(m.group(1)) if m else None, None, f"not valid TOML: {exc}")
        return None
    return ManifestText(log, data, text)


def _check_keys(m: ManifestText) -> None:
    """Unknown sections and keys, each with the nearest known one and the ones allowed, and
    the type of every known key (``MANIFEST_TYPES``). What is refused is dropped from
    ``m.data``, so that the checks of the values see only values of the right type."""
    sections = [s for s in MANIFEST_KEYS if s]
    for key, value in list(m.data.items()):
        if key in MANIFEST_KEYS and key is not None:
            if not isinstance(value, dict):
                m.add(m.line(None, key), key, f"[{key}] is a section: {type_problem(value, 'table')}")
                del m.data[key]
                continue
            for sub in list(value):
                if sub not in MANIFEST_KEYS[key]:
                    known = MANIFEST_KEYS[key]
                    m.add(m.line(key, sub), f"{key}.{sub}",
                          f"unknown key; [{key}] takes {', '.join(sorted(known))}{_nearest(sub, known)}")
                    del value[sub]
                else:
                    _check_type(m, key, sub, value)
        elif key in MANIFEST_KEYS[None]:
            _check_type(m, None, key, m.data)
        elif isinstance(value, dict):
            m.add(m.line(key, None), f"[{key}]",
                  f"unknown section; expected one of {', '.join('[' + s + ']' for s in sections)}{_nearest(key, set(sections))}")
            del m.data[key]
        else:
            m.add(m.line(None, key), key,
                  f"unknown key; the top level takes {', '.join(sorted(MANIFEST_KEYS[None]))} and the sections "
                  + ", ".join("[" + s + "]" for s in sections) + _nearest(key, MANIFEST_KEYS[None] | set(sections)))
            del m.data[key]


def _nearest(key: str, known: set[str]) -> str:
    """``: did you mean 'rotation'?`` for the known key nearest ``key``, or ``""``."""
    near = difflib.get_close_matches(key, sorted(known), n=1, cutoff=0.6)
    return f"; did you mean {near[0]!r}?" if near else ""


def _check_type(m: ManifestText, section: str | None, key: str, table: dict[str, Any]) -> None:
    """The type of ``table[key]`` (of ``[section]``), refused and dropped where wrong."""
    kind = MANIFEST_TYPES.get((section, key))
    why = None if kind is None else type_problem(table[key], kind)
    if why is not None:
        dotted = key if section is None else f"{section}.{key}"
        m.add(m.line(section, key), dotted, why)
        m.refused.add(dotted)
        del table[key]


def _object_frame(m: ManifestText, axes: Any) -> tuple[str, ...]:
    """``[object_frame] axes`` where they are valid (a right-handed frame), else (); a
    left-handed frame is refused, never taken as right-handed."""
    handed = m.get("object_frame", "handedness", "right", choices=("right", "left"))
    axes_ok: tuple[str, ...] = ()
    if axes:
        line = m.line("object_frame", "axes")
        if not (isinstance(axes, list) and len(axes) == 3 and all(a in AXIS_DIRECTIONS for a in axes)):
            m.add(line, "object_frame.axes",
                  f"expected three of {', '.join(AXIS_DIRECTIONS)} (e.g. [\"east\", \"north\", \"up\"]), got {axes!r}")
        else:
            A = np.array([AXIS_DIRECTIONS[a] for a in axes], dtype=float)
            det = np.linalg.det(A)
            if abs(det) < 0.5:
                m.add(line, "object_frame.axes", f"{axes}: two axes are parallel")
            elif det < 0:
                m.add(line, "object_frame.axes",
                      f"{', '.join(axes)} is a left-handed frame; the object frame must be right-handed: swap the "
                      f"first two axes (e.g. east, north, up) or flip the third")
            else:
                axes_ok = tuple(axes)
    if handed == "left":
        m.add(m.line("object_frame", "handedness"), "object_frame.handedness",
              "a left-handed object frame is refused: convert it by an explicit reflection (flip one axis) first")
    return axes_ok


def _conventions(m: ManifestText,
                 axes_ok: tuple[str, ...]) -> tuple[rot.Parameterisation | None, str | None, FileFormat | None]:
    """``[conventions]`` and ``[defaults]``: the rotation parameterisation of images.csv, the
    angle unit and the file format (None where they cannot be made)."""
    rot_name = m.get("conventions", "rotation", required=True)
    zero = m.get("conventions", "zero", "aerial", choices=("aerial", "terrestrial"))
    par = None
    if rot_name is not None:
        try:
            par = rot.parameterisation(rot_name, zero=zero)
        except ValueError as exc:
            m.add(m.line("conventions", "rotation"), "conventions.rotation", str(exc))
    unit = m.get("conventions", "angle_unit", required=True, choices=ANGLE_UNITS)
    coords = m.get("conventions", "image_coordinates", required=True, choices=("pixel", "photo"))
    origin = m.get("conventions", "pixel_origin", "corner", choices=("corner", "center"))
    sig_key = "sigma_image_px" if coords != "photo" else "sigma_image_mm"
    other = "sigma_image_mm" if coords != "photo" else "sigma_image_px"
    if other in m.section("defaults"):
        m.add(m.line("defaults", other), f"defaults.{other}", f"inconsistent with image_coordinates = {coords!r}: use {sig_key}")
    sigma = m.positive("defaults", sig_key, sigma_unit=sig_key.rsplit("_", 1)[1])
    if sigma is None:
        sigma = 1.0
    fmt = None
    if unit in ANGLE_UNITS and coords in ("pixel", "photo"):
        fmt = FileFormat(angle_unit=unit, image_coordinates=coords, pixel_origin=origin or "corner",
                         sigma_image=float(sigma), axes=axes_ok)
    return par, unit, fmt


def _files(m: ManifestText) -> dict[str, str]:
    """``[files]``: the table of each role, a file name inside the block folder."""
    files = {}
    for key in REQUIRED_FILES + OPTIONAL_FILES:
        value = m.get("files", key, required=key in REQUIRED_FILES)
        if value is not None:
            if not isinstance(value, str) or not value or Path(value).is_absolute() or ".." in Path(value).parts:
                m.add(m.line("files", key), f"files.{key}", f"expected a file name inside the block folder, got {value!r}")
            else:
                files[key] = value
    return files


# --------------------------------------------------------------------------------------
# writing


def manifest_text(block: Block, fmt: FileFormat, files: dict[str, str], *, opencv: bool = False) -> str:
    """The text of ``block.toml`` for ``block`` written in ``fmt`` with the tables ``files``;
    ``opencv``: its cameras are in the OpenCV form (``opencv_cameras_table.is_opencv_block``)."""
    par = block.rotation
    sig_key = "sigma_image_px" if fmt.image_coordinates == "pixel" else "sigma_image_mm"
    lines = [
        "# A photogrammetric block for ba; the format is described in ba's README, \"Block format\".",
        f"format = {toml_string(FORMAT)}",
        f"name = {toml_string(block.name)}",
        "",
        "[object_frame]",
        "# right-handed, metres",
        f"name = {toml_string(block.object_frame)}",
    ]
    if fmt.axes:
        lines.append("axes = [" + ", ".join(toml_string(a) for a in fmt.axes) + "]")
    lines += [
        "",
        "[conventions]",
        "# images.csv holds the parameters of M = R_photo_from_object in this parameterisation,",
        "# counted from this zero attitude (aerial: nadir view; terrestrial: level view along +Y)",
        f"rotation = {toml_string(par.name)}",
        f"zero = {toml_string(par.zero)}",
        f"angle_unit = {toml_string(fmt.angle_unit)}",
        "# pixel: u right, v down; photo: mm from the format centre, x right, y up",
        f"image_coordinates = {toml_string(fmt.image_coordinates)}",
        "# corner: the outer corner of the first pixel is (0, 0); center: its centre is (0, 0)",
        f"pixel_origin = {toml_string(fmt.pixel_origin)}",
    ]
    if opencv:
        lines += ["# opencv: cameras.csv holds each camera's model (COLMAP's names), fx, fy, cx, cy in px",
                  "# (cx, cy in pixel_origin) and OpenCV's distortion coefficients k1 ... k6, p1, p2",
                  "distortion_model = \"opencv\""]
    else:
        lines.append("distortion_model = \"photogrammetric\"")
    lines += [
        "",
        "[defaults]",
        "# sigma of an image observation whose sigma cell is empty or absent",
        f"{sig_key} = {float_texts([fmt.sigma_image])[0]}",
        "",
        "[files]",
    ]
    lines += [f"{k} = {toml_string(v)}" for k, v in files.items()]
    lines += imu_section(block, fmt) + gnss_section(block) + mounting_section(block) + calibration_section(block)
    return "\n".join(lines) + "\n"
