"""What a block holds and what it can and cannot determine: the summary of ``ba validate``.

Numpy only. The adjustment runs the same checks before it solves (too few points in an
image, single-ray points, no datum), so that a user hears about them before any iteration.

The datum comes from control points (at least 2 in plan and 3 in height) or from GNSS positions
of the projection centres (at least 3 images not on one line; with a shift per strip the
position of the block needs control as well: at least 1 point in plan and 1 in height), or,
failing both, from the a-priori exterior orientation of images.csv (at least 7 components held
fixed, e.g. DBAT's "depend" datum, or at least 3 images with a-priori projection centres).

The self-calibration (``[calibration] estimate`` and the a-priori σ columns of cameras.csv) is
listed per camera: which parameters are free, weighted or fixed, and the σ given for
parameters that are not estimated (not an error: they are unused).

Cameras in the OpenCV form are listed one by one (model, image size, fx, fy, cx, cy and the
distortion coefficients that are not 0); the photogrammetric ones are counted only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ba.block.arrays import listed
from ba.block.model import CALIBRATION_PARAMETERS, Block, control_kind
from ba.geometry.camera import OPENCV_MODELS, InteriorOrientation

__all__ = ["BlockSummary", "summarise", "format_summary", "exterior_datum", "fixed_exterior_components", "control_geometry",
           "WEAK_CONTROL_RATIO"]

MIN_POINTS_PER_IMAGE = 3
#: GNSS positions that fix a datum: at least this many images ...
MIN_GNSS_POSITIONS = 3
#: ... spread across their best-fitting line by more than this many times their median σ
#: (RMS across the line, in its second principal direction); otherwise the roll about that
#: line is not determined.
GNSS_SPREAD_SIGMAS = 3.0
#: a-priori exterior orientation that fixes a datum without control: at least this many
#: components held fixed (σ 0; 3 translations, 3 rotations, 1 scale) ...
MIN_FIXED_EO_COMPONENTS = 7
#: ... or a-priori projection centres (X0, Y0, Z0 all with σ) of at least this many images
MIN_WEIGHTED_CENTRES = 3


@dataclass(frozen=True)
class BlockSummary:
    """Counts and findings; ``unorientable`` and ``undetermined`` map ids to reasons."""

    name: str
    cameras: int
    images: int
    points: int
    tie: int
    control: dict[str, int]
    check: int
    observations: int
    rays_per_point: dict[int, int]
    points_per_image: tuple[int, float, int]
    unorientable: dict[str, str]
    undetermined: dict[str, str]
    datum: str
    images_without_eo: int
    imu_attitudes: int = 0
    imu_frame: str | None = None
    gnss_positions: int = 0
    gnss_strip_model: str | None = None
    gnss_strips: int = 0
    #: camera id -> {"boresight": ..., "lever_arm": ...}, each "free", "weighted", "fixed" or
    #: a mixture ("2 weighted, 1 free"), from the a-priori σ of mounting.csv
    mounting: dict[str, dict[str, str]] = field(default_factory=dict)
    #: what fixes the datum: () for none (a datum defect), ("control",), ("gnss",) or both, or
    #: ("exterior",) for the a-priori exterior orientation of images.csv alone
    datum_from: tuple[str, ...] = ()
    #: ``Block.calibration``: the interior orientation parameters estimated for every camera
    calibration: tuple[str, ...] = ()
    #: camera id -> {"free": [...], "weighted": [...], "fixed": [...], "unused_sigma": [...]}:
    #: the estimated parameters by their a-priori σ (none, > 0, 0), and those with a σ that
    #: are not estimated; for every camera where the block estimates or gives σ for any
    camera_calibration: dict[str, dict[str, list[str]]] = field(default_factory=dict)
    #: image id -> {"fixed": [...], "weighted": [...]}: the exterior orientation components
    #: with an a-priori σ (0 fixed, > 0 weighted), for the images that have one
    exterior_priors: dict[str, dict[str, list[str]]] = field(default_factory=dict)
    #: ``Block.opencv_calibration``: the parameters of the cameras in the OpenCV form estimated
    opencv_calibration: tuple[str, ...] = ()
    #: camera id -> its values, for the cameras in the OpenCV form: ``model``,
    #: ``image_size_px`` [width, height], ``fx_px``, ``fy_px``, ``cx_px``, ``cy_px`` (the block's
    #: corner origin: the first pixel's centre is (0.5, 0.5)) and ``distortion`` {name: value}
    #: of the coefficients that are not 0
    opencv_cameras: dict[str, dict[str, Any]] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The summary as JSON types (``ba validate --json``)."""
        return {
            "name": self.name,
            "cameras": self.cameras,
            "images": self.images,
            "points": self.points,
            "tie_points": self.tie,
            "control_points": self.control,
            "check_points": self.check,
            "observations": self.observations,
            "rays_per_point": {str(k): v for k, v in self.rays_per_point.items()},
            "points_per_image": {"min": self.points_per_image[0], "mean": self.points_per_image[1],
                                 "max": self.points_per_image[2]},
            "images_that_cannot_be_oriented": self.unorientable,
            "points_that_cannot_be_determined": self.undetermined,
            "datum": self.datum,
            "datum_from": list(self.datum_from),
            "images_without_approximate_eo": self.images_without_eo,
            "imu_attitudes": self.imu_attitudes,
            "imu_frame": self.imu_frame,
            "gnss_positions": self.gnss_positions,
            "gnss_strip_model": self.gnss_strip_model,
            "gnss_strips": self.gnss_strips,
            "mounting": self.mounting,
            "calibration": {"estimate": list(self.calibration + self.opencv_calibration),
                            "cameras": self.camera_calibration},
            "exterior_orientation_priors": self.exterior_priors,
            # only where there are any, so that the JSON of a photogrammetric block stays as it was
            **({"opencv_cameras": self.opencv_cameras} if self.opencv_cameras else {}),
        }


