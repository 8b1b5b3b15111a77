"""A ``ba`` block as a ``pycolmap.Reconstruction`` and its poses and points back.

Ids: camera k of ``block.cameras`` (in dict order) is COLMAP camera ``k + 1`` with a trivial
rig of the same id; image row i is COLMAP image ``i + 1`` (name: the ``ba`` image id) in a
trivial frame of the same id, unless ``first_rows`` reorders them; point row j is COLMAP
point3D ``j + 1``. Observation k is the point2D of its image at index ``point2D_index[k]``:
an image's points2D are its observations in the block's order, in pixels unchanged (COLMAP's
pixel origin is ``ba``'s).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ba.block.io.colmap.cameras import (
    COLMAP_CAMERA_MODEL,
    ColmapConversionError,
    cam_from_world,
    colmap_camera_fit,
    opencv_camera_from_colmap_params,
    pinhole_params,
)
from ba.block.model import Block
from ba.conventions import rotation as rot
from ba.errors import InputError
from ba.geometry.camera import DistortionFit
from ba.geometry.collinearity import photo_pose_from_opencv_pose

__all__ = [
    "ColmapModel",
    "ColmapArrays",
    "pycolmap_module",
    "add_camera",
    "add_images_and_points",
    "first_ids",
    "check_poses_and_points",
    "reconstruction_from_block",
    "distorted_reconstruction_from_block",
    "arrays_from_reconstruction",
    "arrays_from_model",
    "block_from_reconstruction",
    "model_reprojection_rms_px",
]


def pycolmap_module() -> Any:
    """``pycolmap``, imported where it is used (it has no type information)."""
    try:
        import pycolmap
    except ImportError as exc:  # pragma: no cover - pycolmap is a dependency
        raise ImportError("ba.block.io.colmap needs pycolmap (pip install pycolmap)") from exc
    return pycolmap


@dataclass(frozen=True, eq=False)
class ColmapModel:
    """A block as a COLMAP reconstruction, with the id mapping.

    reconstruction: the ``pycolmap.Reconstruction``.
    camera_ids: ``ba`` camera id -> COLMAP camera id (and rig id).
    image_ids: (N,) int, COLMAP image id (and frame id) of each image row (row + 1).
    point3D_ids: (P,) int, COLMAP point3D id of each point row (row + 1).
    point2D_index: (N_obs,) int, index of each observation among its image's points2D.
    """

    reconstruction: Any
    camera_ids: dict[str, int]
    image_ids: np.ndarray
    point3D_ids: np.ndarray
    point2D_index: np.ndarray


@dataclass(frozen=True, eq=False)
class ColmapArrays:
    """Poses and points read out of a reconstruction, in ``ba``'s conventions.

    centers_in_object: (N, 3) m, X0 of each image row (NaN where the image has no pose).
    R_photo_from_object: (N, 3, 3), M of each image row (NaN where it has no pose).
    points_in_object: (P, 3) m of each point row (NaN where the point is not in the model).
    """

    centers_in_object: np.ndarray
    R_photo_from_object: np.ndarray
    points_in_object: np.ndarray


def _point2D_index(image_rows: np.ndarray, n_images: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Observations grouped by image (stable): their order, the group starts, and each
    observation's index within its image."""
    order = np.argsort(image_rows, kind="stable")
    starts = np.concatenate([[0], np.cumsum(np.bincount(image_rows, minlength=n_images))])
    index = np.empty(len(image_rows), dtype=np.int64)
    index[order] = np.arange(len(image_rows)) - starts[image_rows[order]]
    return order, starts, index


