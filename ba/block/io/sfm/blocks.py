"""BAL and Bundler problems as blocks, and blocks as BAL and Bundler problems.

Every convention of the two formats (``ba.block.io.sfm.problem``) meets the block's here:

* The camera frame of Bundler's camera (x right, y up, looking along −z) *is* ba's photo
  frame (``ba.conventions.frames``: the photo frame's z points towards the viewer). So the
  file's ``R = Exp(r) = R_camera_from_world`` is the block's ``M = R_photo_from_object`` as it
  is, with no flip, and the projection centre is ``X0 = −Rᵀ t`` (``P = R (X − X0)``).
* The radial model ``f (1 + k1 |p|² + k2 |p|⁴) p`` on ``p = −P / P_z`` is OpenCV's RADIAL
  camera on the normalised point ``(Xc / Zc, Yc / Zc)`` of the computer-vision camera frame
  (``R_CAMERA_FROM_PHOTO = diag(1, −1, −1)``: ``Xc / Zc = p_x`` and ``Yc / Zc = −p_y``). Both
  coordinates of p are scaled by the same radial factor and ``|p|²`` does not see the sign, so
  the y flip passes through the distortion: the pixel is ``(cx + x, cy − y)`` for the
  file's image point (x, y). That holds behind the camera too (P_z > 0), where BAL's model is
  still defined.
* BAL and Bundler give no image size. Each image gets the smallest even width and height (px)
  whose centre, the principal point ``(cx, cy) = (width / 2, height / 2)`` in the corner
  origin, puts every mark of that image inside the format (``|x| <= width / 2``,
  ``|y| <= height / 2``); at least 2 × 2 px. (``IMAGE_SIZE_RULE``.)
* The rotation parameterisation of the block is the rotation vector (aerial zero), which
  holds every rotation; it parameterises ``R_object_from_photo = Mᵀ`` (CONVENTIONS.md), so
  the block's parameters are the file's ``−r`` (``Exp(−r) = Exp(r)ᵀ``, exactly).
* Image, camera and point ids are the file's indices as text ("0", "1", ...); a Bundler
  camera that was not placed (all zeros) gives no image and no camera (Bundler's reader
  refuses observations of it), so the others keep their index. Bundler's image names
  (``list.txt``) are the images' names, its colours the points' colours; its key indices are
  not kept.
* A BAL or Bundler block is a free network (no control) with f, k1 and k2 of every camera
  to be estimated: ``Block.opencv_calibration = ("f", "k1", "k2")``.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ba.block.arrays import listed
from ba.block.io.sfm.bal import read_bal, write_bal
from ba.block.io.sfm.bundler import read_bundler, write_bundler
from ba.block.io.sfm.problem import SfmProblem, SfmProblemError
from ba.block.model import Block, FileFormat, Images, Observations, Points
from ba.conventions import rotation as rot
from ba.conventions.rotation import exp_so3, log_so3
from ba.errors import InputWarning
from ba.geometry.camera import OpenCVCamera

__all__ = ["IMAGE_SIZE_RULE", "SFM_CONVENTIONS", "SFM_CALIBRATION", "SfmImportSummary", "block_from_sfm", "sfm_from_block",
           "sfm_import_summary", "read_bal_block", "write_bal_block", "read_bundler_block", "write_bundler_block"]

#: how an image's size is chosen where the file gives none (module docstring)
IMAGE_SIZE_RULE = ("each image is the smallest even width × height (px, at least 2 × 2) whose centre, the principal "
                   "point, puts every mark of the image inside the format")

#: what ``block_from_sfm`` converts, in words for an import summary (done in this module)
SFM_CONVENTIONS = (
    "frames: the file's camera frame (x right, y up, looking along -z) is ba's photo frame, M = Exp(r) as it is, "
    "X0 = -R^T t; rotations held as rotation vectors of R_object_from_photo (the file's -r)",
    "marks: the file's (x, y) from the image centre, y up, are the pixels (cx + x, cy - y), corner origin, v down",
)

#: the OpenCV-form parameters a BAL or Bundler block estimates: BAL's f, k1, k2 of every camera
SFM_CALIBRATION = ("f", "k1", "k2")

#: the model of every camera of a BAL or Bundler block (``ba.geometry.camera.OPENCV_MODELS``)
_MODEL = "RADIAL"
_ROTATION = "rotation-vector"


def _pixel_from_xy(xy_px: np.ndarray, centre_px: np.ndarray) -> np.ndarray:
    """(M, 2) pixels (u right, v down, corner origin) of the file's image points (M, 2) (origin
    at the principal point, y up), with the principal points (M, 2) of their images.

    The y flip between the file and the block happens here and in ``_xy_from_pixel``, nowhere
    else: the file's y is up, the block's v down."""
    return np.column_stack([centre_px[:, 0] + xy_px[:, 0], centre_px[:, 1] - xy_px[:, 1]])


def _xy_from_pixel(pixel_px: np.ndarray, centre_px: np.ndarray) -> np.ndarray:
    """The inverse of ``_pixel_from_xy``."""
    return np.column_stack([pixel_px[:, 0] - centre_px[:, 0], centre_px[:, 1] - pixel_px[:, 1]])


def _image_sizes_px(problem: SfmProblem) -> np.ndarray:
    """(N, 2) int: the width and height of each camera's image (``IMAGE_SIZE_RULE``)."""
    half = np.zeros((problem.camera_count, 2))
    np.maximum.at(half, problem.observation_camera, np.abs(problem.observation_xy_px))
    return 2 * np.maximum(np.ceil(half), 1.0).astype(np.int64)