def summarise(block: Block) -> BlockSummary:
    """Count what the block holds and find what it cannot determine, and why."""
    pts, obs = block.points, block.observations
    rays = block.rays_per_point()
    per_image = block.points_per_image()
    control = _control_counts(block)
    plan = sum(v for k, v in control.items() if k in ("full", "fixed", "planimetric", "partly fixed"))
    height = sum(v for k, v in control.items() if k in ("full", "fixed", "height", "partly fixed"))
    exterior = _exterior_priors(block)
    datum, datum_from = _datum(block, plan, height)
    if not datum_from and exterior_datum(block):
        datum = (f"{f'control points: {plan} in plan, {height} in height' if plan or height else 'no control points'}"
                 + (f"; GNSS positions: {len(block.gnss)} images" if block.gnss is not None and len(block.gnss) else "")
                 + "; given by the a-priori exterior orientation (images.csv)")
        datum_from = ("exterior",)
    hist = {int(n): int(c) for n, c in zip(*np.unique(rays, return_counts=True))}
    ppi = (int(per_image.min()), float(per_image.mean()), int(per_image.max())) if len(per_image) else (0, 0.0, 0)
    no_eo = int(np.count_nonzero(~np.all(np.isfinite(block.images.center_in_object), axis=1)
                                 | ~np.all(np.isfinite(block.images.rotation_params), axis=1)))
    return BlockSummary(
        name=block.name,
        cameras=len(block.cameras),
        images=len(block.images),
        points=len(pts),
        tie=int(np.count_nonzero(pts.role == "tie")),
        control=control,
        check=int(np.count_nonzero(pts.is_check)),
        observations=len(obs),
        rays_per_point=hist,
        points_per_image=ppi,
        unorientable=_unorientable(block, rays, per_image),
        undetermined=_undetermined(block, rays),
        datum=datum,
        images_without_eo=no_eo,
        imu_attitudes=len(block.imu) if block.imu is not None else 0,
        imu_frame=block.imu.frame if block.imu is not None else None,
        gnss_positions=len(block.gnss) if block.gnss is not None else 0,
        gnss_strip_model=block.gnss.strip_model if block.gnss is not None else None,
        gnss_strips=len({str(v) for v in block.gnss.strip if v}) if block.gnss is not None else 0,
        mounting=_mountings(block),
        datum_from=datum_from,
        calibration=tuple(block.calibration),
        camera_calibration=_calibration(block),
        exterior_priors=exterior,
        opencv_calibration=tuple(block.opencv_calibration),
        opencv_cameras=_opencv_cameras(block),
    )


