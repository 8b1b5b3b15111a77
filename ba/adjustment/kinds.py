"""The registry of the kinds of extra unknowns and of observation terms.

A run's parameter blocks and terms are made here, kind by kind, in the order of these lists
(which is the order of the unknowns in the solver's vector). A new kind of unknown is a module
of its own with a class that has ``from_run(run) -> block or None``, and one line below.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ba.adjustment.observations.gnss import GnssObservations, GnssPositionTerm, GnssResiduals
from ba.adjustment.observations.imu import ImuAttitudeTerm, ImuObservations, ImuResiduals
from ba.adjustment.options import AdjustOptions
from ba.adjustment.parameters.base import ObservationTerm, ParameterBlock
from ba.adjustment.parameters.interior import InteriorOrientationUnknowns, InteriorResult
from ba.adjustment.parameters.mounting import Boresight, BoresightResult, LeverArm, LeverArmResult, Mounting
from ba.adjustment.parameters.opencv import OpenCVInteriorOrientation
from ba.adjustment.parameters.opencv_cameras import OpenCVCameras
from ba.adjustment.parameters.strips import StripsResult, StripUnknowns
from ba.block.model import Block

__all__ = ["RunContext", "BLOCK_KINDS", "TERM_KINDS", "RESULT_TYPES", "parameter_blocks", "observation_terms"]


@dataclass(frozen=True, eq=False)
class RunContext:
    """What the kinds are made from: the block, the options, the σ that stands in for a fixed
    component, and, where the run uses IMU or GNSS observations, the mounting table and those
    observations (checked: a ``ValueError`` names what is wrong)."""

    block: Block
    options: AdjustOptions
    fixed_sigma_m: float
    fixed_sigma_rad: float
    mounting: Mounting | None
    imu: ImuObservations | None
    gnss: GnssObservations | None

    @classmethod
    def of(cls, block: Block, options: AdjustOptions, fixed_sigma_m: float = 1e-6, fixed_sigma_rad: float = 1e-9) -> RunContext:
        uses_imu = bool(options.imu and block.imu is not None and len(block.imu))
        uses_gnss = bool(options.gnss and block.gnss is not None and len(block.gnss))
        mounting = imu = gnss = None
        if uses_imu or uses_gnss:
            mounting = Mounting.of(block, boresight=options.boresight, lever_arm=options.lever_arm)
            imu = ImuObservations.of(block, mounting) if uses_imu else None
            gnss = GnssObservations.of(block, mounting, options.strip_unknowns) if uses_gnss else None
        return cls(block, options, fixed_sigma_m, fixed_sigma_rad, mounting, imu, gnss)

    def calibration(self, form: str) -> tuple[str, ...]:
        """The interior orientation parameters the run estimates in ``form`` (the camera
        model ``photogrammetric`` or ``opencv``), () where it estimates none in that form."""
        estimate = self.options.estimated_calibration(self.block)
        return tuple(estimate) if estimate and self.options.camera_model == form else ()


#: the kinds of extra unknowns, in the order of the solver's vector
BLOCK_KINDS: tuple[Callable[[RunContext], ParameterBlock | None], ...] = (
    Boresight.from_run,
    LeverArm.from_run,
    StripUnknowns.from_run,
    InteriorOrientationUnknowns.from_run,
    OpenCVInteriorOrientation.from_run,
    OpenCVCameras.from_run,  # last: on the bulk path its unknowns sit in the images' blocks
)

#: the observations beside the marks and the priors
TERM_KINDS: tuple[Callable[[RunContext, tuple[ParameterBlock, ...]], ObservationTerm | None], ...] = (
    ImuAttitudeTerm.from_run,
    GnssPositionTerm.from_run,
)

#: how each kind is reported (report.json's entries and report.txt's sections), in order
RESULT_TYPES: tuple[type[Any], ...] = (BoresightResult, LeverArmResult, StripsResult, ImuResiduals, GnssResiduals,
                                       InteriorResult)


def parameter_blocks(run: RunContext) -> tuple[ParameterBlock, ...]:
    """The run's extra unknowns, kind by kind (kinds with nothing to estimate give none)."""
    made = (make(run) for make in BLOCK_KINDS)
    return tuple(b for b in made if b is not None)


def observation_terms(run: RunContext, blocks: tuple[ParameterBlock, ...]) -> tuple[ObservationTerm, ...]:
    """The run's observation terms, given its blocks."""
    made = (make(run, blocks) for make in TERM_KINDS)
    return tuple(t for t in made if t is not None)
