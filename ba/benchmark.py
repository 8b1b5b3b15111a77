"""ba against COLMAP's bundle adjuster (pycolmap) on the same synthetic aerial block.

``run_benchmark`` generates the block in memory (``ba.synth``), runs ``ba.adjust`` and
pycolmap's Ceres bundle adjuster from the same start in one process, timing each, and
compares the two solutions; ``scripts/benchmark.py`` parses the arguments and prints.

The setup both solvers run identically:

* the block: ``generate_aerial`` with the default camera (no distortion), control on the
  perimeter, the observed block's perturbed approximate exterior orientation (5 m, 1°) and tie
  coordinates (2 m) as the start, image noise 0.5 px;
* control: pycolmap's adjuster has no weighted point priors, so the control points are held
  fixed in both: generated with σ = 0 (their surveyed coordinates are then the true ones), a
  constant point3D in COLMAP, a fixed control point in ``ba`` (its prior at 1e-7 m); the datum
  is by control in both (COLMAP's own gauge fixing is off). Check points are free points in
  both;
* the same model: pinhole cameras held constant, every observation with the same σ, no
  robust loss; COLMAP's residuals are pixels, ``ba``'s pixels / σ, the same minimum;
* both converged tightly: ``ba`` at its default tolerance, pycolmap at a function, gradient
  and parameter tolerance of 1e-12 and at most 200 iterations.

Timing: ``ba``'s solve is ``AdjustmentResult.seconds["solve"]`` (the Levenberg-Marquardt loop
from the built graph to the adjusted values); its graph building (``prepare`` + ``graph``) is
reported apart. pycolmap's solve is ``adjuster.solve()``; building the reconstruction and
setting up the adjuster (the Ceres problem) are reported apart. Neither building time is in
the ratio. Each solver's peak memory is measured in a fresh subprocess: the peak resident set
size during the run (model building and solve) above the resident set size before it, with
the block already in memory (Linux: ``/proc/self/clear_refs`` resets the peak).
"""

from __future__ import annotations

import gc
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ba.block import Block
from ba.collinearity import project_observations

__all__ = [
    "BLOCK_SIZES",
    "SolverRun",
    "BenchmarkResult",
    "benchmark_block",
    "reprojection_rms_px",
    "run_ba",
    "run_colmap",
    "compare_solutions",
    "measure_memory",
    "run_benchmark",
    "run_one",
    "iteration_scaling",
]

#: images -> (strips, images per strip, tie points)
BLOCK_SIZES = {20: (2, 10, 4000), 100: (5, 20, 20000), 400: (10, 40, 100000)}
#: the largest difference of the projection centres at which the comparison is fair
CENTER_TOLERANCE_M = 1e-3


def benchmark_block(images: int = 100, seed: int = 1) -> Block:
    """The observed synthetic aerial block of ``images`` images (20, 100 or 400), control fixed."""
    from ba.synth import AerialSpec, NoiseSpec, generate_aerial

    if images not in BLOCK_SIZES:
        raise ValueError(f"images: expected one of {', '.join(map(str, BLOCK_SIZES))}, got {images!r}")
    strips, per_strip, ties = BLOCK_SIZES[images]
    syn = generate_aerial(AerialSpec(strips=strips, images_per_strip=per_strip, tie_points=ties),
                          NoiseSpec(sigma_control_m=(0.0, 0.0, 0.0), sigma_check_m=(0.02, 0.02, 0.03)), seed=seed)
    return syn.observed


def reprojection_rms_px(block: Block, centers_in_object, R_photo_from_object, points_in_object) -> float:
    """RMS of the residual components (u and v) of every observation of ``block`` for the
    given solution, by ``ba``'s collinearity equations (cameras without distortion)."""
    obs = block.observations
    sq = 0.0
    cam_rows = {cid: np.flatnonzero(block.images.camera == cid) for cid in block.cameras}
    for cid, cam in block.cameras.items():
        sel = np.isin(obs.image, cam_rows[cid])
        if not np.any(sel):
            continue
        proj = project_observations(points_in_object, centers_in_object, R_photo_from_object,
                                    image_index=obs.image[sel], point_index=obs.point[sel],
                                    principal_distance_mm=cam.principal_distance_mm,
                                    principal_point_mm=cam.principal_point_mm)
        sq += float(np.sum((cam.pixel_from_photo(proj.photo_mm) - obs.pixel_px[sel]) ** 2))
    return math.sqrt(sq / (2 * len(obs))) if len(obs) else float("nan")


