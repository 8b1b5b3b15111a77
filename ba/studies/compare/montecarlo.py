"""The Monte Carlo study: the comparison repeated over noise draws and perturbed starts.

A parametric bootstrap around the manifold solution: the observations are predicted from it
and given normal errors of their own σ (image coordinates, control coordinates, a-priori
centres), the start is that solution perturbed, and every parameterisation adjusts each
drawn block. Each run is a task of its own with its own random stream
(``numpy.random.SeedSequence([seed, run])``), so the numbers do not depend on how many
workers run them, or where: any ``concurrent.futures.Executor`` will do (local processes by
default; a Dask ``distributed.Client.get_executor()`` or a Ray pool the same way).
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ba.adjustment import AdjustOptions, adjust
from ba.block.model import Block, Observations, Points
from ba.conventions import rotation as rot
from ba.errors import InputError
from ba.geometry.collinearity import predict_measured
from ba.studies.compare.runs import ALL, ComparisonError, common_start, parse_rotations

__all__ = ["MonteCarlo", "monte_carlo", "failure_kind"]

#: one run of one parameterisation: (name, converged, iterations, sigma0, reason of a failure)
RunOutcome = tuple[str, bool, int, float, str]


@dataclass(frozen=True, eq=False)
class MonteCarlo:
    """What ``monte_carlo`` gives. ``per_rotation``: parameterisation -> ``converged`` (runs,)
    bool, ``iterations`` (runs,) int and ``sigma0`` (runs,) float of every run in run order,
    ``failure_rate`` and ``failures`` (``failure_kind`` -> count); ``perturbation``: the σ of
    the start's perturbation, ``center_m``, ``angle_deg`` and ``point_m``."""

    rotations: tuple[str, ...]
    runs: int
    seed: int
    per_rotation: dict[str, dict[str, Any]]
    perturbation: dict[str, float]

    def summary_rows(self) -> list[dict[str, Any]]:
        """Per parameterisation: runs, converged, failure rate, the least, median, mean and
        largest iterations of the converged runs (None where none converged) and the failures."""
        out = []
        for name in self.rotations:
            e = self.per_rotation[name]
            it = np.array([i for i, c in zip(e["iterations"], e["converged"]) if c], dtype=float)
            out.append({"rotation": name, "runs": self.runs, "converged": int(sum(e["converged"])),
                        "failure_rate": e["failure_rate"],
                        "iterations_min": int(it.min()) if it.size else None,
                        "iterations_median": float(np.median(it)) if it.size else None,
                        "iterations_mean": float(it.mean()) if it.size else None,
                        "iterations_max": int(it.max()) if it.size else None,
                        "failures": e["failures"]})
        return out


def _predicted_pixels(block: Block, centers: np.ndarray, M: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 2) px: where the observations of ``block`` would be measured with the centres (n, 3)
    m, rotations ``M`` (n, 3, 3) and points (P, 3) m, each camera's distortion applied."""
    obs = block.observations
    out = np.full((len(obs), 2), np.nan)
    cam_of = block.images.camera
    for cid in block.cameras:
        cam = block.interior_orientation(cid, needed_by="the Monte Carlo prediction")
        sel = np.isin(obs.image, np.flatnonzero(cam_of == cid))
        if np.any(sel):
            pr = predict_measured(points[obs.point[sel]], centers[obs.image[sel]], M[obs.image[sel]], interior=cam)
            out[sel] = cam.pixel_from_photo(pr.photo_mm)
    return out


def _draw(task: dict[str, Any]) -> Block:
    """The block of one Monte Carlo run: observations predicted from the truth plus normal
    errors of their σ, start values perturbed from the truth."""
    block, (C, M, P) = task["block"], task["truth"]
    g = np.random.default_rng(np.random.SeedSequence([task["seed"], task["run"]]))
    obs = block.observations
    pix = task["pixels"] + obs.sigma_px[:, None] * g.standard_normal((len(obs), 2))
    pts = block.points
    s = pts.sigma
    noise = np.where(np.isfinite(s) & (s > 0), s, 0.0) * g.standard_normal(P.shape)
    surveyed = np.where(pts.role[:, None] != "tie", P + noise, np.nan)
    pert = task["perturbation"]
    approx_pts = np.where(pts.role[:, None] == "tie", P + pert["point_m"] * g.standard_normal(P.shape), surveyed)
    n = len(C)
    C0 = C + pert["center_m"] * g.standard_normal((n, 3))
    dtheta = math.radians(pert["angle_deg"]) * g.standard_normal((n, 3))
    M0 = np.swapaxes(rot.exp_so3(dtheta), 1, 2) @ M  # R_start = R_true Exp(δθ)
    im = block.images
    sc = im.sigma_center
    c_prior_noise = np.where(np.isfinite(sc) & (sc > 0), sc, 0.0) * g.standard_normal((n, 3))
    centers = np.where(np.isfinite(sc), C + c_prior_noise, C0)  # an a-priori centre is an observation
    par = block.rotation
    params = rot.from_matrix(M0, par, warn=False).reshape(n, par.size)
    images = replace(im, center_in_object=centers, rotation_params=params,
                     sigma_rotation=np.full(params.shape, np.nan))
    points = Points.build(pts.id, pts.role, np.where(pts.role[:, None] == "tie", approx_pts, surveyed), pts.sigma, pts.label)
    observations = Observations.build(obs.image, obs.point, pix, obs.sigma_px)
    return block.replace(images=images, points=points, observations=observations, imu=None, gnss=None, mounting=None)


