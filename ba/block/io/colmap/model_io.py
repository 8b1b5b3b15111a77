"""COLMAP sparse models (``cameras``, ``images``, ``points3D`` and pycolmap 4's ``rigs`` and
``frames``, as ``.txt`` or ``.bin``) read into a ``Block`` and written from one, through
``pycolmap.Reconstruction``.

What is kept, and how (README, COLMAP):

* **Cameras.** COLMAP's SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV and
  FULL_OPENCV are exactly ``ba.geometry.camera.OpenCVCamera`` of the same model with the same
  parameters in the same order; any other model (the fisheye ones, FOV, the thin-prism and
  division models, ...) is refused by name. Block camera id = ``str(camera_id)``.
* **Images.** Block image id = ``str(image_id)``, ``Images.name`` = COLMAP's image name. The
  pose is ``cam_from_world`` turned into X0 and M once, by the conversion of the benchmark's
  boundary (``cam_from_world`` in ``cameras``; its inverse ``photo_pose_from_opencv_pose``).
* **Points.** Block point id = ``str(point3D_id)``, the colour in ``Points.colour_rgb``; every
  point2D with a 3D point is an observation (pixels as they are, σ ``sigma_px``); a point2D
  without one is not. COLMAP's point errors and track lengths are not kept.
* **Rigs and frames.** A model whose every rig has one sensor and every frame one image (what
  COLMAP 3 models and single-camera reconstructions are) is read; a real rig is refused by
  its id and sensors. Written: one trivial rig per camera and one frame per image.

Ids written: a block's own ids where they are all whole numbers COLMAP can hold, else 1, 2,
... in row order, with a warning (the image names keep the block's image ids then).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ba.block.io.blockfile.problems import Problem
from ba.block.io.colmap.cameras import ColmapConversionError, pinhole_params
from ba.block.io.colmap.reconstruction import (
    add_camera,
    add_images_and_points,
    check_poses_and_points,
    first_ids,
    pycolmap_module,
)
from ba.block.io.colmap.text_check import TEXT_PROBLEM_LIMIT, text_model_problems
from ba.block.io.colmap.text_fields import ID_LIMITS
from ba.block.model import Block, Images, Observations, Points
from ba.conventions import rotation as rot
from ba.errors import InputError, InputWarning, OutputError
from ba.geometry.camera import OPENCV_MODELS, Camera, InteriorOrientation, OpenCVCamera
from ba.geometry.collinearity import photo_pose_from_opencv_pose

__all__ = [
    "COLMAP_ROTATION",
    "COLMAP_CONVENTIONS",
    "COLMAP_MODEL_FILES",
    "ColmapModelError",
    "read_colmap",
    "write_colmap",
    "block_from_colmap_reconstruction",
    "colmap_reconstruction_from_block",
]

#: The rotation parameterisation of a block read from COLMAP: the unit quaternion (w, x, y, z)
#: of ``R = R_object_from_photo`` from the aerial zero. Unlike a sequence of angles (gimbal
#: lock) or Rodrigues parameters (singular at 180°), it represents every pose a reconstruction
#: can hold, with nothing to warn about; COLMAP itself stores a unit quaternion (of
#: ``cam_from_world``, a different rotation: the block's is ``(D R_camera_from_world)ᵀ``).
COLMAP_ROTATION = "quaternion"

#: what ``read_colmap`` converts, in words for an import summary (done in this module)
COLMAP_CONVENTIONS = (
    "pixels as COLMAP has them: its first pixel centre at (0.5, 0.5) is ba's corner origin, no shift; u right, v down",
    "poses: X0 = -R^T t and M = diag(1, -1, -1) R of COLMAP's cam_from_world (camera frame x right, y down, z "
    "forward; ba's photo frame y up, looking along -z), held as quaternions of R_object_from_photo (aerial zero)",
    "ids: camera, image and point3D ids as COLMAP's, image names and point colours kept",
)

#: The files of a COLMAP sparse model (each as ``.txt`` or ``.bin``); ``rigs`` and ``frames``
#: are pycolmap 4's and may be absent (a COLMAP 3 model).
COLMAP_MODEL_FILES = ("cameras", "images", "points3D", "rigs", "frames")


class ColmapModelError(InputError):
    """A COLMAP model folder that cannot be read: missing, incomplete, truncated or malformed
    (the message names the path and what pycolmap said). ``problems``: for a text model, what
    ``text_model_problems`` found, each with its file, line and field (the message lists them)."""

    def __init__(self, message: str, problems: Sequence[Problem] = ()):
        self.problems = list(problems)
        super().__init__(message)

    @classmethod
    def of_problems(cls, folder: Path, problems: Sequence[Problem]) -> ColmapModelError:
        """The error of a text model with ``problems``: one line each, then how many."""
        more = "" if len(problems) < TEXT_PROBLEM_LIMIT else f" (the check stops at {TEXT_PROBLEM_LIMIT})"
        lines = [str(p) for p in problems]
        return cls("\n".join([*lines, f"{folder}: not a valid COLMAP text model ({len(problems)} problem(s){more})"]),
                   problems)


# -- reading --------------------------------------------------------------------------------


def read_colmap(path: str | Path, *, sigma_px: float = 1.0, object_frame: str = "local") -> Block:
    """The block of the COLMAP sparse model in folder ``path``.

    path: a folder with ``cameras``, ``images`` and ``points3D`` (``.txt`` or ``.bin``; pycolmap
        4's ``rigs`` and ``frames`` where present). sigma_px: the a-priori σ of every mark, px.
    object_frame: the name of the model's frame (COLMAP's is arbitrary unless georeferenced).
    See the module docstring for what is kept; ``block_from_colmap_reconstruction`` for a
    reconstruction in memory. Errors: ``ColmapModelError`` for a folder that pycolmap cannot
    read, ``ColmapConversionError`` for a model that has no exact block (a camera model, a rig).
    """
    folder = Path(path)
    if not folder.exists():
        raise ColmapModelError(f"{folder}: no such folder (expected a COLMAP sparse model: "
                               f"{', '.join(COLMAP_MODEL_FILES[:3])} as .txt or .bin)")
    if not folder.is_dir():
        raise ColmapModelError(f"{folder}: not a folder (a COLMAP sparse model is a folder with "
                               f"{', '.join(COLMAP_MODEL_FILES[:3])} as .txt or .bin)")
    missing = [name for name in COLMAP_MODEL_FILES[:3]
               if not any((folder / f"{name}{ext}").is_file() for ext in (".bin", ".txt"))]
    if missing:
        raise ColmapModelError(f"{folder}: not a COLMAP sparse model: no {', '.join(missing)} (.txt or .bin)")
    if not all((folder / f"{name}.bin").is_file() for name in COLMAP_MODEL_FILES[:3]):
        # pycolmap reads the text files where the three binary ones are not all there
        problems = text_model_problems(folder)
        if problems:
            raise ColmapModelError.of_problems(folder, problems)
    pycolmap = pycolmap_module()
    try:
        rec = pycolmap.Reconstruction(str(folder))
    # pycolmap's C++ reports a malformed text line or a short binary file as a failed check
    # (ValueError), a read past the end (IndexError, from std::out_of_range), or a count read
    # from garbage as a failed allocation (MemoryError, from std::bad_alloc)
    except (ValueError, RuntimeError, MemoryError, OSError, IndexError, OverflowError) as exc:
        raise ColmapModelError(f"{folder}: pycolmap cannot read the model, a file is truncated or malformed "
                               f"({type(exc).__name__}: {exc})") from None
    return block_from_colmap_reconstruction(rec, sigma_px=sigma_px, object_frame=object_frame, source=str(folder),
                                            name=folder.name)


def block_from_colmap_reconstruction(rec: Any, *, sigma_px: float = 1.0, object_frame: str = "local",
                                     source: str = "reconstruction", name: str = "") -> Block:
    """The block of a ``pycolmap.Reconstruction`` (see ``read_colmap``); ``source`` names it in
    messages, ``name`` is the block's name.

    Images in id order, points in point3D id order, observations by image and then by point2D
    index. Rotations in ``COLMAP_ROTATION``; an image without a pose (possible in memory, never
    in a written model) has NaN exterior orientation.
    """
    sigma = float(sigma_px)
    if not (np.isfinite(sigma) and sigma > 0):
        raise InputError(f"sigma_px: expected a positive number of pixels, got {sigma_px!r}")
    _check_rigs(rec, source)
    cameras = _cameras_of(rec, source)
    image_ids = sorted(int(i) for i in rec.images)
    point_ids = sorted(int(j) for j in rec.points3D)
    images = _images_of(rec, image_ids, source)
    xyz = np.array([rec.point3D(j).xyz for j in point_ids], dtype=float).reshape(len(point_ids), 3)
    colours = np.array([rec.point3D(j).color for j in point_ids], dtype=np.int64).reshape(len(point_ids), 3)
    bad = ~np.all(np.isfinite(xyz), axis=1)
    if np.any(bad):
        raise ColmapConversionError(f"{source}: point3D {first_ids(np.array(point_ids), bad)}: coordinates not finite")
    points = Points.build([str(j) for j in point_ids], coordinates=xyz, colour_rgb=colours)
    observations = _observations_of(rec, image_ids, point_ids, sigma, source)
    return Block(cameras=cameras, images=images, points=points, observations=observations,
                 rotation=rot.parameterisation(COLMAP_ROTATION), object_frame=object_frame, name=name)


def _sensor_names(sensors: Any) -> str:
    """COLMAP's sensor ids as ``CAMERA 1, IMU 2``."""
    return ", ".join(sorted(f"{str(s.type).split('.')[-1]} {int(s.id)}" for s in sensors))


