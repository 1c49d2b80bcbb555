"""The hypotheses H1-H3 of Theorem 1, on the sphere of ``R^r`` (paper Theorem 1, docs/theory.md §2): their
conditions and their constants ``c`` (H1), ``V > 0`` (a synthesised ``V``), ``H2`` and ``v1`` (H3)."""

from __future__ import annotations

from fractions import Fraction

from controllers.arith.floats import numpy_namespace

from .specification import Constant, Sense, Specification, Sphere

__all__ = ["SPECIFICATIONS", "h1_inequality", "h1_parts", "h1_ratio", "h2_product", "h3_inequality"]

_1_2 = Fraction(1, 2)


def h1_parts(t, xp=numpy_namespace):
    """``(-V1dot, V1^{1/2})``: ``c`` is the minimum of their quotient over the sphere."""
    return -t.V1dot, xp.pow_abs(t.V1, _1_2)


def h1_ratio(t, xp=numpy_namespace):
    """``V1dot / V1^{1/2}``: negative where H1 holds; ``c = min_S (-h1_ratio)``."""
    num, den = h1_parts(t, xp)
    return -(num / den)


def h1_inequality(t, c: float, xp=numpy_namespace):
    """``V1dot + c V1^{1/2}``: H1 with rate ``c`` is ``<= 0`` on the sphere."""
    return t.V1dot + c * xp.pow_abs(t.V1, _1_2)


def h2_product(controller, t, xp=numpy_namespace):
    """``d_r V1 u0`` in the controller's factored form: H2 is ``<= 0`` on the sphere (the paper's Theorem 1
    (ii) has the sign reversed, docs/theory.md §9.2)."""
    return controller.drV1_u0(t, xp)


def h3_inequality(t, v1: float, xp=numpy_namespace):
    """``|d_r V1| - v1``: H3 with bound ``v1`` is ``<= 0`` on the sphere."""
    return xp.abs(t.drV1) - v1


_R = Sphere.STATE

SPECIFICATIONS = (
    Specification(Constant.C, Sense.MIN, _R, lambda t, p, xp: h1_parts(t, xp), lemmas=("floor",), threshold=0.0),
    Specification(Constant.POSITIVITY, Sense.MIN, _R, lambda t, p, xp: (t.V0, None), lemmas=(), threshold=0.0),
    Specification(
        Constant.H2,
        Sense.MAX,
        _R,
        lambda t, p, xp: (h2_product(p.controller, t, xp), None),
        lemmas=("floor",),
        threshold=0.0,
        strict=False,
    ),
    Specification(Constant.V1, Sense.MAX, _R, lambda t, p, xp: (xp.abs(t.drV1), None), lemmas=("floor",)),
)
