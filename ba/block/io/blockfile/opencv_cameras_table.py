"""cameras.csv of a block with ``distortion_model = "opencv"``: one row per camera in the
OpenCV form (``ba.geometry.camera.OpenCVCamera``): its model by COLMAP's name, the image size,
fx, fy, cx, cy in px and OpenCV's distortion coefficients k1, k2, p1, p2, k3, k4, k5, k6
(dimensionless; an empty or absent cell is 0). The a-priori σ columns of the photogrammetric
form are not supported in this form (yet)."""

from __future__ import annotations

import math
from dataclasses import replace

from ba.block.arrays import BlockError
from ba.block.io.blockfile.cameras_table import CameraTable, other_form_hint
from ba.block.io.blockfile.columns import (
    CAMERA_DISTORTION,
    CAMERA_REQUIRED,
    OPENCV_CAMERA_DISTORTION,
    OPENCV_CAMERA_REQUIRED,
)
from ba.block.io.blockfile.csv_table import new_id, number, read_rows, table_text
from ba.block.io.blockfile.manifest import Manifest
from ba.block.io.blockfile.manifest_keys import MANIFEST
from ba.block.io.blockfile.number_text import float_texts
from ba.block.io.blockfile.problems import ReadLog
from ba.block.model import Block, FileFormat
from ba.geometry.camera import OPENCV_MODELS, Camera, OpenCVCamera, OpenCVDistortion
from ba.geometry.camera.opencv_models import parameters_of_models

__all__ = ["read_opencv_cameras", "opencv_calibration_of", "opencv_cameras_text", "is_opencv_block"]

_POSITIVE = ("width_px", "height_px", "fx_px", "fy_px")
# The block holds principal points with the corner origin (first pixel centre at (0.5, 0.5));
# a file with pixel_origin = "center" (OpenCV's: first pixel centre at (0, 0)) has them 0.5 px
# less. OpenCVCamera.with_pixel_origin makes this shift, on reading and on writing, here only.
_BLOCK_ORIGIN = "corner"


def read_opencv_cameras(log: ReadLog, relname: str, pixel_origin: str) -> CameraTable:
    """The cameras of table ``relname`` in the OpenCV form, cx and cy read in ``pixel_origin``."""
    n0 = len(log.problems)
    table = read_rows(log, relname, OPENCV_CAMERA_REQUIRED, OPENCV_CAMERA_DISTORTION + ["name"])
    fname = table.fname
    # a σ column is unknown here for a reason that the message gives, rather than the columns there are
    for k, p in enumerate(log.problems[n0:], start=n0):
        if p.field is not None and p.field.startswith("sigma_") and p.message.startswith("unknown column"):
            log.problems[k] = replace(p, message="a-priori σ of the calibration parameters are not supported for "
                                      "cameras in the OpenCV form (distortion_model = \"opencv\") yet: remove the column")
    cameras: dict[str, Camera] = {}
    line_of: dict[str, int] = {}
    for line, row in table.rows:
        if not new_id(log, fname, line, "camera", row["camera"], line_of):
            continue
        camera = _camera(log, fname, line, row, pixel_origin)
        if camera is not None:
            cameras[row["camera"]] = camera
    if table.rows and not cameras and not log.problems:
        log.add(fname, None, None, "no camera")
    other_form_hint(log, n0, relname, CAMERA_REQUIRED[1:] + CAMERA_DISTORTION,
                    "these are the columns of photogrammetric cameras, and block.toml says distortion_model = \"opencv\"")
    return CameraTable(cameras, line_of, {})


def _camera(log: ReadLog, fname: str, line: int, row: dict[str, str], pixel_origin: str) -> OpenCVCamera | None:
    """The camera of one row, or None where the row has a problem (reported)."""
    n0 = len(log.problems)
    model = row["model"]
    if model not in OPENCV_MODELS:
        log.add(fname, line, "model", f"{model!r} is not one of the OpenCV-form models ({', '.join(OPENCV_MODELS)})")
    num = {c: number(log, fname, line, c, row[c], required=True, positive=c in _POSITIVE,
                     integer=c in ("width_px", "height_px")) for c in OPENCV_CAMERA_REQUIRED[2:]}
    dist = {c: number(log, fname, line, c, row.get(c, "")) for c in OPENCV_CAMERA_DISTORTION}
    dist = {c: 0.0 if math.isnan(v) else v for c, v in dist.items()}
    if len(log.problems) > n0:
        return None
    names = OPENCV_MODELS[model]
    if "f" in names and num["fx_px"] != num["fy_px"]:
        log.add(fname, line, "fy_px", f"{row['fy_px']}: model {model} has one focal length f, so fy_px must equal "
                f"fx_px ({row['fx_px']})")
    for c in OPENCV_CAMERA_DISTORTION:
        if dist[c] != 0 and c not in names:
            log.add(fname, line, c, f"{row[c]}: model {model} has no {c} (its parameters are {', '.join(names)}): "
                    "leave the cell empty or 0, or choose a model that has it")
    if len(log.problems) > n0:
        return None
    try:
        in_file = OpenCVCamera(fx_px=num["fx_px"], fy_px=num["fy_px"], cx_px=num["cx_px"], cy_px=num["cy_px"],
                               image_size_px=(int(num["width_px"]), int(num["height_px"])), pixel_origin=pixel_origin,
                               distortion=OpenCVDistortion(**dist), model=model)
    except (TypeError, ValueError) as exc:
        log.add(fname, line, None, str(exc))
        return None
    return in_file.with_pixel_origin(_BLOCK_ORIGIN)


