"""Tests of ba.collinearity: the projection and its Jacobians, both distortion forms, the
OpenCV frame conversion against cv2.projectPoints, and DBAT's Strasbourg report."""

import dataclasses
import math
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ba.geometry.camera import (
    InteriorOrientation,
    OpenCVCamera,
    OpenCVDistortion,
    PhotogrammetricDistortion,
    opencv_camera_from_interior_orientation,
)
from ba.geometry.collinearity import (
    chain_rotation_jacobian,
    gather_observations,
    opencv_pose_from_photo_pose,
    photo_pose_from_opencv_pose,
    photogrammetric_residuals,
    photogrammetric_residuals_with_jacobians,
    predict_measured,
    predict_measured_with_jacobians,
    project,
    project_observations,
    project_opencv,
    project_opencv_with_jacobians,
    project_with_jacobians,
    rotation_parameter_jacobian,
)

DATA = Path(__file__).resolve().parents[1] / "data"
D_CAMERA_FROM_PHOTO = np.diag([1.0, -1.0, -1.0])  # CONVENTIONS.md, written out again as the oracle


# ------------------------------------------------------------------------------------------
# helpers, independent of the package


def R1(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


def R2(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def R3(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def M_opk_deg(omega, phi, kappa):
    """omega-phi-kappa: M = R3(kappa) R2(phi) R1(omega), passive elementary matrices (CONVENTIONS.md)."""
    return R3(math.radians(kappa)) @ R2(math.radians(phi)) @ R1(math.radians(omega))


def random_geometry(rng, n, distance=(5.0, 50.0), half_field=0.5):
    """n observations in front of random cameras: X = X0 + d R (a, b, -1), R = M^T."""
    M = Rotation.random(n, random_state=rng).as_matrix()
    X0 = rng.uniform(-100, 100, size=(n, 3))
    v = np.column_stack([rng.uniform(-half_field, half_field, size=(n, 2)), -np.ones(n)])
    X = X0 + np.einsum("nji,nj->ni", M, v) * rng.uniform(*distance, size=n)[:, None]
    return X, X0, M


def central(f, x, h):
    """Central differences of a row-wise f: (N, k) -> (N, m), all rows at once -> (N, m, k)."""
    cols = []
    for j in range(x.shape[1]):
        e = np.zeros_like(x)
        e[:, j] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def rotated(M, delta):
    """The perturbation that defines dtheta: M_new = Exp(-delta) M (= expm(-[delta]x) M)."""
    return Rotation.from_rotvec(-delta).as_matrix() @ M


def rel_err(analytic, numeric):
    return np.max(np.abs(analytic - numeric)) / np.max(np.abs(analytic))


def c4040z_like() -> InteriorOrientation:
    """DBAT's C4040Z calibration (tests/data/dbat_c4040z_camera.toml) with a small skew added."""
    d = tomllib.loads((DATA / "dbat_c4040z_camera.toml").read_text())
    sz = d["sensor_height_mm"] / d["image_size_px"][1]
    dist = PhotogrammetricDistortion(
        k1_per_mm2=d["K"][0], k2_per_mm4=d["K"][1], k3_per_mm6=d["K"][2], p1_per_mm=d["P"][0],
        p2_per_mm=d["P"][1], aspect_offset=1.0 - d["aspect"], skew=2e-4)
    return InteriorOrientation.from_dbat(principal_distance_mm=d["principal_distance_mm"],
                                         pp_from_top_left_mm=d["pp_from_top_left_mm"],
                                         image_size_px=d["image_size_px"], pixel_size_mm=(sz, sz), distortion=dist)


# ------------------------------------------------------------------------------------------
# projection


def test_test_helper_reproduces_the_conventions_test_vector():
    # seed 000, example 1 (CONVENTIONS.md), printed to 6 decimals
    expected = [[0.842905, -0.535474, -0.052713], [-0.047778, -0.172067, 0.983926],
                [-0.535937, -0.826837, -0.170620]]
    np.testing.assert_allclose(M_opk_deg(101.6595, -32.4075, 3.2442), expected, atol=1e-6)
    # and R = M^T is scipy's intrinsic "XYZ" (CONVENTIONS.md)
    np.testing.assert_allclose(M_opk_deg(10.0, -20.0, 30.0).T,
                               Rotation.from_euler("XYZ", [10.0, -20.0, 30.0], degrees=True).as_matrix(), atol=1e-15)


def test_projection_fixed_values():
    # nadir photo 1000 m above the ground, c = 150 mm: a point 100 m east, 50 m north is at
    # x = 150 * 100 / 1000 = 15 mm, y = 7.5 mm from the principal point
    pts = np.array([[100.0, 50.0, 0.0]])
    xy, front = project(pts, [0.0, 0.0, 1000.0], np.eye(3), principal_distance_mm=150.0, principal_point_mm=(0.1, -0.2))
    np.testing.assert_allclose(xy, [[15.1, 7.3]], atol=1e-12)
    assert front.tolist() == [True]
    # kappa = 90 deg (passive R3): photo x along object +Y, photo y along object -X
    xy, _ = project(pts, [0.0, 0.0, 1000.0], M_opk_deg(0, 0, 90), principal_distance_mm=150.0,
                    principal_point_mm=(0, 0))
    np.testing.assert_allclose(xy, [[7.5, -15.0]], atol=1e-12)


def test_projection_satisfies_the_collinearity_condition():
    # X - X0 = lambda R (x - x0, y - y0, -c) with lambda > 0, R = M^T (CONVENTIONS.md, seed 001 eq. 1)
    rng = np.random.default_rng(10)
    X, X0, M = random_geometry(rng, 300)
    c, pp = 85.0, np.array([0.3, -0.1])
    xy, front = project(X, X0, M, principal_distance_mm=c, principal_point_mm=pp)
    assert front.all()
    image_vec = np.column_stack([xy - pp, np.full(len(xy), -c)])
    ray = np.einsum("nji,nj->ni", M, image_vec)  # R v in object coordinates
    d = X - X0
    np.testing.assert_allclose(np.cross(ray, d) / (np.linalg.norm(ray, axis=1) * np.linalg.norm(d, axis=1))[:, None],
                               0.0, atol=1e-13)
    assert np.all(np.einsum("ni,ni->n", ray, d) > 0)


def test_projection_matches_the_conventions_formula_element_by_element():
    rng = np.random.default_rng(11)
    X, X0, M = random_geometry(rng, 20)
    xy, _ = project(X, X0, M, principal_distance_mm=120.0, principal_point_mm=(0.01, 0.02))
    for k in range(20):
        m, (dX, dY, dZ) = M[k], X[k] - X0[k]
        den = m[2, 0] * dX + m[2, 1] * dY + m[2, 2] * dZ
        x = 0.01 - 120.0 * (m[0, 0] * dX + m[0, 1] * dY + m[0, 2] * dZ) / den
        y = 0.02 - 120.0 * (m[1, 0] * dX + m[1, 1] * dY + m[1, 2] * dZ) / den
        assert xy[k, 0] == pytest.approx(x, abs=1e-11) and xy[k, 1] == pytest.approx(y, abs=1e-11)


def test_behind_camera_points_are_flagged_and_not_projected():
    # nadir camera at Z = 100: points above it (q3 > 0) and level with it (q3 = 0) are not in front
    pts = np.array([[1.0, 2.0, 0.0], [1.0, 2.0, 150.0], [5.0, 0.0, 100.0], [0.0, 0.0, 99.0]])
    x0 = [0.0, 0.0, 100.0]
    kw = dict(principal_distance_mm=50.0, principal_point_mm=(0.0, 0.0))
    xy, front = project(pts, x0, np.eye(3), **kw)
    assert front.tolist() == [True, False, False, True]
    assert np.all(np.isnan(xy[~front])) and np.all(np.isfinite(xy[front]))
    jac = project_with_jacobians(pts, x0, np.eye(3), **kw)
    for block in (jac.d_rotation, jac.d_center, jac.d_point, jac.d_interior):
        assert np.all(np.isnan(block[~front])) and np.all(np.isfinite(block[front]))
    cam = OpenCVCamera(fx_px=1000, fy_px=1000, cx_px=500, cy_px=500, image_size_px=(1000, 1000),
                       pixel_origin="center", distortion=OpenCVDistortion(k1=-0.1))
    uv, front_cv = project_opencv(pts, x0, np.eye(3), camera=cam)
    assert front_cv.tolist() == front.tolist() and np.all(np.isnan(uv[~front]))
    io = InteriorOrientation(principal_distance_mm=50.0, principal_point_mm=(0, 0), image_size_px=(1000, 1000),
                             pixel_size_mm=(0.01, 0.01), distortion=PhotogrammetricDistortion(k1_per_mm2=1e-4))
    m, front_m = predict_measured(pts, x0, np.eye(3), interior=io)
    assert front_m.tolist() == front.tolist() and np.all(np.isnan(m[~front])) and np.all(np.isfinite(m[front]))
    res, front_r = photogrammetric_residuals(np.zeros((4, 2)), pts, x0, np.eye(3), interior=io)
    assert front_r.tolist() == front.tolist() and np.all(np.isnan(res[~front]))


def test_gather_and_project_observations_equal_per_observation_projection():
    rng = np.random.default_rng(12)
    points = rng.uniform(-50, 50, size=(40, 3)) * [1, 1, 0.05]
    centers = np.column_stack([rng.uniform(-20, 20, size=(3, 2)), [500.0, 510.0, 490.0]])
    M = np.stack([M_opk_deg(*rng.uniform(-3, 3, size=3)) for _ in range(3)])
    img = rng.integers(0, 3, size=100)
    pts = rng.integers(0, 40, size=100)
    c = np.array([100.0, 101.0, 99.0])
    pp = np.array([[0.0, 0.1], [0.2, 0.0], [-0.1, -0.1]])
    got = project_observations(points, centers, M, image_index=img, point_index=pts, principal_distance_mm=c,
                               principal_point_mm=pp)
    want = project(points[pts], centers[img], M[img], principal_distance_mm=c[img], principal_point_mm=pp[img])
    np.testing.assert_array_equal(got.photo_mm, want.photo_mm)
    geom = gather_observations(points, centers, M, image_index=img, point_index=pts)
    np.testing.assert_array_equal(geom.R_photo_from_object, M[img])


# ------------------------------------------------------------------------------------------
# input errors


@pytest.mark.parametrize("args, message", [
    (dict(points_in_object=np.zeros(3)), r"points_in_object: expected shape \(N, 3\), got \(3,\)"),
    (dict(points_in_object=np.zeros((5, 2))), r"points_in_object: expected shape \(N, 3\), got \(5, 2\)"),
    (dict(center_in_object=np.zeros((2, 3))), r"center_in_object: expected shape \(3,\) or \(N, 3\) with N = 5, got \(2, 3\)"),
    (dict(R_photo_from_object=np.eye(2)),
     r"R_photo_from_object: expected shape \(3, 3\) or \(N, 3, 3\) with N = 5, got \(2, 2\)"),
    (dict(R_photo_from_object=np.diag([1.0, -1.0, 1.0])), r"R_photo_from_object has determinant -1.000000: it is a reflection"),
    (dict(R_photo_from_object=np.eye(3) * 1.01), r"R_photo_from_object is not orthonormal: max \|M\^T M - I\| = 0.0201"),
    (dict(principal_distance_mm=-120.0), r"principal_distance_mm: expected positive finite values, got -120.0"),
    (dict(principal_point_mm=np.zeros(3)), r"principal_point_mm: expected shape \(2,\) or \(N, 2\) with N = 5, got \(3,\)"),
])
def test_projection_input_errors_name_argument_and_shape(args, message):
    kw = dict(points_in_object=np.tile([0.0, 0.0, -10.0], (5, 1)), center_in_object=np.zeros(3),
              R_photo_from_object=np.eye(3), principal_distance_mm=120.0, principal_point_mm=(0, 0))
    kw.update(args)
    with pytest.raises(ValueError, match=message):
        project(kw.pop("points_in_object"), kw.pop("center_in_object"), kw.pop("R_photo_from_object"), **kw)


def test_per_observation_rotation_error_names_the_row():
    M = np.stack([np.eye(3), np.eye(3), np.diag([1.0, 1.0, -1.0])])
    with pytest.raises(ValueError, match=r"R_photo_from_object\[2\] has determinant -1"):
        project(np.zeros((3, 3)), np.ones(3), M, principal_distance_mm=1.0, principal_point_mm=(0, 0))


def test_index_and_model_errors():
    with pytest.raises(IndexError, match=r"point_index\[1\] = 7 is outside 0..4 \(rows of points_in_object\)"):
        gather_observations(np.zeros((5, 3)), np.zeros((2, 3)), np.stack([np.eye(3)] * 2), image_index=[0, 1],
                            point_index=[0, 7])
    with pytest.raises(TypeError, match=r"image_index: expected integers, got dtype float64"):
        gather_observations(np.zeros((5, 3)), np.zeros((2, 3)), np.stack([np.eye(3)] * 2), image_index=[0.0, 1.0],
                            point_index=[0, 1])
    with pytest.raises(ValueError, match=r"R_photo_from_object: expected shape \(I, 3, 3\) with I = 2"):
        gather_observations(np.zeros((5, 3)), np.zeros((2, 3)), np.stack([np.eye(3)] * 3), image_index=[0],
                            point_index=[0])
    io = InteriorOrientation(principal_distance_mm=50.0, principal_point_mm=(0, 0), image_size_px=(100, 100),
                             pixel_size_mm=(0.01, 0.01))
    with pytest.raises(ValueError, match=r"measured_mm: expected shape \(N, 2\) with N = 2"):
        photogrammetric_residuals(np.zeros((3, 2)), np.zeros((2, 3)), [0, 0, 10.0], np.eye(3), interior=io)
    with pytest.raises(TypeError, match=r"interior: expected an InteriorOrientation, got OpenCVCamera"):
        predict_measured(np.zeros((2, 3)), [0, 0, 10.0], np.eye(3),
                         interior=OpenCVCamera(fx_px=1, fy_px=1, cx_px=0, cy_px=0, image_size_px=(1, 1),
                                               pixel_origin="center"))
    with pytest.raises(ValueError, match=r"tangent_jacobian: expected shape \(3, k\) or \(N, 3, k\) with N = 4"):
        chain_rotation_jacobian(np.zeros((4, 2, 3)), np.zeros((2, 3)))


# ------------------------------------------------------------------------------------------
# Jacobians of the ideal projection


def test_projection_jacobians_against_central_differences():
    rng = np.random.default_rng(13)
    X, X0, M = random_geometry(rng, 200)
    c, pp = 24.0, np.array([0.05, -0.03])
    jac = project_with_jacobians(X, X0, M, principal_distance_mm=c, principal_point_mm=pp)
    np.testing.assert_array_equal(jac.photo_mm, project(X, X0, M, principal_distance_mm=c, principal_point_mm=pp)[0])

    def f(**kw):
        args = dict(points_in_object=X, center_in_object=X0, R_photo_from_object=M, principal_distance_mm=c,
                    principal_point_mm=pp)
        args.update(kw)
        return project(args.pop("points_in_object"), args.pop("center_in_object"),
                       args.pop("R_photo_from_object"), **args).photo_mm

    assert rel_err(jac.d_rotation, central(lambda d: f(R_photo_from_object=rotated(M, d)), np.zeros((200, 3)), 1e-6)) < 1e-7
    assert rel_err(jac.d_center, central(lambda x: f(center_in_object=x), X0, 1e-5)) < 1e-7
    assert rel_err(jac.d_point, central(lambda x: f(points_in_object=x), X, 1e-5)) < 1e-7
    io = np.tile([c, *pp], (200, 1))
    num = central(lambda p: f(principal_distance_mm=p[:, 0], principal_point_mm=p[:, 1:]), io, 1e-5)
    assert rel_err(jac.d_interior, num) < 1e-8
    np.testing.assert_allclose(jac.d_center, -jac.d_point)


def test_rotation_increment_sign():
    # the increment is a rotation of the photo frame: turning the camera by +delta about its own
    # z axis (R <- R Exp(delta e3), M <- Exp(-delta e3) M) turns the image the other way:
    # x' = x + delta y, y' = y - delta x; the point at (30, 0) mm moves to (30, -30 delta)
    X = np.array([[30.0, 0.0, 0.0]])
    kw = dict(principal_distance_mm=100.0, principal_point_mm=(0, 0))
    jac = project_with_jacobians(X, [0, 0, 100.0], np.eye(3), **kw)
    np.testing.assert_allclose(jac.photo_mm, [[30.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(jac.d_rotation[0, :, 2], [0.0, -30.0], atol=1e-12)
    delta = 1e-5
    turned = [project(X, [0, 0, 100.0], Rotation.from_rotvec([0, 0, s * delta]).as_matrix().T, **kw).photo_mm
              for s in (1, -1)]  # M = (R Exp(s delta e3))^T with R = I
    np.testing.assert_allclose((turned[0] - turned[1]) / (2 * delta), jac.d_rotation[:, :, 2], atol=1e-8)


def test_chain_rule_to_angle_parameters():
    # omega-phi-kappa in degrees: J(p) built numerically from the definition
    # R(p + dp) = R(p) Exp(J dp), then d(x, y)/dp = d_rotation @ J against direct differences
    rng = np.random.default_rng(14)
    n = 50
    angles = rng.uniform([-30, -30, -180], [30, 30, 180], size=(n, 3))
    M = np.stack([M_opk_deg(*a) for a in angles])
    X0 = rng.uniform(-10, 10, size=(n, 3))
    v = np.column_stack([rng.uniform(-0.4, 0.4, size=(n, 2)), -np.ones(n)])
    X = X0 + np.einsum("nji,nj->ni", M, v) * 20.0
    kw = dict(principal_distance_mm=50.0, principal_point_mm=(0.0, 0.0))
    jac = project_with_jacobians(X, X0, M, **kw)
    h = 1e-5
    J = np.zeros((n, 3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        for k in range(n):
            R0, Rp, Rm = M[k].T, M_opk_deg(*(angles[k] + e)).T, M_opk_deg(*(angles[k] - e)).T
            J[k, :, j] = (Rotation.from_matrix(R0.T @ Rp).as_rotvec() - Rotation.from_matrix(R0.T @ Rm).as_rotvec()) / (2 * h)
    d_angles = chain_rotation_jacobian(jac.d_rotation, J)
    num = central(lambda a: project(X, X0, np.stack([M_opk_deg(*r) for r in a]), **kw).photo_mm, angles, h)
    assert rel_err(d_angles, num) < 1e-7


def test_rotation_parameter_jacobian_with_ba_rotation():
    from ba.conventions import rotation
    rng = np.random.default_rng(15)
    n = 40
    kw = dict(principal_distance_mm=50.0, principal_point_mm=(0.0, 0.0))
    for name, unit, params in [("omega-phi-kappa", "deg", rng.uniform([-30, -30, -180], [30, 30, 180], size=(n, 3))),
                               ("kappa-phi-omega", "gon", rng.uniform(-50, 50, size=(n, 3))),
                               ("rotation-vector", "rad", rng.uniform(-1, 1, size=(n, 3)))]:
        M = rotation.to_matrix(params, name, unit=unit)
        if name == "omega-phi-kappa":  # the two modules agree on M, not only on its derivative
            np.testing.assert_allclose(M, np.stack([M_opk_deg(*a) for a in params]), atol=1e-14)
        X0 = rng.uniform(-10, 10, size=(n, 3))
        v = np.column_stack([rng.uniform(-0.4, 0.4, size=(n, 2)), -np.ones(n)])
        X = X0 + np.einsum("nji,nj->ni", M, v) * 20.0
        jac = project_with_jacobians(X, X0, M, **kw)
        got = rotation_parameter_jacobian(jac.d_rotation, params, name, unit=unit)
        def photo(p, X=X, X0=X0, name=name, unit=unit):
            return project(X, X0, rotation.to_matrix(p, name, unit=unit), **kw).photo_mm

        num = central(photo, params, 1e-6)
        assert rel_err(got, num) < 1e-6, name


# ------------------------------------------------------------------------------------------
# photogrammetric observation model


@pytest.fixture(scope="module")
def distorted_block():
    rng = np.random.default_rng(16)
    io = c4040z_like()
    X, X0, M = random_geometry(rng, 150, half_field=0.45)
    measured = predict_measured(X, X0, M, interior=io).photo_mm + rng.normal(0, 0.0005, size=(150, 2))
    return io, X, X0, M, measured


def _replace_io(io, *, c=None, pp=None, dist=None):
    return dataclasses.replace(io, principal_distance_mm=io.principal_distance_mm if c is None else c,
                               principal_point_mm=io.principal_point_mm if pp is None else tuple(pp),
                               distortion=io.distortion if dist is None else dist)


def test_predicted_measured_points_have_zero_residual(distorted_block):
    io, X, X0, M, _ = distorted_block
    m, front = predict_measured(X, X0, M, interior=io)
    assert front.all()
    res, _ = photogrammetric_residuals(m, X, X0, M, interior=io)
    np.testing.assert_allclose(res, 0.0, atol=1e-12)
    # and it is the ideal projection moved by the distortion, not the same point
    ideal = project(X, X0, M, principal_distance_mm=io.principal_distance_mm, principal_point_mm=io.principal_point_mm)
    assert np.max(np.abs(m - ideal.photo_mm)) > 0.1  # mm: tens of pixels


def _io_param_jacobians(model, io, step_mm):
    """Central differences of model(io) w.r.t. (c, x0, y0) and the seven distortion parameters."""
    c, (x0, y0) = io.principal_distance_mm, io.principal_point_mm
    h = step_mm
    d_interior = np.stack([
        (model(_replace_io(io, c=c + h)) - model(_replace_io(io, c=c - h))) / (2 * h),
        (model(_replace_io(io, pp=(x0 + h, y0))) - model(_replace_io(io, pp=(x0 - h, y0)))) / (2 * h),
        (model(_replace_io(io, pp=(x0, y0 + h))) - model(_replace_io(io, pp=(x0, y0 - h)))) / (2 * h),
    ], axis=-1)
    p0 = io.distortion.parameters
    r = 4.6  # mm, half-diagonal of the format: each step moves a point by up to about step_mm
    steps = step_mm / np.array([r**3, r**5, r**7, r**2, r**2, r, r])
    cols = []
    for j in range(7):
        e = np.zeros(7)
        e[j] = steps[j]
        up = _replace_io(io, dist=PhotogrammetricDistortion.from_parameters(p0 + e))
        dn = _replace_io(io, dist=PhotogrammetricDistortion.from_parameters(p0 - e))
        cols.append((model(up) - model(dn)) / (2 * steps[j]))
    return d_interior, np.stack(cols, axis=-1)


def test_photogrammetric_residual_jacobians_against_central_differences(distorted_block):
    io, X, X0, M, measured = distorted_block
    jac = photogrammetric_residuals_with_jacobians(measured, X, X0, M, interior=io)
    np.testing.assert_array_equal(jac.residual_mm, photogrammetric_residuals(measured, X, X0, M, interior=io)[0])

    def f(X=X, X0=X0, M=M, io=io):
        return photogrammetric_residuals(measured, X, X0, M, interior=io).residual_mm

    n = len(X)
    assert rel_err(jac.d_rotation, central(lambda d: f(M=rotated(M, d)), np.zeros((n, 3)), 1e-6)) < 1e-7
    assert rel_err(jac.d_center, central(lambda x: f(X0=x), X0, 1e-5)) < 1e-7
    assert rel_err(jac.d_point, central(lambda x: f(X=x), X, 1e-5)) < 1e-7
    d_interior, d_distortion = _io_param_jacobians(lambda i: f(io=i), io, 1e-5)
    assert rel_err(jac.d_interior, d_interior) < 1e-7
    for j, name in enumerate(PhotogrammetricDistortion.PARAMETER_NAMES):
        assert rel_err(jac.d_distortion[:, :, j], d_distortion[:, :, j]) < 1e-6, name


def test_predict_measured_jacobians_against_central_differences(distorted_block):
    io, X, X0, M, _ = distorted_block
    jac = predict_measured_with_jacobians(X, X0, M, interior=io)
    np.testing.assert_array_equal(jac.measured_mm, predict_measured(X, X0, M, interior=io).photo_mm)

    def f(X=X, X0=X0, M=M, io=io):
        return predict_measured(X, X0, M, interior=io).photo_mm

    # steps move the points by ~1e-4 mm, so the 1e-12 mm tolerance of the inverse costs < 1e-8
    n = len(X)
    assert rel_err(jac.d_rotation, central(lambda d: f(M=rotated(M, d)), np.zeros((n, 3)), 1e-5)) < 1e-6
    assert rel_err(jac.d_center, central(lambda x: f(X0=x), X0, 1e-4)) < 1e-6
    assert rel_err(jac.d_point, central(lambda x: f(X=x), X, 1e-4)) < 1e-6
    d_interior, d_distortion = _io_param_jacobians(lambda i: f(io=i), io, 1e-4)
    assert rel_err(jac.d_interior, d_interior) < 1e-6
    np.testing.assert_allclose(jac.d_interior[:, :, 1:], np.broadcast_to(np.eye(2), (n, 2, 2)), atol=1e-12)
    for j, name in enumerate(PhotogrammetricDistortion.PARAMETER_NAMES):
        assert rel_err(jac.d_distortion[:, :, j], d_distortion[:, :, j]) < 1e-6, name


# ------------------------------------------------------------------------------------------
# OpenCV observation model against cv2.projectPoints


def _cv2_project(X, X0, M, camera_matrix, dist_coeffs):
    """cv2.projectPoints with rvec/tvec from our M and X0 through diag(1, -1, -1) (CONVENTIONS.md)."""
    R_cv = D_CAMERA_FROM_PHOTO @ M
    rvec, _ = cv2.Rodrigues(R_cv)
    tvec = -R_cv @ X0
    uv, jac = cv2.projectPoints(X, rvec, tvec, camera_matrix, dist_coeffs)
    return uv.reshape(-1, 2), jac, R_cv, tvec


def _random_cameras(rng, n):
    cams = []
    for origin in ["center", "corner"] * (n // 2):
        w, h = int(rng.integers(1000, 8000)), int(rng.integers(1000, 6000))
        f = rng.uniform(0.8, 3.0) * w
        cams.append(OpenCVCamera(
            fx_px=f, fy_px=f * rng.uniform(0.98, 1.02), cx_px=w / 2 + rng.uniform(-30, 30),
            cy_px=h / 2 + rng.uniform(-30, 30), image_size_px=(w, h), pixel_origin=origin,
            distortion=OpenCVDistortion(k1=rng.uniform(-0.3, 0.3), k2=rng.uniform(-0.2, 0.2),
                                        p1=rng.uniform(-2e-3, 2e-3), p2=rng.uniform(-2e-3, 2e-3),
                                        k3=rng.uniform(-0.05, 0.05))))
    return cams


def test_opencv_projection_matches_cv2_projectPoints():
    rng = np.random.default_rng(17)
    for cam in _random_cameras(rng, 6):
        X0 = rng.uniform(-100, 100, size=3)
        M = Rotation.random(random_state=rng).as_matrix()
        v = np.column_stack([rng.uniform(-0.5, 0.5, size=(500, 2)), -np.ones(500)])
        X = X0 + (v @ M) * rng.uniform(2, 80, size=(500, 1))  # rows of R v = M^T v
        uv, front = project_opencv(X, X0, M, camera=cam)
        assert front.all()
        # cv2's principal point is centre-origin: the COLMAP-style camera is shifted explicitly
        cv_cam = cam.with_pixel_origin("center")
        expected, _, _, _ = _cv2_project(X, X0, M, cv_cam.camera_matrix, cam.distortion.coefficients)
        expected = expected + (0.5 if cam.pixel_origin == "corner" else 0.0)
        np.testing.assert_allclose(uv, expected, rtol=0, atol=1e-9)


def test_opencv_pose_conversion():
    rng = np.random.default_rng(18)
    M = Rotation.random(4, random_state=rng).as_matrix()
    X0 = rng.uniform(-100, 100, size=(4, 3))
    R, t = opencv_pose_from_photo_pose(M, X0)
    np.testing.assert_allclose(R, D_CAMERA_FROM_PHOTO @ M, atol=1e-15)
    np.testing.assert_allclose(t, -np.einsum("nij,nj->ni", D_CAMERA_FROM_PHOTO @ M, X0), atol=1e-12)
    M_back, X0_back = photo_pose_from_opencv_pose(R, t)
    np.testing.assert_allclose(M_back, M, atol=1e-15)
    np.testing.assert_allclose(X0_back, X0, atol=1e-12)
    R1_, t1 = opencv_pose_from_photo_pose(M[0], X0[0])
    assert R1_.shape == (3, 3) and t1.shape == (3,)
    with pytest.raises(ValueError, match=r"center_in_object: expected shape \(4, 3\)"):
        opencv_pose_from_photo_pose(M, X0[:2])


def test_opencv_jacobians_against_central_differences_and_cv2():
    rng = np.random.default_rng(19)
    cam = _random_cameras(rng, 2)[0]
    n = 120
    X0 = rng.uniform(-100, 100, size=3)
    M = Rotation.random(random_state=rng).as_matrix()
    v = np.column_stack([rng.uniform(-0.5, 0.5, size=(n, 2)), -np.ones(n)])
    X = X0 + (v @ M) * rng.uniform(5, 50, size=(n, 1))
    jac = project_opencv_with_jacobians(X, X0, M, camera=cam)

    def f(X=X, X0=X0, M=M, cam=cam):
        return project_opencv(X, X0, M, camera=cam).pixel_px

    X0s = np.tile(X0, (n, 1))
    Ms = np.broadcast_to(M, (n, 3, 3))
    assert rel_err(jac.d_rotation, central(lambda d: f(M=rotated(Ms, d)), np.zeros((n, 3)), 1e-6)) < 1e-7
    assert rel_err(jac.d_center, central(lambda x: f(X0=x), X0s, 1e-5)) < 1e-7
    assert rel_err(jac.d_point, central(lambda x: f(X=x), X, 1e-5)) < 1e-7
    for j, name in enumerate(OpenCVCamera.INTRINSIC_NAMES):
        h = 1e-3
        num = (f(cam=dataclasses.replace(cam, **{name: getattr(cam, name) + h}))
               - f(cam=dataclasses.replace(cam, **{name: getattr(cam, name) - h}))) / (2 * h)
        assert rel_err(jac.d_intrinsics[:, :, j], num) < 1e-7, name
    for j, name in enumerate(OpenCVDistortion.PARAMETER_NAMES):
        e = np.zeros(len(OpenCVDistortion.PARAMETER_NAMES))
        e[j] = 1e-6
        num = (f(cam=dataclasses.replace(cam, distortion=OpenCVDistortion.from_coefficients(cam.distortion.coefficients + e)))
               - f(cam=dataclasses.replace(cam, distortion=OpenCVDistortion.from_coefficients(cam.distortion.coefficients - e)))
               ) / 2e-6
        assert rel_err(jac.d_distortion[:, :, j], num) < 1e-7, name

    # cv2's own Jacobian (rows u0, v0, u1, v1, ...; columns rvec, tvec, fx, fy, cx, cy, k1, k2, p1, p2, k3)
    _, cv_jac, R_cv, _ = _cv2_project(X, X0, M, cam.with_pixel_origin("center").camera_matrix,
                                      cam.distortion.coefficients)
    cv_jac = cv_jac.reshape(n, 2, 10 + len(OpenCVDistortion.PARAMETER_NAMES))
    np.testing.assert_allclose(jac.d_intrinsics, cv_jac[:, :, 6:10], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(jac.d_distortion, cv_jac[:, :, 10:], rtol=1e-9, atol=1e-6)
    d_tvec = cv_jac[:, :, 3:6]  # X_cam = R X + t, so d/dX = d/dt R and d/dX0 = -d/dt R
    np.testing.assert_allclose(jac.d_point, d_tvec @ R_cv, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(jac.d_center, -d_tvec @ R_cv, rtol=1e-9, atol=1e-9)


def test_photogrammetric_and_opencv_models_agree_through_the_frame_conversion():
    # without distortion the two chains are the same camera: photo mm -> corner pixels equals the
    # converted OpenCV camera (COLMAP origin) equals cv2.projectPoints + 0.5 px
    rng = np.random.default_rng(20)
    io = InteriorOrientation(principal_distance_mm=35.0, principal_point_mm=(0.11, -0.07), image_size_px=(6000, 4000),
                             pixel_size_mm=(0.0039, 0.0040))
    X, X0, M = random_geometry(rng, 300, half_field=0.3)
    photo = project(X, X0, M, principal_distance_mm=35.0, principal_point_mm=(0.11, -0.07)).photo_mm
    pixels = io.pixel_from_photo(photo)  # corner origin
    cam = opencv_camera_from_interior_orientation(io, pixel_origin="corner").camera
    np.testing.assert_allclose(project_opencv(X, X0, M, camera=cam).pixel_px, pixels, rtol=0, atol=1e-9)
    cv_cam = cam.with_pixel_origin("center")
    # every observation has its own pose here: one cv2 call per row
    expected = np.vstack([_cv2_project(X[k:k + 1], X0[k], M[k], cv_cam.camera_matrix, np.zeros(5))[0]
                          for k in range(300)])
    np.testing.assert_allclose(expected + 0.5, pixels, rtol=0, atol=1e-9)

    # with the C4040Z's distortion the two models differ by at most the reported fit residual
    io = c4040z_like()
    io = dataclasses.replace(io, distortion=dataclasses.replace(io.distortion, skew=0.0))
    fit = opencv_camera_from_interior_orientation(io, pixel_origin="corner")
    X, X0, M = random_geometry(rng, 400, half_field=0.35)
    measured_px = io.pixel_from_photo(predict_measured(X, X0, M, interior=io).photo_mm)
    inside = np.all((measured_px >= 0) & (measured_px <= io.image_size_px), axis=1)
    diff = np.hypot(*(project_opencv(X, X0, M, camera=fit.camera).pixel_px - measured_px)[inside].T)
    assert inside.sum() > 300 and np.max(diff) <= fit.max_px * 1.01


# ------------------------------------------------------------------------------------------
# DBAT, Strasbourg block (tests/data/dbat_sxb.toml, from result/report.txt and markpts.txt)


@pytest.fixture(scope="module")
def sxb():
    d = tomllib.loads((DATA / "dbat_sxb.toml").read_text())
    cam = d["camera"]
    io = InteriorOrientation.from_dbat(principal_distance_mm=cam["principal_distance_mm"],
                                       pp_from_top_left_mm=cam["pp_from_top_left_mm"],
                                       image_size_px=cam["image_size_px"], pixel_size_mm=cam["pixel_size_mm"])
    angles = np.array([[p["omega_deg"], p["phi_deg"], p["kappa_deg"]] for p in d["photo"]])
    centers = np.array([p["center_in_object"] for p in d["photo"]])
    assert [p["id"] for p in d["photo"]] == [1, 2, 3, 4, 5]
    table = np.array(d["points"]["posterior"])
    ids, points = table[:, 0].astype(int), table[:, 1:]
    marks = np.array(d["marks"]["rows"])
    mark_ids, mark_images = marks[:, 0].astype(int), marks[:, 1].astype(int)
    row_of = {pid: k for k, pid in enumerate(ids)}
    point_index = np.array([row_of[i] for i in mark_ids])
    image_index = mark_images - 1
    pixel_mm = cam["pixel_size_mm"][0]

    def residual_px(angles, centers, points, pixel_origin="corner"):
        M = np.stack([M_opk_deg(*a) for a in angles])
        geom = gather_observations(points, centers, M, image_index=image_index, point_index=point_index)
        measured = io.photo_from_pixel(marks[:, 2:4], pixel_origin=pixel_origin)
        # DBAT: residual = projection - measured (no distortion here), in mm; / pixel size -> px
        return photogrammetric_residuals(measured, *geom, interior=io).residual_mm / pixel_mm

    r = residual_px(angles, centers, points)

    # How far can the printed inputs move a residual? First-order worst case, per component:
    #   posterior X, Y, Z printed to 1 mm: +-0.5 mm each; at c = 123.94 mm and ~1777 m above
    #   the ground (scale ~1:14,350) 0.5 mm is 0.006 px, from X and from Y (kappa ~ +-90 deg mixes
    #   them), Z adds a little off-centre: ~0.008 px per component;
    #   angles printed to 1e-6 deg (+-5e-7 deg = 8.7e-9 rad: 1e-6 mm = 2e-4 px) and centres to
    #   1e-6 m: negligible but included. Marks and camera are DBAT's inputs, exact.
    M = np.stack([M_opk_deg(*a) for a in angles])
    geom = gather_observations(points, centers, M, image_index=image_index, point_index=point_index)
    jac = project_with_jacobians(*geom, principal_distance_mm=io.principal_distance_mm,
                                 principal_point_mm=io.principal_point_mm)
    bound = (np.abs(jac.d_point).sum(-1) * 0.5e-3 + np.abs(jac.d_center).sum(-1) * 0.5e-6) / pixel_mm
    for i in range(5):
        for j in range(3):
            a = angles.copy()
            a[i, j] += 5e-7
            bound += np.abs(residual_px(a, centers, points) - r)
    return dict(r=r, bound=bound, ids=mark_ids, images=mark_images, ref=d["reference"], residual_px=residual_px,
                angles=angles, centers=centers, points=points)


PRINT_ROUNDING_PX = 0.0005  # the report prints residual statistics to 1e-3 px


def test_dbat_maximum_mark_residual(sxb):
    r, bound, ref = sxb["r"], sxb["bound"], sxb["ref"]
    norm = np.hypot(r[:, 0], r[:, 1])  # a mark residual is the length of (rx, ry)
    k = int(np.argmax(norm))
    assert (sxb["ids"][k], sxb["images"][k]) == (ref["max_mark_residual_point"], ref["max_mark_residual_photo"])
    tol = np.linalg.norm(bound[k]) + PRINT_ROUNDING_PX
    print(f"\nDBAT mark 563 on photo 5: computed {norm[k]:.4f} px, printed {ref['max_mark_residual_px']} px, "
          f"tolerance {tol:.4f} px")
    assert 0.008 < tol < 0.015  # the estimate above
    assert abs(norm[k] - ref["max_mark_residual_px"]) <= tol
    # DBAT's maximum is over all 1196 marks, so none of the control marks may exceed it
    assert np.all(norm <= ref["max_mark_residual_px"] + np.linalg.norm(bound, axis=1) + PRINT_ROUNDING_PX)


def test_dbat_point_rms_is_over_the_residual_length(sxb):
    r, bound, ref, ids = sxb["r"], sxb["bound"], sxb["ref"], sxb["ids"]
    sel = ids == ref["max_point_rms_point"]
    assert sel.sum() == ref["max_point_rms_images"]
    n = sel.sum()
    rms_length = math.sqrt(np.mean(np.sum(r[sel] ** 2, axis=1)))  # sqrt(mean over images of rx² + ry²)
    rms_component = math.sqrt(np.mean(r[sel] ** 2))  # sqrt(mean over the 2n components)
    tol = np.linalg.norm(bound[sel]) / math.sqrt(n) + PRINT_ROUNDING_PX
    print(f"DBAT point 590 over 2 images: RMS of residual length {rms_length:.4f} px, RMS over components "
          f"{rms_component:.4f} px, printed {ref['max_point_rms_px']} px, tolerance {tol:.4f} px")
    assert abs(rms_length - ref["max_point_rms_px"]) <= tol
    assert abs(rms_component - ref["max_point_rms_px"]) > 30 * tol  # DBAT's RMS is not per component
    # 590 is the largest of the 16 control and check points, as the report says of all points
    per_point = {pid: math.sqrt(np.mean(np.sum(r[ids == pid] ** 2, axis=1))) for pid in np.unique(ids)}
    assert max(per_point, key=per_point.get) == ref["max_point_rms_point"]


def test_dbat_marks_are_corner_origin(sxb):
    # with OpenCV's pixel centre at (0, 0) the marks would move by half a pixel and the maximum
    # residual would no longer be DBAT's
    r = sxb["residual_px"](sxb["angles"], sxb["centers"], sxb["points"], pixel_origin="center")
    norm = np.hypot(r[:, 0], r[:, 1])
    k = (sxb["ids"] == 563) & (sxb["images"] == 5)
    assert abs(norm[k][0] - sxb["ref"]["max_mark_residual_px"]) > 0.2
