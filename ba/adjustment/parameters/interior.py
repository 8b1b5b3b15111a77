"""Self-calibration in the photogrammetric model: the cameras' interior orientation as unknowns.

The observation is DBAT's and PhotoModeler's (``ba.geometry.camera.PhotogrammetricDistortion``):
the projection relative to the principal point minus the correction of the *measured* point,

    r = (-c q1/q3, -c q2/q3) - (xc, yc)(m; x0, y0, K1, K2, K3, P1, P2, as, sk),

held in pixels like the other observations (u right, v down: ``r_u = (c X/Z - xc)/pw``,
``r_v = (c Y/Z + yc)/ph`` for a point (X, Y, Z) in the camera frame) and whitened by the
mark's σ. Per iteration the unknowns enter the solver as the corrected marks and the pinhole
of every mark (``marks``: the projection and the image Jacobians are those of the
fixed-camera solver) and the Jacobian of every mark with respect to its camera's estimated
parameters (``mark_jacobian``); the parameters move additively in their own units (mm,
mm^-2, ...). On the gtsam path each mark is a ``CustomFactor`` on (pose, point, the camera's
estimated parameters as a ``Vector``) around the same measurement function; about 0.1 ms a
call, so that path is for checking blocks of a few thousand marks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import numpy as np

from ba.adjustment.parameters.base import Counts, GraphContext, KindResult, MarkModel, MarkTerms, ParameterBlock, PriorTerms, Slot
from ba.adjustment.results.numbers import general, jsonable, number, numbers
from ba.adjustment.statistics.significance import correlation, significance
from ba.block.model import CALIBRATION_PARAMETERS, Block
from ba.geometry.camera import InteriorOrientation, PhotogrammetricDistortion
from ba.geometry.projection import mark_jacobians, pinhole_px

__all__ = ["NAMES", "UNITS", "OPENCV_UNITS", "OPENCV_CAMERA_UNITS", "io_vector", "camera_from_vector",
           "InteriorOrientationUnknowns", "InteriorResult"]

#: the ten parameters, in their canonical order
NAMES = tuple(CALIBRATION_PARAMETERS)
UNITS = {n: u for n, (_, u) in CALIBRATION_PARAMETERS.items()}
#: the units of the OpenCV form's parameters (gtsam's Cal3DS2), reported by the same type
OPENCV_UNITS = {"fx": "px", "fy": "px", "s": "px", "u0": "px", "v0": "px", "k1": "1", "k2": "1", "p1": "1", "p2": "1"}
#: the units of the parameters of a camera in the OpenCV form (``ba.adjustment.parameters.opencv_cameras``)
OPENCV_CAMERA_UNITS = {"f": "px", "fx": "px", "fy": "px", "cx": "px", "cy": "px",
                       **dict.fromkeys(("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"), "1")}
#: the interior orientation's correlations with these exterior orientation components are
#: reported: the centre and the rotation increments rx, ry, rz of the photo frame
_EO_NAMES = ("X0", "Y0", "Z0", "rx", "ry", "rz")


def io_vector(cam: InteriorOrientation) -> np.ndarray:
    """(10,) [c, x0, y0, K1, K2, K3, P1, P2, as, sk] of a camera."""
    return np.concatenate([[cam.principal_distance_mm, *cam.principal_point_mm], cam.distortion.parameters])


def camera_from_vector(cam: InteriorOrientation, v) -> InteriorOrientation:
    """``cam`` with the interior orientation ``v`` (10,)."""
    v = np.asarray(v, dtype=float)
    return replace(cam, principal_distance_mm=float(v[0]), principal_point_mm=(float(v[1]), float(v[2])),
                   distortion=PhotogrammetricDistortion.from_parameters(v[3:]))


#: what refuses a camera in the OpenCV form here, in words
_NEEDED_BY = "the photogrammetric self-calibration"

@dataclass(frozen=True, eq=False)
class InteriorOrientationUnknowns(ParameterBlock, MarkModel):
    """The interior orientation unknowns of a block's cameras: which parameters of which
    camera (``slots_by_camera``: camera row -> (parameter indices, offset in the block)),
    their a-priori values (C, 10) and σ (C, 10; NaN free, 0 fixed, > 0 weighted), and what the
    marks need: each mark's camera row, its measured photo coordinates (N, 2) mm, its
    camera's pixel size (N, 2) mm and σ (N,) px. The value is (C, 10), every camera's."""

    block: Block
    cameras: tuple[str, ...]
    estimate: tuple[str, ...]
    prior_values: np.ndarray
    sigma: np.ndarray
    slots_by_camera: dict[int, tuple[np.ndarray, int]]
    mark_camera: np.ndarray
    measured_mm: np.ndarray
    pixel_mm: np.ndarray
    sigma_px: np.ndarray

    symbol = "K"  # the letter of its gtsam keys

    @classmethod
    def of(cls, block: Block, estimate: Sequence[str]) -> InteriorOrientationUnknowns | None:
        """The unknowns of ``estimate`` (short names) for every camera that marks see; a
        parameter with an a-priori σ of 0 in ``Block.camera_sigma`` stays fixed. None where
        nothing is left to estimate."""
        bad = [n for n in estimate if n not in NAMES]
        if bad:
            raise ValueError(f"calibrate: {bad[0]!r} is not one of {', '.join(NAMES)}")
        cameras = tuple(block.cameras)
        estimate = tuple(n for n in NAMES if n in set(estimate))
        obs = block.observations
        mark_camera = block.camera_rows()[obs.image]
        interiors = {c: block.interior_orientation(c, needed_by=_NEEDED_BY) for c in cameras}
        prior = np.array([io_vector(interiors[c]) for c in cameras])
        sigma = np.array([np.asarray(block.camera_sigma.get(c, np.full(len(NAMES), np.nan)), dtype=float)
                          for c in cameras]).reshape(len(cameras), len(NAMES))
        slots, o = {}, 0
        for c in sorted(set(mark_camera.tolist())):
            idx = [NAMES.index(n) for n in estimate if not sigma[c, NAMES.index(n)] == 0]
            if idx:
                slots[c] = (np.array(idx, dtype=np.int64), o)
                o += len(idx)
        if not o:
            return None
        measured, pixel = np.full((len(obs), 2), np.nan), np.zeros((len(obs), 2))
        for c, cid in enumerate(cameras):
            sel = mark_camera == c
            if np.any(sel):
                measured[sel] = interiors[cid].photo_from_pixel(obs.pixel_px[sel])
                pixel[sel] = interiors[cid].pixel_size_mm
        return cls(block, cameras, estimate, prior, sigma, slots, mark_camera, measured, pixel, obs.sigma_px)

    @classmethod
    def from_run(cls, run: Any) -> InteriorOrientationUnknowns | None:
        """The run's self-calibration in the photogrammetric form (``RunContext``)."""
        estimate = run.calibration("photogrammetric")
        return cls.of(run.block, estimate) if estimate else None

    # -- the unknowns ----------------------------------------------------------------

    @property
    def size(self) -> int:
        return int(sum(len(idx) for idx, _ in self.slots_by_camera.values()))

    def names_of(self, c: int) -> list[str]:
        """The estimated parameters of camera row ``c``."""
        return [NAMES[i] for i in self.slots_by_camera[c][0]] if c in self.slots_by_camera else []

    def camera_parameters(self) -> list[tuple[str, str]]:
        return [(self.cameras[c], n) for c in self.slots_by_camera for n in self.names_of(c)]

    def labels(self) -> list[str]:
        return [f"camera {c} {n}" for c, n in self.camera_parameters()]

    def initial(self) -> np.ndarray:
        return self.prior_values.copy()

    def retract(self, value: np.ndarray, delta: np.ndarray) -> np.ndarray:
        out = value.copy()
        for c, (idx, o) in self.slots_by_camera.items():
            out[c, idx] += delta[o:o + len(idx)]
        return out

    def slots(self) -> list[Slot]:
        return [Slot(self.symbol, c, o, len(idx)) for c, (idx, o) in self.slots_by_camera.items()]

    def prior(self, value: np.ndarray) -> PriorTerms:
        """The weighted parameters: r = (value - prior) / σ, dr/dδ = 1/σ."""
        r, rows = [], []
        for c, (idx, o) in self.slots_by_camera.items():
            for j, i in enumerate(idx):
                s = self.sigma[c, i]
                if np.isfinite(s) and s > 0:
                    row = np.zeros(self.size)
                    row[o + j] = 1.0 / s
                    r.append((value[c, i] - self.prior_values[c, i]) / s)
                    rows.append(row)
        if not r:
            return PriorTerms.none(self.size)
        return PriorTerms(np.array(r), np.array(rows))

    def counts(self) -> Counts:
        weighted = int(sum(np.count_nonzero(np.isfinite(self.sigma[c, idx]) & (self.sigma[c, idx] > 0))
                           for c, (idx, _) in self.slots_by_camera.items()))
        return Counts({"interior orientation (a priori)": weighted} if weighted else {}, {"interior orientation": self.size})

    def cameras_of(self, value: np.ndarray) -> dict[str, InteriorOrientation]:
        """The block's cameras with the interior orientation ``value`` (C, 10)."""
        return {cid: camera_from_vector(self.block.interior_orientation(cid, needed_by=_NEEDED_BY), value[c])
                for c, cid in enumerate(self.cameras)}

    def adjusted_block(self, block: Block, value: np.ndarray) -> Block:
        return block.replace(cameras=self.cameras_of(value))

    # -- the marks -------------------------------------------------------------------

    def marks(self, value: np.ndarray, *, with_derivatives: bool = False, rows: np.ndarray | None = None) -> MarkTerms:
        """The marks corrected by their camera's current correction (px) and each mark's
        pinhole, with the correction's derivatives where asked."""
        rows = np.arange(len(self.mark_camera)) if rows is None else np.asarray(rows)
        mark_camera, measured = self.mark_camera[rows], self.measured_mm[rows]
        n = len(rows)
        ideal, K = np.empty((n, 2)), np.empty((n, 4))
        dpp = np.zeros((n, 2, 2)) if with_derivatives else None
        ddist = np.zeros((n, 2, 7)) if with_derivatives else None
        for c, cid in enumerate(self.cameras):
            sel = mark_camera == c
            if not np.any(sel):
                continue
            cam = camera_from_vector(self.block.interior_orientation(cid, needed_by=_NEEDED_BY), value[c])
            pp = np.asarray(cam.principal_point_mm)
            if dpp is not None and ddist is not None:
                cj = cam.distortion.correction_jacobians(measured[sel], pp)
                corr = cj.correction_mm
                dpp[sel], ddist[sel] = cj.d_principal_point, cj.d_distortion
            else:
                corr = cam.distortion.correction(measured[sel], pp)
            ideal[sel] = cam.pixel_from_photo(pp + corr)
            K[sel] = pinhole_px(cam)
        return MarkTerms(ideal, K, dpp, ddist)

    def mark_columns(self) -> np.ndarray:
        table = np.full((len(self.cameras), len(NAMES)), -1, dtype=np.int64)
        for c, (idx, o) in self.slots_by_camera.items():
            table[c, idx] = np.arange(o, o + len(idx))
        return table[self.mark_camera]

    def mark_pixel_mm(self) -> np.ndarray:
        return self.pixel_mm

    def mark_jacobian(self, rows: np.ndarray, residual: np.ndarray, terms: MarkTerms,
                      weights: np.ndarray | None = None) -> np.ndarray:
        """(len(rows), 2, size): c enters the projection, ``r_u = (c X/Z - xc)/pw``,
        ``r_v = (c Y/Z + yc)/ph``; x0, y0 and the distortion only the correction."""
        assert terms.d_principal_point is not None and terms.d_distortion is not None
        dpp, ddist = terms.d_principal_point, terms.d_distortion
        sig = self.sigma_px[rows]
        sw = np.ones(len(rows)) if weights is None else np.sqrt(weights)
        proj = residual * (sig / sw)[:, None] + terms.ideal_px  # the projection, px
        a_u = (proj[:, 0] - terms.K[:, 2]) / terms.K[:, 0]  # X/Z of the point in the camera frame
        a_v = (proj[:, 1] - terms.K[:, 3]) / terms.K[:, 1]  # Y/Z
        pw, ph = self.pixel_mm[rows, 0], self.pixel_mm[rows, 1]
        full = np.empty((len(rows), 2, len(NAMES)))
        full[:, 0, 0], full[:, 1, 0] = a_u / pw, a_v / ph
        full[:, 0, 1:3] = -dpp[:, 0, :] / pw[:, None]
        full[:, 1, 1:3] = dpp[:, 1, :] / ph[:, None]
        full[:, 0, 3:] = -ddist[:, 0, :] / pw[:, None]
        full[:, 1, 3:] = ddist[:, 1, :] / ph[:, None]
        full *= (sw / sig)[:, None, None]
        cam = self.mark_camera[rows]
        if len(self.slots_by_camera) == 1:
            (c, (idx, _)), = self.slots_by_camera.items()
            if np.all(cam == c):  # one camera sees every mark: its columns are all there is
                return np.ascontiguousarray(full[:, :, idx])
        out = np.zeros((len(rows), 2, self.size))
        for c, (idx, o) in self.slots_by_camera.items():
            sel = np.flatnonzero(cam == c)
            if len(sel):
                cols = np.arange(o, o + len(idx))
                out[sel[:, None, None], np.arange(2)[None, :, None], cols[None, None, :]] = full[sel][:, :, idx]
        return out

    def residuals_whitened(self, problem: Any, state: Any, value: np.ndarray) -> np.ndarray:
        terms = self.marks(value)
        m = problem.marks
        return mark_jacobians(state.M, state.centers, state.points, m.image, m.point, terms.ideal_px, m.sigma_px,
                              terms.K, residual_only=True).residual

    # -- gtsam -----------------------------------------------------------------------

    def graph_insert(self, graph: GraphContext, values: Any, value: np.ndarray) -> None:
        for slot in self.slots():
            idx, _ = self.slots_by_camera[slot.index]
            values.insert(graph.key(slot), np.asarray(value[slot.index, idx], dtype=float))

    def graph_read(self, graph: GraphContext, values: Any, value: np.ndarray) -> np.ndarray:
        out = value.copy()
        for slot in self.slots():
            idx, _ = self.slots_by_camera[slot.index]
            out[slot.index, idx] = values.atVector(graph.key(slot))
        return out

    def graph_priors(self, graph: GraphContext, value: np.ndarray) -> None:
        gtsam = graph.gtsam
        for slot in self.slots():
            idx, _ = self.slots_by_camera[slot.index]
            s = self.sigma[slot.index, idx]
            prec = np.where(np.isfinite(s) & (s > 0), 1.0 / np.where(s > 0, s, 1.0) ** 2, 0.0)
            if np.any(prec > 0):
                graph.graph.add(gtsam.PriorFactorVector(graph.key(slot), self.prior_values[slot.index, idx],
                                                        gtsam.noiseModel.Diagonal.Precisions(prec)))

    def graph_mark_factors(self, graph: GraphContext, problem: Any, value: np.ndarray) -> np.ndarray:
        """A ``CustomFactor`` per mark of a camera with unknowns; returns the (N,) mask of them."""
        gtsam = graph.gtsam
        unit2 = gtsam.noiseModel.Unit.Create(2)
        m = problem.marks
        mine = np.isin(self.mark_camera, list(self.slots_by_camera))
        slot_of = {s.index: s for s in self.slots()}
        for row in np.flatnonzero(mine).tolist():
            c = int(self.mark_camera[row])
            keys = [graph.pose_key(int(m.image[row])), graph.point_key(int(m.point[row])), graph.key(slot_of[c])]
            graph.graph.add(gtsam.CustomFactor(unit2, keys, partial(_mark_error, self, value, row, c)))
        return mine

    # -- the result ------------------------------------------------------------------

    def result(self, problem: Any, state: Any, value: np.ndarray, stats: Any) -> Sequence[InteriorResult]:
        out = []
        for c, cid in enumerate(self.cameras):
            names = self.names_of(c)
            values = {k: float(value[c, i]) for i, k in enumerate(NAMES)}
            if c not in self.slots_by_camera or stats.covariance is None:
                out.append(InteriorResult(cid, values, tuple(names), {}, None, [], {}))
                continue
            idx, o = self.slots_by_camera[c]
            cov = stats.covariance[o:o + len(idx), o:o + len(idx)]
            s = np.sqrt(np.diag(cov))
            with_eo = []
            if stats.eo_cross is not None:  # (n, 6, size) [X0, increment] with the unknowns, scaled
                with np.errstate(invalid="ignore", divide="ignore"):
                    r = stats.eo_cross[:, :, o:o + len(idx)] / (stats.eo_sigma[:, :, None] * s[None, None, :])
                for i, a, k in zip(*np.nonzero(np.abs(r) > stats.threshold)):
                    with_eo.append({"parameter": names[k], "image": str(problem.block.images.id[i]),
                                    "exterior": _EO_NAMES[a], "r": float(r[i, a, k])})
            tests = {n: significance(values[n], s[k], stats.redundancy) for k, n in enumerate(names)
                     if n not in ("c", "x0", "y0")}
            out.append(InteriorResult(cid, values, tuple(names), dict(zip(names, map(float, s))), cov, with_eo, tests))
        return out


