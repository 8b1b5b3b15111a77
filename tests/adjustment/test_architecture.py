"""The house as issue 12 asks for it, as tests: imports that run one way, modules and
functions of a readable length, gtsam only behind its backend, the factor graph as public
API, keyword options that are applied and never dropped, the compiled kernels against the
numpy reference, the identities of every kind of parameter block, and σ 0 for what the datum
holds."""

from __future__ import annotations

import ast
import graphlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from opencv_scene import opencv_scene

import ba
from ba import AdjustOptions, adjust, read_block
from ba.adjustment import build_graph, result_from_values
from ba.adjustment.backends import kernels
from ba.adjustment.kinds import BLOCK_KINDS, RunContext, parameter_blocks
from ba.adjustment.run import prepare
from ba.block.model import Observations
from ba.conventions.frames import rotation_object_from_camera
from ba.geometry.projection import mark_jacobians

REPO = Path(__file__).resolve().parents[2]
DATASETS = REPO / "datasets"


# --------------------------------------------------------------------------------------
# gtsam behind its backend


def test_import_and_bulk_adjustments_leave_gtsam_unloaded():
    """A fresh ``import ba``, reading blocks and bulk adjustments (plain, self-calibrating,
    with IMU and GNSS) never load gtsam."""
    code = ("import sys, ba\n"
            "assert 'gtsam' not in sys.modules, 'import ba'\n"
            "for name in ('strasbourg', 'camcal-olympus', 'synthetic-aerial-calibration'):\n"
            "    r = ba.adjust(ba.read_block(f'datasets/{name}'))\n"
            "    assert r.converged, name\n"
            "    assert 'gtsam' not in sys.modules, name\n"
            "print('ok')\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def test_importing_the_adjustment_and_the_report_loads_no_solver():
    """``import ba.adjustment`` and ``ba.report`` load neither numba nor scipy's sparse algebra
    nor the bulk solver: the statistics that need them (the residuals' cofactors, data
    snooping) import them where they are computed."""
    code = ("import sys, ba.adjustment, ba.report\n"
            "loaded = [m for m in ('numba', 'scipy.sparse', 'ba.adjustment.backends.bulk.normal') if m in sys.modules]\n"
            "print(loaded)\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "[]", done.stdout + done.stderr


def test_the_dbat_blocks_adjust_without_opencv():
    """Resection is ba's own (P3P in numpy): with OpenCV not importable, Strasbourg and
    camcal still start from resection and reach DBAT's σ0."""
    code = ("import sys\n"
            "sys.modules['cv2'] = None  # import cv2 now raises ImportError\n"
            "import ba\n"
            "for name, sigma0 in (('strasbourg', 1.1785983), ('camcal-olympus', 1.6148043)):\n"
            "    r = ba.adjust(ba.read_block(f'datasets/{name}'))\n"
            "    assert r.converged and round(r.sigma0, 7) == sigma0, (name, r.sigma0)\n"
            "print('ok')\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def _module_imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.append(node.module)
    return names


def test_gtsam_is_imported_by_the_gtsam_backend_only():
    backend = REPO / "ba" / "adjustment" / "backends" / "graph"
    offenders = [str(p.relative_to(REPO)) for p in (REPO / "ba").rglob("*.py")
                 if backend not in p.parents and any(n == "gtsam" or n.startswith("gtsam.") for n in _module_imports(p))]
    assert offenders == []


def test_no_module_imports_a_private_name_of_another():
    offenders = []
    for p in (REPO / "ba").rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("ba"):
                offenders += [f"{p.relative_to(REPO)}: {node.module}.{a.name}" for a in node.names
                              if a.name.startswith("_") and not a.name.startswith("__")]
    assert offenders == []


def _module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def test_the_imports_of_ba_have_no_cycle():
    """The imports a module runs when it is loaded (those at its top level, not inside
    functions) form no cycle: the arrows run one way, downwards."""
    modules = {_module_name(p): p for p in (REPO / "ba").rglob("*.py")}

    def owner(name: str) -> str | None:  # the module of ``name`` (``a.b.c`` may be the function c of a.b)
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets = set()
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.Import):
                targets |= {owner(a.name) for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets |= {owner(f"{node.module}.{a.name}") for a in node.names} | {owner(node.module)}
        graph[name] = targets - {None, name}
    try:
        graphlib.TopologicalSorter(graph).prepare()
    except graphlib.CycleError as e:
        pytest.fail("import cycle: " + " imports ".join(reversed(e.args[1])))  # graphlib lists it importer last


def test_modules_and_functions_have_a_readable_length():
    """No module of ba over 600 lines, no function over 80."""
    long_modules, long_functions = [], []
    for p in (REPO / "ba").rglob("*.py"):
        text = p.read_text(encoding="utf-8")
        if text.count("\n") > 600:
            long_modules.append(str(p.relative_to(REPO)))
        long_functions += [f"{p.relative_to(REPO)}:{node.lineno} {node.name}" for node in ast.walk(ast.parse(text))
                           if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
                           and node.end_lineno - node.lineno + 1 > 80]
    assert long_modules == [] and long_functions == []


# --------------------------------------------------------------------------------------
# the public API


def test_the_public_api_is_in_all():
    for name in ("read_block", "write_block", "adjust", "AdjustOptions", "AdjustmentResult", "AdjustmentError",
                 "rotation", "build_graph", "result_from_values"):
        assert name in ba.__all__ and getattr(ba, name) is not None


def test_keyword_options_are_applied_not_dropped():
    block = read_block(DATASETS / "strasbourg")
    r = adjust(block, AdjustOptions(rotation="kappa-phi-omega"), max_iterations=1)
    assert r.options.max_iterations == 1 and r.options.rotation == "kappa-phi-omega"
    assert r.iterations == 1 and not r.converged and "not converged after 1 iterations" in r.reason
    with pytest.raises(TypeError, match="unknown option.*max_iteration"):
        adjust(block, AdjustOptions(), max_iteration=1)
    with pytest.raises(TypeError, match="expected AdjustOptions"):
        adjust(block, {"max_iterations": 1})


def test_build_graph_with_an_added_factor():
    """Without an added factor gtsam's own optimiser reaches ``adjust``'s solution; a tight
    prior on an image's height, 0.5 m above it, moves the image there and counts as an
    observation (redundancy + 1, σ0 larger)."""
    gtsam = pytest.importorskip("gtsam")
    block = read_block(DATASETS / "strasbourg")
    ref = adjust(block, solver="gtsam")
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(1e-15)
    params.setAbsoluteErrorTol(1e-15)
    params.setMaxIterations(100)
    fg = build_graph(block, solver="gtsam")
    solved = gtsam.LevenbergMarquardtOptimizer(fg.graph, fg.values, params).optimize()
    plain = result_from_values(fg, solved)
    np.testing.assert_allclose(plain.images.center_in_object, ref.images.center_in_object, rtol=0, atol=1e-4)
    assert plain.redundancy == ref.redundancy and plain.sigma0 == pytest.approx(ref.sigma0, rel=1e-6)

    image = str(block.images.id[2])
    fg = build_graph(block, solver="gtsam")
    target = ref.images.center_in_object[2] + [0.0, 0.0, 0.5]
    # a prior on the translation of the image's pose (gtsam's Pose3: the projection centre), Z only
    model = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e6, 1e6, 1e-3]))
    fg.graph.add(gtsam.PoseTranslationPrior3D(fg.keys.pose(image), target, model))
    moved = result_from_values(fg, gtsam.LevenbergMarquardtOptimizer(fg.graph, fg.values, params).optimize())
    assert moved.images.center_in_object[2, 2] == pytest.approx(target[2], abs=3e-3)
    assert moved.redundancy == ref.redundancy + 3 and moved.observations["added factors"] == 3
    assert moved.sigma0 > ref.sigma0