@dataclass(eq=False)
class SolverRun:
    """One solver on the benchmark block: the best of ``repeat`` runs.

    seconds_solve / seconds_build: best solve time and the building time of that run
    (``build`` holds the parts). solve_times: every run's solve time.
    """

    name: str
    seconds_solve: float
    seconds_build: float
    build: dict
    solve_times: list
    iterations: int
    rms_px: float
    converged: bool
    note: str
    centers_in_object: np.ndarray
    R_photo_from_object: np.ndarray
    points_in_object: np.ndarray
    extra: dict = field(default_factory=dict)


#: ba's path in the benchmark: "bulk" (the default solver) or "gtsam" (gtsam's elimination)
SOLVER_PATH = "bulk"


def _ba_options(rotation: str, path: str | None = None):
    from ba.adjust import AdjustOptions

    return AdjustOptions(rotation=rotation, covariance="none", solver=path or SOLVER_PATH)


def run_ba(block: Block, rotation: str = "manifold", repeat: int = 1) -> SolverRun:
    """``ba.adjust(block, AdjustOptions(rotation=rotation, covariance="none"))``, best of ``repeat``."""
    from ba.adjust import adjust

    best, times = None, []
    for _ in range(max(1, repeat)):
        gc.collect()
        t0 = time.perf_counter()
        res = adjust(block, _ba_options(rotation))
        total = time.perf_counter() - t0
        times.append(res.seconds["solve"])
        if best is None or res.seconds["solve"] < best[0].seconds["solve"]:
            best = (res, total)
        del res
    res, total = best
    adj = res.block
    M = adj.M()
    rms = reprojection_rms_px(block, adj.images.center_in_object, M, adj.points.coordinates)
    build = {"prepare": res.seconds["prepare"], "graph": res.seconds["graph"], "adjust_total": total}
    label = rotation if SOLVER_PATH == "bulk" else f"{rotation}, gtsam's elimination"
    return SolverRun(f"ba ({label})", res.seconds["solve"], res.seconds["prepare"] + res.seconds["graph"], build, times,
                     res.iterations, rms, res.converged, res.reason, adj.images.center_in_object.copy(), M,
                     adj.points.coordinates.copy(), {"sigma0": res.sigma0})


def run_colmap(block: Block, repeat: int = 1, *, threads: int = -1, tolerance: float = 1e-12,
               max_iterations: int = 200) -> SolverRun:
    """pycolmap's bundle adjuster on the reconstruction of ``block`` (control held constant),
    best of ``repeat`` (each on a fresh reconstruction)."""
    from ba.colmap import arrays_from_reconstruction, bundle_adjust, bundle_adjustment_options, reconstruction_from_block

    options = bundle_adjustment_options(tolerance=tolerance, max_iterations=max_iterations, threads=threads)
    control = np.flatnonzero(block.points.is_control)
    best, times = None, []
    for _ in range(max(1, repeat)):
        gc.collect()
        t0 = time.perf_counter()
        model = reconstruction_from_block(block)
        t_rec = time.perf_counter() - t0
        solve = bundle_adjust(model, constant_points=control, options=options)
        times.append(solve.seconds_solve)
        if best is None or solve.seconds_solve < best[1].seconds_solve:
            best = (model, solve, t_rec)
        else:
            del model
    model, solve, t_rec = best
    t0 = time.perf_counter()
    arr = arrays_from_reconstruction(model.reconstruction, len(block.images), len(block.points))
    t_read = time.perf_counter() - t0
    rms = reprojection_rms_px(block, arr.centers_in_object, arr.R_photo_from_object, arr.points_in_object)
    build = {"reconstruction": t_rec, "adjuster_setup": solve.seconds_setup, "read_back": t_read}
    note = f"{solve.termination}: {solve.message}"
    return SolverRun("pycolmap", solve.seconds_solve, t_rec + solve.seconds_setup, build, times, solve.iterations, rms,
                     solve.usable and solve.termination == "CONVERGENCE", note, arr.centers_in_object,
                     arr.R_photo_from_object, arr.points_in_object,
                     {"threads": solve.threads, "linear_solver": solve.linear_solver, "linear_solves": solve.linear_solves,
                      "ceres_rms_px": solve.rms_px})


