"""``ba adjust BLOCK --out DIR``: argument parsing and printing only; the work is in
``ba.adjustment`` (the adjustment, ``AdjustOptions``) and ``ba.report`` (the report folder).

``add_parser(subparsers)`` adds the ``adjust`` subcommand to ``ba``'s parser, ``run(args)``
runs it. Exit status:

* 0: the adjustment converged; the report is written;
* 1: the block cannot be read (each problem printed as ``FILE:LINE: column COLUMN: ...``)
  or cannot be adjusted as it stands (``AdjustmentError``: no datum, an image with too few
  points, a point with one ray, images that cannot be initialised), in one message; nothing
  is written;
* 2: bad input on the command line (one line), or an output folder that cannot be used
  (``ba.block.io.atomic.check_output_location``: empty, the block's own folder, inside it or
  around it, a file, not empty without ``--overwrite``, not empty and not a report folder of
  ``ba adjust`` even with it, under a file, not writable, no space), checked before the block
  is read; nothing is written, and nothing is solved;
* 3: the adjustment ran but did not converge (a rank defect, e.g. images at the singularity
  of the chosen parameterisation, or the iteration limit): the report is written all the
  same, with ``converged`` false and the reason, so that the cause can be read there.

A write that fails midway (disk full) exits 1 with one line, SIGINT 130 and SIGTERM 143
(``ba.cli.main``); none of them leaves a temporary folder or a half-written report, and a
report folder replaced with ``--overwrite`` is back as it was unless the new one is complete.

Unless ``--quiet``, one line on stderr as each phase starts: reading the block, the
adjustment (checks, start values, then one line per iteration), writing the report.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from ba.block.io.atomic import OutputLocationError
from ba.cli.common import (
    ZERO_CHOICES,
    add_unit_option,
    check_out,
    option_error,
    option_names,
    out_error_line,
    positive_float,
    read_block_or_report,
    whole_number,
)

if TYPE_CHECKING:
    from ba.adjustment import AdjustOptions

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_NOT_CONVERGED = 0, 1, 2, 3


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``adjust`` to ``subparsers``; the defaults are ``AdjustOptions()``'s."""
    from ba.adjustment import AdjustOptions

    p = subparsers.add_parser(
        "adjust",
        help="bundle block adjustment of a block folder, with a report",
        description=("Adjust a block (ba.adjust) and write the report folder DIR whole or not at all: report.txt, "
                     "report.json, images.csv, points.csv, residuals.csv and block/ (the adjusted block, adjustable "
                     "again). Exit status 0: converged; 1: the block cannot be read or adjusted (nothing written); "
                     "2: bad arguments or DIR not usable (not empty without --overwrite; not a report folder of ba adjust; "
                     "the block's folder, in it or around it); 3: not converged (the report is written, with the reason)."),
    )
    p.add_argument("block", metavar="BLOCK", help="the block folder")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="report folder, outside BLOCK (must not exist or be empty, unless --overwrite)")
    defaults = AdjustOptions()
    _rotation_options(p, defaults)
    _solution_options(p, defaults)
    _calibration_options(p, defaults)
    _sensor_options(p.add_argument_group("IMU and GNSS (where the block has them)"), defaults)
    p.add_argument("--overwrite", action="store_true",
                   help="replace the report folder if it exists and is one (it holds .ba-output): the old one is "
                        "deleted only after the new one is complete")
    p.add_argument("--quiet", action="store_true", help="no phase lines or iteration log on stderr (warnings and errors only)")
    p.set_defaults(option_names=option_names(p))  # the option of each AdjustOptions field, for its messages
    return p


def _rotation_options(p: argparse.ArgumentParser, defaults: AdjustOptions) -> None:
    from ba.adjustment.options import ROTATION_CHOICES

    names = ", ".join(ROTATION_CHOICES)
    p.add_argument("--rotation", default=defaults.rotation, metavar="NAME",
                   help=f"the rotation unknowns: {names} (default {defaults.rotation})")
    p.add_argument("--zero", choices=ZERO_CHOICES, default=defaults.zero,
                   help="zero attitude of the parameterisation (default aerial; with manifold: of the reported angles)")
    add_unit_option(p, "the reported angles")
    p.add_argument("--report-rotation", default=defaults.report_rotation, metavar="NAME",
                   help="with --rotation manifold: the parameterisation of the reported angles (default: the block's)")


