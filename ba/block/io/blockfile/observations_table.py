"""observations.csv: one row per image point, its image and point ids, its coordinates and
their optional σ, in pixels (u right, v down, origin at the outer corner of the first pixel or
at its centre, as the manifest says) or in photo coordinates (mm from the format centre, x
right, y up). The largest table: read by columns, vectorised, with messages cell by cell
where something fails.

Inside, observations are pixels with the corner origin; the conversion from and to the
file's image coordinates happens here, and only here (README, Conventions).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ba.block.io.blockfile.columns import image_unit
from ba.block.io.blockfile.csv_table import Columns, numbers, read_columns, table_text
from ba.block.io.blockfile.number_text import float_texts
from ba.block.io.blockfile.problems import ReadLog
from ba.block.model import Block, FileFormat
from ba.block.value_rules import MARK_MARGIN_FRACTION, MARK_MARGIN_MIN_PX, marks_outside, marks_outside_text
from ba.errors import InputWarning
from ba.geometry.camera import Camera, InteriorOrientation

__all__ = ["ObservationRows", "read_observations", "observations_text"]

#: how many of the marks slightly outside their image a warning names
_NAMED = 5


@dataclass(frozen=True, eq=False)
class ObservationRows:
    """The observations read: image (N,) and point (N,) rows, pixel_px (N, 2) corner origin,
    sigma_px (N,)."""

    image: np.ndarray
    point: np.ndarray
    pixel_px: np.ndarray
    sigma_px: np.ndarray


@dataclass(frozen=True, eq=False)
class ObservedIds:
    """What the observations refer to: the rows of the images read by their ids, the ids of
    the points read (in row order), the camera of each image (None where it could not be read), and the tables they come from
    (their names in ``[files]``, to leave out unknown ids where a table could not be read)."""

    image_index: Mapping[str, int]
    points: Sequence[str]
    camera_ids: Sequence[str]
    cameras: Sequence[Camera | None]
    images_file: str
    points_file: str


def read_observations(log: ReadLog, relname: str, fmt: FileFormat, ids: ObservedIds) -> ObservationRows:
    """The observations of table ``relname`` in internal pixels; unknown ids, repetitions of a
    point in an image and points outside the image are reported."""
    u = image_unit(fmt)
    table = read_columns(log, relname, ["image", "point", f"x_{u}", f"y_{u}"], [f"sigma_{u}"],
                         expect_units=f"block.toml says image_coordinates = {fmt.image_coordinates!r}")
    fname, lines = table.fname, table.lines
    o_img, o_pt = _rows(log, table, ids)
    x = numbers(log, fname, lines, f"x_{u}", table.column(f"x_{u}"), required=True)
    y = numbers(log, fname, lines, f"y_{u}", table.column(f"y_{u}"), required=True)
    sig = numbers(log, fname, lines, f"sigma_{u}", table.column(f"sigma_{u}", ""), positive=True)
    keep = (o_img >= 0) & (o_pt >= 0) & ~_repeated(log, table, o_img, o_pt, len(ids.points))
    o_img, o_pt = o_img[keep], o_pt[keep]
    o_xy = np.column_stack([x[keep], y[keep]])
    o_sig = np.where(np.isnan(sig[keep]), fmt.sigma_image, sig[keep])
    o_line = [lines[k] for k in np.flatnonzero(keep)]
    # convert to the internal pixel convention (corner origin, px) at this boundary
    px, sg = _pixels_from_file(o_xy, o_sig, o_img, ids.cameras, fmt)
    _outside(log, fname, u, o_line, o_xy, px, o_img, o_pt, ids)
    return ObservationRows(o_img, o_pt, px, sg)


def _outside(log: ReadLog, fname: str, u: str, lines: Sequence[int], xy: np.ndarray, px: np.ndarray, o_img: np.ndarray,
             o_pt: np.ndarray, ids: ObservedIds) -> None:
    """Marks outside their image's format (``marks_outside``): far outside an error each,
    slightly outside one warning that counts them and names the first few."""
    size = np.array([cam.image_size_px if cam is not None else (np.inf, np.inf) for cam in ids.cameras],
                    dtype=float).reshape(-1, 2)
    slightly, far = marks_outside(px, size[o_img] if len(px) else np.zeros((0, 2)))
    for k in map(int, np.flatnonzero(far)):
        cam = ids.cameras[o_img[k]]
        w, h = cam.image_size_px if cam is not None else (0, 0)
        log.add(fname, lines[k], f"x_{u}", f"({', '.join(float_texts(xy[k]))}) lies outside the image of camera "
                f"{ids.camera_ids[o_img[k]]!r} ({w} x {h} px) by more than {MARK_MARGIN_FRACTION:.0%} of its larger side "
                f"(at least {MARK_MARGIN_MIN_PX:g} px)")
    if np.any(slightly) and not log.problems:
        image_ids = list(ids.image_index)
        named = [f"image {image_ids[o_img[k]]!r} point {ids.points[o_pt[k]]!r} ({fname}:{lines[k]})"
                 for k in map(int, np.flatnonzero(slightly)[:_NAMED])]
        warnings.warn(marks_outside_text(int(slightly.sum()), named), InputWarning, stacklevel=3)


def _rows(log: ReadLog, table: Columns, ids: ObservedIds) -> tuple[np.ndarray, np.ndarray]:
    """(N,) the image row and (N,) the point row of each observation, -1 where unknown
    (reported, unless the table of that id could not be read)."""
    img_index = ids.image_index
    pt_index = {p: k for k, p in enumerate(ids.points)}
    img_col, pt_col = table.column("image"), table.column("point")
    o_img = np.fromiter((img_index.get(i, -1) for i in img_col), dtype=np.int64, count=len(table))
    o_pt = np.fromiter((pt_index.get(p, -1) for p in pt_col), dtype=np.int64, count=len(table))
    for k in np.flatnonzero(o_img < 0):
        if img_col[k] not in img_index and ids.images_file not in log.failed:
            log.add(table.fname, table.lines[k], "image", f"unknown image id {img_col[k]!r}; {ids.images_file} has no such image")
    for k in np.flatnonzero(o_pt < 0):
        if pt_col[k] not in pt_index and ids.points_file not in log.failed:
            log.add(table.fname, table.lines[k], "point", f"unknown point id {pt_col[k]!r}; {ids.points_file} has no such point")
    return o_img, o_pt


def _repeated(log: ReadLog, table: Columns, o_img: np.ndarray, o_pt: np.ndarray, n_points: int) -> np.ndarray:
    """(N,) bool: a point observed twice in one image; every repetition after the first is an
    error (reported)."""
    n_rows = len(table)
    known = (o_img >= 0) & (o_pt >= 0)
    key = np.where(known, o_img * max(n_points, 1) + o_pt, -1 - np.arange(n_rows))
    _, first = np.unique(key, return_index=True)
    repeated = np.ones(n_rows, dtype=bool)
    repeated[first] = False
    if np.any(repeated):
        first_line = {int(key[k]): table.lines[k] for k in first}
        img_col, pt_col = table.column("image"), table.column("point")
        for k in np.flatnonzero(repeated):
            log.add(table.fname, table.lines[k], "point", f"point {pt_col[k]!r} is observed twice in image {img_col[k]!r} "
                    f"(first on line {first_line[int(key[k])]})")
    return repeated


def _pixels_from_file(xy: np.ndarray, sigma: np.ndarray, image_rows: np.ndarray,
                      cam_of: Sequence[Camera | None], fmt: FileFormat) -> tuple[np.ndarray, np.ndarray]:
    """File image coordinates (N, 2) and σ (N,) -> internal pixels (corner origin) and σ in px."""
    if fmt.image_coordinates == "pixel":
        shift = 0.5 if fmt.pixel_origin == "center" else 0.0  # centre of the first pixel at (0, 0) -> (0.5, 0.5)
        return xy + shift, sigma
    out = np.full_like(xy, np.nan)
    sig = np.full_like(sigma, np.nan)
    for k, cam in enumerate(cam_of):
        sel = image_rows == k
        # the manifest refuses photo coordinates with cameras in the OpenCV form (no pixel size)
        if not isinstance(cam, InteriorOrientation) or not np.any(sel):
            continue
        out[sel] = cam.pixel_from_photo(xy[sel])
        sig[sel] = sigma[sel] / cam.pixel_size_mm[0]
    return out, sig


def _file_from_pixels(block: Block, fmt: FileFormat) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of ``_pixels_from_file`` for the observations of ``block``."""
    obs = block.observations
    if fmt.image_coordinates == "pixel":
        shift = 0.5 if fmt.pixel_origin == "center" else 0.0
        return obs.pixel_px - shift, obs.sigma_px
    xy = np.full_like(obs.pixel_px, np.nan)
    sig = np.full_like(obs.sigma_px, np.nan)
    cams = block.images.camera
    for k in range(len(block.images)):
        sel = obs.image == k
        if np.any(sel):
            cam = block.interior_orientation(cams[k], needed_by="image_coordinates = \"photo\"")
            xy[sel] = cam.photo_from_pixel(obs.pixel_px[sel])
            sig[sel] = obs.sigma_px[sel] * cam.pixel_size_mm[0]
    return xy, sig


def observations_text(block: Block, fmt: FileFormat) -> str:
    """observations.csv of ``block``, converted from the internal pixels; the σ column where
    any σ differs from the manifest's default."""
    obs, im, pts = block.observations, block.images, block.points
    u = image_unit(fmt)
    xy, sig = _file_from_pixels(block, fmt)
    write_sigma = not np.all(sig == fmt.sigma_image)
    header = ["image", "point", f"x_{u}", f"y_{u}"] + ([f"sigma_{u}"] if write_sigma else [])
    coords = [float_texts(xy[:, j]) for j in range(2)]
    columns = [list(im.id[obs.image]), list(pts.id[obs.point])] + coords + ([float_texts(sig)] if write_sigma else [])
    return table_text(header, columns)
