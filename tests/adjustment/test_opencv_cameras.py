"""Cameras in the OpenCV form in the bulk engine: the distortion on the projection side, and
their parameters as unknowns, of their one image's block (BAL's camera per image) or
bordering the images' system (a camera shared by several images), by the compiled kernels
and by the numpy reference, to the same solution."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from opencv_scene import opencv_scene

import ba
from ba.adjustment import AdjustOptions
from ba.adjustment.backends.bulk import normal, reduced
from ba.adjustment.backends.bulk.normal import BulkMarks
from ba.adjustment.parameters.interior import InteriorResult
from ba.adjustment.run import prepare
from ba.geometry.camera import OPENCV_MODELS, model_parameters

ESTIMATE = {
    "SIMPLE_PINHOLE": ("f",),
    "PINHOLE": ("fx", "fy"),
    "SIMPLE_RADIAL": ("f", "k1"),
    "RADIAL": ("f", "k1", "k2"),
    "OPENCV": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"),
    "FULL_OPENCV": ("fx", "fy", "k1", "k2", "p1", "p2", "k3"),
}


def _within_3_sigma(result, truth):
    """Every estimated camera parameter within 3σ of the truth; σ0 of the noise it was given."""
    by_camera = result.results_of(InteriorResult)
    assert by_camera
    for res in by_camera:
        cam = truth.cameras[res.camera]
        true = dict(zip(model_parameters(cam.model), cam.params))
        for name in res.estimated:
            assert abs(res.values[name] - true[name]) < 3 * res.sigma[name], (res.camera, name)


@pytest.mark.parametrize("model", list(OPENCV_MODELS))
def test_a_camera_per_image_is_estimated_with_its_image(model):
    observed, truth = opencv_scene(model=model, estimate=ESTIMATE[model], n_points=400)
    result = ba.adjust(observed, AdjustOptions(datum="inner"))
    # 1 ± 3/√(2r): the σ0 band of the noise given to the marks
    assert abs(result.sigma0 - 1.0) < 3 / np.sqrt(2 * result.redundancy)
    _within_3_sigma(result, truth)
    assert result.block.cameras["0"].model == model


@pytest.mark.parametrize("model", ["RADIAL", "OPENCV"])
def test_a_camera_shared_by_the_images_borders_the_system(model):
    observed, truth = opencv_scene(model=model, estimate=ESTIMATE[model], shared=True)
    result = ba.adjust(observed, AdjustOptions(datum="inner"))
    assert abs(result.sigma0 - 1.0) < 3 / np.sqrt(2 * result.redundancy)
    _within_3_sigma(result, truth)
    n_unknowns = 6 * len(observed.images) + 3 * len(observed.points) + len(ESTIMATE[model]) - 7
    assert result.redundancy == 2 * len(observed.observations) - n_unknowns


@pytest.mark.parametrize("shared", [False, True])
def test_the_kernels_and_the_numpy_reference_make_the_same_system(shared):
    """The normal equations and the reduced system of both, at the same state, agree to
    rounding: the camera's columns in the images' blocks, or in the border."""
    observed, _ = opencv_scene(model="FULL_OPENCV", estimate=ESTIMATE["FULL_OPENCV"], shared=shared, n_images=6)
    problem, _ = prepare(observed, AdjustOptions(datum="inner"))
    # the block's start, not prepare's (solved by the free network's start: its gradient ~ 0)
    state = problem.initial_state(observed.images.center_in_object, observed.M(), observed.points.coordinates)
    # the kernels (compiled, or their Python form where numba is not installed) against numpy
    fast = dataclasses.replace(BulkMarks.of(problem), use_kernels=True)
    assert fast.cameras is not None and fast.cameras.attached is not shared
    a = normal.linearise(problem, state, fast)
    b = normal.linearise(problem, state, dataclasses.replace(fast, use_kernels=False))
    for x, y in ((a.A, b.A), (a.U, b.U), (a.W, b.W), (a.g_points, b.g_points), (a.g_images, b.g_images),
                 (a.C, b.C), (a.H, b.H), (a.g_extra, b.g_extra), (a.E, b.E), (a.point_extra, b.point_extra),
                 (reduced.reduced_matrix(a), reduced.reduced_matrix(b))):
        if x is None:
            assert y is None
            continue
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-10 * np.abs(y).max())
    assert a.cost == pytest.approx(b.cost, rel=1e-13)
    step_a, step_b = reduced.solve(a), reduced.solve(b)
    np.testing.assert_allclose(step_a.extra, step_b.extra, rtol=0, atol=1e-8 * np.abs(step_b.extra).max())


@pytest.mark.parametrize("shared", [False, True])
def test_the_kernels_and_the_numpy_reference_reach_the_same_solution(shared):
    observed, _ = opencv_scene(model="FULL_OPENCV", estimate=ESTIMATE["FULL_OPENCV"], shared=shared, n_images=6)
    fast = ba.adjust(observed, AdjustOptions(datum="inner", covariance="none"))
    ref = ba.adjust(observed, AdjustOptions(datum="inner", covariance="none", kernels=False))
    assert fast.sigma0 == pytest.approx(ref.sigma0, rel=1e-12)
    np.testing.assert_allclose(fast.points.coordinates, ref.points.coordinates, rtol=0, atol=1e-9)
    for a, b in zip(fast.results_of(InteriorResult), ref.results_of(InteriorResult)):
        for n in a.estimated:
            assert a.values[n] == pytest.approx(b.values[n], rel=1e-8, abs=1e-10)


def _true_cameras_noisy_marks():
    """(the true scene, the same with marks of noise σ 0.5 px), the cameras held (OPENCV)."""
    _, truth = opencv_scene(model="OPENCV", estimate=())
    obs = truth.observations
    marks = obs.pixel_px + np.random.default_rng(4).normal(scale=0.5, size=obs.pixel_px.shape)
    return truth, truth.replace(observations=type(obs).build(obs.image, obs.point, marks, 0.5))


def test_fixed_cameras_distort_the_projection():
    """Cameras held at their true values: the projection through their distortion fits the
    marks to their noise, whereas the pinhole alone does not."""
    truth, noisy = _true_cameras_noisy_marks()
    obs = truth.observations
    result = ba.adjust(noisy, AdjustOptions(datum="inner"))
    assert abs(result.sigma0 - 1.0) < 3 / np.sqrt(2 * result.redundancy)
    assert result.redundancy == 2 * len(obs) - (6 * len(truth.images) + 3 * len(truth.points) - 7)


def test_fixed_cameras_on_both_paths_reach_the_same_solution():
    """gtsam's Cal3DS2 takes a fixed camera in the OpenCV form (k1, k2, p1, p2): the graph and
    the bulk solver agree; the self-calibration of such cameras is the bulk solver's alone."""
    pytest.importorskip("gtsam")
    _, noisy = _true_cameras_noisy_marks()
    bulk = ba.adjust(noisy, AdjustOptions(datum="minimal"))
    graph = ba.adjust(noisy, AdjustOptions(datum="minimal", solver="gtsam"))
    assert graph.sigma0 == pytest.approx(bulk.sigma0, rel=1e-10)
    np.testing.assert_allclose(graph.points.coordinates, bulk.points.coordinates, rtol=0, atol=1e-9)
    scale = np.abs(bulk.points.covariance).max()
    np.testing.assert_allclose(graph.points.covariance, bulk.points.covariance, rtol=0, atol=1e-8 * scale)
    with pytest.raises(ba.AdjustmentError, match=r"runs on the bulk path only \(solver 'bulk'\)"):
        ba.adjust(opencv_scene()[0], AdjustOptions(datum="minimal", solver="gtsam"))
    rational, _ = opencv_scene(model="FULL_OPENCV", estimate=())
    with pytest.raises(ba.AdjustmentError, match=r"camera 0 \(FULL_OPENCV\): gtsam's Cal3DS2 has no k3, k4, k5, k6"):
        ba.adjust(rational, AdjustOptions(datum="minimal", solver="gtsam"))