# --------------------------------------------------------------------------------------
# the compiled kernels against the numpy reference


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed")
def test_build_graph_checks_the_options_as_adjust_does():
    """The same opening as ``adjust``: the keyword changes applied, the solver the OpenCV form
    needs (its start on a free network is solved by gtsam too), a block that cannot be
    adjusted refused."""
    block = read_block(DATASETS / "camcal-olympus")
    fg = build_graph(block, camera_model="opencv")
    assert fg.problem.options.solver == "gtsam" and fg.problem.options.camera_model == "opencv"
    obs = block.observations
    one_mark = Observations.build(obs.image[:1], obs.point[:1], obs.pixel_px[:1], obs.sigma_px[:1])
    with pytest.raises(ba.AdjustmentError, match="cannot be oriented"):
        build_graph(block.replace(observations=one_mark))


def test_compiled_mark_terms_equal_the_numpy_reference():
    problem, state = prepare(read_block(DATASETS / "camcal-olympus"), AdjustOptions(calibrate=()))
    m = problem.marks
    R = rotation_object_from_camera(state.M)
    res, Jp, Jc = kernels.mark_terms(R, state.centers, state.points, m.image, m.point, m.ideal_px, m.sigma_px, m.K)
    ref = mark_jacobians(state.M, state.centers, state.points, m.image, m.point, m.ideal_px, m.sigma_px, m.K)
    assert ref.d_point is not None and ref.d_pose is not None
    for a, b in ((res, ref.residual), (Jp, ref.d_point), (Jc, ref.d_pose)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_compiled_distorted_mark_terms_and_intrinsics_equal_the_numpy_reference():
    """OpenCV's distortion on the projection side, and the camera's values as columns of the
    image's block (fx and fy in one column, as a model with one focal length has them)."""
    problem, state = prepare(read_block(DATASETS / "camcal-olympus"), AdjustOptions(calibrate=()))
    m = problem.marks
    R = rotation_object_from_camera(state.M)
    rng = np.random.default_rng(5)
    D = np.tile([-0.1, 0.02, 1e-3, -1e-3, 0.01, 0.02, -0.01, 0.005], (len(m), 1)) * rng.uniform(0.5, 1.5, size=(len(m), 1))
    free = [0, 4, 5, 2, 7, 9]  # fx (and fy, one column), k1, k2, cx, p2, k4
    icols = np.full((len(m), 12), -1, dtype=np.int64)
    for col, t in enumerate(free):
        icols[:, t] = 6 + col
    icols[:, 1] = 6
    res, Jp, Jc = kernels.mark_terms(R, state.centers, state.points, m.image, m.point, m.ideal_px, m.sigma_px, m.K,
                                     D=D, intrinsics=(icols, len(free)))
    ref = mark_jacobians(state.M, state.centers, state.points, m.image, m.point, m.ideal_px, m.sigma_px, m.K,
                         distortion=D, with_intrinsics=True)
    assert ref.d_point is not None and ref.d_pose is not None and ref.d_intrinsics is not None
    d_intr = ref.d_intrinsics[:, :, free]
    d_intr[:, :, 0] += ref.d_intrinsics[:, :, 1]
    for a, b in ((res, ref.residual), (Jp, ref.d_point), (Jc[:, :, :6], ref.d_pose), (Jc[:, :, 6:], d_intr)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_numpy_mark_jacobians_equal_central_differences():
    # a block in a local frame: a step of 1e-6 m is not lost in coordinates of 10⁶ m
    problem, state = prepare(read_block(DATASETS / "synthetic-terrestrial-facade"), AdjustOptions())
    m = problem.marks
    k = np.arange(0, len(m), 50)
    img, pt = m.image[k], m.point[k]

    def residual(M, centers, points):
        return mark_jacobians(M, centers, points, img, pt, m.ideal_px[k], m.sigma_px[k], m.K[k], residual_only=True).residual

    jac = mark_jacobians(state.M, state.centers, state.points, img, pt, m.ideal_px[k], m.sigma_px[k], m.K[k])
    assert jac.d_pose is not None and jac.d_point is not None
    from ba.adjustment.chart import retract_poses

    h = 1e-6
    for c in range(6):  # the pose tangent (ω, v) of every image at once: each residual sees one image
        d = np.zeros((len(state.M), 6))
        d[:, c] = h
        cp, Mp, _ = retract_poses(None, state.centers, state.M, state.params, d)
        cm, Mm, _ = retract_poses(None, state.centers, state.M, state.params, -d)
        num = (residual(Mp, cp, state.points) - residual(Mm, cm, state.points)) / (2 * h)
        np.testing.assert_allclose(jac.d_pose[:, :, c], num, rtol=1e-5, atol=1e-6 * np.abs(num).max())
    for c in range(3):
        dp = np.zeros_like(state.points)
        dp[:, c] = h
        num = (residual(state.M, state.centers, state.points + dp)
               - residual(state.M, state.centers, state.points - dp)) / (2 * h)
        np.testing.assert_allclose(jac.d_point[:, :, c], num, rtol=1e-5, atol=1e-6 * np.abs(num).max())


# --------------------------------------------------------------------------------------
# every kind of parameter block behind one protocol


_KIND_BLOCKS = {
    "Boresight": ("synthetic-aerial-calibration", {}),
    "LeverArm": ("synthetic-aerial-calibration", {}),
    "StripUnknowns": ("synthetic-aerial-calibration", {"strip_unknowns": "shift-drift"}),
    "InteriorOrientationUnknowns": ("camcal-olympus", {}),
    "OpenCVInteriorOrientation": ("camcal-olympus", {"camera_model": "opencv"}),
    "OpenCVCameras": ("synthetic OpenCV-form scene", {}),
}


def _kind_block(name: str):
    """A shipped block, or the synthetic scene with cameras in the OpenCV form."""
    if name == "synthetic OpenCV-form scene":
        return opencv_scene(model="FULL_OPENCV", estimate=("fx", "fy", "cx", "k1", "k2", "p1", "k4"))[0]
    return read_block(DATASETS / name)


def test_every_kind_is_registered_and_tested():
    assert sorted(make.__self__.__name__ for make in BLOCK_KINDS) == sorted(_KIND_BLOCKS)


@pytest.mark.parametrize("kind", sorted(_KIND_BLOCKS))
def test_parameter_block_identities(kind):
    """retract(x, 0) = x; a step and its opposite return (to first order: a chart); the labels,
    the slots and the prior's Jacobian have the block's size."""
    name, options = _KIND_BLOCKS[kind]
    block = _kind_block(name)
    run = RunContext.of(block, AdjustOptions(**options))
    blk = next(b for b in parameter_blocks(run) if type(b).__name__ == kind)
    value = blk.initial()
    assert blk.size > 0 and len(blk.labels()) == blk.size
    assert np.array_equal(blk.retract(value, np.zeros(blk.size)), value)
    step = np.random.default_rng(7).normal(scale=1e-4, size=blk.size)
    there = blk.retract(value, step)
    back = blk.retract(there, -step)
    np.testing.assert_allclose(back, value, rtol=0, atol=1e-12)
    covered = sorted((s.offset, s.offset + s.size) for s in blk.slots())
    assert covered[0][0] == 0 and covered[-1][1] == blk.size
    assert all(a[1] == b[0] for a, b in zip(covered, covered[1:]))
    prior = blk.prior(value)
    assert prior.jacobian.shape == (len(prior.residual), blk.size)


# --------------------------------------------------------------------------------------
# the datum


def test_what_the_datum_holds_has_sigma_zero():
    """A free network's minimal constraints (the first image, one coordinate of another) and
    fixed control points are reported with σ 0, not with the stand-in σ of their priors."""
    r = adjust(read_block(DATASETS / "synthetic-aerial-small"), datum="minimal")
    sig = r.images.sigma
    assert np.all(sig[0] == 0.0)
    assert np.count_nonzero(sig[1:, :3] == 0.0) == 1 and np.all(sig[1:, 3:] > 0)
    fixed = adjust(read_block(DATASETS / "strasbourg-pm-fixed"))
    held = np.all(fixed.input_block.points.sigma == 0, axis=1)
    assert np.any(held) and np.all(fixed.points.sigma[held] == 0.0) and np.all(fixed.points.sigma[~held] > 0)
