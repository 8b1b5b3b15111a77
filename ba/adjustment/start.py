"""The values an adjustment starts from: the block's where it gives them, the approximate
orientations from GNSS and IMU where it has them, the rest by space resection and forward
intersection (``ba.adjustment.initial``, ``ba.geometry.intersection``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ba.adjustment.direct import approximate_orientation
from ba.adjustment.errors import AdjustmentError
from ba.block.model import Block

__all__ = ["Start", "start_values"]


@dataclass(frozen=True, eq=False)
class Start:
    """Centres (N, 3) m, M (N, 3, 3) and points (P, 3) m to start from, and how they were
    found (``info``: the report's ``initial_values``)."""

    centers: np.ndarray
    M: np.ndarray
    points: np.ndarray
    info: dict


def _from_gnss_imu(block: Block, centers: np.ndarray, M: np.ndarray, have_eo: np.ndarray, info: dict) -> np.ndarray:
    """Fill the images without approximate exterior orientation from GNSS and IMU (in place);
    returns which images have one now."""
    try:
        c_s, M_s = approximate_orientation(block)
    except ValueError:
        return have_eo
    fill = ~have_eo & np.all(np.isfinite(c_s), axis=1) & np.all(np.isfinite(M_s.reshape(-1, 9)), axis=1)
    centers[fill], M[fill] = c_s[fill], M_s[fill]
    info["images_from_gnss_imu"] = int(np.count_nonzero(fill))
    return have_eo | fill


def _intersected(block: Block) -> np.ndarray:
    """The points by forward intersection from the block's orientations (the block's
    coordinates where a point cannot be intersected)."""
    from ba.geometry.intersection import intersect_block

    points = intersect_block(block.pinhole_form()).points_in_object.copy()
    known = np.all(np.isfinite(block.points.coordinates), axis=1)
    bad = ~np.all(np.isfinite(points), axis=1)
    points[bad & known] = block.points.coordinates[bad & known]
    still = ~np.all(np.isfinite(points), axis=1)
    if np.any(still):
        ids = ", ".join(block.points.id[still][:10])
        raise AdjustmentError(f"cannot intersect points {ids}" + (" ..." if still.sum() > 10 else ""))
    return points


def start_values(block: Block) -> Start:
    """Where the adjustment of ``block`` starts (``Start``)."""
    centers = block.images.center_in_object.copy()
    M = block.M()
    have_eo = np.all(np.isfinite(centers), axis=1) & np.all(np.isfinite(M.reshape(-1, 9)), axis=1)
    info: dict = {"images_from_block": int(np.count_nonzero(have_eo))}
    if not np.all(have_eo) and block.imu is not None and block.gnss is not None:
        have_eo = _from_gnss_imu(block, centers, M, have_eo, info)
    if np.all(have_eo) and np.all(np.isfinite(block.points.coordinates)):
        info["method"] = "exterior orientation and point coordinates from the block"
        return Start(centers, M, block.points.coordinates.copy(), info)
    if not np.all(have_eo):
        from ba.adjustment.initial import initial_values

        init = initial_values(block.pinhole_form())  # the start works in photo coordinates
        bad = [block.images.id[i] for i in range(len(block.images)) if not np.all(np.isfinite(init.centers_in_object[i]))]
        if bad:
            raise AdjustmentError("cannot initialise images " + ", ".join(bad) + ": " + init.summary())
        info.update({"method": "resection and forward intersection", "report": init.summary()})
        return Start(init.centers_in_object, init.M, init.points_in_object, info)
    info["method"] = "exterior orientation from the block, forward intersection of the points"
    return Start(centers, M, _intersected(block), info)
