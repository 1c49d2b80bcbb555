"""The paper's constants, one specification each (issue 30, item 1): the extremum of ``f = num / den`` over a
sphere, ``num`` and ``den`` written once over the array namespace from the conditions of
:mod:`certify.core.conditions` (docs/theory.md §2-5).

====================  =====  =============================================================================  ===========
constant              sense  f                                                                              sphere
====================  =====  =============================================================================  ===========
``c`` (H1)            min    ``-V1dot / V1^{1/2}``                                                          ``R^r``
``V`` (positivity)    min    ``V`` (a synthesised ``V`` is positive only if proved)                         ``R^r``
``H2``                max    ``d_r V1 u0`` (factored, ``<= 0``)                                             ``R^r``
``v1`` (H3)           max    ``|d_r V1|``                                                                   ``R^r``
``A_pos``             max    ``z_r xi / V^{3/2}``                                                           ``R^{r+1}``
``A_dec``             max    ``b / (-a)``                                                                   ``R^{r+1}``
``A_c``               max    ``b / ((3/2) c V^{1/2} V1^{1/2})`` (``c``: H1's certified one)                 ``R^{r+1}``
``d`` (Theorem 1)     min    ``-Wdot / W^{2/3}``                                                            ``R^{r+1}``
``c2``                max    ``|d_xi W| / W^{2/3}``                                                         ``R^{r+1}``
``K`` (control)       max    ``(kP |u0| + |xi|) / W^{1/3}``                                                 ``R^{r+1}``
``phi*`` (Theorem 2)  min    ``(-Wdot - d' W^{2/3}) / |d_xi W|``                                            ``R^{r+1}``
``m`` (Th 3, (F))     min    ``(-Wdot - d' W^{2/3} - rho (kP |d_r W u0| + kI |d_xi W d_r V1|)) / W^{2/3}``  ``R^{r+1}``
``1/lambda0`` (Th 3)  min    ``(-Wdot - d' W^{2/3} - rho (...)) / (unit |d_xi W|)``                         ``R^{r+1}``
``m'`` (Prop 1)       min    ``(-Wdot - d' W^{2/3} - rho |d_r W (kP u0 + xi)|) / W^{2/3}``                  ``R^{r+1}``
``Phi*`` (Prop 1)     min    ``(-Wdot - d' W^{2/3} - rho |d_r W (kP u0 + xi)|) / |d_xi W|``                 ``R^{r+1}``
====================  =====  =============================================================================  ===========

``m`` and ``m'`` are the flow margins at the plant's ``rho``: ``rho < delta0`` (``delta0'``) iff ``m > 0``
(``m' > 0``) on the whole sphere; their denominator ``W^{2/3}`` never vanishes, unlike the ratio's
(docs/theory.md §4, §5).

A specification's ``parts(terms, p, xp)`` takes the terms at points of its sphere (controller terms on ``R^r``,
closed-loop :class:`~controllers.host.HostTerms` on ``R^{r+1}``) and the parameters ``p`` of the constant (an
object with ``controller``, ``A``, ``decay``, ``rho``, ``unit`` and ``c``, such as
:class:`certify.rigorous.objectives.ConstantObjective`); ``uses`` names those that enter ``f``, ``lemmas`` the
lemmas (floor of ``V``, H1's ``c``) the rigorous stage may apply to its enclosures (docs/theory.md §6.7-6.9).
A name (the enum's value) is what a certificate stores: it never changes.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

from .conditions import (
    W23,
    Perturbation,
    Theorem,
    control_parts,
    decay_parts,
    decrease_parts,
    flow_slack,
    h1_cap_parts,
    h1_parts,
    h2_product,
    positivity_parts,
    xi_gain_parts,
)

__all__ = ["Constant", "SPECIFICATIONS", "Sense", "Specification", "Sphere"]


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
    parameters it ``uses`` (``A``, ``decay``, ``rho``, ``unit``, ``c``), the ``lemmas`` it may rest on, and for a
    flow margin the ``theorem`` whose flow condition it measures (module docstring)."""

    constant: Constant
    sense: Sense
    sphere: Sphere
    parts: Callable
    uses: tuple[str, ...] = ()
    lemmas: tuple[str, ...] = ("floor", "c")
    theorem: Theorem | None = None

    @property
    def name(self) -> str:
        return self.constant.value

    def ratio(self, terms, p, xp) -> tuple:
        """``(num, den)`` of the minimised function: ``f`` for a minimum, ``-f`` for a maximum."""
        num, den = self.parts(terms, p, xp)
        return (-num if self.sense is Sense.MAX else num), den

    def value(self, terms, p, xp):
        """``f = num / den`` itself at the points of ``terms``."""
        num, den = self.parts(terms, p, xp)
        return num if den is None else num / den


