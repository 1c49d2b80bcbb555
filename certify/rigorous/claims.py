"""The inequalities the rigorous stage proves, each evaluated by the same formulas as the sampler.

Every claim is a list of homogeneous inequalities ``g_k <= 0`` (``< 0`` where
``strict``) on a sphere; :func:`certify.rigorous.branch_and_bound.prove` covers the
sphere with charts and calls :meth:`enclose` on batches of boxes. ``enclose`` takes the
array namespace too (intervals by default; first-order forms pass
:class:`controllers.arith.forward.ForwardNamespace`), which must provide
``possibly_zero`` and ``where`` for the switching parameter.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from controllers.arith.interval import Interval, interval_namespace
from controllers.host import HostGains, host_terms

from .branch_and_bound import Chart, extended_charts, sphere_charts

__all__ = ["HypothesisClaim", "FlowClaim", "XiGainClaim"]


def _switch(s, xp):
    """``sign(g)`` where certain, the shared parameter ``s`` where a box may meet ``g = 0`` (THEORY 7)."""

    def choose(g):
        sgn = xp.sign(g)
        if s is None:
            return sgn
        return xp.where(xp.possibly_zero(g), s, sgn)

    return choose


def _switching(controller) -> bool:
    return controller.name != "hong"


def _terms(controller, chart: Chart, params, xp):
    zhat, extra, s = chart.split(params)
    if params:  # the face's coordinate, of the parameters' shape
        zhat[chart.axis] = xp.const(chart.side) * xp.pow_abs(params[0], 0)
    else:  # a chart of r = 1 has no free parameter
        zhat[chart.axis] = Interval(np.full(1, float(chart.side)), np.full(1, float(chart.side)))
    return controller.terms(zhat, xp, _switch(s, xp) if chart.switching else None), extra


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
        return sphere_charts(self.controller.r, _switching(self.controller))

    def enclose(self, chart, params, xp=interval_namespace):
        t, _ = _terms(self.controller, chart, params, xp)
        if self.hypothesis == "H1":
            h1 = t.V1dot + self.value * xp.pow_abs(t.V1, Fraction(1, 2))
            return [h1, -t.V0] if self._positivity else [h1]
        if self.hypothesis == "H2":
            # u0 = -l_r sig(w_r)^a (both controllers), so d_r V1 u0 = -l_r V0^{lam-1} |w_r|^{1+a}:
            # the factored form keeps the enclosure nonpositive on boxes meeting w_r = 0.
            ex, r = self.controller.exponents, self.controller.r
            P = xp.pow_abs(t.V0, ex.lam - 1)
            return [-self.controller.gains[r - 1] * P * xp.pow_abs(t.w[r - 1], 1 + ex.a(r))]
        return [xp.abs(t.drV1) - self.value]


@dataclass(frozen=True)
class FlowClaim:
    """``W > 0`` and ``Wdot_nom + <coefficients, terms> + d' W^{2/3} <= 0`` on the sphere of ``R^{r+1}``.

    ``label`` picks the perturbation terms (THEORY 2-5): ``theorem1`` none; ``theorem2``
    ``(|d_xi W|,)``; ``theorem3`` :meth:`~controllers.host.HostTerms.theorem3_terms`;
    ``prop1`` :meth:`~controllers.host.HostTerms.prop1_terms`.
    """

    controller: object
    gains: HostGains
    A: float
    decay: float
    label: str = "theorem1"
    coefficients: tuple = ()

    @property
    def name(self) -> str:
        return self.label

    @property
    def strict(self):
        return (True, False)

    def charts(self):
        return extended_charts(self.controller.r, _switching(self.controller))

    def host(self, chart, params, xp=interval_namespace):
        """The closed-loop pieces on the boxes of a chart of the sphere of ``R^{r+1}``."""
        t, extra = _terms(self.controller, chart, params, xp)
        chain = t.chain
        if chart.kind == "polar":
            chain = chain.scaled(extra, xp)
            xi = xp.const(chart.side_xi) * xp.pow_abs(extra, 0)
        else:
            xi = extra
        return host_terms(chain, xi, self.gains, xp)

    def enclose(self, chart, params, xp=interval_namespace):
        h = self.host(chart, params, xp)
        W = h.W(self.A)
        g = h.Wdot(self.A) + self.decay * xp.pow_abs(W, Fraction(2, 3))
        terms = {
            "theorem1": lambda: (),
            "theorem2": lambda: (xp.abs(h.dxi_W(self.A, xp)),),
            "theorem3": lambda: h.theorem3_terms(self.A, xp),
            "prop1": lambda: h.prop1_terms(self.A, xp),
        }[self.label]()
        for coef, term in zip(self.coefficients, terms, strict=True):
            g = g + coef * term
        return [-W, g]


@dataclass(frozen=True)
class XiGainClaim(FlowClaim):
    """``W > 0`` and ``|d_xi W| <= c2 W^{2/3}`` (``decay`` holds ``c2``): the gain of the reset jump (THEORY 4)."""

    label: str = "c2"

    def enclose(self, chart, params, xp=interval_namespace):
        h = self.host(chart, params, xp)
        W = h.W(self.A)
        return [-W, xp.abs(h.dxi_W(self.A, xp)) - self.decay * xp.pow_abs(W, Fraction(2, 3))]
