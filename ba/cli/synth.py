"""``ba synth aerial|oblique|terrestrial``: argument parsing and printing only; the work is in
``ba.studies.synth``.

``add_parser(subparsers)`` adds the ``synth`` subcommand to ``ba``'s parser, ``run(args)``
runs it. Bad input exits with status 2 and one line on stderr: argparse's own errors through
the parser class of ``ba.cli.common``, the specs' ``ValueError`` here, with the field name of
the spec replaced by the option that sets it.

Every layout stores the rotations as omega-phi-kappa (aerial zero) in deg unless
``--rotation``, ``--zero`` and ``--unit`` say otherwise (the seed's kappa-phi-omega in gon for
the oblique block is ``--rotation kappa-phi-omega --unit gon``).

The options of several numbers (``--boresight-deg``, ``--lever-arm-m``, ``--headings-gon``,
...) take them as one argument ``A,B,C`` or as several ``A B C``; a negative value works after
its option (``--boresight-deg -0.1,0.2,0.3``). The IMU options need ``--imu``, the GNSS
options ``--gnss``: given without them they are refused (status 2), not ignored.
``--preset calibration`` starts the aerial geometry from ``AerialSpec.calibration_flight()``;
the geometry options given override it.

``ba synth oblique`` makes the oblique aerial block of ``ObliqueSpec`` (seed 001's figs. 5
and 6). ``ba synth terrestrial --layout calibration`` makes the camera calibration of
``TerrestrialSpec`` (a 3-D target field, convergent views with rolls, the distorted
``calibration_camera()``; the observed block with the nominal camera and ``[calibration]
estimate``), ``--parallel`` its degenerate variant (every image with the same attitude). The
camera's distortion is set by ``--distortion K1,K2,K3,P1,P2`` (mm^-2, mm^-4, mm^-6, mm^-1,
mm^-1) and ``--affinity AS,SK`` on every action (default: the action's camera, undistorted
but for the calibration layout's); the calibration's parameters by ``--calibrate c,x0,...``
(short names, ``all`` or ``none``), its start by ``--lens-mm``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Callable
from typing import Any

from ba.block.io.atomic import OutputLocationError
from ba.block.model import CALIBRATION_PARAMETERS
from ba.cli.common import (
    Formatter,
    NumberList,
    ParameterNames,
    check_out,
    finite_float,
    option_actions,
    option_error,
    option_names,
    out_error_line,
    whole_number,
)
from ba.cli.synth_options import (
    CAMERA,
    GEOMETRY,
    NEEDS,
    NOISE,
    Group,
    attitude_options,
    camera_options,
    camera_text,
    head_options,
    noise_options,
    numbers_text,
    output_options,
    sensor_options,
)
from ba.conventions import rotation as rot
from ba.geometry.camera import InteriorOrientation
from ba.geometry.camera_override import override_camera
from ba.studies import synth
from ba.studies.synth.writing import SYNTH_MARKER

_NOT_RECORDED = {"out", "overwrite", "help", "synth_parser", "command", "synth_action"}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``synth`` with the actions ``aerial``, ``oblique`` and ``terrestrial`` to ``subparsers``."""
    p = subparsers.add_parser(
        "synth",
        help="synthetic aerial, oblique and terrestrial blocks with their truth",
        description=("Make a synthetic block: the observed block (noisy image coordinates, surveyed control and "
                     "check points, perturbed approximations) and beside it truth/ with the true values, "
                     "spec.json (provenance) and README.md."),
    )
    actions = p.add_subparsers(dest="synth_action", required=True, metavar="aerial|oblique|terrestrial",
                                parser_class=type(p))

    a = actions.add_parser("aerial", help="strips over flat or undulating terrain", formatter_class=Formatter,
                           description="An aerial block: parallel strips along Y flown alternately north (κ ≈ 0) "
                                       "and south (κ ≈ 200 gon), optional cross strips along X.")
    head_options(a)
    _aerial_geometry(a.add_argument_group("geometry (AerialSpec)"))
    _layout_options(a, "aerial", synth.aerial_camera())

    o = actions.add_parser("oblique", help="oblique strips of tilted images over a common area (seed 001, figs. 5, 6)",
                           formatter_class=Formatter,
                           description="An oblique aerial block: one strip per heading κ, every image with the "
                                       "nominal attitude M = R1(ω) R2(φ) R3(κ) (kappa-phi-omega; by default φ = 33 gon "
                                       "in climb and ω = 50 gon out of the side, headings 0 and 250 gon), the strips "
                                       "looking at a common area around X = Y = 0. Stored, as every synthetic block, "
                                       "as omega-phi-kappa in deg unless --rotation and --unit say otherwise (the "
                                       "seed's: --rotation kappa-phi-omega --unit gon).")
    head_options(o)
    _oblique_geometry(o.add_argument_group("geometry (ObliqueSpec)"))
    _layout_options(o, "oblique", synth.oblique_camera())

    t = actions.add_parser("terrestrial", help="a facade with parallel and convergent views, a ring of level views, or "
                                               "a camera calibration",
                           formatter_class=Formatter,
                           description="A terrestrial block: a facade (level views normal to a wall and turned "
                                       "left and right), a ring of level views around a column at all azimuths, or "
                                       "a camera calibration (a 3-D target field, convergent views with rolls, a "
                                       "distorted camera; the observed block with the nominal camera and "
                                       "[calibration] estimate).")
    head_options(t)
    _terrestrial_geometry(t.add_argument_group("geometry (TerrestrialSpec; defaults by layout: facade / ring / "
                                               "calibration)"))
    _calibration_options(t.add_argument_group("camera calibration (--layout calibration only)"))
    _layout_options(t, "terrestrial", synth.close_range_camera(),
                    "; calibration layout: " + camera_text(synth.calibration_camera()))
    return p


