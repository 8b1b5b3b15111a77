"""What the block's magnitudes and the start values say before the solve, in words that name
the images, points and cameras: the checks a photogrammetrist makes by eye before adjusting.

* magnitudes: a start coordinate beyond any coordinate system (an error: no solve starts
  there), a principal distance out of proportion to the format;
* the control's geometry: the similarity it fixes, weakly (nearly on one line, ``ba.block.
  summary.control_geometry``), or a flat control with the principal distance estimated;
* the start: images at the same position, marks of points that lie behind their camera,
  images whose marks are turned (a κ 180° off) or scaled (a principal distance, a pixel size
  or coordinates in other units) against the projections of their known points, and angles
  that fit far better in another unit than the one the block declares.

The comparison of marks and projections is a 2D similarity per image fitted to the marks of
the points whose coordinates the block gives (control and check points), from the start
values: a turn ``θ`` and a scale ``k`` with ``mark - mean ≈ k R(θ) (projection - mean)``.
It costs one projection of those marks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ba.adjustment.options import AdjustOptions
from ba.adjustment.problem import Problem, State
from ba.adjustment.statistics.counts import mark_checks
from ba.block.arrays import listed
from ba.block.model import Block
from ba.block.summary import WEAK_CONTROL_RATIO, control_geometry
from ba.conventions import rotation as rot
from ba.conventions.units import ANGLE_UNITS, radians_per
from ba.geometry.camera import OpenCVCamera
from ba.geometry.projection import camera_points, distorted_perspective, perspective

__all__ = ["Findings", "start_findings", "MAX_COORDINATE_M", "PRINCIPAL_DISTANCE_RANGE", "TURN_LIMIT_DEG",
           "SCALE_LIMIT"]

#: start coordinates beyond this are no coordinates at all (ECEF is 6.4e6 m, projected grids
#: up to 1e7 m): an error, as no solve can start there
MAX_COORDINATE_M = 1e8
#: start angles beyond this lose every digit in their sine and cosine: an error
MAX_ANGLE_RAD = 1e6
#: the principal distance over the format's larger side: a fisheye (8 mm on 36 mm: 0.22) to a
#: long telephoto (1200 mm on 24 mm: 50)
PRINCIPAL_DISTANCE_RANGE = (0.1, 60.0)
#: an image whose marks are turned by more than this against the projections of its known
#: points has a start rotation about its axis that is off
TURN_LIMIT_DEG = 30.0
#: the marks' size over the projections' size outside [1/SCALE_LIMIT, SCALE_LIMIT]: a
#: principal distance, pixel size or unit of the coordinates that does not fit (control
#: heights in feet under an aerial block give 0.79; the shipped blocks 0.99-1.02)
SCALE_LIMIT = 1.2
#: the fewest known points an image needs for its similarity to be fitted
MIN_KNOWN_POINTS = 3
#: angles fit better in another unit when their median misfit there is below this fraction of
#: the declared unit's (read in the wrong unit every angle is off by 10 % or more: a start
#: whose misfit is itself hundreds of pixels still halves it)
UNIT_FIT_RATIO = 0.5
#: images that start closer together than this in every coordinate
SAME_POSITION_M = 1e-3


@dataclass(frozen=True)
class Findings:
    """What the checks found: ``warnings`` (the solve runs; the report carries them) and
    ``errors`` (no solve can start)."""

    warnings: tuple[str, ...] = ()
    errors: tuple[str, ...] = ()


def _magnitudes(block: Block, state: State) -> tuple[list[str], list[str]]:
    """Start coordinates beyond ``MAX_COORDINATE_M`` (errors); principal distances out of
    proportion to the format (warnings)."""
    errors = []
    for what, ids, xyz in (("image", block.images.id, state.centers), ("point", block.points.id, state.points)):
        far = ~np.all(np.abs(xyz) <= MAX_COORDINATE_M, axis=1)  # NaN too
        if np.any(far):
            k = int(np.flatnonzero(far)[0])
            errors.append(f"{what}(s) {listed(ids[far])} start at coordinates beyond {MAX_COORDINATE_M:g} m "
                          f"({what} {ids[k]}: {', '.join(f'{v:.6g}' for v in xyz[k])}): no adjustment can start there")
    warnings: list[str] = []
    if block.rotation.kind == "sequence":  # angles, in rad; a turn is 2π
        params = np.abs(block.images.rotation_params)
        for limit, out, why in ((MAX_ANGLE_RAD, errors, "no rotation can be computed from it"),
                                (4.0 * math.pi, warnings, "more than two turns: check the angles and their unit")):
            bad = np.any(params > limit, axis=1)
            if np.any(bad):
                k = int(np.flatnonzero(bad)[0])
                out.append(f"image(s) {listed(block.images.id[bad])} start at angles beyond {limit:.3g} rad (image "
                           f"{block.images.id[k]}: {', '.join(f'{v:.6g}' for v in block.images.rotation_params[k])} "
                           f"rad): {why}")
                break
    lo, hi = PRINCIPAL_DISTANCE_RANGE
    for cid, cam in block.cameras.items():
        if isinstance(cam, OpenCVCamera):
            side_px = max(cam.image_size_px)
            ratio = cam.fx_px / side_px
            if not lo <= ratio <= hi:
                warnings.append(f"camera {cid}: focal length {cam.fx_px:g} px is {ratio:.3g} times the format's larger "
                                f"side ({side_px} px); cameras range from {lo:g} to {hi:g}: check fx_px and the image size")
            continue
        side_mm = max(n * p for n, p in zip(cam.image_size_px, cam.pixel_size_mm))
        ratio = cam.principal_distance_mm / side_mm
        if not lo <= ratio <= hi:
            warnings.append(f"camera {cid}: principal distance {cam.principal_distance_mm:g} mm is {ratio:.3g} times "
                            f"the format's larger side ({side_mm:.4g} mm); cameras range from {lo:g} to {hi:g}: check "
                            "c_mm and the pixel size")
    return warnings, errors


def _control_geometry(block: Block, options: AdjustOptions, state: State, spread: np.ndarray | None) -> list[str]:
    """A datum from control that is weak (nearly on one line); a flat object seen by parallel
    images with c estimated."""
    if options.datum != "control" or not np.any(block.points.is_control):
        return []
    rank, ratio, free = control_geometry(block)
    rows = np.flatnonzero(block.points.is_control)
    ids = block.points.id[rows[np.all(np.isfinite(block.points.coordinates[rows]), axis=1)]]
    out = []
    if rank == 7 and ratio < WEAK_CONTROL_RATIO:
        out.append(f"weak datum: the control points ({listed(ids)}) nearly leave {free} free (smallest/largest "
                   f"singular value of their similarity {ratio:.2g}): they lie nearly on one line; expect large σ")
    if "c" in options.estimated_calibration(block) and _flat_and_parallel(state, spread):
        out.append(f"weak calibration: the object is flat (depth below {FLAT:g} of its extent) and every image looks "
                   f"at it within {PARALLEL_DEG:g}° of one direction, and the principal distance is estimated: c and "
                   "the images' distance from the object can only be told apart by depth in the object or by "
                   "convergent images; expect c and the heights of the projection centres to be correlated")
    return out


#: an object is flat when the smallest extent of its points is below this fraction of the largest
FLAT = 0.01
#: ... and the images look at it in parallel when their axes are within this angle of their mean
PARALLEL_DEG = 10.0


def _flat_and_parallel(state: State, spread: np.ndarray | None) -> bool:
    """Whether the points at the start lie in a plane (``spread``: ``_spread``) and the
    images' axes are parallel."""
    if spread is None:
        return False
    axes = state.M[:, 2, :]  # the photo z axis of each image in the object frame (M = R_photo_from_object)
    mean = axes.mean(axis=0)
    mean /= max(float(np.linalg.norm(mean)), 1e-300)
    angle = np.degrees(np.arccos(np.clip(axes @ mean, -1.0, 1.0)))
    return bool(spread[0] < FLAT**2 * spread[2] and np.all(angle < PARALLEL_DEG))


