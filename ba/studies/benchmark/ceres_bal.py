"""Ceres's solution of a BAL problem (``ba.block.io.sfm.SfmProblem``) in BAL's own model: the
reference ``ba`` is compared with on the BAL benchmark (final cost and time).

BAL's camera (Snavely's Bundler camera, ``ba.block.io.sfm.problem``): ``P = Exp(r) X + t``,
``p = -P_xy / P_z``, image point ``f (1 + k1 |p|² + k2 |p|⁴) p``, origin at the principal
point, x right, y up; the cost is Ceres's ``0.5 Σ r²`` (pixels²) over all observations, no
robust loss. Every camera has its own f, k1, k2; all cameras and points are unknowns (a free
network: Levenberg-Marquardt copes with the gauge freedom, as in Ceres's own BAL example).

Two ways through Ceres, both single-threaded, Levenberg-Marquardt, DENSE_SCHUR or
SPARSE_SCHUR, a function tolerance of 1e-10 (``../shared/data/bal/reference.json``) and
Ceres's own gradient (1e-10) and parameter (1e-8) tolerances:

* ``solve_bal_pycolmap``: COLMAP's bundle adjuster with one ``RADIAL`` camera per BAL camera
  (C++ cost functions: the timing reference). COLMAP's cost gives an observation of a point
  behind its camera a zero residual instead of BAL's value, so a problem with such
  observations is refused (``BehindCameraError``, with their number), before and after the
  solve.
* ``solve_bal_pyceres``: pyceres with BAL's cost written here in numpy (pyceres 2.6 ships no
  BAL / Snavely cost function, and COLMAP's C++ costs, which pyceres can take, have COLMAP's
  behaviour behind the camera). One Python call per point and evaluation makes it a reference
  of the final cost only, not of time.

``solve_bal`` takes pycolmap where it can and pyceres where points lie behind a camera.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ba.block.io.sfm import SfmProblem
from ba.conventions.rotation import exp_so3, log_so3, skew
from ba.errors import BaError, InputError
from ba.studies.benchmark.solver_run import fastest

__all__ = [
    "LINEAR_SOLVERS",
    "BehindCameraError",
    "CeresBalError",
    "CeresBalRun",
    "bal_cost",
    "bal_residuals_px",
    "behind_camera",
    "snavely_jacobians",
    "solve_bal",
    "solve_bal_pycolmap",
    "solve_bal_pyceres",
    "solved",
]

#: the linear solvers offered, by their names in Ceres (lower case here)
LINEAR_SOLVERS = ("dense_schur", "sparse_schur")

#: the stopping rule of ``reference.json``: Ceres's function tolerance; gradient and parameter
#: tolerances at Ceres's defaults (pycolmap's own defaults, 1e-4 and 0, would differ)
FUNCTION_TOLERANCE = 1e-10
GRADIENT_TOLERANCE = 1e-10
PARAMETER_TOLERANCE = 1e-8
MAX_ITERATIONS = 100

# BAL's camera frame (x right, y up, looking down -z) to COLMAP's (x right, y down, looking
# down +z): a half turn about x, the only place the two meet. An observation's y flips with it.
_R_COLMAP_FROM_BAL = np.diag([1.0, -1.0, -1.0])


class CeresBalError(BaError):
    """Ceres could not be run on a BAL problem (a missing module, an unknown linear solver, a
    solve that did not converge)."""


class BehindCameraError(InputError):
    """A BAL problem with observations of points behind their camera, which COLMAP's adjuster
    cannot take in BAL's model."""


def solved(problem: SfmProblem, rotation_vector: np.ndarray, translation: np.ndarray, focal_px: np.ndarray,
           k1: np.ndarray, k2: np.ndarray, points_in_world: np.ndarray) -> SfmProblem:
    """``problem`` with adjusted cameras and points (BAL's conventions, ``SfmProblem``'s
    shapes), its observations unchanged: a solution reads, compares and writes as a problem."""
    return replace(problem, rotation_vector_camera_from_world=rotation_vector, translation_camera_from_world=translation,
                   focal_px=focal_px, k1=k1, k2=k2, points_in_world=points_in_world)


