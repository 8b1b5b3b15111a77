"""The adjustment problem, built once from a block and the options, and the state it iterates.

``Problem`` holds what does not change while the solver iterates: the block and the options,
the chart of the rotation unknowns, the image observations as the solver takes them
(``MarkObservations``), the priors of points and exterior orientations (``Priors``), the
extra unknowns (``ParameterBlock``s, ``ba.adjustment.parameters``) with their places in one
vector (``Layout``) and the other observations (``ObservationTerm``s,
``ba.adjustment.observations``). ``State`` is the current values: centres, rotations (as
matrices and as the chart's parameters), points and the value of every parameter block. Both
are frozen: a step makes a new ``State``.

Frames and units as everywhere (README, Conventions): centres and points in the object frame,
metres; ``M = R_photo_from_object``; marks in pixels with the corner origin, u right, v down.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ba.adjustment.kinds import RunContext, observation_terms, parameter_blocks
from ba.adjustment.options import AdjustOptions
from ba.adjustment.parameters.base import Layout, MarkModel, MarkTerms, ObservationTerm, ParameterBlock
from ba.adjustment.parameters.opencv_cameras import OpenCVCameras
from ba.block.model import Block
from ba.conventions import rotation as rot
from ba.geometry.camera import OpenCVCamera
from ba.geometry.projection import corrected_marks_px, pinhole_px

__all__ = ["REJECTED_SIGMA_PX", "MarkObservations", "Priors", "State", "Problem", "default_priors", "build_problem",
           "FIXED_FRACTION"]

# A component held fixed (σ = 0) is a prior this much tighter than what the images resolve
# (the angular σ of a ray, and that times the distance for a coordinate): it moves by no more
# than 1e-4 of its σ, and the normal equations stay well enough conditioned for gtsam's
# elimination (1e-6 already trips its indeterminate-system check). It counts neither as an
# observation nor as an unknown, and the report gives it σ 0.
FIXED_FRACTION = 1e-4


#: the σ (px) of a mark that the robust start rejected (``ba.adjustment.robust_start``): its
#: weight is nil (1e-24), its residual is still computed and reported, and it is no
#: observation in the redundancy
REJECTED_SIGMA_PX = 1e12


@dataclass(frozen=True, eq=False)
class MarkObservations:
    """The image observations: ``image``, ``point`` (N,) rows of the block's images and points,
    ``camera`` (N,) the row of each mark's camera in ``tuple(block.cameras)``, ``sigma_px``
    (N,), and, for cameras whose interior orientation is not estimated, ``ideal_px`` (N, 2)
    the marks the projection is compared with: freed of their camera's fixed photogrammetric
    distortion (a correction of the measured point), as measured for cameras in the OpenCV
    form, whose distortion acts on the projection (``distortion`` (N, 8) their coefficients,
    0 for the other marks; None where no camera is in that form); each mark's pinhole ``K``
    (N, 4) = (fx, fy, u0, v0) px; ``camera_K`` (C, 4) the pinhole of each camera."""

    camera_K: np.ndarray
    image: np.ndarray
    point: np.ndarray
    camera: np.ndarray
    sigma_px: np.ndarray
    ideal_px: np.ndarray
    K: np.ndarray
    distortion: np.ndarray | None

    def rejected(self) -> np.ndarray:
        """(N,) bool: the marks the robust start rejected."""
        return self.sigma_px >= REJECTED_SIGMA_PX

    def rejecting(self, rows: np.ndarray) -> MarkObservations:
        """A copy in which the marks of ``rows`` are rejected."""
        sigma = self.sigma_px.copy()
        sigma[rows] = REJECTED_SIGMA_PX
        return replace(self, sigma_px=sigma)

    @classmethod
    def of(cls, block: Block) -> MarkObservations:
        obs = block.observations
        cameras = tuple(block.cameras)
        camera = block.camera_rows()[obs.image]
        camera_K = np.array([pinhole_px(block.cameras[c]) for c in cameras]).reshape(-1, 4)
        ideal = obs.pixel_px.astype(float).copy()
        order = np.argsort(camera, kind="stable")  # the marks of each camera, in one pass
        bounds = np.searchsorted(camera[order], np.arange(len(cameras) + 1))
        for c, cid in enumerate(cameras):
            cam, sel = block.cameras[cid], order[bounds[c]:bounds[c + 1]]
            if len(sel) and not isinstance(cam, OpenCVCamera):  # OpenCV's distortion acts on the projection
                ideal[sel] = corrected_marks_px(cam, obs.pixel_px[sel])
        if not any(isinstance(block.cameras[c], OpenCVCamera) for c in cameras):
            return cls(camera_K, obs.image, obs.point, camera, obs.sigma_px, ideal, camera_K[camera], None)
        coefficients = np.array([cam.distortion.coefficients if isinstance(cam, OpenCVCamera) else np.zeros(8)
                                 for cam in block.cameras.values()]).reshape(-1, 8)
        return cls(camera_K, obs.image, obs.point, camera, obs.sigma_px, ideal, camera_K[camera], coefficients[camera])

    def __len__(self) -> int:
        return len(self.image)


@dataclass(frozen=True, eq=False)
class Priors:
    """The a-priori observations of points and exterior orientations the run uses.

    point_sigma (P, 3) m: σ of the control coordinates (NaN: none; 0: fixed); point (P, 3) m;
    center_sigma (N, 3) m and center (N, 3) m of a-priori projection centres; rotation_sigma
    (N, 3) rad: σ of a rotation prior as a rotation increment in the photo frame (NaN none);
    rotation (N, 3, 3) the M of the prior. fixed_sigma_m, fixed_sigma_rad: the σ that stands in
    for a component held fixed (``FIXED_FRACTION``).
    """

    point_sigma: np.ndarray
    point: np.ndarray
    center_sigma: np.ndarray
    center: np.ndarray
    rotation_sigma: np.ndarray
    rotation: np.ndarray
    fixed_sigma_m: float
    fixed_sigma_rad: float

    def held_point_components(self) -> np.ndarray:
        """(P, 3) bool: the point coordinates held by the datum (σ 0)."""
        return self.point_sigma == 0

    def held_center_components(self) -> np.ndarray:
        """(N, 3) bool: the centre coordinates held by the datum (σ 0)."""
        return self.center_sigma == 0

    def held_rotations(self) -> np.ndarray:
        """(N,) bool: the rotations held by the datum (σ 0)."""
        return np.all(self.rotation_sigma == 0, axis=1)


@dataclass(frozen=True, eq=False)
class State:
    """The current values: ``centers`` (N, 3) m, ``M`` (N, 3, 3) R_photo_from_object,
    ``params`` (N, k) the chart's parameters of the rotations (k = 0 for the manifold),
    ``points`` (P, 3) m, ``extras`` the value of every parameter block, in the problem's order."""

    centers: np.ndarray
    M: np.ndarray
    params: np.ndarray
    points: np.ndarray
    extras: tuple[np.ndarray, ...]

    def with_(self, **changes: Any) -> State:
        return replace(self, **changes)


