"""What a block holds and what it can and cannot determine: the summary of ``ba validate``.

Numpy only. The adjustment runs the same checks before it solves (too few points in an
image, single-ray points, no datum), so that a user hears about them before any iteration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ba.block import Block, control_kind

__all__ = ["BlockSummary", "summarise", "format_summary"]

MIN_POINTS_PER_IMAGE = 3


@dataclass(frozen=True)
class BlockSummary:
    """Counts and findings; ``unorientable`` and ``undetermined`` map ids to reasons."""

    name: str
    cameras: int
    images: int
    points: int
    tie: int
    control: dict[str, int]
    check: int
    observations: int
    rays_per_point: dict[int, int]
    points_per_image: tuple[int, float, int]
    unorientable: dict[str, str]
    undetermined: dict[str, str]
    datum: str
    images_without_eo: int

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "cameras": self.cameras,
            "images": self.images,
            "points": self.points,
            "tie_points": self.tie,
            "control_points": self.control,
            "check_points": self.check,
            "observations": self.observations,
            "rays_per_point": {str(k): v for k, v in self.rays_per_point.items()},
            "points_per_image": {"min": self.points_per_image[0], "mean": self.points_per_image[1], "max": self.points_per_image[2]},
            "images_that_cannot_be_oriented": self.unorientable,
            "points_that_cannot_be_determined": self.undetermined,
            "datum": self.datum,
            "images_without_approximate_eo": self.images_without_eo,
        }


def summarise(block: Block) -> BlockSummary:
    """Count what the block holds and find what it cannot determine, and why."""
    pts, obs = block.points, block.observations
    rays = block.rays_per_point()
    per_image = block.points_per_image()
    kinds = [control_kind(s) if r == "control" else None for r, s in zip(pts.role, pts.sigma)]
    control = {}
    for k in kinds:
        if k is not None:
            control[k] = control.get(k, 0) + 1

    # a point carries an image's orientation if it is seen in another image or is controlled
    carries = (rays >= 2) | pts.is_control
    carried = np.bincount(obs.image, weights=carries[obs.point].astype(float), minlength=len(block.images)).astype(int)
    unorientable = {}
    for k, iid in enumerate(block.images.id):
        if per_image[k] < MIN_POINTS_PER_IMAGE:
            unorientable[iid] = f"{per_image[k]} observed point(s), at least {MIN_POINTS_PER_IMAGE} are needed"
        elif carried[k] < MIN_POINTS_PER_IMAGE:
            unorientable[iid] = (f"only {carried[k]} of its {per_image[k]} points are control points or seen in another "
                                 f"image, at least {MIN_POINTS_PER_IMAGE} are needed")
    undetermined = {}
    for k, pid in enumerate(pts.id):
        if rays[k] == 0 and pts.role[k] != "control":
            undetermined[pid] = "not observed in any image"
        elif rays[k] == 1 and pts.role[k] != "control":
            # a control point with one ray is determined: its ray meets the controlled line or plane
            undetermined[pid] = "one ray: a point needs two images (or control) to be intersected"

    plan = sum(v for k, v in control.items() if k in ("full", "fixed", "planimetric", "partly fixed"))
    height = sum(v for k, v in control.items() if k in ("full", "fixed", "height", "partly fixed"))
    if plan >= 2 and height >= 3:
        datum = f"control points: {plan} in plan, {height} in height"
    elif plan or height:
        datum = (f"control points: {plan} in plan, {height} in height, too few for a datum (at least 2 in plan "
                 "and 3 in height); adjust as a free network or add control")
    else:
        datum = "none by control: adjust as a free network (minimal or inner constraints)"
    hist = {int(n): int(c) for n, c in zip(*np.unique(rays, return_counts=True))}
    ppi = (int(per_image.min()), float(per_image.mean()), int(per_image.max())) if len(per_image) else (0, 0.0, 0)
    no_eo = int(np.count_nonzero(~np.all(np.isfinite(block.images.center_in_object), axis=1)
                                 | ~np.all(np.isfinite(block.images.rotation_params), axis=1)))
    return BlockSummary(
        name=block.name,
        cameras=len(block.cameras),
        images=len(block.images),
        points=len(pts),
        tie=int(np.count_nonzero(pts.role == "tie")),
        control=control,
        check=int(np.count_nonzero(pts.is_check)),
        observations=len(obs),
        rays_per_point=hist,
        points_per_image=ppi,
        unorientable=unorientable,
        undetermined=undetermined,
        datum=datum,
        images_without_eo=no_eo,
    )


def _listing(items: dict[str, str], limit: int = 10) -> list[str]:
    out = [f"    {k}: {v}" for k, v in list(items.items())[:limit]]
    if len(items) > limit:
        out.append(f"    ... and {len(items) - limit} more")
    return out


def format_summary(s: BlockSummary, path: str = "") -> str:
    """The summary for people."""
    control = ", ".join(f"{v} {k}" for k, v in sorted(s.control.items())) or "none"
    rays = ", ".join(f"{c} with {n}" for n, c in sorted(s.rays_per_point.items()))
    lines = [
        f"block {s.name or path}: valid",
        f"  cameras: {s.cameras}",
        f"  images: {s.images} ({s.images_without_eo} without approximate exterior orientation)",
        f"  points: {s.points} ({s.tie} tie, control: {control}, {s.check} check)",
        f"  image observations: {s.observations} ({2 * s.observations} image coordinates)",
        f"  rays per point: {rays}",
        f"  points per image: {s.points_per_image[0]} to {s.points_per_image[2]} (mean {s.points_per_image[1]:.1f})",
        f"  datum: {s.datum}",
    ]
    if s.unorientable:
        lines.append(f"  images that cannot be oriented: {len(s.unorientable)}")
        lines += _listing(s.unorientable)
    else:
        lines.append("  images that cannot be oriented: none")
    if s.undetermined:
        lines.append(f"  points that cannot be determined: {len(s.undetermined)}")
        lines += _listing(s.undetermined)
    else:
        lines.append("  points that cannot be determined: none")
    return "\n".join(lines)
