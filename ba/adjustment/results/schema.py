"""The content of report.json (schema ``ba-report/1``, documented in ``ba.report``) from an
``AdjustmentResult``: plain numbers, lists and strings, NaN and infinity as None.

The images, the points and the residuals are the ``to_dict`` of ``ImageResults``,
``PointResults`` and ``MarkResults``; the RMS of a point or an image is DBAT's
(``ba.adjustment.results.residuals``). The kinds of extra unknowns and of other observations add their own
entries (``report_entries`` of ``ba.adjustment.kinds.RESULT_TYPES``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ba.adjustment.chart import threshold_rad
from ba.adjustment.results.numbers import extreme_row, jsonable, number, numbers, rms
from ba.adjustment.results.provenance import make_provenance
from ba.adjustment.results.types import SCHEMA, SCHEMA_VERSION, AdjustmentResult
from ba.block.model import control_kind
from ba.block.summary import fixed_exterior_components, summarise
from ba.conventions.units import check_unit

__all__ = ["report_dict"]

_CENTER_NAMES = ("X0", "Y0", "Z0")


def _datum_text(result: AdjustmentResult) -> str:
    datum, block = result.options.datum, result.block
    if datum == "minimal":
        return ("free network, minimal constraints (DBAT's 'depend' datum): the first image's exterior orientation and "
                "the largest coordinate offset of another image from it held fixed; control points adjusted as tie points")
    if datum != "control":
        return (f"free network, {datum} constraints" + (" of the projection centres (their approximate centroid, "
                "orientation and scale kept)" if datum == "inner" else "") + "; control points adjusted as tie points")
    text = summarise(block).datum
    fixed_eo = fixed_exterior_components(block)
    return text + (f"; {fixed_eo} exterior orientation components held fixed" if fixed_eo else "")


def _control(result: AdjustmentResult) -> tuple[list[dict], dict]:
    """Control points: adjusted − surveyed where controlled; surveyed = adjusted − residual."""
    pts, inp = result.points, result.block.points
    sig = pts.sigma
    res = pts.control_residuals_m
    rows = []
    for j in np.flatnonzero(inp.is_control):
        d = res[j]
        rows.append({"id": str(pts.id[j]), "label": str(pts.label[j]), "kind": control_kind(inp.sigma[j]),
                     "dX": number(d[0]), "dY": number(d[1]), "dZ": number(d[2]),
                     "surveyed": numbers(pts.coordinates[j] - np.where(np.isfinite(d), d, np.nan)),
                     "sigma_surveyed": numbers(inp.sigma[j]), "adjusted": numbers(pts.coordinates[j]),
                     "sigma": numbers(sig[j]), "rays": int(pts.rays[j])})
    r = res[inp.is_control] if np.any(inp.is_control) else np.zeros((0, 3))
    full = np.all(np.isfinite(r), axis=1)
    summary = {"dX": number(rms(r[:, 0])), "dY": number(rms(r[:, 1])), "dZ": number(rms(r[:, 2])),
               "xyz": number(rms(np.linalg.norm(r[full], axis=1))) if np.any(full) else None, "count": int(len(r))}
    return rows, summary


def _check(result: AdjustmentResult) -> tuple[list[dict], dict]:
    pts, inp = result.points, result.block.points
    sig = pts.sigma
    rows = []
    for j in np.flatnonzero(inp.is_check):
        d = pts.check_differences_m[j]
        rows.append({"id": str(pts.id[j]), "label": str(pts.label[j]), "dX": number(d[0]), "dY": number(d[1]),
                     "dZ": number(d[2]), "dXY": number(math.hypot(d[0], d[1])), "dXYZ": number(float(np.linalg.norm(d))),
                     "surveyed": numbers(pts.check_surveyed[j]), "adjusted": numbers(pts.coordinates[j]),
                     "sigma": numbers(sig[j]), "rays": int(pts.rays[j])})
    r = pts.check_differences_m[inp.is_check] if np.any(inp.is_check) else np.zeros((0, 3))
    summary = {"dX": number(rms(r[:, 0])), "dY": number(rms(r[:, 1])), "dZ": number(rms(r[:, 2])),
               "xy": number(rms(np.hypot(r[:, 0], r[:, 1]))), "xyz": number(rms(np.linalg.norm(r, axis=1))),
               "count": int(len(r))}
    return rows, summary


def _precision(result: AdjustmentResult, correlated: int) -> dict:
    # DBAT's "Total standard deviation (RMS of X/Y/Z std)" is √(σX² + σY² + σZ²): 0.052 m for
    # Strasbourg's point 422 (σ 0.0188, 0.0184, 0.0453 m)
    sig = result.points.sigma
    with np.errstate(invalid="ignore"):
        total = np.sqrt(np.sum(sig**2, axis=1)) if len(sig) else np.zeros(0)
    estimated = ~np.all(sig == 0, axis=1)  # a point held by the datum (σ 0) is no unknown
    out: dict[str, Any] = {}
    for key, values, largest in (("min_total_sigma", total, False), ("max_total_sigma", total, True),
                                 ("max_sigma_X", sig[:, 0], True), ("max_sigma_Y", sig[:, 1], True),
                                 ("max_sigma_Z", sig[:, 2], True)):
        j = extreme_row(np.where(estimated, values, np.nan), largest)
        out[key] = None if j is None else {"value": number(values[j]), "point": str(result.points.id[j])}
    out["points_with_correlation_above_95"] = correlated
    return out


def _warnings(result: AdjustmentResult, images: list[dict], correlated_points: int, threshold: float) -> list[str]:
    warnings = list(result.warnings)
    n_corr = sum(bool(e["correlations"]) for e in images)
    if n_corr:
        pairs = sum(len(e["correlations"]) for e in images)
        warnings.append(f"exterior orientation parameters correlated above {100 * threshold:g} % in {n_corr} of "
                        f"{len(images)} image(s) ({pairs} pair(s); listed with each image)")
    if correlated_points:
        warnings.append(f"the coordinates of {correlated_points} point(s) are correlated above {100 * threshold:g} %")
    if not result.converged and result.reason not in warnings:
        warnings.insert(0, result.reason)
    return warnings


def _counts(groups: dict) -> dict:
    out = {str(k).strip().lower().replace(" ", "_").replace("-", "_"): int(v) for k, v in groups.items()}
    out["total"] = int(sum(groups.values()))
    return out


def _kinds(result: AdjustmentResult, unit: str, threshold: float) -> dict:
    """The entries of the kinds of extra unknowns and observations, and the rank."""
    from ba.adjustment.kinds import RESULT_TYPES

    out: dict[str, Any] = {}
    for kind in RESULT_TYPES:
        results = result.results_of(kind)
        if results:
            out.update(kind.report_entries(results, unit, threshold))
    if result.rank is not None:
        out["rank"] = result.rank.to_dict()
    elif "interior_orientation" in out:
        out["rank"] = {}  # a self-calibration without a rank analysis (the OpenCV form, on the gtsam path)
    return out


def _robust(result: AdjustmentResult) -> dict:
    """report.json's ``robust``: the loss, its threshold, the marks it down-weighted (weight
    below 1, smallest first, at most 100 listed) and the σ0 of the marks kept at full weight,
    √(Σ (v/σ)² of those / (r - 2 × the down-weighted))."""
    m, opts = result.marks, result.options
    w = np.asarray(m.weight, dtype=float)
    down = np.flatnonzero((w < 1.0) & ~m.rejected)
    v2 = np.sum((np.asarray(m.residuals_px) / np.asarray(m.sigma_px)[:, None]) ** 2, axis=1)
    full = (w >= 1.0) & ~m.rejected
    dof = result.redundancy - 2 * len(down)
    sigma0_full = float(np.sqrt(np.sum(v2[full]) / dof)) if dof > 0 else float("nan")
    order = down[np.argsort(w[down], kind="stable")][:100]
    return {"loss": opts.robust, "threshold": number(opts.robust_threshold), "down_weighted": int(len(down)),
            "sigma0_full_weight": number(sigma0_full),
            "marks": [{"image": str(m.image_id[k]), "point": str(m.point_id[k]), "weight": number(w[k])} for k in order]}


def report_dict(result: AdjustmentResult, *, unit: str | None = None, provenance: dict | None = None,
                threshold: float = 0.95) -> dict:
    """The content of report.json of ``result`` (see the module's docstring)."""
    unit = check_unit(unit or result.options.unit)
    par, options = result.parameterisation, result.options
    provenance = provenance if provenance is not None else make_provenance(None, options)
    images = result.images.to_dict(unit, threshold)
    points = result.points.to_dict(threshold)
    correlated = sum("correlations" in entry for entry in points)
    control, control_rms = _control(result)
    check, check_rms = _check(result)
    near = [str(i) for i, d in zip(result.images.id, result.images.singularity_distance_rad)
            if d < threshold_rad(options.singular_threshold_gon)]
    timings = jsonable(dict(result.seconds))
    timings["iterations"] = [number(r.seconds) for r in result.history]
    timings["peak_memory_mb"] = number(result.peak_memory_mb)
    out = {
        "schema": SCHEMA, "schema_version": SCHEMA_VERSION,
        "block": result.block.name, "object_frame": result.block.object_frame,
        "sigma0": number(result.sigma0), "sigma0_px": number(result.sigma0_px), "redundancy": int(result.redundancy),
        "converged": bool(result.converged), "reason": str(result.reason), "iterations": int(result.iterations),
        "history": [{"iteration": int(r.iteration), "cost": number(r.cost), "step": number(r.step), "lambda": number(r.lam)}
                    for r in result.history],
        "rotation": "manifold" if options.rotation == "manifold" else par.name,
        "zero": par.zero, "unit": unit,
        "angles_parameterisation": {"name": par.name, "zero": par.zero, "parameters": list(par.parameter_names),
                                    "angular": par.angular, "unit": unit if par.angular else None,
                                    "matrix": par.matrix_direction},
        "datum": {"choice": options.datum, "description": _datum_text(result)},
        "observations": _counts(result.observations), "unknowns": _counts(result.unknowns),
        "images": images, "points": points, "control_points": control, "control_point_rms": control_rms,
        "check_points": check, "check_point_rms": check_rms, "residuals": result.marks.to_dict(),
        "point_precision": _precision(result, correlated),
        "singular_images": [str(n) for n in result.singular_images], "angles_near_singularity": near,
        "warnings": _warnings(result, images, correlated, threshold),
        "initial_values": jsonable(dict(result.start)), "provenance": jsonable(provenance), "timings_s": timings,
    }
    if result.georeferencing is not None:
        out["georeferencing"] = result.georeferencing.to_dict()
    if options.robust != "none":
        out["robust"] = _robust(result)
    if result.reliability is not None:
        out["reliability"] = result.reliability.to_dict(result.marks.image_id, result.marks.point_id)
    out.update(_kinds(result, unit, threshold))
    return out
