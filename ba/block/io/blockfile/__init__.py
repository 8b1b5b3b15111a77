"""The block format: a folder with a ``block.toml`` manifest and CSV tables.

The manifest states every convention explicitly; the column names of the tables carry
their units. Reading checks everything and reports each problem as
``FILE:LINE: column COLUMN: what is wrong`` (``FILE:LINE: key KEY: ...`` in the manifest);
all problems are collected before a ``BlockFormatError`` is raised. Writing goes through a
temporary folder, so a block is written whole or not at all. The README, "Block format",
documents the format with a complete example.

The modules of this package, one idea each:

* ``problems``: a problem with its file, line and field; ``BlockFormatError``;
* ``csv_table``: reading a table (header checks, cells, columns) and writing one;
* ``number_text``: numbers as the shortest text that reads back the same, through units;
* ``columns``: the column names of every table, with their units;
* ``manifest_keys``, ``manifest``, ``manifest_sections``: ``block.toml``, its keys, its
  sections, read and written;
* ``cameras_table``, ``images_table``, ``points_table``, ``observations_table``,
  ``sensor_tables``: each table, read and written; ``opencv_cameras_table``: cameras.csv in
  the OpenCV form (``distortion_model = "opencv"``);
* ``reader`` (``read_block``) and ``writer`` (``block_files``, ``write_block``).
"""

from __future__ import annotations

from ba.block.io.blockfile.columns import (
    CALIBRATION_COLUMNS,
    CAMERA_DISTORTION,
    CAMERA_REQUIRED,
    CAMERA_SIGMA,
    GNSS_COLUMNS,
    GNSS_COVARIANCE,
    GNSS_SIGMA,
    MOUNTING_LEVER,
    OPENCV_CAMERA_DISTORTION,
    OPENCV_CAMERA_REQUIRED,
    POINT_COLOUR,
    POINT_COLUMNS,
    SIGMA_BOUNDS,
)
from ba.block.io.blockfile.csv_table import csv_text
from ba.block.io.blockfile.manifest_keys import FORMAT, MANIFEST
from ba.block.io.blockfile.manifest_sections import CONVERGENCE_CHOICES
from ba.block.io.blockfile.problems import BlockFormatError, Problem
from ba.block.io.blockfile.reader import read_block
from ba.block.io.blockfile.writer import block_files, write_block, write_block_files
from ba.block.model import FileFormat

__all__ = [
    "FORMAT",
    "MANIFEST",
    "block_files",
    "csv_text",
    "FileFormat",
    "BlockFormatError",
    "Problem",
    "read_block",
    "write_block",
    "write_block_files",
    "CAMERA_REQUIRED",
    "CAMERA_DISTORTION",
    "CALIBRATION_COLUMNS",
    "CAMERA_SIGMA",
    "POINT_COLUMNS",
    "POINT_COLOUR",
    "OPENCV_CAMERA_REQUIRED",
    "OPENCV_CAMERA_DISTORTION",
    "GNSS_COLUMNS",
    "GNSS_SIGMA",
    "GNSS_COVARIANCE",
    "MOUNTING_LEVER",
    "CONVERGENCE_CHOICES",
    "SIGMA_BOUNDS",
]
