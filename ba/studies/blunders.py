"""The study of planted blunders (issue 15): marks of a shipped block moved by known amounts
(3 to 50 times their σ, in a random direction), the block adjusted with data snooping
(``AdjustOptions(snooping=True)``), and what snooping found against each blunder's minimal
detectable size, over several seeds; and on the block without blunders, how many good marks
snooping removes.

A blunder counts as *detectable* where it is at least ``1.5`` times the larger minimal
detectable blunder of its mark's two coordinates (``ba.adjustment.statistics.reliability``), as
the blunder-free run reports it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ba.adjustment import AdjustOptions, adjust
from ba.block.model import Block

__all__ = ["PlantedRun", "BlunderStudy", "plant_blunders", "blunder_study"]

#: a planted blunder this many times its minimal detectable one is one snooping must find
DETECTABLE = 1.5


@dataclass(frozen=True)
class PlantedRun:
    """One seed: the marks planted (rows), their sizes in σ and in px, whether each was
    detectable and found; the good marks removed with and without the blunders; σ0 of the
    clean run, of the run with blunders before and after snooping."""

    rows: tuple[int, ...]
    sizes_sigma: tuple[float, ...]
    detectable: tuple[bool, ...]
    found: tuple[bool, ...]
    false_removed: int
    false_removed_clean: int
    marks: int
    sigma0_clean: float
    sigma0_planted: float
    sigma0_snooped: float


@dataclass(frozen=True)
class BlunderStudy:
    """The runs of the study and its table."""

    name: str
    runs: tuple[PlantedRun, ...]

    def lines(self) -> list[str]:
        """The table: per size, how many were planted, detectable and found; the good marks
        removed on the blocks with and without blunders; the σ0 before and after."""
        sizes = sorted({s for r in self.runs for s in r.sizes_sigma})
        out = [f"{self.name}: {len(self.runs)} seeds, {self.runs[0].marks} marks",
               "size (σ) | planted | detectable (≥ 1.5 MDB) | found of those | found of all"]
        for s in sizes:
            picks = [(d, f) for r in self.runs for z, d, f in zip(r.sizes_sigma, r.detectable, r.found) if z == s]
            det = [f for d, f in picks if d]
            out.append(f"{s:g} | {len(picks)} | {len(det)} | {sum(det)} | {sum(f for _, f in picks)}")
        marks, clean = self.runs[0].marks, self.runs[0].false_removed_clean  # (the same block without blunders)
        planted = sum(r.false_removed for r in self.runs)
        out.append(f"good marks removed: {clean} of {marks} ({100 * clean / marks:.3f} %) without blunders; with them "
                   f"{planted} of {marks * len(self.runs)} over the seeds ({100 * planted / (marks * len(self.runs)):.3f} %)")
        out.append("sigma0: clean " + ", ".join(f"{r.sigma0_clean:.4f}" for r in self.runs) + "; planted " +
                   ", ".join(f"{r.sigma0_planted:.4f}" for r in self.runs) + "; after snooping " +
                   ", ".join(f"{r.sigma0_snooped:.4f}" for r in self.runs))
        return out


def plant_blunders(block: Block, rows: Sequence[int] | np.ndarray, sizes_sigma: Sequence[float], seed: int) -> Block:
    """``block`` with the marks ``rows`` moved by ``sizes_sigma`` times their σ, each in a
    random direction (seeded)."""
    rng = np.random.default_rng(seed)
    obs = block.observations
    marks = obs.pixel_px.copy()
    angle = rng.uniform(0.0, 2.0 * np.pi, size=len(rows))
    r = np.asarray(rows, dtype=np.int64)
    step = np.asarray(sizes_sigma, dtype=float) * obs.sigma_px[r]
    marks[r] += np.column_stack([np.cos(angle), np.sin(angle)]) * step[:, None]
    return block.replace(observations=replace(obs, pixel_px=marks))


def _snooped(block: Block, options: AdjustOptions):
    res = adjust(block, replace(options, snooping=True, progress=False))
    snooping = res.reliability.snooping if res.reliability is not None else None
    removed = snooping.removed_rows() if snooping is not None else []
    return res, {int(k) for k in removed}


def blunder_study(block: Block, name: str, *, sizes_sigma: Sequence[float] = (3, 5, 8, 12, 20, 50),
                  seeds: Sequence[int] = (1, 2, 3), options: AdjustOptions | None = None) -> BlunderStudy:
    """The study on ``block`` (module docstring): one blunder of each size per seed, in marks
    of points with three or more rays."""
    options = options or AdjustOptions()
    _, clean_removed = _snooped(block, options)
    plain = adjust(block, replace(options, progress=False))
    assert plain.reliability is not None, "the study needs the bulk path with covariances"
    mdb = np.max(plain.reliability.marks.mdb_px, axis=1)
    rays = block.rays_per_point()[block.observations.point]
    candidates = np.flatnonzero(rays >= 3)
    runs = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        rows = rng.choice(candidates, size=len(sizes_sigma), replace=False)
        planted = plant_blunders(block, rows, sizes_sigma, seed)
        before = adjust(planted, replace(options, progress=False))
        result, removed = _snooped(planted, options)
        sigma = block.observations.sigma_px[rows]
        detectable = tuple(bool(s * sg >= DETECTABLE * m) for s, sg, m in zip(sizes_sigma, sigma, mdb[rows]))
        found = tuple(int(k) in removed for k in rows)
        runs.append(PlantedRun(tuple(int(k) for k in rows), tuple(float(s) for s in sizes_sigma), detectable, found,
                               len(removed - {int(k) for k in rows}), len(clean_removed), len(block.observations),
                               plain.sigma0, before.sigma0, result.sigma0))
    return BlunderStudy(name, tuple(runs))
