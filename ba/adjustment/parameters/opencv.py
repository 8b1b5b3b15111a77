"""Self-calibration in the OpenCV form: gtsam's ``Cal3DS2`` as the unknown of each camera and
its ``GeneralSFMFactor2Cal3DS2`` for every image observation (the gtsam path only).

The OpenCV form distorts the *ideal* projection (``u = fx xd + s yd + u0``, ``v = fy yd + v0``,
``(xd, yd)`` the normalised point with k1, k2 and p1, p2), where the photogrammetric form
corrects the measured point (``ba.adjustment.parameters.interior``). The start of each camera
is the OpenCV fit of its photogrammetric camera (``opencv_camera_from_interior_orientation``);
the result is reported in OpenCV's terms and carried back into the block as the
photogrammetric fit of the estimated camera (``interior_orientation_from_opencv_camera``,
with its residual).

The estimated components follow the short names of ``ba.block.CALIBRATION_PARAMETERS``: c
(and as) -> fx and fy (Cal3DS2 has no fixed aspect ratio: both are free whenever c is), x0, y0
-> u0, v0, k1, k2, p1, p2 -> themselves, sk -> s; k3 has no counterpart in Cal3DS2 and stays 0
(a warning says so). A component that is not estimated is held by a tight prior. The block's
unknowns are the whole Cal3DS2 vector (9) of each camera, as gtsam's variable is; the held
components are no unknowns in the counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ba.adjustment.parameters.base import Counts, GraphContext, MarkModel, MarkTerms, ParameterBlock, Slot
from ba.adjustment.parameters.interior import OPENCV_UNITS, InteriorResult
from ba.adjustment.statistics.significance import significance
from ba.block.model import Block
from ba.geometry.camera import (
    InteriorOrientation,
    OpenCVCamera,
    OpenCVDistortion,
    interior_orientation_from_opencv_camera,
    opencv_camera_from_interior_orientation,
)
from ba.geometry.collinearity import project_opencv

__all__ = ["COMPONENTS", "UNITS", "OpenCVInteriorOrientation"]

#: the components of gtsam's Cal3DS2 vector, in its order
COMPONENTS = ("fx", "fy", "s", "u0", "v0", "k1", "k2", "p1", "p2")
UNITS = OPENCV_UNITS
_FROM_NAME = {"c": ("fx", "fy"), "as": ("fx", "fy"), "x0": ("u0",), "y0": ("v0",), "k1": ("k1",), "k2": ("k2",),
              "p1": ("p1",), "p2": ("p2",), "sk": ("s",)}
# the σ of a component held fixed (px for fx ... v0, dimensionless for the distortion)
_FIXED_SIGMA = np.array([1e-7, 1e-7, 1e-7, 1e-7, 1e-7, 1e-12, 1e-12, 1e-12, 1e-12])


#: what refuses a camera in the OpenCV form here, in words: this block fits a photogrammetric
#: camera with Cal3DS2 and carries it back
_NEEDED_BY = "the self-calibration in the OpenCV form of photogrammetric cameras"

@dataclass(frozen=True, eq=False)
class OpenCVInteriorOrientation(ParameterBlock, MarkModel):
    """The Cal3DS2 unknowns of the cameras that marks see (``used``: camera rows): the start
    vectors (C, 9), which components are free, the fit of the start (RMS px per camera row),
    and the warnings of the mapping. The value is (C, 9)."""

    block: Block
    cameras: tuple[str, ...]
    used: tuple[int, ...]
    free: np.ndarray
    start: np.ndarray
    start_fit_rms_px: dict[int, float]
    mark_camera: np.ndarray
    warnings: tuple[str, ...]

    symbol = "K"  # the letter of its gtsam keys

    @classmethod
    def of(cls, block: Block, estimate: Sequence[str]) -> OpenCVInteriorOrientation:
        cameras = tuple(block.cameras)
        mark_camera = block.camera_rows()[block.observations.image]
        used = tuple(sorted(set(mark_camera.tolist())))
        free_names: set[str] = set()
        for n in estimate:
            free_names.update(_FROM_NAME.get(n, ()))
        warnings = []
        if "k3" in estimate:
            warnings.append("the OpenCV form (gtsam's Cal3DS2) has no k3: it stays 0")
        if "c" in estimate and "as" not in estimate:
            warnings.append("the OpenCV form estimates fx and fy apart: with c the aspect ratio is free too")
        start, rms = np.zeros((len(cameras), 9)), {}
        for c in used:
            fit = opencv_camera_from_interior_orientation(block.interior_orientation(cameras[c], needed_by=_NEEDED_BY),
                                                          pixel_origin="corner")
            oc = fit.camera
            assert isinstance(oc, OpenCVCamera)
            d = oc.distortion
            start[c] = [oc.fx_px, oc.fy_px, 0.0, oc.cx_px, oc.cy_px, d.k1, d.k2, d.p1, d.p2]
            rms[c] = fit.rms_px
        free = np.array([n in free_names for n in COMPONENTS])
        return cls(block, cameras, used, free, start, rms, mark_camera, tuple(warnings))

    @classmethod
    def from_run(cls, run: Any) -> OpenCVInteriorOrientation | None:
        """The run's self-calibration in the OpenCV form (``RunContext``)."""
        estimate = run.calibration("opencv")
        return cls.of(run.block, estimate) if estimate else None

    @property
    def size(self) -> int:
        return 9 * len(self.used)

    def camera_parameters(self) -> list[tuple[str, str]]:
        return [(self.cameras[c], n) for c in self.used for n in COMPONENTS]

    def labels(self) -> list[str]:
        return [f"camera {c} {n}" for c, n in self.camera_parameters()]

    def initial(self) -> np.ndarray:
        return self.start.copy()

    def retract(self, value: np.ndarray, delta: np.ndarray) -> np.ndarray:
        out = value.copy()
        for k, c in enumerate(self.used):
            out[c] = value[c] + delta[9 * k:9 * k + 9]  # Cal3DS2's retraction is the sum of its vectors
        return out

    def slots(self) -> list[Slot]:
        return [Slot(self.symbol, c, 9 * k, 9) for k, c in enumerate(self.used)]

    def counts(self) -> Counts:
        return Counts({}, {"interior orientation": int(np.count_nonzero(self.free)) * len(self.used)})

    def bulk(self) -> bool:
        return False

    def opencv_camera(self, value: np.ndarray, c: int) -> OpenCVCamera:
        v = value[c]  # (its skew s has no place in OpenCVCamera: residuals_px adds it)
        cam = self.block.cameras[self.cameras[c]]
        return OpenCVCamera(fx_px=v[0], fy_px=v[1], cx_px=v[3], cy_px=v[4], image_size_px=cam.image_size_px,
                            pixel_origin="corner", distortion=OpenCVDistortion(k1=v[5], k2=v[6], p1=v[7], p2=v[8]))

    # -- the marks (gtsam only) --------------------------------------------------------

    def marks(self, value: np.ndarray, *, with_derivatives: bool = False, rows: np.ndarray | None = None) -> MarkTerms:
        raise NotImplementedError("the OpenCV form distorts the projection, not the marks: it runs on the gtsam path")

    def mark_columns(self) -> np.ndarray:
        raise NotImplementedError("the OpenCV form runs on the gtsam path")

    def mark_pixel_mm(self) -> np.ndarray:
        raise NotImplementedError("the OpenCV form runs on the gtsam path")

    def mark_jacobian(self, rows: np.ndarray, residual: np.ndarray, terms: MarkTerms,
                      weights: np.ndarray | None = None) -> np.ndarray:
        raise NotImplementedError("the OpenCV form runs on the gtsam path")

    def residuals_whitened(self, problem: Any, state: Any, value: np.ndarray) -> np.ndarray:
        return self.residuals_px(state, value) / self.block.observations.sigma_px[:, None]

    def residuals_px(self, state: Any, value: np.ndarray) -> np.ndarray:
        """(N, 2) projection - measurement of every mark in pixels (u right, v down)."""
        obs = self.block.observations
        out = np.full((len(obs), 2), np.nan)
        for c in self.used:
            sel = np.flatnonzero(self.mark_camera == c)
            cam, v = self.opencv_camera(value, c), value[c]
            for i in np.unique(obs.image[sel]):
                rows = sel[obs.image[sel] == i]
                proj = project_opencv(state.points[obs.point[rows]], state.centers[i], state.M[i], camera=cam).pixel_px
                if v[2] != 0.0:  # the skew term s yd of Cal3DS2
                    proj = proj + np.column_stack([v[2] * (proj[:, 1] - v[4]) / v[1], np.zeros(len(rows))])
                out[rows] = proj - obs.pixel_px[rows]
        return out

    # -- gtsam -----------------------------------------------------------------------

    def graph_insert(self, graph: GraphContext, values: Any, value: np.ndarray) -> None:
        for slot in self.slots():
            values.insert(graph.key(slot), graph.gtsam.Cal3DS2(value[slot.index]))

    def graph_read(self, graph: GraphContext, values: Any, value: np.ndarray) -> np.ndarray:
        out = value.copy()
        for slot in self.slots():
            out[slot.index] = np.asarray(values.atCal3DS2(graph.key(slot)).vector(), dtype=float)
        return out

    def graph_priors(self, graph: GraphContext, value: np.ndarray) -> None:
        gtsam = graph.gtsam
        prec = np.where(self.free, 0.0, 1.0 / _FIXED_SIGMA**2)
        for slot in self.slots():
            graph.graph.add(gtsam.PriorFactorCal3DS2(graph.key(slot), gtsam.Cal3DS2(self.start[slot.index]),
                                                     gtsam.noiseModel.Diagonal.Precisions(prec)))

    def graph_mark_factors(self, graph: GraphContext, problem: Any, value: np.ndarray) -> np.ndarray:
        """Every mark as a GeneralSFMFactor2Cal3DS2 (the measured pixels, corner origin, as
        the block holds them: the same frame as the pinhole's u0, v0)."""
        gtsam = graph.gtsam
        obs = self.block.observations
        key = {s.index: graph.key(s) for s in self.slots()}
        for k in range(len(obs)):
            graph.graph.add(gtsam.GeneralSFMFactor2Cal3DS2(obs.pixel_px[k], graph.mark_noise(float(obs.sigma_px[k])),
                                                           graph.pose_key(int(obs.image[k])), graph.point_key(int(obs.point[k])),
                                                           key[int(self.mark_camera[k])]))
        return np.ones(len(obs), dtype=bool)

    # -- the result ------------------------------------------------------------------

    def photogrammetric_cameras(self, value: np.ndarray) -> tuple[dict[str, InteriorOrientation], dict[str, float]]:
        """The photogrammetric fit of every estimated camera (for the block), and its RMS (px)."""
        cams: dict[str, InteriorOrientation] = {c: self.block.interior_orientation(c, needed_by=_NEEDED_BY)
                                                for c in self.block.cameras}
        rms = {}
        for c in self.used:
            cid = self.cameras[c]
            fit = interior_orientation_from_opencv_camera(self.opencv_camera(value, c),
                                                          pixel_size_mm=cams[cid].pixel_size_mm)
            assert isinstance(fit.camera, InteriorOrientation)
            cams[cid], rms[cid] = fit.camera, fit.rms_px
        return cams, rms

    def adjusted_block(self, block: Block, value: np.ndarray) -> Block:
        """The block with the photogrammetric fit of every estimated camera."""
        return block.replace(cameras=self.photogrammetric_cameras(value)[0])

    def notes(self, value: np.ndarray) -> list[str]:
        _, rms = self.photogrammetric_cameras(value)
        return list(self.warnings) + ["the adjusted block holds the photogrammetric fit of the OpenCV-form camera (RMS "
                                      + ", ".join(f"{cid} {r:.3g} px" for cid, r in rms.items()) + " over the format)"]

    def result(self, problem: Any, state: Any, value: np.ndarray, stats: Any) -> Sequence[InteriorResult]:
        free = [COMPONENTS[k] for k in np.flatnonzero(self.free)]
        out = []
        for k, c in enumerate(self.used):
            values = dict(zip(COMPONENTS, map(float, value[c])))
            cov = stats.covariance
            if cov is None or not cov.size or not np.all(np.isfinite(cov)):
                out.append(InteriorResult(self.cameras[c], values, tuple(free), {}, None, [], {}, form="opencv"))
                continue
            blk = cov[9 * k:9 * k + 9, 9 * k:9 * k + 9][np.ix_(self.free, self.free)]
            s = np.sqrt(np.diag(blk))
            tests = {n: significance(values[n], sv, stats.redundancy) for n, sv in zip(free, s)
                     if n in ("k1", "k2", "p1", "p2", "s")}
            out.append(InteriorResult(self.cameras[c], values, tuple(free), dict(zip(free, map(float, s))), blk, [], tests,
                                      form="opencv"))
        return out