def _mark_error(cal: InteriorOrientationUnknowns, value0: np.ndarray, row: int, c: int, this: Any, values: Any,
                H: Any) -> np.ndarray:
    """The residual of mark ``row`` (camera row ``c``) and its Jacobians, for gtsam's CustomFactor."""
    keys = this.keys()
    pose = values.atPose3(keys[0])
    point = np.asarray(values.atPoint3(keys[1]))
    idx, o = cal.slots_by_camera[c]
    value = value0.copy()
    value[c, idx] = values.atVector(keys[2])
    terms = cal.marks(value, with_derivatives=True, rows=np.array([row]))
    from ba.conventions.frames import rotation_photo_from_object

    M = rotation_photo_from_object(pose.rotation().matrix())[None]
    one = np.zeros(1, dtype=np.int64)
    jac = mark_jacobians(M, np.asarray(pose.translation())[None], point[None], one, one, terms.ideal_px,
                         cal.sigma_px[row:row + 1], terms.K)
    if H is not None:
        assert jac.d_pose is not None and jac.d_point is not None
        H[0] = jac.d_pose[0]
        H[1] = jac.d_point[0]
        H[2] = cal.mark_jacobian(np.array([row]), jac.residual, terms)[0][:, o:o + len(idx)]
    return jac.residual[0]