def _layout_options(p: argparse.ArgumentParser, kind: str, camera: InteriorOrientation, note: str = "") -> None:
    """The option groups every layout has, after its geometry."""
    camera_options(p, camera, note)
    noise_options(p, kind)
    sensor_options(p, kind)
    output_options(p)
    p.set_defaults(synth_parser=p)


def _aerial_geometry(g: Group) -> None:
    g.add_argument("--preset", choices=("calibration",),
                   help="start from a preset geometry, which the options below override: calibration = "
                        "AerialSpec.calibration_flight(), a boresight calibration flight (4 strips x 10 images "
                        "flown north and south, 2 cross strips east and west, 60 %% / 60 %% overlap, corner "
                        "control, 4 check points, flying height 600 m)")
    g.add_argument("--strips", dest=GEOMETRY + "strips", type=whole_number, metavar="N", help="number of strips (default 3)")
    g.add_argument("--images-per-strip", dest=GEOMETRY + "images_per_strip", type=whole_number, metavar="N", help="default 8")
    g.add_argument("--tie-points", dest=GEOMETRY + "tie_points", type=whole_number, metavar="N", help="default 2000")
    g.add_argument("--forward-overlap", dest=GEOMETRY + "forward_overlap", type=finite_float, metavar="P", help="default 0.6")
    g.add_argument("--side-overlap", dest=GEOMETRY + "side_overlap", type=finite_float, metavar="Q", help="default 0.3")
    h = g.add_mutually_exclusive_group()
    h.add_argument("--flying-height", dest=GEOMETRY + "flying_height_m", type=finite_float, metavar="M",
                   help="height above the mean terrain, m")
    h.add_argument("--gsd", dest=GEOMETRY + "gsd_m", type=finite_float, metavar="M",
                   help="ground sample distance at the mean terrain, m (default 0.10)")
    g.add_argument("--terrain", dest=GEOMETRY + "terrain", choices=("flat", "undulating"), help="default flat")
    g.add_argument("--terrain-height", dest=GEOMETRY + "terrain_height_m", type=finite_float, metavar="M",
                   help="mean terrain height, m (default 250)")
    g.add_argument("--relief", dest=GEOMETRY + "relief_m", type=finite_float, metavar="M",
                   help="amplitude of the undulating terrain, m (default 5 %% of the flying height)")
    g.add_argument("--cross-strips", dest=GEOMETRY + "cross_strips", type=whole_number, metavar="N", help="default 0")
    g.add_argument("--control", dest=GEOMETRY + "control", metavar="LAYOUT",
                   help="corners, perimeter (= every-nth:2) or every-nth:N bases along the perimeter (default perimeter)")
    g.add_argument("--check-points", dest=GEOMETRY + "check_points", type=whole_number, metavar="N", help="default 5")
    attitude_options(g, "default 0.9 0.9 1.8 = 1, 1, 2 gon", "default 5 5 3")


