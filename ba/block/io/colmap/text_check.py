"""A check of a COLMAP text model (``cameras.txt``, ``images.txt``, ``points3D.txt`` and
pycolmap 4's ``rigs.txt`` and ``frames.txt``) before pycolmap reads it, so that what is wrong
is said as ``FILE:LINE: field NAME: what`` (the block folder reader's form) instead of a
failed check inside pycolmap's C++, and so that what pycolmap would take silently (an odd
number of values in a track, a colour above 255, a track that names a point2D of another
point3D) is refused.

The layout checked is COLMAP's (``doc/format.rst``): lines starting with ``#`` are comments,
among them the ``# Number of cameras: N`` headers, whose counts must be the body's; every other
non-blank line is data, except that an image's second line (its POINTS2D) is the line right
after its first, as COLMAP reads it, blank for an image without points2D.

Lines that pass one regular expression of their whole layout are taken apart in bulk; only a
line that does not is checked field by field for its message (a model of 10⁵ point3D lines
is checked in about a second).
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ba.block.io.blockfile.problems import Problem, ReadLog
from ba.block.io.colmap.reconstruction import pycolmap_module
from ba.block.io.colmap.text_fields import BLANK, ID_LIMITS, NUMBER, Field, field_problem, split_fields
from ba.block.io.colmap.text_frames import check_rigs_and_frames

__all__ = ["TEXT_PROBLEM_LIMIT", "camera_model_sizes", "text_model_problems"]

#: problems collected before the check stops (a file of garbage gives one per line)
TEXT_PROBLEM_LIMIT = 50

_B, _N = BLANK, NUMBER
_CAMERA_HEAD = (Field("CAMERA_ID", "whole", 0, ID_LIMITS["camera"]), Field("MODEL"),
                Field("WIDTH", "whole", 1, 2**31 - 1), Field("HEIGHT", "whole", 1, 2**31 - 1))
_IMAGE_HEAD = (Field("IMAGE_ID", "whole", 0, ID_LIMITS["image"]), *(Field(n) for n in ("QW", "QX", "QY", "QZ")),
               *(Field(n) for n in ("TX", "TY", "TZ")), Field("CAMERA_ID", "whole", 0, ID_LIMITS["camera"]))
_POINTS2D = (Field("X"), Field("Y"), Field("POINT3D_ID", "point3D", 0, ID_LIMITS["point"]))
_POINT_HEAD = (Field("POINT3D_ID", "whole", 0, ID_LIMITS["point"]), Field("X"), Field("Y"), Field("Z"),
               *(Field(c, "whole", 0, 255) for c in "RGB"), Field("ERROR"))
_TRACK = (Field("IMAGE_ID", "whole", 0, ID_LIMITS["image"]), Field("POINT2D_IDX", "whole", 0, 2**32 - 2))

_IMAGE_LINE = re.compile(rf"\d+(?:{_B}+{_N}){{7}}{_B}+\d+{_B}+(?P<name>.+)", re.ASCII)
#: the characters of a line of numbers: one with any other (``nan``, ``_``, a non-ASCII digit,
#: a blank that COLMAP does not split at) is checked field by field, while in one without,
#: Python's ``int`` and ``float`` take exactly what COLMAP's streams take (and ``str.split``
#: splits where they do)
_NUMERIC = frozenset("0123456789+-.eE \t\r\v\f")
_HEADER = re.compile(r"#\s*Number of (cameras|images|points|rigs|frames):\s*(\d+)", re.ASCII)
_STRIP = " \t\r\v\f"


class _Full(Exception):
    """The problem limit is reached: stop reading."""


@dataclass(eq=False)
class _Log(ReadLog):
    """A ``ReadLog`` that stops the check at ``limit`` problems."""

    limit: int = TEXT_PROBLEM_LIMIT

    def add(self, file: str | Path, line: int | None, fld: str | None, message: str, kind: str = "field") -> None:
        super().add(file, line, fld, message, kind)
        if len(self.problems) >= self.limit:
            raise _Full


@dataclass(eq=False)
class _Model:
    """What the check has read of the model, for the references between its files.

    camera_model: COLMAP's model name by camera id. image_line: the first line of each image
    by id; image_camera: its CAMERA_ID; points2D_point3D: its POINTS2D's POINT3D_IDs ((n,) int64,
    -1 for none). point_line: the line of each point3D by id; track_*: one entry per track
    element, flat over the points (point3D id, IMAGE_ID, POINT2D_IDX, line).
    """

    camera_model: dict[int, str] = field(default_factory=dict)
    image_line: dict[int, int] = field(default_factory=dict)
    image_camera: dict[int, int] = field(default_factory=dict)
    points2D_point3D: dict[int, np.ndarray] = field(default_factory=dict)
    point_line: dict[int, int] = field(default_factory=dict)
    track_point: list[int] = field(default_factory=list)
    track_image: list[int] = field(default_factory=list)
    track_index: list[int] = field(default_factory=list)
    track_line: list[int] = field(default_factory=list)


@functools.cache
def camera_model_sizes() -> dict[str, int]:
    """The number of PARAMS of each of COLMAP's camera models, by name, as the installed
    pycolmap knows them (so that the check takes exactly the models pycolmap reads)."""
    pycolmap = pycolmap_module()
    sizes = {}
    for name, model in pycolmap.CameraModelId.__members__.items():
        if name != "INVALID":
            sizes[name] = len(pycolmap.Camera.create_from_model_id(1, model, 1.0, 1, 1).params)
    return sizes


def text_model_problems(folder: str | Path, *, limit: int = TEXT_PROBLEM_LIMIT) -> list[Problem]:
    """What is wrong with the COLMAP text model in ``folder`` (its ``cameras.txt``,
    ``images.txt``, ``points3D.txt``, and ``rigs.txt`` and ``frames.txt`` where present): each
    problem with its file, line and field, in the order found; empty for a good model. At most
    ``limit`` problems: the check stops there."""
    log = _Log(Path(folder), limit=limit)
    model = _Model()
    try:
        lines = {name: _lines(log, log.folder / f"{name}.txt") for name in ("cameras", "images", "points3D")}
        if any(v is None for v in lines.values()):
            return log.problems
        _check_cameras(log, lines["cameras"] or [], model)
        _check_images(log, lines["images"] or [], model)
        _check_points(log, lines["points3D"] or [], model)
        _check_references(log, model)
        check_rigs_and_frames(log, model.image_camera, model.image_line,
                              None if "cameras" in log.failed else set(model.camera_model))
    except _Full:
        pass
    return log.problems


def _lines(log: ReadLog, path: Path) -> list[str] | None:
    """The lines of ``path`` (numbered from 1 at index 0), or None where it cannot be read.

    Bytes that are not UTF-8 (an image name in another encoding) are replaced in the text that
    is checked; pycolmap reads the file itself.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        log.add(path, None, None, f"cannot be read ({exc.strerror or exc})")
        return None
    return data.decode("utf-8", errors="replace").split("\n")