def compare_solutions(a: SolverRun, b: SolverRun, block: Block) -> dict:
    """Largest differences of two solutions: projection centres (m), rotations (rad, the
    angle of M_a M_bᵀ), free points (m), and of the RMS (px)."""
    dc = float(np.max(np.linalg.norm(a.centers_in_object - b.centers_in_object, axis=1)))
    rel = np.einsum("nij,nkj->nik", a.R_photo_from_object, b.R_photo_from_object)
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    # arccos loses precision near 0: the angle from the skew part instead
    skew = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], axis=1)
    angle = np.arctan2(0.5 * np.linalg.norm(skew, axis=1), cos)
    free = ~block.points.is_control
    dp = float(np.max(np.linalg.norm(a.points_in_object[free] - b.points_in_object[free], axis=1))) if free.any() else 0.0
    return {"center_m": dc, "rotation_rad": float(np.max(angle)), "point_m": dp, "rms_px": abs(a.rms_px - b.rms_px)}


# --------------------------------------------------------------------------------------
# memory, in fresh subprocesses


def _status_kb(field_name: str) -> int | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field_name + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def _reset_peak() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _measure(run):
    """``run()`` with the resident set size before it and the peak during it, in kB."""
    import resource

    gc.collect()
    before_kb = _status_kb("VmRSS")
    reset = _reset_peak()
    t0 = time.perf_counter()
    out = run()
    seconds = time.perf_counter() - t0
    peak_kb = _status_kb("VmHWM") if reset else None
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux
    return out, {"rss_before_kb": before_kb, "peak_kb": peak_kb, "peak_reset": reset, "maxrss_kb": maxrss,
                 "seconds": seconds}


def _memory_mb(m: dict) -> dict:
    before = m["rss_before_kb"]
    peak = m["peak_kb"] if m["peak_reset"] and m["peak_kb"] is not None else m["maxrss_kb"]
    return {"rss_before_mb": before / 1024 if before else float("nan"), "peak_mb": peak / 1024,
            "increase_mb": (peak - before) / 1024 if before else float("nan"), "peak_reset": m["peak_reset"],
            "seconds": m["seconds"]}


def _memory_child(args_json: str) -> None:
    """In a fresh process: build the block, import the solver, then measure the solver's run
    (model building and solve); prints the figures as JSON."""
    args = json.loads(args_json)
    block = benchmark_block(args["images"], args["seed"])
    if args["solver"] == "ba":
        import gtsam  # noqa: F401 - imported before the baseline (the solver imports it lazily)

        import ba.engine  # noqa: F401 - and the bulk solver with its compiled kernels, as pycolmap is imported
        from ba.adjust import adjust
        from ba.kernels import warm_up

        warm_up()  # numba's kernels loaded before the baseline, as pycolmap's library is at its import

        run = lambda: adjust(block, _ba_options(args["rotation"], args.get("path")))  # noqa: E731
    else:
        import pycolmap  # noqa: F401

        from ba.colmap import arrays_from_reconstruction, bundle_adjust, bundle_adjustment_options, reconstruction_from_block

        def run():
            model = reconstruction_from_block(block)
            bundle_adjust(model, constant_points=np.flatnonzero(block.points.is_control),
                          options=bundle_adjustment_options(threads=args["threads"]))
            return arrays_from_reconstruction(model.reconstruction, len(block.images), len(block.points))
    _, m = _measure(run)
    print(json.dumps(m))


def measure_memory(solver: str, images: int, seed: int = 1, rotation: str = "manifold", threads: int = -1) -> dict:
    """Peak memory of one solver's run (``ba`` or ``colmap``) in a fresh Python process.

    Returns ``rss_before_mb`` (the block in memory, the solver imported), ``peak_mb`` (the
    process's peak resident set size during the run) and ``increase_mb`` (their difference);
    where the peak cannot be reset (not Linux), ``peak_mb`` is the process's lifetime peak.
    """
    if solver not in ("ba", "colmap"):
        raise ValueError(f"solver: expected 'ba' or 'colmap', got {solver!r}")
    args = json.dumps({"solver": solver, "images": images, "seed": seed, "rotation": rotation, "threads": threads,
                       "path": SOLVER_PATH})
    code = f"from ba.benchmark import _memory_child; _memory_child({args!r})"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"memory run of {solver} failed: {proc.stderr.strip().splitlines()[-1:]}")
    return _memory_mb(json.loads(proc.stdout.strip().splitlines()[-1]))


# --------------------------------------------------------------------------------------


