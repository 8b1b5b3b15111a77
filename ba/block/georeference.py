"""Georeferencing a block by ground control: a reconstruction in an arbitrary frame (COLMAP's,
BAL's, Bundler's) moved into the frame of its ground control points by a similarity.

1. The marks of the GCPs are found in the block's images by the image's name, else its id
   (the rule of ``ba.block.io.control.with_ground_control``); marks in images the block does
   not have are left out and named.
2. Each GCP with marks in two or more oriented images is intersected in the block's frame
   with the block's cameras and orientations (``ba.geometry.intersection``; a camera in the
   OpenCV form through ``Block.pinhole_form``, which gives the same rays).
3. The 7-parameter similarity from the block's frame to the GCPs' (``ba.geometry.similarity``,
   unit weights: the GCPs' σ are often not stated, and their error is small beside the
   triangulation's) is fitted to the GCPs with all three coordinates controlled; at least 3.
4. The whole block is moved: ``X0' = t + s R X0``, ``M' = M Rᵀ`` (``R_object'_from_photo =
   R Mᵀ``), every point ``X' = t + s R X``; a priori σ of centres and points are scaled by s.
   Its object frame becomes the GCPs' CRS, and the GCPs become control points with their σ
   and their marks as observations (``with_ground_control``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ba.block.arrays import BlockError, listed
from ba.block.io.control import GroundControl, with_ground_control
from ba.block.io.control.merge import mark_image_rows
from ba.block.model import Block, Observations, Points
from ba.conventions import rotation as rot
from ba.errors import InputError
from ba.geometry.intersection import intersect_block
from ba.geometry.similarity import Similarity, estimate_similarity

__all__ = ["GeoreferenceError", "GeoreferenceFit", "georeference"]


class GeoreferenceError(InputError):
    """Ground control that cannot georeference the block: names the GCPs and why."""


@dataclass(frozen=True, eq=False)
class GeoreferenceFit:
    """The similarity that moved a block into its GCPs' frame, and how well the GCPs fit it.

    similarity: ``target = t + s R source`` from the block's former frame to ``crs``.
    crs: the GCPs' frame, the block's object frame now.
    point_ids: (K,) str, the GCPs the similarity was fitted to.
    points_in_model: (K, 3), their intersection in the block's former frame (its units).
    residuals_m: (K, 3) m, surveyed minus transformed intersection, per GCP (X, Y, Z).
    rms_m: the RMS of the residual lengths, m.
    warnings: GCPs not used (seen in fewer than two images, not controlled in X, Y and Z,
        not intersected) and images of the GCP file that are not in the block, by name.
    """

    similarity: Similarity
    crs: str
    point_ids: np.ndarray
    points_in_model: np.ndarray
    residuals_m: np.ndarray
    rms_m: float
    warnings: tuple[str, ...]

    def lines(self) -> tuple[str, ...]:
        """The fit in words for an import summary: the similarity (scale, translation, the
        rotation's angle and axis), each GCP's residual and the RMS; the warnings are
        ``warnings``."""
        s = self.similarity
        r = np.asarray(rot.log_so3(s.R_target_from_source), dtype=float)
        angle = float(np.linalg.norm(r))
        axis = r / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
        shown = ", ".join(f"{round(v, 6) + 0.0:+.6f}" for v in axis.tolist())  # + 0.0: no "-0.000000"
        out = [f"georeferenced into {self.crs} by a similarity from {len(self.point_ids)} GCPs: scale {s.scale:.9g}, "
               f"translation {', '.join(f'{v:.3f}' for v in s.translation_m)} m",
               f"  rotation (of the model's frame into {self.crs}): {np.degrees(angle):.6f}° about the axis ({shown})"]
        out += [f"  GCP {p}: residual {r[0]:+.4f} {r[1]:+.4f} {r[2]:+.4f} m"
                for p, r in zip(self.point_ids, self.residuals_m)]
        out.append(f"RMS of the GCP residuals: {self.rms_m:.4f} m")
        return tuple(out)

    def to_dict(self) -> dict[str, Any]:
        """The fit for JSON."""
        return {"similarity": self.similarity.to_dict(), "crs": self.crs,
                "residuals_m": {str(p): r.tolist() for p, r in zip(self.point_ids, self.residuals_m)},
                "rms_m": self.rms_m, "warnings": list(self.warnings)}


def _marks_in_block(block: Block, gcp: GroundControl) -> tuple[GroundControl, np.ndarray, list[str]]:
    """The ground control with only the marks in the block's images, their image rows, and
    the warning naming the images left out."""
    rows = mark_image_rows(block, gcp.mark_images)
    known = rows >= 0
    notes = []
    if not known.all():
        missing = sorted({str(n) for n in gcp.mark_images[~known]})
        notes.append(f"images of the ground control not in the block (by name or id), their marks left out: "
                     f"{listed(missing)}")
    kept = replace(gcp, mark_images=gcp.mark_images[known], mark_point_ids=gcp.mark_point_ids[known],
                   marks_px=gcp.marks_px[known], mark_sigma_px=gcp.mark_sigma_px[known])
    return kept, rows[known], notes


def _intersected(block: Block, gcp: GroundControl,
                 image_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, 3) the GCPs intersected in the block's frame, (P,) their status
    (``ba.geometry.intersection.STATUS``) and (P,) their rays in oriented images: a block of
    the GCPs alone as tie points with their marks, in the pinhole form."""
    index = {str(p): k for k, p in enumerate(gcp.point_ids)}
    point_rows = np.array([index[str(p)] for p in gcp.mark_point_ids], dtype=np.int64)
    points = Points.build(gcp.point_ids)
    observations = Observations.build(image_rows, point_rows, gcp.marks_px, block.file_format.sigma_image)
    alone = block.replace(points=points, observations=observations, calibration=(), opencv_calibration=(),
                          camera_sigma={}).pinhole_form()
    result = intersect_block(alone, use_control=False)
    return result.points_in_object, result.status, result.n_rays


def _usable(gcp: GroundControl, status: np.ndarray, rays: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """(P,) bool, the GCPs the similarity can take, and the warnings naming the others."""
    full = gcp.controlled.all(axis=1)
    few = rays < 2
    failed = ~few & (status != "ok")
    notes = []
    if few.any():
        notes.append(f"GCPs seen in fewer than two images of the block, not used for the similarity: "
                     f"{listed(f'{p} ({n})' for p, n in zip(gcp.point_ids[few], rays[few]))}")
    if failed.any():
        notes.append(f"GCPs whose intersection failed, not used for the similarity: "
                     f"{listed(f'{p} ({s})' for p, s in zip(gcp.point_ids[failed], status[failed]))}")
    partial = ~full & ~few & ~failed
    if partial.any():
        notes.append(f"GCPs not controlled in all of X, Y and Z, not used for the similarity: "
                     f"{listed(gcp.point_ids[partial])}")
    return full & ~few & ~failed, notes


def _moved(block: Block, s: Similarity, crs: str) -> Block:
    """The block moved by ``s`` into the frame ``crs`` (module docstring, step 4)."""
    images, points = block.images, block.points
    M = block.M()
    known = np.isfinite(M.reshape(len(M), -1)).all(axis=1)
    params = np.array(images.rotation_params, dtype=float)
    if known.any():
        M_new = M[known] @ s.R_target_from_source.T
        params[known] = np.asarray(rot.from_matrix(M_new, block.rotation, warn=False)).reshape(-1, block.rotation.size)
    moved_images = replace(images, center_in_object=s.apply(images.center_in_object), rotation_params=params,
                           sigma_center=images.sigma_center * s.scale)
    moved_points = replace(points, coordinates=s.apply(points.coordinates), sigma=points.sigma * s.scale)
    return block.replace(images=moved_images, points=moved_points, object_frame=crs)


def _check_block(block: Block, gcp: GroundControl) -> None:
    sensors = [name for name, table in (("IMU attitudes", block.imu), ("GNSS positions", block.gnss),
                                        ("mountings", block.mounting)) if table is not None]
    if sensors:
        raise GeoreferenceError(f"the block has {', '.join(sensors)} in its own frame; georeference it before adding "
                                "them")
    # a GCP of a tie point's id would make that tie point control: in a reconstruction the ids
    # are numbers, so a GCP "1" and tie point "1" are most likely different points
    same = sorted(set(map(str, gcp.point_ids)) & set(map(str, block.points.id)))
    if same:
        raise GeoreferenceError(f"GCPs {listed(same)}: the block has points of the same ids; give the GCPs ids "
                                "that are not the block's")


def georeference(block: Block, gcp: GroundControl, *, sigma_m: float | None = None,
                 mark_sigma_px: float | None = None) -> tuple[Block, GeoreferenceFit]:
    """``block`` moved into the frame of ``gcp`` by the similarity fitted to the GCPs, with the
    GCPs as control points and their marks as observations, and the fit (module docstring).

    sigma_m: the σ (m) of GCP coordinates that state none (a ``gcp_list.txt``), as in
    ``with_ground_control``; mark_sigma_px: the σ (px) of marks that state none (default the
    block's). Warnings (``GeoreferenceFit.warnings``) name GCPs seen in fewer than two images
    and images of the GCP file that are not in the block; ``GeoreferenceError`` (an
    ``InputError``) names the GCPs when fewer than 3 are usable.
    """
    _check_block(block, gcp)
    control, image_rows, notes = _marks_in_block(block, gcp)
    model, status, rays = _intersected(block, control, image_rows)
    usable, more = _usable(control, status, rays)
    notes += more
    if usable.sum() < 3:
        raise GeoreferenceError(f"ground control: {int(usable.sum())} usable GCP(s) "
                                f"({listed(control.point_ids[usable]) or 'none'}); a similarity needs at least 3 "
                                "seen in two or more images of the block and controlled in X, Y and Z. "
                                + " ".join(notes))
    try:
        s = estimate_similarity(model[usable], control.points_in_crs[usable])
    except InputError as exc:
        raise GeoreferenceError(f"GCPs {listed(control.point_ids[usable])}: {exc}") from None
    residuals = control.points_in_crs[usable] - s.apply(model[usable])
    moved = _moved(block, s, control.crs)
    try:
        merged = with_ground_control(moved, control, sigma_m=sigma_m, mark_sigma_px=mark_sigma_px).block
    except BlockError as exc:
        raise GeoreferenceError(str(exc)) from None
    rms = float(math.sqrt(np.mean(np.sum(residuals**2, axis=1))))
    fit = GeoreferenceFit(s, control.crs, np.array(control.point_ids[usable], dtype=object), model[usable], residuals,
                          rms, tuple(notes))
    return merged, fit