def _oblique_geometry(g: Group) -> None:
    d = synth.ObliqueSpec()
    g.add_argument("--headings-gon", dest=GEOMETRY + "headings_gon", action=NumberList, metavar="K1,K2,...",
                   help="κ of each strip, gon; the flight direction is (cos κ, sin κ): 0 west-east, 100 south-north "
                        f"(default {','.join(f'{v:g}' for v in d.headings_gon)})")
    g.add_argument("--phi-gon", dest=GEOMETRY + "phi_gon", type=finite_float, metavar="PHI",
                   help=f"φ of every image, gon: the climb (default {d.phi_gon:g})")
    g.add_argument("--omega-gon", dest=GEOMETRY + "omega_gon", type=finite_float, metavar="OMEGA",
                   help=f"ω of every image, gon: the tilt out of the side (default {d.omega_gon:g})")
    g.add_argument("--images-per-strip", dest=GEOMETRY + "images_per_strip", type=whole_number, metavar="N",
                   help=f"default {d.images_per_strip}")
    g.add_argument("--forward-overlap", dest=GEOMETRY + "forward_overlap", type=finite_float, metavar="P",
                   help="of the footprint's chord along the flight through the principal point "
                        f"(default {d.forward_overlap:g})")
    g.add_argument("--flying-height", dest=GEOMETRY + "flying_height_m", type=finite_float, metavar="M",
                   help=f"height above the mean terrain, m (default {d.flying_height_m:g})")
    g.add_argument("--terrain", dest=GEOMETRY + "terrain", choices=("flat", "undulating"), help="default flat")
    g.add_argument("--terrain-height", dest=GEOMETRY + "terrain_height_m", type=finite_float, metavar="M",
                   help=f"mean terrain height, m (default {d.terrain_height_m:g})")
    g.add_argument("--relief", dest=GEOMETRY + "relief_m", type=finite_float, metavar="M",
                   help="amplitude of the undulating terrain, m (default 2 %% of the flying height)")
    g.add_argument("--control-points", dest=GEOMETRY + "control_points", type=whole_number, metavar="N",
                   help=f"on the ground seen by 2 images of every strip (default {d.control_points})")
    g.add_argument("--check-points", dest=GEOMETRY + "check_points", type=whole_number, metavar="N",
                   help=f"default {d.check_points}")
    g.add_argument("--tie-points", dest=GEOMETRY + "tie_points", type=whole_number, metavar="N",
                   help=f"default {d.tie_points}")
    attitude_options(g, "default " + " ".join(f"{v:g}" for v in d.attitude_sigma_deg),
                      "default " + " ".join(f"{v:g}" for v in d.position_sigma_m))