@dataclass(eq=False)
class BenchmarkResult:
    """What ``run_benchmark`` measured. ``ba``: the runs of ``ba`` by rotation (the requested
    one last); ``differences``: ``compare_solutions`` of each against pycolmap;
    ``memory``: solver -> ``measure_memory`` (empty when not measured)."""

    images: int
    seed: int
    rotation: str
    block_summary: dict
    seconds_generate: float
    ba: dict
    colmap: SolverRun
    differences: dict
    memory: dict

    @property
    def ratio(self) -> float:
        """ba's solve time (requested rotation) / pycolmap's solve time."""
        return self.ba[self.rotation].seconds_solve / self.colmap.seconds_solve

    @property
    def fair(self) -> bool:
        """Every ba solution's projection centres within 1 mm of pycolmap's."""
        return all(d["center_m"] < CENTER_TOLERANCE_M for d in self.differences.values())

    def lines(self) -> list[str]:
        s = self.block_summary
        out = [
            f"block: {s['images']} images ({s['strips']} strips x {s['per_strip']}), {s['points']} points "
            f"({s['tie']} tie, {s['control']} control, {s['check']} check), {s['observations']} observations; "
            f"seed {self.seed}; generated in {self.seconds_generate:.2f} s",
            "setup: start from the observed block's approximate EO and tie coordinates; control points held fixed in "
            "both solvers (pycolmap: constant points3D; ba: sigma 0), datum by control; cameras fixed, no distortion, "
            "no robust loss",
        ]
        for rot_name, run in self.ba.items():
            b = run.build
            out.append(
                f"{run.name}: solve {run.seconds_solve:.3f} s (best of {len(run.solve_times)}: "
                f"{' '.join(f'{t:.3f}' for t in run.solve_times)}), graph building {run.seconds_build:.3f} s "
                f"(prepare {b['prepare']:.3f} + graph {b['graph']:.3f}; adjust() total {b['adjust_total']:.3f} s), "
                f"iterations {run.iterations}, RMS {run.rms_px:.9f} px, "
                f"{'converged' if run.converged else 'NOT converged'} ({run.note})")
        c = self.colmap
        b = c.build
        out.append(
            f"{c.name}: solve {c.seconds_solve:.3f} s (best of {len(c.solve_times)}: "
            f"{' '.join(f'{t:.3f}' for t in c.solve_times)}), reconstruction building {c.seconds_build:.3f} s "
            f"(reconstruction {b['reconstruction']:.3f} + adjuster setup {b['adjuster_setup']:.3f}; read back "
            f"{b['read_back']:.3f} s), iterations {c.iterations} (linear solves {c.extra['linear_solves']}), "
            f"RMS {c.rms_px:.9f} px, {c.extra['linear_solver']}, {c.extra['threads']} thread(s), {c.note}")
        for rot_name, d in self.differences.items():
            out.append(
                f"largest difference ba ({rot_name}) - pycolmap: projection centres {d['center_m']:.3g} m, rotations "
                f"{d['rotation_rad']:.3g} rad, free points {d['point_m']:.3g} m, RMS {d['rms_px']:.3g} px")
            if d["center_m"] >= CENTER_TOLERANCE_M:
                out.append(f"WARNING: the projection centres of ba ({rot_name}) and pycolmap differ by "
                           f"{d['center_m']:.3g} m (>= 1 mm): the solvers did not reach the same solution, the time "
                           "ratio is not at equal accuracy")
        if self.memory:
            parts = []
            for name, m in self.memory.items():
                parts.append(f"{name} {m['increase_mb']:.0f} MB (peak RSS {m['peak_mb']:.0f} MB, "
                             f"{m['rss_before_mb']:.0f} MB before)")
            out.append("peak memory above the block in memory (fresh subprocess each, model building and solve): "
                       + "; ".join(parts))
        if self.rotation != "manifold":
            r = self.ba[self.rotation].seconds_solve / self.ba["manifold"].seconds_solve
            out.append(f"ratio_{self.rotation}_to_manifold: {r:.3f}")
        out.append(f"ratio_to_pycolmap: {self.ratio:.3f}")
        return out


def _summary(block: Block, images: int) -> dict:
    strips, per_strip, _ = BLOCK_SIZES[images]
    role = block.points.role
    return {"images": len(block.images), "strips": strips, "per_strip": per_strip, "points": len(block.points),
            "tie": int(np.sum(role == "tie")), "control": int(np.sum(role == "control")),
            "check": int(np.sum(role == "check")), "observations": len(block.observations)}


