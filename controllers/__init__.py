"""The paper's objects: weights and dilations, Hong's and the modified Hong's
controllers, the HOST extended closed loop, plants and scenarios."""

from controllers.arith.floats import components, numpy_namespace, stack

from .homogeneity import Face, Weights, faces
from .hong import ChainData, ControllerTerms, Exponents, Hong
from .modified_hong import ModifiedHong, ModifiedHongV
from .validation import InvalidParameterError

CONTROLLERS = {cls.name: cls for cls in (Hong, ModifiedHong, ModifiedHongV)}


def make_controller(name: str, r: int, gains):
    """The controller called ``name`` (one of :data:`CONTROLLERS`) of order ``r`` with gains ``l_1..l_r``."""
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise InvalidParameterError(f"`controller` must be one of {', '.join(CONTROLLERS)}, got {name!r}.") from None
    return cls(r, gains)


__all__ = [
    "CONTROLLERS",
    "ChainData",
    "ControllerTerms",
    "Exponents",
    "Face",
    "Hong",
    "InvalidParameterError",
    "ModifiedHong",
    "ModifiedHongV",
    "Weights",
    "components",
    "faces",
    "make_controller",
    "numpy_namespace",
    "stack",
]
