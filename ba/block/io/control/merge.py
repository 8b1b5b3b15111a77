"""Ground control into a block: the surveyed points become control points of the block (new
points, or tie points of the same id made control) and their marks observations of its images,
found by image name (or id).

The coordinates are used as they are: the control's CRS must be the block's object frame
(``Block.object_frame``); a block in another frame (a reconstruction in an arbitrary one) is
first moved into the control's by a similarity, the georeferencing of issue 14, which is not
this module's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ba.block.arrays import BlockError, index_of, listed
from ba.block.io.control.model import GroundControl
from ba.block.model import Block, Observations, Points

__all__ = ["ControlMerge", "with_ground_control", "mark_image_rows"]


@dataclass(frozen=True, eq=False)
class ControlMerge:
    """The block with the ground control (``block``), and what the merge says of it in words
    (``notes``: control points seen in fewer than two images)."""

    block: Block
    notes: tuple[str, ...]


def mark_image_rows(block: Block, names: np.ndarray) -> np.ndarray:
    """(M,) the row of the image of each mark of ground control, by the images' names, else
    their ids; -1 where the block has no such image."""
    by_name = {str(n): k for k, n in enumerate(block.images.name) if str(n)}
    by_id = index_of(block.images.id)
    return np.array([by_name.get(str(n), by_id.get(str(n), -1)) for n in names], dtype=np.int64)


def _image_rows(block: Block, names: np.ndarray) -> np.ndarray:
    """``mark_image_rows``, every image in the block (else a ``BlockError`` names them)."""
    rows = mark_image_rows(block, names)
    unknown = sorted({str(n) for n, r in zip(names, rows) if r < 0})
    if unknown:
        raise BlockError(f"ground control: the images {listed(unknown)} are in the control's marks but not in the "
                         "block (by name or id)")
    return rows


def _control_sigma(gcp: GroundControl, sigma_m: float | None) -> np.ndarray:
    """(P, 3) the σ of the control points in the block's terms: the stated ones, ``sigma_m``
    where a controlled component states none, NaN where not controlled."""
    sigma = np.where(gcp.controlled, gcp.sigma_in_crs, np.nan)
    unstated = gcp.controlled & np.isnan(gcp.sigma_in_crs)
    if np.any(unstated):
        if sigma_m is None or not (math.isfinite(sigma_m) and sigma_m >= 0):
            ids = gcp.point_ids[np.any(unstated, axis=1)]
            raise BlockError(f"ground control: no σ is stated for the control points {listed(ids)} (a gcp_list.txt "
                             f"states none): give one, sigma_m (m, 0 holds them fixed), got {sigma_m!r}")
        sigma = np.where(unstated, sigma_m, sigma)
    return sigma


def _merged_points(block: Block, gcp: GroundControl, sigma: np.ndarray) -> tuple[Points, np.ndarray]:
    """The block's points with the control ones made control or added, and (P,) the row of
    each control point among them."""
    pts = block.points
    rows_of = index_of(pts.id)
    rows = np.array([rows_of.get(str(p), -1) for p in gcp.point_ids], dtype=np.int64)
    new = rows < 0
    ids = np.concatenate([pts.id, gcp.point_ids[new]])
    role = np.concatenate([pts.role, np.full(int(new.sum()), "control", dtype=object)])
    xyz = np.concatenate([pts.coordinates, gcp.points_in_crs[new]])
    sig = np.concatenate([pts.sigma, sigma[new]])
    label = np.concatenate([pts.label, np.full(int(new.sum()), "", dtype=object)])
    old = np.flatnonzero(~new)
    role[rows[old]] = "control"
    given = np.where(gcp.controlled[old], gcp.points_in_crs[old], xyz[rows[old]])  # the rest: the block's approximation
    xyz[rows[old]] = given
    sig[rows[old]] = sigma[old]
    rows[new] = len(pts.id) + np.arange(int(new.sum()))
    return Points.build(ids, role, xyz, sig, label), rows


def with_ground_control(block: Block, gcp: GroundControl, *, sigma_m: float | None = None,
                        mark_sigma_px: float | None = None) -> ControlMerge:
    """``block`` with the ground control ``gcp``.

    A control point whose id is a point of the block makes that point control (its surveyed
    coordinates replace the approximation, its marks join the point's); the others are added.
    ``sigma_m``: the σ (m) of controlled components for which the control states none;
    ``mark_sigma_px``: the σ (px) of marks that state none (default: the block's
    ``sigma_image_px``). Raises ``BlockError`` naming the control's frame against the block's,
    marks of images the block does not have, marks of a point already observed in an image."""
    if str(gcp.crs) != str(block.object_frame):
        raise BlockError(f"ground control in {gcp.crs!r}, the block's object frame is {block.object_frame!r}: move the "
                         "block into the control's frame first (a similarity), or give the control in the block's")
    if mark_sigma_px is None:
        if block.file_format.image_coordinates != "pixel":
            raise BlockError("ground control: the block's image coordinates are photo coordinates (mm); give "
                             "mark_sigma_px for the marks that state no σ")
        mark_sigma_px = block.file_format.sigma_image
    points, point_rows = _merged_points(block, gcp, _control_sigma(gcp, sigma_m))
    image = _image_rows(block, gcp.mark_images)
    control_row = index_of(gcp.point_ids)
    point = point_rows[np.array([control_row[str(p)] for p in gcp.mark_point_ids], dtype=np.int64)]
    obs = block.observations
    seen = set(zip(obs.image.tolist(), obs.point.tolist()))
    twice = [f"{gcp.mark_point_ids[k]} in {block.images.id[image[k]]}" for k in range(len(image))
             if (int(image[k]), int(point[k])) in seen]
    if twice:
        raise BlockError(f"ground control: the block already has marks of {listed(twice)}")
    sigma_px = np.where(np.isnan(gcp.mark_sigma_px), mark_sigma_px, gcp.mark_sigma_px)
    observations = Observations.build(np.concatenate([obs.image, image]), np.concatenate([obs.point, point]),
                                      np.concatenate([obs.pixel_px, gcp.marks_px]), np.concatenate([obs.sigma_px, sigma_px]))
    merged = block.replace(points=points, observations=observations)
    rays = merged.rays_per_point()[point_rows]
    few = gcp.point_ids[rays < 2]
    notes = (f"control points seen in fewer than two images: {listed(few)} (one ray fixes a point only with all "
             "three coordinates controlled)",) if len(few) else ()
    return ControlMerge(merged, notes)
