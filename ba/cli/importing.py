"""``ba import FORMAT SOURCE --out BLOCK``: another program's reconstruction written as a block
folder; argument parsing and printing only, the work is in ``ba.block.io`` (``colmap``,
``sfm``, ``control``) and ``ba.block.georeference``.

Formats: ``colmap`` (a sparse model folder, ``.txt`` or ``.bin``), ``bal`` (a problem file)
and ``bundler`` (``bundle.out``, with ``--list`` its ``list.txt``, by default the
``list.txt`` beside it where there is one). With ground control (``--gcp``, an
OpenDroneMap/OpenSfM ``gcp_list.txt``, or ``--gcp-control`` with ``--gcp-marks``, the
generic CSV files) the block is moved into the GCPs' frame by the similarity of the GCPs
intersected in it, and the GCPs become its control points.

The block format has no place for a datum: it is an option of ``ba adjust``, and the summary
ends with the command to run (``--datum inner``, or ``--datum`` given here, for a free
network; the control datum for a georeferenced block).

The block folder is written whole or not at all, carrying the marker of ``ba import``: an
existing ``--out`` is replaced only with ``--overwrite``, and only if it is empty or
``ba import`` wrote it. Exit status 0: written; 1: a source cannot be read or converted (its
file, line and field, or the image and point, named); 2: bad arguments or ``--out`` refused.
In every failure nothing is written.
"""

from __future__ import annotations

import argparse
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ba.block.io.atomic import OutputMarker
from ba.cli.common import UsageError, add_format_command, check_out, positive_float

if TYPE_CHECKING:
    from ba.block.georeference import GeoreferenceFit
    from ba.block.io.control import GroundControl
    from ba.block.model import Block

IMPORT_FORMATS = ("colmap", "bal", "bundler")
#: the marker of a block folder that ``ba import`` wrote (what ``--overwrite`` may replace)
IMPORT_MARKER = OutputMarker("ba import")
#: the datums of ``ba adjust`` that a block without control can take
FREE_DATUMS = ("inner", "minimal")

_DESCRIPTION = ("Read a COLMAP sparse model (a folder, .txt or .bin), a BAL problem or a Bundler bundle.out, optionally "
                "georeference it by ground control, and write the block folder BLOCK whole or not at all, with a summary "
                "of what was converted and the command to adjust it. Exit status 0: written; 1: a source cannot be read "
                "or converted (nothing written); 2: bad arguments or BLOCK refused.")


@dataclass(frozen=True)
class Imported:
    """A source read as a block: ``block``, and ``lines``, what the reading did, in words."""

    block: Block
    lines: tuple[str, ...]


#: the σ (m, per component) of the coordinates of a gcp_list.txt, which states none, where
#: --gcp-sigma-m does not give one: a GNSS (RTK) survey's few centimetres, said in the summary
GCP_LIST_SIGMA_M = 0.02