def _opencv_cameras(block: Block) -> dict[str, dict[str, Any]]:
    """``BlockSummary.opencv_cameras``."""
    return {str(cid): {"model": cam.model, "image_size_px": list(cam.image_size_px), "fx_px": cam.fx_px,
                       "fy_px": cam.fy_px, "cx_px": cam.cx_px, "cy_px": cam.cy_px,
                       "distortion": {n: float(v) for n, v in zip(cam.distortion.PARAMETER_NAMES,
                                                                  cam.distortion.coefficients) if v != 0}}
            for cid, cam in block.opencv_cameras().items()}


def _control_counts(block: Block) -> dict[str, int]:
    """Control points by ``control_kind`` (full, planimetric, height, fixed, ...), in the
    order in which each kind first appears."""
    pts = block.points
    control: dict[str, int] = {}
    for sigma in pts.sigma[pts.is_control]:
        kind = control_kind(sigma)
        control[kind] = control.get(kind, 0) + 1
    return control


def _unorientable(block: Block, rays: np.ndarray, per_image: np.ndarray) -> dict[str, str]:
    """Image id -> why it cannot be oriented: too few points, or too few that carry its
    orientation. rays (N_points,), per_image (N_images,) int: the observation counts."""
    pts, obs = block.points, block.observations
    # a point carries an image's orientation if it is seen in another image or is controlled
    carries = (rays >= 2) | pts.is_control
    carried = np.bincount(obs.image, weights=carries[obs.point].astype(float), minlength=len(block.images)).astype(int)
    unorientable: dict[str, str] = {}
    for k, iid in enumerate(block.images.id):
        if per_image[k] < MIN_POINTS_PER_IMAGE:
            unorientable[iid] = f"{per_image[k]} observed point(s), at least {MIN_POINTS_PER_IMAGE} are needed"
        elif carried[k] < MIN_POINTS_PER_IMAGE:
            unorientable[iid] = (f"only {carried[k]} of its {per_image[k]} points are control points or seen in another "
                                 f"image, at least {MIN_POINTS_PER_IMAGE} are needed")
    return unorientable


def _undetermined(block: Block, rays: np.ndarray) -> dict[str, str]:
    """Point id -> why it cannot be intersected (no ray, or one ray without control)."""
    pts = block.points
    undetermined: dict[str, str] = {}
    # a control point with one ray is determined: its ray meets the controlled line or plane
    for k in np.flatnonzero((rays <= 1) & ~pts.is_control):
        undetermined[pts.id[k]] = ("not observed in any image" if rays[k] == 0 else
                                   "one ray: a point needs two images (or control) to be intersected")
    return undetermined


#: the controlled coordinates fix a datum when their similarity Jacobian (below) has full rank
#: 7; it is weak when its smallest singular value is below this fraction of the largest
#: (coordinates centred and scaled by their extent)
WEAK_CONTROL_RATIO = 0.05
_SIMILARITY = ("the translation in X", "the translation in Y", "the translation in Z", "the rotation about X",
               "the rotation about Y", "the rotation about Z", "the scale")