def _start(block: Block, centers_in_object: ArrayLike | None, R_photo_from_object: ArrayLike | None,
           points_in_object: ArrayLike | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The poses (N, 3) m, (N, 3, 3) and points (P, 3) m to build from: the block's unless given."""
    im, pts = block.images, block.points
    centers = np.array(im.center_in_object if centers_in_object is None else centers_in_object, dtype=float)
    M = np.array(block.M() if R_photo_from_object is None else R_photo_from_object, dtype=float)
    xyz = np.array(pts.coordinates if points_in_object is None else points_in_object, dtype=float)
    if centers.shape != (len(im), 3) or M.shape != (len(im), 3, 3) or xyz.shape != (len(pts), 3):
        raise InputError(f"expected centers (N, 3), M (N, 3, 3) and points (P, 3) with N = {len(im)}, P = {len(pts)}; "
                         f"got {centers.shape}, {M.shape}, {xyz.shape}")
    return centers, M, xyz


def add_images_and_points(rec: Any, block: Block, centers: np.ndarray, M: np.ndarray, xyz: np.ndarray,
                          camera_ids: dict[str, int], image_ids: np.ndarray, rows: Sequence[int], *,
                          point3D_ids: np.ndarray | None = None, names: Sequence[str] | None = None,
                          colour_rgb: np.ndarray | None = None) -> np.ndarray:
    """Add the images (in the order of ``rows``, ids ``image_ids`` by row, each in a trivial
    frame of its id) and the points with their tracks to ``rec``; return the point2D index of
    every observation. ``point3D_ids`` (P,) int (default row + 1), ``names`` (N,) the COLMAP
    image names (default the block's image ids), ``colour_rgb`` (P, 3) uint8 (default none)."""
    pycolmap = pycolmap_module()
    im, obs = block.images, block.observations
    point3D_ids = np.arange(1, len(block.points) + 1) if point3D_ids is None else point3D_ids
    names = [str(i) for i in im.id] if names is None else names
    R, t = cam_from_world(M, centers)
    order, starts, p2d = _point2D_index(obs.image, len(im))
    for i in rows:
        sel = order[starts[i]:starts[i + 1]]
        image = pycolmap.Image(name=str(names[i]), keypoints=obs.pixel_px[sel], camera_id=camera_ids[im.camera[i]],
                               image_id=int(image_ids[i]))
        rec.add_image_with_trivial_frame(image, pycolmap.Rigid3d(pycolmap.Rotation3d(R[i]), t[i]))
    porder = np.argsort(obs.point, kind="stable")
    pstarts = np.concatenate([[0], np.cumsum(np.bincount(obs.point, minlength=len(block.points)))]).tolist()
    img_of = image_ids[obs.image][porder].tolist()
    p2d_of = p2d[porder].tolist()
    Element, Track, Point3D = pycolmap.TrackElement, pycolmap.Track, pycolmap.Point3D
    for j in range(len(block.points)):
        a, b = pstarts[j], pstarts[j + 1]
        track = Track([Element(img_of[k], p2d_of[k]) for k in range(a, b)])
        point = Point3D(xyz=xyz[j], track=track)
        if colour_rgb is not None:
            point.color = colour_rgb[j]
        rec.add_point3D_with_id(int(point3D_ids[j]), point)
    return p2d


def add_camera(rec: Any, camera_id: int, model: str, image_size_px: tuple[int, int], params: list[float]) -> None:
    """Add a COLMAP camera of ``model`` with ``params`` (COLMAP's order) and its trivial rig
    (rig id = camera id, the camera its one sensor), as pycolmap 4 requires of every camera."""
    pycolmap = pycolmap_module()
    rec.add_camera_with_trivial_rig(pycolmap.Camera(model=model, width=int(image_size_px[0]), height=int(image_size_px[1]),
                                                    params=params, camera_id=camera_id))


def first_ids(ids: np.ndarray, missing: np.ndarray) -> str:
    """Up to ten of the ids where ``missing`` (N,) bool is True."""
    return ", ".join(map(str, ids[missing][:10])) + (" ..." if missing.sum() > 10 else "")


def reconstruction_from_block(block: Block, *, centers_in_object: ArrayLike | None = None,
                              R_photo_from_object: ArrayLike | None = None,
                              points_in_object: ArrayLike | None = None) -> ColmapModel:
    """A ``pycolmap.Reconstruction`` of ``block``: cameras, posed images, points with tracks.

    The poses and points are the block's (its approximate or known exterior orientation and
    point coordinates) unless given: ``centers_in_object`` (N, 3) m, ``R_photo_from_object``
    (N, 3, 3), ``points_in_object`` (P, 3) m. Every image needs a pose and every point
    coordinates (intersect tie points first, e.g. ``ba.geometry.intersection.intersect_block``).
    Observations go in unchanged (pixels, corner origin = COLMAP's convention). Ids: see the
    module docstring.
    """
    pycolmap = pycolmap_module()
    im, pts = block.images, block.points
    centers, M, xyz = _start(block, centers_in_object, R_photo_from_object, points_in_object)
    check_poses_and_points(im.id, centers, M, pts.id, xyz)
    rec = pycolmap.Reconstruction()
    camera_ids = {}
    for k, cid in enumerate(block.cameras):
        cam = block.interior_orientation(cid, needed_by="the benchmark's COLMAP reconstruction")
        camera_ids[cid] = k + 1
        add_camera(rec, k + 1, COLMAP_CAMERA_MODEL, cam.image_size_px, list(pinhole_params(cam, cid)))
    image_ids = np.arange(1, len(im) + 1, dtype=np.int64)
    p2d = add_images_and_points(rec, block, centers, M, xyz, camera_ids, image_ids, range(len(im)))
    return ColmapModel(rec, camera_ids, image_ids, np.arange(1, len(pts) + 1, dtype=np.int64), p2d)


def check_poses_and_points(image_ids: np.ndarray, centers: np.ndarray, M: np.ndarray, point_ids: np.ndarray,
                           xyz: np.ndarray) -> None:
    """Refuse (``ColmapConversionError``, by id) images without a pose and points without
    coordinates: every image of a COLMAP model has a pose and every point3D coordinates."""
    no_pose = ~(np.all(np.isfinite(centers), axis=1) & np.all(np.isfinite(M.reshape(len(M), 9)), axis=1))
    if np.any(no_pose):
        raise ColmapConversionError(f"{int(no_pose.sum())} image(s) without exterior orientation "
                                    f"({first_ids(image_ids, no_pose)}): every image of a COLMAP model has a pose; orient "
                                    "the block first, or leave those images out")
    no_xyz = ~np.all(np.isfinite(xyz), axis=1)
    if np.any(no_xyz):
        raise ColmapConversionError(f"{int(no_xyz.sum())} point(s) without coordinates ({first_ids(point_ids, no_xyz)}): "
                                    "every COLMAP point3D has them; intersect them first "
                                    "(ba.geometry.intersection.intersect_block)")


def distorted_reconstruction_from_block(block: Block, *, centers_in_object: ArrayLike | None = None,
                                        R_photo_from_object: ArrayLike | None = None,
                                        points_in_object: ArrayLike | None = None, model: str = "OPENCV",
                                        first_rows: Sequence[int] = (), grid_points: Sequence[int] = (41, 41),
                                        ) -> tuple[ColmapModel, dict[str, tuple[list[float], DistortionFit]]]:
    """A ``pycolmap.Reconstruction`` of ``block`` whose cameras have distortion.

    Like ``reconstruction_from_block`` (the same poses, points, tracks and pixels), but every
    camera is COLMAP ``model`` (``OPENCV``: fx, fy, cx, cy, k1, k2, p1, p2; or ``RADIAL``)
    fitted to the photogrammetric camera by ``colmap_camera_fit`` (a camera without
    distortion gives zero coefficients, exactly). ``first_rows``: image rows that get the
    COLMAP image ids 1, 2, ... in this order; the other images follow in row order (COLMAP's
    ``TWO_CAMS_FROM_WORLD`` gauge takes the first variable image by id as its second camera).

    Returns ``(ColmapModel, fits)``, fits: ``ba`` camera id -> ``(params, DistortionFit)``.
    """
    pycolmap = pycolmap_module()
    im, pts = block.images, block.points
    centers, M, xyz = _start(block, centers_in_object, R_photo_from_object, points_in_object)
    if not (np.all(np.isfinite(centers)) and np.all(np.isfinite(M)) and np.all(np.isfinite(xyz))):
        raise ColmapConversionError("every image needs a pose and every point coordinates (intersect them first, "
                                    "ba.geometry.intersection.intersect_block)")
    first = [int(r) for r in first_rows]
    if len(set(first)) != len(first) or any(r < 0 or r >= len(im) for r in first):
        raise InputError(f"first_rows: expected distinct image rows in 0..{len(im) - 1}, got {first}")
    order_rows = first + [r for r in range(len(im)) if r not in set(first)]
    image_ids = np.empty(len(im), dtype=np.int64)
    image_ids[order_rows] = np.arange(1, len(im) + 1)
    rec = pycolmap.Reconstruction()
    camera_ids, fits = {}, {}
    for k, cid in enumerate(block.cameras):
        cam = block.interior_orientation(cid, needed_by="the benchmark's COLMAP reconstruction")
        camera_ids[cid] = k + 1
        params, fit = colmap_camera_fit(cam, model, grid_points=grid_points)
        fits[cid] = (params, fit)
        add_camera(rec, k + 1, model, cam.image_size_px, params)
    p2d = add_images_and_points(rec, block, centers, M, xyz, camera_ids, image_ids, order_rows)
    return ColmapModel(rec, camera_ids, image_ids, np.arange(1, len(pts) + 1, dtype=np.int64), p2d), fits


def _arrays(rec: Any, image_ids: Sequence[int], point3D_ids: Sequence[int]) -> ColmapArrays:
    """The poses of the images ``image_ids`` and the points ``point3D_ids`` of ``rec`` in
    ``ba``'s conventions, by position in those lists (NaN where absent or without a pose)."""
    n = len(image_ids)
    R = np.full((n, 3, 3), np.nan)
    t = np.full((n, 3), np.nan)
    for i, image_id in enumerate(image_ids):
        if rec.exists_image(image_id) and rec.image(image_id).has_pose:
            pose = rec.image(image_id).cam_from_world()
            R[i], t[i] = pose.rotation.matrix(), pose.translation
    M, centers = photo_pose_from_opencv_pose(R, t)  # M = D R, X0 = -Rᵀ t
    points = np.full((len(point3D_ids), 3), np.nan)
    for j, pid in enumerate(point3D_ids):
        if rec.exists_point3D(pid):
            points[j] = rec.point3D(pid).xyz
    return ColmapArrays(centers, M, points)


def arrays_from_reconstruction(reconstruction: Any, n_images: int, n_points: int) -> ColmapArrays:
    """The poses of images ``1..n_images`` and the points ``1..n_points`` of a reconstruction
    (the ids of ``reconstruction_from_block``) in ``ba``'s conventions: X0, M, coordinates."""
    return _arrays(reconstruction, range(1, n_images + 1), range(1, n_points + 1))


def arrays_from_model(model: ColmapModel) -> ColmapArrays:
    """The poses and points of ``model`` (any image ids, e.g. ``distorted_reconstruction_from_block``'s)
    in ``ba``'s conventions, by image row and point row."""
    return _arrays(model.reconstruction, model.image_ids.tolist(), model.point3D_ids.tolist())


def block_from_reconstruction(block: Block, reconstruction: Any) -> Block:
    """``block`` with the exterior orientation (in ``block.rotation``) and the point
    coordinates of ``reconstruction`` (ids of ``reconstruction_from_block``); the a-priori σ,
    roles and observations are kept."""
    arr = arrays_from_reconstruction(reconstruction, len(block.images), len(block.points))
    have = np.all(np.isfinite(arr.centers_in_object), axis=1)
    params = block.images.rotation_params.copy()
    centers = block.images.center_in_object.copy()
    if np.any(have):
        params[have] = np.asarray(rot.from_matrix(arr.R_photo_from_object[have], block.rotation, warn=False)).reshape(
            int(have.sum()), block.rotation.size)
        centers[have] = arr.centers_in_object[have]
    have_p = np.all(np.isfinite(arr.points_in_object), axis=1)
    coords = block.points.coordinates.copy()
    coords[have_p] = arr.points_in_object[have_p]
    return block.replace(images=replace(block.images, center_in_object=centers, rotation_params=params),
                         points=replace(block.points, coordinates=coords))


def model_reprojection_rms_px(model: ColmapModel, block: Block) -> float:
    """RMS of the residual components (u and v) of every observation of ``block`` in ``model``
    by its own camera models (``OPENCV`` / ``RADIAL`` through ``ba.geometry.camera.OpenCVCamera``,
    ``PINHOLE`` without distortion): projection - measured pixel."""
    rec, obs = model.reconstruction, block.observations
    arr = arrays_from_model(model)
    R, t = cam_from_world(arr.R_photo_from_object, arr.centers_in_object)
    sq = 0.0
    for cid, colmap_id in model.camera_ids.items():
        camera = rec.camera(colmap_id)
        name = str(camera.model).split(".")[-1]
        rows = np.flatnonzero(block.images.camera == cid)
        sel = np.isin(obs.image, rows)
        if not np.any(sel):
            continue
        xc = np.einsum("nij,nj->ni", R[obs.image[sel]], arr.points_in_object[obs.point[sel]]) + t[obs.image[sel]]
        normalized = xc[:, :2] / xc[:, 2:3]
        if name == "PINHOLE":
            fx, fy, cx, cy = (float(x) for x in camera.params)
            proj = np.column_stack([fx * normalized[:, 0] + cx, fy * normalized[:, 1] + cy])
        else:
            proj = opencv_camera_from_colmap_params(camera.params, name, (camera.width, camera.height)) \
                .pixel_from_normalized(normalized)
        sq += float(np.sum((proj - obs.pixel_px[sel]) ** 2))
    return float(np.sqrt(sq / (2 * len(obs)))) if len(obs) else float("nan")