def _terrestrial_geometry(g: Group) -> None:
    g.add_argument("--layout", dest=GEOMETRY + "layout", choices=synth.TERRESTRIAL_LAYOUTS, help="default facade")
    g.add_argument("--stations", dest=GEOMETRY + "stations", type=whole_number, metavar="N",
                   help="5 / 16 / 5 per height")
    g.add_argument("--distance", dest=GEOMETRY + "distance_m", type=finite_float, metavar="M",
                   help="from the wall / from the axis / the arc's radius about the field's centre, m (10 / 8 / 4)")
    g.add_argument("--width", dest=GEOMETRY + "width_m", type=finite_float, metavar="M",
                   help="wall width / column diameter / wall width, m (20 / 4 / 6)")
    g.add_argument("--height", dest=GEOMETRY + "height_m", type=finite_float, metavar="M", help="object height, m (6 / 4 / 4)")
    g.add_argument("--relief", dest=GEOMETRY + "relief_m", type=finite_float, metavar="M",
                   help="bumps / flutes / the longest rods, m (0.2 / 0.03 / 1)")
    g.add_argument("--camera-height", dest=GEOMETRY + "camera_height_m", type=finite_float, metavar="M",
                   help="facade, ring: Z of the stations, m (1.6 / 2)")
    g.add_argument("--convergence-deg", dest=GEOMETRY + "convergence_deg", type=finite_float, metavar="DEG",
                   help="facade: the turn of the convergent views left and right, 0: parallel views only (20); "
                        "calibration: the view azimuths of the arc's ends (35)")
    g.add_argument("--control-points", dest=GEOMETRY + "control_points", type=whole_number, metavar="N", help="6 / 8 / 6")
    g.add_argument("--check-points", dest=GEOMETRY + "check_points", type=whole_number, metavar="N", help="default 4")
    g.add_argument("--tie-points", dest=GEOMETRY + "tie_points", type=whole_number, metavar="N",
                   help="1000 / 1000 / 250")
    g.add_argument("--incidence-max-deg", dest=GEOMETRY + "incidence_max_deg", type=finite_float, metavar="DEG",
                   help="largest angle of a ray with the surface normal (default 70)")
    attitude_options(g, "facade 1 1 1, ring 0 0 0: exactly level, calibration 0.5 0.5 0.5 (parallel 0 0 0)",
                      "facade 0.1 0.1 0.05, ring 0.05 0.05 0.02, calibration 0.05 0.05 0.05")


def _calibration_options(c: Group) -> None:
    c.add_argument("--parallel", dest=GEOMETRY + "parallel", action="store_true", default=None,
                   help="the degenerate variant: every image with the same attitude, the level view along +Y normal "
                        "to the wall, no roll (one image per station)")
    c.add_argument("--heights", dest=GEOMETRY + "heights_m", action=NumberList, metavar="Z1,Z2,...",
                   help="Z of the arc's levels, m (default the field's centre ± 0.3 distance: 0.8,3.2)")
    c.add_argument("--rolls-deg", dest=GEOMETRY + "rolls_deg", action=NumberList, metavar="K1,K2,...",
                   help="the rolls κ about the viewing axis of the images of every station, deg (default 0,90,270)")
    c.add_argument("--lens-mm", dest=GEOMETRY + "lens_mm", type=finite_float, metavar="F",
                   help="the lens's nominal focal length: the observed block's c, the calibration's start "
                        "(default the true c rounded to a whole mm: 24)")
    c.add_argument("--calibrate", dest=GEOMETRY + "calibrate", action=ParameterNames, metavar="P1,P2,...",
                   help="the parameters the observed block estimates ([calibration] estimate): "
                        f"{', '.join(CALIBRATION_PARAMETERS)}, all or none "
                        f"(default {','.join(synth.CALIBRATION_ESTIMATE)})")



# --------------------------------------------------------------------------------------


def _values(args: argparse.Namespace, prefix: str) -> dict[str, Any]:
    return {k[len(prefix):]: v for k, v in vars(args).items() if k.startswith(prefix) and v is not None}


def _camera(args: argparse.Namespace, default: InteriorOrientation, names: dict[str, str]) -> InteriorOrientation | None:
    """The camera of the camera options on top of ``default``; None if none is given."""
    given: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in _values(args, CAMERA).items()}
    if not given:
        return None
    try:
        camera = override_camera(default, principal_distance_mm=given.get("principal_distance_mm"),
                                 principal_point_mm=given.get("principal_point_mm"),
                                 image_size_px=given.get("image_size_px"), pixel_size_mm=given.get("pixel_size_mm"),
                                 distortion=given.get("distortion"), affinity=given.get("affinity"))
    except ValueError as exc:
        raise ValueError(option_error(exc, names, CAMERA)) from None
    synth.check_distortion(names[CAMERA + "distortion"], camera)
    return camera


