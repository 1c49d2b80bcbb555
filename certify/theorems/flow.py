"""The flow condition of every theorem, ``Wdot + d' W^{2/3} + load <= 0`` with the load of a perturbed plant
(docs/theory.md §3-5): the nominal one of Theorem 1, Theorem 2's, Theorem 3's (F) and Proposition 1's, and the
flow margins ``m`` and ``m'`` that measure its slack at the plant's ``rho``."""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

from controllers.arith.floats import numpy_namespace
from controllers.host import HostGains

from .specification import Constant, Sense, Specification, Sphere
from .theorem1 import W23

__all__ = [
    "Perturbation",
    "Theorem",
    "flow_inequality",
    "flow_margin",
    "flow_slack",
    "drift_specification",
    "margin_specification",
    "per_W23",
    "slack_at_rho",
]


class Theorem(enum.StrEnum):
    """Which flow condition: the nominal one of Theorem 1, or that of a perturbed plant."""

    THEOREM1 = "theorem1"
    THEOREM2 = "theorem2"
    THEOREM3 = "theorem3"
    PROP1 = "prop1"


@dataclass(frozen=True)
class Perturbation:
    """The perturbation part of a flow condition ``Wdot + d' W^{2/3} + load <= 0`` (docs/theory.md §3-5).

    ``rho``: the plant's relative spread ``(gamma_M - gamma_m)/(gamma_M + gamma_m)`` (Theorem 3, Proposition 1).
    ``drift``: the coefficient of ``|d_xi W|``: Theorem 2 ``phibar / lambda`` (``phi*`` at ``lambda0``),
    Theorem 3 :func:`~certify.theorems.theorem3.theorem3_drift`, Proposition 1 ``Phi / lambda``
    (:func:`~certify.theorems.prop1.prop1_Phi`).
    """

    theorem: Theorem = Theorem.THEOREM1
    rho: float = 0.0
    drift: float = 0.0

    def gain(self, terms, gains: HostGains):
        """The coefficient of ``rho`` among the perturbation ``terms`` (``h.theorem3_terms``, ``h.prop1_terms``, or
        those divided by ``W^{2/3}``, :func:`per_W23`): Theorem 3 ``kP |d_r W u0| + kI |d_xi W d_r V1|``,
        Proposition 1 ``|d_r W (kP u0 + xi)|``."""
        if self.theorem is Theorem.THEOREM3:
            return gains.kP * terms.gain + gains.kI * terms.integral
        return terms.gain

    def load(self, h, A: float, gains: HostGains, xp=numpy_namespace):
        """The perturbation terms at the points of ``h``, weighted by their coefficients."""
        if self.theorem is Theorem.THEOREM1:
            return None
        if self.theorem is Theorem.THEOREM2:
            return self.drift * xp.abs(h.dxi_W(A, xp))
        t = h.theorem3_terms(A, xp) if self.theorem is Theorem.THEOREM3 else h.prop1_terms(A, xp)
        # rho times the gain, not (rho kP) and (rho kI): over intervals, a float product of the coefficients
        # would be rounded, not enclosed
        return self.rho * self.gain(t, gains) + self.drift * t.drift


def per_W23(terms, w23):
    """The perturbation terms (``Theorem3Terms``, ``Prop1Terms``) each divided by ``W^{2/3}`` (the sampled stage's
    flow conditions, docs/theory.md §3-5)."""
    return type(terms)(**{f.name: getattr(terms, f.name) / w23 for f in fields(terms)})


def flow_margin(h, A: float, decay: float, xp=numpy_namespace):
    """``(-Wdot - d' W^{2/3}) / W^{2/3}``: the slack of the decay ``d'`` in units of ``W^{2/3}``, which the
    perturbation terms (also divided by ``W^{2/3}``) may use up (docs/theory.md §3-5)."""
    w23 = W23(h, A, xp)
    return (-h.Wdot(A) - decay * w23) / w23


def flow_inequality(h, A: float, decay: float, perturbation: Perturbation = Perturbation(), xp=numpy_namespace):
    """``Wdot + d' W^{2/3} + load``: the flow condition holds where it is ``<= 0``."""
    g = h.Wdot(A) + decay * W23(h, A, xp)
    load = perturbation.load(h, A, h.gains, xp)
    return g if load is None else g + load


def flow_slack(h, A: float, decay: float, perturbation: Perturbation = Perturbation(), xp=numpy_namespace):
    """``-(Wdot + d' W^{2/3} + load)``: what the flow condition leaves, ``>= 0`` where it holds; the numerator
    of ``phi*``, of the flow margins ``m`` and ``m'``, of ``1/lambda0`` and of ``Phi*`` (docs/theory.md §3-5)."""
    return -flow_inequality(h, A, decay, perturbation=perturbation, xp=xp)


def slack_at_rho(theorem: Theorem):
    """``(h, p, xp) -> `` the slack of ``theorem``'s flow condition at the plant's ``p.rho`` (:func:`flow_slack`)."""
    return lambda h, p, xp: flow_slack(h, p.A, p.decay, perturbation=Perturbation(theorem, rho=p.rho), xp=xp)


def margin_specification(constant: Constant, theorem: Theorem) -> Specification:
    """A flow margin, ``m`` or ``m'``: the slack of ``theorem``'s flow condition at the plant's ``rho`` over
    ``W^{2/3}``, which never vanishes: ``rho < delta0`` (``delta0'``) iff it is positive on the whole sphere,
    unlike the ratio ``slack / gain`` (docs/theory.md §4, §5)."""
    slack = slack_at_rho(theorem)
    return Specification(
        constant,
        Sense.MIN,
        Sphere.EXTENDED,
        lambda h, p, xp: (slack(h, p, xp), W23(h, p.A, xp)),
        uses=("A", "decay", "rho"),
        theorem=theorem,
        threshold=0.0,
    )


def drift_specification(constant: Constant, theorem: Theorem, uses: tuple[str, ...]) -> Specification:
    """A drift the flow condition absorbs: the slack of ``theorem``'s flow condition over ``|d_xi W|`` (times
    ``unit`` where the constant uses it): Theorem 2's ``phi*`` (the nominal slack), Theorem 3's ``1/lambda0``
    (``unit``: its drift coefficient at ``lambda = 1``), Proposition 1's ``Phi*`` (docs/theory.md §3-5)."""
    slack = slack_at_rho(theorem)
    if "unit" in uses:
        return Specification(
            constant,
            Sense.MIN,
            Sphere.EXTENDED,
            lambda h, p, xp: (slack(h, p, xp), p.unit * xp.abs(h.dxi_W(p.A, xp))),
            uses=uses,
            threshold=0.0,
        )
    return Specification(
        constant,
        Sense.MIN,
        Sphere.EXTENDED,
        lambda h, p, xp: (slack(h, p, xp), xp.abs(h.dxi_W(p.A, xp))),
        uses=uses,
        threshold=0.0,
    )