def _header_counts(lines: list[str]) -> dict[str, tuple[int, int]]:
    """The ``# Number of WHAT: N`` headers of a file: (line, N) by WHAT."""
    counts = {}
    for k, raw in enumerate(lines, 1):
        if raw.startswith("#"):
            match = _HEADER.match(raw)
            if match:
                counts[match[1]] = (k, int(match[2]))
    return counts


def check_count(log: ReadLog, path: Path, lines: list[str], what: str, found: int) -> None:
    """A problem where ``path``'s ``# Number of WHAT: N`` header says another count than the body's."""
    header = _header_counts(lines).get(what)
    if header is not None and header[1] != found:
        log.add(path, header[0], None, f"the header says {header[1]} {what}, the file has {found}")


def diagnose(log: ReadLog, path: Path, line: int, parts: list[str], head: tuple[Field, ...],
             group: tuple[Field, ...], group_name: str) -> None:
    """The problems of one data line whose fields are ``head`` and then any number of
    ``group``s (named ``group_name`` in messages, e.g. ``TRACK``), field by field."""
    names = " ".join(f.name for f in head)
    if len(parts) < len(head):
        log.add(path, line, None, f"{len(parts)} values, expected {names}" + (f" and {group_name}" if group else ""))
    for text, fld in zip(parts, head):
        problem = field_problem(text, fld)
        if problem:
            log.add(path, line, fld.name, problem)
    rest = parts[len(head):]
    if not group:
        return
    if len(rest) % len(group):
        log.add(path, line, group_name, f"{len(rest)} values, not a whole number of "
                                        f"({' '.join(f.name for f in group)}) groups")
    for k, text in enumerate(rest[: len(rest) - len(rest) % len(group)]):
        fld = group[k % len(group)]
        problem = field_problem(text, fld)
        if problem:
            element = f"{group_name}[{k // len(group)}]"
            log.add(path, line, element if len(group) == 1 else f"{fld.name} of {element}", problem)