def _monte_carlo_run(task: dict[str, Any]) -> list[RunOutcome]:
    """One Monte Carlo run (a task for any executor): the outcome of every parameterisation
    on the same drawn block."""
    b = _draw(task)
    out: list[RunOutcome] = []
    for name in task["rotations"]:
        opts = replace(task["options"], rotation=name, zero=task["zero"], covariance="none", progress=False)
        try:
            r = adjust(b, opts)
            out.append((name, bool(r.converged), int(r.iterations), float(r.sigma0), "" if r.converged else r.reason))
        except Exception as exc:  # noqa: BLE001 - a run that cannot even start is a failure of that run
            out.append((name, False, 0, float("nan"), f"{type(exc).__name__}: {exc}"))
    return out


def failure_kind(reason: str) -> str:
    """The kind of a failure in the summary: ``singular``, ``rank defect``, ``iteration
    limit``, or the start of the reason."""
    if reason.startswith("rank defect: the rotation parameters"):
        return "singular"
    if reason.startswith("rank defect"):
        return "rank defect"
    if reason.startswith("not converged after"):
        return "iteration limit"
    return reason.split(":")[0][:60]


def _run_tasks(tasks: list[dict[str, Any]], executor: Executor | None, workers: int | None,
               progress: bool) -> list[list[RunOutcome]]:
    """The outcomes of every task, in task order: in this process (``workers`` 1 or one
    task), on ``executor``, or on ``workers`` spawned local processes."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc="monte carlo", unit="run")
    results: list[list[RunOutcome]] = [[] for _ in tasks]
    try:
        if executor is None and (workers == 1 or len(tasks) == 1):
            for k, t in enumerate(tasks):
                results[k] = _monte_carlo_run(t)
                if bar:
                    bar.update(1)
            return results
        own = executor is None
        # spawn: a fresh interpreter per worker (no forked BLAS or numba threads)
        pool = executor or ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1,
                                               mp_context=multiprocessing.get_context("spawn"))
        try:
            futures = {pool.submit(_monte_carlo_run, t): k for k, t in enumerate(tasks)}
            for f in as_completed(futures):
                results[futures[f]] = f.result()
                if bar:
                    bar.update(1)
        finally:
            if own:
                pool.shutdown()
        return results
    finally:
        if bar:
            bar.close()


def _per_rotation(names: tuple[str, ...], results: list[list[RunOutcome]], runs: int) -> dict[str, dict[str, Any]]:
    per = {}
    for name in names:
        entries = [next(e for e in res if e[0] == name) for res in results]
        conv = [e[1] for e in entries]
        fails: dict[str, int] = {}
        for e in entries:
            if not e[1]:
                kind = failure_kind(e[4])
                fails[kind] = fails.get(kind, 0) + 1
        per[name] = {"converged": conv, "iterations": [e[2] for e in entries], "sigma0": [e[3] for e in entries],
                     "failure_rate": 1.0 - sum(conv) / runs, "failures": fails}
    return per


def monte_carlo(block: Block, rotations: str | Sequence[str] = ALL, *, runs: int, seed: int, zero: str | None = None,
                options: AdjustOptions | None = None, executor: Executor | None = None, workers: int | None = None,
                progress: bool = False, perturb_center_m: float | None = None, perturb_angle_deg: float = 1.0,
                perturb_point_m: float | None = None) -> MonteCarlo:
    """``runs`` noise draws and perturbed starts around the manifold solution of ``block``,
    each adjusted with every parameterisation of ``rotations``.

    executor: any ``concurrent.futures.Executor`` (its ``submit``); None: ``workers`` local
    processes (default: the CPU count; 1 runs in this process). The perturbations of the
    start: σ of the centres (default 1 % of the median distance from the images to their
    points), of the rotations (a right perturbation in the photo frame, default 1°), of the
    tie points (default as the centres).
    """
    if runs < 1:
        raise InputError(f"runs: expected at least 1, got {runs}")
    names = parse_rotations(rotations)
    base = replace(options or AdjustOptions(), progress=False, covariance="none", condition_number=False)
    ref = adjust(common_start(block), replace(base, rotation="manifold"))
    if not ref.converged:
        raise ComparisonError(f"the manifold run does not converge ({ref.reason}): there is no solution to draw around")
    C, M, P = ref.block.images.center_in_object, ref.block.M(), ref.block.points.coordinates
    obs = block.observations
    scale = float(np.median(np.linalg.norm(P[obs.point] - C[obs.image], axis=1))) if len(obs) else 1.0
    center_m = perturb_center_m if perturb_center_m is not None else 0.01 * scale
    pert = {"center_m": center_m, "angle_deg": perturb_angle_deg,
            "point_m": perturb_point_m if perturb_point_m is not None else center_m}
    plain = block.replace(imu=None, gnss=None, mounting=None)
    pixels = _predicted_pixels(plain, C, M, P)
    tasks = [{"block": plain, "truth": (C, M, P), "pixels": pixels, "seed": int(seed), "run": k, "rotations": names,
              "zero": zero or "aerial", "options": replace(base, imu=False, gnss=False), "perturbation": pert}
             for k in range(runs)]
    results = _run_tasks(tasks, executor, workers, progress)
    return MonteCarlo(names, runs, int(seed), _per_rotation(names, results, runs), pert)