@dataclass(frozen=True, eq=False)
class CeresBalRun:
    """Ceres on a BAL problem.

    path: ``pycolmap`` (COLMAP's adjuster, C++ costs) or ``pyceres`` (BAL's cost in Python).
    linear_solver: the one Ceres used (``DENSE_SCHUR``, ``SPARSE_SCHUR``); threads: 1.
    initial_cost, final_cost: Ceres's ``0.5 Σ r²`` (pixels²) at the start and the solution.
    iterations: Ceres's iterations after iteration 0 (successful and unsuccessful steps).
    seconds_solve: the best solve time (s) of ``solve_times`` (every run's, in run order);
    timing_reference: False for the Python cost (a reference of the cost, not of time).
    termination, message: Ceres's termination type and message.
    solution: the problem with Ceres's adjusted cameras and points (``solved``).
    """

    path: str
    linear_solver: str
    threads: int
    initial_cost: float
    final_cost: float
    iterations: int
    seconds_solve: float
    solve_times: tuple[float, ...]
    timing_reference: bool
    termination: str
    message: str
    solution: SfmProblem = field(repr=False)


def _module(name: str) -> Any:
    """pycolmap or pyceres, imported where they are used (both without type information)."""
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise CeresBalError(f"the BAL benchmark needs {name} (pip install 'ba[benchmark]'): {exc}") from None


def _linear_solver(name: str) -> Any:
    if name not in LINEAR_SOLVERS:
        raise CeresBalError(f"linear_solver {name!r}: expected one of {', '.join(LINEAR_SOLVERS)}")
    return getattr(_module("pyceres").LinearSolverType, name.upper())


def _configure(solver: Any, linear_solver: str, max_iterations: int) -> None:
    """Ceres's solver options of both paths: LM, one thread, the tolerances above."""
    pyceres = _module("pyceres")
    solver.minimizer_type = pyceres.MinimizerType.TRUST_REGION
    solver.trust_region_strategy_type = pyceres.TrustRegionStrategyType.LEVENBERG_MARQUARDT
    solver.linear_solver_type = _linear_solver(linear_solver)
    solver.num_threads = 1
    solver.function_tolerance = FUNCTION_TOLERANCE
    solver.gradient_tolerance = GRADIENT_TOLERANCE
    solver.parameter_tolerance = PARAMETER_TOLERANCE
    solver.max_num_iterations = int(max_iterations)
    solver.minimizer_progress_to_stdout = False


def _camera_points(problem: SfmProblem) -> np.ndarray:
    """``P = Exp(r) X + t`` (M, 3) of every observation, in BAL's camera frame."""
    cam, pt = problem.observation_camera, problem.observation_point
    R = exp_so3(problem.rotation_vector_camera_from_world)[cam]
    return np.einsum("mij,mj->mi", R, problem.points_in_world[pt]) + problem.translation_camera_from_world[cam]


def behind_camera(problem: SfmProblem) -> np.ndarray:
    """(M,) bool: the observations whose point lies behind its camera (``P_z >= 0``: BAL's
    camera looks down -z), at the problem's values (its start, or a ``solved`` solution)."""
    return np.asarray(_camera_points(problem)[:, 2] >= 0.0)


def _project(P: np.ndarray, f: np.ndarray, k1: np.ndarray, k2: np.ndarray) -> tuple[np.ndarray, ...]:
    """BAL's image points (M, 2) px of camera-frame points P (M, 3), with ``p = -P_xy / P_z``
    (M, 2), ``|p|²`` (M,) and the radial factor (M,) they were made from."""
    p = -P[:, :2] / P[:, 2:3]
    rho2 = np.einsum("mi,mi->m", p, p)
    radial = 1.0 + k1 * rho2 + k2 * rho2**2
    return (f * radial)[:, None] * p, p, rho2, radial


def bal_residuals_px(problem: SfmProblem) -> np.ndarray:
    """BAL's residuals (M, 2) px, predicted minus observed image point, at the problem's values
    (its start, or a ``solved`` solution), for points in front of and behind the camera alike."""
    cam = problem.observation_camera
    predicted = _project(_camera_points(problem), problem.focal_px[cam], problem.k1[cam], problem.k2[cam])[0]
    return np.asarray(predicted - problem.observation_xy_px)


def bal_cost(problem: SfmProblem) -> float:
    """Ceres's cost ``0.5 Σ r²`` (pixels²) of BAL's residuals at the problem's values."""
    r = bal_residuals_px(problem)
    return 0.5 * float(np.einsum("mi,mi->", r, r))


