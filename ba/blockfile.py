"""The block format: a folder with a ``block.toml`` manifest and CSV tables.

The manifest states every convention explicitly; the column names of the tables carry
their units. Reading checks everything and reports each problem as
``FILE:LINE: column COLUMN: what is wrong`` (``FILE:LINE: key KEY: ...`` in the manifest);
all problems are collected before a ``BlockFormatError`` is raised. Writing goes through a
temporary folder, so a block is written whole or not at all. The README, "Block format",
documents the format with a complete example.
"""

from __future__ import annotations

import csv
import gc
import io
import json
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ba import rotation as rot
from ba.atomic import atomic_directory
from ba.block import ROLES, Block, FileFormat, GnssPositions, Images, ImuAttitudes, Observations, Points, control_kind
from ba.camera import InteriorOrientation, PhotogrammetricDistortion
from ba.units import ANGLE_UNITS, rad_from, rad_to

__all__ = [
    "FORMAT",
    "block_files",
    "FileFormat",
    "BlockFormatError",
    "Problem",
    "read_block",
    "write_block",
    "write_block_files",
]

FORMAT = "ba-block/1"
MANIFEST = "block.toml"

#: axis names allowed in ``[object_frame] axes`` and their directions in a right-handed
#: east-north-up reference
_AXIS_DIRECTIONS = {
    "east": (1, 0, 0), "west": (-1, 0, 0), "north": (0, 1, 0), "south": (0, -1, 0),
    "up": (0, 0, 1), "down": (0, 0, -1),
}


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a block file: where, and what."""

    file: str
    line: int | None
    field: str | None
    message: str
    kind: str = "column"  # "column" for a CSV column, "key" for a manifest key

    def __str__(self) -> str:
        where = self.file if self.line is None else f"{self.file}:{self.line}"
        what = "" if self.field is None else f"{self.kind} {self.field}: "
        return f"{where}: {what}{self.message}"


class BlockFormatError(ValueError):
    """A block folder that cannot be read as it is; ``problems`` lists every finding."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        head = "\n".join(str(p) for p in self.problems[:50])
        more = f"\n... and {len(self.problems) - 50} more" if len(self.problems) > 50 else ""
        super().__init__(head + more)


# --------------------------------------------------------------------------------------
# the tables' columns


def _angle_columns(par: rot.Parameterisation, unit: str) -> list[str]:
    if par.kind == "quaternion":
        return ["qw", "qx", "qy", "qz"]
    if par.kind == "rodrigues":
        return ["g1", "g2", "g3"]
    names = par.parameter_names
    return [f"{n}_{unit}" for n in names]


def _image_columns(fmt: FileFormat) -> tuple[str, str]:
    return ("px", "px") if fmt.image_coordinates == "pixel" else ("mm", "mm")


CAMERA_REQUIRED = ["camera", "c_mm", "x0_mm", "y0_mm", "width_px", "height_px", "pixel_width_mm", "pixel_height_mm"]
CAMERA_DISTORTION = ["k1_per_mm2", "k2_per_mm4", "k3_per_mm6", "p1_per_mm", "p2_per_mm", "aspect_offset", "skew"]
POINT_COLUMNS = ["point", "role", "X_m", "Y_m", "Z_m", "sigma_X_m", "sigma_Y_m", "sigma_Z_m"]
_UNIT_SUFFIX = re.compile(r"^(?P<base>.+?)_(?P<unit>m|mm|px|rad|deg|gon|ft|us_ft|grad|arcsec|cm|km)$")


# --------------------------------------------------------------------------------------
# reading


