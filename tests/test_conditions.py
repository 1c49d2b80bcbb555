"""Each condition of the theorems (certify/theorems/), evaluated on an interval box, encloses its float and its 50-digit
values at points of the box (one formula, three arithmetics)."""

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from certify.theorems.flow import Perturbation, Theorem, flow_inequality, flow_margin
from certify.theorems.hypotheses import h1_inequality, h1_ratio, h2_product, h3_inequality
from certify.theorems.prop1 import prop1_Phi
from certify.theorems.theorem1 import W23, decay_ratio, decrease_ratio, positivity_ratio
from certify.theorems.theorem2 import settling_time_bound, xi_gain_ratio
from certify.theorems.theorem3 import reset_jump, reset_margin, theorem3_drift
from controllers import make_controller
from controllers.arith.floats import mpmath_namespace, numpy_namespace
from controllers.arith.interval import Interval, interval_namespace
from controllers.host import HostGains, host_terms
from controllers.plants import PAPER_PLANT

PERTURBATIONS = (
    Perturbation(),
    Perturbation(Theorem.THEOREM2, drift=0.3),
    Perturbation(Theorem.THEOREM3, rho=0.1, drift=0.05),
    Perturbation(Theorem.PROP1, rho=0.2, drift=0.4),
)


def _conditions(ctrl, t, h, A, xp):
    """Every condition at the terms ``t`` (sphere of R^r) and ``h`` (sphere of R^{r+1}), by name."""
    out = {
        "h1_ratio": h1_ratio(t, xp),
        "h1_inequality": h1_inequality(t, 0.3, xp),
        "h2_product": h2_product(ctrl, t, xp),
        "h3_inequality": h3_inequality(t, 2.0, xp),
        "positivity_ratio": positivity_ratio(h, xp),
        "decrease_ratio": decrease_ratio(h, xp),
        "W23": W23(h, A, xp),
        "decay_ratio": decay_ratio(h, A, xp),
        "flow_margin": flow_margin(h, A, 0.2, xp),
        "xi_gain_ratio": xi_gain_ratio(h, A, xp),
    }
    for p in PERTURBATIONS:
        out[f"flow_inequality[{p.theorem.value}]"] = flow_inequality(h, A, 0.2, p, xp)
    return out


def _evaluate(ctrl, gains, A, z, xi, xp):
    t = ctrl.terms(z, xp)
    return _conditions(ctrl, t, host_terms(t.chain, xi, gains, xp), A, xp)


@settings(max_examples=40, deadline=None)
@given(
    name=st.sampled_from(["hong", "modified-hong-v"]),
    r=st.integers(1, 4),
    seed=st.integers(0, 2**32 - 1),
    log_width=st.floats(-6, -1),
)
def test_conditions_enclose_their_float_and_50_digit_values(name, r, seed, log_width):
    rng = np.random.default_rng(seed)
    ctrl = make_controller(name, r, rng.uniform(0.5, 4, r))
    gains, A = HostGains(1 + rng.random(), 0.5 + rng.random()), float(rng.uniform(1, 20))
    # A box away from the switching surface and the origin: the conditions are single-valued there.
    centre = rng.uniform(-1, 1, r + 1)
    centre[rng.integers(r)] = rng.choice([-1.0, 1.0])
    width = 10.0**log_width
    lo, hi = centre - width, centre + width
    box = [Interval(np.array([a]), np.array([b])) for a, b in zip(lo, hi)]
    with np.errstate(all="ignore"):
        enclosed = _evaluate(ctrl, gains, A, tuple(box[:r]), box[r], interval_namespace)
        points = rng.uniform(lo, hi, size=(40, r + 1))
        floats = _evaluate(ctrl, gains, A, tuple(points[:, :r].T), points[:, r], numpy_namespace)
    for key, enc in enclosed.items():
        lo_k, hi_k = float(enc.lo[0]), float(enc.hi[0])
        values = floats[key]
        finite = np.isfinite(values)
        slack = 1e-12 * np.maximum(np.abs(values), 1.0)
        assert np.all((values[finite] >= lo_k - slack[finite]) & (values[finite] <= hi_k + slack[finite])), key
    with mpmath.workdps(50):
        for p in points[:3]:
            mp = _evaluate(
                ctrl, gains, A, tuple(mpmath.mpf(float(c)) for c in p[:r]), mpmath.mpf(float(p[r])), mpmath_namespace
            )
            for key, enc in enclosed.items():
                value = mp[key]
                if mpmath.isfinite(value):
                    assert enc.lo[0] <= value <= enc.hi[0], (key, p, value, enc)


def test_plant_numbers_by_hand():
    """Theorem 3's drift, Proposition 1's Phi, the reset jump and (R) for the paper's plant, by hand."""
    plant = PAPER_PLANT  # gamma in [2.5, 3.5], |gamma'| <= 0.25, |phi'| <= 1, |phi| <= 1
    assert theorem3_drift(plant, kI=2.0, v1=3.0, reset_period=1.0, time_scale=4.0) == pytest.approx(
        (1 + 2 * 3 * 0.25 / 3.0) / 4
    )
    assert prop1_Phi(plant) == pytest.approx(3.0 * (1 * 3.5 + 1 * 0.25) / 2.5**2)
    assert reset_jump(plant, kI=2.0, v1=3.0, reset_period=0.5) == pytest.approx(3.5 / 3.0 * 2 * 3 * 0.5)
    assert reset_margin(0.4, 0.1, plant, 2.0, 3.0) == pytest.approx(0.4 - 0.1 * 3.5 / 3.0 * 6)
    assert reset_margin(0.4, 0.1, plant, 2.0, 3.0, share=0.5) == pytest.approx(0.2 - 0.1 * 3.5 / 3.0 * 6)
    assert settling_time_bound(2.0, 0.5, 3.0) == pytest.approx(4.0)


def test_flow_inequality_is_linear_in_its_perturbation_coefficients():
    """The load of each theorem is the sum of its terms weighted by rho (times kP, kI) and the drift."""
    ctrl = make_controller("hong", 3, (1.0, 2.0, 40.0))
    gains, A = HostGains(1.5, 0.7), 12.0
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, size=(200, 4))
    x[:, 0] = 1.0
    t = ctrl.terms(tuple(x[:, :3].T))
    h = host_terms(t.chain, x[:, 3], gains)
    base = flow_inequality(h, A, 0.1)
    t3, p1 = h.theorem3_terms(A), h.prop1_terms(A)
    th3 = flow_inequality(h, A, 0.1, Perturbation(Theorem.THEOREM3, rho=0.2, drift=0.3))
    assert np.allclose(th3 - base, 0.2 * 1.5 * t3.gain + 0.2 * 0.7 * t3.integral + 0.3 * t3.drift)
    pr = flow_inequality(h, A, 0.1, Perturbation(Theorem.PROP1, rho=0.2, drift=0.3))
    assert np.allclose(pr - base, 0.2 * p1.gain + 0.3 * p1.drift)
    th2 = flow_inequality(h, A, 0.1, Perturbation(Theorem.THEOREM2, drift=0.3))
    assert np.allclose(th2 - base, 0.3 * np.abs(h.dxi_W(A)))
    assert np.allclose(decay_ratio(h, A) - 0.1, flow_margin(h, A, 0.1))
