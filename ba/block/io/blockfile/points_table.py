"""points.csv: one row per object point, its role (tie, control, check), its coordinates in m
(surveyed, approximate or empty) and the σ of surveyed coordinates (the control, per
component; empty where a component is not controlled), optionally a label and a colour
(``red, green, blue``, integers 0-255: all three columns or none, and then a colour for every
point). Read by columns, vectorised: the row checks run only on the rows that are not plain
tie points."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ba.block.io.blockfile.columns import POINT_COLOUR, POINT_COLUMNS, XYZ, XYZ_SIGMA
from ba.block.io.blockfile.csv_table import Columns, new_id, numbers, read_columns, table_text
from ba.block.io.blockfile.number_text import float_texts
from ba.block.io.blockfile.problems import ReadLog
from ba.block.model import ROLES, Block, Points, control_kind

__all__ = ["PointRows", "read_points", "points_text"]

#: a colour cell that is a whole number, 0-255 checked beside it
_COLOUR_CELL = re.compile(r"[0-9]+")

@dataclass(frozen=True, eq=False)
class PointRows:
    """The points read: ids, roles (``tie`` where a role is wrong, which is reported), (N, 3)
    coordinates and σ in m (NaN where empty), labels (None without a label column), point
    id -> line, and (N, 3) int64 colours (None without the colour columns)."""

    ids: list[str]
    roles: list[str]
    coordinates: np.ndarray
    sigma: np.ndarray
    labels: list[str] | None
    line: dict[str, int]
    colours: np.ndarray | None = None

    def points(self) -> Points:
        return Points.build(self.ids, self.roles, np.array(self.coordinates, dtype=float).reshape(-1, 3),
                            np.array(self.sigma, dtype=float).reshape(-1, 3), self.labels, self.colours)


def read_points(log: ReadLog, relname: str) -> PointRows:
    """The points of table ``relname``."""
    table = read_columns(log, relname, POINT_COLUMNS[:2], POINT_COLUMNS[2:] + ["label"] + POINT_COLOUR)
    fname, lines = table.fname, table.lines
    xyz_all = np.column_stack([numbers(log, fname, lines, k, table.column(k, "")) for k in XYZ]).reshape(-1, 3)
    sig_all = np.column_stack([numbers(log, fname, lines, k, table.column(k, ""), nonnegative=True)
                               for k in XYZ_SIGMA]).reshape(-1, 3)
    pt_line: dict[str, int] = {}
    keep = np.zeros(len(table), dtype=bool)
    id_col, role_col = table.column("point"), table.column("role")
    for k, pid in enumerate(id_col):
        keep[k] = new_id(log, fname, lines[k], "point", pid, pt_line)
    _check_rows(log, table, np.array(role_col, dtype=object), xyz_all, sig_all)
    colours = _colours(log, relname, table)
    rows = np.flatnonzero(keep)
    return PointRows([id_col[k] for k in rows], [role_col[k] if role_col[k] in ROLES else "tie" for k in rows],
                     xyz_all[keep], sig_all[keep], [table.cells["label"][k] for k in rows] if "label" in table.cells else None,
                     pt_line, None if colours is None else colours[keep])


def _colours(log: ReadLog, relname: str, table: Columns) -> np.ndarray | None:
    """(N, 3) int64 the colour of every row, None without the colour columns (or where they
    have problems, reported). All or nothing, so that a colour is never made up: the three
    columns together, and a whole number 0-255 in every cell of them."""
    given = [c for c in POINT_COLOUR if c in table.cells]
    if not given:
        return None
    fname, lines = table.fname, table.lines
    if len(given) < len(POINT_COLOUR):
        for c in POINT_COLOUR:
            if c not in given:
                log.add(fname, log.header_line.get(relname), c,
                        f"missing: a colour is the three columns {', '.join(POINT_COLOUR)} (or none of them)")
        return None
    n0 = len(log.problems)
    out = np.zeros((len(table), 3), dtype=np.int64)
    for j, c in enumerate(POINT_COLOUR):
        texts = table.column(c)
        cells = np.asarray(texts, dtype=str)
        try:  # the common case at once; the cells of a column that fails one by one, for the messages
            if np.all(np.char.isdigit(cells)):
                out[:, j] = cells.astype(np.int64)
                if len(texts) == 0 or out[:, j].max() <= 255:
                    continue
        except ValueError:
            pass
        for k, text in enumerate(texts):
            if _COLOUR_CELL.fullmatch(text) and int(text) <= 255:
                out[k, j] = int(text)
            elif text == "":
                log.add(fname, lines[k], c, f"empty: with the columns {', '.join(POINT_COLOUR)} every point has a colour "
                        "(leave the three columns out for a block without colours)")
            else:
                log.add(fname, lines[k], c, f"{text!r}: expected a whole number 0-255")
    return out if len(log.problems) == n0 else None

def _check_rows(log: ReadLog, table: Columns, roles: np.ndarray, xyz: np.ndarray, sigma: np.ndarray) -> None:
    """The role of each row and what it needs: control σ with their coordinates, check points
    whole, tie points without σ and with approximate coordinates whole or empty."""
    fname, lines = table.fname, table.lines
    given_sigma, given_xyz = np.isfinite(sigma), np.isfinite(xyz)
    is_tie = roles == "tie"
    plain_tie = is_tie & ~given_sigma.any(axis=1) & (given_xyz.all(axis=1) | ~given_xyz.any(axis=1))
    for k in np.flatnonzero(~plain_tie):
        line, role, sig, gs, gx = lines[k], roles[k], sigma[k], given_sigma[k], given_xyz[k]
        if role not in ROLES:
            log.add(fname, line, "role", f"{role!r} is not one of {', '.join(ROLES)}")
        elif role == "control":
            if not gs.any():
                log.add(fname, line, "sigma_X_m", "a control point needs σ of at least one coordinate (0 = fixed); "
                        "for a point with no control use role tie or check")
            for j in range(3):
                if gs[j] and not gx[j]:
                    log.add(fname, line, XYZ[j], "empty, but its σ is given: a controlled coordinate needs its value")
            if control_kind(sig) == "partial":
                log.add(fname, line, "sigma_X_m",
                        "σ given for X or Y alone: control is full, planimetric (X, Y), height (Z) or fixed")
        elif role == "check":
            if not gx.all():
                log.add(fname, line, "X_m", "a check point needs all three surveyed coordinates")
        else:
            for j in range(3):
                if gs[j]:
                    log.add(fname, line, XYZ_SIGMA[j],
                            "a tie point has no surveyed coordinates to weight: leave σ empty, or make it a control point")
            if 0 < gx.sum() < 3:
                log.add(fname, line, "X_m", "approximate coordinates of a tie point are given whole or left empty")


def points_text(block: Block) -> str:
    """points.csv of ``block``: the label column where any point has a label, the colour
    columns where the points have colours."""
    pts = block.points
    has_label = any(lbl for lbl in pts.label)
    header = POINT_COLUMNS + (["label"] if has_label else [])
    columns = [list(pts.id), list(pts.role)] + [float_texts(pts.coordinates[:, j]) for j in range(3)]
    columns += [float_texts(pts.sigma[:, j]) for j in range(3)] + ([list(pts.label)] if has_label else [])
    if pts.colour_rgb is not None:
        header = header + POINT_COLOUR
        columns += [[str(v) for v in pts.colour_rgb[:, j].tolist()] for j in range(3)]
    return table_text(header, columns)
