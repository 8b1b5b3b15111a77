"""Writing a block folder: the text of every file from a block, written through a temporary
folder so that a block is written whole or not at all."""

from __future__ import annotations

import os
from pathlib import Path

from ba.block.io.atomic import atomic_directory
from ba.block.io.blockfile.cameras_table import cameras_text
from ba.block.io.blockfile.images_table import images_text
from ba.block.io.blockfile.manifest import manifest_text
from ba.block.io.blockfile.manifest_keys import MANIFEST
from ba.block.io.blockfile.observations_table import observations_text
from ba.block.io.blockfile.opencv_cameras_table import is_opencv_block, opencv_cameras_text
from ba.block.io.blockfile.points_table import points_text
from ba.block.io.blockfile.sensor_tables import gnss_text, imu_text, mounting_text
from ba.block.model import Block, FileFormat

__all__ = ["block_files", "write_block_files", "write_block"]


def block_files(block: Block, fmt: FileFormat | None = None) -> dict[str, str]:
    """The text of every file of a block folder, by file name (``fmt``: how to write it, by
    default ``block.file_format``, the format it was read in). Cameras in the OpenCV form are
    written with distortion_model = "opencv"; a block with cameras of both forms is refused
    (``BlockError``)."""
    fmt = fmt or block.file_format
    unit = fmt.angle_unit
    opencv = is_opencv_block(block, fmt)
    files = {"cameras": "cameras.csv", "images": "images.csv", "points": "points.csv", "observations": "observations.csv"}
    out = {
        files["cameras"]: opencv_cameras_text(block, fmt) if opencv else cameras_text(block),
        files["images"]: images_text(block, block.rotation, unit),
        files["points"]: points_text(block),
        files["observations"]: observations_text(block, fmt),
    }
    if block.imu is not None:
        files["imu"] = "imu.csv"
        out["imu.csv"] = imu_text(block.imu, block.images.id, unit)
    if block.gnss is not None:
        files["gnss"] = "gnss.csv"
        out["gnss.csv"] = gnss_text(block.gnss, block.images.id)
    if block.mounting is not None:
        files["mounting"] = "mounting.csv"
        out["mounting.csv"] = mounting_text(block.mounting, unit)
    out[MANIFEST] = manifest_text(block, fmt, files, opencv=opencv)
    return out


def write_block_files(block: Block, folder: str | os.PathLike[str], fmt: FileFormat | None = None) -> None:
    """Write the files of ``block`` into an existing, empty folder (no atomicity)."""
    folder = Path(folder)
    for name, text in block_files(block, fmt).items():
        (folder / name).write_text(text, encoding="utf-8")


def write_block(block: Block, folder: str | os.PathLike[str], *, fmt: FileFormat | None = None,
                overwrite: bool = False) -> Path:
    """Write ``block`` as a block folder, whole or not at all; return the folder."""
    folder = Path(folder)
    with atomic_directory(folder, overwrite=overwrite) as tmp:
        write_block_files(block, tmp, fmt)
    return folder