def _check_rigs(rec: Any, source: str) -> None:
    """Refuse a rig with two or more sensors, and a frame with two or more images: ``ba`` holds
    one camera per image, posed on its own (a rig's fixed sensor_from_rig is no constraint of
    the block)."""
    for rig_id in sorted(int(r) for r in rec.rigs):
        rig = rec.rig(rig_id)
        if int(rig.num_sensors()) > 1:
            raise ColmapConversionError(
                f"{source}: rig {rig_id} has {int(rig.num_sensors())} sensors ({_sensor_names(rig.sensor_ids())}): "
                "a multi-camera rig cannot be read yet; ba reads models whose every rig has one camera")
    for frame_id in sorted(int(f) for f in rec.frames):
        data = list(rec.frame(frame_id).data_ids)
        if len(data) > 1:
            raise ColmapConversionError(
                f"{source}: frame {frame_id} has {len(data)} images ({_sensor_names(d.sensor_id for d in data)}): "
                "frames of a multi-camera rig cannot be read yet; ba reads one image per frame")


def _cameras_of(rec: Any, source: str) -> dict[str, Camera]:
    """The cameras of ``rec`` by ``str(camera_id)``, in id order, each an ``OpenCVCamera``."""
    cameras: dict[str, Camera] = {}
    for camera_id in sorted(int(c) for c in rec.cameras):
        camera = rec.camera(camera_id)
        model = str(camera.model_name)
        if model not in OPENCV_MODELS:
            raise ColmapConversionError(
                f"{source}: camera {camera_id} is COLMAP's {model} model, which has no exact camera in ba; "
                f"the models read are {', '.join(OPENCV_MODELS)}")
        try:
            # COLMAP's pixel convention is the block's: the first pixel's centre at (0.5, 0.5),
            # u right and v down, so the principal point and every mark go in unshifted
            cameras[str(camera_id)] = OpenCVCamera.from_params(
                model, np.array(camera.params, dtype=float), image_size_px=(int(camera.width), int(camera.height)),
                pixel_origin="corner")
        except InputError as exc:
            raise ColmapConversionError(f"{source}: camera {camera_id} ({model}): {exc}") from None
    return cameras


