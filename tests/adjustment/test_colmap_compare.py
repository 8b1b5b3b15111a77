"""ba and pycolmap's bundle adjuster on the same reconstruction of
``pycolmap.synthesize_dataset`` (noisy marks, perturbed start): the same solution, compared
gauge-free (issue 14: the RMS of the reprojection errors to 1e-6 relative, the centres after a
similarity to 1e-6 of the scene's size)."""

from __future__ import annotations

import numpy as np
import pytest

from ba import adjust
from ba.adjustment import AdjustOptions
from ba.block.io.colmap import block_from_colmap_reconstruction
from ba.errors import InputError
from ba.studies.agreement import SyntheticColmapSpec, colmap_agreement, reprojection_residuals_px, synthetic_reconstruction

CASES = [(model, shared, refine) for model in ("SIMPLE_RADIAL", "OPENCV", "PINHOLE", "RADIAL", "SIMPLE_PINHOLE")
         for shared in (True, False) for refine in (False, True)]


@pytest.mark.parametrize(("model", "shared", "refine"), CASES,
                         ids=[f"{m}-{'shared' if s else 'per-image'}-{'f+distortion' if r else 'fixed'}"
                              for m, s, r in CASES])
def test_ba_reaches_pycolmaps_solution(model: str, shared: bool, refine: bool) -> None:
    a = colmap_agreement(SyntheticColmapSpec(model=model, shared_camera=shared), refine_intrinsics=refine)
    assert a.n_images == 10 and a.n_points == 200 and a.n_observations == 2000
    # both had work to do: the perturbed start is far from the minimum
    assert a.colmap_iterations >= 3 and a.ba_iterations >= 1
    assert a.rms_relative_difference < 1e-6
    assert a.center_relative_difference < 1e-6
    assert a.focal_relative_difference < 1e-6
    # the noise of the marks is what is left: the RMS of σ 0.5 px less the unknowns' share
    assert 0.40 < a.rms_colmap_px < 0.5


def test_the_projection_is_colmaps() -> None:
    """Without noise or perturbation the synthetic marks are COLMAP's own projections: ba's
    projection of the imported block reproduces them (frames, pixel origin, distortion)."""
    for model in ("SIMPLE_RADIAL", "OPENCV", "FULL_OPENCV"):
        spec = SyntheticColmapSpec(model=model, sigma_px=0.0, center_noise=0.0, point_noise=0.0, rotation_noise_rad=0.0)
        block = block_from_colmap_reconstruction(synthetic_reconstruction(spec))
        assert np.max(np.abs(reprojection_residuals_px(block))) < 1e-8


def test_the_start_is_noisy_and_deterministic() -> None:
    spec = SyntheticColmapSpec(model="OPENCV", shared_camera=False)
    a = block_from_colmap_reconstruction(synthetic_reconstruction(spec))
    b = block_from_colmap_reconstruction(synthetic_reconstruction(spec))
    assert len(a.cameras) == 10
    np.testing.assert_array_equal(a.observations.pixel_px, b.observations.pixel_px)
    np.testing.assert_array_equal(a.images.center_in_object, b.images.center_in_object)
    rms = float(np.sqrt(np.mean(reprojection_residuals_px(a) ** 2)))
    assert rms > 2.0  # the perturbed poses and points, not only the marks' 0.5 px


def test_an_undetermined_self_calibration_is_refused_by_name() -> None:
    """FULL_OPENCV's ten coefficients on this small scene: Ceres damps its way to some
    minimum, ba names the unknown the points leave undetermined instead of calling it
    converged."""
    spec = SyntheticColmapSpec(model="FULL_OPENCV")
    block = block_from_colmap_reconstruction(synthetic_reconstruction(spec), sigma_px=0.5)
    estimate = ("fx", "fy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
    result = adjust(block.replace(opencv_calibration=estimate), AdjustOptions(datum="inner"))
    assert not result.converged and "rank defect" in result.reason and "k6" in result.reason


def test_the_spec_is_checked() -> None:
    with pytest.raises(InputError, match="model: expected one of"):
        SyntheticColmapSpec(model="OPENCV_FISHEYE")
    with pytest.raises(InputError, match="sigma_px"):
        SyntheticColmapSpec(sigma_px=float("nan"))