def _solution_options(p: argparse.ArgumentParser, defaults: AdjustOptions) -> None:
    from ba.adjustment.options import COVARIANCE_CHOICES, DATUM_CHOICES, ROBUST_CHOICES, SOLVER_CHOICES

    p.add_argument("--datum", choices=DATUM_CHOICES, default=defaults.datum,
                   help="control (control points, default), minimal (a free network, DBAT's 'depend' datum) or inner "
                        "(a free network with the inner constraints of the projection centres)")
    p.add_argument("--robust", choices=ROBUST_CHOICES, default=defaults.robust,
                   help=f"robust loss on the image observations (default {defaults.robust})")
    p.add_argument("--robust-threshold", type=positive_float, default=defaults.robust_threshold, metavar="K",
                   help=f"threshold of the robust loss in units of the observation's σ (default {defaults.robust_threshold:g})")
    p.add_argument("--snooping", action="store_true",
                   help="Baarda's data snooping: the mark of largest test value above its critical value removed and the "
                        "block readjusted, one at a time (report.json reliability.snooping, outliers.csv)")
    p.add_argument("--alpha", dest="alpha0", type=positive_float, default=defaults.alpha0, metavar="A",
                   help=f"the level of the tests of the observations (default {defaults.alpha0:g})")
    p.add_argument("--beta", dest="beta0", type=positive_float, default=defaults.beta0, metavar="B",
                   help=f"the power of their minimal detectable blunders (default {defaults.beta0:g})")
    p.add_argument("--no-robust-start", action="store_true",
                   help="least squares from the start: no Cauchy iterations when the first step finds gross marks, "
                        "and no mark rejected (the robust start is on by default; README, 'Checks before the solve')")
    p.add_argument("--max-iterations", type=whole_number, default=defaults.max_iterations, metavar="N",
                   help=f"default {defaults.max_iterations}")
    p.add_argument("--tolerance", type=positive_float, default=defaults.tolerance, metavar="X",
                   help="the convergence threshold: the iteration stops when a step changes χ² by less than X times "
                        f"the redundancy (default {defaults.tolerance:g})")
    p.add_argument("--solver", choices=SOLVER_CHOICES, default=defaults.solver,
                   help="bulk (the observations linearised over arrays, the points eliminated by a Schur complement; "
                        "default) or gtsam (gtsam's linearisation and elimination of the same factor graph, the "
                        "reference)")
    p.add_argument("--covariance", choices=COVARIANCE_CHOICES, default=defaults.covariance,
                   help="what is computed and written: points (the σ and correlations of every image, extra unknown "
                        "and point; default), full (that, and the joint covariance of the images and extra unknowns "
                        "kept), images (no points) or none")


def _calibration_options(p: argparse.ArgumentParser, defaults: AdjustOptions) -> None:
    from ba.adjustment.options import CAMERA_MODEL_CHOICES

    p.add_argument("--calibrate", default=None, metavar="none|all|NAME,...",
                   help="self-calibration: the interior orientation parameters estimated for every camera (c, x0, y0, "
                        "k1, k2, k3, p1, p2, as, sk; for cameras in the OpenCV form f, fx, fy, cx, cy, k1 ... k6, p1, p2 "
                        "of their models; default: the block's [calibration] estimate)")
    p.add_argument("--camera-model", choices=CAMERA_MODEL_CHOICES, default=defaults.camera_model,
                   help="the form of the self-calibration: photogrammetric (a correction of the measured coordinates, "
                        "DBAT's; default) or opencv (gtsam's Cal3DS2: k1, k2, p1, p2 on the ideal projection)")


