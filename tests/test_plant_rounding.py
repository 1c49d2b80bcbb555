"""Plant-level numbers that enter a certified statement are rounded on the safe side (docs/theory.md §6.10): each
is compared here in exact rationals with the value it stands for."""

from fractions import Fraction

import mpmath
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from certify.api import certify_tuning
from certify.core.results import Status
from certify.rigorous.perturbed import certified_settling_bound
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from certify.theorems.prop1 import prop1_Phi
from certify.theorems.rounding import quotient_up
from certify.theorems.theorem2 import settling_time_bound
from certify.theorems.theorem3 import reset_jump, reset_margin, theorem3_drift
from controllers import make_controller
from controllers.arith.interval import Interval, interval_namespace
from controllers.hong import ChainData
from controllers.host import HostGains, host_terms
from controllers.plants import PAPER_PLANT, PlantBounds

F = Fraction
positive = st.floats(1e-6, 1e6, allow_nan=False, allow_infinity=False)
plants = st.builds(
    lambda gm, spread, gb, pb, pm: PlantBounds(gm, gm * (1 + spread), gb, pb, pm),
    positive,
    st.floats(0.0, 10.0),
    st.floats(0.0, 10.0),
    st.floats(0.0, 10.0),
    st.floats(0.0, 10.0),
)


def test_the_paper_plants_rho_is_at_least_one_sixth():
    """rho = (3.5 - 2.5) / (3.5 + 2.5) = 1/6; the nearest float, 0.16666666666666666, is below it."""
    assert F(PAPER_PLANT.rho) >= F(1, 6) and float(F(1, 6)) < F(1, 6)


@settings(max_examples=200, deadline=None)
@given(plant=plants)
def test_rho_is_rounded_up(plant):
    gm, gM = F(plant.gamma_m), F(plant.gamma_M)
    exact = (gM - gm) / (gM + gm)
    below = float(np.nextafter(plant.rho, 0.0))
    assert F(plant.rho) >= exact and (plant.rho == 0 or F(below) < exact)  # the least float >= rho


@settings(max_examples=200, deadline=None)
@given(plant=plants, kI=positive, v1=positive, h=positive, lam=positive)
def test_theorem3_drift_phi_and_the_reset_jump_are_rounded_up(plant, kI, v1, h, lam):
    gm, gM = F(plant.gamma_m), F(plant.gamma_M)
    gd = (gm + gM) / 2
    drift = (F(plant.phibar) + F(kI) * F(v1) * F(h) * F(plant.gammabar) / gd) / F(lam)
    assert F(theorem3_drift(plant, kI, v1, h, time_scale=lam)) >= drift
    Phi = gd * (F(plant.phibar) * gM + F(plant.phi_M) * F(plant.gammabar)) / gm**2
    assert F(prop1_Phi(plant)) >= Phi
    assert F(reset_jump(plant, kI, v1, h)) >= gM / gd * F(kI) * F(v1) * F(h)


@settings(max_examples=200, deadline=None)
@given(plant=plants, decay=positive, c2=positive, kI=positive, v1=positive)
def test_the_reset_margin_is_rounded_down_or_up_as_asked(plant, decay, c2, kI, v1):
    gm, gM = F(plant.gamma_m), F(plant.gamma_M)
    exact = F(decay) - F(c2) * gM / ((gm + gM) / 2) * F(kI) * F(v1)
    assert F(reset_margin(decay, c2, plant, kI, v1)) <= exact <= F(reset_margin(decay, c2, plant, kI, v1, upper=True))


@settings(max_examples=200, deadline=None)
@given(num=positive, den=positive, root=positive, lam=positive)
def test_lambda0_and_the_settling_bound_are_rounded_up(num, den, root, lam):
    assert F(quotient_up(num, den)) >= F(num) / F(den)
    assert F(settling_time_bound(root, den, lam)) >= 3 * F(root) / (F(den) * F(lam))


def test_a_certified_lambda0_is_at_least_phibar_over_the_certified_phi_star():
    """r = 2, Hong, l = (1, 2) on a plant with phibar = 1/3 (whose quotients are not floats)."""
    plant = PlantBounds(2.5, 3.5, 0.25, 1 / 3, 1.0)
    r = certify_tuning(2, "hong", [1.0, 2.0], plant=plant, options=CheckOptions(samples=5_000), rigor=RigorOptions())
    t2 = r.theorem2
    assert t2.status is Status.CERTIFIED
    assert F(t2.lambda0_certified) >= F(plant.phibar) / F(t2.phi_star_certified)


def test_the_certified_settling_bound_is_above_the_50_digit_value():
    """``3 W(D_lambda z0, 0)^(1/3) / (d' lambda)`` with the scaled state and ``W`` in 50 digits."""
    from certify.core.problem import Problem
    from controllers.arith.floats import mpmath_namespace

    problem = Problem(make_controller("hong", 2, (1.0, 2.0)), HostGains(1.0, 1.0), PAPER_PLANT)
    A, decay, lam, z0 = 3.3376, 0.4433, 7.08, (1.0, -1.0)
    bound = certified_settling_bound(problem, A, decay, z0, lam)
    with mpmath.workdps(50):
        y = tuple(mpmath.mpf(z) * mpmath.mpf(lam) ** (2 - i) for i, z in enumerate(z0))
        chain = problem.controller.terms(y, mpmath_namespace).chain
        W = host_terms(chain, mpmath.mpf(0), problem.gains, mpmath_namespace).W(mpmath.mpf(A))
        exact = 3 * mpmath.cbrt(W) / (mpmath.mpf(decay) * mpmath.mpf(lam))
    assert exact <= bound < exact * (1 + 1e-12)


def test_kP_minus_1_enters_the_enclosure_of_a_exactly():
    """``a = (3/2) V^(1/2) (V1dot + (kP - 1) d_r V1 u0)``: ``kP - 1`` is not a float above 2**53; the enclosure of
    ``a`` must hold the exact value for such a kP too."""
    kP = 2.0**60
    unit = Interval.point(np.array([1.0]))
    chain = ChainData(V1=unit, V1dot=Interval.point(np.array([0.0])), u0=unit, drV1=-unit, zr=unit)
    h = host_terms(chain, Interval.point(np.array([0.0])), HostGains(kP, 1.0), interval_namespace)
    exact = -F(3, 2) * (F(kP) - 1)  # V = V1 = 1
    assert F(h.a.lo[0]) <= exact <= F(h.a.hi[0])
