"""The ``README.md`` of a synthetic block folder: what it holds and how to rebuild it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ba import __version__
from ba.geometry.camera import InteriorOrientation
from ba.studies.synth.aerial_spec import AerialSpec
from ba.studies.synth.cameras import distortion_px, is_distorted
from ba.studies.synth.oblique_spec import ObliqueSpec
from ba.studies.synth.result import SyntheticBlock
from ba.studies.synth.sensors import CAMERA_ID
from ba.studies.synth.terrestrial_spec import TerrestrialSpec
from ba.studies.synth.validation import present


def readme(result: SyntheticBlock, command: str | None) -> str:
    """The text of the folder's ``README.md``; ``command`` the command line that made it, if known."""
    s, b = result.spec, result.truth
    c = result.summary()
    cam = s.camera
    par = b.rotation
    title, geometry = _title_and_geometry(result)
    calibration = isinstance(s, TerrestrialSpec) and s.layout == "calibration"
    lines = [f"# {title}", "",
             f"Made by `ba synth` (ba {__version__}, numpy {np.__version__}; the random streams are numpy's PCG64 "
             "through `SeedSequence`, so a rebuild with the same numpy gives the same bytes)."]
    if command:
        lines += ["", "Rebuild it (add `--overwrite` to replace this folder):", "", "```console", f"$ {command}", "```"]
    lines += [
        "", "## Geometry", "",
        f"- {'True camera' if calibration else 'Camera'}: c = {cam.principal_distance_mm:g} mm, {cam.image_size_px[0]} x "
        f"{cam.image_size_px[1]} px of {cam.pixel_size_mm[0]:g} mm, principal point ({cam.principal_point_mm[0]:g}, "
        f"{cam.principal_point_mm[1]:g}) mm, {_distortion_text(cam)}.",
        *geometry,
        f"- {c['observations']} image observations; rays per point {c['rays_per_point']['min']} to "
        f"{c['rays_per_point']['max']} (mean {c['rays_per_point']['mean']}); points per image "
        f"{c['points_per_image']['min']} to {c['points_per_image']['max']}.",
        "", "## Files", "",
        *_file_lines(result, calibration),
        "", f"Rotations are stored as {par.name} with the {par.zero} zero, angles in "
        f"{b.file_format.angle_unit}; the object frame is a right-handed local frame in metres.",
    ]
    for note in result.notes:
        lines += ["", f"Note: {note}."]
    return "\n".join(lines) + "\n"


def _title_and_geometry(result: SyntheticBlock) -> tuple[str, list[str]]:
    s, c, d = result.spec, result.summary(), result.derived
    if isinstance(s, AerialSpec):
        return f"Synthetic aerial block (seed {result.seed})", _aerial_lines(s, c, d)
    if isinstance(s, ObliqueSpec):
        return f"Synthetic oblique aerial block (seed {result.seed})", _oblique_lines(s, c, d, result.strips)
    if s.layout == "calibration":
        title = f"Synthetic terrestrial camera calibration{', parallel (degenerate)' if s.parallel else ''} (seed {result.seed})"
        geometry = _calibration_lines(s, c, d)
    else:
        title = f"Synthetic terrestrial block, {s.layout} (seed {result.seed})"
        geometry = _facade_lines(s, c) if s.layout == "facade" else _ring_lines(s)
    return title, geometry + _terrestrial_point_lines(s, c)


