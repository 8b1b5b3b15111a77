"""The COLMAP boundary: a ``ba`` block as a ``pycolmap.Reconstruction``, COLMAP's bundle
adjuster on it, and the adjusted poses and points back in ``ba``'s conventions.

This is the one place where ``ba`` meets COLMAP's conventions (README, Conventions):

* **Cameras.** A photogrammetric camera (principal distance c and principal point (x0, y0)
  in mm, photo frame y up, format centre) becomes a COLMAP ``PINHOLE`` camera
  ``(fx, fy, cx, cy)`` in pixels: ``fx = c / pixel_width``, ``fy = c / pixel_height``,
  ``cx = width / 2 + x0 / pixel_width``, ``cy = height / 2 - y0 / pixel_height`` (y flips
  between the photo frame and the pixel rows). Distortion is not converted: a camera with
  any non-zero photogrammetric distortion parameter is refused (``ColmapConversionError``);
  the self-calibrating boundary fits COLMAP's ``OPENCV`` or ``RADIAL`` model instead (the
  speed reference of ``ba``'s self-calibration, a different distortion model).
* **Pixels.** COLMAP puts the centre of the first pixel at (0.5, 0.5), i.e. the origin at
  the outer corner of the first pixel, u right and v down: the same as ``ba``'s pixel
  convention (corner origin), so observations pass unchanged, without a half-pixel shift.
* **Poses.** COLMAP's ``cam_from_world`` maps object (world) coordinates to its camera frame
  (x right, y down, z forward): ``X_cam = R X + t`` with ``R = R_camera_from_object``. See
  ``cam_from_world`` for the conversion from ``ba``'s ``M = R_photo_from_object`` and X0.
* **Ids.** See ``reconstruction``: camera k is COLMAP camera ``k + 1``, image row i COLMAP
  image ``i + 1``, point row j COLMAP point3D ``j + 1`` (the benchmark's boundary;
  ``model_io`` keeps COLMAP's ids as the block's).

The modules: ``model_io`` (any COLMAP sparse model read into a block and a block written as
one: ``read_colmap``, ``write_colmap``; the six OpenCV-form camera models, ids and names kept),
``cameras`` (camera models and poses), ``reconstruction`` (the benchmark's block as a
reconstruction and back), ``solve`` (COLMAP's adjuster, its options, datum and report).
"""

from __future__ import annotations

from ba.block.io.colmap.cameras import (
    COLMAP_CAMERA_MODEL,
    COLMAP_DISTORTION_MODELS,
    ColmapConversionError,
    cam_from_world,
    colmap_camera_fit,
    opencv_camera_from_colmap_params,
    pinhole_params,
)
from ba.block.io.colmap.model_io import (
    COLMAP_MODEL_FILES,
    COLMAP_ROTATION,
    ColmapModelError,
    block_from_colmap_reconstruction,
    colmap_reconstruction_from_block,
    read_colmap,
    write_colmap,
)
from ba.block.io.colmap.reconstruction import (
    ColmapArrays,
    ColmapModel,
    arrays_from_model,
    arrays_from_reconstruction,
    block_from_reconstruction,
    distorted_reconstruction_from_block,
    model_reprojection_rms_px,
    reconstruction_from_block,
)
from ba.block.io.colmap.solve import (
    ColmapGauge,
    ColmapSolve,
    block_datum_rows,
    bundle_adjust,
    bundle_adjust_self_calibrating,
    bundle_adjustment_options,
    self_calibrating_options,
)

__all__ = [
    "read_colmap",
    "write_colmap",
    "block_from_colmap_reconstruction",
    "colmap_reconstruction_from_block",
    "ColmapModelError",
    "COLMAP_ROTATION",
    "COLMAP_MODEL_FILES",
    "COLMAP_CAMERA_MODEL",
    "ColmapConversionError",
    "ColmapModel",
    "ColmapArrays",
    "ColmapSolve",
    "pinhole_params",
    "cam_from_world",
    "reconstruction_from_block",
    "arrays_from_reconstruction",
    "block_from_reconstruction",
    "bundle_adjustment_options",
    "bundle_adjust",
    "COLMAP_DISTORTION_MODELS",
    "colmap_camera_fit",
    "opencv_camera_from_colmap_params",
    "distorted_reconstruction_from_block",
    "arrays_from_model",
    "model_reprojection_rms_px",
    "block_datum_rows",
    "self_calibrating_options",
    "ColmapGauge",
    "bundle_adjust_self_calibrating",
]