def _cameras(problem: SfmProblem, sizes_px: np.ndarray, placed: np.ndarray) -> dict[str, OpenCVCamera]:
    cameras = {}
    for i in placed.tolist():
        w, h = (int(s) for s in sizes_px[i])
        params = (problem.focal_px[i], w / 2, h / 2, problem.k1[i], problem.k2[i])
        cameras[str(i)] = OpenCVCamera.from_params(_MODEL, params, image_size_px=(w, h), pixel_origin="corner")
    return cameras


def block_from_sfm(problem: SfmProblem, *, sigma_px: float = 1.0, name: str = "") -> Block:
    """The block of a BAL or Bundler problem (module docstring for every convention).

    Per placed camera i an image and a camera of id ``str(i)``: an ``OpenCVCamera`` of model
    RADIAL (f, cx, cy, k1, k2), its size by ``IMAGE_SIZE_RULE``; the image's centre
    ``X0 = −Rᵀ t`` and rotation (rotation vector of ``R_object_from_photo``), no priors; its
    name from Bundler's ``list.txt``. Points ``str(j)``: tie points at the file's coordinates
    (object frame "local"), with Bundler's colours. Observations: the marks ``(cx + x, cy − y)``
    px with σ ``sigma_px``. ``opencv_calibration`` is ``SFM_CALIBRATION``: a free network
    whose f, k1, k2 are all unknowns. Observations of points behind their camera are kept
    (``sfm_import_summary`` counts them).
    """
    if not (isinstance(sigma_px, (int, float)) and math.isfinite(sigma_px) and sigma_px > 0):
        raise SfmProblemError(f"sigma_px: expected a positive number of pixels, got {sigma_px!r}")
    placed = np.flatnonzero(problem.registered)
    unplaced_seen = np.flatnonzero(~problem.registered[problem.observation_camera])
    if unplaced_seen.size:
        k = int(unplaced_seen[0])
        raise SfmProblemError(f"observation {k} (point {problem.observation_point[k]}) is in camera "
                              f"{problem.observation_camera[k]}, which is not placed (registered False)")
    sizes = _image_sizes_px(problem)
    R = exp_so3(problem.rotation_vector_camera_from_world[placed])
    centres = -np.einsum("nji,nj->ni", R, problem.translation_camera_from_world[placed])
    ids = [str(i) for i in placed.tolist()]
    names = None if problem.image_names is None else [problem.image_names[i] for i in placed.tolist()]
    images = Images.build(ids, ids, centres, -problem.rotation_vector_camera_from_world[placed],
                          name=names)
    points = Points.build([str(j) for j in range(problem.point_count)], coordinates=problem.points_in_world,
                          colour_rgb=problem.colours_rgb)
    row_of_camera = np.full(problem.camera_count, -1, dtype=np.int64)
    row_of_camera[placed] = np.arange(placed.size)
    pixel = _pixel_from_xy(problem.observation_xy_px, sizes[problem.observation_camera] / 2)
    observations = Observations.build(row_of_camera[problem.observation_camera], problem.observation_point, pixel,
                                      float(sigma_px))
    return Block(cameras=_cameras(problem, sizes, placed), images=images, points=points, observations=observations,
                 rotation=rot.parameterisation(_ROTATION), name=name, opencv_calibration=SFM_CALIBRATION,
                 file_format=FileFormat(sigma_image=float(sigma_px)))


@dataclass(frozen=True)
class SfmImportSummary:
    """What the import of a BAL or Bundler problem did, for its report.

    source: "BAL" or "Bundler". images, points, observations: the counts of the block.
    unplaced_cameras: the indices of Bundler's cameras that were not placed (no image).
    observations_behind_camera: observations whose point lies behind its camera (P_z >= 0 in
    the file's frame) at the start: kept, as Ceres keeps them (BAL's model is defined there).
    image_size_rule: ``IMAGE_SIZE_RULE``.
    """

    source: str
    images: int
    points: int
    observations: int
    unplaced_cameras: tuple[int, ...]
    observations_behind_camera: int
    image_size_rule: str = IMAGE_SIZE_RULE

    def lines(self) -> tuple[str, ...]:
        """The summary in words, one line each."""
        out = [f"{self.source}: {self.images} images (one RADIAL camera each: f, k1, k2 estimated), {self.points} "
               f"points, {self.observations} observations; a free network (no control)",
               f"image size: {self.image_size_rule}"]
        if self.unplaced_cameras:
            out.append(f"cameras not placed by Bundler (no image): {listed(self.unplaced_cameras)}")
        out.append(f"observations of points behind their camera at the start: {self.observations_behind_camera} "
                   "(kept: BAL's model is defined there, and Ceres keeps them)")
        return (*out, *SFM_CONVENTIONS)


def sfm_import_summary(problem: SfmProblem, *, source: str) -> SfmImportSummary:
    """The ``SfmImportSummary`` of ``block_from_sfm(problem)``; ``source`` names the format."""
    cam, pt = problem.observation_camera, problem.observation_point
    R = exp_so3(problem.rotation_vector_camera_from_world)
    depth = np.einsum("mj,mj->m", R[cam, 2], problem.points_in_world[pt]) + problem.translation_camera_from_world[cam, 2]
    return SfmImportSummary(source, int(problem.registered.sum()), problem.point_count, problem.observation_count,
                            tuple(np.flatnonzero(~problem.registered).tolist()), int(np.count_nonzero(depth >= 0.0)))


def _sfm_camera(block: Block, camera_id: str) -> OpenCVCamera:
    """The camera ``camera_id`` if BAL and Bundler can hold it: the OpenCV form with one focal
    length and no distortion but k1, k2 (SIMPLE_PINHOLE, SIMPLE_RADIAL, RADIAL, or another
    model whose other values are 0)."""
    cam = block.cameras[camera_id]
    if not isinstance(cam, OpenCVCamera):
        raise SfmProblemError(f"camera {camera_id!r} is photogrammetric (c, x0, y0 in mm): BAL and Bundler hold cameras "
                              "in the OpenCV form with one focal length and k1, k2 only")
    other = {n: v for n, v in zip(cam.distortion.PARAMETER_NAMES, cam.distortion.coefficients.tolist())
             if n not in ("k1", "k2") and v != 0.0}
    if cam.fx_px != cam.fy_px or other:
        got = f"fx = {cam.fx_px!r}, fy = {cam.fy_px!r}" if cam.fx_px != cam.fy_px else \
            ", ".join(f"{n} = {v!r}" for n, v in other.items())
        raise SfmProblemError(f"camera {camera_id!r} ({cam.model}): BAL and Bundler hold one focal length and k1, k2 "
                              f"only, got {got}")
    return cam


def _rotation_vectors(block: Block) -> np.ndarray:
    """(N, 3) the file's ``r`` of ``R_camera_from_world = M`` of every image; from a block in
    the rotation vector (aerial zero) its parameters negated, so that a round trip is exact."""
    par = block.rotation
    if par.kind == _ROTATION and par.zero == "aerial":
        return -np.asarray(block.images.rotation_params, dtype=float)
    return np.asarray(log_so3(block.M()), dtype=float).reshape(len(block.images), 3)


