"""Interior orientation: principal distance, principal point, pixel grid and lens distortion.

Numpy only, vectorised over ``(N, 2)`` arrays of image points; no gtsam.

Coordinates (README, Conventions)
---------------------------------
photo coordinates ``(x, y)``, mm
    Origin at the centre of the image format, x to the right, y up, on the positive image.
    The principal point ``(x0, y0)`` is given in this system. With the photo frame
    (z towards the viewer, the camera looks along -z) an image point is the vector
    ``(x - x0, y - y0, -c)``, c the principal distance.
pixel coordinates ``(u, v)``, px
    u to the right, v down, origin ``pixel_origin``, always explicit: ``"corner"`` (the
    default; DBAT, PhotoModeler, COLMAP) or ``"center"`` (OpenCV).
normalised camera coordinates ``(xn, yn)``, dimensionless
    ``(Xc / Zc, Yc / Zc)`` in the computer-vision camera frame (x right, y down, z forward),
    reached from the photo frame by ``ba.conventions.frames.R_CAMERA_FROM_PHOTO``, and nowhere else.

The package, one idea per module:

``pixels``       pixel <-> photo coordinates with an explicit origin; DBAT's principal point
``distortion``   the two distortion forms, ``PhotogrammetricDistortion`` (a correction of
                 measured mm) and ``OpenCVDistortion`` (a distortion of ideal normalised
                 coordinates), which go in opposite directions
``inversion``    the Newton inverse both forms share, and ``DistortionInversionError``
``models``       ``InteriorOrientation`` and ``OpenCVCamera``
``opencv_models`` the parameter sets of the OpenCV form by COLMAP's model names
``conversion``   one form from the other by a least-squares fit (``DistortionFit``)
"""

from __future__ import annotations

from ba.conventions.frames import R_CAMERA_FROM_PHOTO, camera_from_photo, photo_from_camera
from ba.geometry.camera.conversion import (
    DistortionFit,
    ideal_rays_on_grid,
    interior_orientation_from_opencv_camera,
    lstsq_scaled,
    normalised_from_ideal,
    opencv_camera_from_interior_orientation,
    pinhole_interior_orientation,
)
from ba.geometry.camera.distortion import CorrectionJacobians, OpenCVDistortion, PhotogrammetricDistortion
from ba.geometry.camera.inversion import DistortionInversionError
from ba.geometry.camera.models import InteriorOrientation, OpenCVCamera
from ba.geometry.camera.opencv_models import INTRINSICS, OPENCV_MODELS, model_parameters
from ba.geometry.camera.pixels import (
    PIXEL_ORIGINS,
    dbat_from_principal_point,
    photo_from_pixel,
    pixel_from_photo,
    principal_point_from_dbat,
)

#: a camera of a block: the photogrammetric interior orientation or the OpenCV form
Camera = InteriorOrientation | OpenCVCamera

__all__ = [
    "PIXEL_ORIGINS",
    "R_CAMERA_FROM_PHOTO",
    "DistortionInversionError",
    "PhotogrammetricDistortion",
    "CorrectionJacobians",
    "OpenCVDistortion",
    "InteriorOrientation",
    "OpenCVCamera",
    "Camera",
    "OPENCV_MODELS",
    "INTRINSICS",
    "model_parameters",
    "DistortionFit",
    "camera_from_photo",
    "photo_from_camera",
    "photo_from_pixel",
    "pixel_from_photo",
    "principal_point_from_dbat",
    "dbat_from_principal_point",
    "opencv_camera_from_interior_orientation",
    "interior_orientation_from_opencv_camera",
    "pinhole_interior_orientation",
    "normalised_from_ideal",
    "ideal_rays_on_grid",
    "lstsq_scaled",
]
