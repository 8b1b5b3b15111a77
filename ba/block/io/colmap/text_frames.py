"""The check of pycolmap 4's ``rigs.txt`` and ``frames.txt`` beside a text model's images
(see ``text_check``): both or neither (pycolmap makes one trivial rig per camera and one frame
per image where both are absent, and fails where only one is), their fields, and the ids
they name: a rig's camera sensors in cameras.txt, a frame's rig in rigs.txt, and every image
in a frame, as ``(CAMERA, its CAMERA_ID, its IMAGE_ID)``.

Layout, as pycolmap writes it: ``RIG_ID NUM_SENSORS REF_SENSOR_TYPE REF_SENSOR_ID`` and then
per further sensor ``SENSOR_TYPE SENSOR_ID HAS_POSE [QW QX QY QZ TX TY TZ]``;
``FRAME_ID RIG_ID QW QX QY QZ TX TY TZ NUM_DATA_IDS`` and then ``SENSOR_TYPE SENSOR_ID DATA_ID``
per data id.
"""

from __future__ import annotations

from pathlib import Path

from ba.block.io.blockfile.problems import ReadLog
from ba.block.io.colmap.text_fields import ID_LIMITS, Field, field_problem, split_fields

__all__ = ["check_rigs_and_frames", "SENSOR_TYPES"]

#: COLMAP's sensor types in rigs and frames
SENSOR_TYPES = ("CAMERA", "IMU")

_ID = Field("ID", "whole", 0, ID_LIMITS["image"])
_POSE = tuple(Field(n) for n in ("QW", "QX", "QY", "QZ", "TX", "TY", "TZ"))
_STRIP = " \t\r\v\f"


def check_rigs_and_frames(log: ReadLog, image_camera: dict[int, int], image_line: dict[int, int],
                          camera_ids: set[int] | None) -> None:
    """The problems of ``rigs.txt`` and ``frames.txt`` in ``log.folder`` (see the module
    docstring); ``image_camera``: the CAMERA_ID of every image by IMAGE_ID, ``image_line`` its
    line in images.txt, ``camera_ids`` the cameras of cameras.txt (None where it has problems
    of its own: its ids are not looked up then)."""
    rigs, frames = log.folder / "rigs.txt", log.folder / "frames.txt"
    if rigs.is_file() != frames.is_file():
        there, absent = (rigs, frames) if rigs.is_file() else (frames, rigs)
        log.add(there, None, None, f"without {absent.name}: pycolmap reads both, or neither (one rig per camera "
                                   "and one frame per image are made then)")
        return
    if not rigs.is_file():
        return
    rig_ids = _check_rigs(log, rigs, camera_ids)
    in_frames = _check_frames(log, frames, rig_ids)
    if rig_ids is None or in_frames is None:
        return
    for image_id, camera_id in image_camera.items():
        if (camera_id, image_id) not in in_frames:
            log.add(log.folder / "images.txt", image_line[image_id], "IMAGE_ID",
                    f"image {image_id} (camera {camera_id}) is in no frame of frames.txt")


def _data_lines(log: ReadLog, path: Path) -> list[tuple[int, list[str]]] | None:
    """(line, fields) of every data line of ``path``, or None where it cannot be read."""
    try:
        text = path.read_bytes().decode("utf-8", errors="replace")
    except OSError as exc:
        log.add(path, None, None, f"cannot be read ({exc.strerror or exc})")
        return None
    rows = []
    for k, raw in enumerate(text.split("\n"), 1):
        line = raw.strip(_STRIP)
        if line and not line.startswith("#"):
            rows.append((k, split_fields(line)))
    return rows


def _fields_ok(log: ReadLog, path: Path, k: int, parts: list[str], fields: tuple[Field, ...]) -> bool:
    """Whether ``parts`` are good values of ``fields`` (a problem for each one that is not)."""
    ok = True
    for text, fld in zip(parts, fields):
        problem = field_problem(text, fld)
        if problem:
            log.add(path, k, fld.name, problem)
            ok = False
    return ok


def _sensor_ok(log: ReadLog, path: Path, k: int, kind: str, sensor_id: int, camera_ids: set[int] | None) -> bool:
    if kind not in SENSOR_TYPES:
        log.add(path, k, "SENSOR_TYPE", f"{kind!r} is not one of COLMAP's sensor types ({', '.join(SENSOR_TYPES)})")
        return False
    if kind == "CAMERA" and camera_ids is not None and sensor_id not in camera_ids:
        log.add(path, k, "SENSOR_ID", f"camera {sensor_id} is not in cameras.txt")
        return False
    return True


