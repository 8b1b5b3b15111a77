"""Reading a block folder: the manifest, then the tables it names, every problem collected
before one ``BlockFormatError`` is raised; a block is built only from a folder without any."""

from __future__ import annotations

import gc
import os
from pathlib import Path

import numpy as np

from ba.block.arrays import BlockError, index_of
from ba.block.io.blockfile.cameras_table import read_cameras
from ba.block.io.blockfile.images_table import read_images
from ba.block.io.blockfile.manifest import Manifest, read_manifest
from ba.block.io.blockfile.observations_table import ObservedIds, read_observations
from ba.block.io.blockfile.opencv_cameras_table import opencv_calibration_of, read_opencv_cameras
from ba.block.io.blockfile.points_table import read_points
from ba.block.io.blockfile.problems import BlockFormatError, Problem, ReadLog
from ba.block.io.blockfile.sensor_tables import ImageRefs, read_gnss, read_imu, read_mounting
from ba.block.model import Block, GnssPositions, ImuAttitudes, Mountings, Observations

__all__ = ["read_block"]


def read_block(folder: str | os.PathLike[str]) -> Block:
    """Read a block folder; raise ``BlockFormatError`` listing every problem found."""
    if not isinstance(folder, (str, os.PathLike)):
        raise BlockError(f"read_block: expected the path of a block folder, got {folder!r} ({type(folder).__name__})")
    # Reading creates millions of small lists and strings and no reference cycles; the cyclic
    # garbage collector would rescan them again and again (half the time of a large block).
    collecting = gc.isenabled()
    gc.disable()
    try:
        block, problems = _read(Path(folder))
    finally:
        if collecting:
            gc.enable()
    if problems or block is None:
        raise BlockFormatError(problems)
    return block


def _read(folder: Path) -> tuple[Block | None, list[Problem]]:
    log = ReadLog(folder)
    manifest = read_manifest(log)
    if manifest is None:
        return None, log.problems
    files, fmt, par = manifest.files, manifest.file_format, manifest.rotation
    calibration: tuple[str, ...]
    opencv_calibration: tuple[str, ...]
    if manifest.distortion_model == "opencv":
        cameras = read_opencv_cameras(log, files["cameras"], fmt.pixel_origin)
        calibration, opencv_calibration = (), opencv_calibration_of(log, manifest, cameras)
    else:
        cameras = read_cameras(log, files["cameras"])
        calibration, opencv_calibration = manifest.calibration, ()
    images = read_images(log, files["images"], par, fmt.angle_unit, cameras.line, files["cameras"])
    points = read_points(log, files["points"])
    cam_of = [cameras.cameras.get(c) for c in images.camera]
    image_index = index_of(images.ids)  # image id -> row, for the observations and the sensor tables
    ids = ObservedIds(image_index, points.ids, images.camera, cam_of, files["images"], files["points"])
    observations = read_observations(log, files["observations"], fmt, ids)
    imu, gnss, mounting = _sensors(log, manifest, images.line, image_index, images.centers_in_object(), cameras.line)
    if log.problems:
        return None, log.problems
    block = Block(cameras.cameras, images.images(par), points.points(),
                  Observations.build(observations.image, observations.point, observations.pixel_px, observations.sigma_px),
                  rotation=par, object_frame=manifest.object_frame, name=manifest.name, imu=imu, gnss=gnss,
                  mounting=mounting, calibration=calibration, opencv_calibration=opencv_calibration,
                  camera_sigma={cid: s for cid, s in cameras.sigma.items() if cid in cameras.cameras}, file_format=fmt)
    return block, []


def _sensors(log: ReadLog, manifest: Manifest, image_line: dict[str, int], image_index: dict[str, int], centers: np.ndarray,
             camera_line: dict[str, int]) -> tuple[ImuAttitudes | None, GnssPositions | None, Mountings | None]:
    """The sensor tables the manifest names and can read (its spec is not None)."""
    files = manifest.files
    refs = ImageRefs(image_index, image_line, centers, files["images"],
                     files["images"] in log.failed)
    imu = gnss = mounting = None
    if manifest.imu is not None:
        imu = read_imu(log, files["imu"], manifest.imu, refs)
    if manifest.gnss is not None:
        gnss = read_gnss(log, files["gnss"], manifest.gnss, refs)
    if manifest.mounting is not None:
        mounting = read_mounting(log, files["mounting"], manifest.mounting, camera_line, files["cameras"],
                                 files["cameras"] in log.failed)
    return imu, gnss, mounting
