"""Tests of ba.camera: pixel grid, DBAT boundary, both distortion forms, their inverses,
Jacobians and the conversion between the forms."""

import dataclasses
import subprocess
import sys
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from ba.geometry.camera import (
    R_CAMERA_FROM_PHOTO,
    DistortionInversionError,
    InteriorOrientation,
    OpenCVCamera,
    OpenCVDistortion,
    PhotogrammetricDistortion,
    camera_from_photo,
    dbat_from_principal_point,
    interior_orientation_from_opencv_camera,
    opencv_camera_from_interior_orientation,
    photo_from_camera,
    photo_from_pixel,
    pixel_from_photo,
    principal_point_from_dbat,
)

DATA = Path(__file__).resolve().parents[1] / "data"


def c4040z() -> InteriorOrientation:
    """DBAT's calibration of the Olympus C4040Z (tests/data/dbat_c4040z_camera.toml), ~84 px of
    correction in the corners: a realistic, strongly distorted camera."""
    d = tomllib.loads((DATA / "dbat_c4040z_camera.toml").read_text())
    sz = d["sensor_height_mm"] / d["image_size_px"][1]
    dist = PhotogrammetricDistortion(
        k1_per_mm2=d["K"][0], k2_per_mm4=d["K"][1], k3_per_mm6=d["K"][2], p1_per_mm=d["P"][0],
        p2_per_mm=d["P"][1], aspect_offset=1.0 - d["aspect"], skew=d["skew"])
    return InteriorOrientation.from_dbat(principal_distance_mm=d["principal_distance_mm"],
                                         pp_from_top_left_mm=d["pp_from_top_left_mm"],
                                         image_size_px=d["image_size_px"], pixel_size_mm=(sz, sz), distortion=dist)


def format_grid(io, n=25, margin_px=0.0):
    w, h = io.image_size_px
    u, v = np.meshgrid(np.linspace(margin_px, w - margin_px, n), np.linspace(margin_px, h - margin_px, n))
    return io.photo_from_pixel(np.stack([u.ravel(), v.ravel()], -1))


def rel_err(analytic, numeric):
    """max |a - n| / max |a| over a block."""
    return np.max(np.abs(analytic - numeric)) / np.max(np.abs(analytic))


# ------------------------------------------------------------------------------------------
# frames and pixels


def test_camera_from_photo_is_the_half_turn_about_x():
    np.testing.assert_array_equal(R_CAMERA_FROM_PHOTO, np.diag([1.0, -1.0, -1.0]))
    v = np.array([[1.0, 2.0, -3.0]])  # a ray of the photo frame (looking along -z)
    np.testing.assert_array_equal(camera_from_photo(v), [[1.0, -2.0, 3.0]])  # z forward, y down
    np.testing.assert_array_equal(photo_from_camera(camera_from_photo(v)), v)
    assert R_CAMERA_FROM_PHOTO.flags.writeable is False


def test_photo_from_pixel_corner_convention_fixed_values():
    size, pix = (8858, 12996), (0.006, 0.006)
    corners = np.array([[0.0, 0.0], [8858.0, 12996.0], [4429.0, 6498.0], [0.5, 0.5]])
    xy = photo_from_pixel(corners, image_size_px=size, pixel_size_mm=pix)
    np.testing.assert_allclose(xy, [[-26.574, 38.988], [26.574, -38.988], [0.0, 0.0],
                                    [-26.574 + 0.003, 38.988 - 0.003]], atol=1e-12)


def test_photo_from_pixel_matches_dbat_notes_formula():
    # NOTES.md (Strasbourg): relative to the principal point, x = 0.006 u - 26.577, y = 38.811 - 0.006 v
    io = InteriorOrientation.from_dbat(principal_distance_mm=123.9392, pp_from_top_left_mm=(26.577, 38.811),
                                       image_size_px=(8858, 12996), pixel_size_mm=(0.006, 0.006))
    rng = np.random.default_rng(1)
    uv = rng.uniform([0, 0], [8858, 12996], size=(100, 2))
    rel = io.photo_from_pixel(uv) - io.principal_point_mm
    np.testing.assert_allclose(rel[:, 0], 0.006 * uv[:, 0] - 26.577, atol=1e-11)
    np.testing.assert_allclose(rel[:, 1], 38.811 - 0.006 * uv[:, 1], atol=1e-11)