def _images_of(rec: Any, image_ids: list[int], source: str) -> Images:
    """The images ``image_ids`` of ``rec``: ids, cameras, names and poses (X0, quaternion of R)."""
    n = len(image_ids)
    R_camera_from_object = np.full((n, 3, 3), np.nan)
    t_camera_from_object = np.full((n, 3), np.nan)
    for i, image_id in enumerate(image_ids):
        image = rec.image(image_id)
        if image.has_pose:
            pose = image.cam_from_world()
            R_camera_from_object[i], t_camera_from_object[i] = pose.rotation.matrix(), pose.translation
    posed = np.array([rec.image(i).has_pose for i in image_ids], dtype=bool)
    bad = posed & ~(np.all(np.isfinite(t_camera_from_object), axis=1)
                    & np.all(np.isfinite(R_camera_from_object.reshape(n, 9)), axis=1))
    if np.any(bad):
        raise ColmapConversionError(f"{source}: image {first_ids(np.array(image_ids), bad)}: pose not finite")
    M, centers = photo_pose_from_opencv_pose(R_camera_from_object, t_camera_from_object)  # M = D R, X0 = -Rᵀ t
    par = rot.parameterisation(COLMAP_ROTATION)
    params = np.full((n, par.size), np.nan)
    if np.any(posed):
        params[posed] = np.asarray(rot.from_matrix(M[posed], par, warn=False)).reshape(-1, par.size)
    return Images.build([str(i) for i in image_ids], [str(int(rec.image(i).camera_id)) for i in image_ids],
                        centers, params, k=par.size, name=[str(rec.image(i).name) for i in image_ids])