def _again(log: ReadLog, path: Path, line: int, fld: str, what: str, first_line: int) -> None:
    log.add(path, line, fld, f"{what} again (first at line {first_line}): ids are unique")


def _check_cameras(log: _Log, lines: list[str], model: _Model) -> None:
    """Every camera line: its fields, its model's name and number of PARAMS, a unique id."""
    path = log.folder / "cameras.txt"
    sizes = camera_model_sizes()
    camera_line: dict[int, int] = {}
    before, count = len(log.problems), 0
    for k, raw in enumerate(lines, 1):
        line = raw.strip(_STRIP)
        if not line or line.startswith("#"):
            continue
        count += 1
        parts = split_fields(line)
        if len(parts) < 4:
            log.add(path, k, None, f"{len(parts)} values, expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]")
            continue
        for j in (0, 2, 3):
            problem = field_problem(parts[j], _CAMERA_HEAD[j])
            if problem:
                log.add(path, k, _CAMERA_HEAD[j].name, problem)
        diagnose(log, path, k, parts[4:], (), (Field("PARAMS"),), "PARAMS")
        name = parts[1]
        if name not in sizes:
            log.add(path, k, "MODEL", f"{name!r} is not one of COLMAP's camera models ({', '.join(sizes)})")
        elif len(parts) - 4 != sizes[name]:
            log.add(path, k, "PARAMS", f"{len(parts) - 4} values, COLMAP's {name} model has {sizes[name]}")
        if field_problem(parts[0], _CAMERA_HEAD[0]) is None:
            camera_id = int(parts[0])
            if camera_id in camera_line:
                _again(log, path, k, "CAMERA_ID", f"camera {camera_id}", camera_line[camera_id])
            camera_line[camera_id] = k
            model.camera_model[camera_id] = name
    check_count(log, path, lines, "cameras", count)
    if len(log.problems) > before:
        log.failed.add("cameras")


def _check_images(log: _Log, lines: list[str], model: _Model) -> None:
    """Every image's two lines: fields, a unique id; its POINTS2D kept for the references."""
    path = log.folder / "images.txt"
    before, count = len(log.problems), 0
    k = 0
    while k < len(lines):
        line, k = lines[k].strip(_STRIP), k + 1  # k: the number of the line just taken
        if not line or line.startswith("#"):
            continue
        count += 1
        image_id = _image_line(log, path, k, line, model)
        if k == len(lines) or (k == len(lines) - 1 and not lines[k].strip(_STRIP)):
            what = f"image {image_id}" if image_id is not None else "the image"
            log.add(path, k, None, f"{what} has no second line (POINTS2D[] as X Y POINT3D_ID, blank for none) "
                                   "at the end of the file: an image is two lines")
            break
        point3D_ids = _points2D_line(log, path, k + 1, lines[k].strip(_STRIP))
        if image_id is not None and point3D_ids is not None:
            model.points2D_point3D[image_id] = point3D_ids
        k += 1
    check_count(log, path, lines, "images", count)
    if len(log.problems) > before:
        log.failed.add("images")


def _image_line(log: _Log, path: Path, k: int, line: str, model: _Model) -> int | None:
    """The first line of an image (line ``k``): its IMAGE_ID where it is good, else None."""
    match = _IMAGE_LINE.fullmatch(line)
    values = [float(t) for t in split_fields(line[: match.start("name")])[1:8]] if match else []
    if not match or not all(math.isfinite(v) for v in values):
        parts = split_fields(line)
        diagnose(log, path, k, parts[:9], _IMAGE_HEAD, (), "")
        if len(parts) < 10:
            log.add(path, k, "NAME", "missing: IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME")
        return None
    parts = split_fields(line[: match.start("name")])
    image_id, camera_id = int(parts[0]), int(parts[8])
    for value, fld in ((image_id, _IMAGE_HEAD[0]), (camera_id, _IMAGE_HEAD[8])):
        if value > fld.high:
            log.add(path, k, fld.name, f"{value} is not in the range {fld.low} to {fld.high} that COLMAP holds")
            return None
    if not any(values[:4]):
        log.add(path, k, "QW", "the quaternion QW QX QY QZ is zero: it is no rotation")
    if image_id in model.image_line:
        _again(log, path, k, "IMAGE_ID", f"image {image_id}", model.image_line[image_id])
        return None
    model.image_line[image_id] = k
    model.image_camera[image_id] = camera_id
    return image_id