def test_center_origin_is_half_a_pixel_from_corner_origin():
    size, pix = (640, 480), (0.004, 0.005)
    first_pixel_centre_corner = photo_from_pixel([[0.5, 0.5]], image_size_px=size, pixel_size_mm=pix)
    first_pixel_centre_center = photo_from_pixel([[0.0, 0.0]], image_size_px=size, pixel_size_mm=pix,
                                                 pixel_origin="center")
    np.testing.assert_allclose(first_pixel_centre_corner, first_pixel_centre_center, atol=1e-15)
    np.testing.assert_allclose(first_pixel_centre_corner, [[-1.278, 1.1975]], atol=1e-12)


@pytest.mark.parametrize("origin", ["corner", "center"])
def test_pixel_photo_round_trip(origin):
    rng = np.random.default_rng(2)
    size, pix = (6000, 4000), (0.0039, 0.0041)  # non-square on purpose
    uv = rng.uniform(-10, 6010, size=(500, 2))
    xy = photo_from_pixel(uv, image_size_px=size, pixel_size_mm=pix, pixel_origin=origin)
    np.testing.assert_allclose(pixel_from_photo(xy, image_size_px=size, pixel_size_mm=pix, pixel_origin=origin),
                               uv, rtol=0, atol=1e-9)
    # y up in photo coordinates, v down in pixels
    assert np.all(np.sign(np.diff(xy[:, 1])) == -np.sign(np.diff(uv[:, 1])))


def test_bad_pixel_origin_is_refused_with_the_choices():
    with pytest.raises(ValueError, match=r"pixel_origin: expected 'corner'.*'center'.*got 'centre'"):
        photo_from_pixel([[1.0, 2.0]], image_size_px=(10, 10), pixel_size_mm=(1, 1), pixel_origin="centre")


def test_pixel_shape_error_names_argument_and_shape():
    with pytest.raises(ValueError, match=r"pixel_px: expected shape \(N, 2\), got \(2,\)"):
        photo_from_pixel([1.0, 2.0], image_size_px=(10, 10), pixel_size_mm=(1, 1))


def test_dbat_principal_point_boundary():
    x0, y0 = principal_point_from_dbat((26.577, 38.811), format_size_mm=(53.148, 77.976))
    assert x0 == pytest.approx(0.003, abs=1e-12) and y0 == pytest.approx(0.177, abs=1e-12)
    px, py = dbat_from_principal_point((x0, y0), format_size_mm=(53.148, 77.976))
    assert px == pytest.approx(26.577, abs=1e-12) and py == pytest.approx(38.811, abs=1e-12)


# ------------------------------------------------------------------------------------------
# validation


def _io(**kw):
    args = dict(principal_distance_mm=100.0, principal_point_mm=(0.0, 0.0), image_size_px=(100, 80),
                pixel_size_mm=(0.01, 0.01))
    args.update(kw)
    return InteriorOrientation(**args)


@pytest.mark.parametrize("kw, message", [
    (dict(principal_distance_mm=0.0), r"principal_distance_mm: expected a positive number, got 0.0"),
    (dict(principal_distance_mm=-5), r"principal_distance_mm: expected a positive number, got -5"),
    (dict(principal_distance_mm=float("nan")), r"principal_distance_mm: expected a finite number"),
    (dict(principal_point_mm=(0.0, float("inf"))), r"principal_point_mm\[1\]: expected a finite number"),
    (dict(principal_point_mm=(1.0,)), r"principal_point_mm: expected a pair of numbers"),
    (dict(image_size_px=(100, 80.5)), r"image_size_px\[1\]: expected a positive whole number of pixels, got 80.5"),
    (dict(image_size_px=(0, 80)), r"image_size_px\[0\]: expected a positive whole number"),
    (dict(pixel_size_mm=(0.01, -0.01)), r"pixel_size_mm\[1\]: expected a positive number, got -0.01"),
])
def test_interior_orientation_validation_names_field_and_value(kw, message):
    with pytest.raises(ValueError, match="InteriorOrientation." + message):
        _io(**kw)


