"""``ba export FORMAT BLOCK --out TARGET``: a block (or the adjusted block of a report folder)
written in another program's format; argument parsing and printing only, the work is in
``ba.block.io`` (``orientations``, ``ply``, ``colmap``, ``sfm``).

Formats: ``metashape`` (the "Omega Phi Kappa" export, angles of ``--rotation`` from
``--zero`` in ``--unit``), ``pix4d`` (``*_calibrated_external_camera_parameters.txt``),
``ply`` (the points with known coordinates), ``colmap`` (a sparse model folder, ``.txt`` or
with ``--binary`` ``.bin``), ``bal`` (a problem file) and ``bundler`` (``bundle.out``, with
``--list`` its ``list.txt``). Each output is written whole or not at all; an existing file
is replaced only with ``--overwrite``, never one inside the block folder; a COLMAP folder is
replaced only with ``--overwrite`` and only if it is empty or ``ba export`` wrote it (its
``.ba-output``).

Exit status 0: written; 1: the block cannot be read or written in the format; 2: bad
arguments, or ``--out`` refused (nothing written).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ba.block.io.atomic import OutputMarker
from ba.cli.common import (
    ZERO_CHOICES,
    UsageError,
    add_format_command,
    add_unit_option,
    adjusted_block_folder,
    check_out,
    check_out_file,
    read_block_or_report,
)

if TYPE_CHECKING:
    from ba.block.model import Block

EXPORT_FORMATS = ("metashape", "pix4d", "ply", "colmap", "bal", "bundler")
#: the marker of a COLMAP model folder that ``ba export`` wrote (what ``--overwrite`` may replace)
EXPORT_MARKER = OutputMarker("ba export")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``export`` to ``subparsers``."""
    p = add_format_command(
        subparsers, "export", EXPORT_FORMATS, summary="write a block in another program's format",
        description=("Write the exterior orientations (metashape, pix4d), the object points (ply) or the whole block "
                     "(colmap: a model folder; bal, bundler: a problem file) of a block, or of the adjusted block of "
                     "a report folder, to TARGET, whole or not at all. Exit status 0: written; 1: the block cannot be "
                     "read or written so; 2: bad arguments or TARGET refused."))
    p.add_argument("block", metavar="BLOCK", help="the block folder, or a report folder of ba adjust")
    p.add_argument("--out", required=True, metavar="TARGET",
                   help="the file to write (colmap: the model folder); must not exist, unless --overwrite")
    p.add_argument("--overwrite", action="store_true", help="replace TARGET if it exists")
    p.add_argument("--rotation", default="omega-phi-kappa", metavar="SEQUENCE",
                   help="metashape: the sequence of the angles (default omega-phi-kappa)")
    p.add_argument("--zero", choices=ZERO_CHOICES, default="aerial", help="metashape: their zero attitude (default aerial)")
    add_unit_option(p, "metashape's angles")
    p.add_argument("--binary", action="store_true", help="colmap: the .bin files (default: .txt)")
    p.add_argument("--list", metavar="LIST", help="bundler: also write the image names to LIST (list.txt)")
    return p


def _outputs_usable(args: argparse.Namespace, prog: str) -> bool:
    """The options that belong to another format refused, and every output checked before
    any reading; False (one line printed) where one is refused."""
    for option, value, fmt in (("--binary", args.binary, "colmap"), ("--list", args.list, "bundler")):
        if value and args.format != fmt:
            raise UsageError(f"{prog}: {option} is an option of {fmt}, not of {args.format}")
    if args.format == "colmap":
        return check_out(prog, args.out, overwrite=args.overwrite, marker=EXPORT_MARKER, inputs=(args.block,))
    if args.list is not None and Path(args.list).resolve() == Path(args.out).resolve():
        raise UsageError(f"{prog}: --list {args.list}: is the --out file; the image names go to a file of their own")
    files = [("--out", args.out)] + ([("--list", args.list)] if args.list is not None else [])
    return all(check_out_file(prog, path, overwrite=args.overwrite, inputs=(args.block,), option=option)
               for option, path in files)


def _write_scene(block: Block, args: argparse.Namespace) -> str:
    """Write ``block`` as a COLMAP, BAL or Bundler scene; the line that says what was written."""
    from ba.block.io import write_bal_block, write_bundler_block, write_colmap
    from ba.block.io.atomic import atomic_directory

    if args.format == "colmap":
        with atomic_directory(args.out, overwrite=args.overwrite, marker=EXPORT_MARKER, inputs=(args.block,)) as tmp:
            write_colmap(block, tmp, binary=args.binary)
        form = "binary (.bin)" if args.binary else "text (.txt)"
        return f"{args.out}: a COLMAP model, {form}: {len(block.cameras)} camera(s), {len(block.images)} image(s), " \
               f"{len(block.points)} points"
    if args.format == "bal":
        write_bal_block(block, args.out)
    else:
        write_bundler_block(block, args.out, args.list)
    names = f"; image names in {args.list}" if args.list else ""
    return f"{args.out}: a {'BAL' if args.format == 'bal' else 'Bundler'} problem of {len(block.images)} camera(s), " \
           f"{len(block.points)} points, {len(block.observations)} observations{names}"


def _write_orientations(block: Block, args: argparse.Namespace) -> str:
    from ba.block.io.orientations import orientations_from_block, write_metashape_orientations, write_pix4d_orientations
    from ba.block.io.ply import write_points_ply

    if args.format == "ply":
        import numpy as np

        xyz, rgb = block.points.coordinates, block.points.colour_rgb
        known = np.all(np.isfinite(xyz), axis=1)
        write_points_ply(args.out, xyz[known], None if rgb is None else rgb[known],
                         comment=f"ba export of {args.block}: {int(known.sum())} points, frame {block.object_frame}")
        coloured = " with their colours" if rgb is not None else ""
        return f"{args.out}: {int(known.sum())} of {len(xyz)} points (those with coordinates){coloured}"
    eo, left_out = orientations_from_block(block)
    if args.format == "metashape":
        write_metashape_orientations(eo, args.out, rotation=args.rotation, unit=args.unit, zero=args.zero)
    else:
        write_pix4d_orientations(eo, args.out)
    more = f"; left out, without an orientation: {', '.join(left_out[:8])}" if left_out else ""
    return f"{args.out}: the orientations of {len(eo.image_names)} image(s), centres in {eo.crs}{more}"


def run(args: argparse.Namespace) -> int:
    """Run ``ba export``; the exit status of the module docstring."""
    from ba.block.io.atomic import OutputLocationError
    from ba.errors import BaError

    prog = "ba export"
    if not _outputs_usable(args, prog):
        return 2
    block = read_block_or_report(adjusted_block_folder(args.block), prog)
    if block is None:
        return 1
    write = _write_scene if args.format in ("colmap", "bal", "bundler") else _write_orientations
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            line = write(block, args)
    except OutputLocationError:  # filled by someone else meanwhile: ba.cli.main's exit status 2
        raise
    except BaError as exc:
        print(f"error: {prog}: {exc}", file=sys.stderr)
        return 1
    print(line)
    for warning in caught:
        print(f"warning: {warning.message}", file=sys.stderr)
    return 0
