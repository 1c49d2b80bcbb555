"""What a constant of the theorems is (issue 30, item 1): an extremum of ``f = num / den`` over a sphere, with
``num`` and ``den`` written once over the array namespace by its theorem's module (:mod:`certify.theorems`;
the table of every constant: :mod:`.constants`).

A specification's ``parts(terms, p, xp)`` takes the terms at points of its sphere (controller terms on ``R^r``,
closed-loop :class:`~controllers.host.HostTerms` on ``R^{r+1}``) and the parameters ``p`` of the constant (an
object with ``controller``, ``A``, ``decay``, ``rho``, ``unit`` and ``c``, such as
:class:`certify.rigorous.objectives.ConstantObjective`); ``uses`` names those that enter ``f``, ``lemmas`` the
lemmas (floor of ``V``, H1's ``c``) the rigorous stage may apply to its enclosures (docs/theory.md §6.7-6.9).
A name (the enum's value) is what a certificate stores: it never changes.

Its rule (``threshold``, ``strict``; :meth:`Specification.holds`) is what the theorems need of it: a minimum must
exceed the threshold (``c > 0``, ``V > 0``, ``d > 0``, ``phi* > 0``, a flow margin ``> 0``), a maximum stay below it
(``H2 <= 0``); a constant without a threshold is a bound, which holds where it is finite (``v1``, ``c2``, ``K``, and
``A_pos``, ``A_dec``, ``A_c``, which the chosen ``A`` must exceed). The sampled stage, the rigorous stage and the
reports read the rule and the sign of a claim (:attr:`Specification.claim_sign`) from here.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["Constant", "Sense", "Specification", "Sphere"]


class Constant(enum.StrEnum):
    """The constants of the theorems (the table of the module docstring), by the names certificates store."""

    C = "c"
    POSITIVITY = "V"
    H2 = "H2"
    V1 = "v1"
    A_POS = "A_pos"
    A_DEC = "A_dec"
    A_H1 = "A_c"
    DECAY = "d"
    C2 = "c2"
    CONTROL = "control_gain"
    PHI_STAR = "phi_star"
    THEOREM3_MARGIN = "theorem3_flow_margin"
    THEOREM3_SCALE = "inverse_lambda0"
    PROP1_MARGIN = "prop1_flow_margin"
    PROP1_PHI_STAR = "Phi_star"


class Sense(enum.StrEnum):
    MIN = "min"
    MAX = "max"


class Sphere(enum.StrEnum):
    """The unit sphere of the homogeneous norm a constant is an extremum over (docs/theory.md §0)."""

    STATE = "R^r"
    EXTENDED = "R^{r+1}"


@dataclass(frozen=True)
class Specification:
    """One constant: ``f = num / den`` from ``parts`` (``den`` ``None`` for 1), its ``sense`` and ``sphere``, the
    parameters it ``uses`` (``A``, ``decay``, ``rho``, ``unit``, ``c``), the ``lemmas`` it may rest on, for a
    flow margin the ``theorem`` (a :class:`~certify.theorems.flow.Theorem`) whose flow condition it measures, and
    its rule: ``threshold`` and ``strict`` (module docstring)."""

    constant: Constant
    sense: Sense
    sphere: Sphere
    parts: Callable
    uses: tuple[str, ...] = ()
    lemmas: tuple[str, ...] = ("floor", "c")
    theorem: str | None = None
    threshold: float | None = None
    strict: bool = True

    @property
    def name(self) -> str:
        return self.constant.value

    @property
    def claim_sign(self) -> str:
        """How a claim about the constant reads: a minimum is claimed ``>=`` a value, a maximum ``<=``."""
        return ">=" if self.sense is Sense.MIN else "<="

    def holds(self, value):
        """Whether the rule holds at ``value`` (the extremum, a bound of it, or ``f`` at points; elementwise on
        arrays): ``value > threshold`` for a minimum (``>=`` unless ``strict``), ``<`` (``<=``) for a maximum;
        finite without a threshold."""
        if self.threshold is None:
            return np.isfinite(value)
        if self.sense is Sense.MIN:
            return value > self.threshold if self.strict else value >= self.threshold
        return value < self.threshold if self.strict else value <= self.threshold

    def ratio(self, terms, p, xp) -> tuple:
        """``(num, den)`` of the minimised function: ``f`` for a minimum, ``-f`` for a maximum."""
        num, den = self.parts(terms, p, xp)
        return (-num if self.sense is Sense.MAX else num), den

    def value(self, terms, p, xp):
        """``f = num / den`` itself at the points of ``terms``."""
        num, den = self.parts(terms, p, xp)
        return num if den is None else num / den
