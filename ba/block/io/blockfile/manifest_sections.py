"""The optional sections of ``block.toml``: ``[imu]``, ``[gnss]``, ``[mounting]`` (the sensor
tables' conventions) and ``[calibration]`` (the interior orientation parameters estimated),
checked when read and written from a block.

Each ``check_*`` reports what is wrong and returns the section's spec, or None where the
table it describes cannot be read (the problems say why).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ba.block.io.blockfile.columns import CALIBRATION_ALIASES, imu_angle_columns
from ba.block.io.blockfile.manifest_keys import ManifestText, toml_string
from ba.block.model import CALIBRATION_PARAMETERS, OPENCV_CALIBRATION_PARAMETERS, Block, FileFormat
from ba.block.sensors import IMU_FRAMES, LEVER_ARM_FRAMES, NAVIGATION_ANGLES, STRIP_MODELS
from ba.conventions import rotation as rot
from ba.conventions.units import ANGLE_UNITS
from ba.errors import InputError

__all__ = [
    "CONVERGENCE_CHOICES",
    "ImuSpec",
    "GnssSpec",
    "MountingSpec",
    "check_imu",
    "check_gnss",
    "check_mounting",
    "check_calibration",
    "imu_section",
    "gnss_section",
    "mounting_section",
    "calibration_section",
]

#: ``[imu] convergence``: none (a local tangent frame), a column of imu.csv, or computed from
#: the object frame's projected CRS (pyproj) at each image's approximate projection centre
CONVERGENCE_CHOICES = ("none", "column", "grid")
_PHOTO_AXIS = re.compile(r"^([+-]?)([xyz])$")


@dataclass(frozen=True, eq=False)
class ImuSpec:
    """What the manifest's ``[imu]`` says: the frame of the angles, their parameterisation
    (frame ``object``; a placeholder for the navigation frames), their unit, the default σ,
    the nominal mounting ``axes_in_photo`` (3, 3), the meridian convergence, the object
    frame's EPSG name (for convergence ``grid``) and its axes."""

    frame: str
    par: rot.Parameterisation
    unit: str
    sigma_default: float | None
    axes_in_photo: np.ndarray
    convergence: str
    crs: str | None
    object_axes: tuple[str, ...]

    @property
    def columns(self) -> list[str]:
        return imu_angle_columns(self.frame, self.par, self.unit)


@dataclass(frozen=True)
class GnssSpec:
    """What ``[gnss]`` says: the unknowns per strip and the default σ (m)."""

    strip_model: str
    sigma_default: float | None


@dataclass(frozen=True)
class MountingSpec:
    """What ``[mounting]`` says: the boresight's parameterisation and angle unit, the key that
    declares the unit (for messages), and the frame of the lever arm."""

    par: rot.Parameterisation
    unit: str
    unit_key: str
    lever_arm_frame: str


# --------------------------------------------------------------------------------------
# [imu]


def _axes_in_photo(value: Any) -> tuple[np.ndarray | None, str | None]:
    """``axes_in_photo = ["y", "x", "-z"]`` -> the matrix whose columns are those photo axes,
    or (None, what is wrong)."""
    example = '(the IMU axes x, y, z in photo axes, e.g. ["y", "x", "-z"])'
    if not (isinstance(value, list) and len(value) == 3 and all(isinstance(v, str) and _PHOTO_AXIS.match(v) for v in value)):
        return None, f"expected three of x, y, z, -x, -y, -z {example}, got {value!r}"
    signed = [_PHOTO_AXIS.match(v) for v in value]
    N = np.zeros((3, 3))
    for j, m in enumerate(signed):
        if m is not None:
            sign, axis = m.groups()
            N["xyz".index(axis), j] = -1.0 if sign == "-" else 1.0
    used = [a for a in "xyz" if sum(m is not None and m.group(2) == a for m in signed) > 1]
    if used:
        return None, f"{', '.join(value)} is not a signed permutation of the photo axes: {used[0]} is used twice"
    if np.linalg.det(N) < 0:
        third = value[2][1:] if value[2].startswith("-") else "-" + value[2].lstrip("+")
        return None, (f"{', '.join(value)} is a left-handed frame: the IMU axes are right-handed, flip one of them "
                      f"(e.g. {', '.join(value[:2] + [third])})")
    return N, None


def _axes_in_photo_text(N: np.ndarray) -> list[str]:
    """The inverse of ``_axes_in_photo``."""
    out = []
    for j in range(3):
        i = int(np.argmax(np.abs(N[:, j])))
        out.append(("-" if N[i, j] < 0 else "") + "xyz"[i])
    return out