def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``import`` to ``subparsers``."""
    from ba.geometry.camera.pixels import PIXEL_ORIGINS

    p = add_format_command(subparsers, "import", IMPORT_FORMATS, description=_DESCRIPTION,
                           summary="write another program's reconstruction as a block folder")
    p.add_argument("source", metavar="SOURCE", help="colmap: the model folder; bal: the problem file; bundler: bundle.out")
    p.add_argument("--out", required=True, metavar="BLOCK", help="the block folder to write (must not exist or be empty, "
                                                                 "unless --overwrite)")
    p.add_argument("--overwrite", action="store_true", help="replace BLOCK if ba import wrote it")
    p.add_argument("--sigma-px", type=positive_float, default=1.0, metavar="PX",
                   help="the a-priori σ of every mark, px (default 1)")
    p.add_argument("--list", metavar="LIST", help="bundler: the list.txt of image names (default: list.txt beside "
                                                  "bundle.out, if there is one)")
    p.add_argument("--calibrate", metavar="NAMES", default=None,
                   help="the camera parameters ba adjust estimates, written into the block's [calibration]: a comma "
                        "list of f, fx, fy, cx, cy, k1 ... k6, p1, p2 (each for the cameras whose model has it), all, or "
                        "none (default: f,k1,k2 for BAL and Bundler, none for COLMAP)")
    p.add_argument("--datum", choices=FREE_DATUMS, default=None,
                   help="the datum of the free network, for the ba adjust command of the summary (default inner; "
                        "the block format holds no datum)")
    g = p.add_argument_group("ground control (georeferences the block: a similarity into the GCPs' frame)")
    g.add_argument("--gcp", metavar="FILE", help="an OpenDroneMap / OpenSfM gcp_list.txt")
    g.add_argument("--gcp-control", metavar="CSV", help="a control CSV (id, X, Y, Z, sX, sY, sZ), with --gcp-marks")
    g.add_argument("--gcp-marks", metavar="CSV", help="its marks CSV (image, point, x_px, y_px[, sx, sy])")
    g.add_argument("--gcp-crs", metavar="CRS",
                   help="--gcp: the projected CRS (m) to hold the GCPs in (needed for a geographic file; default: the "
                        "file's); --gcp-control: the frame of the CSV's coordinates (required)")
    g.add_argument("--gcp-sigma-m", type=_non_negative, default=None, metavar="M",
                   help=f"the σ (m) of GCP coordinates that state none (a gcp_list.txt states none: default "
                        f"{GCP_LIST_SIGMA_M:g} m, said in the summary; 0 holds them fixed)")
    g.add_argument("--gcp-pixel-origin", choices=PIXEL_ORIGINS, default=None,
                   help="--gcp: where the file's pixel (0, 0) is (default center, OpenSfM's)")
    return p


def _non_negative(text: str) -> float:
    from ba.cli.common import finite_float

    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative")
    return value


def _check_arguments(args: argparse.Namespace, prog: str) -> None:
    """Refuse (``UsageError``) the options that do not go together, before any reading."""
    def refuse(message: str) -> None:
        raise UsageError(f"{prog}: {message}")

    if args.list is not None and args.format != "bundler":
        refuse(f"--list is an option of bundler, not of {args.format}")
    if args.calibrate is not None:
        from ba.block.model import OPENCV_CALIBRATION_PARAMETERS

        names = {n.strip() for n in args.calibrate.split(",") if n.strip()}
        unknown = sorted(names - set(OPENCV_CALIBRATION_PARAMETERS) - {"all", "none"})
        if unknown or not names or (len(names) > 1 and names & {"all", "none"}):
            refuse(f"--calibrate {args.calibrate!r}: expected a comma list of {', '.join(OPENCV_CALIBRATION_PARAMETERS)}, "
                   f"or all, or none" + (f" ({', '.join(map(repr, unknown))} is none of them)" if unknown else ""))
    if args.gcp is not None and (args.gcp_control is not None or args.gcp_marks is not None):
        refuse("--gcp and --gcp-control/--gcp-marks are two ways to give ground control; give one")
    if (args.gcp_control is None) != (args.gcp_marks is None):
        refuse("--gcp-control and --gcp-marks go together: the control points and their marks")
    controlled = _controlled(args)
    if not controlled:
        for option, value in (("--gcp-crs", args.gcp_crs), ("--gcp-sigma-m", args.gcp_sigma_m),
                              ("--gcp-pixel-origin", args.gcp_pixel_origin)):
            if value is not None:
                refuse(f"{option} is an option of the ground control (--gcp or --gcp-control), which is not given")
    if args.gcp_control is not None and args.gcp_crs is None:
        refuse("--gcp-control: give the frame of its coordinates with --gcp-crs (an EPSG code or a local frame's name)")
    if args.gcp_pixel_origin is not None and args.gcp is None:
        refuse("--gcp-pixel-origin is an option of --gcp (a marks CSV is in ba's pixel convention)")
    if controlled and args.datum is not None:
        refuse("--datum: a block with ground control is adjusted with its control points (ba adjust's default "
               "datum); leave --datum out")


def _controlled(args: argparse.Namespace) -> bool:
    """Whether ground control is given (``--gcp``, or ``--gcp-control`` with its marks)."""
    return args.gcp is not None or args.gcp_control is not None


def _inputs(args: argparse.Namespace) -> tuple[str, ...]:
    """Every input file or folder, which the output may not be, lie in or contain."""
    given = (args.source, _list_txt(args), args.gcp, args.gcp_control, args.gcp_marks)
    return tuple(str(path) for path in given if path is not None)


def _list_txt(args: argparse.Namespace) -> str | None:
    """Bundler's list.txt: ``--list``, else the one beside bundle.out if there is one."""
    if args.format != "bundler" or args.list is not None:
        return args.list
    beside = Path(args.source).parent / "list.txt"
    return str(beside) if beside.is_file() else None


def _colmap(args: argparse.Namespace) -> Imported:
    from ba.block.io.colmap.model_io import COLMAP_CONVENTIONS, read_colmap

    block = read_colmap(args.source, sigma_px=args.sigma_px)
    models = Counter(str(getattr(camera, "model", "photogrammetric")) for camera in block.cameras.values())
    shown = ", ".join(f"{model} {count}" for model, count in sorted(models.items()))
    counts = (f"COLMAP: {len(block.images)} images, {len(block.cameras)} camera(s) ({shown}), {len(block.points)} "
              f"points, {len(block.observations)} marks (σ {args.sigma_px:g} px); a free network (no control)")
    estimated = ", ".join(block.opencv_calibration) or "none (the cameras held as COLMAP has them)"
    return Imported(block, (counts, f"camera parameters estimated by ba adjust: {estimated}", *COLMAP_CONVENTIONS))