def _points2D_line(log: _Log, path: Path, k: int, line: str) -> np.ndarray | None:
    """The POINT3D_IDs ((n,) int64, -1 for none) of an image's second line (line ``k``), or
    None where the line has a problem."""
    parts = line.split()
    if len(parts) % 3 == 0 and _NUMERIC.issuperset(line):
        try:
            xy = np.array(list(map(float, parts[0::3])) + list(map(float, parts[1::3])), dtype=np.float64)
            point3D_ids = np.array(list(map(int, parts[2::3])), dtype=np.int64)
        except (OverflowError, ValueError):  # said field by field below
            pass
        else:
            if np.all(np.isfinite(xy)) and np.all(point3D_ids >= -1):
                return point3D_ids
    diagnose(log, path, k, split_fields(line), (), _POINTS2D, "POINTS2D")
    return None


def _check_points(log: _Log, lines: list[str], model: _Model) -> None:
    """Every point3D line: fields, a unique id, an even track; the track kept for the references."""
    path = log.folder / "points3D.txt"
    before, count = len(log.problems), 0
    limit = _POINT_HEAD[0].high
    for k, raw in enumerate(lines, 1):
        line = raw.strip(_STRIP)
        if not line or line.startswith("#"):
            continue
        count += 1
        parts = line.split()
        track = _good_point(line, parts, limit)
        if track is None:
            diagnose(log, path, k, split_fields(line), _POINT_HEAD, _TRACK, "TRACK")
            continue
        point_id = int(parts[0])
        if point_id in model.point_line:
            _again(log, path, k, "POINT3D_ID", f"point3D {point_id}", model.point_line[point_id])
            continue
        model.point_line[point_id] = k
        model.track_image.extend(track[0::2])
        model.track_index.extend(track[1::2])
        model.track_point.extend([point_id] * (len(track) // 2))
        model.track_line.extend([k] * (len(track) // 2))
    check_count(log, path, lines, "points", count)
    if len(log.problems) > before:
        log.failed.add("points3D")


def _good_point(line: str, parts: list[str], id_limit: int) -> list[int] | None:
    """The track (IMAGE_ID POINT2D_IDX ...) of a good point3D line, or None where ``line``
    (its fields ``parts``) has a problem: its layout, its id, its colour (0 to 255) or its
    X Y Z ERROR (finite, not beyond a double). The track's ranges are checked in bulk later."""
    if len(parts) < 8 or len(parts) % 2 or not _NUMERIC.issuperset(line):
        return None
    try:
        point_id, colour = int(parts[0]), [int(parts[4]), int(parts[5]), int(parts[6])]
        values = [float(parts[1]), float(parts[2]), float(parts[3]), float(parts[7])]
        track = list(map(int, parts[8:]))
    except ValueError:
        return None
    if not (0 <= point_id <= id_limit and 0 <= min(colour) and max(colour) <= 255 and min(track, default=0) >= 0
            and all(math.isfinite(v) for v in values)):
        return None
    return track


def _check_references(log: _Log, model: _Model) -> None:
    """The ids each file names in the others: an image's CAMERA_ID in cameras.txt, a point2D's
    POINT3D_ID in points3D.txt with that point2D in its track, a track's IMAGE_ID in images.txt
    and its POINT2D_IDX a point2D of that image whose POINT3D_ID is the track's point. A file
    with problems of its own is not looked up (its ids would only repeat them)."""
    if "cameras" not in log.failed:
        for image_id, camera_id in model.image_camera.items():
            if camera_id not in model.camera_model:
                log.add(log.folder / "images.txt", model.image_line[image_id], "CAMERA_ID",
                        f"camera {camera_id} (of image {image_id}) is not in cameras.txt")
    if "images" in log.failed or "points3D" in log.failed:
        return
    points2D = _Points2D.of(model)
    claimed = _check_tracks(log, model, points2D)
    point_ids = np.array(sorted(model.point_line), dtype=np.int64)
    known = np.isin(points2D.point3D, point_ids)
    for n in np.flatnonzero((points2D.point3D != -1) & ~(known & claimed)):
        row = int(np.searchsorted(points2D.start, n, side="right")) - 1
        image_id, idx, point_id = int(points2D.image_ids[row]), int(n - points2D.start[row]), int(points2D.point3D[n])
        where = (f"whose track (line {model.point_line[point_id]}) does not have it" if known[n]
                 else "which is not in points3D.txt")
        log.add(log.folder / "images.txt", model.image_line[image_id] + 1, f"POINT3D_ID of POINTS2D[{idx}]",
                f"point2D {idx} of image {image_id} is of point3D {point_id}, {where}")


@dataclass(frozen=True)
class _Points2D:
    """Every image's POINTS2D, flat: ``image_ids`` (m,) sorted, ``start`` (m,) the index of
    each image's first point2D in ``point3D`` (n,) int64, its POINT3D_IDs (-1 for none);
    ``count`` (m,) the points2D of each image."""

    image_ids: np.ndarray
    start: np.ndarray
    count: np.ndarray
    point3D: np.ndarray

    @classmethod
    def of(cls, model: _Model) -> _Points2D:
        ids = sorted(model.points2D_point3D)
        count = np.array([len(model.points2D_point3D[i]) for i in ids], dtype=np.int64)
        start = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)
        flat = np.concatenate([model.points2D_point3D[i] for i in ids]) if ids else np.zeros(0, np.int64)
        return cls(np.array(ids, dtype=np.int64), start, count, flat.astype(np.int64))


def _check_tracks(log: _Log, model: _Model, points2D: _Points2D) -> np.ndarray:
    """Each track element against images.txt (see ``_check_references``); which point2Ds
    ((n,) bool over ``points2D.point3D``) a track claims as its own."""
    points = log.folder / "points3D.txt"
    image_high, index_high = _TRACK[0].high, _TRACK[1].high
    # ids of more than 19 digits are beyond every range: held as the range's end + 1 to be said so
    # ids beyond int64 are beyond every range: held as the range's end + 1, to be said so
    t_image = np.array(np.minimum(model.track_image, image_high + 1) if max(model.track_image, default=0) >= 2**63
                       else model.track_image, dtype=np.int64)
    t_index = np.array(np.minimum(model.track_index, index_high + 1) if max(model.track_index, default=0) >= 2**63
                       else model.track_index, dtype=np.int64)
    t_point = np.array(model.track_point, dtype=np.int64)
    ids = points2D.image_ids
    row = np.minimum(np.searchsorted(ids, t_image), max(len(ids) - 1, 0))
    known = (ids[row] == t_image) if len(ids) else np.zeros(len(t_image), dtype=bool)
    beyond = known & (t_index >= points2D.count[row] if len(ids) else known)
    n_all = points2D.start[row] + np.where(known & ~beyond, t_index, 0) if len(ids) else t_image * 0
    other = np.where(known & ~beyond, points2D.point3D[n_all] if len(points2D.point3D) else -2, -2)
    first = np.zeros(len(t_image), dtype=bool)
    good = known & ~beyond & (other == t_point)
    _, first_of = np.unique(n_all[good], return_index=True)
    first[np.flatnonzero(good)[first_of]] = True
    claimed = np.zeros(len(points2D.point3D), dtype=bool)
    claimed[n_all[first]] = True
    for e in np.flatnonzero(~first):
        image_id, idx, point_id, line = int(t_image[e]), int(t_index[e]), int(t_point[e]), model.track_line[e]
        if image_id > image_high or idx > index_high:
            fld = _TRACK[0] if image_id > image_high else _TRACK[1]
            text = model.track_image[e] if image_id > image_high else model.track_index[e]  # the text's value
            log.add(points, line, fld.name, f"{text} is not in the range 0 to {fld.high} that COLMAP holds")
        elif not known[e]:
            log.add(points, line, "IMAGE_ID", f"image {image_id} (in the track of point3D {point_id}) is not in images.txt")
        elif beyond[e]:
            n = int(points2D.count[row[e]])
            log.add(points, line, "POINT2D_IDX", f"{idx} is beyond the {n} points2D of image {image_id} "
                                                 f"(POINT2D_IDX 0 to {n - 1})")
        elif other[e] == t_point[e]:
            log.add(points, line, "POINT2D_IDX", f"point2D {idx} of image {image_id} is in a track again")
        else:
            of = "of no point3D (-1)" if other[e] == -1 else f"of point3D {int(other[e])}"
            log.add(points, line, "POINT2D_IDX", f"point2D {idx} of image {image_id} is {of} in images.txt "
                                                 f"(line {model.image_line[image_id] + 1}), not of point3D {point_id}")
    return claimed