def _refuse_behind(problem: SfmProblem, when: str) -> None:
    behind = behind_camera(problem)
    if behind.any():
        cameras = np.unique(problem.observation_camera[behind])
        raise BehindCameraError(
            f"{int(behind.sum())} observations of points behind their camera {when} (cameras "
            f"{', '.join(map(str, cameras[:10].tolist()))}{', ...' if cameras.size > 10 else ''}; BAL indices from 0): "
            "COLMAP's adjuster gives them a zero residual instead of BAL's, so its cost is not BAL's; "
            "solve_bal_pyceres takes them")


def _reconstruction(problem: SfmProblem) -> Any:
    """A ``pycolmap.Reconstruction`` of ``problem``: camera k (from 0) is COLMAP camera, rig,
    image and frame ``k + 1``, point j is point3D ``j + 1``."""
    pycolmap = _module("pycolmap")
    R = _R_COLMAP_FROM_BAL @ exp_so3(problem.rotation_vector_camera_from_world)
    t = problem.translation_camera_from_world @ _R_COLMAP_FROM_BAL
    # BAL's y up is COLMAP's v down; x and the origin at the principal point stay (cx = cy = 0)
    xy = problem.observation_xy_px * np.array([1.0, -1.0])
    # BAL has no image size and COLMAP's adjuster never reads it; a camera needs one, so it is
    # the square centred on the principal point that holds every observation
    side = int(2 * np.ceil(np.abs(xy).max(initial=1.0)) + 2)
    rec = pycolmap.Reconstruction()
    cam = problem.observation_camera
    order = np.argsort(cam, kind="stable")
    starts = np.concatenate([[0], np.cumsum(np.bincount(cam, minlength=problem.camera_count))])
    point2D = np.empty(problem.observation_count, dtype=np.int64)
    for k in range(problem.camera_count):
        params = [float(problem.focal_px[k]), 0.0, 0.0, float(problem.k1[k]), float(problem.k2[k])]
        rec.add_camera_with_trivial_rig(pycolmap.Camera(model="RADIAL", width=side, height=side, params=params,
                                                        camera_id=k + 1))
        rows = order[starts[k]:starts[k + 1]]
        point2D[rows] = np.arange(rows.size)
        image = pycolmap.Image(name=str(k), keypoints=np.ascontiguousarray(xy[rows]), camera_id=k + 1, image_id=k + 1)
        rec.add_image_with_trivial_frame(image, pycolmap.Rigid3d(pycolmap.Rotation3d(R[k]), t[k].copy()))
    by_point = np.argsort(problem.observation_point, kind="stable")
    pstarts = np.concatenate([[0], np.cumsum(np.bincount(problem.observation_point, minlength=problem.point_count))])
    image_of, point2D_of = (cam[by_point] + 1).tolist(), point2D[by_point].tolist()
    Element = pycolmap.TrackElement
    for j in range(problem.point_count):
        track = pycolmap.Track([Element(image_of[m], point2D_of[m]) for m in range(pstarts[j], pstarts[j + 1])])
        rec.add_point3D_with_id(j + 1, pycolmap.Point3D(xyz=problem.points_in_world[j].copy(), track=track))
    return rec


def _solution_of(rec: Any, problem: SfmProblem) -> SfmProblem:
    """The reconstruction's cameras and points back in BAL's conventions."""
    poses = [rec.image(k + 1).cam_from_world() for k in range(problem.camera_count)]
    R = _R_COLMAP_FROM_BAL @ np.array([pose.rotation.matrix() for pose in poses])
    t = np.array([pose.translation for pose in poses]) @ _R_COLMAP_FROM_BAL
    params = np.array([rec.camera(k + 1).params for k in range(problem.camera_count)])
    points = np.array([rec.point3D(j + 1).xyz for j in range(problem.point_count)])
    return solved(problem, log_so3(R), t, params[:, 0], params[:, 3], params[:, 4], points)


def _pycolmap_options(linear_solver: str, max_iterations: int) -> Any:
    pycolmap = _module("pycolmap")
    options = pycolmap.BundleAdjustmentOptions()
    options.refine_focal_length = True
    options.refine_extra_params = True  # k1, k2
    options.refine_principal_point = False  # BAL's is the origin of its image coordinates
    options.refine_rig_from_world = True
    options.refine_points3D = True
    options.print_summary = False
    options.ceres.auto_select_solver_type = False  # else COLMAP picks the solver by the number of images
    _configure(options.ceres.solver_options, linear_solver, max_iterations)
    return options


def _iterations(summary: Any) -> int:
    """Ceres's steps after iteration 0 (the evaluation at the start, which it counts as one)."""
    return int(summary.num_successful_steps) + int(summary.num_unsuccessful_steps) - 1