def opencv_calibration_of(log: ReadLog, manifest: Manifest, table: CameraTable) -> tuple[str, ...]:
    """``Block.opencv_calibration`` from ``[calibration] estimate``: ``"all"`` is every parameter
    of the cameras' models; a name that no camera's model has is reported (at the key's line)."""
    models = sorted({cam.model for cam in table.cameras.values() if isinstance(cam, OpenCVCamera)})
    had = parameters_of_models(models)
    if manifest.calibration_all:
        return had
    for n in manifest.calibration:
        if n not in had and table.cameras:
            log.add(log.folder / MANIFEST, manifest.calibration_line, "calibration.estimate",
                    f"{n!r} is a parameter of none of the cameras' models ("
                    + "; ".join(f"{model} has {', '.join(OPENCV_MODELS[model])}" for model in models) + ")", kind="key")
    return manifest.calibration


def is_opencv_block(block: Block, fmt: FileFormat) -> bool:
    """Whether ``block`` is written in the OpenCV form (every camera an ``OpenCVCamera``) or
    the photogrammetric one; a block with both, or whose OpenCV cameras cannot be written as
    ``fmt`` asks, is refused (``BlockError``)."""
    opencv = block.opencv_cameras()
    if not opencv:
        return False
    other = [cid for cid in block.cameras if cid not in opencv]
    first = next(iter(opencv))
    if other:
        raise BlockError(f"camera {first!r} is in the OpenCV form ({opencv[first].model}) and camera {other[0]!r} in the "
                         "photogrammetric form: a block folder holds cameras of one form (its distortion_model); "
                         "convert one of them (ba.geometry.camera.opencv_camera_from_interior_orientation, "
                         "interior_orientation_from_opencv_camera)")
    if fmt.image_coordinates == "photo":
        raise BlockError(f"camera {first!r} is in the OpenCV form: image_coordinates = \"photo\" needs a pixel size, "
                         "which it has not; write the block with image_coordinates = \"pixel\"")
    if block.camera_sigma:
        raise BlockError(f"camera_sigma of camera {next(iter(block.camera_sigma))!r}: a-priori σ of the calibration "
                         "parameters are not supported for cameras in the OpenCV form yet")
    if block.calibration:
        raise BlockError(f"calibration {', '.join(block.calibration)}: these are parameters of the photogrammetric form, "
                         "and every camera is in the OpenCV form: name them in opencv_calibration "
                         "(ba.block.model.OPENCV_CALIBRATION_PARAMETERS)")
    return True


def opencv_cameras_text(block: Block, fmt: FileFormat) -> str:
    """cameras.csv of ``block``, whose cameras are all in the OpenCV form (``is_opencv_block``),
    cx and cy in ``fmt.pixel_origin``; a distortion column only where a camera has a value
    other than 0, its cell empty for a camera whose model has not that parameter."""
    cams = {cid: cam.with_pixel_origin(fmt.pixel_origin) for cid, cam in block.opencv_cameras().items()}
    header = list(OPENCV_CAMERA_REQUIRED)
    columns = [list(cams), [cam.model for cam in cams.values()]]
    columns += [[str(cam.image_size_px[j]) for cam in cams.values()] for j in range(2)]
    columns += [float_texts([getattr(cam, c) for cam in cams.values()]) for c in OPENCV_CAMERA_REQUIRED[4:]]
    for c in OPENCV_CAMERA_DISTORTION:
        values = [getattr(cam.distortion, c) for cam in cams.values()]
        if any(v != 0 for v in values):
            # empty where the camera's model has no such parameter (0 where it has and it is 0)
            had = [c in OPENCV_MODELS[cam.model] for cam in cams.values()]
            header.append(c)
            columns.append(float_texts([v if h else math.nan for v, h in zip(values, had)]))
    return table_text(header, columns)
