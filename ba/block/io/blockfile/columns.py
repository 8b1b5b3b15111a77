"""The column names of the block tables. Every name that holds a quantity with a unit ends
in that unit (``X0_m``, ``c_mm``, ``omega_gon``, ``k1_per_mm2``); the reader and the writer
take their names from here, so that what is written reads back."""

from __future__ import annotations

import re

from ba.block.model import CALIBRATION_PARAMETERS, FileFormat
from ba.block.sensors import NAVIGATION_ANGLES

# the accepted range of a σ column by the unit its name ends in (sigma_X_m: m), defined with
# the rules that check a block built in Python as well
from ba.block.value_rules import SIGMA_BOUNDS
from ba.conventions import rotation as rot

__all__ = [
    "CAMERA_REQUIRED",
    "CAMERA_DISTORTION",
    "CALIBRATION_COLUMNS",
    "CAMERA_SIGMA",
    "CALIBRATION_ALIASES",
    "OPENCV_CAMERA_REQUIRED",
    "OPENCV_CAMERA_DISTORTION",
    "OPENCV_CALIBRATION_ALIASES",
    "POINT_COLOUR",
    "IMAGE_CENTER",
    "IMAGE_CENTER_SIGMA",
    "XYZ",
    "XYZ_SIGMA",
    "POINT_COLUMNS",
    "GNSS_COLUMNS",
    "GNSS_SIGMA",
    "GNSS_COVARIANCE",
    "MOUNTING_LEVER",
    "UNIT_SUFFIX",
    "SIGMA_BOUNDS",
    "angle_columns",
    "image_unit",
    "imu_angle_columns",
    "mounting_columns",
]

CAMERA_REQUIRED = ["camera", "c_mm", "x0_mm", "y0_mm", "width_px", "height_px", "pixel_width_mm", "pixel_height_mm"]
CAMERA_DISTORTION = ["k1_per_mm2", "k2_per_mm4", "k3_per_mm6", "p1_per_mm", "p2_per_mm", "aspect_offset", "skew"]
#: the cameras.csv column of each parameter of ``CALIBRATION_PARAMETERS`` (the short names of
#: ``[calibration] estimate``), in that order
CALIBRATION_COLUMNS = {"c": "c_mm", "x0": "x0_mm", "y0": "y0_mm", "k1": "k1_per_mm2", "k2": "k2_per_mm4", "k3": "k3_per_mm6",
                       "p1": "p1_per_mm", "p2": "p2_per_mm", "as": "aspect_offset", "sk": "skew"}
assert tuple(CALIBRATION_COLUMNS) == tuple(CALIBRATION_PARAMETERS)
#: the optional a-priori σ columns of cameras.csv: the σ of the value in the column it names
#: (empty: none, so an estimated parameter is free; 0: fixed; > 0: weighted)
CAMERA_SIGMA = ["sigma_" + c for c in CALIBRATION_COLUMNS.values()]
#: names that people coming from other programs write for the short names (for messages)
CALIBRATION_ALIASES = {"cc": "c", "f": "c", "px": "x0", "py": "y0", "aspect": "as", "skew": "sk"}
#: cameras.csv of a block with distortion_model = "opencv": the model (COLMAP's name), the
#: image size, the focal lengths and the principal point in px (cx, cy in the manifest's
#: pixel_origin) ...
OPENCV_CAMERA_REQUIRED = ["camera", "model", "width_px", "height_px", "fx_px", "fy_px", "cx_px", "cy_px"]
#: ... and OpenCV's distortion coefficients, dimensionless, in OpenCV's order (empty or absent: 0)
OPENCV_CAMERA_DISTORTION = ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
#: names of the photogrammetric form, or COLMAP's, written for the OpenCV form's (for messages)
OPENCV_CALIBRATION_ALIASES = {"c": "f", "x0": "cx", "y0": "cy", "px": "cx", "py": "cy", "k": "k1"}
#: the optional colour of the points of points.csv, integers 0-255 (all three or none)
POINT_COLOUR = ["red", "green", "blue"]
#: the projection centre X0, Y0, Z0 of images.csv
IMAGE_CENTER = ["X0_m", "Y0_m", "Z0_m"]
IMAGE_CENTER_SIGMA = ["sigma_" + c for c in IMAGE_CENTER]
#: coordinates in the object frame and their σ, m: of points and of GNSS positions
XYZ = ["X_m", "Y_m", "Z_m"]
XYZ_SIGMA = ["sigma_" + c for c in XYZ]
POINT_COLUMNS = ["point", "role", *XYZ, *XYZ_SIGMA]
GNSS_COLUMNS = ["image", *XYZ]
GNSS_SIGMA = XYZ_SIGMA
#: the off-diagonal terms of a GNSS position's covariance, (row, column) in (X, Y, Z)
GNSS_COVARIANCE = {"cov_XY_m2": (0, 1), "cov_XZ_m2": (0, 2), "cov_YZ_m2": (1, 2)}
MOUNTING_LEVER = ["lever_X_m", "lever_Y_m", "lever_Z_m"]
#: a column name's base and its unit (``omega`` and ``gon`` of ``omega_gon``), also for units
#: the format does not take (``ft``), so that such a column is named as being in another unit
UNIT_SUFFIX = re.compile(r"^(?P<base>.+?)_(?P<unit>m|mm|px|rad|deg|gon|ft|us_ft|grad|arcsec|cm|km)$")


def angle_columns(par: rot.Parameterisation, unit: str) -> list[str]:
    """The columns of the parameters of ``par``: ``qw, qx, qy, qz`` (quaternion), ``g1, g2, g3``
    (Rodrigues vector, dimensionless), else the parameter names with the angle unit
    (``omega_gon, phi_gon, kappa_gon``)."""
    if par.kind == "quaternion":
        return ["qw", "qx", "qy", "qz"]
    if par.kind == "rodrigues":
        return ["g1", "g2", "g3"]
    names = par.parameter_names
    return [f"{n}_{unit}" for n in names]


def image_unit(fmt: FileFormat) -> str:
    """The unit of the image coordinates of observations.csv: ``px`` or ``mm`` (photo)."""
    return "px" if fmt.image_coordinates == "pixel" else "mm"


def imu_angle_columns(frame: str, par: rot.Parameterisation, unit: str) -> list[str]:
    """The angle columns of imu.csv: the parameterisation's for frame ``object``, else the
    navigation angles (``roll_deg, pitch_deg, heading_deg``)."""
    if frame == "object":
        return angle_columns(par, unit)
    return [f"{n}_{unit}" for n in NAVIGATION_ANGLES[frame]]


def mounting_columns(par: rot.Parameterisation, unit: str) -> tuple[list[str], list[str]]:
    """The boresight angle columns and the lever arm columns of mounting.csv (without σ)."""
    return [f"boresight_{n}_{unit}" for n in par.parameter_names], list(MOUNTING_LEVER)