@dataclass(frozen=True, eq=False)
class Problem:
    """What the solver works on (see the module's docstring).

    chart: the parameterisation of the rotation unknowns, None for the manifold.
    blocks, terms: the extra unknowns and the observations beside the marks and priors.
    centers_start: (N, 3) the approximate centres (the datum of inner constraints).
    start: how the start values were found, in words (the report's ``initial_values``).
    """

    block: Block
    options: AdjustOptions
    chart: rot.Parameterisation | None
    marks: MarkObservations
    priors: Priors
    blocks: tuple[ParameterBlock, ...]
    terms: tuple[ObservationTerm, ...]
    layout: Layout
    centers_start: np.ndarray
    start: dict

    @property
    def n_images(self) -> int:
        return len(self.block.images)

    @property
    def n_points(self) -> int:
        return len(self.block.points)

    def unknown_labels(self) -> list[str]:
        """The label of every unknown of the images' reduced system, in its order: per image
        its rotation x, y, z and position x, y, z, then the parameter blocks' own."""
        labels = [f"image {iid} {kind} {a}" for iid in self.block.images.id for kind in ("rotation", "position")
                  for a in "xyz"]
        return labels + [label for blk in self.blocks for label in blk.labels()]

    @property
    def mark_block(self) -> int | None:
        """The index of the block that models the marks (a ``MarkModel``: a self-calibration
        in either form), or None."""
        for b, blk in enumerate(self.blocks):
            if isinstance(blk, MarkModel):
                return b
        return None

    @property
    def mark_model(self) -> int | None:
        """The index of the block whose unknowns enter the marks on the bulk path
        (``MarkModel``), or None."""
        b = self.mark_block
        return b if b is not None and self.blocks[b].size and self.blocks[b].bulk() else None

    @property
    def camera_block(self) -> int | None:
        """The index of the block of the cameras in the OpenCV form (``OpenCVCameras``), or None."""
        for b, blk in enumerate(self.blocks):
            if isinstance(blk, OpenCVCameras):
                return b
        return None

    @property
    def camera_columns(self) -> int:
        """The columns of every image's block beyond its pose on the bulk path: the most
        unknowns of a camera in the OpenCV form where each is the camera of one image (0
        without them)."""
        c = self.camera_block
        if c is None:
            return 0
        cams = self.blocks[c]
        assert isinstance(cams, OpenCVCameras)
        return cams.per_image

    def mark_terms(self, state: State, *, with_derivatives: bool = False, rows: np.ndarray | None = None) -> MarkTerms:
        """The marks, pinholes and distortions the solver takes at ``state``: fixed, or from
        the current value of the ``mark_model`` or of the cameras in the OpenCV form."""
        b = self.mark_model
        if b is None:
            m = self.marks
            K, D = m.K, m.distortion
            c = self.camera_block
            if c is not None:
                cams = self.blocks[c]
                assert isinstance(cams, OpenCVCameras) and D is not None
                K, D = cams.mark_values(state.extras[c], K, D)
            if rows is None:
                return MarkTerms(m.ideal_px, K, distortion=D)
            return MarkTerms(m.ideal_px[rows], K[rows], distortion=None if D is None else D[rows])
        model = self.blocks[b]
        assert isinstance(model, MarkModel)
        return model.marks(state.extras[b], with_derivatives=with_derivatives, rows=rows)

    def initial_state(self, centers: np.ndarray, M: np.ndarray, points: np.ndarray) -> State:
        return State(centers, M, self.chart_params(M), points, tuple(b.initial() for b in self.blocks))

    def chart_params(self, M: np.ndarray) -> np.ndarray:
        """(N, k) the chart's parameters of the rotations ``M`` (k = 0 for the manifold)."""
        if self.chart is None:
            return np.zeros((len(M), 0))
        return rot.from_matrix(M, self.chart, warn=False).reshape(len(M), self.chart.size)