class _Reader:
    """Collects problems while the manifest and tables are read."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.problems: list[Problem] = []
        self.failed: set[str] = set()  # tables that could not be read: no cascade of unknown ids

    def add(self, file, line, fld, message, kind="column"):
        self.problems.append(Problem(str(file), line, fld, message, kind))

    # -- manifest --------------------------------------------------------------------

    def manifest(self):
        path = self.folder / MANIFEST
        name = self._rel(path)
        if not path.is_file():
            self.add(name, None, None, "missing: a block folder has a block.toml manifest")
            return None, ""
        text = path.read_text(encoding="utf-8")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            m = re.search(r"line (\d+)", str(exc))
            self.add(name, int(m.group(1)) if m else None, None, f"not valid TOML: {exc}")
            return None, text
        return data, text

    def _rel(self, path: Path) -> str:
        return str(path)

    # -- CSV ---------------------------------------------------------------------------

    def table(self, relname: str, required: list[str], optional: list[str], *, expect_units=None, raw=False):
        """Rows of a CSV table as (line, {column: text}) (``raw``: (line, [texts])); checks the header."""
        path = self.folder / relname
        fname = self._rel(path)
        if not path.is_file():
            self.add(fname, None, None, "missing: named in block.toml [files]")
            self.failed.add(relname)
            return fname, None, []
        header, rows = None, []
        for line, cells in _csv_rows(path):
            if header is None:
                header = (line, cells)
                continue
            rows.append((line, cells))
        if header is None:
            self.add(fname, None, None, "empty: expected a header line with the column names")
            return fname, None, []
        hline, names = header
        allowed = required + optional
        ok = True
        seen = set()
        misnamed = set()
        for col in names:
            if col in seen:
                self.add(fname, hline, col, "appears twice in the header")
                ok = False
            seen.add(col)
            if col not in allowed:
                message, meant = self._unknown_column(col, allowed, expect_units)
                self.add(fname, hline, col, message)
                misnamed.add(meant)
                ok = False
        for col in required:
            if col not in names and col not in misnamed:
                self.add(fname, hline, col, f"missing: {Path(relname).name} needs the columns {', '.join(required)}")
                ok = False
        if not ok:
            self.failed.add(relname)
            return fname, None, []
        out = []
        for line, cells in rows:
            if len(cells) != len(names):
                self.add(fname, line, None, f"has {len(cells)} fields, the header has {len(names)}", kind="column")
                continue
            out.append((line, cells if raw else dict(zip(names, cells))))
        return fname, names, out

    def _unknown_column(self, col, allowed, expect_units):
        m = _UNIT_SUFFIX.match(col)
        if m:
            same_base = [a for a in allowed if _UNIT_SUFFIX.match(a) and _UNIT_SUFFIX.match(a).group("base") == m.group("base")]
            if same_base:
                want = _UNIT_SUFFIX.match(same_base[0]).group("unit")
                why = f" ({expect_units})" if expect_units and want in ANGLE_UNITS else ""
                return f"unit {m.group('unit')} is inconsistent with the block: expected {same_base[0]}{why}", same_base[0]
        return f"unknown column; expected {', '.join(allowed)}", None

    # -- cells ---------------------------------------------------------------------------

    def number(self, fname, line, col, text, *, required=False, positive=False, nonnegative=False,
               integer=False):
        if text == "":
            if required:
                self.add(fname, line, col, "empty: a value is needed here")
            return math.nan
        try:
            value = float(text)
        except ValueError:
            self.add(fname, line, col, f"{text!r} is not a number")
            return math.nan
        if not math.isfinite(value):
            self.add(fname, line, col, f"{text!r}: expected a finite number (leave the cell empty for an unknown value)")
            return math.nan
        if positive and value <= 0:
            self.add(fname, line, col, f"{text}: expected a positive number")
        if nonnegative and value < 0:
            self.add(fname, line, col, f"{text}: expected a number >= 0")
        if integer and not value.is_integer():
            self.add(fname, line, col, f"{text}: expected a whole number")
        return value


def _csv_rows(path: Path):
    """(line number, stripped cells) of the rows of a CSV file, skipping blank lines and
    lines that start with '#'. Files without quotes take a fast path of plain splits."""
    text = path.read_text(encoding="utf-8")
    if '"' not in text and "\r" not in text:
        needs_strip = " " in text or "\t" in text
        for n, raw in enumerate(text.split("\n"), start=1):
            if not raw or raw[0] == "#":
                continue
            cells = raw.split(",")
            if needs_strip:
                cells = [c.strip() for c in cells]
                if cells[0].startswith("#"):
                    continue
            if any(cells):
                yield n, cells
        return
    reader = csv.reader(io.StringIO(text, newline=""))
    for row in reader:
        cells = [c.strip() for c in row]
        if any(cells) and not cells[0].startswith("#"):
            yield reader.line_num, cells


def _numbers(r: _Reader, fname, lines, col, texts, *, required=False, positive=False, nonnegative=False) -> np.ndarray:
    """A column of texts -> floats, vectorised; the cells that fail are checked one by one
    (``_Reader.number``) so that each gets its message; empty cells are NaN."""
    arr = np.asarray(texts, dtype=object)
    empty = arr == ""
    out = np.full(len(arr), np.nan)
    try:
        out[~empty] = np.asarray(arr[~empty], dtype=float)
        bad = ~empty & ~np.isfinite(out)
        if positive:
            bad |= ~empty & ~(out > 0)
        if nonnegative:
            bad |= ~empty & ~(out >= 0)
    except ValueError:
        bad = ~empty
    if required:
        bad |= empty
    for k in np.flatnonzero(bad):
        out[k] = r.number(fname, lines[k], col, arr[k], required=required, positive=positive, nonnegative=nonnegative)
    return out


def _find_line(text: str, section: str | None, key: str) -> int | None:
    """The line of ``key = ...`` in ``[section]`` of a TOML text (for messages)."""
    current = None
    for n, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        m = re.match(r"^\[([^\]]+)\]", s)
        if m:
            current = m.group(1).strip()
            if section is not None and key is None and current == section:
                return n
            continue
        if re.match(rf"^{re.escape(key)}\s*=", s) and (current == section):
            return n
    return None


_MANIFEST_KEYS = {
    None: {"format", "name", "description"},
    "object_frame": {"name", "axes", "handedness"},
    "conventions": {"rotation", "zero", "angle_unit", "image_coordinates", "pixel_origin", "distortion_model"},
    "defaults": {"sigma_image_px", "sigma_image_mm"},
    "files": {"cameras", "images", "points", "observations", "imu", "gnss"},
    "imu": {"rotation", "zero", "angle_unit", "frame", "sigma_default"},
    "gnss": {"sigma_default_m"},
}
_REQUIRED_FILES = ("cameras", "images", "points", "observations")


def _check_manifest(r: _Reader, data: dict, text: str):
    """Validate the manifest; return (name, object_frame, parameterisation, FileFormat, files, imu_spec)."""
    mf = str(r.folder / MANIFEST)
    for key, value in data.items():
        if isinstance(value, dict):
            if key not in _MANIFEST_KEYS or key is None:
                r.add(mf, _find_line(text, key, None), f"[{key}]",
                      f"unknown section; expected one of {', '.join('[' + s + ']' for s in _MANIFEST_KEYS if s)}", kind="key")
                continue
            for sub in value:
                if sub not in _MANIFEST_KEYS[key]:
                    r.add(mf, _find_line(text, key, sub), f"{key}.{sub}",
                          f"unknown key; [{key}] takes {', '.join(sorted(_MANIFEST_KEYS[key]))}", kind="key")
        elif key not in _MANIFEST_KEYS[None]:
            r.add(mf, _find_line(text, None, key), key,
                  f"unknown key; the top level takes {', '.join(sorted(_MANIFEST_KEYS[None]))} and the sections "
                  + ", ".join("[" + s + "]" for s in _MANIFEST_KEYS if s), kind="key")
    if data.get("format") != FORMAT:
        r.add(mf, _find_line(text, None, "format"), "format",
              f"expected format = \"{FORMAT}\", got {data.get('format')!r}", kind="key")

    def get(section, key, default=None, *, choices=None, required=False):
        sec = data.get(section, {}) if isinstance(data.get(section, {}), dict) else {}
        if key not in sec:
            if required:
                r.add(mf, _find_line(text, section, None), f"{section}.{key}", "missing: the block must state it", kind="key")
            return default
        value = sec[key]
        if choices is not None and value not in choices:
            r.add(mf, _find_line(text, section, key), f"{section}.{key}",
                  f"{value!r} is not one of {', '.join(map(str, choices))}", kind="key")
            return default
        return value

    frame_name = get("object_frame", "name", "local")
    axes = get("object_frame", "axes", [])
    handed = get("object_frame", "handedness", "right", choices=("right", "left"))
    axes_ok = ()
    if axes:
        line = _find_line(text, "object_frame", "axes")
        if not (isinstance(axes, list) and len(axes) == 3 and all(a in _AXIS_DIRECTIONS for a in axes)):
            r.add(mf, line, "object_frame.axes",
                  f"expected three of {', '.join(_AXIS_DIRECTIONS)} (e.g. [\"east\", \"north\", \"up\"]), got {axes!r}", kind="key")
        else:
            A = np.array([_AXIS_DIRECTIONS[a] for a in axes], dtype=float)
            det = np.linalg.det(A)
            if abs(det) < 0.5:
                r.add(mf, line, "object_frame.axes", f"{axes}: two axes are parallel", kind="key")
            elif det < 0:
                r.add(mf, line, "object_frame.axes",
                      f"{', '.join(axes)} is a left-handed frame; the object frame must be right-handed: swap the "
                      f"first two axes (e.g. east, north, up) or flip the third", kind="key")
            else:
                axes_ok = tuple(axes)
    if handed == "left":
        r.add(mf, _find_line(text, "object_frame", "handedness"), "object_frame.handedness",
              "a left-handed object frame is refused: convert it by an explicit reflection (flip one axis) first", kind="key")

    rot_name = get("conventions", "rotation", required=True)
    zero = get("conventions", "zero", "aerial", choices=("aerial", "terrestrial"))
    par = None
    if rot_name is not None:
        try:
            par = rot.parameterisation(rot_name, zero=zero)
        except ValueError as exc:
            r.add(mf, _find_line(text, "conventions", "rotation"), "conventions.rotation", str(exc), kind="key")
    unit = get("conventions", "angle_unit", required=True, choices=ANGLE_UNITS)
    coords = get("conventions", "image_coordinates", required=True, choices=("pixel", "photo"))
    origin = get("conventions", "pixel_origin", "corner", choices=("corner", "center"))
    get("conventions", "distortion_model", "photogrammetric", choices=("photogrammetric",))
    sig_key = "sigma_image_px" if coords != "photo" else "sigma_image_mm"
    other = "sigma_image_mm" if coords != "photo" else "sigma_image_px"
    if other in data.get("defaults", {}):
        r.add(mf, _find_line(text, "defaults", other), f"defaults.{other}",
              f"inconsistent with image_coordinates = {coords!r}: use {sig_key}", kind="key")
    sigma = get("defaults", sig_key, 1.0)
    if not isinstance(sigma, (int, float)) or isinstance(sigma, bool) or not sigma > 0:
        r.add(mf, _find_line(text, "defaults", sig_key), f"defaults.{sig_key}", f"expected a positive number, got {sigma!r}", kind="key")
        sigma = 1.0
    files = {}
    for key in _REQUIRED_FILES + ("imu", "gnss"):
        value = get("files", key, required=key in _REQUIRED_FILES)
        if value is not None:
            if not isinstance(value, str) or not value or Path(value).is_absolute() or ".." in Path(value).parts:
                r.add(mf, _find_line(text, "files", key), f"files.{key}",
                      f"expected a file name inside the block folder, got {value!r}", kind="key")
            else:
                files[key] = value
    imu_spec = None
    if "imu" in files:
        try:
            imu_par = rot.parameterisation(get("imu", "rotation", required=True) or "omega-phi-kappa",
                                           zero=get("imu", "zero", "aerial", choices=("aerial", "terrestrial")))
        except ValueError as exc:
            r.add(mf, _find_line(text, "imu", "rotation"), "imu.rotation", str(exc), kind="key")
            imu_par = None
        imu_unit = get("imu", "angle_unit", required=True, choices=ANGLE_UNITS)
        get("imu", "frame", "object", choices=("object",))
        imu_spec = (imu_par, imu_unit)
    fmt = None
    if unit in ANGLE_UNITS and coords in ("pixel", "photo"):
        fmt = FileFormat(angle_unit=unit, image_coordinates=coords, pixel_origin=origin or "corner",
                         sigma_image=float(sigma), axes=axes_ok)
    return data.get("name", ""), frame_name, par, fmt, files, imu_spec


def read_block(folder) -> Block:
    """Read a block folder; raise ``BlockFormatError`` listing every problem found."""
    # Reading creates millions of small lists and strings and no reference cycles; the cyclic
    # garbage collector would rescan them again and again (half the time of a large block).
    collecting = gc.isenabled()
    gc.disable()
    try:
        block, problems = _read(Path(folder))
    finally:
        if collecting:
            gc.enable()
    if problems:
        raise BlockFormatError(problems)
    return block


def _read(folder: Path):
    r = _Reader(folder)
    data, text = r.manifest()
    if data is None:
        return None, r.problems
    name, frame, par, fmt, files, imu_spec = _check_manifest(r, data, text)
    if par is None or fmt is None or any(k not in files for k in _REQUIRED_FILES):
        return None, r.problems
    unit = fmt.angle_unit

    # cameras
    fname, _, rows = r.table(files["cameras"], CAMERA_REQUIRED, CAMERA_DISTORTION + ["name"])
    cameras, cam_line = {}, {}
    for line, row in rows:
        cid = row["camera"]
        if cid == "":
            r.add(fname, line, "camera", "empty: every camera needs an id")
            continue
        if cid in cameras or cid in cam_line:
            r.add(fname, line, "camera", f"duplicate camera id {cid!r} (first on line {cam_line[cid]})")
            continue
        cam_line[cid] = line
        num = {c: r.number(fname, line, c, row[c], required=True, positive=c in ("c_mm", "width_px", "height_px", "pixel_width_mm", "pixel_height_mm"),
                           integer=c in ("width_px", "height_px")) for c in CAMERA_REQUIRED[1:]}
        dist = {c: (r.number(fname, line, c, row[c]) if c in row else math.nan) for c in CAMERA_DISTORTION}
        if any(math.isnan(v) for v in num.values()):
            continue
        try:
            d = PhotogrammetricDistortion(**{c: (0.0 if math.isnan(v) else v) for c, v in dist.items()})
            cameras[cid] = InteriorOrientation(
                principal_distance_mm=num["c_mm"], principal_point_mm=(num["x0_mm"], num["y0_mm"]),
                image_size_px=(int(num["width_px"]), int(num["height_px"])),
                pixel_size_mm=(num["pixel_width_mm"], num["pixel_height_mm"]), distortion=d)
        except (TypeError, ValueError) as exc:
            r.add(fname, line, None, str(exc))
    if rows and not cameras and not r.problems:
        r.add(fname, None, None, "no camera")

    # images
    ang_cols = _angle_columns(par, unit)
    sig_ang_cols = ["sigma_" + c for c in ang_cols]
    img_required = ["image", "camera", "X0_m", "Y0_m", "Z0_m"] + ang_cols
    img_optional = ["sigma_X0_m", "sigma_Y0_m", "sigma_Z0_m"] + sig_ang_cols + ["name"]
    units_text = f"block.toml says rotation = {par.name!r}, angle_unit = {unit!r}"
    fname, _, rows = r.table(files["images"], img_required, img_optional, expect_units=units_text)
    img_ids, img_cam, img_names, centers, params, sc, sr, img_line = [], [], [], [], [], [], [], {}
    for line, row in rows:
        iid = row["image"]
        if iid == "":
            r.add(fname, line, "image", "empty: every image needs an id")
            continue
        if iid in img_line:
            r.add(fname, line, "image", f"duplicate image id {iid!r} (first on line {img_line[iid]})")
            continue
        img_line[iid] = line
        if row["camera"] not in cam_line and files["cameras"] not in r.failed:
            r.add(fname, line, "camera", f"unknown camera id {row['camera']!r}; {files['cameras']} has {', '.join(cam_line) or 'none'}")
        c = [r.number(fname, line, k, row[k]) for k in ("X0_m", "Y0_m", "Z0_m")]
        if 0 < sum(math.isnan(v) for v in c) < 3:
            r.add(fname, line, "X0_m", "a projection centre is given whole (X0_m, Y0_m, Z0_m) or left empty")
        a = [r.number(fname, line, k, row[k]) for k in ang_cols]
        if 0 < sum(math.isnan(v) for v in a) < len(a):
            r.add(fname, line, ang_cols[0], f"a rotation is given whole ({', '.join(ang_cols)}) or left empty")
        # a-priori σ per component: 0 holds it fixed, empty means no prior
        s_c = [r.number(fname, line, k, row.get(k, ""), nonnegative=True) for k in ("sigma_X0_m", "sigma_Y0_m", "sigma_Z0_m")]
        s_a = [r.number(fname, line, k, row.get(k, ""), nonnegative=True) for k in sig_ang_cols]
        for k, sv in zip(("X0_m", "Y0_m", "Z0_m"), s_c):
            if not math.isnan(sv) and math.isnan(c[("X0_m", "Y0_m", "Z0_m").index(k)]):
                r.add(fname, line, "sigma_" + k, "σ of a projection centre that is not given")
        if any(not math.isnan(sv) for sv in s_a) and any(math.isnan(v) for v in a):
            r.add(fname, line, sig_ang_cols[0], "σ of a rotation that is not given")
        img_ids.append(iid)
        img_names.append(row.get("name", ""))
        img_cam.append(row["camera"])
        centers.append(c)
        pvals = np.array(a, dtype=float)
        params.append(rad_from(pvals, unit) if par.angular else pvals)
        sc.append(s_c)
        sa = np.array(s_a, dtype=float)
        sr.append(rad_from(sa, unit) if par.angular else sa)
    if par.kind == "quaternion":
        for (line, _), p in zip(rows, params):
            if np.all(np.isfinite(p)) and abs(np.linalg.norm(p) - 1.0) > 1e-6:
                r.add(fname, line, "qw", f"the quaternion has norm {np.linalg.norm(p):.9g}; expected a unit quaternion")

    # points: by columns, vectorised; the row checks run only where a row needs them
    fname, names, rows = r.table(files["points"], POINT_COLUMNS[:2], POINT_COLUMNS[2:] + ["label"], raw=True)
    lines = [line for line, _ in rows]
    cols = dict(zip(names, map(list, zip(*[cells for _, cells in rows])))) if rows else {n: [] for n in (names or [])}
    n_rows = len(rows)
    empty_col = [""] * n_rows
    xyz_all = np.column_stack([_numbers(r, fname, lines, k, cols.get(k, empty_col)) for k in ("X_m", "Y_m", "Z_m")]).reshape(-1, 3)
    sig_all = np.column_stack([_numbers(r, fname, lines, k, cols.get(k, empty_col), nonnegative=True)
                               for k in ("sigma_X_m", "sigma_Y_m", "sigma_Z_m")]).reshape(-1, 3)
    pt_line, keep = {}, np.zeros(n_rows, dtype=bool)
    id_col, role_col = cols.get("point", []), cols.get("role", [])
    for k, pid in enumerate(id_col):
        if pid == "":
            r.add(fname, lines[k], "point", "empty: every point needs an id")
        elif pid in pt_line:
            r.add(fname, lines[k], "point", f"duplicate point id {pid!r} (first on line {pt_line[pid]})")
        else:
            pt_line[pid] = lines[k]
            keep[k] = True
    roles_arr = np.array(role_col, dtype=object)
    given_sigma, given_xyz = np.isfinite(sig_all), np.isfinite(xyz_all)
    is_tie = roles_arr == "tie"
    plain_tie = is_tie & ~given_sigma.any(axis=1) & (given_xyz.all(axis=1) | ~given_xyz.any(axis=1))
    for k in np.flatnonzero(~plain_tie):
        line, role, sig, gs, gx = lines[k], roles_arr[k], sig_all[k], given_sigma[k], given_xyz[k]
        if role not in ROLES:
            r.add(fname, line, "role", f"{role!r} is not one of {', '.join(ROLES)}")
        elif role == "control":
            if not gs.any():
                r.add(fname, line, "sigma_X_m", "a control point needs σ of at least one coordinate (0 = fixed); "
                      "for a point with no control use role tie or check")
            for j in range(3):
                if gs[j] and not gx[j]:
                    r.add(fname, line, ("X_m", "Y_m", "Z_m")[j], "empty, but its σ is given: a controlled coordinate needs its value")
            if control_kind(sig) == "partial":
                r.add(fname, line, "sigma_X_m", "σ given for X or Y alone: control is full, planimetric (X, Y), height (Z) or fixed")
        elif role == "check":
            if not gx.all():
                r.add(fname, line, "X_m", "a check point needs all three surveyed coordinates")
        else:
            for j in range(3):
                if gs[j]:
                    r.add(fname, line, ("sigma_X_m", "sigma_Y_m", "sigma_Z_m")[j],
                          "a tie point has no surveyed coordinates to weight: leave σ empty, or make it a control point")
            if 0 < gx.sum() < 3:
                r.add(fname, line, "X_m", "approximate coordinates of a tie point are given whole or left empty")
    pt_ids = [id_col[k] for k in np.flatnonzero(keep)]
    roles = [role_col[k] if role_col[k] in ROLES else "tie" for k in np.flatnonzero(keep)]
    coords, sigmas = xyz_all[keep], sig_all[keep]
    labels = [cols["label"][k] for k in np.flatnonzero(keep)] if "label" in cols else None

    # observations
    u = _image_columns(fmt)[0]
    obs_required = ["image", "point", f"x_{u}", f"y_{u}"]
    obs_optional = [f"sigma_{u}"]
    fname, names, rows = r.table(files["observations"], obs_required, obs_optional, raw=True,
                                 expect_units=f"block.toml says image_coordinates = {fmt.image_coordinates!r}")
    img_index = {i: k for k, i in enumerate(img_ids)}
    pt_index = {p: k for k, p in enumerate(pt_ids)}
    # the largest table: read by columns, vectorised; messages cell by cell where something fails
    lines = [line for line, _ in rows]
    cols = dict(zip(names, map(list, zip(*[cells for _, cells in rows])))) if rows else {n: [] for n in (names or [])}
    n_rows = len(rows)
    img_col, pt_col = cols.get("image", []), cols.get("point", [])
    o_img = np.fromiter((img_index.get(i, -1) for i in img_col), dtype=np.int64, count=n_rows)
    o_pt = np.fromiter((pt_index.get(p, -1) for p in pt_col), dtype=np.int64, count=n_rows)
    for k in np.flatnonzero(o_img < 0):
        if img_col[k] not in img_line and files["images"] not in r.failed:
            r.add(fname, lines[k], "image", f"unknown image id {img_col[k]!r}; {files['images']} has no such image")
    for k in np.flatnonzero(o_pt < 0):
        if pt_col[k] not in pt_line and files["points"] not in r.failed:
            r.add(fname, lines[k], "point", f"unknown point id {pt_col[k]!r}; {files['points']} has no such point")
    x = _numbers(r, fname, lines, f"x_{u}", cols.get(f"x_{u}", []), required=True)
    y = _numbers(r, fname, lines, f"y_{u}", cols.get(f"y_{u}", []), required=True)
    s_col = cols.get(f"sigma_{u}", [""] * n_rows)
    sig = _numbers(r, fname, lines, f"sigma_{u}", s_col, positive=True)
    keep = (o_img >= 0) & (o_pt >= 0)
    # a point observed twice in one image: every repetition after the first is an error
    key = np.where(keep, o_img * max(len(pt_ids), 1) + o_pt, -1 - np.arange(n_rows))
    _, first = np.unique(key, return_index=True)
    repeated = np.ones(n_rows, dtype=bool)
    repeated[first] = False
    if np.any(repeated):
        first_line = {int(key[k]): lines[k] for k in first}
        for k in np.flatnonzero(repeated):
            r.add(fname, lines[k], "point", f"point {pt_col[k]!r} is observed twice in image {img_col[k]!r} "
                  f"(first on line {first_line[int(key[k])]})")
        keep &= ~repeated
    o_img, o_pt = o_img[keep], o_pt[keep]
    o_xy = np.column_stack([x[keep], y[keep]])
    o_sig = np.where(np.isnan(sig[keep]), fmt.sigma_image, sig[keep])
    o_line = [lines[k] for k in np.flatnonzero(keep)]

    # convert to the internal pixel convention (corner origin, px) at this boundary
    cam_of = [cameras.get(c) for c in img_cam]
    px, sg = _pixels_from_file(o_xy, o_sig, o_img, cam_of, fmt)
    size = np.array([cam.image_size_px if cam is not None else (np.inf, np.inf) for cam in cam_of], dtype=float).reshape(-1, 2)
    outside = np.zeros(len(px), dtype=bool)
    if len(px):
        wh = size[o_img]
        outside = ~np.all((px >= 0.0) & (px <= wh), axis=1) & np.all(np.isfinite(wh), axis=1)
    for k in np.flatnonzero(outside):
        w, h = cam_of[o_img[k]].image_size_px
        r.add(fname, o_line[k], f"x_{u}", f"({', '.join(_texts(o_xy[k]))}) lies outside the image of camera "
                  f"{img_cam[o_img[k]]!r} ({w} x {h} px)")

    imu = gnss = None
    if "imu" in files and imu_spec is not None and imu_spec[0] is not None and imu_spec[1] in ANGLE_UNITS:
        imu = _read_imu(r, files["imu"], imu_spec, img_index, files["images"] in r.failed)
    if "gnss" in files:
        gnss = _read_gnss(r, files["gnss"], img_index, files["images"] in r.failed)

    if r.problems:
        return None, r.problems
    images = Images.build(img_ids, img_cam, np.array(centers, dtype=float).reshape(-1, 3),
                          np.array(params, dtype=float).reshape(-1, par.size), k=par.size,
                          sigma_center=np.array(sc, dtype=float).reshape(-1, 3),
                          sigma_rotation=np.array(sr, dtype=float).reshape(-1, par.size), name=img_names)
    points = Points.build(pt_ids, roles, np.array(coords, dtype=float).reshape(-1, 3),
                          np.array(sigmas, dtype=float).reshape(-1, 3), labels)
    observations = Observations.build(o_img, o_pt, px, sg)
    block = Block(cameras, images, points, observations, rotation=par, object_frame=str(frame), name=str(name),
                  imu=imu, gnss=gnss, file_format=fmt)
    return block, []


def _pixels_from_file(xy, sigma, image_rows, cam_of, fmt: FileFormat):
    """File image coordinates -> internal pixels (corner origin); σ likewise."""
    if fmt.image_coordinates == "pixel":
        shift = 0.5 if fmt.pixel_origin == "center" else 0.0  # centre of the first pixel at (0, 0) -> (0.5, 0.5)
        return xy + shift, sigma
    out = np.full_like(xy, np.nan)
    sig = np.full_like(sigma, np.nan)
    for k, cam in enumerate(cam_of):
        sel = image_rows == k
        if cam is None or not np.any(sel):
            continue
        out[sel] = cam.pixel_from_photo(xy[sel])
        sig[sel] = sigma[sel] / cam.pixel_size_mm[0]
    return out, sig


def _per_image_rows(r: _Reader, fname, rows, img_index, images_failed, what):
    """Rows of a table with one row per image: (line, row, image row), unknown and repeated
    images reported."""
    seen = {}
    for line, row in rows:
        if row["image"] not in img_index:
            if not images_failed:
                r.add(fname, line, "image", f"unknown image id {row['image']!r}")
            continue
        if row["image"] in seen:
            r.add(fname, line, "image", f"image {row['image']!r} has a second {what} (first on line {seen[row['image']]})")
            continue
        seen[row["image"]] = line
        yield line, row, img_index[row["image"]]


def _measured(r: _Reader, fname, line, row, cols):
    """Values and σ of a measured quantity (both required, σ > 0)."""
    values = np.array([r.number(fname, line, c, row[c], required=True) for c in cols])
    sigma = np.array([r.number(fname, line, "sigma_" + c, row.get("sigma_" + c, ""), required=True, positive=True)
                      for c in cols])
    return values, sigma


def _read_imu(r: _Reader, relname, spec, img_index, images_failed):
    par, unit = spec
    cols = _angle_columns(par, unit)
    fname, _, rows = r.table(relname, ["image"] + cols, ["sigma_" + c for c in cols])
    img, ang, sig = [], [], []
    for line, row, k in _per_image_rows(r, fname, rows, img_index, images_failed, "IMU attitude"):
        a, s = _measured(r, fname, line, row, cols)
        img.append(k)
        ang.append(rad_from(a, unit) if par.angular else a)
        sig.append(rad_from(s, unit) if par.angular else s)
    return ImuAttitudes(np.array(img, dtype=np.int64), np.array(ang, dtype=float).reshape(-1, par.size),
                        np.array(sig, dtype=float).reshape(-1, par.size), par)


def _read_gnss(r: _Reader, relname, img_index, images_failed):
    cols = ["X_m", "Y_m", "Z_m"]
    fname, _, rows = r.table(relname, ["image"] + cols, ["sigma_" + c for c in cols])
    img, pos, sig = [], [], []
    for line, row, k in _per_image_rows(r, fname, rows, img_index, images_failed, "GNSS position"):
        p, s = _measured(r, fname, line, row, cols)
        img.append(k)
        pos.append(p)
        sig.append(s)
    return GnssPositions(np.array(img, dtype=np.int64), np.array(pos, dtype=float).reshape(-1, 3),
                         np.array(sig, dtype=float).reshape(-1, 3))


# --------------------------------------------------------------------------------------
# writing


def _texts(values) -> list[str]:
    """Texts of floats: the shortest text that reads back as the same float (so a value read
    from a file is written back as it was), empty for NaN."""
    vals = np.asarray(values, dtype=float).ravel() + 0.0  # + 0.0: no "-0.0"
    out = [repr(v) for v in vals.tolist()]
    if np.isnan(vals).any():
        for k in np.flatnonzero(np.isnan(vals)):
            out[k] = ""
    return out


def _converted_text(internal: float, to_file, to_internal) -> str:
    """The shortest text t of a value in a file's unit with ``to_internal(float(t)) == internal``.

    Where no value in the file's unit converts back to ``internal`` exactly, the nearest
    internal value that one does is written, so that writing what was read gives the same text.
    """
    u0 = float(to_file(internal))
    target = internal
    for _ in range(2):
        candidates = [u0]
        for direction in (math.inf, -math.inf):
            u = u0
            for _ in range(3):
                u = math.nextafter(u, direction)
                candidates.append(u)
        texts = []
        for u in candidates:
            for digits in (15, 16, 17):
                t = f"{u + 0.0:.{digits}g}"
                if float(to_internal(float(t))) == target:
                    texts.append(t)
                    break
        if texts:
            return min(texts, key=lambda t: (len(t), float(t)))  # canonical: the same text from either side
        target = float(to_internal(u0))  # internal is not reachable: take the nearest that is
    return repr(u0)


def csv_text(header: list[str], rows) -> str:
    """A CSV table as text: a header and rows, newline-terminated."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _toml_str(s: str) -> str:
    return json.dumps(str(s), ensure_ascii=False)  # a JSON string is a TOML basic string