def test_interior_orientation_refuses_the_wrong_distortion_direction():
    with pytest.raises(TypeError, match=r"distortion: expected a PhotogrammetricDistortion.*got OpenCVDistortion"):
        _io(distortion=OpenCVDistortion(k1=0.1))


def test_dataclasses_are_frozen_and_keyword_only():
    io = _io()
    with pytest.raises(dataclasses.FrozenInstanceError):
        io.principal_distance_mm = 50.0
    with pytest.raises(TypeError):
        InteriorOrientation(100.0, (0, 0), (100, 80), (0.01, 0.01))  # positional: refused
    assert io.image_size_px == (100, 80) and isinstance(io.image_size_px[0], int)


def test_distortion_validation():
    with pytest.raises(ValueError, match=r"PhotogrammetricDistortion.k2_per_mm4: expected a finite number"):
        PhotogrammetricDistortion(k2_per_mm4=float("nan"))
    with pytest.raises(ValueError, match=r"aspect_offset: expected > -1"):
        PhotogrammetricDistortion(aspect_offset=-1.0)
    with pytest.raises(ValueError, match=r"coefficients: expected \(k1, k2, p1, p2\).*got 12 values.*thin-prism"):
        OpenCVDistortion.from_coefficients(np.zeros(12))
    assert OpenCVDistortion.from_coefficients(np.arange(8) * 0.01).k6 == 0.07  # the rational model


def test_opencv_camera_needs_an_explicit_pixel_origin():
    with pytest.raises(TypeError, match="pixel_origin"):
        OpenCVCamera(fx_px=1000, fy_px=1000, cx_px=320, cy_px=240, image_size_px=(640, 480))
    with pytest.raises(ValueError, match="pixel_origin: expected 'corner'"):
        OpenCVCamera(fx_px=1000, fy_px=1000, cx_px=320, cy_px=240, image_size_px=(640, 480), pixel_origin="opencv")
    with pytest.raises(ValueError, match=r"OpenCVCamera.fx_px: expected a positive number, got -1000"):
        OpenCVCamera(fx_px=-1000, fy_px=1000, cx_px=320, cy_px=240, image_size_px=(640, 480), pixel_origin="center")
    with pytest.raises(ValueError, match=r"camera_matrix: expected .*no skew"):
        OpenCVCamera.from_camera_matrix([[1000, 5, 320], [0, 1000, 240], [0, 0, 1]], np.zeros(5),
                                        image_size_px=(640, 480), pixel_origin="center")


def test_with_pixel_origin_shifts_principal_point_by_half_a_pixel():
    cam = OpenCVCamera(fx_px=1000, fy_px=1001, cx_px=320, cy_px=240, image_size_px=(640, 480), pixel_origin="center")
    colmap = cam.with_pixel_origin("corner")
    assert (colmap.cx_px, colmap.cy_px) == (320.5, 240.5)
    assert colmap.with_pixel_origin("center") == cam


# ------------------------------------------------------------------------------------------
# photogrammetric correction


def _correction_by_hand(x, y, x0, y0, K1, K2, K3, P1, P2, a, s):
    """NOTES.md "Backward (Photogrammetry) model 3", written out for one point with math."""
    xa = (1 + a) * (x - x0) + s * (y - y0)
    ya = y - y0
    r2 = xa**2 + ya**2
    radial = 1 + K1 * r2 + K2 * r2**2 + K3 * r2**3
    return (xa * radial + P1 * (r2 + 2 * xa**2) + 2 * P2 * xa * ya,
            ya * radial + P2 * (r2 + 2 * ya**2) + 2 * P1 * xa * ya)