def _file_lines(result: SyntheticBlock, calibration: bool) -> list[str]:
    """The "Files" section: the observed block and its errors, the truth, spec.json."""
    nz = result.noise
    nominal_c_mm = (result.observed.interior_orientation(CAMERA_ID, needed_by="the README").principal_distance_mm
                    if calibration else float("nan"))
    return [
        "- This folder: the **observed** block (`block.toml`, `cameras.csv`, `images.csv`, `points.csv`, "
        f"`observations.csv`): image coordinates with noise σ {nz.sigma_image_px:g} px; control coordinates surveyed "
        f"with σ {_fmt_triplet(present(nz.sigma_control_m, 'sigma_control_m'), 'm')} (X, Y, Z), check points with σ "
        f"{_fmt_triplet(present(nz.sigma_check_m, 'sigma_check_m'), 'm')}; approximate projection centres perturbed "
        f"by σ {nz.perturb_center_m:g} m, approximate attitudes by σ {nz.perturb_angle_deg:g}° per axis, approximate "
        f"tie coordinates by σ {nz.perturb_point_m:g} m. None of the approximations is the truth.",
        *_sensor_lines(result),
        *([f"- The observed block's camera is the nominal one a calibration starts from: c = "
           f"{nominal_c_mm:g} mm (the lens), principal point 0, no "
           "distortion; `block.toml` asks for the self-calibration of "
           + (", ".join(result.observed.calibration) if result.observed.calibration else "nothing")
           + " (`[calibration] estimate`)."] if calibration else []),
        "- `truth/`: the same block with the true values: "
        + ("the true camera (with its distortion), " if calibration else "")
        + "true exterior orientation, true coordinates, "
        "noise-free image coordinates, the same ids, roles and σ"
        + ("; the noise-free IMU attitudes and GNSS antenna positions, the true mounting (fixed), and "
           "`sensors.json` with the true boresight, lever arm and strip shifts and drifts." if result.sensors else "."),
        f"- `spec.json`: the geometry and noise specs, the seed ({result.seed}"
        + (f", noise seed {nz.seed}" if nz.seed is not None else "") + "), the random streams, derived values, the "
        + ("strips" if result.kind != "terrestrial" else "stations") + " and these counts.",
    ]


def _fmt_triplet(v: Sequence[float], unit: str) -> str:
    v = tuple(v)
    return f"{v[0]:g} {unit}" if len(set(v)) == 1 else "(" + ", ".join(f"{x:g}" for x in v) + f") {unit}"


def _deviations(sigma: Sequence[float], unit: str, what: str) -> str:
    return "none" if not any(sigma) else f"σ {_fmt_triplet(sigma, unit)} ({what})"


def _terrain_line(s: AerialSpec | ObliqueSpec, d: dict[str, Any]) -> str:
    return (f"- Terrain {s.terrain}, mean height {s.terrain_height_m:g} m"
            + (f", relief ±{d['terrain']['amplitude_m']:.2f} m" if s.terrain == "undulating" else "") + ".")


def _aerial_lines(s: AerialSpec, c: dict[str, Any], d: dict[str, Any]) -> list[str]:
    return [
        f"- {s.strips} strips of {s.images_per_strip} images along Y, flown alternately north (κ ≈ 0) and south "
        f"(κ ≈ 200 gon)" + (f", and {s.cross_strips} cross strip(s) along X (κ ≈ ∓100 gon)" if s.cross_strips else "")
        + f"; {c['images']} images in all.",
        f"- Forward overlap {s.forward_overlap:.0%}, side overlap {s.side_overlap:.0%}: base {d['base_m']:.2f} m, "
        f"strip spacing {d['strip_spacing_m']:.2f} m.",
        f"- Flying height {d['height_above_ground_m']:.2f} m above the mean terrain (Z0 ≈ {d['flying_altitude_m']:.2f} m), "
        f"GSD {d['gsd_m']:.4f} m, image scale 1:{d['image_scale_number']:.0f}.",
        _terrain_line(s, d),
        f"- Control: {s.control}, {c['control_points']} full control points (GCP…) on the terrain; "
        f"{c['check_points']} check points (CHK…); {c['tie_points']} tie points (T…).",
        f"- Deviations from the flight plan: attitude {_deviations(s.attitude_sigma_deg, 'deg', 'ω, φ, κ')}, "
        f"position {_deviations(s.position_sigma_m, 'm', 'X, Y, Z')}.",
    ]


