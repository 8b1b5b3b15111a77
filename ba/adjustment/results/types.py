"""What an adjustment gives, as types: per image, per point and per mark as arrays with ids
beside them, the extra unknowns and the other observations as the results of their kinds
(``ba.adjustment.kinds.RESULT_TYPES``), and the adjustment as a whole.

Inside, metres and radians. ``to_dict`` of each gives its part of report.json (schema
``ba-report/1``, documented in ``ba.report``), with angles in the unit asked for:
``ImageResults`` its "images", ``PointResults`` its "points", ``MarkResults`` its
"residuals", ``AdjustmentResult`` the whole.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

import numpy as np

from ba.adjustment.loop import IterationRecord
from ba.adjustment.options import AdjustOptions
from ba.adjustment.results.georeferencing import Georeferencing
from ba.adjustment.results.numbers import extreme_row, number, numbers, rms
from ba.adjustment.results.residuals import ResidualStatistics
from ba.adjustment.statistics.rank import RankAnalysis
from ba.adjustment.statistics.significance import correlated_pairs
from ba.block.model import Block
from ba.conventions import rotation as rot
from ba.conventions.units import check_unit, rad_to

__all__ = ["SCHEMA", "SCHEMA_VERSION", "ImageResults", "PointResults", "MarkResults", "JointCovariance", "AdjustmentResult"]

SCHEMA = "ba-report/1"
#: the version of report.json's schema: a key added is a minor step, a key changed or removed a major one
SCHEMA_VERSION = "1.3"  # 1.2: residuals.rejected; 1.3: reliability

T = TypeVar("T")


class _PerCamera(Protocol):
    @property
    def camera(self) -> str: ...


C = TypeVar("C", bound=_PerCamera)


class _Rows:
    """Rows of results with ``id`` (n,) and ``covariance`` (n, k, k) beside them."""

    id: np.ndarray
    covariance: np.ndarray

    def __len__(self) -> int:
        return len(self.id)

    @property
    def sigma(self) -> np.ndarray:
        """(n, k) the σ of every row's components."""
        with np.errstate(invalid="ignore"):
            return np.sqrt(np.diagonal(self.covariance, axis1=1, axis2=2))

    def row(self, id_: str) -> int:
        hits = np.flatnonzero(self.id == str(id_))
        if not len(hits):
            raise KeyError(f"no {type(self).__name__.removesuffix('Results').lower()} {id_!r}")
        return int(hits[0])

    def covariance_of(self, id_: str) -> np.ndarray:
        """(k, k) the covariance of the row of ``id_``."""
        return self.covariance[self.row(id_)]


@dataclass(frozen=True, eq=False)
class ImageResults(_Rows):
    """The adjusted images, in block order: ``id``, ``camera``, ``name`` (n,) str; the centres
    ``center_in_object`` (n, 3) m; the rotations as parameters ``rotation_params`` (n, k) of
    ``parameterisation`` (radians for angles); ``covariance`` (n, 3 + k, 3 + k) of [X0, Y0, Z0,
    parameters], scaled by σ0² (NaN where not computed; 0 for components held by the datum);
    ``singularity_distance_rad`` (n,) from the singularity of ``parameterisation`` (inf where
    it has none); of the image's marks: ``marks`` (n,) their number, ``rms_px`` (n,) the RMS of
    their residual lengths, ``max_residual_px`` (n,) the largest and ``max_residual_point``
    (n,) the id of its point ('' for an image without marks)."""

    id: np.ndarray
    camera: np.ndarray
    name: np.ndarray
    parameterisation: rot.Parameterisation
    center_in_object: np.ndarray
    rotation_params: np.ndarray
    covariance: np.ndarray
    singularity_distance_rad: np.ndarray
    marks: np.ndarray
    rms_px: np.ndarray
    max_residual_px: np.ndarray
    max_residual_point: np.ndarray

    @property
    def R_photo_from_object(self) -> np.ndarray:
        """(n, 3, 3) the rotations, M."""
        return rot.to_matrix(self.rotation_params, self.parameterisation).reshape(-1, 3, 3)

    def to_dict(self, unit: str = "deg", correlation_threshold: float = 0.95) -> list[dict[str, Any]]:
        """report.json's "images": one entry per image, angles (and their σ and the distance
        from the singularity) in ``unit``, the pairs of [X0, Y0, Z0, parameters] correlated
        above ``correlation_threshold``."""
        unit, par = check_unit(unit), self.parameterisation
        names = ["X0", "Y0", "Z0", *par.parameter_names]
        sig = self.sigma

        def in_unit(values: np.ndarray) -> np.ndarray:  # angles held in radians; other parameters are numbers
            return rad_to(np.asarray(values, dtype=float), unit) if par.angular else np.asarray(values, dtype=float)

        angles, sig_angles = in_unit(self.rotation_params), in_unit(sig[:, 3:3 + par.size])
        out = []
        for i in range(len(self)):
            entry: dict[str, Any] = {"name": str(self.id[i])}
            if self.name[i]:
                entry["file"] = str(self.name[i])
            entry.update({
                "camera": str(self.camera[i]), "center": numbers(self.center_in_object[i]), "angles": numbers(angles[i]),
                "sigma_center": numbers(sig[i, :3]), "sigma_angles": numbers(sig_angles[i]),
                "correlations": correlated_pairs(self.covariance[i], names, correlation_threshold),
                "points": int(self.marks[i]), "rms_px": number(self.rms_px[i]),
                "max_residual_px": number(self.max_residual_px[i]),
                "max_residual_point": str(self.max_residual_point[i]) or None,
                "singularity_distance": number(rad_to(self.singularity_distance_rad[i], unit)),
            })
            out.append(entry)
        return out