def _spread(state: State) -> np.ndarray | None:
    """(3,) the squared singular values, ascending, of the start points about their centroid
    (None for fewer than 4 points): the eigenvalues of their 3 x 3 scatter matrix, one pass
    over the points for the checks of a line and of a plane."""
    finite = np.isfinite(state.points).all(axis=1)
    X = state.points if finite.all() else state.points[finite]
    if len(X) < 4:
        return None
    d = X - X.mean(axis=0)  # centred first: projected coordinates of 10⁶ m would cancel in the raw moments
    return np.linalg.eigvalsh(d.T @ d)


def _close_pairs(c: np.ndarray) -> np.ndarray:
    """(K, 2) the pairs of rows of ``c`` (N, 3) closer than ``SAME_POSITION_M`` in every
    coordinate: sorted by X, each row is compared with the next ones while their X is that
    close (a sweep; on a block, one or two neighbours)."""
    if len(c) < 2 or not np.all(np.isfinite(c)):
        return np.zeros((0, 2), dtype=np.int64)
    order = np.argsort(c[:, 0], kind="stable")
    s = c[order]
    found = []
    for d in range(1, len(s)):
        near_x = s[d:, 0] - s[:-d, 0] < SAME_POSITION_M
        if not np.any(near_x):
            break
        close = near_x & np.all(np.abs(s[d:] - s[:-d]) < SAME_POSITION_M, axis=1)
        k = np.flatnonzero(close)
        found.append(np.stack([order[k], order[k + d]], axis=1))
    if not found:
        return np.zeros((0, 2), dtype=np.int64)
    return np.sort(np.concatenate(found), axis=1)