def solve_bal_pycolmap(problem: SfmProblem, *, linear_solver: str = "dense_schur", repeat: int = 1,
                       max_iterations: int = MAX_ITERATIONS) -> CeresBalRun:
    """COLMAP's bundle adjuster on ``problem`` in BAL's model, best of ``repeat`` solves
    (each on a fresh reconstruction; the time is ``adjuster.solve()``, the building and
    Ceres's problem setup outside it). Refines every pose, point, f, k1 and k2, the principal
    point fixed at BAL's origin; no gauge of COLMAP's own. ``BehindCameraError`` where a point
    lies behind a camera at the start or at COLMAP's solution."""
    pycolmap = _module("pycolmap")
    _refuse_behind(problem, "at the start")
    options = _pycolmap_options(linear_solver, max_iterations)

    def attempt() -> tuple[Any, Any, float]:
        rec = _reconstruction(problem)
        config = pycolmap.BundleAdjustmentConfig()
        for k in range(problem.camera_count):
            config.add_image(k + 1)
        config.fix_gauge(pycolmap.BundleAdjustmentGauge.UNSPECIFIED)
        adjuster = pycolmap.create_default_bundle_adjuster(options, config, rec)
        t0 = time.perf_counter()
        summary = adjuster.solve()
        return rec, summary, time.perf_counter() - t0

    (rec, summary, _), times = fastest(repeat, attempt, lambda out: out[2])
    solution = _solution_of(rec, problem)
    _refuse_behind(solution, "at COLMAP's solution")
    cs = summary.ceres_summary
    return CeresBalRun("pycolmap", str(cs.linear_solver_type_used).split(".")[-1], int(cs.num_threads_used),
                       float(cs.initial_cost), float(cs.final_cost), _iterations(cs), min(times), times, True,
                       str(cs.termination_type).split(".")[-1], str(cs.message), solution)


def snavely_jacobians(r: np.ndarray, t: np.ndarray, camera: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, ...]:
    """BAL's image points (n, 2) px of one point ``X`` (3,) in n cameras, with their
    Jacobians (n, 2, 9) by the camera block ``(r, t, f, k1, k2)`` and (n, 2, 3) by X.

    ``dP/dr = -Exp(r) [X]x Jr(r)`` (``Exp(r + dr) = Exp(r) Exp(Jr dr)``), ``dP/dt = I``,
    ``dP/dX = Exp(r)``; ``dp/dP = -1/P_z [[1, 0, p_x], [0, 1, p_y]]``; the image point's
    ``d/dp = f (radial I + 2 (k1 + 2 k2 |p|²) p pᵀ)``."""
    from ba.conventions.rotation.so3 import right_jacobian_so3

    f, k1, k2 = camera[:, 0], camera[:, 1], camera[:, 2]
    R = exp_so3(r)
    P = R @ X + t
    predicted, p, rho2, radial = _project(P, f, k1, k2)
    n = P.shape[0]
    dp_dP = np.zeros((n, 2, 3))
    dp_dP[:, 0, 0] = dp_dP[:, 1, 1] = 1.0
    dp_dP[:, :, 2] = p
    dp_dP *= (-1.0 / P[:, 2])[:, None, None]
    slope = 2.0 * (k1 + 2.0 * k2 * rho2)
    d_dp = f[:, None, None] * (radial[:, None, None] * np.eye(2) + slope[:, None, None] * p[:, :, None] * p[:, None, :])
    d_dP = d_dp @ dp_dP
    d_camera = np.empty((n, 2, 9))
    d_camera[:, :, 0:3] = d_dP @ (-R @ skew(X)) @ right_jacobian_so3(r)
    d_camera[:, :, 3:6] = d_dP
    d_camera[:, :, 6] = radial[:, None] * p
    d_camera[:, :, 7] = (f * rho2)[:, None] * p
    d_camera[:, :, 8] = (f * rho2**2)[:, None] * p
    return predicted, d_camera, d_dP @ R


