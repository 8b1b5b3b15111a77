"""A small synthetic block with cameras in the OpenCV form, one per image (as BAL's), for the
tests of the engine: a ring of images looking at a cloud of points, marks projected through
each camera exactly and then given noise of a known σ."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ba.block import Block, Images, Observations, Points
from ba.conventions.frames import rotation_object_from_camera
from ba.geometry.camera import OpenCVCamera, OpenCVDistortion
from ba.geometry.projection import camera_points, distorted_perspective

SIZE_PX = (1200, 900)


def _looking_at(center: np.ndarray, target: np.ndarray) -> np.ndarray:
    """M = R_photo_from_object of a camera at ``center`` that looks at ``target`` (y up)."""
    z_cam = (target - center) / np.linalg.norm(target - center)  # the camera frame's z looks forward
    x_cam = np.cross(z_cam, [0.0, 0.0, 1.0])
    x_cam /= np.linalg.norm(x_cam)
    y_cam = np.cross(z_cam, x_cam)
    R_object_from_camera = np.column_stack([x_cam, y_cam, z_cam])
    # M = R_photo_from_camera R_camera_from_object
    return np.diag([1.0, -1.0, -1.0]) @ R_object_from_camera.T


def opencv_scene(n_images: int = 8, n_points: int = 300, *, model: str = "RADIAL", sigma_px: float = 0.5,
                 seed: int = 1, shared: bool = False, estimate: tuple[str, ...] = ("f", "k1", "k2"),
                 perturb: float = 1.0) -> tuple[Block, Block]:
    """(the observed block, the true block): the observed one starts from poses, points and
    cameras perturbed by ``perturb`` times a small amount, its marks have noise σ ``sigma_px``;
    ``shared``: one camera for all images, else one per image."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-3.0, 3.0, size=(n_points, 3)) * [1.0, 1.0, 0.5]
    angle = np.linspace(0.0, 2 * np.pi, n_images, endpoint=False)
    centers = np.column_stack([12.0 * np.cos(angle), 12.0 * np.sin(angle), 3.0 + rng.uniform(-1, 1, n_images)])
    M = np.stack([_looking_at(c, rng.normal(scale=0.3, size=3)) for c in centers])
    cams, true_cams = {}, {}
    n_cams = 1 if shared else n_images
    for c in range(n_cams):
        f = 1000.0 + 30.0 * c
        k1, k2 = -0.12 + 0.01 * c, 0.03
        extra = {"p1": 4e-4, "p2": -3e-4} if model in ("OPENCV", "FULL_OPENCV") else {}
        if model == "FULL_OPENCV":
            extra.update(k3=0.01, k4=0.02, k5=-0.01, k6=0.004)
        dist = {"SIMPLE_PINHOLE": {}, "PINHOLE": {}, "SIMPLE_RADIAL": {"k1": k1}}.get(model, {"k1": k1, "k2": k2, **extra})
        fy = f * (1.01 if model in ("PINHOLE", "OPENCV", "FULL_OPENCV") else 1.0)
        true_cams[str(c)] = OpenCVCamera(fx_px=f, fy_px=fy, cx_px=600.3, cy_px=449.7, image_size_px=SIZE_PX,
                                         pixel_origin="corner", model=model, distortion=OpenCVDistortion(**dist))
        start_dist = {k: v * (1 + 0.05 * perturb) for k, v in dist.items()}
        cams[str(c)] = OpenCVCamera(fx_px=f * (1 + 0.01 * perturb), fy_px=fy * (1 + 0.01 * perturb), cx_px=600.3,
                                    cy_px=449.7, image_size_px=SIZE_PX, pixel_origin="corner", model=model,
                                    distortion=OpenCVDistortion(**start_dist))
    image_camera = [str(0 if shared else i) for i in range(n_images)]
    image, point = np.meshgrid(np.arange(n_images), np.arange(n_points), indexing="ij")
    image, point = image.ravel(), point.ravel()
    q = camera_points(M, centers, points, image, point)
    cam_of = np.array([0 if shared else i for i in range(n_images)])[image]
    intr = np.array([true_cams[str(c)].intrinsics for c in range(n_cams)])[cam_of]
    u, v = distorted_perspective(q[:, 0], q[:, 1], q[:, 2], *intr.T)
    inside = (q[:, 2] > 0) & (u > 0) & (u < SIZE_PX[0]) & (v > 0) & (v < SIZE_PX[1])
    image, point, uv = image[inside], point[inside], np.column_stack([u, v])[inside]
    noisy = uv + rng.normal(scale=sigma_px, size=uv.shape)
    ids_i, ids_p = [f"img{i}" for i in range(n_images)], [f"p{j}" for j in range(n_points)]

    def block(cameras, M_, centers_, points_, marks):
        images = Images.build(ids_i, image_camera, centers_, None, k=3)
        out = Block(cameras, images, Points.build(ids_p, coordinates=points_), Observations.build(image, point, marks, sigma_px),
                    opencv_calibration=estimate)
        return out.with_rotations(M_, "rotation-vector")

    R_noise = Rotation.from_rotvec(rng.normal(scale=2e-3 * perturb, size=(n_images, 3))).as_matrix()
    M_start = np.einsum("nij,njk->nik", M, R_noise)
    observed = block(cams, M_start, centers + rng.normal(scale=0.02 * perturb, size=centers.shape),
                     points + rng.normal(scale=0.02 * perturb, size=points.shape), noisy)
    truth = block(true_cams, M, centers, points, uv)
    assert np.allclose(rotation_object_from_camera(M)[:, :, 2] @ [0, 0, 1], rotation_object_from_camera(M)[:, 2, 2])
    return observed, truth