def _check_exportable(block: Block) -> None:
    images, points = block.images, block.points
    no_pose = ~(np.isfinite(images.center_in_object).all(axis=1) & np.isfinite(images.rotation_params).all(axis=1))
    if no_pose.any():
        raise SfmProblemError(f"images {listed(images.id[no_pose])}: not oriented (NaN centre or rotation); BAL and "
                              "Bundler need every camera's pose")
    no_xyz = ~np.isfinite(points.coordinates).all(axis=1)
    if no_xyz.any():
        raise SfmProblemError(f"points {listed(points.id[no_xyz])}: no coordinates (NaN); BAL and Bundler need every "
                              "point's position")
    if points.is_control.any() or points.is_check.any():
        warnings.warn(f"points {listed(points.id[points.is_control | points.is_check])}: BAL and Bundler have no "
                      "control or check points; they are written as tie points", InputWarning, stacklevel=3)


def sfm_from_block(block: Block) -> SfmProblem:
    """The BAL / Bundler problem of ``block``: camera i is image row i (its camera's f, k1, k2,
    the pose ``r`` of ``M`` and ``t = −M X0``), point j is point row j, an observation the mark
    ``(u − cx, cy − v)`` from its camera's principal point, y up (the inverse of
    ``block_from_sfm``). Image names go to ``image_names`` when every image has one; colours
    to ``colours_rgb``. Refused (``SfmProblemError``, naming the ids): a camera BAL cannot
    hold (``_sfm_camera``), an image without orientation, a point without coordinates.
    Control and check points are written as tie points, with an ``InputWarning``."""
    _check_exportable(block)
    cams = {cid: _sfm_camera(block, cid) for cid in dict.fromkeys(block.images.camera.tolist())}
    per_image = [cams[c] for c in block.images.camera.tolist()]
    focal = np.array([c.fx_px for c in per_image], dtype=float).reshape(-1)
    k = np.array([c.distortion.coefficients[:2] for c in per_image], dtype=float).reshape(-1, 2)
    centre = np.array([(c.cx_px, c.cy_px) for c in per_image], dtype=float).reshape(-1, 2)
    r = _rotation_vectors(block)
    M = block.M()
    t = -np.einsum("nij,nj->ni", M, block.images.center_in_object)
    obs = block.observations
    xy = _xy_from_pixel(obs.pixel_px, centre[obs.image])
    names = block.images.name.tolist()
    return SfmProblem(rotation_vector_camera_from_world=r, translation_camera_from_world=t, focal_px=focal,
                      k1=k[:, 0], k2=k[:, 1], points_in_world=block.points.coordinates, observation_camera=obs.image,
                      observation_point=obs.point, observation_xy_px=xy, colours_rgb=block.points.colour_rgb,
                      image_names=tuple(names) if all(names) else None)


def read_bal_block(path: str | os.PathLike[str], *, sigma_px: float = 1.0) -> Block:
    """``block_from_sfm(read_bal(path))``, named after the file."""
    return block_from_sfm(read_bal(path), sigma_px=sigma_px, name=Path(path).name)


def write_bal_block(block: Block, path: str | os.PathLike[str]) -> None:
    """``write_bal(sfm_from_block(block), path)``."""
    write_bal(sfm_from_block(block), path)


def read_bundler_block(bundle_out: str | os.PathLike[str], list_txt: str | os.PathLike[str] | None = None, *,
                       sigma_px: float = 1.0) -> Block:
    """``block_from_sfm(read_bundler(bundle_out, list_txt))``, named after ``bundle_out``."""
    return block_from_sfm(read_bundler(bundle_out, list_txt), sigma_px=sigma_px, name=Path(bundle_out).name)


def write_bundler_block(block: Block, bundle_out: str | os.PathLike[str],
                        list_txt: str | os.PathLike[str] | None = None) -> None:
    """``write_bundler(sfm_from_block(block), bundle_out, list_txt)``; with ``list_txt`` every
    image needs a name."""
    write_bundler(sfm_from_block(block), bundle_out, list_txt)