@dataclass(frozen=True, eq=False)
class PointResults(_Rows):
    """The adjusted points, in block order: ``id``, ``role``, ``label`` (P,); ``coordinates``
    (P, 3) m (control points adjusted too); ``covariance`` (P, 3, 3) m², scaled by σ0² (NaN
    where not computed; 0 for components held by the datum); ``control_residuals_m`` (P, 3)
    adjusted - surveyed for the controlled components of control points (NaN elsewhere);
    ``check_differences_m`` (P, 3) adjusted - surveyed for check points, whose surveyed
    coordinates are ``check_surveyed`` (P, 3) (NaN elsewhere); ``rays`` (P,); of the point's
    marks: ``rms_px`` (P,) the RMS of their residual lengths and ``max_residual_px`` (P,) the
    largest (NaN for a point without marks); ``max_angle_deg`` (P,) the largest angle between
    two of its rays as lines (0 to 90°, 0 with fewer than two rays), what conditions its
    intersection."""

    id: np.ndarray
    role: np.ndarray
    label: np.ndarray
    coordinates: np.ndarray
    covariance: np.ndarray
    control_residuals_m: np.ndarray
    check_differences_m: np.ndarray
    check_surveyed: np.ndarray
    rays: np.ndarray
    rms_px: np.ndarray
    max_residual_px: np.ndarray
    max_angle_deg: np.ndarray

    def to_dict(self, correlation_threshold: float = 0.95) -> list[dict[str, Any]]:
        """report.json's "points": one entry per point, with the pairs of X, Y, Z correlated
        above ``correlation_threshold`` where there are any."""
        sig = self.sigma
        out = []
        for j in range(len(self)):
            entry: dict[str, Any] = {"id": str(self.id[j]), "role": str(self.role[j])}
            if self.label[j]:
                entry["label"] = str(self.label[j])
            X, Y, Z = numbers(self.coordinates[j])
            entry.update({"X": X, "Y": Y, "Z": Z, "sigma": numbers(sig[j]), "rays": int(self.rays[j]),
                          "rms_px": number(self.rms_px[j]), "max_residual_px": number(self.max_residual_px[j]),
                          "max_angle_deg": number(self.max_angle_deg[j])})
            corr = correlated_pairs(self.covariance[j], ["X", "Y", "Z"], correlation_threshold)
            if corr:
                entry["correlations"] = corr
            out.append(entry)
        return out


@dataclass(frozen=True, eq=False)
class MarkResults:
    """The image observations, in block order: ``image``, ``point`` (N,) rows of the images
    and points, ``image_id``, ``point_id`` (N,); ``residuals_px`` (N, 2) projection -
    measurement (after the correction of the measured point) in pixels, u right and v down;
    ``sigma_px`` (N,) the a-priori σ; ``statistics`` their RMS and largest length per image and
    per point (``ba.adjustment.results.residuals``; the images' and the points' results hold
    the same arrays); ``rejected`` (N,) bool: the marks the robust start left out of the
    least-squares adjustment (``ba.adjustment.robust_start``), whose residuals are those of
    the adjustment without them; ``weight`` (N,) the final weight of each mark under the robust
    loss (``AdjustOptions.robust``; 1 in least squares, 0 for a rejected mark)."""

    image: np.ndarray
    point: np.ndarray
    image_id: np.ndarray
    point_id: np.ndarray
    residuals_px: np.ndarray
    sigma_px: np.ndarray
    statistics: ResidualStatistics
    rejected: np.ndarray
    weight: np.ndarray

    def __len__(self) -> int:
        return len(self.image)

    @property
    def length_px(self) -> np.ndarray:
        return np.hypot(self.residuals_px[:, 0], self.residuals_px[:, 1]) if len(self) else np.zeros(0)

    def to_dict(self) -> dict[str, Any]:
        """report.json's "residuals": the RMS of all residual lengths, the largest mark, and
        the points and images of the smallest and largest RMS (DBAT's definitions)."""
        stats = self.statistics
        image_id, point_id = np.empty(len(stats.rms_image), dtype=object), np.empty(len(stats.rms_point), dtype=object)
        image_id[self.image], point_id[self.point] = self.image_id, self.point_id
        out: dict[str, Any] = {"overall_rms_px": number(rms(stats.length)), "marks": len(self), "max_mark": None,
                               "min_point_rms": None, "max_point_rms": None, "min_image_rms": None, "max_image_rms": None,
                               "rejected": [{"image": str(self.image_id[k]), "point": str(self.point_id[k]),
                                             "value_px": number(stats.length[k])} for k in np.flatnonzero(self.rejected)]}
        if not np.any(np.isfinite(stats.length)):
            return out
        k = int(np.nanargmax(stats.length))
        out["max_mark"] = {"value_px": number(stats.length[k]), "point": str(self.point_id[k]),
                           "image": str(self.image_id[k])}
        for key, largest in (("min_point_rms", False), ("max_point_rms", True)):
            j = extreme_row(stats.rms_point, largest)
            if j is not None:
                out[key] = {"value_px": number(stats.rms_point[j]), "point": str(point_id[j]),
                            "images": int(stats.marks_per_point[j])}
        for key, largest in (("min_image_rms", False), ("max_image_rms", True)):
            i = extreme_row(stats.rms_image, largest)
            if i is not None:
                out[key] = {"value_px": number(stats.rms_image[i]), "image": str(image_id[i]),
                            "points": int(stats.marks_per_image[i])}
        return out



