"""Plant-level numbers (the drift coefficient of Theorem 3, ``Phi`` of Proposition 1, the reset jump and the
margin of condition (R), ``lambda0``, the settling-time bound) are computed in exact rational arithmetic from their
float operands and rounded to the float on the safe side: upward for a coefficient or a bound that a larger value
only weakens, downward for the margin of (R) (upward with ``upper=True``, for a refutation) (docs/theory.md §6.10).
"""

from __future__ import annotations

from fractions import Fraction

from controllers.arith.powers import up_float

__all__ = ["down_float", "quotient_up", "rational"]


def rational(x) -> Fraction:
    """The exact rational value of a float (or an int)."""
    return Fraction(float(x))


def down_float(q: Fraction) -> float:
    """The greatest float ``<= q``."""
    return -up_float(-q)


def quotient_up(num: float, den: float) -> float:
    """``num / den`` rounded up (``den > 0``): :func:`~certify.theorems.theorem2.lambda0` and the like, where
    larger is safe."""
    return up_float(rational(num) / rational(den))