def _sfm(args: argparse.Namespace) -> Imported:
    from ba.block.io.sfm import block_from_sfm, read_bal, read_bundler, sfm_import_summary

    list_txt = _list_txt(args)  # None but for Bundler
    if args.format == "bal":
        problem, source = read_bal(args.source), "BAL"
    else:
        problem, source = read_bundler(args.source, list_txt), "Bundler"
    block = block_from_sfm(problem, sigma_px=args.sigma_px, name=Path(args.source).name)
    names = [f"image names from {list_txt}"] if list_txt else []
    return Imported(block, (*sfm_import_summary(problem, source=source).lines(), *names))


def _calibration_names(text: str) -> tuple[str, ...] | None:
    """The names of ``--calibrate`` in ``OPENCV_CALIBRATION_PARAMETERS``' order, () for none,
    None for all (the block's cameras' models say which)."""
    from ba.block.model import OPENCV_CALIBRATION_PARAMETERS

    if text.strip() == "all":
        return None
    names = {n.strip() for n in text.split(",") if n.strip()} - {"none"}
    return tuple(n for n in OPENCV_CALIBRATION_PARAMETERS if n in names)


def _calibrated(block: Block, text: str) -> Block:
    """``block`` estimating the OpenCV-form parameters of ``--calibrate`` (checked as names by
    ``_check_arguments``); a name that no camera's model has is refused, naming the option."""
    from ba.block.arrays import BlockError

    names = _calibration_names(text)
    try:
        return block.replace(opencv_calibration=block.opencv_parameters() if names is None else names)
    except BlockError as exc:
        raise BlockError(f"--calibrate: {exc}") from None


def _ground_control(args: argparse.Namespace) -> GroundControl:
    from ba.block.io.control import read_control_csv, read_gcp_list, read_marks_csv

    if args.gcp is not None:
        return read_gcp_list(args.gcp, target_crs=args.gcp_crs, pixel_origin=args.gcp_pixel_origin or "center")
    return read_marks_csv(args.gcp_marks, read_control_csv(args.gcp_control, crs=args.gcp_crs))


def _fit_lines(fit: GeoreferenceFit) -> tuple[str, ...]:
    """The fit's lines and its warnings, marked as such."""
    return (*fit.lines(), *(f"warning: {w}" for w in fit.warnings))


def _next_commands(args: argparse.Namespace, controlled: bool) -> tuple[str, ...]:
    datum = "" if controlled else f" --datum {args.datum or FREE_DATUMS[0]}"
    report = f"{str(args.out).rstrip('/')}-report"
    return (f"next: ba validate {args.out}",
            f"      ba adjust {args.out} --out {report}{datum}")


def _imported(args: argparse.Namespace) -> Imported:
    """The source read, georeferenced if ground control is given; Python warnings of the
    readers among the lines (``warning: ...``)."""
    from ba.block.georeference import georeference

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        imported = _colmap(args) if args.format == "colmap" else _sfm(args)
        lines = imported.lines
        block = imported.block
        if args.calibrate is not None:
            block = _calibrated(block, args.calibrate)
            lines = (*lines, f"camera parameters estimated by ba adjust (--calibrate): "
                             f"{', '.join(block.opencv_calibration) or 'none'}")
        if _controlled(args):
            sigma_m = args.gcp_sigma_m
            if sigma_m is None and args.gcp is not None:
                sigma_m = GCP_LIST_SIGMA_M
                lines = (*lines, f"GCP coordinates: {args.gcp} states no σ; {sigma_m:g} m assumed per component "
                                 "(--gcp-sigma-m gives your survey's, 0 holds them fixed)")
            block, fit = georeference(block, _ground_control(args), sigma_m=sigma_m)
            lines = (*lines, *_fit_lines(fit))
    return Imported(block, (*lines, *(f"warning: {w.message}" for w in caught)))


def run(args: argparse.Namespace) -> int:
    """Run ``ba import``; the exit status of the module docstring. A source that cannot be
    read raises a ``ba.errors.BaError``, which ``ba.cli.main`` prints in one message (exit 1)."""
    from ba.block.io.atomic import atomic_directory
    from ba.block.io.blockfile import write_block_files

    prog = "ba import"
    _check_arguments(args, prog)
    inputs = _inputs(args)
    if not check_out(prog, args.out, overwrite=args.overwrite, marker=IMPORT_MARKER, inputs=inputs):
        return 2
    imported = _imported(args)
    block = imported.block
    with atomic_directory(args.out, overwrite=args.overwrite, marker=IMPORT_MARKER, inputs=inputs) as tmp:
        write_block_files(block, tmp)
    controlled = _controlled(args)
    print("\n".join((f"{args.out}: the block of {args.source}", *imported.lines,
                     *_next_commands(args, controlled))))
    return 0