def _projected_crs(name: str) -> tuple[str | None, str | None]:
    """The object frame's name as an EPSG projected CRS in metres, or (None, why not)."""
    if not re.fullmatch(r"(?i)EPSG:\d+", str(name).strip()):
        return None, f'the object frame is {name!r}, not a projected CRS named "EPSG:nnnn"'
    import pyproj

    try:
        crs = pyproj.CRS(str(name).strip())
    except pyproj.exceptions.CRSError as exc:
        return None, f"the object frame {name!r} is not a CRS that pyproj knows ({exc})"
    if not crs.is_projected:
        return None, f"the object frame {name} ({crs.name}) is not a projected CRS"
    units = {a.unit_name for a in crs.axis_info[:2]}
    if units != {"metre"}:
        return None, f"the object frame {name} ({crs.name}) is in {', '.join(sorted(units))}, not metres"
    return str(crs.to_string()), None


def _imu_frame_and_unit(m: ManifestText, section: dict[str, Any], section_line: int | None) -> tuple[str | None, str | None]:
    """``[imu] frame`` and ``angle_unit``, both required."""
    if "frame" not in section:
        m.add(section_line, "imu.frame",
              f"missing: with files.imu the block must state the IMU frame, one of {', '.join(IMU_FRAMES)} "
              "(object: angles of a parameterisation of R_object_from_imu; ned: roll, pitch, heading; enu: roll, pitch, yaw)")
        frame = None
    else:
        frame = m.get("imu", "frame", choices=IMU_FRAMES)
    unit = None
    if "angle_unit" not in section:
        m.add(section_line, "imu.angle_unit",
              f"missing: the block must state the unit of the IMU angles ({', '.join(ANGLE_UNITS)})")
    else:
        unit = m.get("imu", "angle_unit", choices=ANGLE_UNITS)
    return frame, unit


def _imu_parameterisation(m: ManifestText, section: dict[str, Any], frame: str | None,
                          axes: Any) -> rot.Parameterisation | None:
    """The parameterisation of frame ``object`` (``[imu] rotation`` and ``zero``); for the
    navigation frames, which take neither, a placeholder."""
    if frame == "object":
        try:
            name = m.get("imu", "rotation", required=True) or "omega-phi-kappa"
            return rot.parameterisation(name, zero=m.get("imu", "zero", "aerial", choices=("aerial", "terrestrial")))
        except ValueError as exc:
            m.add(m.line("imu", "rotation"), "imu.rotation", str(exc))
        return None
    if frame is None:
        return None
    for key in ("rotation", "zero"):
        if key in section:
            m.add(m.line("imu", key), f"imu.{key}",
                  f"not used with frame = {frame!r}: its angles are {', '.join(NAVIGATION_ANGLES[frame])} "
                  "(ba.block.IMU_FRAMES); remove the key")
    if not axes:
        m.add(m.line("imu", "frame"), "imu.frame",
              f"frame = {frame!r} needs the object frame's axes, to find north, east and up in it: state "
              "[object_frame] axes (e.g. [\"east\", \"north\", \"up\"])")
    return rot.parameterisation("kappa-phi-omega")  # a placeholder: the navigation angles, reordered


def _imu_axes(m: ManifestText, section: dict[str, Any], section_line: int | None, frame: str | None) -> np.ndarray | None:
    """``[imu] axes_in_photo``: the identity where absent (frame ``object``), required for the
    navigation frames."""
    N: np.ndarray | None = np.eye(3)
    if "axes_in_photo" in section:
        N, why = _axes_in_photo(section["axes_in_photo"])
        if why:
            m.add(m.line("imu", "axes_in_photo"), "imu.axes_in_photo", why)
    elif frame in NAVIGATION_ANGLES:
        m.add(section_line, "imu.axes_in_photo",
              f"missing: frame = {frame!r} needs it: the IMU body (x forward, y right, z down) is not the photo frame "
              "(x right, y up, z back); give the IMU axes x, y, z in photo axes, e.g. [\"y\", \"x\", \"-z\"] for a "
              "nadir camera whose image top points forward")
    return N


def _imu_convergence(m: ManifestText, frame: str | None, frame_name: str) -> tuple[str, str | None]:
    """``[imu] convergence`` and, for ``grid``, the object frame's projected CRS."""
    convergence = m.get("imu", "convergence", "none", choices=CONVERGENCE_CHOICES)
    crs = None
    if convergence != "none" and frame == "object":
        m.add(m.line("imu", "convergence"), "imu.convergence",
              f"{convergence!r} is only for the navigation frames ({', '.join(NAVIGATION_ANGLES)}): frame 'object' "
              "angles are already in the object frame")
    elif convergence == "grid":
        crs, why = _projected_crs(frame_name)
        if why:
            m.add(m.line("imu", "convergence"), "imu.convergence",
                  f"'grid' computes the meridian convergence from the object frame's projection, but {why}; "
                  "give it as a column of imu.csv (convergence = \"column\") or name the projected CRS in [object_frame] name")
    return convergence, crs