def _observations_of(rec: Any, image_ids: list[int], point_ids: list[int], sigma_px: float,
                     source: str) -> Observations:
    """Every point2D with a 3D point, by image row and then by point2D index."""
    point_row = {pid: j for j, pid in enumerate(point_ids)}
    rows: list[int] = []
    points: list[int] = []
    pixels: list[np.ndarray] = []
    for i, image_id in enumerate(image_ids):
        for p2d in rec.image(image_id).points2D:
            if p2d.has_point3D():
                rows.append(i)
                points.append(point_row[int(p2d.point3D_id)])
                pixels.append(np.asarray(p2d.xy, dtype=float))
    pixel_px = np.array(pixels, dtype=float).reshape(len(rows), 2)
    bad = ~np.all(np.isfinite(pixel_px), axis=1)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise ColmapConversionError(f"{source}: image {image_ids[rows[k]]}, point3D {point_ids[points[k]]}: "
                                    f"point2D not finite ({pixel_px[k].tolist()})")
    return Observations.build(rows, points, pixel_px, sigma_px)


# -- writing --------------------------------------------------------------------------------


def write_colmap(block: Block, path: str | Path, *, binary: bool = False) -> Path:
    """Write ``block`` as a COLMAP sparse model into folder ``path`` (made if needed; the model's
    files in it replaced): ``.txt`` files, or ``.bin`` with ``binary``. Returns the folder.

    The model is built whole before anything is written, so a block that has no COLMAP model
    (see ``colmap_reconstruction_from_block``) leaves ``path`` untouched.
    """
    folder = Path(path)
    rec = colmap_reconstruction_from_block(block)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{folder}: exists and is not a folder; a COLMAP model is written into a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        (rec.write_binary if binary else rec.write_text)(str(folder))
    except (OSError, ValueError, RuntimeError) as exc:
        raise OutputError(f"{folder}: cannot write the COLMAP model ({type(exc).__name__}: {exc})") from None
    return folder


