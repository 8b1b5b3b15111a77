"""A block with cameras in the OpenCV form: what it accepts, and its pinhole form for what
works in photo coordinates."""

import numpy as np
import pytest

from ba.block import Block, Images, Observations, Points
from ba.geometry.camera import InteriorOrientation, OpenCVCamera, OpenCVDistortion
from ba.geometry.projection import pinhole_px


def _block(**changes):
    cam = OpenCVCamera(fx_px=1000.0, fy_px=1000.0, cx_px=320.0, cy_px=240.0, image_size_px=(640, 480),
                       pixel_origin="corner", model="RADIAL", distortion=OpenCVDistortion(k1=-0.1, k2=0.02))
    images = Images.build(["a", "b"], ["c1", "c1"], [[0, 0, 10], [1, 0, 10]], np.zeros((2, 3)))
    points = Points.build(["p"], coordinates=[[0.5, 0.2, 0.0]])
    obs = Observations.build([0, 1], [0, 0], [[400.0, 300.0], [100.0, 50.0]], 1.0)
    fields = dict(cameras={"c1": cam}, images=images, points=points, observations=obs)
    fields.update(changes)
    return Block(**fields)


def test_a_block_holds_cameras_in_the_opencv_form():
    block = _block(opencv_calibration=("f", "k1", "k2"))
    assert block.opencv_cameras() == {"c1": block.cameras["c1"]}
    with pytest.raises(ValueError, match=r"camera 'c1' is in the OpenCV form \(RADIAL\): the photogrammetric "
                                         r"self-calibration takes photogrammetric cameras"):
        block.interior_orientation("c1", needed_by="the photogrammetric self-calibration")


def test_the_opencv_camera_of_a_block_has_the_corner_origin():
    cam = OpenCVCamera(fx_px=1000.0, fy_px=1000.0, cx_px=320.0, cy_px=240.0, image_size_px=(640, 480), pixel_origin="center")
    with pytest.raises(ValueError, match=r"camera 'c1': an OpenCVCamera of a block has the block's pixel origin 'corner', "
                                         r"got 'center'"):
        _block(cameras={"c1": cam})


def test_opencv_calibration_names_parameters_of_the_models():
    with pytest.raises(ValueError, match=r"OpenCV calibration parameter 'p1' is a parameter of no camera's model \(RADIAL\)"):
        _block(opencv_calibration=("f", "p1"))
    with pytest.raises(ValueError, match=r"OpenCV calibration parameter 'c' is not one of f, fx, fy"):
        _block(opencv_calibration=("c",))


def test_the_pinhole_form_has_the_same_rays():
    block = _block()
    pin = block.pinhole_form()
    cam = pin.cameras["c1"]
    assert isinstance(cam, InteriorOrientation) and not np.any(cam.distortion.parameters)
    np.testing.assert_allclose(pinhole_px(cam), pinhole_px(block.cameras["c1"]), rtol=1e-14)
    # the marks freed of the distortion: distorted again, they are the measured ones
    oc = block.cameras["c1"]
    xn = (pin.observations.pixel_px - [oc.cx_px, oc.cy_px]) / [oc.fx_px, oc.fy_px]
    np.testing.assert_allclose(oc.pixel_from_normalized(xn), block.observations.pixel_px, rtol=0, atol=1e-9)
    assert _block(cameras={"c1": cam}).pinhole_form().cameras["c1"] is cam  # nothing to do


def test_points_carry_their_colours():
    pts = Points.build(["a", "b"], colour_rgb=[[1, 2, 3], [255, 0, 0]])
    assert pts.colour_rgb is not None and pts.colour_rgb.dtype == np.uint8
    assert pts.colour_rgb.tolist() == [[1, 2, 3], [255, 0, 0]]
    assert Points.build(["a"]).colour_rgb is None
    with pytest.raises(ValueError, match=r"points.colour_rgb: expected \(1, 3\) integers 0-255 \(red, green, blue\)"):
        Points.build(["a"], colour_rgb=[[1, 2, 300]])