def _oblique_lines(s: ObliqueSpec, c: dict[str, Any], d: dict[str, Any],
                   strips: tuple[dict[str, Any], ...]) -> list[str]:
    def angles(st: dict[str, Any], name: str) -> str:
        a = st["nominal_angles_gon"][name]
        order = name.split("-")
        return ", ".join(f"{x} {round(a[x], 2) + 0.0:.2f}" for x in order)

    per_strip = [f"  - {st['strip']}: κ = {st['kappa_nominal_gon']:g} gon, flight direction "
                 f"({st['flight_direction'][0]:.4f}, {st['flight_direction'][1]:.4f}); nominal angles in "
                 f"kappa-phi-omega ({angles(st, 'kappa-phi-omega')}), in phi-omega-kappa "
                 f"({angles(st, 'phi-omega-kappa')}), in omega-phi-kappa ({angles(st, 'omega-phi-kappa')}) gon."
                 for st in strips]
    return [
        f"- {s.strips} strip{'s' if s.strips > 1 else ''} of {s.images_per_strip} oblique images ({c['images']} in all), "
        f"seed 001's oblique case (figs. 5 and 6): nominal attitude M = R1(ω) R2(φ) R3(κ) (kappa-phi-omega) "
        f"with φ = {s.phi_gon:g} gon (the airplane in climb) and ω = {s.omega_gon:g} gon (out of its side) in every "
        "strip, κ the heading; the flight direction is the horizontal projection of photo x, (cos κ, sin κ) "
        "(κ = 0: west-east, +X); in kappa-phi-omega κ is stored in its principal range (-200, 200] gon.",
        *per_strip,
        f"- Principal ray {d['off_nadir_deg']:.2f}° off the nadir, outermost ray of the format "
        f"{d['max_off_nadir_deg']:.2f}° (with 4 σ of attitude deviations); each strip's middle looks at X = Y = 0 "
        f"on the mean terrain, slant range {d['slant_range_m']:.2f} m, image scale 1:{d['image_scale_number']:.0f} "
        f"and GSD {d['gsd_m']:.4f} m there (normal to the ray).",
        f"- Flying height {d['height_above_ground_m']:.2f} m above the mean terrain "
        f"(Z0 ≈ {d['flying_altitude_m']:.2f} m); "
        f"forward overlap {s.forward_overlap:.0%} of the footprint's chord along the flight through the principal "
        f"point ({d['footprint_along_m']:.2f} m): base {d['base_m']:.2f} m.",
        _terrain_line(s, d),
        f"- {c['control_points']} full control points (GCP…) spread over the ground {d['common_area']}, "
        f"{c['check_points']} check points (CHK…) at random there; {c['tie_points']} tie points (T…) wherever "
        f"{s.min_rays} images see them.",
        f"- Deviations from the flight plan: attitude "
        f"{_deviations(s.attitude_sigma_deg, 'deg', 'about the photo axes x, y, z')}, "
        f"position {_deviations(s.position_sigma_m, 'm', 'X, Y, Z')}.",
    ]


def _facade_lines(s: TerrestrialSpec, c: dict[str, Any]) -> list[str]:
    return [
        f"- A wall {s.width_m:g} m x {s.height_m:g} m in the plane Y = 0 with bumps of {s.relief_m:g} m towards "
        f"the cameras; {s.stations} stations at Y = -{s.distance_m:g} m, {s.camera_height_m:g} m high, each with a "
        f"level view normal to the wall" + (f" and two turned by ±{s.convergence_deg:g}°" if s.convergence_deg else "")
        + f" ({c['images']} images; ω ≈ 100 gon in omega-phi-kappa with the aerial zero).",
    ]


def _ring_lines(s: TerrestrialSpec) -> list[str]:
    return [
        f"- A column of diameter {s.width_m:g} m and height {s.height_m:g} m about the axis X = Y = 0 with "
        f"flutes of {s.relief_m:g} m; {s.stations} stations evenly around it at {s.distance_m:g} m from the axis, "
        f"{s.camera_height_m:g} m high, each looking level at the axis. The views along ±X are at the "
        "singularity of omega-phi-kappa (φ = ±100 gon); with phi-omega-kappa and the terrestrial zero "
        "every view has ω = κ = 0.",
    ]


def _calibration_lines(s: TerrestrialSpec, c: dict[str, Any], d: dict[str, Any]) -> list[str]:
    F = d["field_centre_m"]
    heights, rolls = present(s.heights_m, "heights_m"), present(s.rolls_deg, "rolls_deg")
    n_levels, n_rolls = len(heights), len(rolls)
    views = ("every image with the same attitude, the level view along +Y normal to the wall with κ = 0 (no "
             "convergence, no roll: the degenerate variant)" if s.parallel else
             "each turned towards F (convergent; the ends of the arc by ±"
             f"{s.convergence_deg:g}°) and taking one image at each roll κ = "
             + ", ".join(f"{r:g}" for r in rolls) + "° about the viewing axis")
    return [
        f"- A target field: a wall {s.width_m:g} m x {s.height_m:g} m in the plane Y = 0 (Z from 0 up) with targets "
        f"on it and on rods standing out of it towards the cameras by up to {s.relief_m:g} m "
        f"({d['relief_to_distance']:.0%} of the distance); every target faces -Y. Centre F = ({F[0]:g}, {F[1]:g}, "
        f"{F[2]:g}) m.",
        f"- {s.stations} stations on an arc of radius {s.distance_m:g} m about F, "
        + ("where the convergent block's views towards F have" if s.parallel else "whose views towards F have")
        + f" the azimuths {-s.convergence_deg:g}° to {s.convergence_deg:g}° (clockwise from +Y), at {n_levels} height"
        f"{'s' if n_levels > 1 else ''} Z = " + ", ".join(f"{z:g}" for z in heights) + f" m, {views}: "
        f"{c['images']} images ({s.stations} x {n_levels} x {n_rolls}); M = R3(κ) · M_aimed, so κ is phi-omega-kappa's "
        "κ with the terrestrial zero.",
    ]


