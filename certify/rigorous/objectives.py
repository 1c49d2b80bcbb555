"""The paper's constants as extrema over the spheres, in the form :func:`certify.rigorous.optimise.minimise`
takes: ``f = num / den`` to minimise on the charts (a maximum is the minimum of ``-f``), each from its
specification in :mod:`certify.theorems.constants` (the table of the constants: sense, sphere, ``f``;
docs/theory.md §2-5).

A ``floor`` is a lemma: a certified lower bound of ``V`` on the faces of the cube of ``R^r`` (the proof of
``V > 0`` for a synthesised ``V`` gives one). Every objective but that one's may then clip its enclosure of
``V`` at the faces from below at ``floor`` (before ``V1 = V^lam / lam`` and ``V^(lam - 1)`` in ``V1dot``), since
``V`` is never below it there (docs/theory.md §6.7); a certificate that uses a floor must hold the proof of it.

``c`` is another lemma: H1's certified ``c``, ``V1dot <= -c V1^{1/2}`` on ``R^r``. The objectives of ``R^{r+1}``
may cap their enclosure of ``V1dot`` from above at ``-c V1^{1/2}``, so ``a <= -(3/2) c V^{1/2} V1^{1/2}`` on a box
whatever the enclosure of ``V1dot`` gives; ``A_c`` is the ``A`` past which that cap alone makes ``Wdot < 0``, the
paper's own bound in the proof of Theorem 1 (docs/theory.md §2, §6.8).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from fractions import Fraction

import mpmath
import numpy as np

from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.flow import Perturbation, flow_slack
from certify.theorems.specification import Constant, Sense, Specification, Sphere
from controllers.arith.floats import mpmath_namespace
from controllers.arith.interval import Interval, interval_namespace
from controllers.arith.lemmas import at_most
from controllers.host import HostGains, HostTerms, host_terms
from controllers.validation import InvalidParameterError

from .charts import (
    Chart,
    ChartKind,
    coordinate_powers,
    error_levels,
    extended_charts,
    one_of_each_mirror_pair,
    sphere_charts,
)

__all__ = ["Constant", "ConstantObjective", "Sense", "host_on", "terms_on"]


def _switch(s, xp):
    """``sign(g)`` where certain, the shared parameter ``s`` where a box may meet ``g = 0`` (docs/theory.md §7)."""

    def choose(g):
        sgn = xp.sign(g)
        if s is None:
            return sgn
        return xp.where(xp.possibly_zero(g), s, sgn)

    return choose


def terms_on(controller, chart: Chart, params, xp=interval_namespace, switching: bool = True, floor: float = 0.0):
    """The controller terms on boxes of a chart, and the chart's extra parameter (``xi`` or ``e``).

    ``xp``: intervals, or the first-order namespace of :mod:`certify.rigorous.forms` (which needs
    ``possibly_zero`` and ``where`` for the switching parameter); ``switching=False``: the controller's own
    ``sign(z_r - v_{r-1})`` in place of the switching parameter (at points, in 50 digits); ``floor``: a certified
    lower bound of a synthesised ``V`` on the cube's faces (module docstring)."""
    # The forward namespace marks a power chart's coordinates, to take their powers of the parameter (§6.5).
    zhat, extra, s = chart.split(params, getattr(xp, "odd_power", xp.sig))
    if params:  # the face's coordinate, of the parameters' shape
        zhat[chart.axis] = xp.const(chart.side) * xp.pow_abs(params[0], 0)
    else:  # a chart of r = 1 has no free parameter
        zhat[chart.axis] = Interval(np.full(1, float(chart.side)), np.full(1, float(chart.side)))
    switch = _switch(s, xp) if chart.switching and switching else None
    if floor > 0:
        return controller.terms(zhat, xp, switch, floor=floor, errors=chart.errors), extra
    return controller.terms(zhat, xp, switch, errors=chart.errors), extra


def host_on(
    controller,
    gains: HostGains,
    chart: Chart,
    params,
    xp=interval_namespace,
    switching=True,
    floor: float = 0.0,
    c: float = 0.0,
) -> HostTerms:
    """The closed-loop pieces on boxes of a chart of the sphere of ``R^{r+1}`` (polar charts by homogeneity), with
    ``V`` at the face clipped at a ``floor`` and ``V1dot`` capped at ``-c V1^{1/2}`` by H1's certified ``c``
    (module docstring)."""
    t, extra = terms_on(controller, chart, params, xp=xp, switching=switching, floor=floor)
    chain = t.chain
    if c > 0 and xp.name in ("interval", "forward"):
        cap = -xp.const(Fraction(c)) * xp.pow_abs(chain.V1, Fraction(1, 2))
        chain = replace(chain, V1dot=at_most(chain.V1dot, cap))
    if chart.kind is ChartKind.POLAR:
        chain = chain.scaled(extra, xp)
        xi = xp.const(chart.side_xi) * xp.pow_abs(extra, 0)
    else:
        xi = extra
    return host_terms(chain, xi, gains, xp)


