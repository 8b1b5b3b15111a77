"""The bulk solver as a backend of the Levenberg-Marquardt loop (``ba.adjustment.loop``): the
image observations linearised over arrays, the points eliminated, the images' system (with
the extra unknowns' border) solved by Cholesky."""

from __future__ import annotations

import re

import numpy as np

from ba.adjustment.backends.bulk import normal, reduced
from ba.adjustment.backends.bulk.normal import BulkMarks, LinearSystem
from ba.adjustment.backends.bulk.reduced import Damping, SingularPoints, Step
from ba.adjustment.chart import chart_damping, retract_poses
from ba.adjustment.loop import PointsDefect, RankDefect
from ba.adjustment.problem import Problem, State
from ba.block.arrays import listed

__all__ = ["retract", "BulkBackend"]


def retract(problem: Problem, state: State, step: Step, scale: float = 1.0) -> State:
    """The state after ``step`` (times ``scale``): the poses in the chart of the
    parameterisation, the points and every parameter block by its own chart."""
    dc, dp, de = scale * step.images, scale * step.points, scale * np.asarray(step.extra)
    centers, M, params = retract_poses(problem.chart, state.centers, state.M, state.params, dc)
    extras = tuple(blk.retract(state.extras[b], de[problem.layout.span(b)]) if blk.size else state.extras[b]
                   for b, blk in enumerate(problem.blocks))
    return State(centers, M, params, state.points + dp, extras)


def _image_damping(poses: np.ndarray, U: np.ndarray) -> np.ndarray:
    """(n, d, d) Marquardt's damping of the images' blocks: the poses' (n, 6, 6) from the
    chart, and the diagonal of U for the cameras' values that are unknowns of the images."""
    d = U.shape[1]
    if d == 6:
        return poses
    out = np.zeros(U.shape)
    out[:, :6, :6] = poses
    t = np.arange(6, d)
    out[:, t, t] = np.maximum(U[:, t, t], 1e-12)
    return out


class BulkBackend:
    """The bulk solver's linearisation, step and cost of ``problem`` from ``state``."""

    def __init__(self, problem: Problem, state: State, marks: BulkMarks | None = None):
        self.problem, self.state = problem, state
        self.marks = marks if marks is not None else BulkMarks.of(problem)
        self.system: LinearSystem | None = None
        self.damping: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None = None

    def cost(self) -> float:
        return normal.cost(self.problem, self.state, self.marks)

    def linearise(self) -> None:
        self.system = normal.linearise(self.problem, self.state, self.marks)
        self.damping = None

    def step(self, lam: float) -> tuple[Step, float]:
        ls = self.system
        assert ls is not None
        damping = None
        if lam > 0:
            if self.damping is None:
                s = self.state
                extra = np.maximum(np.diag(ls.H), 1e-12) if ls.H is not None else None
                self.damping = (_image_damping(chart_damping(self.problem.chart, s.M, s.params, ls.U[:, :6, :6]), ls.U),
                                np.maximum(np.diagonal(ls.A, axis1=1, axis2=2), 1e-12), extra)
            damping = Damping(lam, *self.damping)
        try:
            step = reduced.solve(ls, damping)
        except SingularPoints as exc:
            raise PointsDefect(self._singular_points(exc.rows)) from None
        except np.linalg.LinAlgError as exc:
            raise RankDefect(self.where_singular(str(exc))) from None
        return step, step.predicted

    def where_singular(self, text: str) -> str:
        """The rank defect of the reduced system, with the unknown where LAPACK's Cholesky
        stopped (its "k-th leading minor") named by image and component."""
        found = re.search(r"(\d+)-th leading minor", text)
        where = ""
        if found:
            k = int(found.group(1)) - 1
            names = self.problem.unknown_labels()
            if k < len(names):
                where = (f" at {names[k]} (the first unknown that the images before it in the system leave "
                         "undetermined): too few or badly placed points there, or start values far off")
        return f"rank defect: the reduced normal equations of the images are singular{where} ({text})"

    def _singular_points(self, rows: np.ndarray) -> str:
        """The points of ``rows`` and the images that observe them, by id, in words."""
        block = self.problem.block
        seen = np.isin(block.observations.point, rows)
        images = ", ".join(str(i) for i in block.images.id[np.unique(block.observations.image[seen])][:10])
        return (f"rank defect: {len(rows)} point(s) are not determined by their rays as the images stand "
                f"({listed(block.points.id[rows], 10)}; observed in {images}): their rays meet at no angle or at a "
                "projection centre (images at the same position, a point behind or at a camera)")

    def trial(self, step: Step) -> tuple[State, float]:
        new = retract(self.problem, self.state, step)
        return new, normal.cost(self.problem, new, self.marks)

    def commit(self, candidate: State) -> None:
        self.state = candidate