def _text(v: object) -> str:
    if isinstance(v, float):
        t = repr(v)
        return t[:-2] if t.endswith(".0") else t
    return str(v)


def command_line(args: argparse.Namespace) -> str:
    """The canonical command of ``args``: ``ba synth ACTION --out DIR --seed N`` and every
    option whose value is not its default, in the order of the help."""
    parser = args.synth_parser
    parts = ["ba", "synth", args.synth_action, "--out", args.out, "--seed", str(args.seed)]
    for action in option_actions(parser):
        if action.dest in _NOT_RECORDED or action.dest == "seed":
            continue
        value = getattr(args, action.dest, None)
        if value is None or value == action.default:
            continue
        if isinstance(value, tuple):  # numbers in one argument, A,B,C
            text = ",".join(_text(v) for v in value) or "none"  # () of --calibrate none
            # glued to the option where it starts with "-", as every version of ba reads it
            parts += [f"{action.option_strings[0]}={text}"] if text.startswith("-") else [action.option_strings[0], text]
            continue
        parts.append(action.option_strings[0])
        if action.nargs == 0:  # a switch (--imu, --overwrite)
            continue
        parts += [_text(v) for v in value] if isinstance(value, list) else [_text(value)]
    return shlex.join(parts)


#: per action: the default camera, the spec class and the generator
_ACTIONS: dict[str, tuple[Callable[[], InteriorOrientation], Callable[..., Any], Callable[..., synth.SyntheticBlock]]] = {
    "aerial": (synth.aerial_camera, synth.AerialSpec, synth.generate_aerial),
    "oblique": (synth.oblique_camera, synth.ObliqueSpec, synth.generate_oblique),
    "terrestrial": (synth.close_range_camera, synth.TerrestrialSpec, synth.generate_terrestrial),
}


def _specs(args: argparse.Namespace, names: dict[str, str]) -> tuple[Any, synth.NoiseSpec]:
    """The geometry spec and the ``NoiseSpec`` of ``args``; ValueError names the option."""
    default_camera, make, _ = _ACTIONS[args.synth_action]
    geometry = _values(args, GEOMETRY)
    if args.synth_action == "terrestrial":  # the default camera of the layout
        default = synth.terrestrial_camera(geometry.get("layout", "facade"))
    else:
        default = default_camera()
    camera = _camera(args, default, names)
    if getattr(args, "preset", None) == "calibration":
        make = synth.AerialSpec.calibration_flight
    if camera is not None:
        geometry["camera"] = camera
    try:
        spec = make(**geometry)
    except ValueError as exc:
        raise ValueError(option_error(exc, names, GEOMETRY)) from None
    noise_values = _values(args, NOISE)
    for switch, fields in NEEDS.items():
        given = [f for f in fields if f in noise_values]
        if given and not noise_values.get(switch):
            raise ValueError(f"{names[NOISE + given[0]]}: needs {names[NOISE + switch]}")
    try:
        noise = synth.NoiseSpec(**noise_values)
    except ValueError as exc:
        raise ValueError(option_error(exc, names, NOISE)) from None
    return spec, noise


def run(args: argparse.Namespace) -> int:
    """Run ``ba synth aerial|oblique|terrestrial``; 0 on success, 2 (one line on stderr) on bad input."""
    names = option_names(args.synth_parser)
    prog = f"ba synth {args.synth_action}"
    if not check_out(prog, args.out, overwrite=args.overwrite, marker=SYNTH_MARKER):  # before any work
        return 2
    try:
        spec, noise = _specs(args, names)
        try:
            par = rot.parameterisation(args.rotation, zero=args.zero)
        except ValueError as exc:
            raise ValueError(f"--rotation: {exc}") from None
        t0 = time.perf_counter()
        try:
            generate = _ACTIONS[args.synth_action][2]
            result = generate(spec, noise, seed=args.seed, rotation=par, angle_unit=args.unit)
        except ValueError as exc:
            text = str(exc)
            raise ValueError("--" + text if text.startswith("rotation:") else text) from None
        t1 = time.perf_counter()
        synth.write_synthetic(result, args.out, overwrite=args.overwrite, command=command_line(args))
        t2 = time.perf_counter()
    except ValueError as exc:
        print(f"error: {prog}: {exc}", file=sys.stderr)
        return 2
    except OutputLocationError as exc:  # the folder was filled while the block was generated
        print(out_error_line(prog, exc), file=sys.stderr)
        return 2
    print(summary(result, args.out, t1 - t0, t2 - t1))
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    return 0


