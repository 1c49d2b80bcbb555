"""Every constant of the theorems is one specification (certify/theorems/, issue 30, item 1): the
objectives, the parameter checks of certificates and the sampled ratios read it, and its ratio over floats
lies in its ratio over intervals at the same points."""

from __future__ import annotations

import numpy as np
import pytest

from certify.rigorous.objectives import ConstantObjective
from certify.rigorous.specs import CONSTANTS, LEMMAS
from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.hypotheses import h1_ratio
from certify.theorems.specification import Constant, Sense, Sphere
from certify.theorems.theorem1 import control_ratio, decay_ratio, decrease_ratio, positivity_ratio
from certify.theorems.theorem2 import xi_gain_ratio
from controllers import make_controller
from controllers.arith.floats import numpy_namespace
from controllers.arith.interval import Interval, interval_namespace
from controllers.host import HostGains, host_terms

GAINS = HostGains(1.2, 1.5)


def _objective(constant: Constant, r: int = 2) -> ConstantObjective:
    ctrl = make_controller("hong", r, [1, 2, 40][:r])
    extended = SPECIFICATIONS[constant].sphere is Sphere.EXTENDED
    return ConstantObjective(constant, ctrl, GAINS if extended else None, A=30.0, decay=0.1, rho=0.01, unit=2.0, c=0.5)


def _terms(obj: ConstantObjective, x: np.ndarray, xp):
    """The terms of the constant's sphere at the points ``x`` (rows ``(z, xi)``), over floats or point intervals."""
    r = obj.controller.r
    cols = [x[:, i] for i in range(r + 1)]
    if xp is interval_namespace:
        cols = [Interval.point(c) for c in cols]
    t = obj.controller.terms(tuple(cols[:r]), xp)
    if SPECIFICATIONS[obj.constant].sphere is Sphere.STATE:
        return t
    return host_terms(t.chain, cols[r], GAINS, xp)


def test_every_constant_has_exactly_one_specification():
    """One in all the theorems' modules together, and the table holds that one."""
    from certify.theorems import hypotheses, prop1, theorem1, theorem2, theorem3

    found = [s for m in (hypotheses, theorem1, theorem2, theorem3, prop1) for s in m.SPECIFICATIONS]
    assert sorted(s.constant.value for s in found) == sorted(k.value for k in Constant)
    assert all(SPECIFICATIONS[s.constant] is s for s in found)
    assert list(SPECIFICATIONS) == list(Constant)
    assert all(spec.constant is k for k, spec in SPECIFICATIONS.items())
    assert CONSTANTS == tuple(k.value for k in Constant) and set(LEMMAS) == set(CONSTANTS)
    for k in Constant:
        obj = _objective(k)
        assert obj.sense is SPECIFICATIONS[k].sense and obj.specification is SPECIFICATIONS[k]


@pytest.mark.parametrize("r", [2, 3])
@pytest.mark.parametrize("constant", list(Constant))
def test_the_float_ratio_lies_in_the_interval_ratio_at_points(constant, r):
    obj = _objective(constant, r)
    spec = obj.specification
    x = np.random.default_rng(7).normal(size=(200, r + 1))
    value = spec.value(_terms(obj, x, numpy_namespace), obj, numpy_namespace)
    num, den = spec.parts(_terms(obj, x, interval_namespace), obj, interval_namespace)
    enclosure = num if den is None else num / den
    ok = np.isfinite(value)
    assert ok.mean() > 0.9
    slack = 1e-12 * (1 + np.abs(value[ok]))
    assert np.all(enclosure.lo[ok] - slack <= value[ok]) and np.all(value[ok] <= enclosure.hi[ok] + slack)
    assert np.median((enclosure.hi - enclosure.lo)[ok] / (1 + np.abs(value[ok]))) < 1e-9  # a point's enclosure


@pytest.mark.parametrize("constant", list(Constant))
def test_the_minimised_function_is_the_constant_or_its_negation(constant):
    obj = _objective(constant)
    spec = obj.specification
    t = _terms(obj, np.random.default_rng(3).normal(size=(50, 3)), numpy_namespace)
    num, den = spec.ratio(t, obj, numpy_namespace)
    f = num if den is None else num / den
    sign = -1.0 if spec.sense is Sense.MAX else 1.0
    assert np.array_equal(f, sign * spec.value(t, obj, numpy_namespace), equal_nan=True)


def test_the_sampled_ratios_are_the_specifications():
    """The sampled stage's ratios of :mod:`certify.theorems` are the specifications' ``f``, to the bit."""
    x = np.random.default_rng(5).normal(size=(100, 3))
    same = {
        Constant.C: lambda t, A: -h1_ratio(t),
        Constant.A_POS: lambda h, A: positivity_ratio(h),
        Constant.A_DEC: lambda h, A: decrease_ratio(h),
        Constant.DECAY: decay_ratio,
        Constant.C2: xi_gain_ratio,
        Constant.CONTROL: control_ratio,
    }
    for k, sampled in same.items():
        obj = _objective(k)
        t = _terms(obj, x, numpy_namespace)
        assert np.array_equal(sampled(t, obj.A), SPECIFICATIONS[k].value(t, obj, numpy_namespace), equal_nan=True), k
