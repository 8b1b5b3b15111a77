"""The points eliminated by a Schur complement in 3 x 3 blocks, the images' reduced system
(bordered by the extra unknowns) solved by Cholesky, and the back-substitution:

    S = U - Σ_j W_jᵀ A_j⁻¹ W_j,   S δc = -(g_c - Σ_j W_jᵀ A_j⁻¹ g_j),
    δp_j = -A_j⁻¹ (g_j + Σ W δc)

(with the extra unknowns' border C, H and, for those that share marks with the points, E).
``S`` is dense LAPACK Cholesky up to ``SPARSE_FROM_IMAGES`` images, above that qdldl's sparse
LDLᵀ of its non-zero blocks, assembled by the compiled kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse

from ba.adjustment.backends import kernels
from ba.adjustment.backends.bulk.normal import LinearSystem

__all__ = ["SPARSE_FROM_IMAGES", "Damping", "Step", "solve", "reduced_matrix"]

#: from this many images on, the images' system is factorised sparse (qdldl) where it is
#: installed: 400 images, 3.4 % of S non-zero, 0.04 s against 0.13-0.4 s dense
SPARSE_FROM_IMAGES = 150


@dataclass(frozen=True, eq=False)
class Damping:
    """Marquardt's damping λ times these diagonals: images (n, 6, 6) (a matrix per image: the
    diagonal of the chart's parameters on the tangent), points (P, 3), extra unknowns (m,)."""

    lam: float
    images: np.ndarray | None = None
    points: np.ndarray | None = None
    extra: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Step:
    """A step: δc (n, 6) of the images' tangents, δp (P, 3) of the points, δe (m,) of the
    extra unknowns, and the change of χ² the undamped linear model predicts for it."""

    images: np.ndarray
    points: np.ndarray
    extra: np.ndarray
    predicted: float


def _damped(ls: LinearSystem, damping: Damping | None) -> tuple[np.ndarray, np.ndarray]:
    """(A, U) with the damping added."""
    A = ls.A.copy()
    U = ls.U
    if damping is not None and damping.lam > 0:
        assert damping.points is not None and damping.images is not None
        A[:, [0, 1, 2], [0, 1, 2]] += damping.lam * damping.points
        U = U + damping.lam * damping.images
    return A, U


def _reduced_rhs(ls: LinearSystem, Ainv: np.ndarray, WT: np.ndarray) -> np.ndarray:
    """-(g_c - Σ_j W_jᵀ A_j⁻¹ g_j), flattened."""
    Ag = np.einsum("nij,nj->ni", Ainv, ls.g_points)  # A_j⁻¹ g_j
    red = ls.structure.by_image.sum((WT @ Ag[ls.structure.point][:, :, None])[:, :, 0])
    return -(ls.g_images - red).reshape(-1)


def _reduced_dense(ls: LinearSystem, damping: Damping | None, chunk: int = 400_000):
    """The reduced system S (dn, dn) dense and its right-hand side, with the damping added
    (d: the width of an image's block)."""
    n, st, d = ls.n_images, ls.structure, ls.width
    if ls.use_kernels:  # the compiled kernel fills the non-zero blocks; the dense matrix is made from them
        upper, rhs, Ainv = _reduced_sparse(ls, damping)
        S = upper.toarray()
        return S + np.triu(S, 1).T, rhs, Ainv
    A, U = _damped(ls, damping)
    Ainv = _point_inverses(A)
    WT = np.swapaxes(ls.W, 1, 2)
    V = Ainv[st.point] @ ls.W  # A_j⁻¹ W_k (N, 3, d)
    blocks = np.zeros((n * n, d, d))
    pair_k, pair_l, segments = st.pairs
    for s in range(0, len(pair_k), chunk):
        k, l_ = pair_k[s:s + chunk], pair_l[s:s + chunk]
        blocks -= segments.chunk(s, len(k)).sum(WT[k] @ V[l_], sorted_values=True)  # W_kᵀ A⁻¹ W_l by block of S
    S4 = blocks.reshape(n, n, d, d)
    S4 = S4 + S4.transpose(1, 0, 3, 2)  # the pairs l < k
    S4[np.arange(n), np.arange(n)] += U - st.by_image.sum(WT @ V)  # the pairs k = l
    return S4.transpose(0, 2, 1, 3).reshape(d * n, d * n), _reduced_rhs(ls, Ainv, WT), Ainv


def _use_sparse(ls: LinearSystem) -> bool:
    if ls.linear_solver == "dense":
        return False
    try:
        import qdldl  # noqa: F401
    except ImportError:
        if ls.linear_solver == "sparse":
            raise np.linalg.LinAlgError("linear_solver 'sparse' needs qdldl (pip install qdldl)") from None
        return False
    return ls.linear_solver == "sparse" or ls.n_images >= SPARSE_FROM_IMAGES