@dataclass(frozen=True, eq=False)
class JointCovariance:
    """The joint covariance (scaled by σ0²) of all image and extra unknowns, kept with
    ``covariance="full"``: ``matrix`` (6n + m, 6n + m) in the solver's coordinates (per image
    its tangent: rotation increment ω in the camera frame, rad, then the centre's step in the
    camera frame v, m; then the extra unknowns), ``labels`` one per row."""

    matrix: np.ndarray
    labels: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class AdjustmentResult:
    """What an adjustment gives.

    block: the adjusted block (centres, rotations in ``parameterisation``, point coordinates,
        the calibrated cameras and mounting); input_block: the block as it was given.
    images, points, marks: per image, per point, per mark (``ImageResults``, ``PointResults``,
        ``MarkResults``).
    parameters: the results of the extra unknowns (boresight, lever arm, strips, interior
        orientation: ``ba.adjustment.kinds.RESULT_TYPES``); observations_results: those of the
        other observations (IMU, GNSS residuals).
    observations, unknowns: counts by group; redundancy; sigma0 = √(vᵀPv / r).
    rank: the rank analysis of a self-calibration, else None.
    singular_images: image ids at the singularity of the run's parameterisation (a defect).
    start: how the start values were found; seconds: by phase; peak_memory_mb at the end.
    joint_covariance: with ``covariance="full"``, else None.
    georeferencing: a free network's similarity onto its control points and its check points
        after it (``ba.adjustment.results.georeferencing``), else None.
    """

    block: Block
    input_block: Block
    options: AdjustOptions
    parameterisation: rot.Parameterisation
    converged: bool
    reason: str
    iterations: int
    history: tuple[IterationRecord, ...]
    sigma0: float
    redundancy: int
    observations: dict[str, int]
    unknowns: dict[str, int]
    images: ImageResults
    points: PointResults
    marks: MarkResults
    parameters: tuple[Any, ...] = ()
    observation_results: tuple[Any, ...] = ()
    rank: RankAnalysis | None = None
    singular_images: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    start: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)
    peak_memory_mb: float = float("nan")
    normal_condition: float = float("nan")
    joint_covariance: JointCovariance | None = None
    georeferencing: Georeferencing | None = None
    #: the tests of the observations and their reliability (``ba.adjustment.statistics.reliability``),
    #: None where they are not computed (no covariances, the gtsam path, IMU or GNSS observations)
    reliability: Any = None

    @property
    def sigma0_px(self) -> float:
        """σ0 times the smallest image σ: what DBAT prints as "Sigma0 (pixels)"."""
        return self.sigma0 * float(np.min(self.marks.sigma_px)) if len(self.marks) else float("nan")

    def results_of(self, kind: type[T]) -> list[T]:
        """The results of one kind (e.g. ``InteriorResult``), among the parameters' and the
        observations' results."""
        return [r for r in (*self.parameters, *self.observation_results) if isinstance(r, kind)]

    def by_camera(self, kind: type[C]) -> dict[str, C]:
        """The results of a per-camera kind (boresight, lever arm, interior orientation) by camera id."""
        return {r.camera: r for r in self.results_of(kind)}

    def to_dict(self, *, unit: str | None = None, provenance: dict | None = None, correlation_threshold: float = 0.95) -> dict:
        """The content of report.json (schema ``SCHEMA``, ``schema_version``): plain numbers,
        lists and strings, NaN and infinity as None. unit: of the reported angles (default the
        options'); provenance: ``ba.adjustment.results.provenance.make_provenance(...)`` (None:
        the versions and options only)."""
        from ba.adjustment.results.schema import report_dict

        return report_dict(self, unit=unit, provenance=provenance, threshold=correlation_threshold)
