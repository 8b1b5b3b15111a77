"""Which observations belong to which point and image: the same in every iteration, so that
the sums over them are ``np.add.reduceat`` over arrays sorted once."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["Segments", "observation_pairs", "Structure"]


class Segments:
    """Sums of rows grouped by an integer key (0..n-1), by sorting once."""

    def __init__(self, key: np.ndarray, n: int, *, presorted: bool = False,
                 parts: tuple[np.ndarray, np.ndarray] | None = None):
        self.n = n
        self.order: np.ndarray | None = None if presorted else np.argsort(key, kind="stable")
        if parts is not None:
            self.present, self.starts = parts
        else:
            k = key if self.order is None else key[self.order]
            self.present, self.starts = np.unique(k, return_index=True)

    def sum(self, values: np.ndarray, *, sorted_values: bool = False) -> np.ndarray:
        """(n, ...) the sums of ``values`` (k, ...) by key."""
        v = values if (sorted_values or self.order is None) else values[self.order]
        out = np.zeros((self.n,) + values.shape[1:])
        if len(self.starts):
            out[self.present] = np.add.reduceat(v, self.starts, axis=0)
        return out

    def chunk(self, start: int, count: int) -> Segments:
        """The segments of the presorted rows ``start .. start + count``."""
        lo, hi = np.searchsorted(self.starts, [start, start + count])
        starts, present = self.starts[lo:hi] - start, self.present[lo:hi]
        if len(starts) == 0 or starts[0] != 0:  # the chunk begins inside a segment
            starts, present = np.r_[0, starts], np.r_[self.present[lo - 1], present]
        return Segments(np.zeros(0, dtype=np.int64), self.n, presorted=True, parts=(present, starts))


def observation_pairs(point: np.ndarray, n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """All ordered pairs (k, l) of observations of the same point, as index arrays."""
    order = np.argsort(point, kind="stable")
    counts = np.bincount(point, minlength=n_points)
    starts = np.cumsum(counts) - counts
    m = counts[point[order]]
    k = np.repeat(np.arange(len(order)), m)
    first = np.repeat(np.cumsum(m) - m, m)
    l_pos = starts[point[order]][k] + (np.arange(len(k)) - first)
    return order[k], order[l_pos]


@dataclass(frozen=True, eq=False)
class Structure:
    """The observations sorted by point (``order``: the sorting of the problem's marks), their
    image and point rows in that order, the sums by point and by image, and the counts and
    first rows of each point's observations; ``width`` the size of an image's block in the
    images' system (6: the pose; more where its camera's values are unknowns of it)."""

    n_images: int
    n_points: int
    order: np.ndarray
    image: np.ndarray
    point: np.ndarray
    by_point: Segments
    by_image: Segments
    point_counts: np.ndarray
    point_starts: np.ndarray
    width: int = 6

    @classmethod
    def of(cls, image: np.ndarray, point: np.ndarray, n_images: int, n_points: int, *, width: int = 6) -> Structure:
        order = np.argsort(point, kind="stable")  # sorted by point, the sums by point need no gathering
        image, point = image[order], point[order]
        counts = np.bincount(point, minlength=n_points).astype(np.int64)
        return cls(n_images, n_points, order, image, point, Segments(point, n_points, presorted=True),
                   Segments(image, n_images), counts, (np.cumsum(counts) - counts).astype(np.int64), width)

    @cached_property
    def sparse_pattern(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The blocks (i, j), i <= j, of the images' system that can be non-zero, and the CSC
        structure of its upper triangle: (slot_of (n, n) int64, diagonal slots (n,), indices,
        indptr, source positions in the flattened blocks)."""
        n = self.n_images
        k, l_ = observation_pairs(self.point, self.n_points)
        i, j = self.image[k], self.image[l_]
        keep = i < j
        pairs = np.unique(i[keep] * n + j[keep])
        blocks = np.concatenate([np.arange(n) * n + np.arange(n), pairs])
        bi, bj = blocks // n, blocks % n
        slot_of = np.full((n, n), -1, dtype=np.int64)
        slot_of[bi, bj] = np.arange(len(blocks))
        d = self.width
        r, c = np.meshgrid(np.arange(d), np.arange(d), indexing="ij")
        rows = (d * bi[:, None] + r.ravel()[None, :]).ravel()
        cols = (d * bj[:, None] + c.ravel()[None, :]).ravel()
        src = (np.arange(len(blocks))[:, None] * d * d + (r.ravel() * d + c.ravel())[None, :]).ravel()
        upper = rows <= cols
        rows, cols, src = rows[upper], cols[upper], src[upper]
        order = np.lexsort((rows, cols))
        indices = rows[order].astype(np.int32)
        indptr = np.concatenate([[0], np.cumsum(np.bincount(cols[order], minlength=d * n))]).astype(np.int32)
        return slot_of, np.arange(n), indices, indptr, src[order]

    @cached_property
    def pairs(self) -> tuple[np.ndarray, np.ndarray, Segments]:
        """The pairs k < l of observations of the same point (the reduced system is
        symmetric; the pairs k = l are sums by image), sorted by their block of the images'
        system: (k, l, segments). The compiled kernel does not need them."""
        k, l_ = observation_pairs(self.point, self.n_points)
        upper = k < l_
        k, l_ = k[upper], l_[upper]
        flat = self.image[k] * self.n_images + self.image[l_]
        order = np.argsort(flat, kind="stable")
        return k[order], l_[order], Segments(flat[order], self.n_images * self.n_images, presorted=True)
