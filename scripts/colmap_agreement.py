"""ba against pycolmap's bundle adjuster on reconstructions of ``pycolmap.synthesize_dataset``
(``ba.studies.agreement``): the RMS of the reprojection errors and the centres after a
similarity, per camera model, shared camera or one per image, intrinsics fixed or refined.

    python scripts/colmap_agreement.py --model SIMPLE_RADIAL --model OPENCV --seed 1

Each case prints its figures; the last line is ``worst: rms R, centres C`` (the largest
relative differences over the cases; issue 14's target: both below 1e-6).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from ba.studies.agreement import COLMAP_SYNTHETIC_PARAMS, SyntheticColmapSpec, colmap_agreement


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--model", action="append", choices=sorted(COLMAP_SYNTHETIC_PARAMS),
                   help="a COLMAP camera model (repeatable; default SIMPLE_RADIAL, OPENCV, PINHOLE)")
    p.add_argument("--images", type=int, default=10)
    p.add_argument("--points", type=int, default=200)
    p.add_argument("--sigma-px", type=float, default=0.5, help="the noise of the marks, px")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    worst_rms = worst_centres = 0.0
    for model in args.model or ["SIMPLE_RADIAL", "OPENCV", "PINHOLE"]:
        for shared in (True, False):
            for refine in (False, True):
                spec = SyntheticColmapSpec(model=model, shared_camera=shared, n_images=args.images, n_points=args.points,
                                           sigma_px=args.sigma_px, seed=args.seed)
                a = colmap_agreement(spec, refine_intrinsics=refine)
                print("\n".join(a.lines()) + "\n")
                worst_rms = max(worst_rms, a.rms_relative_difference)
                worst_centres = max(worst_centres, a.center_relative_difference)
    print(f"worst: rms {worst_rms:.2e}, centres {worst_centres:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