_MIN, _MAX, _R, _R1 = Sense.MIN, Sense.MAX, Sphere.STATE, Sphere.EXTENDED
_A, _DECAY, _RHO = ("A",), ("A", "decay"), ("A", "decay", "rho")


def _slack(theorem: Theorem):
    """The flow condition's slack at the plant's ``rho`` (:func:`~certify.core.conditions.flow_slack`)."""
    return lambda h, p, xp: flow_slack(h, p.A, p.decay, perturbation=Perturbation(theorem, rho=p.rho), xp=xp)


def _margin(constant: Constant, theorem: Theorem) -> Specification:
    """A flow margin, ``m`` or ``m'``: the slack of ``theorem``'s flow condition at the plant's ``rho`` over
    ``W^{2/3}``, which never vanishes (docs/theory.md §4, §5)."""
    slack = _slack(theorem)
    return Specification(
        constant,
        _MIN,
        _R1,
        lambda h, p, xp: (slack(h, p, xp), W23(h, p.A, xp)),
        uses=_RHO,
        theorem=theorem,
    )


def _on(spec: Specification) -> tuple[Constant, Specification]:
    return spec.constant, spec


SPECIFICATIONS: dict[Constant, Specification] = dict(
    _on(s)
    for s in (
        Specification(Constant.C, _MIN, _R, lambda t, p, xp: h1_parts(t, xp), lemmas=("floor",)),
        Specification(Constant.POSITIVITY, _MIN, _R, lambda t, p, xp: (t.V0, None), lemmas=()),
        Specification(
            Constant.H2, _MAX, _R, lambda t, p, xp: (h2_product(p.controller, t, xp), None), lemmas=("floor",)
        ),
        Specification(Constant.V1, _MAX, _R, lambda t, p, xp: (xp.abs(t.drV1), None), lemmas=("floor",)),
        Specification(Constant.A_POS, _MAX, _R1, lambda h, p, xp: positivity_parts(h, xp)),
        Specification(Constant.A_DEC, _MAX, _R1, lambda h, p, xp: decrease_parts(h, xp)),
        Specification(Constant.A_H1, _MAX, _R1, lambda h, p, xp: h1_cap_parts(h, p.c, xp), uses=("c",)),
        Specification(Constant.DECAY, _MIN, _R1, lambda h, p, xp: decay_parts(h, p.A, xp), uses=_A),
        Specification(Constant.C2, _MAX, _R1, lambda h, p, xp: xi_gain_parts(h, p.A, xp), uses=_A),
        Specification(Constant.CONTROL, _MAX, _R1, lambda h, p, xp: control_parts(h, p.A, xp), uses=_A),
        Specification(
            Constant.PHI_STAR,
            _MIN,
            _R1,
            lambda h, p, xp: (flow_slack(h, p.A, p.decay, xp=xp), xp.abs(h.dxi_W(p.A, xp))),
            uses=_DECAY,
        ),
        _margin(Constant.THEOREM3_MARGIN, Theorem.THEOREM3),
        Specification(
            Constant.THEOREM3_SCALE,
            _MIN,
            _R1,
            lambda h, p, xp: (_slack(Theorem.THEOREM3)(h, p, xp), p.unit * xp.abs(h.dxi_W(p.A, xp))),
            uses=_RHO + ("unit",),
        ),
        _margin(Constant.PROP1_MARGIN, Theorem.PROP1),
        Specification(
            Constant.PROP1_PHI_STAR,
            _MIN,
            _R1,
            lambda h, p, xp: (_slack(Theorem.PROP1)(h, p, xp), xp.abs(h.dxi_W(p.A, xp))),
            uses=_RHO,
        ),
    )
)