def _terrestrial_point_lines(s: TerrestrialSpec, c: dict[str, Any]) -> list[str]:
    return [
        (f"- {c['control_points']} control points (GCP…) on the wall (its plane: a datum that does not fix the "
         f"calibration), {c['check_points']} check points (CHK…) and {c['tie_points']} tie points (T…) anywhere "
         f"in the field; targets seen at up to {s.incidence_max_deg:g}° incidence." if s.layout == "calibration" else
         f"- {c['control_points']} control points (GCP…) and {c['check_points']} check points (CHK…) on the object; "
         f"{c['tie_points']} tie points (T…); points seen at up to {s.incidence_max_deg:g}° incidence."),
        f"- Deviations from the station plan: attitude "
        f"{_deviations(s.attitude_sigma_deg, 'deg', 'ω, φ, κ about the photo axes')}"
        + (" (the views are exactly level and exactly aimed)" if not any(s.attitude_sigma_deg) else "")
        + f", position {_deviations(s.position_sigma_m, 'm', 'X, Y, Z')}.",
    ]


def _sensor_lines(result: SyntheticBlock) -> list[str]:
    nz, si = result.noise, result.sensors
    if not si:
        return []
    lines = []
    if nz.imu:
        lines.append(
            f"- `imu.csv`: IMU attitudes of every image, the angles of R_object_from_imu in {si['imu_rotation']} "
            f"({si['imu_zero']} zero) with noise σ {_fmt_triplet(present(nz.imu_sigma_deg, 'imu_sigma_deg'), 'deg')} "
            "per angle; the true boresight R_photo_from_imu = Rx(A) Ry(B) Rz(C) has (A, B, C) = "
            f"{_fmt_triplet(present(nz.boresight_deg, 'boresight_deg'), 'deg')}.")
    if nz.gnss:
        strips = {"none": "no strip errors", "shift": "a constant shift per strip (σ "
                  f"{_fmt_triplet(nz.strip_shift_sigma_m or (0, 0, 0), 'm')})",
                  "shift-drift": "a shift (σ " + _fmt_triplet(nz.strip_shift_sigma_m or (0, 0, 0), 'm') + ") and a drift "
                  f"(σ {_fmt_triplet(nz.strip_drift_sigma_m_per_s or (0, 0, 0), 'm/s')}) per strip"}[nz.strip_model]
        lines.append(
            f"- `gnss.csv`: GNSS antenna positions of every image with noise σ "
            f"{_fmt_triplet(present(nz.gnss_sigma_m, 'gnss_sigma_m'), 'm')} (X, Y, Z) and {strips} (strip model "
            f"{nz.strip_model}); the true lever arm is {_fmt_triplet(present(nz.lever_arm_m, 'lever_arm_m'), 'm')} in "
            "photo axes.")
    lines.append(
        "- The mounting of the camera: boresight 0" + (" (free)" if nz.imu else " (fixed)") + ", lever arm "
        + (f"as measured with σ {nz.lever_arm_tape_sigma_m:g} m per axis (free)" if nz.gnss else "0 (fixed)") + ".")
    return lines


def _distortion_text(cam: InteriorOrientation) -> str:
    """"no distortion", or the values of the correction and how far it moves points."""
    if not is_distorted(cam):
        return "no distortion"
    dist = cam.distortion
    names = (("K1", "k1_per_mm2", " mm^-2"), ("K2", "k2_per_mm4", " mm^-4"), ("K3", "k3_per_mm6", " mm^-6"),
             ("P1", "p1_per_mm", " mm^-1"), ("P2", "p2_per_mm", " mm^-1"), ("as", "aspect_offset", ""),
             ("sk", "skew", ""))
    values = ", ".join(f"{n} = {getattr(dist, f):g}{u}" for n, f, u in names)
    d = distortion_px(cam)
    return (f"distortion (the correction of measured coordinates, DBAT's model) {values}: measured and ideal "
            f"coordinates differ by {min(d['corners']):.1f} to {max(d['corners']):.1f} px at the format corners")