def _same_positions(block: Block, state: State) -> list[str]:
    """Images that start at the same position."""
    pairs = _close_pairs(state.centers)
    if not len(pairs):
        return []
    ids = block.images.id
    more = f" and {len(pairs) - 5} more pairs" if len(pairs) > 5 else ""
    named = "; ".join(f"{ids[a]} and {ids[b]}" for a, b in pairs[:5]) + more
    return [f"images at the same start position: {named}. Their points start with no base between them; the "
            "adjustment may still find the images' places, if their other points carry them"]


def _points_on_a_line(block: Block, spread: np.ndarray | None) -> list[str]:
    """All points starting on one line (or at one place): no image can be oriented about it."""
    if spread is None or spread[1] > 1e-12 * spread[2]:
        return []
    return [f"all {len(block.points)} points start on one line ({listed(block.points.id)}): the rotation of every "
            "image about it is undetermined there; check the points' start coordinates (points.csv) and the images' "
            "start values from which they were intersected"]


def _behind(problem: Problem, state: State) -> list[str]:
    """Marks of points that lie behind their camera, or in its centre plane, at the start."""
    m = problem.marks
    behind = ~(mark_checks(problem, state)[1] > 0)
    if not np.any(behind):
        return []
    ids_i, ids_p = problem.block.images.id, problem.block.points.id
    k = np.flatnonzero(behind)
    pairs = ", ".join(f"point {ids_p[m.point[j]]} in image {ids_i[m.image[j]]}" for j in k[:6])
    what = f"{len(k)} mark(s) of points that start behind their camera ({pairs}{' ...' if len(k) > 6 else ''})"
    cameras = [problem.block.cameras[c] for c in np.asarray(tuple(problem.block.cameras))[np.unique(m.camera[k])]]
    if all(isinstance(cam, OpenCVCamera) for cam in cameras):
        # BAL's problems have such marks, and its model (OpenCV's on -P/P_z) is defined there
        return [f"{what}: kept, as Ceres keeps them in BAL's problems (the projection of a camera in the OpenCV form "
                f"is defined there); elsewhere images {listed(ids_i[np.unique(m.image[k])])} or their points start wrong"]
    return [f"{what}: images {listed(ids_i[np.unique(m.image[k])])} or their points start wrong"]


@dataclass(frozen=True)
class _Similarity:
    """Per image with enough known points: the rows of ``images``, the turn (rad), the scale
    (marks over projections) and the RMS of the marks about the projections, px."""

    images: np.ndarray
    turn_rad: np.ndarray
    scale: np.ndarray
    misfit_px: np.ndarray


def _similarity(problem: Problem, M: np.ndarray, centers: np.ndarray) -> _Similarity | None:
    """The 2D similarity of the marks of the control and check points against their
    projections, per image (the surveyed coordinates: approximate tie points are no evidence)."""
    m, block = problem.marks, problem.block
    surveyed = (block.points.is_control | block.points.is_check) & np.all(np.isfinite(block.points.coordinates), axis=1)
    known = surveyed[m.point]
    if not np.any(known):
        return None
    image, point = m.image[known], m.point[known]
    q = camera_points(M, centers, block.points.coordinates, image, point)
    K = m.K[known]
    with np.errstate(all="ignore"):
        if m.distortion is None:
            u, v = perspective(q[:, 0], q[:, 1], q[:, 2], K[:, 0], K[:, 1], K[:, 2], K[:, 3])
        else:  # cameras in the OpenCV form: their marks are as measured, the distortion on the projection
            u, v = distorted_perspective(q[:, 0], q[:, 1], q[:, 2], K[:, 0], K[:, 1], K[:, 2], K[:, 3],
                                         *m.distortion[known].T)
    pred, meas = np.stack([u, v], axis=1), m.ideal_px[known]
    ok = np.all(np.isfinite(pred), axis=1) & (q[:, 2] > 0)
    n = len(block.images)
    count = np.bincount(image[ok], minlength=n)
    rows = np.flatnonzero(count >= MIN_KNOWN_POINTS)
    if not len(rows):
        return None
    sel = ok & (count[image] >= MIN_KNOWN_POINTS)
    image, pred, meas = image[sel], pred[sel], meas[sel]

    def centred(xy: np.ndarray) -> np.ndarray:
        mean = np.stack([np.bincount(image, xy[:, a], n) for a in (0, 1)], axis=1) / np.maximum(count, 1)[:, None]
        return xy - mean[image]

    p, r = centred(pred), centred(meas)
    dot = np.bincount(image, p[:, 0] * r[:, 0] + p[:, 1] * r[:, 1], n)[rows]
    cross = np.bincount(image, p[:, 0] * r[:, 1] - p[:, 1] * r[:, 0], n)[rows]
    norm = np.bincount(image, np.sum(p * p, axis=1), n)[rows]
    misfit = np.sqrt(np.bincount(image, np.sum((pred - meas) ** 2, axis=1), n)[rows] / count[rows])
    with np.errstate(all="ignore"):
        return _Similarity(rows, np.arctan2(cross, dot), np.hypot(dot, cross) / norm, misfit)