def test_correction_fixed_values_against_the_formula():
    pars = dict(k1_per_mm2=4.6e-3, k2_per_mm4=-4.5e-5, k3_per_mm6=-2.1e-6, p1_per_mm=-6.1e-5, p2_per_mm=-4.4e-5,
                aspect_offset=3.9e-4, skew=2e-4)
    dist = PhotogrammetricDistortion(**pars)
    pp = (-0.0096, 0.1055)
    pts = [(3.0, -2.0), (-3.6, 2.7), (0.0, 0.0), (1.234, 0.567)]
    got = dist.correction(pts, pp)
    for (x, y), (gx, gy) in zip(pts, got):
        ex, ey = _correction_by_hand(x, y, *pp, *pars.values())
        assert gx == pytest.approx(ex, abs=1e-15) and gy == pytest.approx(ey, abs=1e-15)
    # a point at (3, -2) mm with K1 alone: r² = 13, xc = 3 (1 + 13 K1)
    k1_only = PhotogrammetricDistortion(k1_per_mm2=1e-3)
    np.testing.assert_allclose(k1_only.correction([[3.0, -2.0]], (0, 0)), [[3.039, -2.026]], rtol=0, atol=1e-15)


def test_zero_distortion_is_the_identity_and_ideal_includes_principal_point():
    io = _io(principal_point_mm=(0.1, -0.2))
    pts = np.array([[0.3, 0.4], [-0.2, 0.1]])
    np.testing.assert_allclose(io.ideal_from_measured(pts), pts, rtol=0, atol=1e-15)
    np.testing.assert_allclose(io.distortion.correction(pts, io.principal_point_mm), pts - [0.1, -0.2], atol=1e-16)


def test_measured_ideal_round_trips_on_a_realistic_camera():
    io = c4040z()
    measured = format_grid(io, 41)
    ideal = io.ideal_from_measured(measured)
    assert np.max(np.hypot(*(ideal - measured).T)) / io.pixel_size_mm[0] > 80  # it is a strong distortion
    back = io.measured_from_ideal(ideal, tol_mm=1e-12)
    np.testing.assert_allclose(io.ideal_from_measured(back), ideal, rtol=0, atol=1e-12)
    # the correction's Jacobian is near the identity, so measured is recovered to about the same
    np.testing.assert_allclose(back, measured, rtol=0, atol=2e-12)


def test_measured_from_ideal_with_affinity_and_skew():
    dist = PhotogrammetricDistortion(k1_per_mm2=2e-3, p1_per_mm=1e-4, p2_per_mm=-2e-4, aspect_offset=-5e-3, skew=3e-3)
    rng = np.random.default_rng(3)
    ideal = rng.uniform(-4, 4, size=(300, 2))
    m = dist.measured_from_ideal(ideal, (0.05, -0.02))
    np.testing.assert_allclose(dist.ideal_from_measured(m, (0.05, -0.02)), ideal, rtol=0, atol=1e-12)


def test_measured_from_ideal_propagates_nan_rows():
    io = c4040z()
    ideal = np.array([[1.0, 1.0], [np.nan, np.nan], [0.5, -1.0]])
    m = io.measured_from_ideal(ideal)
    assert np.all(np.isnan(m[1])) and np.all(np.isfinite(m[[0, 2]]))


def test_measured_from_ideal_raises_where_not_invertible():
    # K1 < 0: xc = xa (1 + K1 r²) folds over at r = 1/sqrt(-3 K1) = 5.77 mm, where xc peaks at
    # 3.85 mm. An ideal point at 6 mm has no measured point on the physical branch; Newton finds
    # the far root xa = -12.2 mm (opposite side, determinant < 0), which must be refused.
    dist = PhotogrammetricDistortion(k1_per_mm2=-0.01)
    with pytest.raises(DistortionInversionError, match=r"for 1 of 2 points the only root found lies beyond the "
                                                        r"fold.*ideal_mm\[1\] = \[6.0, 0.0\]"):
        dist.measured_from_ideal([[1.0, 0.0], [6.0, 0.0]], (0.0, 0.0))
    # inside the fold it inverts
    m = dist.measured_from_ideal([[3.8, 0.0]], (0.0, 0.0))
    assert 0 < m[0, 0] < 5.78