def control_geometry(block: Block) -> tuple[int, float, str]:
    """How the controlled coordinates fix the 7 parameters of a spatial similarity: (rank,
    the smallest over the largest singular value, the parameter the weakest direction is
    mostly made of, in words).

    Each controlled component a of a control point X (a finite σ in points.csv) is a row
    ``d X_a / d (t, ω, m)`` of the similarity ``X + t + ω × X + m X`` at the centred, scaled
    coordinates: ``e_a``, ``(X × e_a)`` and ``X_a``. All control on one line leaves the
    rotation about it free (rank 6); height control on one line in plan leaves the tilt about
    it free. Where a controlled point has no position in all three coordinates (a height
    point without a plan position) the geometry is not judged: (7, 1.0, "")."""
    pts = block.points
    control = np.flatnonzero(pts.is_control)  # a few rows of many: the rest of the work is on them alone
    given = np.isfinite(pts.sigma[control])
    if not np.all(np.isfinite(pts.coordinates[control][np.any(given, axis=1)])):
        return 7, 1.0, ""  # a height point without a plan position (or the like): its geometry is not known here
    rows_c, axis = np.nonzero(given)
    rows_j = control[rows_c]
    if len(rows_j) < 7:
        return min(len(rows_j), 7) if len(rows_j) else 0, 0.0, _SIMILARITY[-1]
    X = pts.coordinates[np.unique(rows_j)]
    centre = X.mean(axis=0)
    extent = max(float(np.max(np.abs(X - centre))), 1e-300)
    x = (pts.coordinates[rows_j] - centre) / extent
    J = np.zeros((len(rows_j), 7))
    J[np.arange(len(rows_j)), axis] = 1.0
    e = np.eye(3)[axis]
    J[:, 3:6] = np.cross(x, e)
    J[:, 6] = x[np.arange(len(rows_j)), axis]
    _, sv, Vt = np.linalg.svd(J, full_matrices=False)
    ratio = float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0
    rank = int(np.count_nonzero(sv > sv[0] * 1e-9))
    return rank, ratio, _SIMILARITY[int(np.argmax(np.abs(Vt[-1])))]


def _control_ids(block: Block) -> str:
    return listed(block.points.id[block.points.is_control])


def _on_a_line(block: Block) -> str:
    """' (they lie on one line)' where the control points do, else ''."""
    X = block.points.coordinates[block.points.is_control]
    X = X[np.all(np.isfinite(X), axis=1)]
    if len(X) < 2:
        return ""
    sv = np.linalg.svd(X - X.mean(axis=0), compute_uv=False)
    return " (they lie on one line)" if sv[0] == 0 or sv[1] <= 1e-9 * sv[0] else ""


def _datum(block: Block, plan: int, height: int) -> tuple[str, tuple[str, ...]]:
    """The datum in words, and what fixes it (``BlockSummary.datum_from``)."""
    counts = f"control points: {plan} in plan, {height} in height"
    by_control = plan >= 2 and height >= 3
    too_few = "too few for a datum (at least 2 in plan and 3 in height)"
    if by_control:
        rank, _, free = control_geometry(block)
        if rank < 7:
            by_control = False
            too_few = f"no datum: {_control_ids(block)} leave {free} free{_on_a_line(block)}"
    g = block.gnss
    if g is None or len(g) == 0:
        if by_control:
            return counts, ("control",)
        if plan or height:
            return f"{counts}, {too_few}; adjust as a free network or add control", ()
        return "none by control: adjust as a free network (minimal or inner constraints)", ()
    n = len(g)
    spread = _gnss_spread(g.position_in_object, g.sigma)
    shifted = g.strip_model != "none"
    why: str | None
    if n < MIN_GNSS_POSITIONS:
        why = f"too few for a datum (at least {MIN_GNSS_POSITIONS} images not on one line)"
    elif not spread:
        why = "on one line: the rotation about it is not fixed"
    elif shifted and not by_control and not (plan >= 1 and height >= 1):
        why = (f"with a {g.strip_model} per strip they leave the position open: it needs control (at least 1 in plan "
               "and 1 in height)")
    else:
        why = None
    gnss_text = f"GNSS positions: {n} images" + (", not on one line" if why is None else f", {why}")
    if why is None and shifted:
        gnss_text += f", with a {g.strip_model} per strip"
    if by_control:  # the GNSS positions as a count only: the datum is complete
        return f"{counts}; GNSS positions: {n} images", ("control", "gnss") if why is None else ("control",)
    if why is None:
        return gnss_text + (f"; {counts}" if plan or height else ""), ("gnss",)
    return f"{gnss_text}; {counts}, {too_few}; adjust as a free network or add control", ()


def fixed_exterior_components(block: Block) -> int:
    """How many exterior orientation components (centre coordinates, rotation parameters) the
    images hold fixed (a-priori σ 0)."""
    im = block.images
    return int(np.count_nonzero(im.sigma_center == 0) + np.count_nonzero(im.sigma_rotation == 0))


