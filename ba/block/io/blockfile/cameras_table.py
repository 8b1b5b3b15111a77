"""cameras.csv: one row per camera, its interior orientation in photogrammetric form (c and the
principal point (x0, y0) in mm from the format centre, y up; the image size and pixel size;
the distortion parameters) and the optional a-priori σ of its calibration parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ba.block.io.blockfile.columns import (
    CAMERA_DISTORTION,
    CAMERA_REQUIRED,
    CAMERA_SIGMA,
    OPENCV_CAMERA_DISTORTION,
    OPENCV_CAMERA_REQUIRED,
)
from ba.block.io.blockfile.csv_table import new_id, number, read_rows, table_text
from ba.block.io.blockfile.number_text import float_texts
from ba.block.io.blockfile.problems import ReadLog
from ba.block.model import Block
from ba.geometry.camera import Camera, InteriorOrientation, PhotogrammetricDistortion

__all__ = ["CameraTable", "read_cameras", "cameras_text", "other_form_hint"]

#: the columns that must be positive
_POSITIVE = ("c_mm", "width_px", "height_px", "pixel_width_mm", "pixel_height_mm")


@dataclass(frozen=True, eq=False)
class CameraTable:
    """The cameras read: id -> ``InteriorOrientation`` (or ``OpenCVCamera``, read by
    ``opencv_cameras_table``); id -> line (every camera row with an id, also those with
    problems); id -> (10,) a-priori σ (only where a camera gives any)."""

    cameras: dict[str, Camera]
    line: dict[str, int]
    sigma: dict[str, np.ndarray]


def read_cameras(log: ReadLog, relname: str) -> CameraTable:
    """The cameras of table ``relname``."""
    n0 = len(log.problems)
    table = read_rows(log, relname, CAMERA_REQUIRED, CAMERA_DISTORTION + CAMERA_SIGMA + ["name"])
    fname, rows = table.fname, table.rows
    cameras: dict[str, Camera] = {}
    cam_line: dict[str, int] = {}
    camera_sigma: dict[str, np.ndarray] = {}
    for line, row in rows:
        cid = row["camera"]
        if not new_id(log, fname, line, "camera", cid, cam_line):
            continue
        num = {c: number(log, fname, line, c, row[c], required=True, positive=c in _POSITIVE,
                         integer=c in ("width_px", "height_px")) for c in CAMERA_REQUIRED[1:]}
        dist = {c: (number(log, fname, line, c, row[c]) if c in row else math.nan) for c in CAMERA_DISTORTION}
        # the a-priori σ of the calibration parameters: empty none, 0 fixed, > 0 weighted
        sigma = np.array([number(log, fname, line, c, row.get(c, ""), nonnegative=True) for c in CAMERA_SIGMA])
        if any(math.isnan(v) for v in num.values()):
            continue
        if np.any(np.isfinite(sigma)):
            camera_sigma[cid] = sigma
        try:
            d = PhotogrammetricDistortion(**{c: (0.0 if math.isnan(v) else v) for c, v in dist.items()})
            cameras[cid] = InteriorOrientation(
                principal_distance_mm=num["c_mm"], principal_point_mm=(num["x0_mm"], num["y0_mm"]),
                image_size_px=(int(num["width_px"]), int(num["height_px"])),
                pixel_size_mm=(num["pixel_width_mm"], num["pixel_height_mm"]), distortion=d)
        except (TypeError, ValueError) as exc:
            log.add(fname, line, None, str(exc))
    if rows and not cameras and not log.problems:
        log.add(fname, None, None, "no camera")
    other_form_hint(log, n0, relname, OPENCV_CAMERA_REQUIRED[1:] + OPENCV_CAMERA_DISTORTION,
                    "these are the columns of cameras in the OpenCV form: state distortion_model = \"opencv\" in "
                    "block.toml [conventions]")
    return CameraTable(cameras, cam_line, camera_sigma)


def other_form_hint(log: ReadLog, n0: int, relname: str, other_columns: list[str], hint: str) -> None:
    """Where the header of ``relname`` had unknown columns that the other form of cameras.csv
    takes (problems after the ``n0``-th), one more problem that says so (``hint``)."""
    named = [p.field for p in log.problems[n0:] if p.field in other_columns and p.message.startswith("unknown column")]
    if named:
        log.add(log.folder / relname, log.header_line.get(relname), None, f"{', '.join(map(str, named))}: {hint}")


def cameras_text(block: Block) -> str:
    """cameras.csv of ``block``: the distortion columns where any camera has distortion, a σ
    column where any camera has that σ."""
    cams = [(cid, block.interior_orientation(cid, needed_by="cameras.csv in the photogrammetric form"))
            for cid in block.cameras]
    has_dist = any(np.any(cam.distortion.parameters != 0) for _, cam in cams)
    values = np.array([[cam.principal_distance_mm, *cam.principal_point_mm, *cam.image_size_px, *cam.pixel_size_mm]
                       + (list(cam.distortion.parameters) if has_dist else []) for _, cam in cams], dtype=float)
    header = CAMERA_REQUIRED + (CAMERA_DISTORTION if has_dist else [])
    columns = [[cid for cid, _ in cams]] + [float_texts(values[:, j]) for j in range(values.shape[1])]
    # the a-priori σ of the calibration parameters: only the columns where a camera has one
    no_sigma = np.full(len(CAMERA_SIGMA), np.nan)
    sigma = np.array([np.asarray(block.camera_sigma.get(cid, no_sigma), dtype=float)
                      for cid, _ in cams]).reshape(-1, len(CAMERA_SIGMA))
    for j, col in enumerate(CAMERA_SIGMA):
        if np.any(np.isfinite(sigma[:, j])):
            header.append(col)
            columns.append(float_texts(sigma[:, j]))
    return table_text(header, columns)