# --------------------------------------------------------------------------------------


def _head_line(result: synth.SyntheticBlock, c: dict[str, Any]) -> str:
    """What the block is: its kind, images and the geometry that made them (``c``: its
    ``summary()``)."""
    s = result.spec
    d = result.derived
    if isinstance(s, synth.AerialSpec):
        return (f"synthetic aerial block: {c['images']} images ({s.strips} strips x {s.images_per_strip}"
                + (f", {s.cross_strips} cross strips" if s.cross_strips else "") + f"), GSD {d['gsd_m']:.4g} m, "
                f"flying height {d['height_above_ground_m']:.6g} m, base {d['base_m']:.6g} m, "
                f"strip spacing {d['strip_spacing_m']:.6g} m")
    if isinstance(s, synth.ObliqueSpec):
        return (f"synthetic oblique aerial block: {c['images']} images ({s.strips} strips x {s.images_per_strip}, "
                f"κ {numbers_text(s.headings_gon)} gon, φ {s.phi_gon:g}, ω {s.omega_gon:g} gon), flying height "
                f"{d['height_above_ground_m']:.6g} m, principal ray {d['off_nadir_deg']:.4g}° off the nadir, base "
                f"{d['base_m']:.6g} m, GSD at the principal point {d['gsd_m']:.4g} m")
    if s.layout != "calibration":
        return f"synthetic terrestrial block ({s.layout}): {c['images']} images at {s.stations} stations"
    heights, rolls = s.heights_m or (), s.rolls_deg or ()
    stations = (s.stations or 0) * len(heights)
    true_c = s.camera.principal_distance_mm if s.camera is not None else float("nan")
    obs_cam = result.observed.interior_orientation("cam", needed_by="the synthetic summary")
    return (f"synthetic terrestrial camera calibration ({d['views']}): {c['images']} images at {stations} stations "
            f"({s.stations} x {len(heights)} heights, rolls {numbers_text(rolls)} deg); true camera c "
            f"{true_c:g} mm, distortion up to {d['distortion_px']['edge_max']:.1f} px on "
            f"the format's edge; observed camera c {obs_cam.principal_distance_mm:g} mm, estimate "
            f"{','.join(result.observed.calibration) or 'none'}")


def summary(result: synth.SyntheticBlock, out: str, t_generate: float, t_write: float) -> str:
    """A few lines: the block, its points and rays, its sensors, where it is written and how fast."""
    c = result.summary()
    r, q = c["rays_per_point"], c["points_per_image"]
    nz = result.noise
    sensors = []
    if nz.imu:
        sensors.append(f"IMU σ {numbers_text(nz.imu_sigma_deg)} deg, true boresight {numbers_text(nz.boresight_deg)} deg")
    if nz.gnss:
        sensors.append(f"GNSS σ {numbers_text(nz.gnss_sigma_m)} m, true lever arm {numbers_text(nz.lever_arm_m)} m, "
                       f"strip model {nz.strip_model}")
    return "\n".join([
        _head_line(result, c),
        f"  points: {c['tie_points']} tie, {c['control_points']} control, {c['check_points']} check; "
        f"{c['observations']} image observations",
        f"  rays per point: min {r['min']}, mean {r['mean']:.2f}, max {r['max']}; "
        f"points per image: min {q['min']}, mean {q['mean']:.0f}, max {q['max']}",
        *([f"  sensors: {'; '.join(sensors)} (true values in truth/sensors.json)"] if sensors else []),
        f"  written to {out} (observed block, truth/, spec.json, README.md): generated in {t_generate:.2f} s, "
        f"written in {t_write:.2f} s",
    ])
