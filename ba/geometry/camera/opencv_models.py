"""The parameter sets of a camera in the OpenCV form, by COLMAP's names of its camera models.

A model says which of ``OpenCVCamera``'s values are parameters (the others are 0) and in
which order COLMAP lists them; a model with one focal length ``f`` has ``fx = fy = f``. COLMAP
calls SIMPLE_RADIAL's one coefficient ``k``: it is ``k1`` here. These are exactly the models
whose projection is ``OpenCVDistortion`` of the ideal normalised point; COLMAP's fisheye and
thin-prism models are not among them.
"""

from __future__ import annotations

from collections.abc import Iterable

from ba.errors import InputError

__all__ = ["OPENCV_MODELS", "INTRINSICS", "DEFAULT_MODEL", "model_parameters", "intrinsic_index", "parameters_of_models"]

#: model name -> its parameters in COLMAP's order (``f``: fx = fy; ``k1`` is SIMPLE_RADIAL's ``k``)
OPENCV_MODELS: dict[str, tuple[str, ...]] = {
    "SIMPLE_PINHOLE": ("f", "cx", "cy"),
    "PINHOLE": ("fx", "fy", "cx", "cy"),
    "SIMPLE_RADIAL": ("f", "cx", "cy", "k1"),
    "RADIAL": ("f", "cx", "cy", "k1", "k2"),
    "OPENCV": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"),
    "FULL_OPENCV": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
}

#: the values of every camera in the OpenCV form, in this order wherever the package holds
#: them as one vector (px for the first four, dimensionless for the distortion, OpenCV's order)
INTRINSICS = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")

#: the model of an ``OpenCVCamera`` made without one: every value a parameter
DEFAULT_MODEL = "FULL_OPENCV"


def model_parameters(model: str) -> tuple[str, ...]:
    """The parameters of ``model``; an unknown name is refused with the names there are."""
    try:
        return OPENCV_MODELS[model]
    except KeyError:
        raise InputError(f"camera model {model!r} is not one of the OpenCV-form models "
                         f"({', '.join(OPENCV_MODELS)})") from None


def parameters_of_models(models: Iterable[str]) -> tuple[str, ...]:
    """Every parameter that one of ``models`` has, in the order f, then ``INTRINSICS``'."""
    had = {n for model in set(models) for n in model_parameters(model)}
    return tuple(n for n in ("f", *INTRINSICS) if n in had)


def intrinsic_index(parameter: str) -> tuple[int, ...]:
    """The places in ``INTRINSICS`` of a model's parameter (``f`` is fx and fy)."""
    return (0, 1) if parameter == "f" else (INTRINSICS.index(parameter),)