def _table(header: list[str], columns: list[list[str]]) -> str:
    return csv_text(header, zip(*columns))


def _angle_texts(values_rad: np.ndarray, par: rot.Parameterisation, unit: str) -> list[list[str]]:
    """Columns of texts of parameters held in radians (angles) or dimensionless."""
    values_rad = np.asarray(values_rad, dtype=float)
    if not par.angular or unit == "rad":
        return [_texts(values_rad[:, j]) for j in range(values_rad.shape[1])]
    to_file, to_internal = (lambda x: rad_to(x, unit)), (lambda x: rad_from(x, unit))
    return [["" if not np.isfinite(v) else _converted_text(float(v), to_file, to_internal) for v in values_rad[:, j]]
            for j in range(values_rad.shape[1])]


def block_files(block: Block, fmt: FileFormat | None = None) -> dict[str, str]:
    """The text of every file of a block folder, by file name."""
    fmt = fmt or block.file_format
    par = block.rotation
    unit = fmt.angle_unit
    files = {"cameras": "cameras.csv", "images": "images.csv", "points": "points.csv", "observations": "observations.csv"}
    out = {}

    # cameras
    cams = list(block.cameras.items())
    has_dist = any(np.any(cam.distortion.parameters != 0) for _, cam in cams)
    values = np.array([[cam.principal_distance_mm, *cam.principal_point_mm, *cam.image_size_px, *cam.pixel_size_mm]
                       + (list(cam.distortion.parameters) if has_dist else []) for _, cam in cams], dtype=float)
    header = CAMERA_REQUIRED + (CAMERA_DISTORTION if has_dist else [])
    columns = [[cid for cid, _ in cams]] + [_texts(values[:, j]) for j in range(values.shape[1])]
    out[files["cameras"]] = _table(header, columns)

    # images
    ang_cols = _angle_columns(par, unit)
    im = block.images
    header = ["image", "camera", "X0_m", "Y0_m", "Z0_m"] + ang_cols
    columns = [list(im.id), list(im.camera)] + [_texts(im.center_in_object[:, j]) for j in range(3)]
    columns += _angle_texts(im.rotation_params, par, unit)
    if np.any(np.isfinite(im.sigma_center)):
        header += ["sigma_X0_m", "sigma_Y0_m", "sigma_Z0_m"]
        columns += [_texts(im.sigma_center[:, j]) for j in range(3)]
    if np.any(np.isfinite(im.sigma_rotation)):
        header += ["sigma_" + c for c in ang_cols]
        columns += _angle_texts(im.sigma_rotation, par, unit)
    if any(im.name):
        header.append("name")
        columns.append(list(im.name))
    out[files["images"]] = _table(header, columns)

    # points
    pts = block.points
    has_label = any(lbl for lbl in pts.label)
    header = POINT_COLUMNS + (["label"] if has_label else [])
    columns = [list(pts.id), list(pts.role)] + [_texts(pts.coordinates[:, j]) for j in range(3)]
    columns += [_texts(pts.sigma[:, j]) for j in range(3)] + ([list(pts.label)] if has_label else [])
    out[files["points"]] = _table(header, columns)

    # observations, converted from the internal pixels at this boundary
    obs = block.observations
    u = _image_columns(fmt)[0]
    xy, sig = _file_from_pixels(block, fmt)
    write_sigma = not np.all(sig == fmt.sigma_image)
    header = ["image", "point", f"x_{u}", f"y_{u}"] + ([f"sigma_{u}"] if write_sigma else [])
    coords = [_texts(xy[:, j]) for j in range(2)]
    columns = [list(im.id[obs.image]), list(pts.id[obs.point])] + coords + ([_texts(sig)] if write_sigma else [])
    out[files["observations"]] = _table(header, columns)

    if block.imu is not None:
        files["imu"] = "imu.csv"
        ip = block.imu.parameterisation
        cols = _angle_columns(ip, unit)
        columns = [list(im.id[block.imu.image])] + _angle_texts(block.imu.angles, ip, unit) + _angle_texts(block.imu.sigma, ip, unit)
        out["imu.csv"] = _table(["image"] + cols + ["sigma_" + c for c in cols], columns)
    if block.gnss is not None:
        files["gnss"] = "gnss.csv"
        g = block.gnss
        columns = [list(im.id[g.image])] + [_texts(g.position_in_object[:, j]) for j in range(3)] + [_texts(g.sigma[:, j]) for j in range(3)]
        out["gnss.csv"] = _table(["image", "X_m", "Y_m", "Z_m", "sigma_X_m", "sigma_Y_m", "sigma_Z_m"], columns)

    out[MANIFEST] = _manifest_text(block, fmt, files)
    return out