def exterior_datum(block: Block) -> bool:
    """Whether the a-priori exterior orientation of the images fixes a datum: at least
    ``MIN_FIXED_EO_COMPONENTS`` components held fixed, or ``MIN_WEIGHTED_CENTRES`` images with
    a-priori projection centres."""
    centres = int(np.count_nonzero(np.all(np.isfinite(block.images.sigma_center), axis=1)))
    return fixed_exterior_components(block) >= MIN_FIXED_EO_COMPONENTS or centres >= MIN_WEIGHTED_CENTRES


def _exterior_priors(block: Block) -> dict[str, dict[str, list[str]]]:
    im = block.images
    names = ["X0", "Y0", "Z0", *block.rotation.parameter_names]
    sigma = np.concatenate([im.sigma_center, im.sigma_rotation], axis=1)
    out: dict[str, dict[str, list[str]]] = {}
    for k in np.flatnonzero(np.any(np.isfinite(sigma), axis=1)):
        s = sigma[k]
        out[str(im.id[k])] = {"fixed": [n for n, v in zip(names, s) if v == 0],
                              "weighted": [n for n, v in zip(names, s) if v > 0]}
    return out


def _calibration(block: Block) -> dict[str, dict[str, list[str]]]:
    """Per camera: the estimated parameters by their a-priori σ, and the σ that are unused."""
    names = list(CALIBRATION_PARAMETERS)
    none = np.full(len(names), np.nan)
    out: dict[str, dict[str, list[str]]] = {}
    for cid, cam in block.opencv_cameras().items():
        if block.opencv_calibration:  # no a-priori σ in the OpenCV form: what is estimated is free
            params = OPENCV_MODELS[cam.model]
            out[str(cid)] = {"free": [n for n in block.opencv_calibration if n in params], "weighted": [], "fixed": [],
                             "unused_sigma": []}
    for cid in [c for c, cam in block.cameras.items() if isinstance(cam, InteriorOrientation)]:
        s = np.asarray(block.camera_sigma.get(cid, none), dtype=float)
        if not block.calibration and not np.any(np.isfinite(s)):
            continue
        est = [n in block.calibration for n in names]
        out[str(cid)] = {
            "free": [n for n, e, v in zip(names, est, s) if e and not np.isfinite(v)],
            "weighted": [n for n, e, v in zip(names, est, s) if e and v > 0],
            "fixed": [n for n, e, v in zip(names, est, s) if e and v == 0],
            "unused_sigma": [n for n, e, v in zip(names, est, s) if not e and np.isfinite(v)],
        }
    return out


def _gnss_spread(xyz: ArrayLike, sigma: ArrayLike) -> bool:
    """Whether GNSS positions (N, 3) are spread across their best-fitting line by more than
    ``GNSS_SPREAD_SIGMAS`` times their median σ."""
    positions = np.asarray(xyz, dtype=float)
    if len(positions) < MIN_GNSS_POSITIONS:
        return False
    d = positions - positions.mean(axis=0)
    sv = np.linalg.svd(d, compute_uv=False)
    extent = float(np.max(np.linalg.norm(d, axis=1)))
    across = sv[1] / np.sqrt(len(positions))
    return bool(across > max(GNSS_SPREAD_SIGMAS * float(np.median(np.asarray(sigma, dtype=float))), 1e-9 * extent))


def _freedom(sigma: ArrayLike) -> str:
    """'free', 'weighted', 'fixed' or a mixture, from a-priori σ (NaN free, 0 fixed)."""
    s = np.asarray(sigma, dtype=float)
    kinds = ["free" if not np.isfinite(v) else "fixed" if v == 0 else "weighted" for v in s]
    if len(set(kinds)) == 1:
        return kinds[0]
    return ", ".join(f"{kinds.count(k)} {k}" for k in ("weighted", "fixed", "free") if k in kinds)


def _mountings(block: Block) -> dict[str, dict[str, str]]:
    m = block.mounting
    if m is None:
        return {}
    return {str(c): {"boresight": _freedom(m.sigma_boresight[k]), "lever_arm": _freedom(m.sigma_lever_arm_m[k])}
            for k, c in enumerate(m.camera)}


def _listing(items: dict[str, str], limit: int = 10) -> list[str]:
    out = [f"    {k}: {v}" for k, v in list(items.items())[:limit]]
    if len(items) > limit:
        out.append(f"    ... and {len(items) - limit} more")
    return out


