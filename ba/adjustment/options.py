"""How to adjust a block: ``AdjustOptions``, one frozen value checked when it is made."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ba.adjustment.errors import OptionError, OptionTypeError
from ba.block.model import CALIBRATION_PARAMETERS, OPENCV_CALIBRATION_PARAMETERS, Block
from ba.conventions import rotation as rot
from ba.conventions.rotation.sequences import ZERO_ATTITUDES
from ba.conventions.units import check_unit
from ba.geometry.camera import InteriorOrientation

__all__ = [
    "ROTATION_CHOICES",
    "DATUM_CHOICES",
    "ROBUST_CHOICES",
    "COVARIANCE_CHOICES",
    "SOLVER_CHOICES",
    "AdjustOptions",
    "options_with",
]

ROTATION_CHOICES = ("manifold", *rot.PARAMETERISATION_NAMES)
DATUM_CHOICES = ("control", "minimal", "inner")
ROBUST_CHOICES = ("none", "huber", "cauchy")
COVARIANCE_CHOICES = ("full", "points", "images", "none")
SOLVER_CHOICES = ("bulk", "gtsam")
MOUNTING_CHOICES = ("block", "free", "fixed")
STRIP_CHOICES = ("none", "shift", "shift-drift")  # or None: the block's
CAMERA_MODEL_CHOICES = ("photogrammetric", "opencv")


def _choice(name: str, value, choices) -> None:
    if value not in choices:
        shown = ", ".join(repr(c) if c is not None else "None" for c in choices)
        raise OptionError(f"{name}: expected one of {shown}, got {value!r}")


#: the type each field takes (besides its choices and bounds, below): "text", "text or None",
#: "flag" (True or False), "whole" (an int), "number" (a finite real)
_KINDS = {"flag": ("progress", "kernels", "imu", "gnss", "condition_number", "robust_start", "snooping"),
          "whole": ("max_iterations",),
          "number": ("robust_threshold", "tolerance", "singular_threshold_gon", "alpha0", "beta0", "weak_angle_deg"),
          "text": ("rotation", "unit", "datum", "robust", "covariance", "solver", "linear_solver", "boresight",
                   "lever_arm", "camera_model"),
          "text or None": ("zero", "report_rotation", "strip_unknowns", "boresight_rotation")}


def _check_types(options: AdjustOptions) -> None:
    """Every field of the type it takes, or ``OptionTypeError`` naming it."""
    def refuse(name: str, what: str, value) -> None:
        raise OptionTypeError(f"{name}: expected {what}, got {value!r} ({type(value).__name__})")

    for name in _KINDS["flag"]:
        if not isinstance(getattr(options, name), bool):
            refuse(name, "True or False", getattr(options, name))
    for name in _KINDS["whole"]:
        value = getattr(options, name)
        if isinstance(value, bool) or not isinstance(value, int):
            refuse(name, "a whole number", value)
    for name in _KINDS["number"]:
        value = getattr(options, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            refuse(name, "a finite number", value)
    for name in _KINDS["text"]:
        if not isinstance(getattr(options, name), str):
            refuse(name, "a text", getattr(options, name))
    for name in _KINDS["text or None"]:
        value = getattr(options, name)
        if value is not None and not isinstance(value, str):
            refuse(name, "a text or None", value)
    if options.snooping_max is not None and (isinstance(options.snooping_max, bool) or
                                             not isinstance(options.snooping_max, int)):
        refuse("snooping_max", "a whole number or None", options.snooping_max)
    if options.calibrate is not None and not isinstance(options.calibrate, (str, tuple, list)):
        refuse("calibrate", "'none', 'all', 'c,x0,...' or a tuple of names", options.calibrate)


@dataclass(frozen=True)
class AdjustOptions:
    """How to adjust.

    rotation: ``manifold`` (a rotation increment on SO(3), singularity free) or any
        parameterisation of ``ba.rotation`` (a sequence, ``rodrigues``, ``quaternion``,
        ``rotation-vector``): the unknowns of the image rotations.
    zero: zero attitude of the parameterisation (``aerial``, ``terrestrial``; None: aerial).
    unit: unit of the reported angles.
    report_rotation: the parameterisation in which a manifold run reports its angles (None:
        the block's own, from its manifest).
    datum: ``control`` (control points), ``minimal`` (a free network: the first image's
        exterior orientation and the largest coordinate offset of another image from it fixed,
        DBAT's "depend" datum) or ``inner`` (a free network whose datum is the inner
        constraints of the projection centres: their approximate centroid, orientation and
        scale are kept; solved with minimal constraints and S-transformed). In a free network
        the control points are adjusted as tie points.
    robust: ``none``, ``huber`` or ``cauchy`` on the image observations, with
        ``robust_threshold`` in units of the observation's σ.
    robust_start: with ``robust`` ``none``, where the start holds gross marks (beyond 50 σ
        and 10 times the median), a few iterations with Cauchy's loss before the
        least-squares ones, and the marks they leave far off named as suspect
        (``ba.adjustment.robust_start``); False: least squares from the start.
    snooping: Baarda's data snooping after the adjustment (``ba.adjustment.snooping``): the mark
        of largest 2-D test value above its critical value at ``alpha0`` removed and the block
        readjusted, until none is above it or ``snooping_max`` marks are removed (None: 1 %
        of the marks); ``alpha0``, ``beta0``: the level of the tests of the observations and
        the power of their minimal detectable blunders (0.001, 0.80).
    weak_angle_deg: a point whose rays are at most this far apart (as lines) is named as weakly
        intersected (5°).
    max_iterations, tolerance: the iteration stops when the step changes χ² by less than
        ``tolerance`` times the redundancy (so the step is a tiny fraction of σ), or the
        cost no longer decreases.
    singular_threshold_gon: an image within this distance of the singularity of the
        chosen parameterisation is a rank defect.
    covariance: what is computed: ``points`` (the σ and correlations of every image, extra
        unknown and point), ``full`` (that, and the joint covariance of all image and extra
        unknowns kept in the result), ``images`` (the images and extra unknowns only: no
        points) or ``none``.
    progress: print the iteration log (cost, step, λ) as the run goes.
    solver: ``bulk`` (the image observations linearised over arrays, the points eliminated by
        a Schur complement, the images' system by Cholesky: ``ba.adjustment.backends.bulk``)
        or ``gtsam`` (gtsam's linearisation and elimination of the same factor graph; the
        reference).
    kernels: the bulk solver uses its compiled kernels where numba is installed
        (``pip install ba[fast]``); False: the vectorised numpy code.
    linear_solver: how the bulk solver factorises the images' reduced system: ``dense``
        (LAPACK Cholesky), ``sparse`` (qdldl's LDLᵀ) or ``auto`` (sparse from
        ``SPARSE_FROM_IMAGES`` images on).
    imu, gnss: use the block's IMU attitudes and GNSS positions (where it has them).
    boresight, lever_arm: ``block`` (as the block's mounting table says: free, weighted or
        fixed per component), ``free`` or ``fixed`` (at the table's values).
    strip_unknowns: the GNSS strip unknowns (``none``, ``shift``, ``shift-drift``; None: the
        block's).
    boresight_rotation: the sequence in which the boresight is reported (None: the mounting
        table's, omega-phi-kappa by default).
    calibrate: the interior orientation parameters estimated for every camera (short names of
        ``ba.block.CALIBRATION_PARAMETERS``: c, x0, y0, k1, k2, k3, p1, p2, as, sk; for cameras
        in the OpenCV form those of ``OPENCV_CALIBRATION_PARAMETERS``: f, fx, fy, cx, cy,
        k1 ... k6, p1, p2 of their models), () for none, or the text ``all``, ``none`` or
        ``c,x0,...``; None: the block's (``[calibration] estimate``). A parameter whose
        a-priori σ in cameras.csv is 0 stays fixed, one with σ > 0 is weighted.
    camera_model: the form of the self-calibration: ``photogrammetric`` (a correction of the
        measured coordinates, DBAT's and PhotoModeler's; both solvers) or ``opencv`` (gtsam's
        Cal3DS2 and GeneralSFMFactor2Cal3DS2: the distortion of the ideal projection, k1, k2,
        p1, p2; the gtsam path).
    condition_number: compute the condition number of the images' reduced normal matrix in
        the reported parameters ([X0 m, parameters rad] per image; ``normal_condition``).
    """

    rotation: str = "manifold"
    zero: str | None = None
    unit: str = "deg"
    report_rotation: str | None = None
    datum: str = "control"
    robust: str = "none"
    robust_threshold: float = 3.0
    robust_start: bool = True
    snooping: bool = False
    alpha0: float = 0.001
    beta0: float = 0.80
    snooping_max: int | None = None
    weak_angle_deg: float = 5.0
    max_iterations: int = 50
    tolerance: float = 1e-10
    singular_threshold_gon: float = 1.0
    covariance: str = "points"
    progress: bool = False
    solver: str = "bulk"
    kernels: bool = True
    linear_solver: str = "auto"
    imu: bool = True
    gnss: bool = True
    boresight: str = "block"
    lever_arm: str = "block"
    strip_unknowns: str | None = None
    boresight_rotation: str | None = None
    condition_number: bool = False
    calibrate: tuple[str, ...] | str | None = None
    camera_model: str = "photogrammetric"

    def __post_init__(self) -> None:
        _check_types(self)
        if self.rotation not in ROTATION_CHOICES:
            try:
                rot.parameterisation(self.rotation)
            except ValueError:
                raise OptionError(f"rotation: {self.rotation!r} is not one of {', '.join(ROTATION_CHOICES)}") from None
        _choice("zero", self.zero, (None, *ZERO_ATTITUDES))
        try:
            check_unit(self.unit)
        except ValueError as exc:
            raise OptionError(f"unit: {exc}") from None
        _choice("datum", self.datum, DATUM_CHOICES)
        _choice("robust", self.robust, ROBUST_CHOICES)
        _choice("linear_solver", self.linear_solver, ("auto", "dense", "sparse"))
        _choice("solver", self.solver, SOLVER_CHOICES)
        _choice("covariance", self.covariance, COVARIANCE_CHOICES)
        _choice("boresight", self.boresight, MOUNTING_CHOICES)
        _choice("lever_arm", self.lever_arm, MOUNTING_CHOICES)
        _choice("strip_unknowns", self.strip_unknowns, (None, *STRIP_CHOICES))
        _choice("camera_model", self.camera_model, CAMERA_MODEL_CHOICES)
        if not self.max_iterations >= 1:
            raise OptionError(f"max_iterations: expected at least 1, got {self.max_iterations!r}")
        for name in ("tolerance", "robust_threshold"):
            if not getattr(self, name) > 0:
                raise OptionError(f"{name}: expected a positive number, got {getattr(self, name)!r}")
        for name in ("alpha0", "beta0"):
            if not 0 < getattr(self, name) < 1:
                raise OptionError(f"{name}: expected a probability between 0 and 1, got {getattr(self, name)!r}")
        if not 0 <= self.weak_angle_deg <= 90:
            raise OptionError(f"weak_angle_deg: expected 0 to 90°, got {self.weak_angle_deg!r}")
        if self.snooping_max is not None and self.snooping_max < 0:
            raise OptionError(f"snooping_max: expected a whole number of marks, 0 or more, got {self.snooping_max!r}")
        if not 0 <= self.singular_threshold_gon < 100:
            raise OptionError(f"singular_threshold_gon: expected 0 to 100 gon, got {self.singular_threshold_gon!r}")
        if self.calibrate is not None:
            object.__setattr__(self, "calibrate", _calibration_names(self.calibrate))
        if self.boresight_rotation is not None and _named("boresight_rotation", self.boresight_rotation).kind != "sequence":
            raise OptionError(f"boresight_rotation: expected a rotation sequence, got {self.boresight_rotation!r}")
        if self.report_rotation is not None:
            _named("report_rotation", self.report_rotation, zero=self.zero)
            if self.rotation != "manifold":
                raise OptionError(f"report_rotation: only with rotation 'manifold' (a run in {self.rotation} reports "
                                  "its angles in it); leave it out, or adjust with rotation 'manifold'")

    @property
    def parameterisation(self) -> rot.Parameterisation | None:
        """The parameterisation of the unknowns, None for the manifold."""
        if self.rotation == "manifold":
            return None
        return rot.parameterisation(self.rotation, zero=self.zero or "aerial")

    def estimated_calibration(self, block: Block) -> tuple[str, ...]:
        """The interior orientation parameters of the photogrammetric cameras the run
        estimates: the run's, else the block's."""
        if self.calibrate is None:
            return tuple(block.calibration)
        if not any(isinstance(cam, InteriorOrientation) for cam in block.cameras.values()):
            return ()  # the names are the OpenCV form's (estimated_opencv_calibration)
        other = [n for n in self.calibrate if n not in CALIBRATION_PARAMETERS]
        if other and self.calibrate != _CALIBRATE_NAMES:
            raise OptionError(f"calibrate: {other[0]!r} is not one of the parameters of the block's photogrammetric "
                              f"cameras ({', '.join(CALIBRATION_PARAMETERS)}): it is one of cameras in the OpenCV form")
        return tuple(n for n in self.calibrate if n in CALIBRATION_PARAMETERS)

    def estimated_opencv_calibration(self, block: Block) -> tuple[str, ...]:
        """The parameters of the cameras in the OpenCV form the run estimates: the run's (those
        of the cameras' models; ``all`` every one of them), else the block's."""
        if self.calibrate is None or not block.opencv_cameras():
            return tuple(block.opencv_calibration)
        had = block.opencv_parameters()
        if self.calibrate == _CALIBRATE_NAMES:
            return had
        if any(isinstance(cam, InteriorOrientation) for cam in block.cameras.values()):
            return tuple(n for n in self.calibrate if n in had)  # a block of both forms: each takes its own
        wrong = [n for n in self.calibrate if n not in had]
        if wrong:
            raise OptionError(f"calibrate: {wrong[0]!r} is not one of the parameters of the cameras' models "
                              f"({', '.join(had)})")
        return tuple(self.calibrate)

    def solver_for(self, block: Block) -> str:
        """The solver that runs ``block``: the OpenCV form of the self-calibration is gtsam's
        Cal3DS2, so it runs on the gtsam path whatever ``solver`` says."""
        if self.camera_model == "opencv" and self.estimated_calibration(block):
            return "gtsam"
        return self.solver


_dataclass_init = AdjustOptions.__init__


def _init(self: AdjustOptions, *args, **kwargs) -> None:
    # the generated __init__ refuses an unknown keyword with a bare TypeError; this one names
    # the options that exist, and is a ba error as well as a TypeError
    unknown = sorted(set(kwargs) - {f.name for f in dataclasses.fields(AdjustOptions)})
    if unknown:
        raise OptionTypeError(f"AdjustOptions: unknown option(s) {', '.join(unknown)}; the options are "
                              f"{', '.join(f.name for f in dataclasses.fields(AdjustOptions))}")
    _dataclass_init(self, *args, **kwargs)


AdjustOptions.__init__ = _init  # type: ignore[method-assign]


def _named(field: str, name: str, zero: str | None = None) -> rot.Parameterisation:
    """The parameterisation ``name``, refused with the field's name."""
    try:
        return rot.parameterisation(name, zero=zero)
    except ValueError as exc:
        raise OptionError(f"{field}: {exc}") from None


#: the names ``calibrate`` takes: the photogrammetric parameters, then those only the OpenCV
#: form has (k1, k2, k3, p1, p2 are both forms'; each form's cameras take their own)
_CALIBRATE_NAMES = (*CALIBRATION_PARAMETERS, *(n for n in OPENCV_CALIBRATION_PARAMETERS if n not in CALIBRATION_PARAMETERS))


def _calibration_names(value) -> tuple[str, ...]:
    """The short names of ``calibrate`` in their canonical order, from a tuple or a text
    (``all``: every name of both forms, each form's cameras taking theirs)."""
    if isinstance(value, str):
        text = value.strip()
        if text in ("", "none"):
            return ()
        names = _CALIBRATE_NAMES if text == "all" else tuple(s.strip() for s in text.split(","))
    else:
        names = tuple(value)
    bad = [n for n in names if n not in _CALIBRATE_NAMES]
    if bad:
        raise OptionError(f"calibrate: {bad[0]!r} is not one of {', '.join(CALIBRATION_PARAMETERS)} (photogrammetric "
                          f"cameras) or {', '.join(OPENCV_CALIBRATION_PARAMETERS)} (cameras in the OpenCV form)")
    return tuple(n for n in _CALIBRATE_NAMES if n in set(names))


def options_with(options: AdjustOptions | None, changes: dict) -> AdjustOptions:
    """``options`` (default ``AdjustOptions()``) with the keyword ``changes`` applied; an
    unknown keyword is refused with the names that exist."""
    if options is not None and not isinstance(options, AdjustOptions):
        raise OptionTypeError(f"options: expected AdjustOptions, got {type(options).__name__}")
    known = {f.name for f in dataclasses.fields(AdjustOptions)}
    unknown = sorted(set(changes) - known)
    if unknown:
        raise OptionTypeError(f"adjust: unknown option(s) {', '.join(unknown)}; the options are {', '.join(sorted(known))}")
    base = options if options is not None else AdjustOptions()
    return dataclasses.replace(base, **changes) if changes else base
