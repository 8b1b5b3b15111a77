"""The photogrammetric block in memory: cameras, images, object points, observations.

Few things (a camera, the block's conventions) are frozen dataclasses; many things (images,
points, observations) are structures of arrays with id columns beside them, never a Python
object per observation. The sensor tables (IMU, GNSS, mounting) are in ``ba.block.sensors``
and importable from here. Internal conventions (README, Conventions):

* angles in radians; the exterior orientation of an image is its projection centre
  ``center_in_object`` (X0, Y0, Z0 in metres) and its rotation, held as the parameters of the
  block's ``rotation`` parameterisation (``Block.rotation``, counted from its zero attitude),
  so that the values of a file come back unchanged; ``Images.M(rotation)`` gives
  ``M = R_photo_from_object``;
* image observations in pixels, u right and v down, origin at the outer corner of the first
  pixel, with their σ in pixels;
* an unknown value (an approximate coordinate not given, a σ that does not apply) is NaN.

Numpy only; the file format is in ``ba.block.io.blockfile``. Every error here is a
``BlockError`` (an ``InputError``, so a ``ValueError``) that names the array or the ids.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ba.block.arrays import BlockError, duplicate_ids, float_column, id_column, index_of, set_fields
from ba.block.sensors import IMU_FRAMES, LEVER_ARM_FRAMES, NAVIGATION_ANGLES, STRIP_MODELS, GnssPositions, ImuAttitudes, Mountings
from ba.conventions import rotation as rot
from ba.conventions.units import ANGLE_UNITS
from ba.geometry.camera import (
    INTRINSICS,
    Camera,
    InteriorOrientation,
    OpenCVCamera,
    pinhole_interior_orientation,
)
from ba.geometry.camera.opencv_models import parameters_of_models
from ba.geometry.projection import corrected_marks_px

__all__ = [
    "BlockError",
    "ROLES",
    "Images",
    "Points",
    "Observations",
    "ImuAttitudes",
    "GnssPositions",
    "Mountings",
    "IMU_FRAMES",
    "AXIS_DIRECTIONS",
    "CALIBRATION_PARAMETERS",
    "OPENCV_CALIBRATION_PARAMETERS",
    "NAVIGATION_ANGLES",
    "STRIP_MODELS",
    "LEVER_ARM_FRAMES",
    "Block",
    "FileFormat",
    "control_kind",
]

#: Point roles. A control point's surveyed coordinates are observations (weighted, or fixed
#: where σ = 0, per component; a component with no σ is not controlled); a check point's are
#: kept apart and compared with its adjusted coordinates; a tie point has none.
ROLES = ("tie", "control", "check")


@dataclass(frozen=True, eq=False)
class Images:
    """Images: ``id`` (N,) str; ``camera`` (N,) str, the id of each image's camera;
    ``center_in_object`` (N, 3) m, X0 (NaN where not known); ``rotation_params`` (N, k), the
    parameters of the block's rotation parameterisation, angles in radians (NaN where not
    known); ``sigma_center`` (N, 3) m and ``sigma_rotation`` (N, k) (radians for angles), the
    a-priori σ of the exterior orientation, per component (0: fixed; NaN: no prior);
    ``name`` (N,) str, e.g. the image file name (may be empty)."""

    id: np.ndarray
    camera: np.ndarray
    center_in_object: np.ndarray
    rotation_params: np.ndarray
    sigma_center: np.ndarray
    sigma_rotation: np.ndarray
    name: np.ndarray

    @classmethod
    def build(cls, id: Iterable[Any], camera: Iterable[Any], center_in_object: ArrayLike | None = None,
              rotation_params: ArrayLike | None = None, *, k: int = 3, sigma_center: ArrayLike | None = None,
              sigma_rotation: ArrayLike | None = None, name: Iterable[Any] | None = None) -> Images:
        """Images from ids and arrays (copied); ``k`` is the size of the rotation parameterisation."""
        ids = id_column("images.id", id)
        n = len(ids)
        cam = id_column("images.camera", camera)
        if len(cam) != n:
            raise BlockError(f"images.camera: expected {n} camera ids, got {len(cam)}")
        names = np.array([""] * n, dtype=object) if name is None else id_column("images.name", name)
        if len(names) != n:
            raise BlockError(f"images.name: expected {n} names, got {len(names)}")
        return cls(
            ids,
            cam,
            float_column("images.center_in_object", center_in_object, 3, n),
            float_column("images.rotation_params", rotation_params, k, n),
            float_column("images.sigma_center", sigma_center, 3, n),
            float_column("images.sigma_rotation", sigma_rotation, k, n),
            names,
        )

    def __len__(self) -> int:
        return len(self.id)

    def M(self, rotation: rot.Parameterisation) -> np.ndarray:
        """(N, 3, 3) ``M = R_photo_from_object`` of every image (NaN rows where not known)."""
        out = np.full((len(self), 3, 3), np.nan)
        known = np.all(np.isfinite(self.rotation_params), axis=1)
        if np.any(known):
            out[known] = rot.to_matrix(self.rotation_params[known], rotation)
        return out


@dataclass(frozen=True, eq=False)
class Points:
    """Object points: ``id`` (N,) str; ``role`` (N,) str, one of ``ROLES``; ``coordinates``
    (N, 3) m in the object frame (surveyed for control and check points, approximate or NaN
    for tie points); ``sigma`` (N, 3) m of the surveyed coordinates (0: fixed; NaN: that
    component is not controlled); ``label`` (N,) str, free text; ``colour_rgb`` (N, 3) uint8,
    the colour of each point (red, green, blue, 0-255) where the source has one (COLMAP,
    Bundler, PLY), else None. ``is_control``, ``is_check`` (N,) bool: the control and the check
    points (from ``role``, when the points are made: the checks ask for them again and again)."""

    id: np.ndarray
    role: np.ndarray
    coordinates: np.ndarray
    sigma: np.ndarray
    label: np.ndarray
    colour_rgb: np.ndarray | None = None
    is_control: np.ndarray = field(init=False, repr=False)
    is_check: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_fields(self, is_control=np.asarray(self.role == "control"), is_check=np.asarray(self.role == "check"))

    @classmethod
    def build(cls, id: Iterable[Any], role: Iterable[Any] | None = None, coordinates: ArrayLike | None = None,
              sigma: ArrayLike | None = None, label: Iterable[Any] | None = None,
              colour_rgb: ArrayLike | None = None) -> Points:
        """Points from ids and arrays (copied); every point a tie point where ``role`` is None;
        ``colour_rgb`` (N, 3) integers 0-255, or None."""
        ids = id_column("points.id", id)
        n = len(ids)
        roles = np.array(["tie"] * n, dtype=object) if role is None else id_column("points.role", role)
        if len(roles) != n:
            raise BlockError(f"points.role: expected {n} roles, got {len(roles)}")
        bad = [r for r in roles if r not in ROLES]
        if bad:
            raise BlockError(f"points.role: {bad[0]!r} is not one of {', '.join(ROLES)}")
        labels = np.array([""] * n, dtype=object) if label is None else id_column("points.label", label)
        return cls(ids, roles, float_column("points.coordinates", coordinates, 3, n), float_column("points.sigma", sigma, 3, n),
                   labels, _colours(colour_rgb, n))

    def __len__(self) -> int:
        return len(self.id)



def _colours(colour_rgb: ArrayLike | None, n: int) -> np.ndarray | None:
    """(n, 3) uint8 colours from integers 0-255 (None stays None)."""
    if colour_rgb is None:
        return None
    c = np.asarray(colour_rgb)
    if c.shape != (n, 3) or c.dtype.kind not in "iu" or (c.size and (c.min() < 0 or c.max() > 255)):
        raise BlockError(f"points.colour_rgb: expected ({n}, 3) integers 0-255 (red, green, blue), got shape {c.shape} "
                         f"of {c.dtype}")
    return c.astype(np.uint8)


def control_kind(sigma_row: ArrayLike) -> str:
    """What a control point's σ (3,) says: ``full``, ``planimetric``, ``height``, ``fixed``,
    ``partly fixed`` or ``none`` (no component controlled)."""
    s = np.asarray(sigma_row, dtype=float)
    given = np.isfinite(s)
    if not given.any():
        return "none"
    if given.all() and np.all(s == 0):
        return "fixed"
    if np.any(s[given] == 0):
        return "partly fixed"
    if given.all():
        return "full"
    if given[0] and given[1] and not given[2]:
        return "planimetric"
    if given[2] and not given[0] and not given[1]:
        return "height"
    return "partial"


@dataclass(frozen=True, eq=False)
class Observations:
    """Image observations: ``image`` (N,) and ``point`` (N,) int, rows of ``Block.images`` and
    ``Block.points``; ``pixel_px`` (N, 2), (u, v) in pixels, corner origin; ``sigma_px`` (N,)."""

    image: np.ndarray
    point: np.ndarray
    pixel_px: np.ndarray
    sigma_px: np.ndarray

    @classmethod
    def build(cls, image: ArrayLike, point: ArrayLike, pixel_px: ArrayLike, sigma_px: ArrayLike) -> Observations:
        """Observations from rows and arrays (copied); ``sigma_px`` a scalar or (N,)."""
        img = np.array(image, dtype=np.int64).reshape(-1)
        pt = np.array(point, dtype=np.int64).reshape(-1)
        n = len(img)
        if len(pt) != n:
            raise BlockError(f"observations.point: expected {n} point rows like observations.image, got {len(pt)}")
        sig = np.broadcast_to(np.asarray(sigma_px, dtype=float), (n,)).copy()
        return cls(img, pt, float_column("observations.pixel_px", pixel_px, 2, n), sig)

    def __len__(self) -> int:
        return len(self.image)


#: The interior orientation parameters a self-calibration can estimate, by their short
#: names (``[calibration] estimate`` of the block, ``AdjustOptions.calibrate``), with the
#: field of ``InteriorOrientation`` / ``PhotogrammetricDistortion`` each is and its unit.
CALIBRATION_PARAMETERS = {
    "c": ("principal_distance_mm", "mm"),
    "x0": ("x0_mm", "mm"),
    "y0": ("y0_mm", "mm"),
    "k1": ("k1_per_mm2", "mm^-2"),
    "k2": ("k2_per_mm4", "mm^-4"),
    "k3": ("k3_per_mm6", "mm^-6"),
    "p1": ("p1_per_mm", "mm^-1"),
    "p2": ("p2_per_mm", "mm^-1"),
    "as": ("aspect_offset", "1"),
    "sk": ("skew", "1"),
}

#: The parameters of cameras in the OpenCV form a self-calibration can estimate
#: (``[calibration] estimate`` of a block in the OpenCV form, ``Block.opencv_calibration``): the parameters of COLMAP's
#: models (``ba.geometry.camera.OPENCV_MODELS``; ``f`` of the models with one focal length,
#: fx and fy of the others), px for f ... cy, dimensionless for the distortion. A name applies
#: to every camera in the OpenCV form whose model has it.
OPENCV_CALIBRATION_PARAMETERS = ("f",) + INTRINSICS

#: The axis names of ``[object_frame] axes`` and their directions in east-north-up.
AXIS_DIRECTIONS = {
    "east": (1, 0, 0), "west": (-1, 0, 0), "north": (0, 1, 0), "south": (0, -1, 0),
    "up": (0, 0, 1), "down": (0, 0, -1),
}

@dataclass(frozen=True)
class FileFormat:
    """How a block is written: what the manifest's ``[conventions]`` and ``[defaults]`` say.

    angle_unit: unit of the angle columns (``rad``, ``deg``, ``gon``).
    image_coordinates: ``pixel`` (columns ``x_px, y_px, sigma_px``) or ``photo``
        (``x_mm, y_mm, sigma_mm``: photo coordinates, format centre, x right, y up).
    pixel_origin: ``corner`` (the outer corner of the first pixel; its centre is at
        (0.5, 0.5)) or ``center`` (the centre of the first pixel is (0, 0), as in OpenCV).
    sigma_image: default σ of an image observation in the unit of the image coordinates.
    axes: the object frame's axes, e.g. ("east", "north", "up"), or () if not stated.
    """

    angle_unit: str = "deg"
    image_coordinates: str = "pixel"
    pixel_origin: str = "corner"
    sigma_image: float = 1.0
    axes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.angle_unit not in ANGLE_UNITS:
            raise BlockError(f"angle_unit: expected one of {', '.join(ANGLE_UNITS)}, got {self.angle_unit!r}")
        if self.image_coordinates not in ("pixel", "photo"):
            raise BlockError(f"image_coordinates: expected 'pixel' or 'photo', got {self.image_coordinates!r}")
        if self.pixel_origin not in ("corner", "center"):
            raise BlockError(f"pixel_origin: expected 'corner' or 'center', got {self.pixel_origin!r}")
        if not (self.sigma_image > 0 and math.isfinite(self.sigma_image)):
            raise BlockError(f"sigma_image: expected a positive number, got {self.sigma_image!r}")


@dataclass(frozen=True, eq=False)
class Block:
    """A photogrammetric block.

    cameras: camera id -> ``InteriorOrientation`` (photo coordinates in mm, photogrammetric
        distortion form) or ``OpenCVCamera`` (pixels, the corner origin, OpenCV's distortion
        of the ideal point: COLMAP's, BAL's and Bundler's cameras, held as they are).
    rotation: the parameterisation of ``images.rotation_params`` (sequence and zero attitude).
    object_frame: the name of the object frame (free text: "local", "EPSG:2154", ...).
    """

    cameras: Mapping[str, Camera]
    images: Images
    points: Points
    observations: Observations
    rotation: rot.Parameterisation = field(default_factory=lambda: rot.parameterisation("omega-phi-kappa"))
    object_frame: str = "local"
    name: str = ""
    imu: ImuAttitudes | None = None
    gnss: GnssPositions | None = None
    mounting: Mountings | None = None
    #: the interior orientation parameters estimated for every camera (short names of
    #: ``CALIBRATION_PARAMETERS``, in that order); () for none
    calibration: tuple[str, ...] = ()
    #: camera id -> (10,) a-priori σ of the parameters of ``CALIBRATION_PARAMETERS`` in their
    #: units (NaN: none, so an estimated parameter is free; 0: fixed; > 0: weighted); cameras
    #: not in it have none
    camera_sigma: dict[str, np.ndarray] = field(default_factory=dict)
    file_format: FileFormat = field(default_factory=FileFormat)
    #: the parameters of the cameras in the OpenCV form estimated (names of
    #: ``OPENCV_CALIBRATION_PARAMETERS``, in that order); () for none
    opencv_calibration: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        errors = self.problems()
        if errors:
            more = f" (and {len(errors) - 5} more)" if len(errors) > 5 else ""
            raise BlockError("inconsistent block: " + "; ".join(errors[:5]) + more)

    def _table_problems(self) -> list[str]:
        """The types and shapes of the tables, for tables made without their ``build`` (which
        checks them): the other checks need them right."""
        tables = (("images", Images), ("points", Points), ("observations", Observations))
        out = [f"{name}: expected {kind.__name__}, got {type(getattr(self, name)).__name__}"
               for name, kind in tables if not isinstance(getattr(self, name), kind)]
        out += [f"camera {cid!r}: expected an InteriorOrientation or an OpenCVCamera, got {type(cam).__name__}"
                for cid, cam in self.cameras.items() if not isinstance(cam, (InteriorOrientation, OpenCVCamera))]
        out += [f"camera {cid!r}: an OpenCVCamera of a block has the block's pixel origin 'corner', got "
                f"{cam.pixel_origin!r} (use with_pixel_origin('corner'))"
                for cid, cam in self.cameras.items() if isinstance(cam, OpenCVCamera) and cam.pixel_origin != "corner"]
        if out:
            return out
        n_img, n_pt, n_obs = len(self.images.id), len(self.points.id), len(self.observations.image)
        # the rotation's width is checked by problems(), whose message names the parameterisation
        k = np.shape(self.images.rotation_params)[-1] if np.ndim(self.images.rotation_params) == 2 else self.rotation.size
        expected = {"images.center_in_object": (n_img, 3), "images.rotation_params": (n_img, k),
                    "images.sigma_center": (n_img, 3), "images.sigma_rotation": (n_img, k),
                    "points.coordinates": (n_pt, 3), "points.sigma": (n_pt, 3), "observations.image": (n_obs,),
                    "observations.point": (n_obs,), "observations.pixel_px": (n_obs, 2), "observations.sigma_px": (n_obs,)}
        for name, shape in expected.items():
            table, column = name.split(".")
            value = getattr(getattr(self, table), column)
            kinds = "iu" if column in ("image", "point") else "fiu"
            if not isinstance(value, np.ndarray) or value.shape != shape or value.dtype.kind not in kinds:
                got = f"shape {value.shape} of {value.dtype}" if isinstance(value, np.ndarray) else type(value).__name__
                out.append(f"{name}: expected {'an integer' if kinds == 'iu' else 'a numeric'} array of shape {shape}, "
                           f"got {got}")
        return out

    def problems(self) -> list[str]:
        """Consistency of the arrays with each other (the file reader reports with lines)."""
        out: list[str] = self._table_problems()
        if out:
            return out  # the checks below need the tables' types and shapes
        for what, ids in (("image", self.images.id), ("point", self.points.id)):
            dup = duplicate_ids(ids)
            if dup:
                out.append(f"duplicate {what} id {dup[0]!r}")
        unknown = sorted({c for c in self.images.camera if c not in self.cameras})
        if unknown:
            out.append(f"image camera {unknown[0]!r} is not among the cameras ({', '.join(self.cameras)})")
        k = self.rotation.size
        if self.images.rotation_params.shape[1] != k:
            out.append(f"images have {self.images.rotation_params.shape[1]} rotation parameters, {self.rotation.name} has {k}")
        obs = self.observations
        for name, rows, size in (("image", obs.image, len(self.images)), ("point", obs.point, len(self.points))):
            if len(rows) and (rows.min() < 0 or rows.max() >= size):
                out.append(f"observation {name} rows outside 0..{size - 1}")
        tables: tuple[tuple[str, ImuAttitudes | GnssPositions | None], ...] = (("IMU attitude", self.imu),
                                                                              ("GNSS position", self.gnss))
        for what, table in tables:
            if table is not None and len(table.image):
                rows = np.asarray(table.image)
                if rows.min() < 0 or rows.max() >= len(self.images):
                    out.append(f"{what} image rows outside 0..{len(self.images) - 1}")
                elif len(np.unique(rows)) != len(rows):
                    out.append(f"an image has two {what}s")
        bad = [n for n in self.calibration if n not in CALIBRATION_PARAMETERS]
        if bad:
            out.append(f"calibration parameter {bad[0]!r} is not one of {', '.join(CALIBRATION_PARAMETERS)}")
        out += self._opencv_calibration_problems()
        for cid, s in self.camera_sigma.items():
            if cid not in self.cameras:
                out.append(f"camera_sigma camera {cid!r} is not among the cameras")
            elif np.shape(s) != (len(CALIBRATION_PARAMETERS),):
                out.append(f"camera_sigma of camera {cid!r}: expected {len(CALIBRATION_PARAMETERS)} values")
        if self.mounting is not None:
            unknown = [c for c in self.mounting.camera if c not in self.cameras]
            if unknown:
                out.append(f"mounting camera {unknown[0]!r} is not among the cameras ({', '.join(self.cameras)})")
            dup = duplicate_ids(self.mounting.camera)
            if dup:
                out.append(f"camera {dup[0]!r} has two mountings")
        return out

    def _opencv_calibration_problems(self) -> list[str]:
        """Every name of ``opencv_calibration`` known and a parameter of some camera's model."""
        models = {cam.model for cam in self.cameras.values() if isinstance(cam, OpenCVCamera)}
        had = self.opencv_parameters()
        out = []
        for n in self.opencv_calibration:
            if n not in OPENCV_CALIBRATION_PARAMETERS:
                out.append(f"OpenCV calibration parameter {n!r} is not one of {', '.join(OPENCV_CALIBRATION_PARAMETERS)}")
            elif n not in had:
                out.append(f"OpenCV calibration parameter {n!r} is a parameter of no camera's model "
                           f"({', '.join(sorted(models)) or 'no camera in the OpenCV form'})")
        return out

    def interior_orientation(self, camera_id: str, *, needed_by: str) -> InteriorOrientation:
        """Camera ``camera_id`` in the photogrammetric form, for what only takes that form
        (``needed_by``, in words); a camera in the OpenCV form is refused by id."""
        cam = self.cameras[camera_id]
        if not isinstance(cam, InteriorOrientation):
            raise BlockError(f"camera {camera_id!r} is in the OpenCV form ({cam.model}): {needed_by} takes "
                             "photogrammetric cameras (c, x0, y0 in mm and a pixel size) only")
        return cam

    def pinhole_form(self) -> Block:
        """The block with every camera in the OpenCV form replaced by the photogrammetric
        interior orientation of its pinhole (``pinhole_interior_orientation``) and its marks
        freed of its distortion: the same rays, for what works in photo coordinates (the
        start values and their checks). Without such cameras, the block itself."""
        opencv = self.opencv_cameras()
        if not opencv:
            return self
        cameras = {cid: (pinhole_interior_orientation(cam) if isinstance(cam, OpenCVCamera) else cam)
                   for cid, cam in self.cameras.items()}
        obs = self.observations
        pixel = obs.pixel_px.copy()
        camera_of_mark = self.images.camera[obs.image]
        for cid, cam in opencv.items():
            sel = camera_of_mark == cid
            if np.any(sel):
                pixel[sel] = corrected_marks_px(cam, obs.pixel_px[sel])
        return replace(self, cameras=cameras, observations=replace(obs, pixel_px=pixel), opencv_calibration=())

    def opencv_parameters(self) -> tuple[str, ...]:
        """Every parameter of the models of the cameras in the OpenCV form (what a
        self-calibration of "all" of them estimates), in ``OPENCV_CALIBRATION_PARAMETERS``' order."""
        return parameters_of_models(cam.model for cam in self.cameras.values() if isinstance(cam, OpenCVCamera))

    def opencv_cameras(self) -> dict[str, OpenCVCamera]:
        """The cameras in the OpenCV form, by id."""
        return {cid: cam for cid, cam in self.cameras.items() if isinstance(cam, OpenCVCamera)}

    def replace(self, **changes: Any) -> Block:
        """A copy with some fields replaced (dataclasses.replace)."""
        return replace(self, **changes)

    # -- lookups ------------------------------------------------------------------------

    def image_index(self) -> dict[str, int]:
        """Image id -> row."""
        return index_of(self.images.id)

    def point_index(self) -> dict[str, int]:
        """Point id -> row."""
        return index_of(self.points.id)

    def camera_rows(self) -> np.ndarray:
        """(N_images,) int64: the row of each image's camera in ``tuple(self.cameras)``."""
        rows = index_of(self.cameras)
        return np.array([rows[c] for c in self.images.camera], dtype=np.int64).reshape(-1)

    def M(self) -> np.ndarray:
        """(N_images, 3, 3) ``M = R_photo_from_object`` of every image."""
        return self.images.M(self.rotation)

    def with_rotations(self, M: ArrayLike, rotation: rot.Parameterisation | str | None = None) -> Block:
        """A copy whose images have the rotations ``M`` (N, 3, 3), stored in ``rotation``."""
        par = rot.parameterisation(rotation) if rotation is not None else self.rotation
        params = rot.from_matrix(np.asarray(M, dtype=float), par, warn=False)
        images = replace(self.images, rotation_params=np.asarray(params, dtype=float).reshape(len(self.images), par.size),
                         sigma_rotation=np.full((len(self.images), par.size), np.nan))
        return replace(self, images=images, rotation=par)

    # -- statistics used by `ba validate` and the adjustment's checks ---------------------

    def rays_per_point(self) -> np.ndarray:
        """(N_points,) int: how many image observations each point has."""
        return np.bincount(self.observations.point, minlength=len(self.points))

    def points_per_image(self) -> np.ndarray:
        """(N_images,) int: how many image observations each image has."""
        return np.bincount(self.observations.image, minlength=len(self.images))