def check_imu(m: ManifestText, frame_name: str, axes: Any, axes_ok: tuple[str, ...]) -> ImuSpec | None:
    """``[imu]``: frame, rotation and zero (frame object), unit, σ default, nominal mounting,
    meridian convergence; None where something is wrong (reported). ``axes`` is
    ``[object_frame] axes`` as written, ``axes_ok`` the same where it is valid, else ()."""
    n0 = len(m.log.problems)
    section = m.section("imu")
    section_line = m.line("imu", None) or m.line("files", "imu")  # where a missing key belongs
    frame, unit = _imu_frame_and_unit(m, section, section_line)
    par = _imu_parameterisation(m, section, frame, axes)
    sigma_default = m.positive("imu", "sigma_default", sigma_unit=unit)
    N = _imu_axes(m, section, section_line, frame)
    convergence, crs = _imu_convergence(m, frame, frame_name)
    if len(m.log.problems) > n0 or frame is None or par is None or unit not in ANGLE_UNITS or N is None:
        return None
    if frame in NAVIGATION_ANGLES and not axes_ok:
        return None  # [object_frame] axes is wrong, and says so
    return ImuSpec(frame, par, str(unit), sigma_default, N, convergence, crs, tuple(axes_ok))


def imu_section(block: Block, fmt: FileFormat) -> list[str]:
    """The lines of ``[imu]`` for ``block.imu`` (none without)."""
    imu = block.imu
    if imu is None:
        return []
    lines = ["", "[imu]"]
    if imu.frame == "object":
        ip = imu.parameterisation
        lines += ["# the IMU angles describe R_object_from_imu in this parameterisation", "frame = \"object\"",
                  f"rotation = {toml_string(ip.name)}", f"zero = {toml_string(ip.zero)}"]
    else:
        if not fmt.axes:
            raise InputError(f"IMU frame {imu.frame!r}: the block's file format must state the object frame's axes "
                             "(FileFormat.axes, e.g. (\"east\", \"north\", \"up\")) for the navigation angles to be read back")
        lines += [f"# navigation angles {', '.join(imu.angle_names)} of the IMU body (x forward, y right, z down)",
                  f"frame = {toml_string(imu.frame)}"]
    lines.append(f"angle_unit = {toml_string(fmt.angle_unit)}")
    if imu.frame != "object" or not np.array_equal(imu.axes_in_photo, np.eye(3)):
        lines += ["# the IMU axes x, y, z in photo axes (x right, y up, z back)",
                  "axes_in_photo = [" + ", ".join(toml_string(a) for a in _axes_in_photo_text(imu.axes_in_photo)) + "]"]
    if np.any(imu.convergence_rad != 0):
        lines += ["# the meridian convergence of each image is a column of imu.csv", "convergence = \"column\""]
    return lines


# --------------------------------------------------------------------------------------
# [gnss], [mounting]


def check_gnss(m: ManifestText) -> GnssSpec | None:
    """``[gnss]``: the unknowns per strip and the default σ."""
    n0 = len(m.log.problems)
    model = m.get("gnss", "strip_unknowns", "none", choices=STRIP_MODELS)
    sigma_default = m.positive("gnss", "sigma_default_m", sigma_unit="m")
    return None if len(m.log.problems) > n0 else GnssSpec(model, sigma_default)


def gnss_section(block: Block) -> list[str]:
    """The lines of ``[gnss]`` for ``block.gnss`` (none without)."""
    if block.gnss is None:
        return []
    return ["", "[gnss]", "# unknowns per strip: none, shift, shift-drift",
            f"strip_unknowns = {toml_string(block.gnss.strip_model)}"]


