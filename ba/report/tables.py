"""The CSV tables of the report folder, units in the column names: ``images.csv``,
``points.csv``, ``residuals.csv`` and those of the kinds (``report_tables`` of
``ba.adjustment.kinds.RESULT_TYPES``, e.g. ``imu_residuals.csv``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ba.adjustment.kinds import RESULT_TYPES
from ba.block.io.blockfile import csv_text
from ba.conventions import rotation as rot

__all__ = ["csv_tables"]


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def _param_columns(par: rot.Parameterisation, unit: str) -> list[str]:
    # the names of the block format's images.csv (README, Block format)
    if par.kind == "quaternion":
        return ["qw", "qx", "qy", "qz"]
    if par.kind == "rodrigues":
        return ["g1", "g2", "g3"]
    return [f"{n}_{unit}" for n in par.parameter_names]


def _images_csv(d: dict, par: rot.Parameterisation) -> str:
    cols = _param_columns(par, d["unit"])
    header = (["image", "name", "camera", "X0_m", "Y0_m", "Z0_m"] + cols + ["sigma_X0_m", "sigma_Y0_m", "sigma_Z0_m"]
              + ["sigma_" + c for c in cols] + ["points", "rms_px", "max_residual_px"])
    rows = [[e["name"], e.get("file", ""), e["camera"], *map(_cell, e["center"]), *map(_cell, e["angles"]),
             *map(_cell, e["sigma_center"]), *map(_cell, e["sigma_angles"]), e["points"], _cell(e["rms_px"]),
             _cell(e["max_residual_px"])] for e in d["images"]]
    return csv_text(header, rows)


def _points_csv(d: dict, result: Any) -> str:
    pts = result.points
    diff = np.where(np.isfinite(pts.control_residuals_m), pts.control_residuals_m, pts.check_differences_m)
    header = ["point", "role", "label", "X_m", "Y_m", "Z_m", "sigma_X_m", "sigma_Y_m", "sigma_Z_m", "rays", "rms_px",
              "max_residual_px", "dX_m", "dY_m", "dZ_m", "max_angle_deg"]
    # plain floats, once: _cell writes a non-finite one as an empty cell
    rows = [[p["id"], p["role"], p.get("label", ""), _cell(p["X"]), _cell(p["Y"]), _cell(p["Z"]), *map(_cell, p["sigma"]),
             p["rays"], _cell(p["rms_px"]), _cell(p["max_residual_px"]), *map(_cell, dxyz), _cell(p.get("max_angle_deg"))]
            for p, dxyz in zip(d["points"], diff.tolist())]
    return csv_text(header, rows)


def _residuals_csv(result: Any) -> str:
    m = result.marks
    res = np.asarray(m.residuals_px, dtype=float)
    length = m.length_px
    columns = [res[:, 0], res[:, 1], length, np.asarray(m.sigma_px, dtype=float), length / m.sigma_px]
    header = ["image", "point", "x_residual_px", "y_residual_px", "residual_px", "sigma_px", "normalised_residual"]
    if result.options.robust != "none":  # the final weight of each mark under the robust loss
        columns.append(np.asarray(m.weight, dtype=float))
        header.append("weight")
    if result.reliability is not None:  # the tests of each mark (ba.adjustment.statistics.reliability)
        t = result.reliability.marks
        columns += [t.redundancy[:, 0], t.redundancy[:, 1], t.w[:, 0], t.w[:, 1], t.t2, t.mdb_px[:, 0], t.mdb_px[:, 1],
                    t.mdb_effect_m]
        header += ["redundancy_x", "redundancy_y", "w_x", "w_y", "t2", "mdb_x_px", "mdb_y_px", "mdb_effect_m"]
    rows = zip(m.image_id, m.point_id, *(map(_cell, c.tolist()) for c in columns))
    return csv_text(header, rows)


def csv_tables(result: Any, d: dict | None = None, *, unit: str | None = None) -> dict[str, str]:
    """The tables as texts (file name -> text) of an ``AdjustmentResult``.

    images.csv: image, name, camera, X0_m, Y0_m, Z0_m, the parameters (``omega_deg``, ... as in
    the block format), sigma_ of each, points, rms_px, max_residual_px.
    points.csv: point, role, label, X_m, Y_m, Z_m, sigma_X_m, sigma_Y_m, sigma_Z_m, rays,
    rms_px, max_residual_px, dX_m, dY_m, dZ_m (adjusted − surveyed: control, where controlled,
    and check points).
    residuals.csv: image, point, x_residual_px, y_residual_px (projection − measurement, in the
    axes of the block's x_px, y_px: x right, y down), residual_px (length), sigma_px (a
    priori), normalised_residual (residual_px / sigma_px).
    """
    d = d if d is not None else result.to_dict(unit=unit)
    out = {"images.csv": _images_csv(d, result.parameterisation), "points.csv": _points_csv(d, result),
           "residuals.csv": _residuals_csv(result)}
    snooping = d.get("reliability", {}).get("snooping")
    if snooping is not None:  # what data snooping removed or flagged, in its order
        out["outliers.csv"] = csv_text(["image", "point", "t2", "w_x", "w_y", "round", "removed"],
                                       [[r["image"], r["point"], _cell(r["t2"]), _cell(r["w"][0]), _cell(r["w"][1]),
                                         r["round"], "yes" if r["removed"] else "no (flagged)"] for r in snooping["removed"]])
    for kind in RESULT_TYPES:
        for name, (header, rows) in kind.report_tables(d).items():
            out[name] = csv_text(header, [[_cell(v) for v in row] for row in rows])
    return out
