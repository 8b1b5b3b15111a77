"""The OpenCV form's camera models (COLMAP's names), their parameter vectors and the exact
pinhole interior orientation of a camera in that form."""

import numpy as np
import pytest

from ba.geometry.camera import OPENCV_MODELS, OpenCVCamera, OpenCVDistortion, pinhole_interior_orientation
from ba.geometry.projection import corrected_marks_px, pinhole_px

PARAMS = {
    "SIMPLE_PINHOLE": [1200.0, 640.5, 480.25],
    "PINHOLE": [1200.0, 1180.0, 640.5, 480.25],
    "SIMPLE_RADIAL": [1200.0, 640.5, 480.25, -0.12],
    "RADIAL": [1200.0, 640.5, 480.25, -0.12, 0.03],
    "OPENCV": [1200.0, 1180.0, 640.5, 480.25, -0.12, 0.03, 1e-3, -2e-3],
    "FULL_OPENCV": [1200.0, 1180.0, 640.5, 480.25, -0.12, 0.03, 1e-3, -2e-3, 0.01, 0.02, -0.01, 0.005],
}


@pytest.mark.parametrize("model", list(OPENCV_MODELS))
def test_params_round_trip_for_every_model(model):
    cam = OpenCVCamera.from_params(model, PARAMS[model], image_size_px=(1280, 960), pixel_origin="corner")
    assert cam.model == model
    np.testing.assert_array_equal(cam.params, PARAMS[model])
    back = OpenCVCamera.from_params(model, cam.params, image_size_px=(1280, 960), pixel_origin="corner")
    assert back == cam


def test_a_model_refuses_what_it_has_not():
    with pytest.raises(ValueError, match=r"model RADIAL has no p1 \(its parameters are f, cx, cy, k1, k2\), got p1 = 0.001"):
        OpenCVCamera(fx_px=1000, fy_px=1000, cx_px=1, cy_px=1, image_size_px=(2, 2), pixel_origin="corner", model="RADIAL",
                     distortion=OpenCVDistortion(p1=1e-3))
    with pytest.raises(ValueError, match=r"model SIMPLE_PINHOLE has one focal length, got fx_px = 1000.0 and fy_px = 999.0"):
        OpenCVCamera(fx_px=1000, fy_px=999, cx_px=1, cy_px=1, image_size_px=(2, 2), pixel_origin="corner",
                     model="SIMPLE_PINHOLE")
    with pytest.raises(ValueError, match=r"camera model 'OPENCV_FISHEYE' is not one of the OpenCV-form models "
                                         r"\(SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV\)"):
        OpenCVCamera.from_params("OPENCV_FISHEYE", [1.0] * 8, image_size_px=(2, 2), pixel_origin="corner")
    with pytest.raises(ValueError, match=r"params: expected shape \(5,\)"):
        OpenCVCamera.from_params("RADIAL", [1.0] * 4, image_size_px=(2, 2), pixel_origin="corner")


@pytest.mark.parametrize("origin", ["corner", "center"])
def test_pinhole_interior_orientation_is_the_same_pinhole(origin):
    cam = OpenCVCamera.from_params("FULL_OPENCV", PARAMS["FULL_OPENCV"], image_size_px=(1280, 960), pixel_origin=origin)
    io = pinhole_interior_orientation(cam)
    np.testing.assert_allclose(pinhole_px(io), pinhole_px(cam), rtol=1e-14)
    corner = cam.with_pixel_origin("corner")
    assert pinhole_px(cam) == (corner.fx_px, corner.fy_px, corner.cx_px, corner.cy_px)


def test_marks_freed_of_the_distortion_are_the_pinhole_image():
    cam = OpenCVCamera.from_params("OPENCV", PARAMS["OPENCV"], image_size_px=(1280, 960), pixel_origin="corner")
    xn = np.random.default_rng(3).uniform(-0.4, 0.4, size=(50, 2))
    measured = cam.pixel_from_normalized(xn)
    ideal = corrected_marks_px(cam, measured)
    np.testing.assert_allclose(ideal, xn * [cam.fx_px, cam.fy_px] + [cam.cx_px, cam.cy_px], rtol=0, atol=1e-9)