def run_benchmark(images: int = 100, rotation: str = "manifold", seed: int = 1, repeat: int = 1, *,
                  memory: bool = True, colmap_threads: int = -1, solvers=("ba", "colmap")) -> BenchmarkResult:
    """Generate the block, run both solvers (``repeat`` times each, interleaved, the best
    taken), compare the solutions and, with ``memory``, measure each solver's peak memory in a
    subprocess. ``rotation`` other than ``manifold`` runs the manifold too, for the ratio."""
    from ba.adjust import AdjustOptions

    AdjustOptions(rotation=rotation)  # validates the name before any work
    t0 = time.perf_counter()
    block = benchmark_block(images, seed)
    t_gen = time.perf_counter() - t0
    rotations = ["manifold"] if rotation == "manifold" else ["manifold", rotation]
    runs = {r: [] for r in rotations}
    colmap_runs = []
    for _ in range(max(1, repeat)):  # interleaved, so that a busy spell of the machine hits both
        for r in rotations:
            runs[r].append(run_ba(block, r))
        colmap_runs.append(run_colmap(block, threads=colmap_threads))
    ba_best = {r: _best(v) for r, v in runs.items()}
    colmap_best = _best(colmap_runs)
    diffs = {r: compare_solutions(run, colmap_best, block) for r, run in ba_best.items()}
    mem = {}
    if memory:
        mem[f"ba ({rotation})"] = measure_memory("ba", images, seed, rotation)
        mem["pycolmap"] = measure_memory("colmap", images, seed, threads=colmap_threads)
    return BenchmarkResult(images, seed, rotation, _summary(block, images), t_gen, ba_best, colmap_best, diffs, mem)


def run_one(solver: str, images: int = 100, rotation: str = "manifold", seed: int = 1, repeat: int = 1, *,
            colmap_threads: int = -1) -> tuple[SolverRun, dict, Block]:
    """One solver alone in this process (``ba`` or ``colmap``), best of ``repeat``: its run,
    the peak memory of the first run (``measure_memory``'s figures, this process) and the block."""
    if solver not in ("ba", "colmap"):
        raise ValueError(f"solver: expected 'ba' or 'colmap', got {solver!r}")
    block = benchmark_block(images, seed)
    if solver == "ba":
        import gtsam  # noqa: F401 - before the baseline

        one = lambda: run_ba(block, rotation)  # noqa: E731
    else:
        import pycolmap  # noqa: F401

        one = lambda: run_colmap(block, threads=colmap_threads)  # noqa: E731
    first, m = _measure(one)
    runs = [first] + [one() for _ in range(max(1, repeat) - 1)]
    return _best(runs), _memory_mb(m), block


def _best(runs: list[SolverRun]) -> SolverRun:
    best = min(runs, key=lambda r: r.seconds_solve)
    best.solve_times = [r.seconds_solve for r in runs]
    return best


#: the blocks of the scaling study: (strips, images per strip, tie points), from about
#: 5,000 to 340,000 observations
SCALING_SIZES = ((2, 5, 1500), (3, 10, 5000), (5, 20, 20000), (8, 30, 60000), (10, 40, 100000))


def iteration_scaling(seed: int = 1, rotation: str = "manifold", sizes=SCALING_SIZES) -> dict:
    """Time per iteration of ba's solver against the number of observations.

    Each block is adjusted once to warm up (and compile), then again; the time per
    iteration is the median of the second run's iterations. Returns the rows and the
    exponent b of a least-squares fit ``t = a · n^b`` in log-log.
    """
    from ba.adjust import AdjustOptions, adjust
    from ba.synth import AerialSpec, NoiseSpec, generate_aerial

    rows = []
    for strips, per_strip, ties in sizes:
        block = generate_aerial(AerialSpec(strips=strips, images_per_strip=per_strip, tie_points=ties),
                                NoiseSpec(sigma_control_m=(0.0, 0.0, 0.0), sigma_check_m=(0.02, 0.02, 0.03)),
                                seed=seed).observed
        options = AdjustOptions(rotation=rotation, covariance="none")
        adjust(block, options)
        result = adjust(block, options)
        per_iteration = float(np.median([h.seconds for h in result.history]))
        rows.append({"images": len(block.images), "observations": len(block.observations),
                     "seconds_per_iteration": per_iteration, "iterations": result.iterations})
    n = np.log([r["observations"] for r in rows])
    t = np.log([r["seconds_per_iteration"] for r in rows])
    exponent = float(np.polyfit(n, t, 1)[0])
    return {"rows": rows, "exponent": exponent}