def default_priors(block: Block, options: AdjustOptions, centers: np.ndarray, points: np.ndarray) -> Priors:
    """The priors of the run: control coordinates (datum control), a-priori exterior
    orientations, and the σ that stands in for a fixed component."""
    pts, im = block.points, block.images
    if options.datum == "control":
        point_sigma = np.where(pts.is_control[:, None], pts.sigma, np.nan)
    else:
        point_sigma = np.full(pts.sigma.shape, np.nan)
    point = np.where(np.isfinite(point_sigma), pts.coordinates, np.nan)
    center_sigma = im.sigma_center.copy()
    center = np.where(np.isfinite(center_sigma), im.center_in_object, np.nan)
    # a rotation prior: σ of the block's parameters -> σ of a rotation increment (first order)
    rotation_sigma = np.full((len(im), 3), np.nan)
    rotation = np.full((len(im), 3, 3), np.nan)
    has = np.all(np.isfinite(im.sigma_rotation), axis=1) & np.all(np.isfinite(im.rotation_params), axis=1)
    if np.any(has):
        J = rot.tangent_jacobian(im.rotation_params[has], block.rotation)
        cov = np.einsum("nik,nk,njk->nij", J, im.sigma_rotation[has] ** 2, J)
        rotation_sigma[has] = np.sqrt(np.diagonal(cov, axis1=1, axis2=2))
        rotation[has] = im.M(block.rotation)[has]
    # the angular σ of the sharpest ray, and a typical distance from the images to the points
    fpx = min(min(pinhole_px(cam)[:2]) for cam in block.cameras.values())
    obs = block.observations
    ray_rad = float(np.min(obs.sigma_px)) / fpx if len(obs) else 1e-5
    depth = float(np.median(np.linalg.norm(points[obs.point] - centers[obs.image], axis=1))) if len(obs) else 1.0
    return Priors(point_sigma, point, center_sigma, center, rotation_sigma, rotation,
                  FIXED_FRACTION * ray_rad * depth, FIXED_FRACTION * ray_rad)


def build_problem(block: Block, options: AdjustOptions, centers: np.ndarray, M: np.ndarray, points: np.ndarray,
                  start: dict, *, priors: Priors | None = None) -> tuple[Problem, State]:
    """The problem of adjusting ``block`` as ``options`` say from the start values ``centers``
    (N, 3), ``M`` (N, 3, 3), ``points`` (P, 3), and its state there. ``priors``: the priors
    to use instead of the block's (a free network's minimal constraints)."""
    priors = priors or default_priors(block, options, centers, points)
    run = RunContext.of(block, options, priors.fixed_sigma_m, priors.fixed_sigma_rad)
    blocks = parameter_blocks(run)
    terms = observation_terms(run, blocks)
    problem = Problem(block, options, options.parameterisation, MarkObservations.of(block), priors, blocks, terms,
                      Layout.of(blocks), centers.copy(), dict(start))
    return problem, problem.initial_state(centers, M, points)
