"""The rounds that initialise a block: resection, intersection, chaining, relative orientation.

``Initialiser`` holds the state between the rounds (which images are oriented and how, which
points are known, why what failed failed) and runs them in the order of the package
docstring. The geometry of each step is ``ba.geometry``'s: ``resect_from_ideal``,
``refine_pose`` with ``SharedPoints``, ``relative_orientation`` and ``intersect_points``; what
is decided here is which image to try, with which points, and when to accept a pose.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ba.adjustment.initial.values import AMBIGUITY_RATIO, MIN_SHARED_POINTS, WEAK_POSE
from ba.block.model import Block
from ba.geometry.camera import normalised_from_ideal
from ba.geometry.intersection import intersect_points, observation_rays
from ba.geometry.pose_refinement import SharedPoints, pose_weakness, refine_pose
from ba.geometry.relative import RelativeOrientation, relative_orientation
from ba.geometry.resection import Resection, resect_from_ideal

__all__ = ["Initialiser", "count_text", "points_text"]

# a chained resection from fewer known points than this is refined together with the tie
# points the image shares with a single oriented image
_STRONG_CHAIN_POINTS = 30

#: The arguments of ``Initialiser.set_pose``: image, M, X0, status, message, round, RMS, covariance.
PoseArguments = tuple[Any, ...]


def count_text(n: int, what: str) -> str:
    """``"1 ray"``, ``"3 rays"``."""
    return f"{n} {what}{'' if n == 1 else 's'}"


def points_text(n_control: int, n_other: int) -> str:
    """``"4 control points"``, ``"2 control and 3 intersected points"``."""
    if n_other == 0:
        return count_text(n_control, "control point")
    if n_control == 0:
        return count_text(n_other, "intersected point")
    return f"{n_control} control and {count_text(n_other, 'intersected point')}"


def _weak_text(weakness: float) -> str:
    return (f"weak: its a-priori σ reaches {weakness:.2g} (rad of rotation, or of the centre per distance "
            f"to its points; more than {WEAK_POSE:g})")


class Initialiser:
    """The state of ``initial_values`` between its rounds: which images are oriented and
    how, which points are known, and why what failed failed. Observations are held once as
    ideal photo coordinates (the photogrammetric correction applied), in mm relative to the
    principal point, with their σ in mm."""

    def __init__(self, block: Block, method: str, min_angle_deg: float):
        self.block = block
        self.method = method
        self.min_angle_deg = min_angle_deg
        images, pts, obs = block.images, block.points, block.observations
        self.N, self.P = len(images), len(pts)
        self.interiors = [block.interior_orientation(c, needed_by="the start values") for c in images.camera]
        rays = observation_rays(np.zeros((self.N, 3)), np.broadcast_to(np.eye(3), (self.N, 3, 3)), self.interiors,
                                image_index=obs.image, pixel_px=obs.pixel_px, sigma_px=obs.sigma_px)
        self.img = obs.image.astype(np.intp)
        self.pt = obs.point.astype(np.intp)
        self.ideal = rays.ideal_mm
        self.sigma = rays.sigma_mm
        self.c_obs = rays.principal_distance_mm
        self.pixel_obs = np.array([self.interiors[k].pixel_size_mm for k in range(self.N)]).reshape(-1, 2)[self.img] \
            if self.N else np.zeros((0, 2))
        self.normalised = normalised_from_ideal(self.ideal, self.c_obs) if len(self.img) else np.zeros((0, 2))
        order = np.argsort(self.img, kind="stable")
        bounds = np.searchsorted(self.img[order], np.arange(self.N + 1))
        self.rows_of_image = [order[bounds[k]:bounds[k + 1]] for k in range(self.N)]

        sig = pts.sigma
        self.control = pts.is_control & np.all(np.isfinite(sig), axis=1) & np.all(np.isfinite(pts.coordinates), axis=1)
        self.prior = np.where(pts.is_control[:, None], pts.coordinates, np.nan)
        self.prior_sigma = np.where(pts.is_control[:, None], sig, np.nan)

        self.oriented = np.zeros(self.N, dtype=bool)
        self.M = np.full((self.N, 3, 3), np.nan)
        self.C = np.full((self.N, 3), np.nan)
        self.status = np.array(["not initialised"] * self.N, dtype=object)
        self.message = np.array([""] * self.N, dtype=object)
        self.round = np.full(self.N, -1, dtype=np.int64)
        self.res_rms = np.full(self.N, np.nan)
        self.sig_c = np.full((self.N, 3), np.nan)
        self.sig_r = np.full((self.N, 3), np.nan)
        self.tried_with = np.full(self.N, -1)        # known points at the last failed attempt
        self.ambiguous: dict[int, Resection] = {}
        self.failed_resection: dict[int, str] = {}     # why the last resection attempt failed
        self.failed_relative: dict[int, str] = {}      # why the last relative orientation failed
        # weak poses waiting: (weakness, set_pose arguments, reason)
        self.weak: dict[int, tuple[float, PoseArguments, str]] = {}
        self.warnings: list[str] = []

        self.X = np.full((self.P, 3), np.nan)
        self.pstatus = np.array(["not requested"] * self.P, dtype=object)
        self.n_rays = np.zeros(self.P, dtype=np.int64)
        self.angle_deg = np.zeros(self.P)

    # -- state -----------------------------------------------------------------------------

    def known(self) -> np.ndarray:
        """(P,) points of known coordinates: control at its survey, points intersected ok."""
        return self.control | (np.isin(self.pstatus, ("ok", "fixed")) & np.all(np.isfinite(self.X), axis=1)
                               & (self.n_rays >= 2))

    def known_coordinates(self) -> np.ndarray:
        """(P, 3) m: control points at their survey, the others where intersected."""
        return np.where(self.control[:, None], self.prior, self.X)

    def set_pose(self, k: Any, M: np.ndarray, C: np.ndarray, status: str, message: str, round_: int,
                 rms: float = math.nan, cov: np.ndarray | None = None) -> None:
        self.oriented[k] = True
        self.M[k], self.C[k] = M, C
        self.status[k], self.message[k], self.round[k] = status, message, round_
        self.res_rms[k] = rms
        if cov is not None and np.all(np.isfinite(cov)):
            sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
            self.sig_r[k], self.sig_c[k] = sd[:3], sd[3:]
        self.ambiguous.pop(k, None)
        self.weak.pop(k, None)
        self.failed_resection.pop(k, None)
        self.failed_relative.pop(k, None)

    def keep_weak(self, k: Any, weakness: float, args: PoseArguments, reason: str) -> None:
        """Keep a weak pose of image k for later (the least weak one)."""
        if int(k) not in self.weak or weakness < self.weak[int(k)][0]:
            self.weak[int(k)] = (weakness, args, reason)

    # -- which points, which images ----------------------------------------------------------

    def free_points(self, j: Any, known: np.ndarray, oriented: np.ndarray) -> np.ndarray:
        """Points seen by image j and by an oriented image whose coordinates are not known."""
        pts_j = self.pt[self.rows_of_image[j]]
        seen = np.zeros(self.P, dtype=bool)
        seen[self.pt[oriented[self.img] & (self.img != j)]] = True
        return np.unique(pts_j[seen[pts_j] & ~known[pts_j]])

    def shared(self, i: Any, j: Any) -> tuple[np.ndarray, np.ndarray]:
        """Rows of the observations of the points seen by both images i and j (aligned)."""
        ri, rj = self.rows_of_image[i], self.rows_of_image[j]
        _, ai, aj = np.intersect1d(self.pt[ri], self.pt[rj], assume_unique=False, return_indices=True)
        return ri[ai], rj[aj]

    def _sharing_counts(self, j: Any, candidates: np.ndarray) -> np.ndarray:
        """(N,) how many points each image among ``candidates`` shares with image j."""
        pts_j = np.zeros(self.P, dtype=bool)
        pts_j[self.pt[self.rows_of_image[j]]] = True
        sel = candidates[self.img] & pts_j[self.pt] & (self.img != j)
        return np.bincount(self.img[sel], minlength=self.N)

    def most_shared(self, j: Any, candidates: np.ndarray) -> tuple[int, int]:
        """(number of points, image): the image among ``candidates`` that shares most points with j."""
        counts = self._sharing_counts(j, candidates)
        k = int(np.argmax(counts))
        return int(counts[k]), k

    def partners(self, j: Any, candidates: np.ndarray) -> list[tuple[int, int]]:
        """(number of shared points, image) of the images in ``candidates`` sharing points with j, most first."""
        counts = self._sharing_counts(j, candidates)
        order = np.argsort(-counts, kind="stable")
        return [(int(counts[k]), int(k)) for k in order if counts[k] >= MIN_SHARED_POINTS]

    def shared_points(self, j: Any, Mj: np.ndarray, Cj: np.ndarray, free_pts: np.ndarray, oriented: np.ndarray,
                      M_all: np.ndarray, C_all: np.ndarray) -> SharedPoints | None:
        """The points ``free_pts`` intersected from the oriented images and image j at (Mj, Cj),
        with their observations, for ``refine_pose``; None if there are none."""
        if len(free_pts) == 0:
            return None
        on = oriented.copy()
        on[j] = True
        Ms = np.where(on[:, None, None], M_all, np.eye(3))
        Ms[j] = Mj
        Cs = np.where(on[:, None], C_all, 0.0)
        Cs[j] = Cj
        row_of = np.full(self.P, -1)
        row_of[free_pts] = np.arange(len(free_pts))
        use = np.flatnonzero(on[self.img] & (row_of[self.pt] >= 0))
        obs = self.block.observations
        # intersected as a small problem of their own (rows 0..F-1), not among all P points
        res = intersect_points(Cs, Ms, self.interiors, image_index=self.img[use], point_index=row_of[self.pt[use]],
                               pixel_px=obs.pixel_px[use], sigma_px=obs.sigma_px[use], n_points=len(free_pts),
                               min_angle_deg=0.0)
        good = np.all(np.isfinite(res.points_in_object), axis=1) & np.isin(res.status, ("ok", "not converged"))
        if not np.any(good):
            return None
        new_row = np.full(len(free_pts), -1)
        new_row[good] = np.arange(int(np.count_nonzero(good)))
        r = new_row[row_of[self.pt[use]]]
        keep = use[r >= 0]
        r = r[r >= 0]
        jr = self.img[keep] == j
        jrow, orow = keep[jr], keep[~jr]
        return SharedPoints(res.points_in_object[good], r[jr], self.ideal[jrow], self.sigma[jrow], r[~jr],
                            Cs[self.img[orow]], Ms[self.img[orow]], self.ideal[orow], self.sigma[orow], self.c_obs[orow])

    # -- steps -----------------------------------------------------------------------------

    def intersect(self, affected: list[int] | None = None) -> None:
        """Step 2: intersect points (all, or those seen by the images in ``affected``)."""
        use = self.oriented[self.img]
        if affected is None:
            req = np.ones(self.P, dtype=bool)
        else:
            req = np.zeros(self.P, dtype=bool)
            req[self.pt[np.isin(self.img, affected)]] = True
        if not np.any(req) or not np.any(use & req[self.pt]):
            # nothing to intersect (ba.geometry.intersection needs at least one observation)
            return
        centers = np.where(self.oriented[:, None], self.C, 0.0)
        M = np.where(self.oriented[:, None, None], self.M, np.eye(3))
        obs = self.block.observations
        res = intersect_points(centers, M, self.interiors, image_index=self.img[use], point_index=self.pt[use],
                               pixel_px=obs.pixel_px[use], sigma_px=obs.sigma_px[use], n_points=self.P, points=req,
                               prior_in_object=self.prior, prior_sigma_m=self.prior_sigma,
                               min_angle_deg=self.min_angle_deg)
        self.X[req] = res.points_in_object[req]
        self.pstatus[req] = res.status[req]
        self.n_rays[req] = res.n_rays[req]
        self.angle_deg[req] = res.max_angle_deg[req]

    def _strengthened(self, k: Any, rows: np.ndarray, known: np.ndarray, Xk: np.ndarray, res: Resection,
                      text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, str]:
        """(M, X0, covariance, weakness, message) of a chained resection refined together with
        the tie points the image shares with oriented images, or the resection's own."""
        M, C, cov, weakness = res.R_photo_from_object, res.center_in_object, res.covariance, res.weakness
        shared = self.shared_points(k, M, C, self.free_points(k, known, self.oriented), self.oriented, self.M, self.C)
        if shared is None:
            return M, C, cov, weakness, text
        ref = refine_pose(M, C, Xk[self.pt[rows]], self.ideal[rows], self.sigma[rows], self.c_obs[rows[0]], shared)
        if ref.ok and ref.redundancy > 0 and ref.shared_points_in_object is not None:
            s0 = math.sqrt(ref.cost / ref.redundancy)
            M, C, cov = ref.R_photo_from_object, ref.center_in_object, ref.covariance * s0 ** 2
            weakness = pose_weakness(ref.covariance, C, np.vstack([Xk[self.pt[rows]], ref.shared_points_in_object]))
            text += (f"; refined with {count_text(len(shared.points_in_object), 'tie point')} shared with oriented "
                     f"images, σ0 {s0:.2f}")
        return M, C, cov, weakness, text

    def resect_round(self, round_: int) -> list[int]:
        """Steps 1 and 3: resect every image that sees enough known points."""
        known = self.known() if round_ > 0 else self.control
        Xk = self.known_coordinates()
        counts = np.bincount(self.img, weights=known[self.pt].astype(float), minlength=self.N).astype(int)
        done = []
        for k in np.flatnonzero(~self.oriented & (counts >= 3) & (counts > self.tried_with)):
            rows = self.rows_of_image[k]
            rows = rows[known[self.pt[rows]]]
            res = resect_from_ideal(Xk[self.pt[rows]], self.ideal[rows], self.sigma[rows], self.c_obs[rows[0]],
                                    self.pixel_obs[rows])
            self.tried_with[k] = counts[k]
            n_ctrl = int(np.count_nonzero(self.control[self.pt[rows]]))
            what = points_text(n_ctrl, len(rows) - n_ctrl)
            if not res.ok:
                self.failed_resection[int(k)] = res.reason
                continue
            if res.ambiguous:
                self.ambiguous[int(k)] = res
                self.failed_resection[int(k)] = (f"its {what} give {len(res.solutions)} resection solutions "
                                                 "(P3P roots) and no image that shares tie points with it "
                                                 "tells them apart")
                continue
            status = "resected" if n_ctrl == len(rows) else "chained"
            text = f"resection from {what}"
            if round_ > 0:
                text += f" (round {round_})"
            text += f", RMS {res.rms_px:.2f} px"
            if res.n_points == 3:
                text += " (the only P3P solution)"
            M, C, cov, weakness = res.R_photo_from_object, res.center_in_object, res.covariance, res.weakness
            if round_ > 0 and (len(rows) < _STRONG_CHAIN_POINTS or weakness > WEAK_POSE):
                # the tie points it shares with a single oriented image strengthen a resection
                # from few intersected points: refine the pose together with them
                M, C, cov, weakness, text = self._strengthened(k, rows, known, Xk, res, text)
            args = (k, M, C, status, text, round_, res.rms_px, cov)
            if weakness > WEAK_POSE:
                self.keep_weak(k, weakness, args, f"the resection from {what} is {_weak_text(weakness)}")
                continue
            self.set_pose(*args)
            done.append(int(k))
        return done

    def weak_round(self, round_: int) -> list[int]:
        """Take the weak poses waiting, with a warning: nothing better can be done."""
        done = []
        for k, (_, args, reason) in sorted(self.weak.items()):
            if self.oriented[k]:
                continue
            self.set_pose(*args)
            self.warnings.append(f"image {self.block.images.id[k]}: {reason}; taken in round {round_} for want of "
                                 "better")
            done.append(int(k))
        return done

    def relative(self, i: Any, j: Any, oriented: np.ndarray, M_all: np.ndarray,
                 C_all: np.ndarray) -> tuple[RelativeOrientation, str]:
        """Step 4: orient image j relative to the oriented image i (poses of all oriented
        images in ``oriented``, ``M_all``, ``C_all``). Returns the relative orientation and
        the message of the image ("" where it failed: its ``reason`` says why)."""
        id_i = self.block.images.id[i]
        ri, rj = self.shared(i, j)
        failed = RelativeOrientation(np.full((3, 3), np.nan), np.full(3, np.nan), math.nan, math.nan,
                                     np.full((6, 6), np.nan), 0, math.nan, "")
        if len(ri) < MIN_SHARED_POINTS:
            return failed._replace(reason=f"shares {len(ri)} points with image {id_i}"), ""
        known = self.known()
        rows_j = self.rows_of_image[j]
        k_rows = rows_j[known[self.pt[rows_j]]]
        if len(k_rows) == 0:
            return failed._replace(reason="sees no point of known coordinates to scale a relative orientation"), ""
        free_pts = self.free_points(j, known, oriented)
        rel = relative_orientation(
            M_all[i], C_all[i], self.normalised[ri], self.normalised[rj], self.known_coordinates()[self.pt[k_rows]],
            self.ideal[k_rows], self.sigma[k_rows], float(self.c_obs[rows_j[0]]), self.pixel_obs[k_rows],
            threshold=4.0 * float(np.mean(self.pixel_obs[rj])) / float(self.c_obs[rj[0]]),
            shared_points_at=lambda Mj, Cj: self.shared_points(j, Mj, Cj, free_pts, oriented, M_all, C_all),
            base_name=f"image {id_i}")
        if not rel.ok:
            return rel, ""
        n_ctrl = int(np.count_nonzero(self.control[self.pt[k_rows]]))
        text = (f"relative orientation to image {id_i} from {len(ri)} shared points, scaled by "
                f"{points_text(n_ctrl, len(k_rows) - n_ctrl)} (RMS {rel.rms_px:.2f} px) and refined with "
                f"{count_text(rel.n_shared_points, 'tie point')}, σ0 {rel.sigma0:.2f}")
        return rel, text

    def relative_round(self, round_: int) -> list[int]:
        """Step 4 for every image that qualifies, each towards its best oriented partner."""
        known = self.known()
        counts = np.bincount(self.img, weights=known[self.pt].astype(float), minlength=self.N).astype(int)
        done = []
        oriented = self.oriented.copy()
        for j in np.flatnonzero(~oriented & (counts >= 1)):
            for _, i in self.partners(j, oriented)[:3]:
                rel, text = self.relative(i, j, oriented, self.M, self.C)
                if not rel.ok:
                    self.failed_relative[int(j)] = rel.reason
                    continue
                args = (j, rel.R_photo_from_object, rel.center_in_object, "relative", text + f" (round {round_})",
                        round_, rel.rms_px, rel.covariance)
                if rel.weakness > WEAK_POSE:
                    reason = f"the {text.split(' from ')[0]} is {_weak_text(rel.weakness)}"
                    self.keep_weak(j, rel.weakness, args, reason)
                    self.failed_relative[int(j)] = reason
                    continue
                self.set_pose(*args)
                done.append(int(j))
                break
        return done

    def _choose_root(self, i: int, j: int, res: Resection) -> tuple[int, np.ndarray, list[tuple[RelativeOrientation, str]]]:
        """Each P3P root of image i tried as the base of a relative orientation of image j:
        the order of the roots by σ0, their σ0 (inf where it failed) and the orientations."""
        scores = []
        for M_a, C_a, _ in res.solutions:
            oriented = self.oriented.copy()
            oriented[i] = True
            M_all, C_all = self.M.copy(), self.C.copy()
            M_all[i], C_all[i] = M_a, C_a
            scores.append(self.relative(i, j, oriented, M_all, C_all))
        s0 = np.array([rel.sigma0 if rel.ok else np.inf for rel, _ in scores])
        return int(np.argsort(s0)[0]), s0, scores

    def ambiguity_round(self, round_: int) -> list[int]:
        """Step 5: choose the P3P root of an ambiguous image by a neighbour's known points."""
        known = self.known()
        counts = np.bincount(self.img, weights=known[self.pt].astype(float), minlength=self.N).astype(int)
        for i, res in sorted(self.ambiguous.items()):
            if self.oriented[i]:
                continue
            others = ~self.oriented & (counts >= 2)
            others[i] = False
            for _, j in self.partners(i, others)[:5]:
                a, s0, scores = self._choose_root(i, j, res)
                if not np.isfinite(s0[a]):
                    continue
                order = np.argsort(s0)
                second = s0[order[1]] if len(order) > 1 else np.inf
                if second < AMBIGUITY_RATIO * s0[a]:
                    continue
                M_a, C_a, rms_a = res.solutions[a]
                seen = self.pt[self.rows_of_image[i]]
                n_ctrl = int(np.count_nonzero(self.control[seen] & known[seen]))
                what = points_text(n_ctrl, 3 - n_ctrl)
                nxt = f"{second:.1f}" if np.isfinite(second) else "no fit"
                jid = self.block.images.id[j]
                self.set_pose(i, M_a, C_a, "resected" if n_ctrl == 3 else "chained",
                              f"resection from {what}: of its {len(res.solutions)} P3P solutions the one that fits "
                              f"image {jid} (σ0 {s0[a]:.2f} of the relative orientation, next best {nxt})"
                              + (f" (round {round_})" if round_ else ""), round_, rms_a, res.covariance)
                rel, text = scores[a]
                self.set_pose(j, rel.R_photo_from_object, rel.center_in_object, "relative", text + f" (round {round_})",
                              round_, rel.rms_px, rel.covariance)
                return [int(i), int(j)]
        return []

    # -- the whole ------------------------------------------------------------------------

    def run(self) -> str:
        """All rounds, until every image is oriented or nothing more can be done; returns what
        stops the whole block ("" if anything could be oriented)."""
        images = self.block.images
        M_block = self.block.M()
        given = (np.all(np.isfinite(images.center_in_object), axis=1)
                 & np.all(np.isfinite(M_block.reshape(self.N, 9)), axis=1))
        if self.method != "resection":
            for k in np.flatnonzero(given):
                self.set_pose(k, M_block[k], images.center_in_object[k], "given", "given in the block", 0)
        if self.method != "given":
            self.resect_round(0)
        self.intersect()
        round_ = 0
        while self.method != "given" and not np.all(self.oriented):
            round_ += 1
            new = self.resect_round(round_)
            if not new and np.any(self.oriented):
                new = self.relative_round(round_)
            if not new:
                new = self.ambiguity_round(round_)
            if not new:
                new = self.weak_round(round_)
            if not new:
                break
            self.intersect(affected=new)
        # every point is up to date: each round re-intersected the points of its new images
        return self._block_message()

    def _block_message(self) -> str:
        if np.any(self.oriented) or not self.N:
            return ""
        if self.method == "given":
            return "no image has a complete exterior orientation in the block (method 'given')"
        seen = np.bincount(self.img, weights=self.control[self.pt].astype(float), minlength=self.N)
        if np.all(seen < 3) or self.ambiguous and np.all((seen < 3) | (seen == 3)):
            return ("no image has a given EO and none sees 3 control points"
                    + (" that fix its orientation" if self.ambiguous else "")
                    + ": give approximate EO in images.csv")
        return ("no image has a given EO and no resection from control points succeeded (see "
                "the images): give approximate EO in images.csv, or check the control")