def _opencv_camera_text(c: dict[str, Any]) -> str:
    """A camera of ``BlockSummary.opencv_cameras`` in words."""
    w, h = c["image_size_px"]
    focal = (f"f {c['fx_px']:.10g} px" if "f" in OPENCV_MODELS[c["model"]] else
             f"fx {c['fx_px']:.10g} px, fy {c['fy_px']:.10g} px")
    text = f"{c['model']}, {w} x {h} px, {focal}, cx {c['cx_px']:.10g} px, cy {c['cy_px']:.10g} px (corner origin)"
    dist = ", ".join(f"{n} {v:.10g}" for n, v in c["distortion"].items())
    return text + (f"; {dist}" if dist else "; no distortion")


def format_summary(s: BlockSummary, path: str = "") -> str:
    """The summary for people."""
    control = ", ".join(f"{v} {k}" for k, v in sorted(s.control.items())) or "none"
    rays = ", ".join(f"{c} with {n}" for n, c in sorted(s.rays_per_point.items()))
    opencv = f" ({len(s.opencv_cameras)} in the OpenCV form)" if s.opencv_cameras else ""
    lines = [
        f"block {s.name or path}: valid",
        f"  cameras: {s.cameras}{opencv}",
        *_listing({f"camera {cid}": _opencv_camera_text(c) for cid, c in s.opencv_cameras.items()}),
        f"  images: {s.images} ({s.images_without_eo} without approximate exterior orientation)",
        f"  points: {s.points} ({s.tie} tie, control: {control}, {s.check} check)",
        f"  image observations: {s.observations} ({2 * s.observations} image coordinates)",
        f"  rays per point: {rays}",
        f"  points per image: {s.points_per_image[0]} to {s.points_per_image[2]} (mean {s.points_per_image[1]:.1f})",
    ]
    if s.imu_frame is not None:
        lines.append(f"  IMU attitudes: {s.imu_attitudes} (frame {s.imu_frame})")
    if s.gnss_strip_model is not None:
        lines.append(f"  GNSS positions: {s.gnss_positions} (strip unknowns: {s.gnss_strip_model}, {s.gnss_strips} strip(s))")
    for cam, m in s.mounting.items():
        lines.append(f"  mounting of camera {cam}: boresight {m['boresight']}, lever arm {m['lever_arm']}")
    if s.calibration or s.opencv_calibration or s.camera_calibration:
        estimated = s.calibration + s.opencv_calibration
        lines.append("  calibration ([calibration] estimate): " + (", ".join(estimated) if estimated else "none"))
        for cam, c in s.camera_calibration.items():
            parts = [f"{len(c[k])} {k} ({', '.join(c[k])})" for k in ("free", "weighted", "fixed") if c[k]]
            text = f"    camera {cam}: {', '.join(parts) or 'nothing estimated'}"
            if c["unused_sigma"]:
                text += f"; σ given for {', '.join(c['unused_sigma'])}, not estimated: unused"
            lines.append(text)
    if s.exterior_priors:
        fixed = sum(len(v["fixed"]) for v in s.exterior_priors.values())
        weighted = sum(len(v["weighted"]) for v in s.exterior_priors.values())
        lines.append(f"  a-priori exterior orientation: {fixed} component(s) fixed, {weighted} weighted, "
                     f"in {len(s.exterior_priors)} image(s)")
        items: dict[str, str] = {}
        for iid, v in s.exterior_priors.items():
            items[f"image {iid}"] = "; ".join(f"{k} {', '.join(v[k])}" for k in ("fixed", "weighted") if v[k])
        lines += _listing(items)
    lines.append(f"  datum: {s.datum}")
    if s.unorientable:
        lines.append(f"  images that cannot be oriented: {len(s.unorientable)}")
        lines += _listing(s.unorientable)
    else:
        lines.append("  images that cannot be oriented: none")
    if s.undetermined:
        lines.append(f"  points that cannot be determined: {len(s.undetermined)}")
        lines += _listing(s.undetermined)
    else:
        lines.append("  points that cannot be determined: none")
    return "\n".join(lines)
