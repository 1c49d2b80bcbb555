"""Proposition 1 (bounded ``phi``, no resets; docs/theory.md §5): the flow margin ``m'`` at the plant's ``rho``,
``Phi*`` and the coefficient ``Phi`` of ``|d_xi W|`` (``lambda0 = Phi / Phi*``)."""

from __future__ import annotations

from controllers.arith.powers import up_float
from controllers.plants import PlantBounds

from .flow import Theorem, drift_specification, margin_specification
from .rounding import rational
from .specification import Constant

__all__ = ["SPECIFICATIONS", "prop1_Phi"]


def prop1_Phi(plant: PlantBounds) -> float:
    """``Phi = gamma_d (phibar gamma_M + phi_M gammabar) / gamma_m^2``, rounded up; the coefficient of ``|d_xi W|`` in
    Proposition 1's flow condition is ``Phi / lambda``."""
    gamma_d = (rational(plant.gamma_M) + rational(plant.gamma_m)) / 2
    return up_float(
        gamma_d
        * (rational(plant.phibar) * rational(plant.gamma_M) + rational(plant.phi_M) * rational(plant.gammabar))
        / rational(plant.gamma_m) ** 2
    )


SPECIFICATIONS = (
    margin_specification(Constant.PROP1_MARGIN, Theorem.PROP1),
    drift_specification(Constant.PROP1_PHI_STAR, Theorem.PROP1, ("A", "decay", "rho")),
)
