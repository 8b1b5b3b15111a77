"""Orientations from GNSS and IMU, and direct georeferencing.

``orientation_from_sensors`` turns each image's GNSS position and IMU attitude, with the
mounting's boresight and lever arm, into its exterior orientation; the adjustment takes it
as the approximate orientation of images that have none (``approximate_orientation``), and
direct georeferencing as the orientation itself, with its covariance propagated:

Direct georeferencing: every image's orientation from its GNSS position and IMU attitude
with the calibrated boresight and lever arm alone, then the points by forward intersection.
No image observation feeds back into an orientation, and no control point is used: every
surveyed point is compared with its intersected coordinates (a check point). The precision is
propagated, not estimated: the orientations' covariance from the σ of the IMU angles, the
GNSS covariances and the a-priori σ of the boresight and lever arm (shared by all images of a
camera, so the orientations are correlated through them), the points' from that and the σ of
the image coordinates:

    Σ_P = A⁻¹ + A⁻¹ (Σ_kl W_k Σ_cc W_lᵀ) A⁻¹

(``ba.adjustment.statistics.precision.point_covariances``). These covariances are a priori:
they are *not* scaled by the σ0 of the intersections, which sees the image residuals only.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ba.adjustment.errors import AdjustmentError
from ba.adjustment.kinds import RunContext
from ba.adjustment.observations.navigation import imu_matrix
from ba.adjustment.options import AdjustOptions, options_with
from ba.block.model import Block, Points
from ba.conventions import rotation as rot
from ba.conventions.frames import R_CAMERA_FROM_PHOTO

__all__ = ["SensorOrientations", "orientation_from_sensors", "approximate_orientation", "direct_georeferencing"]

_D = R_CAMERA_FROM_PHOTO


@dataclass(frozen=True, eq=False)
class SensorOrientations:
    """Per image, from its IMU attitude and GNSS position with the mounting's boresight and
    lever arm: centres (N, 3) m, ``R_object_from_photo`` (N, 3, 3), ``R_photo_from_imu``
    (N, 3, 3), the lever arm in photo axes (N, 3), its rows in the IMU and GNSS tables (N,),
    -1 where it has none; NaN for an image without either."""

    centers: np.ndarray
    R_object_from_photo: np.ndarray
    R_photo_from_imu: np.ndarray
    lever_in_photo: np.ndarray
    imu_row: np.ndarray
    gnss_row: np.ndarray


def orientation_from_sensors(block: Block, run: RunContext) -> SensorOrientations:
    """The images' orientations from GNSS, IMU and the mounting table of ``run`` (one
    function for the approximate values and for direct georeferencing)."""
    m, imu, gnss = run.mounting, run.imu, run.gnss
    assert m is not None and imu is not None and gnss is not None and block.imu is not None
    n = len(block.images)
    imu_row, gnss_row = np.full(n, -1), np.full(n, -1)
    imu_row[imu.image] = np.arange(len(imu))
    gnss_row[gnss.image] = np.arange(len(gnss))
    cam = m.image_camera
    R_oi = np.full((n, 3, 3), np.nan)
    R_oi[imu.image] = imu_matrix(block.imu, block.file_format.axes)
    B = m.boresight_prior[cam] @ m.axes_in_photo  # R_photo_from_imu
    R_op = R_oi @ np.swapaxes(B, 1, 2)
    L = m.lever_in_photo(m.lever_arm)[cam]
    antenna = np.full((n, 3), np.nan)
    antenna[gnss.image] = gnss.measured
    centers = antenna - np.einsum("nij,nj->ni", R_op, L)
    return SensorOrientations(centers, R_op, B, L, imu_row, gnss_row)


def approximate_orientation(block: Block) -> tuple[np.ndarray, np.ndarray]:
    """(centres (N, 3), M (N, 3, 3)) from the GNSS positions and IMU attitudes with the
    mounting table's boresight and lever arm (0 where not given), NaN for the images that lack
    either: approximate values for the adjustment."""
    n = len(block.images)
    if block.imu is None or block.gnss is None or not len(block.imu) or not len(block.gnss):
        return np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)
    o = orientation_from_sensors(block, RunContext.of(block, AdjustOptions()))
    return o.centers, np.swapaxes(o.R_object_from_photo, 1, 2)


def _shared_covariance(run: RunContext, o: SensorOrientations, Sigma: np.ndarray, cam: np.ndarray) -> None:
    """Add to Σ (6N, 6N) the terms of each camera's boresight and lever arm, shared by its
    images: [β (3), δl (3)] -> ξ (in place)."""
    m = run.mounting
    assert m is not None
    R_op, Lx = o.R_object_from_photo, rot.skew(o.lever_in_photo)
    R_ocT = np.swapaxes(R_op @ _D, 1, 2)
    for c in sorted(set(cam.tolist())):
        sel = np.flatnonzero(cam == c)
        cov_sh = np.zeros((6, 6))
        s_b = m.sigma_boresight[c]
        if np.all(np.isfinite(s_b)):
            Jb = rot.tangent_jacobian(m.boresight_angles[c], m.rotation)
            cov_sh[:3, :3] = Jb @ np.diag(s_b**2) @ Jb.T
        s_l = m.sigma_lever_arm[c]
        cov_sh[3:, 3:] = np.diag(np.where(np.isfinite(s_l), s_l, 0.0) ** 2)
        if not np.any(cov_sh):
            continue
        du_db = -m.boresight_prior[c]  # u = -ΔB β
        S = np.zeros((len(sel), 6, 6))
        S[:, :3, :3] = _D @ du_db
        S[:, 3:, :3] = R_ocT[sel] @ R_op[sel] @ Lx[sel] @ du_db
        dL = np.eye(3) if m.lever_arm_frame == "photo" else m.axes_in_photo
        S[:, 3:, 3:] = -R_ocT[sel] @ R_op[sel] @ dL
        Sf = S.reshape(len(sel) * 6, 6)
        idx = (6 * sel[:, None] + np.arange(6)[None, :]).reshape(-1)
        Sigma[np.ix_(idx, idx)] += Sf @ cov_sh @ Sf.T


def orientation_covariance(block: Block, run: RunContext, o: SensorOrientations) -> np.ndarray:
    """Σ_cc (6N, 6N) of the pose tangents (ω_cam, v) of the orientations ``o``, a priori: from
    the σ of the IMU angles, the GNSS covariances and the mounting's σ."""
    imu, gnss = run.imu, run.gnss
    assert imu is not None and gnss is not None
    n, ir, gr = len(block.images), o.imu_row, o.gnss_row
    cam = imu.camera[ir]
    R_op, B, Lx = o.R_object_from_photo, o.R_photo_from_imu, rot.skew(o.lever_in_photo)
    # the angles' increments -> the photo frame's rotation increment u (R_op Exp(u))
    aP = np.empty((n, 3))
    aP[:, imu.order] = imu.measured[ir]
    J_P = rot.tangent_jacobian(aP, imu.parameterisation)  # δθ_X = J_P daP
    P = np.zeros((3, 3))
    P[imu.order, np.arange(3)] = 1.0  # daP = P da (da in the measured order)
    du_da = B @ imu.G @ J_P @ P
    R_ocT = np.swapaxes(R_op @ _D, 1, 2)
    A = np.zeros((n, 6, 6))  # local: [da (3), d_antenna (3)] -> ξ = [ω_cam, v]
    A[:, :3, :3] = _D @ du_da
    A[:, 3:, :3] = R_ocT @ R_op @ Lx @ du_da  # δX0 = R_op [L]x u
    A[:, 3:, 3:] = R_ocT  # δX0 = δ antenna
    local = np.zeros((n, 6, 6))
    local[:, :3, :3] = np.einsum("ni,ij->nij", imu.sigma[ir] ** 2, np.eye(3))
    local[:, 3:, 3:] = gnss.covariance[gr]
    blocks = A @ local @ np.swapaxes(A, 1, 2)
    Sigma = np.zeros((6 * n, 6 * n))
    for i in range(n):
        Sigma[6 * i:6 * i + 6, 6 * i:6 * i + 6] = blocks[i]
    _shared_covariance(run, o, Sigma, cam)
    return Sigma