@dataclass(frozen=True, eq=False)
class InteriorResult(KindResult):
    """The self-calibration of one camera: every parameter's value (``NAMES``), the estimated
    ones with σ, their covariance and correlations, their correlations above the threshold with
    the images' exterior orientation, and Student's t test (95 %) of each estimated distortion
    and affinity parameter. Units: ``UNITS``."""

    camera: str
    values: dict[str, float]
    estimated: tuple[str, ...]
    sigma: dict[str, float]
    covariance: np.ndarray | None
    correlated_with_exterior_orientation: list[dict]
    significance: dict[str, dict]
    form: str = "photogrammetric"

    @property
    def units(self) -> dict[str, str]:
        return {"photogrammetric": UNITS, "opencv": OPENCV_UNITS}.get(self.form, OPENCV_CAMERA_UNITS)

    @property
    def correlation(self) -> np.ndarray | None:
        return correlation(self.covariance) if self.covariance is not None else None

    def estimates(self) -> dict[str, tuple[float, float]]:
        """label -> (value, σ) of each estimated parameter, in its unit (``units``)."""
        return {f"camera {self.camera} {n}": (self.values[n], self.sigma.get(n, float("nan"))) for n in self.estimated}

    def to_dict(self, threshold: float) -> dict:
        names = list(self.estimated)
        params = []
        units = self.units
        for name, value in self.values.items():
            s = self.sigma.get(name)
            params.append({"name": name, "value": number(value), "sigma": number(s) if s is not None else None,
                           "unit": units[name], "estimated": name in names,
                           **({"significance": jsonable(self.significance[name])} if name in self.significance else {})})
        R = self.correlation
        pairs = [{"parameters": [names[a], names[b]], "r": number(R[a, b])}
                 for a in range(len(names)) for b in range(a + 1, len(names)) if R is not None and abs(R[a, b]) > threshold]
        return {"estimated": names, "parameters": params,
                # the same as parallel lists, every parameter (σ null where not estimated)
                "names": [q["name"] for q in params], "values": [q["value"] for q in params],
                "sigma": [q["sigma"] for q in params], "units": [q["unit"] for q in params], "correlations": pairs,
                "correlation_matrix": [numbers(row) for row in R] if R is not None else None,
                "correlated_with_exterior_orientation": jsonable(self.correlated_with_exterior_orientation)}

    @classmethod
    def report_entries(cls, results: Sequence[InteriorResult], unit: str, threshold: float = 0.95) -> dict[str, Any]:
        return {"interior_orientation": {r.camera: r.to_dict(threshold) for r in results}} if results else {}

    @staticmethod
    def report_summary(d: dict[str, Any]) -> list[str]:
        out = []
        for cid, e in (d.get("interior_orientation") or {}).items():
            shown = [p for p in e["parameters"] if p["estimated"] and p["sigma"] is not None]
            if shown:
                out.append(f"  camera {cid}: " + ", ".join(f"{p['name']} {p['value']:.6g} ± {general(p['sigma'], 2)}"
                                                           for p in shown))
        return out

    @staticmethod
    def report_text(d: dict[str, Any]) -> list[str]:
        out = []
        for cid, e in (d.get("interior_orientation") or {}).items():
            out.append(f"   Interior orientation of camera {cid} (estimated: {', '.join(e['estimated']) or 'none'})")
            out.append(f"      {'parameter':<10} {'value':>16} {'σ':>11}  {'unit':<6} {'t':>9}  significant (95 %)")
            for p in e["parameters"]:
                sig = p.get("significance")
                sigma = general(p["sigma"], 3) if p["sigma"] is not None else "fixed"
                test = ("yes" if sig["significant"] else "NO") if sig else ""
                out.append(f"      {p['name']:<10} {general(p['value'], 9):>16} {sigma:>11}  {p['unit']:<6} "
                           f"{general(sig['t'], 4) if sig else '':>9}  {test}")
            if e["correlations"]:
                out.append("      correlations over 95 %: " + ", ".join(
                    f"{c['parameters'][0]}-{c['parameters'][1]} {100 * c['r']:.1f} %" for c in e["correlations"]))
            with_eo = e["correlated_with_exterior_orientation"]
            if with_eo:
                out.append(f"      correlated over 95 % with the exterior orientation: {len(with_eo)} pair(s), e.g. "
                           + ", ".join(f"{c['parameter']}-{c['exterior']} of image {c['image']} {100 * c['r']:.1f} %"
                                       for c in with_eo[:5]))
        return out