def _sensor_options(s: argparse._ArgumentGroup, defaults: AdjustOptions) -> None:
    from ba.adjustment.options import MOUNTING_CHOICES, STRIP_CHOICES

    s.add_argument("--no-imu", action="store_true", help="leave the IMU attitudes out")
    s.add_argument("--no-gnss", action="store_true", help="leave the GNSS positions out")
    s.add_argument("--boresight", choices=MOUNTING_CHOICES, default=defaults.boresight,
                   help="the boresight unknowns: as the mounting table says (default), all free, or all fixed")
    s.add_argument("--lever-arm", choices=MOUNTING_CHOICES, default=defaults.lever_arm,
                   help="the lever arm unknowns: as the mounting table says (default), all free, or all fixed")
    s.add_argument("--strip-unknowns", choices=STRIP_CHOICES, default=defaults.strip_unknowns,
                   help="GNSS unknowns per strip (default: the block's [gnss] strip_unknowns)")
    s.add_argument("--boresight-rotation", default=defaults.boresight_rotation, metavar="SEQUENCE",
                   help="the sequence of the reported boresight angles (default: the mounting table's, omega-phi-kappa)")
    s.add_argument("--direct", action="store_true",
                   help="direct georeferencing: orientations from GNSS and IMU with the calibrated boresight and "
                        "lever arm alone, points by forward intersection, every surveyed point a check point")


def _options(args: argparse.Namespace) -> AdjustOptions:
    """The ``AdjustOptions`` of ``args``; ValueError names the option of a refused value."""
    from ba.adjustment import AdjustOptions

    try:
        return AdjustOptions(rotation=args.rotation, zero=args.zero, unit=args.unit, report_rotation=args.report_rotation,
                             datum=args.datum, robust=args.robust, robust_threshold=args.robust_threshold,
                             max_iterations=args.max_iterations, tolerance=args.tolerance, solver=args.solver,
                             covariance=args.covariance, progress=not args.quiet, imu=not args.no_imu,
                             gnss=not args.no_gnss, boresight=args.boresight, lever_arm=args.lever_arm,
                             strip_unknowns=args.strip_unknowns, boresight_rotation=args.boresight_rotation,
                             calibrate=args.calibrate, camera_model=args.camera_model,
                             robust_start=not args.no_robust_start, snooping=args.snooping, alpha0=args.alpha0,
                             beta0=args.beta0)
    except ValueError as exc:
        raise ValueError(option_error(exc, args.option_names)) from None


def _checked_options(args: argparse.Namespace, prog: str) -> AdjustOptions | None:
    """The options of ``args``, with the output folder checked before any work; None (and one
    line on stderr) if an argument or the output folder is refused."""
    from ba.report.files import REPORT_MARKER

    try:
        options = _options(args)
    except ValueError as exc:
        print(f"error: {prog}: {exc}", file=sys.stderr)
        return None
    if not check_out(prog, args.out, overwrite=args.overwrite, marker=REPORT_MARKER, inputs=(args.block,)):
        return None
    return options


def _phase(args: argparse.Namespace, text: str) -> None:
    if not args.quiet:  # one write: an interrupt cannot leave the line open
        sys.stderr.write(text + "\n")
        sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    """Run ``ba adjust``; the exit status of the module docstring."""
    from ba.adjustment import AdjustmentError, adjust
    from ba.block import BlockError
    from ba.report import report_content, summary_text, write_report

    prog = "ba adjust"
    options = _checked_options(args, prog)
    if options is None:
        return EXIT_USAGE
    _phase(args, f"reading the block {args.block}")
    block = read_block_or_report(args.block, prog)
    if block is None:
        return EXIT_FAILED
    try:  # the options that depend on the block's cameras (--calibrate names either form's parameters)
        options.estimated_calibration(block)
        options.estimated_opencv_calibration(block)
    except ValueError as exc:
        print(f"error: {prog}: {option_error(exc, args.option_names)}", file=sys.stderr)
        return EXIT_USAGE

    _phase(args, f"adjusting {args.block}: {len(block.images)} images, {len(block.points)} points, "
                 f"{len(block.observations)} image observations (checks, start values, iterations, covariances)")
    try:
        if args.direct:
            from ba.adjustment.direct import direct_georeferencing

            result = direct_georeferencing(block, options)
        else:
            result = adjust(block, options)
    except (AdjustmentError, BlockError) as exc:  # what the checks before the solve refuse, by id
        print(f"error: {prog}: {args.block} cannot be adjusted: {exc}", file=sys.stderr)
        return EXIT_FAILED

    _phase(args, f"writing the report {args.out}")
    content = report_content(result, source=args.block)  # built once: for report.json and the summary
    try:
        out = write_report(result, args.out, overwrite=args.overwrite, source=args.block, report=content)
    except OutputLocationError as exc:  # the folder was filled or removed while the adjustment ran
        print(out_error_line(prog, exc), file=sys.stderr)
        return EXIT_USAGE
    print(summary_text(content, out))
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED

