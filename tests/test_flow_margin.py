"""The flow margins of Theorem 3 and Proposition 1 (docs/theory.md §4, §5): ``m(rho) = (slack - rho gain) /
W^(2/3)`` is enclosed soundly on boxes (against 50 digits), its sign at a point is that of ``delta0 - rho``
(``slack / gain`` computed here from the closed-loop terms, not from the margin's code), and the rigorous
stage proves ``rho < delta0'`` with it where the samples say so."""

from __future__ import annotations

from fractions import Fraction

import mpmath
import numpy as np
import pytest
from budgets import CEILING
from exact_points import cluster

from certify.api import certify_tuning
from certify.core.results import Outcome, Status
from certify.rigorous.bounding import bounds
from certify.rigorous.charts import box_params
from certify.rigorous.objectives import Constant, ConstantObjective, host_on
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from certify.theorems.theorem1 import W23
from controllers import make_controller
from controllers.arith.floats import mpmath_namespace
from controllers.host import HostGains
from reports.document import value_status

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")  # interval code must not leak warnings

GAINS = HostGains(1.5, 2.0)  # kP != 1, kI != 1: each coefficient of the gains matters
MARGINS = (Constant.THEOREM3_MARGIN, Constant.PROP1_MARGIN)


def _controllers():
    return [make_controller("hong", 2, [1.0, 2.0]), make_controller("hong", 3, [1.0, 2.0, 40.0])]


def _objective(constant: Constant, ctrl, rho: float, A: float = 3.0) -> ConstantObjective:
    return ConstantObjective(constant, ctrl, GAINS, A=A, decay=0.3, rho=rho)


def _ratio_at(objective: ConstantObjective, chart, point) -> tuple:
    """``(slack, gain, W^(2/3))`` at a point in 50 digits, from the closed-loop terms of docs/theory.md §4, §5."""
    with mpmath.workdps(50):
        xp, A = mpmath_namespace, objective.A
        h = host_on(objective.controller, GAINS, chart, [mpmath.mpf(float(x)) for x in point], xp=xp)
        w23 = W23(h, A, xp)
        slack = -h.Wdot(A) - objective.decay * w23
        if objective.constant is Constant.THEOREM3_MARGIN:
            t = h.theorem3_terms(A, xp)
            gain = GAINS.kP * t.gain + GAINS.kI * t.integral
        else:
            gain = h.prop1_terms(A, xp).gain
        return slack, gain, w23


@pytest.mark.parametrize(
    "constant", [pytest.param(k, marks=pytest.mark.slow) if k is Constant.PROP1_MARGIN else k for k in MARGINS]
)
def test_the_margins_enclosures_contain_its_50_digit_values_on_random_boxes(constant):
    """Every chart, clusters of points inside boxes (near coordinate zeros and ``e = 0``): the quotient's
    enclosure and the search's lower bound (natural and monotone forms) hold the 50-digit value of ``m``."""
    rng = np.random.default_rng(7)
    pairs = 0
    for ctrl in _controllers():
        objective = _objective(constant, ctrl, rho=0.15)
        for chart in objective.every_chart():
            for _ in range(3):
                pts, lo, hi = cluster(rng, ctrl, chart)
                num, den = objective.ratio(chart, box_params(lo, hi))
                with np.errstate(all="ignore"):
                    q = num / den
                low = {form: bounds(objective, chart, lo, hi, form=form) for form in ("natural", "monotone")}
                for p in pts:
                    value = objective.exact(chart, p)
                    if not mpmath.isfinite(value):  # W = 0 at the point (A = 3 does not make W > 0 everywhere)
                        continue
                    with mpmath.workdps(50):
                        for form, bound in low.items():  # valid on every box, also where W^(2/3) may vanish
                            assert all(mpmath.mpf(b) <= value for b in bound), (form, chart.label, p.tolist())
                        inside = [
                            mpmath.mpf(q.lo[i]) <= value <= mpmath.mpf(q.hi[i]) for i in np.flatnonzero(den.lo > 0)
                        ]
                    assert all(inside), (chart.label, p.tolist())
                    pairs += len(inside)
    assert pairs >= 5000, pairs


@pytest.mark.parametrize("constant", MARGINS)
def test_the_margin_is_positive_at_a_point_iff_the_ratio_there_exceeds_rho(constant):
    """At points with ``gain > 0`` and ``W > 0``: ``m(rho) > 0`` iff ``slack / gain > rho``, in 50 digits, with
    ``rho`` the median ratio (both signs occur); ``delta0_at`` is that ratio."""
    rng = np.random.default_rng(11)
    for ctrl in _controllers():
        probe = _objective(constant, ctrl, rho=0.0, A=40.0)
        points = []
        for chart in probe.every_chart():
            for p in chart.lo + (chart.hi - chart.lo) * rng.random((12, len(chart.lo))):
                slack, gain, w23 = _ratio_at(probe, chart, p)
                if gain > 0 and w23 > 0:
                    with mpmath.workdps(50):
                        ratio = slack / gain
                        assert abs(probe.delta0_at(chart, p) - ratio) <= mpmath.mpf(10) ** -40 * abs(ratio)
                    points.append((chart, p, ratio))
        rho = float(np.median([float(r) for _, _, r in points]))
        objective = _objective(constant, ctrl, rho=rho, A=40.0)
        signs = []
        for chart, p, ratio in points:
            m = objective.exact(chart, p)
            assert (m > 0) == (ratio > rho), (chart.label, p.tolist(), m, ratio, rho)
            signs.append(bool(m > 0))
        assert any(signs) and not all(signs)


def test_a_good_order_two_tuning_gets_rho_below_delta0_prime_certified():
    """r = 2, Hong, l = (1, 1.606), kP = 2, kI = 1, d' = 0.05 d: Proposition 1 holds on the samples
    (delta0' = 0.23 > rho = 1/6) and the flow margin proves it; delta0' itself stays sampled and is shown so."""
    result = certify_tuning(
        2,
        "hong",
        [1.0, 1.606],
        kP=2.0,
        kI=1.0,
        options=CheckOptions(samples=20_000, decay_fraction=0.05),
        rigor=RigorOptions(max_boxes=50_000, seconds=CEILING),
    )
    p1 = result.prop1
    assert p1.status is Status.CERTIFIED and p1.delta0_sampled > 1 / 6
    proof = p1.proofs[0]
    assert proof.constant == "prop1_flow_margin" and proof.outcome is Outcome.CONVERGED
    # (the sampled margin is at d' = 0.05 d_sampled, the certified one at 0.05 d_certified: not comparable)
    assert 0 < p1.flow_margin_certified == proof.bound <= proof.best and p1.flow_margin_sampled > 0
    assert p1.delta0 == p1.delta0_sampled
    data = result.to_dict()
    assert value_status(data["prop1"], "delta0") == "sampled"
    assert value_status(data["prop1"], "flow_margin") == "certified"
    # Theorem 3's (F) holds at the plant's rho too, while its reset condition (R) fails
    t3 = result.theorem3
    assert t3.flow_margin_certified > 0 and t3.status is Status.REFUTED and "(R)" in t3.reason
    assert value_status(data["theorem3"], "flow_margin") == "certified"  # (F) is proved; the theorem is not
    assert value_status(data["theorem3"], "reset_margin") == "refuted"


class _Stub:
    """A prover that returns given certified lower bounds per constant, as a search that ended so would."""

    def __init__(self, lower: dict):
        self.lower, self.asked = lower, []

    def __call__(self, objective, statement, claim=None, seed=None):
        from certify.core.results import Proof
        from certify.rigorous.optimise import Minimum

        self.asked.append(objective.constant)
        low = self.lower[objective.constant]
        outcome = Outcome.CONVERGED if np.isfinite(low) else Outcome.BUDGET
        m = Minimum(objective.name, outcome, low, upper=1.0, point=(), chart="", boxes=1, seconds=0.0, open_leaves=0)
        return m, Proof(objective.name, statement, outcome, bound=None, best=None, gap=None, boxes=1, seconds=0.0)


def test_phi_star_falls_back_on_the_flow_margin_over_c2_where_its_own_search_has_no_bound():
    """Phi* >= m' / c2 (slack - rho gain >= m' W^(2/3), |d_xi W| <= c2 W^(2/3)): with the search's bound -inf,
    Proposition 1 is certified with Phi* = m' / c2 rounded down and says so; with no certified c2 it is not;
    a search bound above the floor is kept."""
    from certify.core.problem import Problem
    from certify.core.results import Prop1, Theorem1, Theorem2
    from certify.rigorous.perturbed import certify_prop1
    from certify.theorems.prop1 import prop1_Phi
    from controllers.plants import PAPER_PLANT

    problem = Problem(make_controller("hong", 2, [1.0, 2.0]), HostGains(1.0, 1.0), PAPER_PLANT)
    t1 = Theorem1(Status.CERTIFIED, A=3.0, d=0.9, d_certified=0.9)
    t2 = Theorem2(Status.CERTIFIED, decay=0.45)
    sampled = Prop1(Status.SAMPLED, decay=0.45, delta0=0.2, Phi_star=5.0, lambda0=0.36, flow_margin=0.31)
    lost = {Constant.PROP1_MARGIN: 0.3, Constant.PROP1_PHI_STAR: -np.inf}
    p1 = certify_prop1(sampled, _Stub(lost), problem, t1, t2, c2=(0.1, 0.09))
    assert p1.status is Status.CERTIFIED and p1.flow_margin_certified == 0.3
    assert 2.99 < p1.Phi_star <= 0.3 / 0.1 and "flow margin and c2" in p1.reason
    exact = Fraction(prop1_Phi(PAPER_PLANT)) / Fraction(p1.Phi_star)  # rounded up (docs/theory.md §6.10)
    assert Fraction(p1.lambda0_certified) >= exact > Fraction(np.nextafter(p1.lambda0_certified, 0))
    none = certify_prop1(sampled, _Stub(lost), problem, t1, t2, c2=(None, 0.09))
    assert none.status is Status.UNCERTIFIED and none.lambda0_certified is None
    found = {Constant.PROP1_MARGIN: 0.3, Constant.PROP1_PHI_STAR: 4.0}
    kept = certify_prop1(sampled, _Stub(found), problem, t1, t2, c2=(0.1, 0.09))
    assert kept.Phi_star == 4.0 and kept.reason == ""
