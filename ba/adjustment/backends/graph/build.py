"""The adjustment as a gtsam factor graph: the only module besides its sibling ``solver`` that
imports gtsam.

One ``Pose3`` per image (``R_object_from_camera`` and the projection centre) and one
``Point3`` per object point; gtsam's native ``GenericProjectionFactorCal3_S2`` for every
image observation of a camera without unknowns (a fixed photogrammetric distortion is applied
to the measurement once, as a correction, so that the residual is DBAT's ``projection -
correction(measured)``); ``PriorFactorPoint3`` for control points (per component),
``PoseTranslationPrior3D`` / ``PriorFactorPose3`` for a-priori exterior orientation; then what
each parameter block and observation term adds (``graph_insert``, ``graph_priors``,
``graph_factors``, and the marks a mark model takes over). Keys: ``x`` i for the pose of image
row i, ``l`` j for point row j, and each block's slots their letter (lower case) with the
camera or strip row.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ba.adjustment.errors import AdjustmentError
from ba.adjustment.parameters.base import MarkModel, Slot
from ba.adjustment.problem import Problem, State
from ba.conventions.frames import rotation_object_from_camera, rotation_photo_from_object
from ba.geometry.camera import OpenCVCamera

__all__ = ["Graph", "gtsam_module", "pose3", "build_factors", "insert_values", "read_state"]


def gtsam_module():
    """gtsam, imported (here, and in the sibling solver module, only)."""
    import gtsam

    return gtsam


def pose3(gtsam: Any, M: np.ndarray, center: np.ndarray) -> Any:
    """gtsam's ``Pose3`` (world_from_camera) of an image with ``M = R_photo_from_object``."""
    return gtsam.Pose3(gtsam.Rot3(rotation_object_from_camera(M)), center)


@dataclass
class Graph:
    """The ``GraphContext`` of ``ba.adjustment.parameters.base``: gtsam, the factor graph being
    built, the keys, and the noise models of the marks (robust where the options say so)."""

    gtsam: Any
    graph: Any
    robust: str = "none"
    robust_threshold: float = 3.0
    noise: dict[float, Any] = field(default_factory=dict)

    @classmethod
    def new(cls, problem: Problem) -> Graph:
        gtsam = gtsam_module()
        return cls(gtsam, gtsam.NonlinearFactorGraph(), problem.options.robust, problem.options.robust_threshold)

    def pose_key(self, image: int) -> int:
        return int(self.gtsam.symbol("x", image))

    def point_key(self, point: int) -> int:
        return int(self.gtsam.symbol("l", point))

    def key(self, slot: Slot) -> int:
        return int(self.gtsam.symbol(slot.symbol.lower(), slot.index))

    def mark_noise(self, sigma_px: float) -> Any:
        model = self.noise.get(sigma_px)
        if model is None:
            gtsam = self.gtsam
            model = gtsam.noiseModel.Isotropic.Sigma(2, float(sigma_px))
            if self.robust != "none":
                k = self.robust_threshold
                m = gtsam.noiseModel.mEstimator
                est = m.Huber.Create(k) if self.robust == "huber" else m.Cauchy.Create(k)
                model = gtsam.noiseModel.Robust.Create(est, model)
            self.noise[sigma_px] = model
        return model


def _mark_factors(g: Graph, problem: Problem, state: State) -> None:
    """The image observations: those of a mark model as it says, the others native."""
    gtsam, m = g.gtsam, problem.marks
    native = np.ones(len(m), dtype=bool)
    b = problem.mark_block  # with or without bulk support (the OpenCV form has none)
    if b is not None:
        model = problem.blocks[b]
        assert isinstance(model, MarkModel)
        native &= ~model.graph_mark_factors(g, problem, state.extras[b])
    cameras = [problem.block.cameras[c] for c in problem.block.cameras]
    cal = [_calibration(gtsam, cid, cam, K) for cid, cam, K in zip(problem.block.cameras, cameras, m.camera_K)]
    img, pt, cam, sig = m.image.tolist(), m.point.tolist(), m.camera.tolist(), m.sigma_px.tolist()
    for k in np.flatnonzero(native).tolist():
        c = cam[k]
        # a camera in the OpenCV form distorts the projection (Cal3DS2); ideal_px is its measured mark
        Factor = gtsam.GenericProjectionFactorCal3DS2 if isinstance(cameras[c], OpenCVCamera) else \
            gtsam.GenericProjectionFactorCal3_S2
        g.graph.add(Factor(m.ideal_px[k], g.mark_noise(sig[k]), g.pose_key(img[k]), g.point_key(pt[k]), cal[c]))