class SingularPoints(np.linalg.LinAlgError):
    """The 3 x 3 normal matrices of some points are singular or not finite: their rays, as the
    state stands, do not intersect (a zero base, a point at a projection centre). ``rows``:
    the points' rows, which the backend names by their ids."""

    def __init__(self, rows: np.ndarray):
        self.rows = rows
        super().__init__(f"the normal matrix of {len(rows)} point(s) is singular")


def _check_points(Ainv: np.ndarray) -> None:
    bad = ~np.all(np.isfinite(Ainv.reshape(len(Ainv), -1)), axis=1)
    if np.any(bad):
        raise SingularPoints(np.flatnonzero(bad))


def _point_inverses(A: np.ndarray) -> np.ndarray:
    """(P, 3, 3) the inverses of the points' blocks; ``SingularPoints`` names those that have none."""
    with np.errstate(all="ignore"):
        try:
            Ainv = np.linalg.inv(A)
        except np.linalg.LinAlgError:  # numpy names no block: find them
            det = np.linalg.det(A)
            raise SingularPoints(np.flatnonzero(~np.isfinite(det) | (det == 0.0))) from None
    _check_points(Ainv)
    return Ainv


def _reduced_sparse(ls: LinearSystem, damping: Damping | None):
    """The images' reduced system assembled straight into its sparse blocks (compiled
    kernel), as the upper triangle in CSC form, and its right-hand side."""
    n, st = ls.n_images, ls.structure
    A, U = _damped(ls, damping)
    slot_of, diag, indices, indptr, src = st.sparse_pattern
    B, Ainv, red = kernels.schur_blocks(ls.W, A, ls.g_points, st.point_starts, st.point_counts, st.image, slot_of,
                                        int(np.count_nonzero(slot_of >= 0)))
    _check_points(Ainv)
    B *= -1.0
    B[slot_of[diag, diag]] += U
    S = scipy.sparse.csc_matrix((B.reshape(-1)[src], indices, indptr), shape=(ls.width * n, ls.width * n))
    return S, -(ls.g_images - red).reshape(-1), Ainv


def _solve_csc(upper, rhs: np.ndarray) -> np.ndarray:
    """x with S x = rhs by qdldl's LDLᵀ from the upper triangle of S (CSC); a matrix that is
    not positive definite is a rank defect."""
    import qdldl

    try:
        solver = qdldl.Solver(upper)
    except ValueError as exc:
        raise np.linalg.LinAlgError(str(exc)) from None
    x = solver.solve(rhs)
    if not np.all(np.isfinite(x)):
        raise np.linalg.LinAlgError("the reduced normal equations are singular")
    return x


def _border(ls: LinearSystem, Ainv: np.ndarray):
    """(C, H, g_extra) of the extra unknowns with the points eliminated: those of a mark
    model share marks with the points (``E``), the others do not:
    C - Σ_k W_kᵀ A_j⁻¹ E_j (by image), H - Σ_j E_jᵀ A_j⁻¹ E_j, g_e - Σ_j E_jᵀ A_j⁻¹ g_j."""
    C, H, g_e = ls.C, ls.H, ls.g_extra
    assert C is not None and H is not None and g_e is not None
    if ls.E is None:
        return C, H, g_e
    st = ls.structure
    V = Ainv @ ls.E  # (P, 3, m)
    C = C - st.by_image.sum(np.swapaxes(ls.W, 1, 2) @ V[st.point])
    H = H - np.einsum("pki,pkj->ij", ls.E, V)
    g_e = g_e - np.einsum("pki,pk->i", V, ls.g_points)
    return C, H, g_e


def _bordered(S, rhs: np.ndarray, ls: LinearSystem, damping: Damping | None, Ainv: np.ndarray):
    """The images' reduced system bordered by the extra unknowns: [[S, C], [Cᵀ, H]], the
    right-hand side [rhs; -g_e]; S dense or the upper triangle in CSC form."""
    C, H, g_e = _border(ls, Ainv)
    n6, m = S.shape[0], H.shape[0]
    Cf = C.reshape(n6, m)
    Hd = H.copy()
    if damping is not None and damping.lam > 0:
        assert damping.extra is not None
        Hd[np.diag_indices(m)] += damping.lam * damping.extra
    if isinstance(S, np.ndarray):
        full = np.empty((n6 + m, n6 + m))
        full[:n6, :n6], full[:n6, n6:], full[n6:, :n6], full[n6:, n6:] = S, Cf, Cf.T, Hd
    else:
        full = scipy.sparse.bmat([[S, scipy.sparse.csc_matrix(Cf)], [None, scipy.sparse.csc_matrix(np.triu(Hd))]], format="csc")
        full.sort_indices()
    return full, np.concatenate([rhs, -g_e])