@dataclass(frozen=True)
class ConstantObjective:
    """One constant of :data:`~certify.theorems.constants.SPECIFICATIONS` as an objective of
    :func:`~certify.rigorous.optimise.minimise`.

    ``A`` (Theorem 1 and after), ``decay`` (``d'``, Theorems 2-3 and Proposition 1), ``rho`` (the plant's, for
    the flow margins, ``1/lambda0`` and ``Phi*``) and ``unit`` (Theorem 3's drift coefficient at ``lambda = 1``)
    parametrise it. The minimised ``f`` is the constant's function for a minimum and its negation for a maximum.
    """

    constant: Constant
    controller: object
    gains: HostGains | None = None
    A: float | None = None
    decay: float = 0.0
    rho: float = 0.0
    unit: float = 1.0
    floor: float = 0.0
    c: float = 0.0

    @property
    def name(self) -> str:
        return self.constant.value

    def spec(self) -> dict:
        """The objective as plain data (certificates, checkpoints): enough to rebuild it."""
        ctrl = self.controller
        data = dict(
            constant=self.constant.value,
            controller=ctrl.name,
            order=ctrl.r,
            gains=list(ctrl.gains),
            A=self.A,
            decay=self.decay,
            rho=self.rho,
            unit=self.unit,
            floor=self.floor,
            c=self.c,
        )
        if self.gains is not None:
            data.update(kP=self.gains.kP, kI=self.gains.kI)
        if ctrl.lyapunov == "synthesised":
            data["lyapunov"] = ctrl.spec()
        return data

    @classmethod
    def from_spec(cls, data: dict) -> ConstantObjective:
        """The objective of :meth:`spec`'s data, every field checked first (:mod:`.specs`; a bad one raises
        :class:`~controllers.validation.InvalidParameterError` naming it)."""
        from controllers import make_controller
        from controllers.synthesised import Synthesised

        from .specs import check_objective_spec

        constant = Constant(check_objective_spec(data))
        ctrl = make_controller(data["controller"], data["order"], data["gains"])
        if "lyapunov" in data:
            if not isinstance(data["lyapunov"], dict):
                raise InvalidParameterError("`lyapunov` must be an object with `basis` and `theta`")
            ctrl = Synthesised.from_spec(ctrl, data["lyapunov"])
        gains = HostGains(data["kP"], data["kI"]) if "kP" in data else None
        return cls(
            constant,
            ctrl,
            gains,
            A=data.get("A"),
            decay=data.get("decay", 0.0),
            rho=data.get("rho", 0.0),
            unit=data.get("unit", 1.0),
            floor=data.get("floor", 0.0),
            c=data.get("c", 0.0),
        )

    @property
    def specification(self) -> Specification:
        """The constant's specification (:data:`certify.theorems.constants.SPECIFICATIONS`)."""
        return SPECIFICATIONS[self.constant]

    @property
    def sense(self) -> Sense:
        return self.specification.sense

    def every_chart(self) -> list[Chart]:
        """Every chart of the constant's sphere (``R^r`` or ``R^{r+1}``): in error coordinates (docs/theory.md §6.5),
        but the constants of ``V`` alone (``V > 0``, H3's ``v1``) of a ``V`` whose family asks for charts of ``z``
        (:attr:`Family.state_charts`) in ``z``."""
        ctrl = self.controller
        r, switching = ctrl.r, ctrl.switching
        own = self.constant in (Constant.POSITIVITY, Constant.V1)
        in_z = own and getattr(ctrl, "state_charts", False)
        errors = () if in_z else error_levels(r, switching)
        levels = getattr(ctrl, "base", ctrl)  # a synthesised V keeps its base controller's levels
        charts = sphere_charts if self.specification.sphere is Sphere.STATE else extended_charts
        return charts(r, switching, coordinate_powers(r, errors), errors=errors, levels=levels)

    def charts(self) -> list[Chart]:
        """The charts the extremum is taken over: :meth:`every_chart`, or one of each mirror pair when the
        controller is mirror-symmetric, since then every constant's ``f`` is even (docs/theory.md §6.6)."""
        charts = self.every_chart()
        return one_of_each_mirror_pair(charts) if self.controller.mirror_symmetric else charts

    def exact(self, chart: Chart, params) -> mpmath.mpf:
        """The minimised ``f`` at one point of ``chart`` (float parameters) in 50-digit arithmetic, with the
        controller's own ``sign`` across a switching surface (``nan`` where ``den = 0``)."""
        with mpmath.workdps(50):
            values = [mpmath.mpf(float(x)) for x in params]
            num, den = self.ratio(chart, values, mpmath_namespace, switching=False)
            return +num if den is None else (num / den if den != 0 else mpmath.nan)

    def ratio(self, chart: Chart, params, xp=interval_namespace, switching: bool = True) -> tuple:
        """``(num, den)`` on boxes of ``chart`` over the namespace ``xp`` (``den`` is ``None`` for 1)."""
        spec = self.specification
        if spec.sphere is Sphere.STATE:
            terms, _ = terms_on(self.controller, chart, params, xp=xp, switching=switching, floor=self.floor)
        else:
            terms = host_on(
                self.controller, self.gains, chart, params, xp=xp, switching=switching, floor=self.floor, c=self.c
            )
        return spec.ratio(terms, self, xp)

    def delta0_at(self, chart: Chart, params) -> mpmath.mpf:
        """For a flow margin (``m`` or ``m'``): the ratio ``delta0`` (``delta0'``) of the same flow condition,
        ``(-Wdot - d' W^{2/3}) / gain`` with ``gain`` its load at ``rho = 1``, at one point of ``chart`` in 50
        digits (``nan`` where ``gain = 0``): what a point with ``m <= 0`` says of ``delta0`` (docs/theory.md §4, §5)."""
        with mpmath.workdps(50):
            xp = mpmath_namespace
            values = [mpmath.mpf(float(x)) for x in params]
            h = host_on(self.controller, self.gains, chart, params=values, xp=xp, switching=False)
            slack = flow_slack(h, self.A, self.decay, xp=xp)
            gain = Perturbation(self.specification.theorem, rho=1.0).load(h, self.A, self.gains, xp)
            return slack / gain if gain != 0 else mpmath.nan