def colmap_reconstruction_from_block(block: Block) -> Any:
    """A ``pycolmap.Reconstruction`` of ``block``: one camera and trivial rig per block camera,
    one image and trivial frame per block image, one point3D per point, a point2D per mark.

    Every image needs a pose and every point coordinates; cameras must be in the OpenCV form,
    or photogrammetric without distortion (exactly COLMAP's PINHOLE); image names (the block's
    name, or its id where it has none) must be distinct. Ids: see the module docstring.
    """
    im, pts = block.images, block.points
    M = block.M()
    check_poses_and_points(im.id, im.center_in_object, M, pts.id, pts.coordinates)
    camera_ids = dict(zip(block.cameras, _colmap_ids(np.array(list(block.cameras), dtype=object), "camera").tolist()))
    image_ids = _colmap_ids(im.id, "image")
    names = [str(n) if str(n) else str(i) for n, i in zip(im.name, im.id)]
    seen: dict[str, str] = {}
    for name, image_id in zip(names, im.id):
        if name in seen:
            raise ColmapConversionError(f"images {seen[name]!r} and {image_id!r} have the same name {name!r}: "
                                        "COLMAP keys its images by name; give them distinct names")
        seen[name] = str(image_id)
    rec = pycolmap_module().Reconstruction()
    for cid, camera in block.cameras.items():
        model, params = _colmap_camera(cid, camera)
        add_camera(rec, camera_ids[cid], model, camera.image_size_px, params)
    add_images_and_points(rec, block, im.center_in_object, M, pts.coordinates, camera_ids, image_ids, range(len(im)),
                          point3D_ids=_colmap_ids(pts.id, "point"), names=names, colour_rgb=pts.colour_rgb)
    return rec


def _colmap_ids(ids: np.ndarray, what: str) -> np.ndarray:
    """(N,) int64 COLMAP ids of block ids: the ids themselves where every one is a whole number
    written plainly (``"12"``, not ``"012"`` or ``"1e3"``) from 0 to COLMAP's largest, else 1 ... N."""
    text = [str(i) for i in ids]

    def plain(t: str) -> bool:  # isascii: "²" is a digit to str.isdigit, but no number to int()
        return t.isascii() and t.isdigit() and str(int(t)) == t and int(t) <= ID_LIMITS[what]

    if all(plain(t) for t in text):
        return np.array([int(t) for t in text], dtype=np.int64)
    bad = next(t for t in text if not plain(t))
    warnings.warn(f"{what} id {bad!r} is not a COLMAP id (a whole number 0 to {ID_LIMITS[what]}): the {what}s are "
                  f"numbered 1 to {len(text)} in the block's order" + (" (the image names keep the block's image ids "
                                                                         "where they have no name)" if what == "image"
                                                                         else ""), InputWarning, stacklevel=3)
    return np.arange(1, len(text) + 1, dtype=np.int64)


def _colmap_camera(camera_id: str, camera: Camera) -> tuple[str, list[float]]:
    """COLMAP's model and parameters of a block camera: an ``OpenCVCamera`` as it is; a
    photogrammetric camera without distortion as PINHOLE (exact); one with distortion refused."""
    if isinstance(camera, OpenCVCamera):
        return camera.model, camera.params.tolist()
    if isinstance(camera, InteriorOrientation) and not np.any(camera.distortion.parameters != 0):
        return "PINHOLE", list(pinhole_params(camera, camera_id))
    raise ColmapConversionError(
        f"camera {camera_id!r} is photogrammetric with distortion: a COLMAP model takes cameras in the OpenCV form "
        "(COLMAP's SIMPLE_PINHOLE ... FULL_OPENCV), and the photogrammetric correction of measured coordinates has no "
        "exact OpenCV form; convert the camera with ba.geometry.camera.opencv_camera_from_interior_orientation (a "
        "least-squares fit, an approximation whose RMS it reports) and replace it in the block, knowing the marks then "
        "fit that camera only as well as the fit")