def _calibration(gtsam: Any, camera_id: str, camera: Any, K: np.ndarray) -> Any:
    """gtsam's calibration of a camera held fixed: the pinhole K = (fx, fy, u0, v0) px, with
    its OpenCV distortion as Cal3DS2 (k1, k2, p1, p2: gtsam has no k3 ... k6)."""
    if not isinstance(camera, OpenCVCamera):
        return gtsam.Cal3_S2(K[0], K[1], 0.0, K[2], K[3])
    d = camera.distortion
    if d.k3 or d.is_rational:
        raise AdjustmentError(f"camera {camera_id} ({camera.model}): gtsam's Cal3DS2 has no k3, k4, k5, k6; adjust it "
                              "with the bulk solver (solver 'bulk')")
    return gtsam.Cal3DS2(K[0], K[1], 0.0, K[2], K[3], d.k1, d.k2, d.p1, d.p2)


def _prior_factors(g: Graph, problem: Problem, state: State) -> None:
    """Control points (per component) and a-priori exterior orientations."""
    gtsam, p = g.gtsam, problem.priors
    for j in np.flatnonzero(np.any(np.isfinite(p.point_sigma), axis=1)):
        s = p.point_sigma[j]
        prec = np.where(np.isfinite(s), 1.0 / np.square(np.where(s > 0, s, p.fixed_sigma_m)), 0.0)
        prior = np.where(np.isfinite(p.point[j]), p.point[j], state.points[j])
        g.graph.add(gtsam.PriorFactorPoint3(g.point_key(int(j)), prior, gtsam.noiseModel.Diagonal.Precisions(prec)))
    for i in range(problem.n_images):
        s = p.center_sigma[i]
        if np.any(np.isfinite(s)):
            prec = np.where(np.isfinite(s), 1.0 / np.square(np.where(s > 0, s, p.fixed_sigma_m)), 0.0)
            prior = np.where(np.isfinite(p.center[i]), p.center[i], state.centers[i])
            g.graph.add(gtsam.PoseTranslationPrior3D(g.pose_key(i), prior, gtsam.noiseModel.Diagonal.Precisions(prec)))
        s = p.rotation_sigma[i]
        if np.all(np.isfinite(s)):
            # a prior on the rotation alone: on the pose, with zero precision on the translation;
            # its σ is that of a rotation increment in the camera frame (|D s| = s)
            sr = np.where(s > 0, s, p.fixed_sigma_rad)
            prec = np.concatenate([1.0 / sr**2, np.zeros(3)])
            g.graph.add(gtsam.PriorFactorPose3(g.pose_key(i), pose3(gtsam, p.rotation[i], state.centers[i]),
                                               gtsam.noiseModel.Diagonal.Precisions(prec)))


def build_factors(problem: Problem, state: State) -> Graph:
    """The factor graph of ``problem`` (its priors at ``state`` where they hold a component)."""
    g = Graph.new(problem)
    _mark_factors(g, problem, state)
    _prior_factors(g, problem, state)
    for term in problem.terms:
        term.graph_factors(g, problem, state)
    for b, blk in enumerate(problem.blocks):
        blk.graph_priors(g, state.extras[b])
    return g


def insert_values(g: Graph, problem: Problem, state: State) -> Any:
    """gtsam ``Values`` of ``state``."""
    gtsam = g.gtsam
    values = gtsam.Values()
    for i in range(problem.n_images):
        values.insert(g.pose_key(i), pose3(gtsam, state.M[i], state.centers[i]))
    for j in range(problem.n_points):
        values.insert(g.point_key(j), gtsam.Point3(*state.points[j]))
    for b, blk in enumerate(problem.blocks):
        blk.graph_insert(g, values, state.extras[b])
    return values


def read_state(g: Graph, problem: Problem, values: Any, state: State) -> State:
    """The state that gtsam ``values`` hold (the chart's parameters re-extracted)."""
    M, centers = np.empty_like(state.M), np.empty_like(state.centers)
    for i in range(problem.n_images):
        pose = values.atPose3(g.pose_key(i))
        M[i] = rotation_photo_from_object(pose.rotation().matrix())
        centers[i] = pose.translation()
    points = np.array([values.atPoint3(g.point_key(j)) for j in range(problem.n_points)]).reshape(-1, 3)
    extras = tuple(blk.graph_read(g, values, state.extras[b]) for b, blk in enumerate(problem.blocks))
    return State(centers, M, state.params, points, extras)