def test_measured_from_ideal_raises_when_it_does_not_converge():
    # off the x axis, with the fold in 2-D, Newton wanders: too few iterations must say so
    dist = PhotogrammetricDistortion(k1_per_mm2=-0.01)
    with pytest.raises(DistortionInversionError, match=r"did not converge to 1e-12 mm in 2 iterations"):
        dist.measured_from_ideal([[3.0, 2.0]], (0.0, 0.0), max_iterations=2)


def test_correction_jacobians_against_central_differences():
    base = c4040z()
    dist = dataclasses.replace(base.distortion, skew=2e-4)
    pp = np.array(base.principal_point_mm)
    pts = format_grid(base, 9)
    jac = dist.correction_jacobians(pts, pp)
    np.testing.assert_array_equal(jac.correction_mm, dist.correction(pts, pp))

    h = 1e-5  # mm; the correction is a polynomial of degree 7, truncation ~h² K1 << 1e-9
    num = np.stack([(dist.correction(pts + h * e, pp) - dist.correction(pts - h * e, pp)) / (2 * h)
                    for e in np.eye(2)], axis=-1)
    assert rel_err(jac.d_measured, num) < 1e-8
    num = np.stack([(dist.correction(pts, pp + h * e) - dist.correction(pts, pp - h * e)) / (2 * h)
                    for e in np.eye(2)], axis=-1)
    assert rel_err(jac.d_principal_point, num) < 1e-8

    p0 = dist.parameters
    r_max = 4.6  # mm, half-diagonal: step each parameter so that it moves points by ~1e-6 mm
    steps = 1e-6 / np.array([r_max**3, r_max**5, r_max**7, r_max**2, r_max**2, r_max, r_max])
    for j, name in enumerate(PhotogrammetricDistortion.PARAMETER_NAMES):
        e = np.zeros(7)
        e[j] = steps[j]
        num = (PhotogrammetricDistortion.from_parameters(p0 + e).correction(pts, pp)
               - PhotogrammetricDistortion.from_parameters(p0 - e).correction(pts, pp)) / (2 * steps[j])
        assert rel_err(jac.d_distortion[:, :, j], num) < 1e-6, name


# ------------------------------------------------------------------------------------------
# OpenCV distortion


def _random_opencv_distortion(rng, *, rational=False):
    """k1 ... k3, p1, p2, and with ``rational`` OpenCV's denominator k4 ... k6 as well."""
    dist = OpenCVDistortion(k1=rng.uniform(-0.3, 0.3), k2=rng.uniform(-0.2, 0.2), p1=rng.uniform(-2e-3, 2e-3),
                            p2=rng.uniform(-2e-3, 2e-3), k3=rng.uniform(-0.05, 0.05))
    if not rational:
        return dist
    return dataclasses.replace(dist, k4=rng.uniform(-0.2, 0.2), k5=rng.uniform(-0.1, 0.1), k6=rng.uniform(-0.05, 0.05))


def test_opencv_distort_matches_cv2():
    rng = np.random.default_rng(4)
    for _ in range(5):
        dist = _random_opencv_distortion(rng)
        xn = rng.uniform(-0.5, 0.5, size=(200, 2))
        rays = np.column_stack([xn, np.ones(len(xn))])
        expected, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), np.eye(3), dist.coefficients)
        np.testing.assert_allclose(dist.distort(xn), expected.reshape(-1, 2), rtol=0, atol=1e-14)


def test_opencv_undistort_round_trip():
    rng = np.random.default_rng(5)
    dist = _random_opencv_distortion(rng)
    ideal = rng.uniform(-0.5, 0.5, size=(500, 2))
    distorted = dist.distort(ideal)
    back = dist.undistort(distorted, tol=1e-14)
    np.testing.assert_allclose(dist.distort(back), distorted, rtol=0, atol=1e-14)
    np.testing.assert_allclose(back, ideal, rtol=0, atol=1e-13)