def _turned_and_scaled(problem: Problem, state: State, fit: _Similarity) -> list[str]:
    """Images whose marks are turned against their known points' projections; a scale of the
    marks against the projections that fits no camera."""
    ids = problem.block.images.id
    out = []
    turned = np.abs(fit.turn_rad) > math.radians(TURN_LIMIT_DEG)
    for i, t in zip(fit.images[turned][:10], fit.turn_rad[turned][:10]):
        out.append(f"image {ids[i]}: its marks are turned by {math.degrees(t):.0f}° against the projections of its "
                   "control and check points from its start orientation: its start rotation about the camera axis (κ) "
                   "is off" + (" by a half turn" if abs(abs(math.degrees(t)) - 180.0) < 20.0 else ""))
    scale = fit.scale[np.isfinite(fit.scale) & (fit.scale > 0)]
    if len(scale):
        k = float(np.median(scale))
        if not 1.0 / SCALE_LIMIT <= k <= SCALE_LIMIT:
            cams = ", ".join(f"{cid}: " + (f"fx = {cam.fx_px:g} px" if isinstance(cam, OpenCVCamera) else
                                           f"c = {cam.principal_distance_mm:g} mm")
                             for cid, cam in problem.block.cameras.items())
            out.append(f"the marks of the control and check points are {k:.3g} times the size of their projections "
                       f"from the start values (median of {len(scale)} images): the principal distance ({cams}), the "
                       "pixel size, or the units of the coordinates (feet against metres: 3.28) do not fit each other")
    return out


def _angle_unit(problem: Problem, state: State, fit: _Similarity) -> list[str]:
    """Angles that fit the known points far better read in another unit than the declared one."""
    block = problem.block
    declared = block.file_format.angle_unit
    par = block.rotation
    if par.kind != "sequence":  # the angles of a sequence carry the unit; other parameters are unitless
        return []
    params = block.images.rotation_params
    given = np.all(np.isfinite(params), axis=1)[fit.images]
    if np.count_nonzero(given) < 2:
        return []
    base = float(np.median(fit.misfit_px[given]))
    best, best_unit = base, declared
    for unit in ANGLE_UNITS:
        if unit == declared:
            continue
        # the file's numbers v were read as v·(rad per declared unit); read as `unit` instead
        factor = radians_per(unit) / radians_per(declared)
        M = state.M.copy()
        rows = fit.images[given]
        M[rows] = rot.to_matrix(params[rows] * factor, par)
        other = _similarity(problem, M, state.centers)
        if other is None:
            continue
        keep = np.isin(other.images, rows)
        misfit = float(np.median(other.misfit_px[keep])) if np.any(keep) else math.inf
        if misfit < best:
            best, best_unit = misfit, unit
    if best_unit != declared and best < UNIT_FIT_RATIO * base:
        return [f"the images' angles fit their control and check points far better read as {best_unit} than as "
                f"{declared}, as the block declares (median misfit {best:.3g} px against {base:.3g} px): check the "
                "angle unit of images.csv (angle_unit in block.toml and the columns' suffixes)"]
    return []


def start_findings(problem: Problem, state: State) -> Findings:
    """The checks of this module on ``problem`` at its start ``state``."""
    block, options = problem.block, problem.options
    warnings, errors = _magnitudes(block, state)
    if errors:
        return Findings(tuple(warnings), tuple(errors))
    spread = _spread(state)
    warnings += _control_geometry(block, options, state, spread)
    warnings += _same_positions(block, state)
    warnings += _points_on_a_line(block, spread)
    warnings += _behind(problem, state)
    fit = _similarity(problem, state.M, state.centers)
    if fit is not None:
        warnings += _turned_and_scaled(problem, state, fit)
        warnings += _angle_unit(problem, state, fit)
    return Findings(tuple(warnings), ())
