"""``ba`` against other programs' solutions of the same problem: pycolmap's bundle adjuster on
reconstructions of ``pycolmap.synthesize_dataset`` (``colmap_solution``), compared gauge-free.
"""

from __future__ import annotations

from ba.studies.agreement.colmap_solution import (
    COLMAP_SYNTHETIC_PARAMS,
    ColmapAgreement,
    SyntheticColmapSpec,
    colmap_agreement,
    refined_parameters,
    reprojection_residuals_px,
    synthetic_reconstruction,
)

__all__ = ["COLMAP_SYNTHETIC_PARAMS", "SyntheticColmapSpec", "ColmapAgreement", "synthetic_reconstruction",
           "refined_parameters", "reprojection_residuals_px", "colmap_agreement"]