def _snavely_cost(pyceres: Any, observed_xy_px: np.ndarray) -> Any:
    """A pyceres cost function of one point seen by n different cameras: parameter blocks the
    point (3) and the n camera blocks ``(r, t, f, k1, k2)`` (9 each), 2n residuals, BAL's
    predicted minus observed image points (one block per point: one Python call for all its
    observations, and still one point block per residual block, as the Schur solvers need)."""
    n = observed_xy_px.shape[0]
    observed = observed_xy_px.ravel()

    class SnavelyPointCost(pyceres.CostFunction):
        def __init__(self) -> None:
            super().__init__()
            self.set_num_residuals(2 * n)
            self.set_parameter_block_sizes([3] + [9] * n)

        def Evaluate(self, parameters: list[np.ndarray], residuals: np.ndarray, jacobians: Any) -> bool:
            cameras = np.array(parameters[1:])
            predicted, d_camera, d_point = snavely_jacobians(cameras[:, 0:3], cameras[:, 3:6], cameras[:, 6:9],
                                                              parameters[0])
            residuals[:] = predicted.ravel() - observed
            if jacobians is not None:
                if jacobians[0] is not None:
                    jacobians[0][:] = d_point.reshape(-1)
                for i in range(n):
                    if jacobians[i + 1] is not None:
                        block = np.zeros((n, 2, 9))
                        block[i] = d_camera[i]
                        jacobians[i + 1][:] = block.reshape(-1)
            return True

    return SnavelyPointCost()


def _point_groups(problem: SfmProblem) -> list[np.ndarray]:
    """The observations grouped into residual blocks: per point, and apart where a point has
    more than one observation in the same camera (a parameter block may occur once in a
    residual block)."""
    m = np.lexsort((problem.observation_camera, problem.observation_point))
    key = problem.observation_point[m] * problem.camera_count + problem.observation_camera[m]
    run_start = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    rank = np.arange(m.size) - np.repeat(run_start, np.diff(np.append(run_start, m.size)))
    groups = np.lexsort((rank, problem.observation_point[m]))
    m = m[groups]
    block = problem.observation_point[m] * (int(rank.max(initial=0)) + 1) + rank[groups]
    cuts = np.flatnonzero(block[1:] != block[:-1]) + 1
    return np.split(m, cuts)


def solve_bal_pyceres(problem: SfmProblem, *, linear_solver: str = "dense_schur",
                      max_iterations: int = MAX_ITERATIONS) -> CeresBalRun:
    """Ceres through pyceres on ``problem`` with BAL's cost in Python (points behind a camera
    keep BAL's residual): one solve, a reference of the final cost, not of time. The camera
    blocks are BAL's 9 numbers ``(r, t, f, k1, k2)`` as Ceres's BAL example has them."""
    pyceres = _module("pyceres")
    cameras = np.hstack([problem.rotation_vector_camera_from_world, problem.translation_camera_from_world,
                         problem.focal_px[:, None], problem.k1[:, None], problem.k2[:, None]])
    camera_blocks = [np.array(row) for row in cameras]
    point_blocks = [np.array(row) for row in problem.points_in_world]
    ceres_problem = pyceres.Problem()
    for rows in _point_groups(problem):
        cost = _snavely_cost(pyceres, problem.observation_xy_px[rows])
        blocks = [point_blocks[int(problem.observation_point[rows[0]])]]
        ceres_problem.add_residual_block(cost, None, blocks + [camera_blocks[c] for c in problem.observation_camera[rows]])
    options = pyceres.SolverOptions()
    _configure(options, linear_solver, max_iterations)
    summary = pyceres.SolverSummary()
    t0 = time.perf_counter()
    pyceres.solve(options, ceres_problem, summary)
    seconds = time.perf_counter() - t0
    adjusted = np.array(camera_blocks)
    solution = solved(problem, adjusted[:, 0:3], adjusted[:, 3:6], adjusted[:, 6], adjusted[:, 7], adjusted[:, 8],
                      np.array(point_blocks))
    return CeresBalRun("pyceres", str(summary.linear_solver_type_used).split(".")[-1], int(summary.num_threads_used),
                       float(summary.initial_cost), float(summary.final_cost), _iterations(summary), seconds,
                       (seconds,), False, str(summary.termination_type).split(".")[-1], str(summary.message), solution)


def solve_bal(problem: SfmProblem, *, linear_solver: str = "dense_schur", repeat: int = 1,
              max_iterations: int = MAX_ITERATIONS) -> CeresBalRun:
    """``solve_bal_pycolmap`` (timed, best of ``repeat``), or ``solve_bal_pyceres`` (one
    solve, not a timing reference) where a point lies behind a camera at the start."""
    if behind_camera(problem).any():
        return solve_bal_pyceres(problem, linear_solver=linear_solver, max_iterations=max_iterations)
    return solve_bal_pycolmap(problem, linear_solver=linear_solver, repeat=repeat, max_iterations=max_iterations)