def _file_from_pixels(block: Block, fmt: FileFormat):
    obs = block.observations
    if fmt.image_coordinates == "pixel":
        shift = 0.5 if fmt.pixel_origin == "center" else 0.0
        return obs.pixel_px - shift, obs.sigma_px
    xy = np.full_like(obs.pixel_px, np.nan)
    sig = np.full_like(obs.sigma_px, np.nan)
    cams = block.images.camera
    for k in range(len(block.images)):
        sel = obs.image == k
        if np.any(sel):
            cam = block.cameras[cams[k]]
            xy[sel] = cam.photo_from_pixel(obs.pixel_px[sel])
            sig[sel] = obs.sigma_px[sel] * cam.pixel_size_mm[0]
    return xy, sig


def _manifest_text(block: Block, fmt: FileFormat, files: dict[str, str]) -> str:
    par = block.rotation
    sig_key = "sigma_image_px" if fmt.image_coordinates == "pixel" else "sigma_image_mm"
    lines = [
        "# A photogrammetric block for ba; the format is described in ba's README, \"Block format\".",
        f"format = {_toml_str(FORMAT)}",
        f"name = {_toml_str(block.name)}",
        "",
        "[object_frame]",
        "# right-handed, metres",
        f"name = {_toml_str(block.object_frame)}",
    ]
    if fmt.axes:
        lines.append("axes = [" + ", ".join(_toml_str(a) for a in fmt.axes) + "]")
    lines += [
        "",
        "[conventions]",
        "# images.csv holds the parameters of M = R_photo_from_object in this parameterisation,",
        "# counted from this zero attitude (aerial: nadir view; terrestrial: level view along +Y)",
        f"rotation = {_toml_str(par.name)}",
        f"zero = {_toml_str(par.zero)}",
        f"angle_unit = {_toml_str(fmt.angle_unit)}",
        "# pixel: u right, v down; photo: mm from the format centre, x right, y up",
        f"image_coordinates = {_toml_str(fmt.image_coordinates)}",
        "# corner: the outer corner of the first pixel is (0, 0); center: its centre is (0, 0)",
        f"pixel_origin = {_toml_str(fmt.pixel_origin)}",
        "distortion_model = \"photogrammetric\"",
        "",
        "[defaults]",
        "# sigma of an image observation whose sigma cell is empty or absent",
        f"{sig_key} = {_texts([fmt.sigma_image])[0]}",
        "",
        "[files]",
    ]
    lines += [f"{k} = {_toml_str(v)}" for k, v in files.items()]
    if block.imu is not None:
        ip = block.imu.parameterisation
        lines += ["", "[imu]", "# the IMU angles describe R_object_from_imu in this parameterisation",
                  f"rotation = {_toml_str(ip.name)}", f"zero = {_toml_str(ip.zero)}",
                  f"angle_unit = {_toml_str(fmt.angle_unit)}", "frame = \"object\""]
    return "\n".join(lines) + "\n"


def write_block_files(block: Block, folder, fmt: FileFormat | None = None) -> None:
    """Write the files of ``block`` into an existing, empty folder (no atomicity)."""
    folder = Path(folder)
    for name, text in block_files(block, fmt).items():
        (folder / name).write_text(text, encoding="utf-8")


def write_block(block: Block, folder, *, fmt: FileFormat | None = None, overwrite: bool = False) -> Path:
    """Write ``block`` as a block folder, whole or not at all; return the folder."""
    folder = Path(folder)
    with atomic_directory(folder, overwrite=overwrite) as tmp:
        write_block_files(block, tmp, fmt)
    return folder
