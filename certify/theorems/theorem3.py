"""Theorem 3 (``gamma`` in ``[gamma_m, gamma_M]``, resets of ``xi`` every ``h / lambda``; paper (9),
docs/theory.md §4): the flow margin ``m`` of condition (F) at the plant's ``rho``, ``1/lambda0``, and the reset
jump and margin of condition (R), with the drift coefficient of (F)."""

from __future__ import annotations

from fractions import Fraction

from controllers.arith.powers import up_float
from controllers.plants import PlantBounds

from .flow import Theorem, drift_specification, margin_specification
from .rounding import down_float, rational
from .specification import Constant

__all__ = ["SPECIFICATIONS", "reset_jump", "reset_margin", "theorem3_drift"]


def theorem3_drift(plant: PlantBounds, kI: float, v1: float, reset_period: float, time_scale: float = 1.0) -> float:
    """``(phibar + kI v1 h gammabar / gamma_d) / lambda``, rounded up: the coefficient of ``|d_xi W|`` in (F) at scale
    ``lambda`` (paper (9) with ``gammabar``, which the paper's ``lambda0`` omits, docs/theory.md §9.5)."""
    gamma_d = (rational(plant.gamma_M) + rational(plant.gamma_m)) / 2
    drift = (
        rational(plant.phibar)
        + rational(kI) * rational(v1) * rational(reset_period) * rational(plant.gammabar) / gamma_d
    )
    return up_float(drift / rational(time_scale))


def _jump(plant: PlantBounds, kI: float, v1: float, reset_period: float) -> Fraction:
    gamma_d = (rational(plant.gamma_M) + rational(plant.gamma_m)) / 2
    return rational(plant.gamma_M) / gamma_d * rational(kI) * rational(v1) * rational(reset_period)


def reset_jump(plant: PlantBounds, kI: float, v1: float, reset_period: float = 1.0) -> float:
    """``(gamma_M / gamma_d) kI v1 h``, rounded up: the bound on ``|Delta xi|`` at a reset of Theorem 3."""
    return up_float(_jump(plant, kI, v1, reset_period))


def reset_margin(
    decay: float, c2: float, plant: PlantBounds, kI: float, v1: float, share: float = 1.0, upper: bool = False
) -> float:
    """``m_R = share d' - c2 (gamma_M / gamma_d) kI v1``: condition (R) holds iff it is positive. ``share = 1``
    is the net decrease of ``W^{1/3}`` over a reset period; the paper's margin (the jump at most half the fall)
    is ``share = 1/2`` (docs/theory.md §4). Rounded down (a lower bound of the true margin when ``c2`` and ``v1``
    are upper bounds of theirs), or up with ``upper`` (an upper bound when they are values attained at points)."""
    exact = rational(share) * rational(decay) - rational(c2) * _jump(plant, kI, v1, 1.0)
    return up_float(exact) if upper else down_float(exact)


SPECIFICATIONS = (
    margin_specification(Constant.THEOREM3_MARGIN, Theorem.THEOREM3),
    drift_specification(Constant.THEOREM3_SCALE, Theorem.THEOREM3, ("A", "decay", "rho", "unit")),
)