def check_mounting(m: ManifestText, conventions_unit: str | None) -> MountingSpec | None:
    """``[mounting]``: the boresight's rotation sequence (from the aerial zero), its angle unit
    (``[conventions] angle_unit`` where not given) and the lever arm's frame."""
    n0 = len(m.log.problems)
    name = m.get("mounting", "boresight_rotation", "omega-phi-kappa")
    par = None
    try:
        par = rot.parameterisation(str(name), zero="aerial")
        if par.kind != "sequence":
            m.add(m.line("mounting", "boresight_rotation"), "mounting.boresight_rotation",
                  f"{name!r} is not a rotation sequence: the boresight is a small rotation given as three angles "
                  "(e.g. \"omega-phi-kappa\", counted from the aerial zero)")
    except ValueError as exc:
        m.add(m.line("mounting", "boresight_rotation"), "mounting.boresight_rotation", str(exc))
    given = m.get("mounting", "angle_unit", choices=ANGLE_UNITS)
    unit = given or conventions_unit
    key = "[mounting] angle_unit" if given else "[conventions] angle_unit"
    frame = m.get("mounting", "lever_arm_frame", "photo", choices=LEVER_ARM_FRAMES)
    if len(m.log.problems) > n0 or unit not in ANGLE_UNITS or par is None:
        return None
    return MountingSpec(par, str(unit), key, frame)


def mounting_section(block: Block) -> list[str]:
    """The lines of ``[mounting]`` for ``block.mounting`` (none without)."""
    mount = block.mounting
    if mount is None:
        return []
    return ["", "[mounting]", "# the boresight angles (R_photo_from_imu on the nominal mounting), from the aerial zero",
            f"boresight_rotation = {toml_string(mount.rotation.name)}",
            "# the lever arm from the projection centre to the GNSS antenna, in photo or IMU axes",
            f"lever_arm_frame = {toml_string(mount.lever_arm_frame)}"]


# --------------------------------------------------------------------------------------
# [calibration]


def check_calibration(m: ManifestText, parameters: Sequence[str] = tuple(CALIBRATION_PARAMETERS),
                      aliases: Mapping[str, str] = CALIBRATION_ALIASES) -> tuple[str, ...]:
    """``[calibration] estimate``: a list of names of ``parameters`` (the short names of
    ``CALIBRATION_PARAMETERS``, or ``OPENCV_CALIBRATION_PARAMETERS`` in a block in the OpenCV
    form), ``"all"`` or ``[]``; returned in the order of ``parameters`` (() where absent or
    wrong, reported). ``aliases``: what other programs call them, for the messages."""
    section = m.data.get("calibration")
    if not isinstance(section, dict):
        return ()
    names = ", ".join(parameters)
    if "estimate" not in section:
        m.add(m.line("calibration", None), "calibration.estimate",
              f"missing: [calibration] states the interior orientation parameters estimated for every camera, "
              f"a list of {names}, or \"all\", or [] for none")
        return ()
    value = section["estimate"]
    line = m.line("calibration", "estimate")
    if value == "all":
        return tuple(parameters)
    if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
        m.add(line, "calibration.estimate", f"expected a list of parameter names ({names}), or \"all\", or [], got {value!r}")
        return ()
    ok, seen = True, set()
    for v in value:
        if v not in parameters:
            meant = v.lower() if v.lower() in parameters else aliases.get(v.lower())
            hint = (f" (did you mean {meant!r}?)" if meant else
                    " (write estimate = \"all\" for every parameter)" if v.lower() == "all" else "")
            m.add(line, "calibration.estimate", f"unknown parameter {v!r}{hint}; the parameters are {names}")
            ok = False
        elif v in seen:
            m.add(line, "calibration.estimate", f"{v!r} is named twice")
            ok = False
        seen.add(v)
    return tuple(n for n in parameters if n in seen) if ok else ()


def calibration_section(block: Block) -> list[str]:
    """The lines of ``[calibration]`` for ``block.calibration``, or ``block.opencv_calibration``
    where it has cameras in the OpenCV form (none where it is empty)."""
    if block.opencv_calibration:
        return ["", "[calibration]",
                "# the parameters of the cameras in the OpenCV form estimated (self-calibration), of",
                f"# {', '.join(OPENCV_CALIBRATION_PARAMETERS)} (px, then dimensionless): each for every camera",
                "# whose model has it; the others are held at their values in cameras.csv",
                "estimate = [" + ", ".join(toml_string(n) for n in OPENCV_CALIBRATION_PARAMETERS
                                           if n in block.opencv_calibration) + "]"]
    if not block.calibration:
        return []
    names = [n for n in CALIBRATION_PARAMETERS if n in block.calibration]
    return ["", "[calibration]",
            "# the interior orientation parameters estimated for every camera (self-calibration), of",
            "# c, x0, y0, k1, k2, k3, p1, p2, as, sk (the columns c_mm ... skew of cameras.csv); the others",
            "# are held at their values; a-priori sigma: the sigma_ columns of cameras.csv (none: free)",
            "estimate = [" + ", ".join(toml_string(n) for n in names) + "]"]

