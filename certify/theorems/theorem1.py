"""Theorem 1: ``W = A V^{3/2} - z_r xi`` on the sphere of ``R^{r+1}`` (paper (3), docs/theory.md §2), its
conditions and its constants ``A_pos`` (``W > 0``), ``A_dec`` (``Wdot < 0``), ``A_c`` (H1's ``c`` alone makes
``Wdot < 0``), the decay ``d`` and the control gain ``K`` (Remark 3).

The functions accept anything with the pieces linear in ``A`` (``W(A) = A P - Q``, ``Wdot(A) = A a + b``): the
closed-loop :class:`~controllers.host.HostTerms`, or the sampled stage's
:class:`~certify.sampled.extrema.LyapunovPieces`.
"""

from __future__ import annotations

from fractions import Fraction

from controllers.arith.floats import numpy_namespace

from .specification import Constant, Sense, Specification, Sphere

__all__ = [
    "SPECIFICATIONS",
    "W23",
    "control_parts",
    "control_ratio",
    "decay_parts",
    "decay_ratio",
    "decrease_parts",
    "decrease_ratio",
    "h1_cap_parts",
    "positivity_parts",
    "positivity_ratio",
]

_1_2 = Fraction(1, 2)


def positivity_parts(h, xp=numpy_namespace):
    """``(z_r xi, V^{3/2})``, the parts of :func:`positivity_ratio`."""
    return h.Q, h.P


def positivity_ratio(h, xp=numpy_namespace):
    """``z_r xi / V^{3/2}``: ``W > 0`` on the sphere iff ``A`` exceeds its maximum ``A_pos``."""
    num, den = positivity_parts(h, xp)
    return num / den


def decrease_parts(h, xp=numpy_namespace):
    """``(b, -a)``, the parts of :func:`decrease_ratio`."""
    return h.b, -h.a


def decrease_ratio(h, xp=numpy_namespace):
    """``b / (-a)`` where ``a < 0``: ``Wdot = A a + b < 0`` there iff ``A`` exceeds it; its maximum is ``A_dec``."""
    num, den = decrease_parts(h, xp)
    return num / den


def h1_cap_parts(h, c: float, xp=numpy_namespace):
    """``(b, (3/2) c V^{1/2} V1^{1/2})``: with H1's ``c``, ``a <= -(3/2) c V^{1/2} V1^{1/2}``, so ``Wdot < 0``
    wherever ``A`` exceeds their quotient; ``A_c`` is its maximum (the proof of Theorem 1, docs/theory.md §6.8)."""
    return h.b, xp.const(Fraction(3, 2)) * xp.const(Fraction(c)) * h.sqrtV * xp.pow_abs(h.chain.V1, _1_2)


def W23(h, A: float, xp=numpy_namespace):
    """``W^{2/3} = |cbrt(W)|^2``, the right-hand side's power in ``Wdot <= -d W^{2/3}``."""
    return xp.pow_abs(xp.cbrt(h.W(A)), 2)


def decay_parts(h, A: float, xp=numpy_namespace):
    """``(-Wdot, W^{2/3})``, the parts of :func:`decay_ratio`."""
    return -h.Wdot(A), W23(h, A, xp)


def decay_ratio(h, A: float, xp=numpy_namespace):
    """``-Wdot / W^{2/3}``: ``d(A)`` is its minimum over the sphere."""
    num, den = decay_parts(h, A, xp)
    return num / den


def control_parts(h, A: float, xp=numpy_namespace):
    """``(kP |u0| + |xi|, W^{1/3})``, the parts of :func:`control_ratio`."""
    return h.gains.kP * xp.abs(h.chain.u0) + xp.abs(h.xi), xp.cbrt(h.W(A))


def control_ratio(h, A: float, xp=numpy_namespace):
    """``(kP |u0| + |xi|) / W^{1/3}`` (degree 0): with ``K`` its maximum, ``kP |u0(y)| + |xi| <= K W^{1/3}``
    everywhere, and ``W`` does not grow along the flow, so the control stays below ``K W(x0)^{1/3}`` plus
    the perturbation part (paper Remark 3, made quantitative: docs/theory.md §5.2)."""
    num, den = control_parts(h, A, xp)
    return num / den


_R1 = Sphere.EXTENDED

SPECIFICATIONS = (
    Specification(Constant.A_POS, Sense.MAX, _R1, lambda h, p, xp: positivity_parts(h, xp)),
    Specification(Constant.A_DEC, Sense.MAX, _R1, lambda h, p, xp: decrease_parts(h, xp)),
    Specification(Constant.A_H1, Sense.MAX, _R1, lambda h, p, xp: h1_cap_parts(h, p.c, xp), uses=("c",)),
    Specification(Constant.DECAY, Sense.MIN, _R1, lambda h, p, xp: decay_parts(h, p.A, xp), uses=("A",), threshold=0.0),
    Specification(Constant.CONTROL, Sense.MAX, _R1, lambda h, p, xp: control_parts(h, p.A, xp), uses=("A",)),
)
