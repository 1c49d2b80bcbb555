"""The mirror symmetry ``x -> -x`` (docs/theory.md §6.6): every constant's ``f`` is even for the controllers that
declare it, so the engine covers one chart of each mirror pair; a synthesised ``V`` with an odd term keeps all."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

from certify.pipeline import check_tuning
from certify.rigorous.charts import extended_charts, mirror, mirror_params, one_of_each_mirror_pair, sphere_charts
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.optimise import Outcome, SignClaim, minimise
from controllers import make_controller
from controllers.host import HostGains
from controllers.synthesised import Monomial, Synthesised, default_basis


def _objective(constant, ctrl) -> ConstantObjective:
    return ConstantObjective(constant, ctrl, HostGains(1.3, 0.7), A=6.0, decay=0.1, rho=0.05, unit=1.2)


def _even_synthesised(r: int, rng) -> Synthesised:
    base = make_controller("hong", r, rng.uniform(0.5, 5.0, size=r))
    basis = default_basis(base)
    theta = [rng.uniform(0.1, 1.0) if getattr(phi, "even", True) else 0.0 for phi in basis]
    return Synthesised(base, basis, theta)


def _odd_synthesised(r: int) -> Synthesised:
    """``V = W_1 + 0.5 sig(z_1)^m + W_r``: a basis with an odd monomial (the default one holds none)."""
    base = make_controller("hong", r, [1.0, 2.0, 8.0][:r])
    m = base.exponents.degree
    odd = Monomial((m / base.weights.p[0],) + (0,) * (r - 2), (True,) + (False,) * (r - 2))
    basis = (*default_basis(base)[:1], odd)
    return Synthesised(base, basis, [1.0, 0.5])


def _controllers(rng):
    for r in (2, 3):
        for name in ("hong", "modified-hong", "modified-hong-v"):
            yield make_controller(name, r, rng.uniform(0.5, 6.0, r))
        yield _even_synthesised(r, rng)


@pytest.mark.parametrize("constant", list(Constant))
def test_every_constant_is_even_under_the_mirror_in_50_digits(constant):
    """``f(mirror point) = f(point)`` on every chart, for every controller that declares the symmetry."""
    rng = np.random.default_rng(list(Constant).index(constant))
    for ctrl in _controllers(rng):
        assert ctrl.mirror_symmetric
        obj = _objective(constant, ctrl)
        for chart in obj.every_chart():
            for _ in range(3):
                p = chart.lo + (chart.hi - chart.lo) * rng.random(len(chart.lo))
                a, b = obj.exact(chart, p), obj.exact(mirror(chart), mirror_params(chart, p))
                if mpmath.isnan(a):
                    assert mpmath.isnan(b)
                    continue
                assert abs(a - b) <= mpmath.mpf(10) ** -35 * max(1, abs(a)), (ctrl, chart.label, a, b)


def test_mirror_charts_pair_up_and_the_kept_half_meets_each_pair_once():
    for r in (1, 2, 3, 4):
        for switching in (False, True):
            for charts in (sphere_charts(r, switching), extended_charts(r, switching)):
                half = one_of_each_mirror_pair(charts)
                assert 2 * len(half) == len(charts)
                assert sorted(c.label for c in half + [mirror(c) for c in half]) == sorted(c.label for c in charts)
                assert all(mirror(mirror(c)) == c for c in charts)


def test_mirror_params_map_chart_points_to_their_negatives():
    rng = np.random.default_rng(3)
    for chart in extended_charts(3, True) + sphere_charts(3, True):
        p = chart.lo + (chart.hi - chart.lo) * rng.random(len(chart.lo))
        assert np.allclose(mirror(chart).point(mirror_params(chart, p)), -chart.point(p), rtol=0, atol=1e-15)


def test_the_default_synthesis_basis_is_even():
    for r in (2, 3, 4):
        basis = default_basis(make_controller("hong", r, [1.0, 2.0, 8.0, 40.0][:r]))
        assert basis and all(phi.even for phi in basis)


def test_a_synthesised_V_with_an_odd_term_is_not_even_and_keeps_every_chart():
    ctrl = _odd_synthesised(3)
    assert not ctrl.mirror_symmetric
    obj = _objective(Constant.DECAY, ctrl)
    assert len(obj.charts()) == len(extended_charts(3, False))
    chart = obj.charts()[0]
    p = np.array([0.3, -0.4, 0.2])
    assert abs(obj.exact(chart, p) - obj.exact(mirror(chart), mirror_params(chart, p))) > 1e-6


def test_the_kept_half_certifies_the_minimum_of_the_whole_sphere():
    """Theorem 1's ``d(A)`` at r = 2 over the half and over every chart: each certified bound lies below the
    other's best point value, and the half takes about half the boxes."""
    ctrl = make_controller("hong", 2, [1.0, 2.0])
    A = check_tuning(2, "hong", [1.0, 2.0]).theorem1.A
    half = ConstantObjective(Constant.DECAY, ctrl, HostGains(1, 1), A=A)

    class Whole:
        name = half.name

        def charts(self):
            return half.every_chart()

        def ratio(self, chart, params, xp=None):
            return half.ratio(chart, params) if xp is None else half.ratio(chart, params, xp)

    a = minimise(half, gap=0.01, claim=SignClaim(0.0))
    b = minimise(Whole(), gap=0.01, claim=SignClaim(0.0))
    assert a.outcome is b.outcome is Outcome.CONVERGED
    assert a.lower <= b.upper and b.lower <= a.upper
    assert a.boxes < 0.6 * b.boxes