def _sensors_for_direct(block: Block, options: AdjustOptions) -> RunContext:
    """The IMU, GNSS and mounting of a direct georeferencing, refused where they cannot give one."""
    try:
        run = RunContext.of(block, options)
    except ValueError as exc:
        raise AdjustmentError(str(exc)) from None
    if run.imu is None or run.gnss is None or run.mounting is None:
        raise AdjustmentError("direct georeferencing needs GNSS positions and IMU attitudes")
    if run.gnss.strip_model != "none":
        raise AdjustmentError(f"direct georeferencing has no strip unknowns ({run.gnss.strip_model}): they come from an "
                              "integrated adjustment; run with strip_unknowns='none'")
    m = run.mounting
    free_b = [m.cameras[c] for c in sorted(set(run.imu.camera.tolist())) if np.any(np.isnan(m.sigma_boresight[c]))]
    free_l = [m.cameras[c] for c in sorted(set(run.gnss.camera.tolist())) if np.any(np.isnan(m.sigma_lever_arm[c]))]
    if free_b or free_l:
        what = ([f"the boresight of camera(s) {', '.join(free_b)}"] if free_b else []) + \
               ([f"the lever arm of camera(s) {', '.join(free_l)}"] if free_l else [])
        raise AdjustmentError(f"direct georeferencing needs a calibrated boresight and lever arm; {' and '.join(what)} "
                              "are free in the mounting table: give their calibrated values with σ (weighted) or σ 0 "
                              "(fixed), e.g. the mounting table of a calibration run's adjusted block")
    return run


