"""The robust losses of the image observations (``AdjustOptions.robust``: Huber's, Cauchy's),
as gtsam's mEstimators define them: their 2ρ and their IRLS weights at the whitened residual
lengths, for the bulk solver and for the report of the final weights alike."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["rho", "robust_weights"]


def rho(options: Any, r: np.ndarray) -> np.ndarray:
    """2 ρ(r) of the robust loss (r² without one), as gtsam's mEstimators define it."""
    k = options.robust_threshold
    if options.robust == "huber":
        return np.where(r <= k, r**2, 2.0 * k * r - k**2)
    if options.robust == "cauchy":
        return k**2 * np.log1p((r / k) ** 2)
    return r**2


def robust_weights(options: Any, r: np.ndarray) -> np.ndarray | None:
    """The IRLS weights of the robust loss at the residual lengths r (None without one)."""
    k = options.robust_threshold
    if options.robust == "huber":
        return np.where(r <= k, 1.0, k / np.maximum(r, 1e-300))
    if options.robust == "cauchy":
        return 1.0 / (1.0 + (r / k) ** 2)
    return None
