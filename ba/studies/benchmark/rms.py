"""The RMS of the image residuals of a solution, by ``ba``'s collinearity equations: the
measure on which both solvers of a benchmark are compared."""

from __future__ import annotations

import math

import numpy as np

from ba.block.model import Block
from ba.geometry.collinearity import project_observations

__all__ = ["reprojection_rms_px", "measured_rms_px"]


def _rms_px(block: Block, centers_in_object: np.ndarray, R_photo_from_object: np.ndarray, points_in_object: np.ndarray,
            *, measured: bool) -> float:
    """RMS of the u and v residuals (px) of every observation of ``block`` for the solution
    (centres (N, 3) m, ``M`` (N, 3, 3), points (P, 3) m), projected camera by camera; with
    ``measured``, into the measured image (each camera's correction inverted)."""
    obs = block.observations
    sq = 0.0
    for cid in block.cameras:
        cam = block.interior_orientation(cid, needed_by="the RMS of the measured image")
        sel = np.isin(obs.image, np.flatnonzero(block.images.camera == cid))
        if not np.any(sel):
            continue
        proj = project_observations(points_in_object, centers_in_object, R_photo_from_object,
                                    image_index=obs.image[sel], point_index=obs.point[sel],
                                    principal_distance_mm=cam.principal_distance_mm,
                                    principal_point_mm=cam.principal_point_mm)
        photo_mm = cam.measured_from_ideal(proj.photo_mm) if measured else proj.photo_mm
        sq += float(np.sum((cam.pixel_from_photo(photo_mm) - obs.pixel_px[sel]) ** 2))
    return math.sqrt(sq / (2 * len(obs))) if len(obs) else float("nan")


def reprojection_rms_px(block: Block, centers_in_object: np.ndarray, R_photo_from_object: np.ndarray,
                        points_in_object: np.ndarray) -> float:
    """RMS of the residual components (u and v, px) of every observation of ``block`` for the
    given solution (centres (N, 3) m, ``M = R_photo_from_object`` (N, 3, 3), points (P, 3)
    m), by ``ba``'s collinearity equations (cameras without distortion)."""
    return _rms_px(block, centers_in_object, R_photo_from_object, points_in_object, measured=False)


def measured_rms_px(block: Block) -> float:
    """RMS of the residual components (u and v) of every observation of ``block`` in the
    measured image: the projection through each camera (its photogrammetric correction
    inverted, ``ideal -> measured``) minus the mark, in pixels; comparable with COLMAP's
    reprojection error, which is in the measured image too."""
    return _rms_px(block, block.images.center_in_object, block.M(), block.points.coordinates, measured=True)