def test_opencv_undistort_raises_where_not_invertible():
    dist = OpenCVDistortion(k1=-0.5)  # folds at r = 1/sqrt(1.5) = 0.816, where r_d peaks at 0.544
    # no root on the physical branch: Newton either fails or lands beyond the fold; both are refused
    with pytest.raises(DistortionInversionError, match=r"OpenCV distortion") as info:
        dist.undistort([[0.6, 0.0]])
    assert "distorted[0] = [0.6, 0.0]" in str(info.value) and "fold" in str(info.value)
    # Newton from 0.9 lands on the far root x = -1.74 (opposite side): it must not be returned
    with pytest.raises(DistortionInversionError, match=r"beyond the fold"):
        OpenCVDistortion(k1=-0.5).undistort([[0.9, 0.0]])
    with pytest.raises(DistortionInversionError, match=r"OpenCV distortion did not converge.*in 1 iterations"):
        dist.undistort([[0.5, 0.1]], max_iterations=1)


@pytest.mark.parametrize("rational", [False, True])
def test_opencv_distortion_jacobians_against_central_differences(rational):
    rng = np.random.default_rng(6)
    dist = _random_opencv_distortion(rng, rational=rational)
    xn = rng.uniform(-0.5, 0.5, size=(100, 2))
    d, d_n, d_c = dist.distort_jacobians(xn)
    np.testing.assert_array_equal(d, dist.distort(xn))
    h = 1e-6
    num = np.stack([(dist.distort(xn + h * e) - dist.distort(xn - h * e)) / (2 * h) for e in np.eye(2)], axis=-1)
    assert rel_err(d_n, num) < 1e-8
    for j in range(8):
        e = np.zeros(8)
        e[j] = 1e-6
        num = (OpenCVDistortion.from_coefficients(dist.coefficients + e).distort(xn)
               - OpenCVDistortion.from_coefficients(dist.coefficients - e).distort(xn)) / 2e-6
        assert rel_err(d_c[:, :, j], num) < 1e-7, OpenCVDistortion.PARAMETER_NAMES[j]


def test_opencv_camera_pixel_jacobians_against_central_differences():
    rng = np.random.default_rng(7)
    cam = OpenCVCamera(fx_px=2300.0, fy_px=2310.0, cx_px=1130.0, cy_px=850.0, image_size_px=(2272, 1704),
                       pixel_origin="center", distortion=_random_opencv_distortion(rng))
    xn = rng.uniform(-0.5, 0.5, size=(50, 2))
    pixel, d_n, d_intr, d_dist = cam.pixel_from_normalized_jacobians(xn)
    np.testing.assert_array_equal(pixel, cam.pixel_from_normalized(xn))
    for j, name in enumerate(OpenCVCamera.INTRINSIC_NAMES):
        up = dataclasses.replace(cam, **{name: getattr(cam, name) + 1e-3})
        dn = dataclasses.replace(cam, **{name: getattr(cam, name) - 1e-3})
        num = (up.pixel_from_normalized(xn) - dn.pixel_from_normalized(xn)) / 2e-3
        assert rel_err(d_intr[:, :, j], num) < 1e-8, name
    num = np.stack([(cam.pixel_from_normalized(xn + 1e-7 * e) - cam.pixel_from_normalized(xn - 1e-7 * e)) / 2e-7
                    for e in np.eye(2)], axis=-1)
    assert rel_err(d_n, num) < 1e-7


def test_normalized_from_pixel_inverts_pixel_from_normalized():
    rng = np.random.default_rng(8)
    cam = OpenCVCamera(fx_px=2300.0, fy_px=2310.0, cx_px=1130.0, cy_px=850.0, image_size_px=(2272, 1704),
                       pixel_origin="corner", distortion=_random_opencv_distortion(rng))
    xn = rng.uniform(-0.45, 0.45, size=(300, 2))
    np.testing.assert_allclose(cam.normalized_from_pixel(cam.pixel_from_normalized(xn)), xn, rtol=0, atol=1e-13)


# ------------------------------------------------------------------------------------------
# conversion between the forms


