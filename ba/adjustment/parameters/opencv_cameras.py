"""Self-calibration of cameras in the OpenCV form: the parameters of their models
(``Block.opencv_calibration``: f, fx, fy, cx, cy, k1 ... k6, p1, p2, whichever each camera's
model has) as unknowns, the distortion on the projection side.

Where every such camera is the camera of one image (BAL's and Bundler's cameras, one per
image), on the bulk path its unknowns are columns of its image's block, beside the six of the
pose, so that the points' Schur complement and the images' sparse system take them as they
take the poses, and a free network of thousands of images with thousands of cameras stays
sparse. Cameras shared by several images (a COLMAP model's) border the images' system, as
the photogrammetric self-calibration's unknowns do.

The block's value is (C, 12): every camera's values in the order of
``ba.geometry.camera.INTRINSICS`` (fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6); a
model's ``f`` is one unknown that moves fx and fy together.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ba.adjustment.errors import AdjustmentError
from ba.adjustment.parameters.base import Counts, GraphContext, ParameterBlock, Slot
from ba.adjustment.parameters.interior import OPENCV_CAMERA_UNITS, InteriorResult
from ba.adjustment.statistics.significance import significance
from ba.block.model import Block
from ba.geometry.camera import INTRINSICS, OpenCVCamera, OpenCVDistortion, model_parameters
from ba.geometry.camera.opencv_models import intrinsic_index

__all__ = ["OpenCVCameras", "OPENCV_CAMERA_UNITS"]

# gtsam's calibrations hold no model with one focal length that also distorts (its Cal3Bundler
# does not distort in gtsam 4.3), none with OpenCV's k3 ... k6, and Cal3DS2 has a skew of its own
_NOT_ON_THE_GRAPH = ("the self-calibration of cameras in the OpenCV form runs on the bulk path only (solver 'bulk'): "
                     "gtsam's calibrations cannot hold the parameters of COLMAP's models one for one")



@dataclass(frozen=True, eq=False)
class OpenCVCameras(ParameterBlock):
    """The estimated parameters of the cameras in the OpenCV form: ``cameras`` every camera id
    of the block (rows of the value), ``estimated`` camera row -> its estimated parameters
    (names of its model, in the model's order), ``image_of`` camera row -> the row of its
    images (one on the bulk path), ``start`` (C, 12), ``mark_camera`` (N,) each mark's
    camera row."""

    block: Block
    cameras: tuple[str, ...]
    estimated: dict[int, tuple[str, ...]]
    image_of: dict[int, tuple[int, ...]]
    start: np.ndarray
    mark_camera: np.ndarray

    symbol = "C"  # the letter of its gtsam keys

    @classmethod
    def of(cls, block: Block, estimate: Sequence[str]) -> OpenCVCameras | None:
        """The unknowns of ``estimate`` for every camera in the OpenCV form that marks see;
        None where nothing is estimated."""
        cameras = tuple(block.cameras)
        camera_of_image = block.camera_rows()
        mark_camera = camera_of_image[block.observations.image]
        seen = set(mark_camera.tolist())
        start = np.zeros((len(cameras), len(INTRINSICS)))
        estimated: dict[int, tuple[str, ...]] = {}
        for c, cid in enumerate(cameras):
            cam = block.cameras[cid]
            if not isinstance(cam, OpenCVCamera):
                continue
            start[c] = cam.intrinsics
            names = tuple(n for n in model_parameters(cam.model) if n in estimate)
            if names and c in seen:
                estimated[c] = names
        if not estimated:
            return None
        # the images of every estimated camera, in one pass over the images (sorted by camera)
        order = np.argsort(camera_of_image, kind="stable")
        bounds = np.searchsorted(camera_of_image[order], np.arange(len(cameras) + 1))
        image_of = {c: tuple(order[bounds[c]:bounds[c + 1]].tolist()) for c in estimated}
        return cls(block, cameras, estimated, image_of, start, mark_camera)

    @classmethod
    def from_run(cls, run: Any) -> OpenCVCameras | None:
        """The run's self-calibration of its cameras in the OpenCV form (``RunContext``)."""
        estimate = run.options.estimated_opencv_calibration(run.block)
        return cls.of(run.block, estimate) if estimate else None

    # -- the unknowns ------------------------------------------------------------------

    @property
    def size(self) -> int:
        return sum(len(n) for n in self.estimated.values())

    @property
    def per_image(self) -> int:
        """The columns of an image's block beyond its pose (the most any camera has), where
        the cameras are ``attached``, else 0."""
        return max(len(n) for n in self.estimated.values()) if self.attached else 0

    def labels(self) -> list[str]:
        return [f"camera {self.cameras[c]} {n}" for c, names in self.estimated.items() for n in names]

    def offsets(self) -> dict[int, int]:
        """Camera row -> the offset of its unknowns in the block's step."""
        out, o = {}, 0
        for c, names in self.estimated.items():
            out[c] = o
            o += len(names)
        return out

    def initial(self) -> np.ndarray:
        return self.start.copy()

    def retract(self, value: np.ndarray, delta: np.ndarray) -> np.ndarray:
        out = value.copy()
        offsets = self.offsets()
        for c, names in self.estimated.items():
            for t, name in enumerate(names):
                for k in intrinsic_index(name):  # a model's f moves fx and fy together
                    out[c, k] = value[c, k] + delta[offsets[c] + t]
        return out

    def slots(self) -> list[Slot]:
        offsets = self.offsets()
        return [Slot(self.symbol, c, offsets[c], len(names)) for c, names in self.estimated.items()]

    def counts(self) -> Counts:
        return Counts({}, {"interior orientation": self.size})

    @property
    def attached(self) -> bool:
        """Whether every estimated camera is the camera of one image: then on the bulk path
        its unknowns are columns of that image's block, else they border the images' system."""
        return all(len(images) == 1 for images in self.image_of.values())

    def mark_columns(self, *, in_image: bool) -> np.ndarray:
        """(N, 12) per mark the column of each of its camera's values (INTRINSICS' order), -1
        where the value is held (fx and fy share one where the model has f): among the block's
        unknowns, or ``in_image`` in its image's block (6, 7, ...: ``attached``)."""
        table = np.full((len(self.cameras), len(INTRINSICS)), -1, dtype=np.int64)  # per camera, gathered per mark
        offsets = self.offsets()
        for c, names in self.estimated.items():
            first = 6 if in_image else offsets[c]
            for t, name in enumerate(names):
                table[c, list(intrinsic_index(name))] = first + t
        return table[self.mark_camera]

    # -- the marks ---------------------------------------------------------------------

    def estimated_marks(self) -> np.ndarray:
        """(n,) the rows of the marks whose camera is estimated."""
        estimated = np.zeros(len(self.cameras), dtype=bool)
        estimated[list(self.estimated)] = True
        return np.flatnonzero(estimated[self.mark_camera])

    def mark_values(self, value: np.ndarray, K: np.ndarray, D: np.ndarray,
                    rows: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(K (N, 4), D (N, 8)): the marks' pinholes and distortions with those of the estimated
        cameras at ``value`` (the others as given); ``rows``: (the rows in K and D of the marks
        of estimated cameras, their camera rows), for K and D in another order than the
        block's (default: ``estimated_marks()``)."""
        K, D = K.copy(), D.copy()
        if rows is None:
            marks = self.estimated_marks()
            rows = (marks, self.mark_camera[marks])
        at, camera = rows
        K[at] = value[camera, :4]
        D[at] = value[camera, 4:]
        return K, D

    def image_places(self) -> np.ndarray:
        """(size, 2) where the bulk solver keeps each unknown of the block, in the order of its
        step: (its camera's image row, its column in that image's block) (``attached``)."""
        places = [(self.image_of[c][0], 6 + t) for c, names in self.estimated.items() for t in range(len(names))]
        return np.array(places, dtype=np.int64).reshape(-1, 2)

    def camera(self, value: np.ndarray, c: int) -> OpenCVCamera:
        """Camera row ``c`` with its values at ``value``."""
        cam = self.block.cameras[self.cameras[c]]
        assert isinstance(cam, OpenCVCamera)
        v = value[c]
        return OpenCVCamera(fx_px=v[0], fy_px=v[1], cx_px=v[2], cy_px=v[3], image_size_px=cam.image_size_px,
                            pixel_origin="corner", model=cam.model,
                            distortion=OpenCVDistortion.from_coefficients(v[4:]))

    # -- gtsam -------------------------------------------------------------------------

    def graph_insert(self, graph: GraphContext, values: Any, value: np.ndarray) -> None:
        raise AdjustmentError(_NOT_ON_THE_GRAPH)

    def graph_read(self, graph: GraphContext, values: Any, value: np.ndarray) -> np.ndarray:
        raise AdjustmentError(_NOT_ON_THE_GRAPH)

    # -- the result --------------------------------------------------------------------

    def adjusted_block(self, block: Block, value: np.ndarray) -> Block:
        cameras = dict(block.cameras)
        for c in self.estimated:
            cameras[self.cameras[c]] = self.camera(value, c)
        return block.replace(cameras=cameras)

    def result(self, problem: Any, state: Any, value: np.ndarray, stats: Any) -> Sequence[InteriorResult]:
        out, offsets = [], self.offsets()
        for c, names in self.estimated.items():
            cam = self.block.cameras[self.cameras[c]]
            assert isinstance(cam, OpenCVCamera)
            model = model_parameters(cam.model)
            values = {n: float(value[c, intrinsic_index(n)[0]]) for n in model}
            cov = stats.covariance
            if cov is None or not np.all(np.isfinite(cov)):
                out.append(InteriorResult(self.cameras[c], values, names, {}, None, [], {}, form="opencv camera"))
                continue
            o = offsets[c]
            blk = cov[o:o + len(names), o:o + len(names)]
            s = np.sqrt(np.diag(blk))
            tests = {n: significance(values[n], sv, stats.redundancy) for n, sv in zip(names, s) if n in INTRINSICS[4:]}
            out.append(InteriorResult(self.cameras[c], values, names, dict(zip(names, map(float, s))), blk, [], tests,
                                      form="opencv camera"))
        return out
