"""The inequalities the rigorous stage proves: the conditions of :mod:`certify.core.conditions`, which the
sampled stage evaluates on floats, here on interval boxes.

Every claim is a list of homogeneous inequalities ``g_k <= 0`` (``< 0`` where
``strict``) on a sphere; :func:`certify.rigorous.branch_and_bound.prove` covers the
sphere with charts and calls :meth:`enclose` on batches of boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certify.core.conditions import (
    W23,
    Perturbation,
    flow_inequality,
    h1_inequality,
    h2_product,
    h3_inequality,
)
from controllers.arith.interval import Interval
from controllers.arith.interval import interval_namespace as xp
from controllers.host import HostGains, host_terms

from .charts import Chart, extended_charts, sphere_charts

__all__ = ["HypothesisClaim", "FlowClaim", "XiGainClaim"]


def _switch(s):
    """``sign(g)`` where certain, the shared parameter ``s`` where a box may meet ``g = 0`` (docs/theory.md §7)."""

    def choose(g):
        sgn = xp.sign(g)
        if s is None:
            return sgn
        ambiguous = (g.lo <= 0) & (g.hi >= 0)
        return Interval.where(ambiguous, s, sgn)

    return choose


def _terms(controller, chart: Chart, params):
    zhat, extra, s = chart.split(params)
    shape = params[0].shape if params else (1,)  # a chart of r = 1 has no free parameter
    zhat[chart.axis] = Interval(np.full(shape, float(chart.side)), np.full(shape, float(chart.side)))
    return controller.terms(zhat, xp, _switch(s) if chart.switching else None), extra


@dataclass(frozen=True)
class HypothesisClaim:
    """H1 ``V1dot + c V1^{1/2} <= 0``, H2 ``d_r V1 u0 <= 0`` or H3 ``|d_r V1| <= v1`` on the sphere of ``R^r``."""

    controller: object
    hypothesis: str
    value: float = 0.0

    @property
    def name(self) -> str:
        return self.hypothesis

    @property
    def strict(self):
        return (False, True) if self._positivity else (False,)

    @property
    def _positivity(self) -> bool:
        """A synthesised ``V`` is not positive by construction: H1 also proves ``V > 0``."""
        return self.hypothesis == "H1" and self.controller.lyapunov == "synthesised"

    def charts(self):
        return sphere_charts(self.controller.r, self.controller.switching)

    def enclose(self, chart, params):
        t, _ = _terms(self.controller, chart, params)
        if self.hypothesis == "H1":
            h1 = h1_inequality(t, self.value, xp)
            return [h1, -t.V0] if self._positivity else [h1]
        if self.hypothesis == "H2":
            return [h2_product(self.controller, t, xp)]
        return [h3_inequality(t, self.value, xp)]


@dataclass(frozen=True)
class FlowClaim:
    """``W > 0`` and the flow condition ``Wdot_nom + d' W^{2/3} + load <= 0`` on the sphere of ``R^{r+1}``,
    the load given by ``perturbation`` (:class:`~certify.core.conditions.Perturbation`, docs/theory.md §2-5)."""

    controller: object
    gains: HostGains
    A: float
    decay: float
    perturbation: Perturbation = Perturbation()

    @property
    def name(self) -> str:
        return self.perturbation.theorem.value

    @property
    def strict(self):
        return (True, False)

    def charts(self):
        return extended_charts(self.controller.r, self.controller.switching)

    def host(self, chart, params):
        """The closed-loop pieces on the boxes of a chart of the sphere of ``R^{r+1}``."""
        t, extra = _terms(self.controller, chart, params)
        chain = t.chain
        if chart.kind == "polar":
            chain = chain.scaled(extra, xp)
            xi = xp.const(chart.side_xi) * xp.pow_abs(extra, 0)
        else:
            xi = extra
        return host_terms(chain, xi, self.gains, xp)

    def enclose(self, chart, params):
        h = self.host(chart, params)
        return [-h.W(self.A), flow_inequality(h, self.A, self.decay, self.perturbation, xp)]


@dataclass(frozen=True)
class XiGainClaim(FlowClaim):
    """``W > 0`` and ``|d_xi W| <= c2 W^{2/3}`` (``decay`` holds ``c2``): the gain of the reset jump
    (docs/theory.md §4)."""

    @property
    def name(self) -> str:
        return "c2"

    def enclose(self, chart, params):
        h = self.host(chart, params)
        return [-h.W(self.A), xp.abs(h.dxi_W(self.A, xp)) - self.decay * W23(h, self.A, xp)]