def test_calibrate_names_the_parameters_of_either_form():
    """``AdjustOptions.calibrate`` takes the OpenCV form's names for its cameras (f, k1 here)
    and refuses a name the cameras' models do not have, or the other form's."""
    observed, _ = opencv_scene(estimate=())
    result = ba.adjust(observed, AdjustOptions(datum="inner", calibrate="f,k1", covariance="none"))
    assert [r.estimated for r in result.results_of(InteriorResult)][0] == ("f", "k1")
    every = ba.adjust(observed, AdjustOptions(datum="inner", calibrate="all", covariance="none"))
    assert [r.estimated for r in every.results_of(InteriorResult)][0] == ("f", "cx", "cy", "k1", "k2")
    with pytest.raises(ba.AdjustmentError, match=r"calibrate: 'c' is not one of the parameters of the cameras' models "
                                                 r"\(f, cx, cy, k1, k2\)"):
        ba.adjust(observed, AdjustOptions(datum="inner", calibrate="f,c"))
    with pytest.raises(ba.AdjustmentError, match=r"calibrate: 'fx' is not one of the parameters of the block's "
                                                 r"photogrammetric cameras .*: it is one of cameras in the OpenCV form"):
        ba.adjust(ba.read_block(Path(__file__).resolve().parents[2] / "datasets" / "camcal-olympus"),
                  AdjustOptions(calibrate="c,fx"))