def direct_georeferencing(block: Block, options: AdjustOptions | None = None, **changes):
    """Direct georeferencing of ``block`` (see the module's docstring); returns an
    ``AdjustmentResult`` (iterations 0, the images' and points' covariances a priori, every
    surveyed point a check point)."""
    options = options_with(options, changes)
    t0 = time.perf_counter()
    run = _sensors_for_direct(block, options)
    o = orientation_from_sensors(block, run)
    n = len(block.images)
    missing = [block.images.id[i] for i in range(n) if o.imu_row[i] < 0 or o.gnss_row[i] < 0]
    if missing:
        raise AdjustmentError(f"direct georeferencing needs a GNSS position and an IMU attitude of every image; "
                              f"{len(missing)} image(s) lack one: {', '.join(missing[:8])}{' ...' if len(missing) > 8 else ''}")
    Sigma_cc = orientation_covariance(block, run, o)
    M = np.swapaxes(o.R_object_from_photo, 1, 2)
    pts = block.points
    roles = np.where(pts.role == "tie", "tie", "check")  # every surveyed point a check point
    dg_points = Points.build(pts.id, roles, pts.coordinates, np.full(pts.sigma.shape, np.nan), pts.label)
    params = rot.from_matrix(M, block.rotation, warn=False).reshape(n, block.rotation.size)
    images = replace(block.images, center_in_object=o.centers, rotation_params=params,
                     sigma_center=np.full(o.centers.shape, np.nan), sigma_rotation=np.full(params.shape, np.nan))
    dg_block = block.replace(images=images, points=dg_points, imu=None, gnss=None)
    return _intersected_result(block, dg_block, options, Sigma_cc, t0)


def _intersected_result(block: Block, dg_block: Block, options: AdjustOptions, Sigma_cc: np.ndarray, t0: float):
    """The points of ``dg_block`` intersected with its orientations held (Gauss-Newton in the
    points alone: the intersection is already close) and the result of it all."""
    from ba.adjustment.backends.bulk.normal import BulkMarks, linearise
    from ba.adjustment.chart import image_covariances
    from ba.adjustment.problem import build_problem
    from ba.adjustment.results.assemble import Outcome, assemble, reported_parameterisation
    from ba.adjustment.run import peak_memory_mb
    from ba.adjustment.start import start_values
    from ba.adjustment.statistics.counts import residuals
    from ba.adjustment.statistics.covariance import Covariances
    from ba.adjustment.statistics.precision import point_covariances

    opts = replace(options, rotation="manifold", imu=False, gnss=False, datum="control")
    start = start_values(dg_block)
    problem, state = build_problem(dg_block, opts, start.centers, start.M, start.points, {"method": "direct georeferencing"})
    marks = BulkMarks.of(problem)
    for _ in range(10):
        ls = linearise(problem, state, marks)
        dp = -np.einsum("nij,nj->ni", np.linalg.inv(ls.A), ls.g_points)
        state = state.with_(points=state.points + dp)
        if np.max(np.abs(dp)) < 1e-10:
            break
    ls = linearise(problem, state, marks)
    t_solve = time.perf_counter()
    res_px, vtpv = residuals(problem, state)
    redundancy = 2 * len(block.observations) - 3 * len(block.points)
    sigma0 = math.sqrt(vtpv / redundancy) if redundancy > 0 else float("nan")
    par_out = reported_parameterisation(replace(problem, options=options))
    cov_pts = np.full((len(block.points), 3, 3), np.nan)
    if options.covariance in ("full", "points"):
        cov_pts, _ = point_covariances(ls.A, ls.pose_W, ls.structure.image, ls.structure.point, Sigma_cc)
    covs = Covariances(image_covariances(state.M, Sigma_cc, par_out), cov_pts, None, None, None, None, float("nan"),
                       time.perf_counter() - t_solve)
    note = ("direct georeferencing: the orientations from GNSS and IMU with the calibrated boresight and lever arm, "
            "the points by forward intersection; the covariances are a priori (propagated from the σ of GNSS, IMU, "
            f"boresight, lever arm and image coordinates), not scaled by the intersections' σ0 {sigma0:.4g}")
    seconds = {"prepare": 0.0, "graph": 0.0, "solve": t_solve - t0, "covariance": covs.seconds}
    outcome = Outcome(True, "direct georeferencing (no iteration of the orientations)", 0, (), (), sigma0, redundancy,
                      {"image coordinates": 2 * len(block.observations)}, {"object points": 3 * len(block.points)},
                      res_px, covs, None, (note,), seconds)
    result = assemble(problem, state, outcome, peak_memory_mb=peak_memory_mb(), par_out=par_out)
    # the block as it was given, with its sensors and a-priori centres, and the options of the run
    adjusted = result.block.replace(imu=block.imu, gnss=block.gnss,
                                    images=replace(result.block.images, sigma_center=block.images.sigma_center.copy()))
    return replace(result, block=adjusted, input_block=block, options=options)
