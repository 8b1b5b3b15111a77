"""``ba`` and pycolmap's bundle adjuster on one reconstruction made by
``pycolmap.synthesize_dataset``, and how far apart their solutions are (issue 14).

The problem both solve is made the same:

* the start: the synthetic reconstruction with noise of σ ``sigma_px`` added to every mark
  (``point2D.xy``) and its poses and points perturbed a little (``SyntheticColmapSpec``), all
  from numpy's generator of ``seed`` (pycolmap's own generator is seeded too, for the scene);
  ``ba`` imports that start with ``block_from_colmap_reconstruction``, pycolmap adjusts a copy;
* the unknowns: the poses and the points, and either no intrinsics or those pycolmap refines
  by default (``refine_focal_length`` and ``refine_extra_params``: f or fx, fy and the
  distortion coefficients of the model, the principal point held): in ``ba`` the same names
  as ``Block.opencv_calibration``;
* the cost: plain least squares in both (pycolmap's loss ``TRIVIAL``; ``ba`` without a
  robust loss, every mark with the same σ, so its χ² is pycolmap's ½ Σ r² scaled by 2 / σ²);
* the gauge differs and does not matter: pycolmap holds the first image's pose and one
  translation component of the second (``TWO_CAMS_FROM_WORLD``), ``ba`` takes inner
  constraints on the projection centres. The comparison is gauge-free: the RMS of the
  reprojection errors, and the centres after the similarity fitted between the two solutions.

Both RMS values come from one projection, ``ba.geometry``'s (``reprojection_residuals_px``),
applied to the two final states read as blocks, so that a difference in how the programs
report their cost cannot hide a difference in the solutions.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ba.adjustment import AdjustmentResult, AdjustOptions, adjust
from ba.block import Block
from ba.block.io.colmap import (
    ColmapModel,
    ColmapSolve,
    block_from_colmap_reconstruction,
    bundle_adjust_self_calibrating,
    self_calibrating_options,
)
from ba.block.io.colmap.reconstruction import pycolmap_module
from ba.errors import InputError
from ba.geometry.camera import OPENCV_MODELS, OpenCVCamera
from ba.geometry.projection import camera_points, distorted_perspective
from ba.geometry.similarity import estimate_similarity

__all__ = [
    "COLMAP_SYNTHETIC_PARAMS",
    "SyntheticColmapSpec",
    "ColmapAgreement",
    "synthetic_reconstruction",
    "refined_parameters",
    "reprojection_residuals_px",
    "colmap_agreement",
]

#: The camera of each COLMAP model in the synthetic scenes: 1024 x 768 px, f about 1280 px,
#: the principal point at the format centre, distortion of a real lens's size; parameters
#: in COLMAP's order (``ba.geometry.camera.OPENCV_MODELS``).
COLMAP_SYNTHETIC_PARAMS: dict[str, tuple[float, ...]] = {
    "SIMPLE_PINHOLE": (1280.0, 512.0, 384.0),
    "PINHOLE": (1280.0, 1270.0, 512.0, 384.0),
    "SIMPLE_RADIAL": (1280.0, 512.0, 384.0, 0.05),
    "RADIAL": (1280.0, 512.0, 384.0, 0.05, -0.02),
    "OPENCV": (1280.0, 1270.0, 512.0, 384.0, 0.05, -0.02, 1e-3, -5e-4),
    "FULL_OPENCV": (1280.0, 1270.0, 512.0, 384.0, 0.05, -0.02, 1e-3, -5e-4, 0.01, 0.002, -0.001, 0.003),
}


@dataclass(frozen=True)
class SyntheticColmapSpec:
    """A reconstruction of ``pycolmap.synthesize_dataset`` and the noise of its start.

    model: the COLMAP camera model (a key of ``COLMAP_SYNTHETIC_PARAMS``). shared_camera: one
    camera for all images (one rig of ``n_images`` frames, COLMAP's usual case), else one
    camera per image (``n_images`` rigs of one frame each). n_points: the points3D, each seen
    in every image. sigma_px: the noise added to every mark, px. center_noise, point_noise:
    the σ of the perturbation of the centres and points (in the scene's units, whose centres
    lie some 4.5 units from their centroid); rotation_noise_rad: of the rotations. seed: of
    pycolmap's generator (the scene) and of numpy's (the noise).
    """

    model: str = "SIMPLE_RADIAL"
    shared_camera: bool = True
    n_images: int = 10
    n_points: int = 200
    sigma_px: float = 0.5
    center_noise: float = 0.01
    point_noise: float = 0.01
    rotation_noise_rad: float = 1e-3
    seed: int = 1

    def __post_init__(self) -> None:
        if self.model not in COLMAP_SYNTHETIC_PARAMS:
            raise InputError(f"model: expected one of {', '.join(COLMAP_SYNTHETIC_PARAMS)}, got {self.model!r}")
        if self.n_images < 3 or self.n_points < 10:
            raise InputError(f"expected at least 3 images and 10 points, got {self.n_images} and {self.n_points}")
        for name in ("sigma_px", "center_noise", "point_noise", "rotation_noise_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"{name}: expected a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class ColmapAgreement:
    """How close ``ba``'s solution is to pycolmap's on one synthetic reconstruction.

    spec, refine_intrinsics: what was solved. n_images, n_points, n_observations: its size.
    rms_ba_px, rms_colmap_px: the RMS of the reprojection error components (u and v) of each
    final state, by ``reprojection_residuals_px``; rms_relative_difference = |ba - colmap| /
    colmap. scene_size: the RMS distance of pycolmap's centres from their centroid (scene
    units). center_max_difference: the largest distance of ``ba``'s centres, moved by the
    similarity fitted onto pycolmap's, from pycolmap's (scene units); relative to scene_size
    in ``center_relative_difference``. focal_relative_difference: the largest |Δfx| / fx and
    |Δfy| / fy over the cameras (0 with fixed intrinsics). colmap_final_cost: Ceres's
    ½ Σ r² (px²); colmap_iterations, ba_iterations; colmap_seconds, ba_seconds: wall clock of
    each solve (``ba``'s includes its checks and statistics).
    """

    spec: SyntheticColmapSpec
    refine_intrinsics: bool
    n_images: int
    n_points: int
    n_observations: int
    rms_ba_px: float
    rms_colmap_px: float
    rms_relative_difference: float
    scene_size: float
    center_max_difference: float
    center_relative_difference: float
    focal_relative_difference: float
    colmap_final_cost: float
    colmap_iterations: int
    ba_iterations: int
    colmap_seconds: float
    ba_seconds: float

    def lines(self) -> tuple[str, ...]:
        """The comparison in words, one figure a line."""
        s = self.spec
        cameras = "one shared camera" if s.shared_camera else "one camera per image"
        unknowns = "poses, points and " + (", ".join(refined_parameters(s.model)) if self.refine_intrinsics
                                           else "no intrinsics")
        return (f"{s.model}, {cameras}: {self.n_images} images, {self.n_points} points, {self.n_observations} marks "
                f"(σ {s.sigma_px:g} px, seed {s.seed}); unknowns: {unknowns}",
                f"RMS of the reprojection errors: ba {self.rms_ba_px:.12f} px, pycolmap {self.rms_colmap_px:.12f} px, "
                f"relative difference {self.rms_relative_difference:.2e}",
                f"centres after the similarity: largest difference {self.center_max_difference:.2e} "
                f"= {self.center_relative_difference:.2e} of the scene's size ({self.scene_size:.4g})",
                f"focal lengths: largest relative difference {self.focal_relative_difference:.2e}",
                f"pycolmap: final cost {self.colmap_final_cost:.10g} px², {self.colmap_iterations} iterations, "
                f"{self.colmap_seconds:.3f} s; ba: {self.ba_iterations} iterations, {self.ba_seconds:.3f} s")


def _perturbed(rec: Any, spec: SyntheticColmapSpec) -> None:
    """Noise on the marks and a perturbed start of the poses and points of ``rec``, in place."""
    pycolmap = pycolmap_module()
    rng = np.random.default_rng(spec.seed)
    for image_id in sorted(rec.images):
        for p in rec.image(image_id).points2D:
            p.xy = p.xy + rng.normal(scale=spec.sigma_px, size=2)
    for point_id in sorted(rec.points3D):
        point = rec.point3D(point_id)
        point.xyz = point.xyz + rng.normal(scale=spec.point_noise, size=3)
    for frame_id in sorted(rec.frames):
        frame = rec.frame(frame_id)
        pose = frame.rig_from_world
        turn = pycolmap.Rotation3d(rng.normal(scale=spec.rotation_noise_rad, size=3)).matrix()
        frame.rig_from_world = pycolmap.Rigid3d(pycolmap.Rotation3d(turn @ pose.rotation.matrix()),
                                                pose.translation + rng.normal(scale=spec.center_noise, size=3))


def synthetic_reconstruction(spec: SyntheticColmapSpec) -> Any:
    """The ``pycolmap.Reconstruction`` of ``spec``: the synthetic scene with its marks' noise
    and its perturbed poses and points (the start both solvers take)."""
    pycolmap = pycolmap_module()
    options = pycolmap.SyntheticDatasetOptions()
    options.num_rigs = 1 if spec.shared_camera else spec.n_images
    options.num_frames_per_rig = spec.n_images if spec.shared_camera else 1
    options.num_cameras_per_rig = 1  # ba holds one camera per image: no real rigs
    options.num_points3D = spec.n_points
    options.camera_model_id = getattr(pycolmap.CameraModelId, spec.model)
    options.camera_params = list(COLMAP_SYNTHETIC_PARAMS[spec.model])
    pycolmap.set_random_seed(spec.seed)
    rec = pycolmap.synthesize_dataset(options)
    _perturbed(rec, spec)
    return rec


def refined_parameters(model: str) -> tuple[str, ...]:
    """What pycolmap refines of a camera of ``model`` by default (the focal length(s) and the
    extra parameters, not the principal point), by ``Block.opencv_calibration``'s names."""
    return tuple(n for n in OPENCV_MODELS[model] if n not in ("cx", "cy"))


def reprojection_residuals_px(block: Block) -> np.ndarray:
    """(N_obs, 2) px, projection - mark of every observation of a block whose cameras are all
    in the OpenCV form, by ``ba.geometry.projection``'s distorted perspective."""
    intrinsics_of = {}
    for cid, camera in block.cameras.items():
        if not isinstance(camera, OpenCVCamera):
            raise InputError(f"reprojection_residuals_px: camera {cid!r} is not in the OpenCV form (a COLMAP block's are)")
        intrinsics_of[cid] = camera.intrinsics
    obs = block.observations
    q = camera_points(block.M(), block.images.center_in_object, block.points.coordinates, obs.image, obs.point)
    intrinsics = np.array([intrinsics_of[c] for c in block.images.camera])[obs.image]
    u, v = distorted_perspective(q[:, 0], q[:, 1], q[:, 2], *intrinsics.T)
    return np.column_stack([u, v]) - obs.pixel_px


def _colmap_solve(rec: Any, refine_intrinsics: bool) -> ColmapSolve:
    """pycolmap's adjuster on ``rec`` in place: tight tolerances, one thread, the principal
    point held, the focal length and extra parameters refined or held."""
    options = self_calibrating_options(tolerance=1e-15, max_iterations=500, threads=1)
    options.refine_principal_point = False
    options.refine_focal_length = refine_intrinsics
    options.refine_extra_params = refine_intrinsics
    image_ids = np.array(sorted(int(i) for i in rec.images), dtype=np.int64)
    model = ColmapModel(rec, {str(c): int(c) for c in rec.cameras}, image_ids,
                        np.array(sorted(int(j) for j in rec.points3D), dtype=np.int64), np.empty(0, dtype=np.int64))
    solve, _ = bundle_adjust_self_calibrating(model, constant_rows=(0,), options=options)
    return solve


def _ba_solve(start: Block, refine_intrinsics: bool) -> AdjustmentResult:
    """``ba.adjust`` of the imported start: a free network with inner constraints, the same
    intrinsics estimated as pycolmap refines."""
    models = {c.model for c in start.cameras.values() if isinstance(c, OpenCVCamera)}
    estimate = tuple(dict.fromkeys(n for m in sorted(models) for n in refined_parameters(m))) if refine_intrinsics else ()
    return adjust(start.replace(opencv_calibration=estimate), AdjustOptions(datum="inner", tolerance=1e-14,
                                                                            max_iterations=100))


def _rms(residuals_px: np.ndarray) -> float:
    return float(np.sqrt(np.mean(residuals_px**2)))


def _focal_difference(a: Block, b: Block) -> float:
    """The largest relative difference of fx and fy between the cameras of two blocks."""
    out = 0.0
    for cid, cam in b.cameras.items():
        other = a.cameras[cid]
        if isinstance(cam, OpenCVCamera) and isinstance(other, OpenCVCamera):
            out = max(out, abs(other.fx_px - cam.fx_px) / cam.fx_px, abs(other.fy_px - cam.fy_px) / cam.fy_px)
    return out


def colmap_agreement(spec: SyntheticColmapSpec, *, refine_intrinsics: bool = True) -> ColmapAgreement:
    """Solve the reconstruction of ``spec`` with pycolmap's adjuster and with ``ba`` from the
    same start, and compare the two solutions gauge-free (module docstring)."""
    rec = synthetic_reconstruction(spec)
    # the marks' σ weighs them all alike (the minimum does not depend on it): noise-free marks take 1 px
    start = block_from_colmap_reconstruction(rec, sigma_px=spec.sigma_px or 1.0, source="synthetic reconstruction")
    t0 = time.perf_counter()
    solve = _colmap_solve(rec, refine_intrinsics)
    t1 = time.perf_counter()
    result = _ba_solve(start, refine_intrinsics)
    t2 = time.perf_counter()
    theirs = block_from_colmap_reconstruction(rec, source="pycolmap's solution")
    ours = result.block
    rms_ba, rms_colmap = _rms(reprojection_residuals_px(ours)), _rms(reprojection_residuals_px(theirs))
    c_theirs, c_ours = theirs.images.center_in_object, ours.images.center_in_object
    moved = estimate_similarity(c_ours, c_theirs).apply(c_ours)
    size = float(np.sqrt(np.mean(np.sum((c_theirs - c_theirs.mean(axis=0)) ** 2, axis=1))))
    largest = float(np.max(np.linalg.norm(moved - c_theirs, axis=1)))
    return ColmapAgreement(
        spec=spec, refine_intrinsics=refine_intrinsics, n_images=len(start.images), n_points=len(start.points),
        n_observations=len(start.observations), rms_ba_px=rms_ba, rms_colmap_px=rms_colmap,
        rms_relative_difference=abs(rms_ba - rms_colmap) / rms_colmap, scene_size=size, center_max_difference=largest,
        center_relative_difference=largest / size, focal_relative_difference=_focal_difference(ours, theirs),
        colmap_final_cost=solve.final_cost, colmap_iterations=solve.iterations, ba_iterations=result.iterations,
        colmap_seconds=t1 - t0, ba_seconds=t2 - t1)
