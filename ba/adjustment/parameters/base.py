"""The protocol of a kind of unknown beside the images' poses and the object points.

Every extra unknown of the adjustment (the interior orientation in either form, the boresight,
the lever arm, the strip shifts and drifts, and those to come) is a ``ParameterBlock``: it
says how many unknowns it has and what they are called, what they start at, how a step
moves them (its chart), its a-priori observations, its gtsam variables and priors, and how it
is reported. Observations that involve images and such unknowns (IMU attitudes, GNSS
positions) are ``ObservationTerm``s. The engine, the covariances, the report and the
comparison loop over both; none of them names a kind. A block whose unknowns enter the image
observations themselves (the photogrammetric interior orientation corrects every mark) is a
``MarkModel`` as well: it gives the marks and their derivatives, and the solver eliminates
its unknowns together with the points.

The unknowns of all blocks form one vector, the blocks one after the other in the order of
the problem (``Layout``); a block sees only its own slice of it. Like Ceres' manifolds
(``Plus(x, 0) = x``), ``retract(value, 0)`` must return ``value``; the tests check that of
every kind.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:  # annotations only: not imported at run time from here
    from ba.adjustment.problem import Problem, State
    from ba.block.model import Block

__all__ = [
    "Counts",
    "PriorTerms",
    "Slot",
    "Contribution",
    "MarkTerms",
    "GraphContext",
    "ParameterResult",
    "KindResult",
    "ParameterBlock",
    "MarkModel",
    "ObservationTerm",
    "Layout",
]


@dataclass(frozen=True)
class Counts:
    """Observations and unknowns by group (the report's names), e.g. ``{"IMU attitudes": 60}``."""

    observations: dict[str, int] = field(default_factory=dict)
    unknowns: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class PriorTerms:
    """A block's a-priori observations of its own unknowns, whitened: residuals r (k,), their
    Jacobian J (k, size) with respect to the block's step."""

    residual: np.ndarray
    jacobian: np.ndarray

    @classmethod
    def none(cls, size: int) -> PriorTerms:
        return cls(np.zeros(0), np.zeros((0, size)))


@dataclass(frozen=True)
class Slot:
    """A group of a block's unknowns that is one gtsam variable: its key is ``symbol`` (a
    letter) with ``index`` (the camera or strip row); ``offset`` within the block, ``size``."""

    symbol: str
    index: int
    offset: int
    size: int


@dataclass(frozen=True)
class Contribution:
    """What a set of observations adds to the normal equations (g = Jᵀ r; the solver solves
    H δ = -g): U (n, 6, 6) and g (n, 6) of the images' tangents, C (n, 6, m) between the
    images and the extra unknowns, H (m, m) and g_extra (m) of the extra unknowns (m: all
    blocks' unknowns, ``Layout.size``), and their cost ½ Σ r²."""

    U: np.ndarray
    g: np.ndarray
    C: np.ndarray
    H: np.ndarray
    g_extra: np.ndarray
    cost: float


@dataclass(frozen=True)
class MarkTerms:
    """The image observations as a ``MarkModel`` makes them at its current value: the marks
    corrected by it, ``ideal_px`` (N, 2), each mark's pinhole ``K`` (N, 4) = (fx, fy, u0, v0)
    px, and, with derivatives, those of the correction of every mark, ``d_principal_point``
    (N, 2, 2) and ``d_distortion`` (N, 2, 7) (``ba.geometry.camera.CorrectionJacobians``).
    ``distortion`` (N, 8): OpenCV's distortion on the projection side of every mark (cameras
    in the OpenCV form; 0 for the others), None where no mark has one: then ``ideal_px`` are
    the marks freed of their distortion, else the measured ones where it applies."""

    ideal_px: np.ndarray
    K: np.ndarray
    d_principal_point: np.ndarray | None = None
    d_distortion: np.ndarray | None = None
    distortion: np.ndarray | None = None


class GraphContext(Protocol):
    """What the gtsam backend hands to a block or a term to add its variables and factors:
    the gtsam module itself (so that nothing outside the backend imports it), the graph, the
    keys of the images, points and blocks, and the noise model of an image observation."""

    gtsam: Any
    graph: Any

    def pose_key(self, image: int) -> int: ...

    def point_key(self, point: int) -> int: ...

    def key(self, slot: Slot) -> int: ...

    def mark_noise(self, sigma_px: float) -> Any: ...


class ParameterResult(Protocol):
    """How a kind of unknown (or of observation) is reported. ``report_entries`` gives the
    report.json entries of all results of the kind (plain numbers and lists), ``report_text``
    its section of report.txt from those entries: the text is made from the JSON, so the two
    cannot disagree. The result of a parameter block also gives its ``estimates()``: label ->
    (value, σ) of each unknown, what a comparison of runs compares."""

    @classmethod
    def report_entries(cls, results: Sequence[Any], unit: str, threshold: float = 0.95) -> dict[str, Any]: ...

    @staticmethod
    def report_text(d: dict[str, Any]) -> list[str]: ...

    @staticmethod
    def report_summary(d: dict[str, Any]) -> list[str]:
        """The kind's lines in the few lines a command prints at its end, from report.json's content."""
        ...

    @staticmethod
    def report_tables(d: dict[str, Any]) -> dict[str, tuple[list[str], list[list[Any]]]]:
        """The kind's CSV tables of the report folder from report.json's content: file name ->
        (header, rows); the cells are numbers (None for an empty cell) or text."""
        ...


class KindResult:
    """The defaults of a result type (``ParameterResult``): no lines in the console's summary,
    no CSV tables of its own."""

    @staticmethod
    def report_summary(d: dict[str, Any]) -> list[str]:
        return []

    @staticmethod
    def report_tables(d: dict[str, Any]) -> dict[str, tuple[list[str], list[list[Any]]]]:
        return {}


class ParameterBlock(abc.ABC):
    """A kind of unknown (see the module's docstring); ``size`` the number of its unknowns."""

    @property
    @abc.abstractmethod
    def size(self) -> int:
        """The number of unknowns (the dimension of the step)."""

    @abc.abstractmethod
    def labels(self) -> list[str]:
        """A name per unknown, in the order of the step, e.g. ``camera dmc boresight x``."""

    @abc.abstractmethod
    def initial(self) -> np.ndarray:
        """The value at the start of the adjustment."""

    @abc.abstractmethod
    def retract(self, value: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """The value after the step ``delta`` (size,); ``retract(value, 0)`` is ``value``."""

    @abc.abstractmethod
    def slots(self) -> list[Slot]:
        """The gtsam variables the unknowns form, in the order of the step."""

    def prior(self, value: np.ndarray) -> PriorTerms:
        """The a-priori observations of the unknowns (weighted ones), whitened."""
        return PriorTerms.none(self.size)

    def counts(self) -> Counts:
        return Counts()

    def bulk(self) -> bool:
        """Whether the bulk solver can take this block (else the run is on the gtsam path)."""
        return True

    # -- gtsam -----------------------------------------------------------------------

    @abc.abstractmethod
    def graph_insert(self, graph: GraphContext, values: Any, value: np.ndarray) -> None:
        """Insert the block's gtsam variables at ``value`` into gtsam ``values``."""

    @abc.abstractmethod
    def graph_read(self, graph: GraphContext, values: Any, value: np.ndarray) -> np.ndarray:
        """The block's value from gtsam ``values`` (``value``: the one it replaces)."""

    def graph_priors(self, graph: GraphContext, value: np.ndarray) -> None:  # noqa: B027 - a block may have none
        """Add the factors of the a-priori observations (``prior``) to ``graph.graph``."""

    def graph_tangent(self, slot: Slot) -> np.ndarray:
        """(size, size) of ``slot``: its step in the block's coordinates from gtsam's tangent of
        the variable (identity where they are the same)."""
        return np.eye(slot.size)

    # -- the result ------------------------------------------------------------------

    @abc.abstractmethod
    def result(self, problem: Problem, state: State, value: np.ndarray, stats: Any) -> Sequence[Any]:
        """What is reported (results with the ``ParameterResult`` protocol): value, σ,
        correlations, tests; ``stats``: ``ba.adjustment.statistics.covariance.BlockStatistics``
        (the unknowns' covariance scaled by σ0², None where not computed; σ0; the redundancy)."""

    def adjusted_block(self, block: Block, value: np.ndarray) -> Block:
        """The adjusted block with what this block estimated written into it (the cameras of
        a self-calibration); ``block`` as it is by default."""
        return block

    def notes(self, value: np.ndarray) -> list[str]:
        """Warnings of the run about this block (e.g. what a form of it cannot hold)."""
        return []


class MarkModel(abc.ABC):
    """A block whose unknowns enter the image observations (``ParameterBlock`` as well): on
    the bulk path through the marks and their derivatives, on both paths through the
    residuals and the gtsam factors of the marks it takes over."""

    @abc.abstractmethod
    def marks(self, value: np.ndarray, *, with_derivatives: bool = False, rows: np.ndarray | None = None) -> MarkTerms:
        """The marks and pinholes of the observations (``rows`` of them, default all) at ``value``."""

    @abc.abstractmethod
    def camera_parameters(self) -> list[tuple[str, str]]:
        """(camera id, parameter name) of every unknown, in the order of the step."""

    @abc.abstractmethod
    def mark_columns(self) -> np.ndarray:
        """(N, 10) int: per observation the column within the block of each of the ten
        parameters c, x0, y0, K1, K2, K3, P1, P2, as, sk of its camera, -1 where not estimated."""

    @abc.abstractmethod
    def mark_pixel_mm(self) -> np.ndarray:
        """(N, 2) the pixel size (width, height) mm of every observation's camera."""

    @abc.abstractmethod
    def mark_jacobian(self, rows: np.ndarray, residual: np.ndarray, terms: MarkTerms,
                      weights: np.ndarray | None = None) -> np.ndarray:
        """(len(rows), 2, size) whitened d r/d(unknowns) of the observations ``rows`` (the
        residuals ``residual`` (len(rows), 2) and ``terms`` at those rows)."""

    @abc.abstractmethod
    def residuals_whitened(self, problem: Problem, state: State, value: np.ndarray) -> np.ndarray:
        """(N, 2) (projection - measurement) / σ of every mark (u right, v down)."""

    @abc.abstractmethod
    def graph_mark_factors(self, graph: GraphContext, problem: Problem, value: np.ndarray) -> np.ndarray:
        """Add the gtsam factors of the marks it models; returns the (N,) bool mask of them
        (the others get the native projection factor)."""


class ObservationTerm(abc.ABC):
    """Observations of images and extra unknowns beside the marks (IMU attitudes, GNSS)."""

    @abc.abstractmethod
    def linearise(self, problem: Problem, state: State) -> Contribution:
        """Their contribution to the normal equations at ``state``."""

    @abc.abstractmethod
    def cost(self, problem: Problem, state: State) -> float:
        """½ Σ r² at ``state``."""

    def counts(self) -> Counts:
        return Counts()

    @abc.abstractmethod
    def graph_factors(self, graph: GraphContext, problem: Problem, state: State) -> None:
        """Add their factors to ``graph.graph``."""

    @abc.abstractmethod
    def result(self, problem: Problem, state: State) -> Sequence[Any]:
        """Their residuals, as reported (results with the ``ParameterResult`` protocol)."""

    def adjusted_block(self, block: Block, problem: Problem, state: State, statistics: Callable[[int], Any]) -> Block:
        """The adjusted block with what the estimates of these observations' unknowns change
        in it (the mounting table); ``statistics(b)`` gives block b's ``BlockStatistics``."""
        return block


@dataclass(frozen=True)
class Layout:
    """Where each block's unknowns sit in the vector of all extra unknowns."""

    offsets: tuple[int, ...]
    sizes: tuple[int, ...]

    @classmethod
    def of(cls, blocks: Sequence[ParameterBlock]) -> Layout:
        sizes = tuple(b.size for b in blocks)
        offsets = tuple(int(o) for o in np.cumsum((0, *sizes))[:-1])
        return cls(offsets, sizes)

    @property
    def size(self) -> int:
        return int(sum(self.sizes))

    def span(self, index: int) -> slice:
        """The slice of block ``index`` in the vector of all extra unknowns."""
        return slice(self.offsets[index], self.offsets[index] + self.sizes[index])