def _predicted(ls: LinearSystem, dc: np.ndarray, dp: np.ndarray, de: np.ndarray, Wdc: np.ndarray, Ede) -> float:
    """The decrease of χ² of the undamped linear model, -(2 gᵀδ + δᵀHδ), with δᵀHδ = δcᵀU δc
    + 2 δpᵀ(W δc) + δpᵀA δp (the cross term summed by point) (+ 2 δcᵀC δe + δeᵀH δe + 2 δpᵀE δe)."""
    g_dot = float(np.sum(ls.g_images * dc) + np.sum(ls.g_points * dp))
    quad = float(np.einsum("ni,nij,nj->", dc, ls.U, dc) + 2.0 * np.sum(dp * Wdc) + np.einsum("ni,nij,nj->", dp, ls.A, dp))
    if ls.C is not None and ls.H is not None and ls.g_extra is not None:
        g_dot += float(ls.g_extra @ de)
        quad += float(2.0 * dc.reshape(-1) @ (ls.C.reshape(dc.size, -1) @ de) + de @ ls.H @ de)
        if ls.E is not None:
            quad += 2.0 * float(np.sum(dp * Ede))
    return -(2.0 * g_dot + quad)


def _step_of_cameras(ls: LinearSystem, dc: np.ndarray, de: np.ndarray, size: int) -> np.ndarray:
    """The extra unknowns' step (size,): the border's, then the cameras' values that are
    unknowns of their images, taken from those images' columns (``CameraColumns``)."""
    cameras = ls.marks.cameras
    if cameras is None or not cameras.attached:
        return de
    out = np.zeros(size)
    out[:len(de)] = de
    out[cameras.offset:] = dc[cameras.places[:, 0], cameras.places[:, 1]]
    return out


def solve(ls: LinearSystem, damping: Damping | None = None) -> Step:
    """The (damped) Gauss-Newton step of ``ls``: the images' poses, the points, and the extra
    unknowns (the border's, then the cameras' values that are unknowns of their images)."""
    d = ls.width
    n6 = d * ls.n_images
    sparse = _use_sparse(ls)
    if sparse and ls.use_kernels:
        S, rhs, Ainv = _reduced_sparse(ls, damping)
    else:
        S, rhs, Ainv = _reduced_dense(ls, damping)
        if sparse:
            S = scipy.sparse.triu(scipy.sparse.csc_matrix(S), format="csc")
    if ls.C is not None:
        S, rhs = _bordered(S, rhs, ls, damping, Ainv)
    if sparse:
        x = _solve_csc(S, rhs)
    else:
        factor = scipy.linalg.cho_factor(S, lower=True, overwrite_a=True, check_finite=False)  # S is ours to overwrite
        x = scipy.linalg.cho_solve(factor, rhs, check_finite=False)
    dc, de = x[:n6].reshape(ls.n_images, d), x[n6:]
    st = ls.structure
    Ede = np.einsum("pij,j->pi", ls.E, de) if ls.E is not None else 0.0  # the mark model's step seen by each point
    if ls.use_kernels:
        dp, Wdc = kernels.back_substitute(ls.W, Ainv, ls.g_points + Ede, dc, st.point_starts, st.point_counts, st.image)
    else:
        Wdc = st.by_point.sum((ls.W @ dc[st.image][:, :, None])[:, :, 0])
        dp = -np.einsum("nij,nj->ni", Ainv, ls.g_points + Ede + Wdc)
    extra = _step_of_cameras(ls, dc, de, ls.extra_size)
    return Step(dc[:, :6], dp, extra, _predicted(ls, dc, dp, de, Wdc, Ede))


def reduced_matrix(ls: LinearSystem) -> np.ndarray:
    """The undamped reduced normal matrix of the images' poses and the extra unknowns
    (dense), in the order [poses (6n) | extra unknowns (m)] whatever the solver's order,
    whose inverse is their joint covariance (unscaled)."""
    S, rhs, Ainv = _reduced_dense(ls, None)
    if ls.C is not None:
        S, _ = _bordered(S, rhs, ls, None, Ainv)
    cameras = ls.marks.cameras
    if cameras is None or not cameras.attached:
        return S
    # the solver keeps the cameras' unknowns in their images' blocks: back into the order of the step
    n, d = ls.n_images, ls.width
    poses = (d * np.arange(n)[:, None] + np.arange(6)[None, :]).ravel()
    border = d * n + np.arange(S.shape[0] - d * n)
    order = np.concatenate([poses, border, d * cameras.places[:, 0] + cameras.places[:, 1]])
    return S[np.ix_(order, order)]
