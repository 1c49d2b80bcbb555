"""Power charts (docs/theory.md §6.5): the parameter ``t_j`` of a coordinate ``z_j = sig(t_j)^k_j`` covers the
same sphere, and first-order forms see the Hoelder powers ``|z_j|^a`` as powers of ``t_j`` with bounded
derivatives where ``k_j a >= 1``."""

from __future__ import annotations

from fractions import Fraction as F

import mpmath
import numpy as np
import pytest

from certify.rigorous import forms
from certify.rigorous.charts import ChartKind, coordinate_powers, extended_charts, locate, sphere_charts
from certify.rigorous.objectives import Constant, ConstantObjective
from controllers import make_controller
from controllers.arith.floats import mpmath_namespace
from controllers.arith.forward import ForwardNamespace


def test_powers_follow_hongs_exponents():
    """``k_j = ceil(1 / beta_{j-1})`` where ``beta_{j-1} < 1`` (``w_1 = sig(z_1)^{beta_0}``) and
    ``ceil(1 / (beta_{j-1} - 1))`` where it lies in ``(1, 2)``: ``beta = (4/5, 5/4, 2, 7/2)`` at r = 4,
    ``(3/4, 4/3, 5/2)`` at r = 3, ``(2/3, 3/2)`` at r = 2."""
    assert coordinate_powers(2) == (2, 2)
    assert coordinate_powers(3) == (2, 3, 1)
    assert coordinate_powers(4) == (2, 4, 1, 1)


@pytest.mark.parametrize("r", [2, 3, 4])
def test_a_power_chart_maps_its_parameters_onto_the_sphere_and_back(r):
    rng = np.random.default_rng(r)
    powers = coordinate_powers(r)
    charts = sphere_charts(r, False, powers) + extended_charts(r, False, powers)
    for chart in charts:
        if chart.kind is ChartKind.POLAR:
            continue  # its point is a dilation of zhat: located by its own round trip in test_rigorous
        for params in chart.lo + (chart.hi - chart.lo) * rng.random((20, len(chart.lo))):
            point = chart.point(params)
            zhat = point[:r]
            assert np.max(np.abs(zhat)) == 1.0 and zhat[chart.axis] == chart.side
            found = locate(charts, point)
            assert found is not None and found[0] == chart
            np.testing.assert_allclose(found[1], params, rtol=1e-12, atol=1e-12)


def _c(ctrl, chart):
    objective = ConstantObjective(Constant.C, ctrl)

    def f(params, xp):
        num, den = objective.ratio(chart, params, xp)
        return [num / den]

    return f


def test_the_gradient_along_a_power_coordinate_stays_bounded_where_the_plain_coordinate_is_not():
    """Hong's V1 at r = 4: on boxes touching ``z_2 = 0`` the derivative of ``-V1dot / V1^(1/2)`` along ``z_2`` is
    unbounded (``|z_2|^(1/4)`` in ``d_2 W_3``); along ``t_2`` (``z_2 = sig(t_2)^4``) it is bounded, and the
    centred form is then tighter than the natural one."""
    ctrl = make_controller("hong", 4, [1.0, 1.0, 4.0, 8.0])
    plain = sphere_charts(4, False)[6]  # zhat4 = +1
    power = sphere_charts(4, False, coordinate_powers(4))[6]
    assert plain.axis == power.axis == 3 and power.power(1) == 4
    rng = np.random.default_rng(0)
    centre = rng.uniform(-0.9, 0.9, (200, 3))
    lo, hi = centre - 1e-4, centre + 1e-4
    lo[:, 1], hi[:, 1] = 0.0, 1e-3
    # The smear sup |g_i| w_i along the second side is finite exactly where the gradient enclosure is bounded.
    smear = forms.enclose_and_smear(_c(ctrl, plain), lo, hi, form="centred")[1][0]
    assert not np.isfinite(smear[:, 1]).all()
    smear = forms.enclose_and_smear(_c(ctrl, power), lo, hi, form="centred")[1][0]
    assert np.isfinite(smear[:, 1]).all()
    natural = forms.enclose(_c(ctrl, power), lo, hi, form="natural")[0]
    centred = forms.enclose(_c(ctrl, power), lo, hi, form="centred")[0]
    assert (centred.hi - centred.lo < 0.5 * (natural.hi - natural.lo)).mean() > 0.9


def test_powers_of_a_marked_coordinate_enclose_the_exact_values_with_a_bounded_derivative():
    """``u = -3 sig(t)^4``: ``|u|^(5/4) = 3^(5/4) |t|^5`` and ``sig(u)^(1/4) = -3^(1/4) t``, with derivatives
    ``5 * 3^(5/4) t^4 sign(t)`` and ``-3^(1/4)`` on every box, even across ``t = 0``."""
    lo = np.array([[-0.3], [0.0], [0.2]])
    hi = np.array([[0.1], [1e-3], [0.7]])
    xp = ForwardNamespace()
    (t,) = xp.variables(lo, hi)
    u = -3 * xp.odd_power(t, 4)
    outputs = [xp.pow_abs(u, F(5, 4)), xp.sig(u, F(1, 4))]
    for g in outputs:
        assert np.isfinite(g.grad.lo).all() and np.isfinite(g.grad.hi).all()
    with mpmath.workdps(50):
        for i in range(3):
            for x in np.linspace(lo[i, 0], hi[i, 0], 11):
                ux = -3 * mpmath.mpf(float(x)) ** 4 * mpmath.sign(x)
                exact = [abs(ux) ** mpmath.mpf(1.25), mpmath_namespace.sig(ux, F(1, 4))]
                for g, v in zip(outputs, exact):
                    assert mpmath.mpf(g.value.lo[i]) <= v <= mpmath.mpf(g.value.hi[i])
    d = outputs[1].grad
    assert np.all(d.lo[0] <= -(3**0.25) + 1e-12) and np.all(d.hi[0] >= -(3**0.25) - 1e-12)
    assert np.all(d.hi[0] - d.lo[0] < 1e-9)