def _check_rigs(log: ReadLog, path: Path, camera_ids: set[int] | None) -> set[int] | None:
    """The rig ids of ``rigs.txt``, or None where it has problems."""
    rows = _data_lines(log, path)
    if rows is None:
        return None
    before, rig_line = len(log.problems), dict[int, int]()
    head = (Field("RIG_ID", "whole", 0, ID_LIMITS["camera"]), Field("NUM_SENSORS", "whole", 1, 2**31 - 1))
    for k, parts in rows:
        if len(parts) < 4:
            log.add(path, k, None, f"{len(parts)} values, expected RIG_ID NUM_SENSORS REF_SENSOR_TYPE REF_SENSOR_ID")
            continue
        if not _fields_ok(log, path, k, parts[:2] + [parts[3]], (*head, Field("REF_SENSOR_ID", "whole", 0, 2**32 - 2))):
            continue
        _sensor_ok(log, path, k, parts[2], int(parts[3]), camera_ids)
        rest, n = parts[4:], int(parts[1]) - 1
        for _ in range(n):
            if len(rest) < 3 or not _fields_ok(log, path, k, [rest[1], rest[2]],
                                               (Field("SENSOR_ID", "whole", 0, 2**32 - 2), Field("HAS_POSE", "whole", 0, 1))):
                break
            _sensor_ok(log, path, k, rest[0], int(rest[1]), camera_ids)
            size = 3 + 7 * int(rest[2])
            if not _fields_ok(log, path, k, rest[3:size], _POSE):
                break
            rest = rest[size:]
        if rest or n < 0:
            log.add(path, k, "SENSORS", f"not the {n} sensor(s) NUM_SENSORS says after the reference sensor")
        rig_id = int(parts[0])
        if rig_id in rig_line:
            log.add(path, k, "RIG_ID", f"rig {rig_id} again (first at line {rig_line[rig_id]}): ids are unique")
        rig_line[rig_id] = k
    return None if len(log.problems) > before else set(rig_line)


def _check_frames(log: ReadLog, path: Path, rig_ids: set[int] | None) -> set[tuple[int, int]] | None:
    """The (camera id, image id) of every CAMERA data id of ``frames.txt``, or None where it
    has problems."""
    rows = _data_lines(log, path)
    if rows is None:
        return None
    before, frame_line, data = len(log.problems), dict[int, int](), set[tuple[int, int]]()
    head = (Field("FRAME_ID", "whole", 0, ID_LIMITS["image"]), Field("RIG_ID", "whole", 0, ID_LIMITS["camera"]),
            *_POSE, Field("NUM_DATA_IDS", "whole", 0, 2**31 - 1))
    triple = (Field("SENSOR_ID", "whole", 0, 2**32 - 2), Field("DATA_ID", "whole", 0, ID_LIMITS["point"]))
    for k, parts in rows:
        if len(parts) < len(head) or not _fields_ok(log, path, k, parts[: len(head)], head):
            if len(parts) < len(head):
                log.add(path, k, None, f"{len(parts)} values, expected FRAME_ID RIG_ID QW QX QY QZ TX TY TZ NUM_DATA_IDS")
            continue
        rest = parts[len(head):]
        if len(rest) != 3 * int(parts[9]):
            log.add(path, k, "DATA_IDS", f"{len(rest)} values, NUM_DATA_IDS {parts[9]} says {3 * int(parts[9])} "
                                         "(SENSOR_TYPE SENSOR_ID DATA_ID each)")
            continue
        if rig_ids is not None and int(parts[1]) not in rig_ids:
            log.add(path, k, "RIG_ID", f"rig {parts[1]} is not in rigs.txt")
        for j in range(0, len(rest), 3):
            if _fields_ok(log, path, k, rest[j + 1: j + 3], triple) and rest[j] == "CAMERA":
                data.add((int(rest[j + 1]), int(rest[j + 2])))
        frame_id = int(parts[0])
        if frame_id in frame_line:
            log.add(path, k, "FRAME_ID", f"frame {frame_id} again (first at line {frame_line[frame_id]}): ids are unique")
        frame_line[frame_id] = k
    return None if len(log.problems) > before else data