def test_conversion_without_distortion_is_exact_both_ways():
    io = InteriorOrientation(principal_distance_mm=35.2, principal_point_mm=(0.12, -0.08), image_size_px=(6000, 4000),
                             pixel_size_mm=(0.0039, 0.0041), distortion=PhotogrammetricDistortion(aspect_offset=2e-4))
    fit = opencv_camera_from_interior_orientation(io, pixel_origin="center")
    cam = fit.camera
    assert fit.max_px < 1e-9
    np.testing.assert_allclose(cam.distortion.coefficients, 0.0, atol=1e-12)
    assert cam.fx_px == pytest.approx(35.2 / (1.0002 * 0.0039), rel=1e-14)
    assert cam.fy_px == pytest.approx(35.2 / 0.0041, rel=1e-14)
    assert cam.cx_px == pytest.approx(3000 + 0.12 / 0.0039 - 0.5, abs=1e-10)
    assert cam.cy_px == pytest.approx(2000 + 0.08 / 0.0041 - 0.5, abs=1e-10)
    back = interior_orientation_from_opencv_camera(cam, pixel_size_mm=(0.0039, 0.0041))
    assert back.max_px < 1e-9
    assert back.camera.principal_distance_mm == pytest.approx(35.2, rel=1e-14)
    np.testing.assert_allclose(back.camera.principal_point_mm, (0.12, -0.08), atol=1e-12)
    assert back.camera.distortion.aspect_offset == pytest.approx(2e-4, abs=1e-14)


def test_conversion_of_a_realistic_camera_reports_an_honest_small_residual():
    io = c4040z()
    fit = opencv_camera_from_interior_orientation(io, pixel_origin="center", grid_points=(41, 41))
    print(f"\nC4040Z photogrammetric -> OpenCV fit on 41x41 grid: RMS {fit.rms_px:.4f} px, max {fit.max_px:.4f} px")
    # The inverse of a 3-term Brown polynomial is not one; with ~84 px of correction in the
    # corners the residual is a few hundredths of a pixel RMS and half a pixel in the corners.
    assert fit.n_points == 41 * 41
    assert 1e-3 < fit.rms_px < 0.1 and fit.max_px < 1.0

    # recompute the residual independently, at random points too: measured pixel -> DBAT
    # correction -> ideal ray -> cv2.projectPoints with the fitted camera -> pixel
    rng = np.random.default_rng(9)
    uv = np.vstack([rng.uniform((0, 0), io.image_size_px, size=(2000, 2)), [[0, 0], [2272, 1704]]])
    corr = io.distortion.correction(io.photo_from_pixel(uv), io.principal_point_mm)
    rays = np.column_stack([corr[:, 0], -corr[:, 1], np.full(len(uv), io.principal_distance_mm)])
    cam = fit.camera
    projected, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), cam.camera_matrix, cam.distortion.coefficients)
    err = np.hypot(*(projected.reshape(-1, 2) - (uv - 0.5)).T)  # OpenCV pixels are centre-origin
    assert np.sqrt(np.mean(err**2)) == pytest.approx(fit.rms_px, rel=0.3)
    assert np.max(err) <= fit.max_px * 1.01  # the grid includes the corners, where it is worst

    back = interior_orientation_from_opencv_camera(cam, pixel_size_mm=io.pixel_size_mm)
    print(f"C4040Z OpenCV -> photogrammetric fit: RMS {back.rms_px:.4f} px, max {back.max_px:.4f} px")
    assert back.rms_px < 0.1 and back.max_px < 1.0
    assert back.camera.principal_distance_mm == pytest.approx(io.principal_distance_mm, rel=1e-12)
    np.testing.assert_allclose(back.camera.principal_point_mm, io.principal_point_mm, atol=1e-12)
    # going there and back reproduces the original correction to a fraction of a pixel
    k = back.camera.distortion
    assert k.k1_per_mm2 == pytest.approx(io.distortion.k1_per_mm2, rel=0.01)


def test_geometry_core_imports_no_gtsam_scipy_or_cv2():
    code = ("import sys, ba.geometry.camera, ba.geometry.collinearity; "
            "bad = [m for m in ('gtsam', 'scipy', 'cv2') if m in sys.modules]; "
            "print(*bad); sys.exit(1 if bad else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parents[2])
    assert result.returncode == 0, result.stderr or result.stdout
