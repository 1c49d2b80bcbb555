"""Synthesised Lyapunov functions (docs/theory.md §1.3): the family, the LP with cutting planes, the Farkas
certificate, and the synthesised V1 through the sampled and rigorous stages."""

import json
from dataclasses import replace

import mpmath
import numpy as np
import pytest
from budgets import CEILING
from hypothesis import given, settings
from hypothesis import strategies as st
from test_controllers import degrees, evaluate, mp_gradient, sphere_points

from certify.api import certify_tuning
from certify.core.problem import Problem
from certify.core.results import Status
from certify.core.sphere import subsphere_points
from certify.pipeline import check_tuning
from certify.rigorous.certificate import recheck
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.optimise import Outcome, SignClaim, minimise
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions, lyapunov_controller
from certify.simulation.confirmation import certificate_root, check_envelope, converged
from certify.simulation.integrators import simulate, sphere_initial_conditions
from certify.simulation.loops import ClosedLoop
from certify.synthesis import cutting_planes as S
from certify.synthesis.farkas import check_infeasibility
from certify.synthesis.lp import (
    decay_rate,
    flow_constraints,
    positivity_constraints,
    smallest_theta,
    solve_margin_lp,
    solve_rate_lp,
    widest_margin_theta,
)
from controllers import Weights, components, make_controller
from controllers.arith.floats import mpmath_namespace
from controllers.arith.interval import Interval, interval_namespace
from controllers.host import HostGains
from controllers.plants import PAPER_PLANT
from controllers.synthesised import LevelTerm, Synthesised, default_basis, family
from controllers.validation import InvalidParameterError

FAST = S.SynthesisOptions(samples=4_000, positivity_samples=1_000, batch=20_000, fresh=40_000, cuts=200)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def random_synthesised(r, rng, name="hong"):
    base = make_controller(name, r, rng.uniform(0.5, 5.0, size=r))
    basis = default_basis(base)
    return Synthesised(base, basis, rng.uniform(-1, 1, size=len(basis)))


@pytest.mark.parametrize("r", [1, 2])
def test_synthesis_finds_a_strict_lyapunov_function_for_low_orders(r):
    base = make_controller("hong", r, (1.0, 2.0)[:r])
    syn = S.synthesise(base, FAST)
    assert syn.status == "found" and syn.eta > 0 and syn.violations == 0 and syn.validated == FAST.fresh
    t = syn.lyapunov.terms(components(sphere_points(r, 5_000, np.random.default_rng(7))))
    assert np.all(t.V0 > 0) and np.all(t.V1dot < 0)


@settings(max_examples=15, deadline=None)
@given(r=st.integers(1, 4), seed=seeds, eps=st.floats(0.05, 20.0))
def test_synthesised_V1_is_homogeneous(r, seed, eps):
    rng = np.random.default_rng(seed)
    ctrl = random_synthesised(r, rng)
    x = sphere_points(r, 32, rng) * rng.uniform(0.2, 3.0, size=(32, 1))
    xi = rng.uniform(-2, 2, size=32)
    w = Weights(r)
    base, scaled = evaluate(ctrl, x, xi), evaluate(ctrl, w.dilate(x, eps), xi * eps ** float(w.q))
    for key in ("u0", "V0", "V1", "drV1", "V1dot", "W", "Wdot"):
        if key in ("V1", "drV1", "W", "Wdot") and np.any(base["V0"] <= 0):
            continue  # V^lam of a non-positive V is not the function of the theorem
        expect = eps ** float(degrees(r)[key]) * base[key]
        np.testing.assert_allclose(scaled[key], expect, rtol=1e-9, atol=1e-11 * np.max(np.abs(expect)), err_msg=key)


@settings(max_examples=15, deadline=None)
@given(r=st.integers(2, 4), seed=seeds)
def test_synthesised_gradient_matches_high_precision_differences(r, seed):
    rng = np.random.default_rng(seed)
    ctrl = random_synthesised(r, rng)
    point = sphere_points(r, 1, rng)[0]
    t = ctrl.terms(components(point))
    if any(abs(float(wk)) < 1e-3 for wk in t.w) or not float(t.V0) > 1e-3:
        return  # too close to a singular set for a difference quotient, or V not positive
    with mpmath.workdps(50):
        reference = mp_gradient(ctrl, point)
    for j, (g, ref) in enumerate(zip(t.grad_V1, reference)):
        assert abs(float(g) - float(ref)) <= 1e-7 * max(1.0, abs(float(ref))), (j, float(g), float(ref))


@settings(max_examples=20, deadline=None)
@given(r=st.integers(1, 5), seed=seeds, name=st.sampled_from(["hong", "modified-hong-v"]))
def test_H2_holds_identically_for_every_synthesised_V1(r, seed, name):
    """``d_r V = w_r`` whatever ``theta``: ``F`` does not depend on ``z_r``, so ``d_r V1 u0 <= 0``."""
    rng = np.random.default_rng(seed)
    ctrl = random_synthesised(r, rng, name)
    z = sphere_points(r, 500, rng)
    t = ctrl.terms(components(z))
    np.testing.assert_array_equal(t.drV1, np.abs(t.V0) ** float(ctrl.exponents.lam - 1) * t.w[-1])
    assert np.all(t.drV1 * t.u0 <= 0)
    moved = z.copy()
    moved[:, -1] = rng.uniform(-1, 1, size=len(z))
    np.testing.assert_array_equal(ctrl.terms(components(moved)).W[0], t.W[0])  # F ignores z_r


@pytest.mark.parametrize("r", [2, 3, 4])
def test_own_gain_level_terms_rebuild_hongs_V1(r):
    """``theta = 1`` on Hong's own ``W_1..W_{r-1}`` gives Hong's ``V1``, gradient and ``V1dot``."""
    base = make_controller("hong", r, (1.0, 2.0, 5.0, 30.0)[:r])
    basis = tuple(LevelTerm(r, k, tuple(base.gains[: k - 1])) for k in range(1, r))
    ctrl = Synthesised(base, basis, (1.0,) * len(basis))
    z = components(sphere_points(r, 2_000, np.random.default_rng(r)))
    a, b = ctrl.terms(z), base.terms(z)
    for key in ("V0", "V1", "V1dot", "u0"):
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=1e-12, atol=1e-13, err_msg=key)
    for ga, gb in zip(a.grad_V1, b.grad_V1):
        np.testing.assert_allclose(ga, gb, rtol=1e-12, atol=1e-13)


def test_interval_terms_enclose_the_point_values():
    rng = np.random.default_rng(3)
    ctrl = random_synthesised(3, rng)
    centre = sphere_points(3, 200, rng)
    width = 10.0 ** rng.uniform(-6, -2, size=(200, 3))
    lo, hi = np.clip(centre - width, -1, 1), np.clip(centre + width, -1, 1)
    boxes = ctrl.terms(tuple(Interval(lo[:, j], hi[:, j]) for j in range(3)), interval_namespace)
    inside = lo + rng.random((200, 3)) * (hi - lo)
    points = ctrl.terms(components(inside))
    for key in ("V0", "V1dot"):
        assert np.all(getattr(boxes, key).contains(getattr(points, key))), key


def test_cutting_planes_never_report_success_while_a_fresh_sample_violates(monkeypatch):
    """A fresh batch that always holds a violating point (a NaN row, score +inf, never a valid cut)."""
    real = S.sample_sphere
    calls = []

    def poisoned(controller, n, rng):
        sample = real(controller, n, rng)
        calls.append(n)
        if len(calls) == 1:  # the initial LP points stay honest
            return sample
        z = sample.z.copy()
        z[0] = np.nan
        return replace(sample, z=z)

    monkeypatch.setattr(S, "sample_sphere", poisoned)
    syn = S.synthesise(make_controller("hong", 2, (1.0, 2.0)), replace(FAST, rounds=3))
    assert syn.status == "not_converged" and syn.rounds == 3 and syn.violations > 0
    assert all(bad > 0 for _, _, bad in syn.history)
    assert "goes on as a candidate" in syn.message  # the last V, labelled as such (tests/test_synthesis_candidate.py)


def test_cutting_planes_add_violations_until_fresh_samples_show_none():
    opts = replace(FAST, samples=60, positivity_samples=20, cuts=50)
    base = make_controller("hong", 3, (1.0, 2.0, 8.0))
    syn = S.synthesise(base, opts)
    assert syn.status == "found" and syn.rounds > 1  # 60 points were not enough: cuts were needed
    assert syn.history[0][2] > 0 and syn.history[-1][2] == 0
    assert syn.constraints > opts.samples + opts.positivity_samples
    # An independent fresh set, checked through the controller interface rather than the LP's rows:
    # Vdot = V1dot / V^(lam - 1) on the sphere of R^r, F = W_1 (the F part) on the sphere of R^(r-1).
    rng, V = np.random.default_rng(12345), syn.lyapunov
    t = V.terms(components(S.sample_sphere(base, 50_000, rng).z))
    vdot = t.V1dot / np.abs(t.V0) ** (base.exponents.lam - 1)
    y = subsphere_points(base.weights.p[: base.r - 1], 10_000, rng)
    F = V.terms(components(np.concatenate([y, np.zeros((len(y), 1))], axis=1))).W[0]
    assert np.mean(vdot > -syn.rate / 2 * t.V0) < 1e-3 and np.mean(F < opts.eps / 2) < 1e-3


def test_rate_lp_raises_the_decay_rate_of_the_margin_solution_to_what_the_V_has_at_the_points():
    """docs/theory.md §1.3: Dinkelbach's steps never lower the rate, and the rate returned is
    min -Vdot/V at the points, recomputed here through the controller interface."""
    base = make_controller("hong", 3, (1.0, 2.0, 8.0))
    basis, rng = default_basis(base), np.random.default_rng(5)
    z = S.sample_sphere(base, 3_000, rng).z
    y = subsphere_points(base.weights.p[:2], 1_000, rng)
    rows = flow_constraints(base, basis, z)
    positivity = positivity_constraints(base, basis, y)
    theta0, eta, _, _, _ = solve_margin_lp(rows[0], rows[1], positivity, FAST)
    assert eta > 0
    theta, rate, _ = solve_rate_lp(rows, positivity, FAST, theta0)
    assert rate > decay_rate(rows, theta0) > 0
    t = Synthesised(base, basis, theta).terms(components(z))
    vdot = t.V1dot / np.abs(t.V0) ** (base.exponents.lam - 1)
    assert rate == pytest.approx(np.min(-vdot / t.V0), rel=1e-9)
    assert np.all(positivity[0] @ theta + positivity[1] >= FAST.eps * (1 - 1e-9))


@pytest.mark.parametrize("fam", ["energies", "free"])
def test_margin_regulariser_keeps_the_rate_and_widens_the_least_value_per_coefficient_size(fam):
    """The "margin" LP's ``theta`` keeps ``Vdot <= -rate V`` and the floor at the points, and its least positivity
    value per unit of ``1 + |theta|_1`` is at least that of the "sparse" LP's ``theta`` (which its LP admits,
    scaled by ``1 / (1 + |theta|_1)``), so at least as large as any ``theta`` of the same rate."""
    base = make_controller("hong", 3, (1.0, 2.0, 8.0))
    opts, rng = S.SynthesisOptions(family=fam), np.random.default_rng(7)
    basis = family(fam).basis(base)
    z = S.sample_sphere(base, 2_000, rng).z
    y = z if fam == "free" else subsphere_points(base.weights.p[:2], 1_000, rng)
    rows, positivity = flow_constraints(base, basis, z), positivity_constraints(base, basis, y)
    theta0, eta, _, _, _ = solve_margin_lp(rows[0], rows[1], positivity, opts)
    assert eta > 0
    _, best, _ = solve_rate_lp(rows, positivity, opts, theta0)
    rate = opts.keep * best
    D, d0, P, p0 = rows

    def ratio(theta):
        return np.min(positivity[0] @ theta + positivity[1]) / (1 + np.abs(theta).sum())

    sparse, margin = smallest_theta(rows, positivity, opts, rate), widest_margin_theta(rows, positivity, opts, rate)
    scale = 1 + np.abs(margin).sum()
    assert np.all(D @ margin + d0 + rate * (P @ margin + p0) <= 1e-6 * scale)
    assert np.all(positivity[0] @ margin + positivity[1] >= opts.eps - 1e-6 * scale)
    assert ratio(margin) >= ratio(sparse) * (1 - 1e-6) - 1e-9
    assert ratio(margin) > 1.2 * ratio(sparse)  # here they differ: 0.62 against 0.48, 0.048 against 0.00028
    assert decay_rate(rows, margin) == pytest.approx(rate, rel=1e-3) or decay_rate(rows, margin) > rate


def test_unknown_regulariser_is_refused_with_the_choices():
    with pytest.raises(InvalidParameterError, match="`regularise` must be one of sparse, margin"):
        S.SynthesisOptions(regularise="smallest")


@pytest.fixture(scope="module")
def infeasible():
    base = make_controller("hong", 3, (1.0, 2.0, 1.0))
    return base, S.synthesise(base, FAST)


def test_infeasible_tuning_comes_with_an_exactly_checked_certificate(infeasible):
    base, syn = infeasible
    assert syn.status == "infeasible" and syn.eta < 0 and syn.certificate_check <= 0 and syn.lyapunov is None
    assert check_infeasibility(base, default_basis(base), syn.infeasibility) <= 0
    # The certificate's statement, checked directly: the best theta on its points alone has Vdot >= 0 somewhere.
    cert = syn.infeasibility
    D, d0, _, _ = flow_constraints(base, default_basis(base), np.array(cert.z))
    positivity = positivity_constraints(base, default_basis(base), np.array(cert.positivity_points))
    _, eta, _, _, _ = solve_margin_lp(D, d0, positivity, FAST, eps=0.0)
    assert eta <= 0


def test_tampered_infeasibility_certificate_is_rejected(infeasible):
    base, syn = infeasible
    basis, cert = default_basis(base), syn.infeasibility
    rng = np.random.default_rng(0)
    other = tuple(map(tuple, S.sample_sphere(base, len(cert.z), rng).z))
    tampered = [
        replace(cert, z=other),  # the multipliers on other points
        replace(cert, mu=tuple(0.0 for _ in cert.mu)),  # positivity of F dropped
        replace(cert, y=tuple(v * (1 + 9 * (i == 0)) for i, v in enumerate(cert.y))),  # one weight changed
    ]
    for t in tampered:
        assert check_infeasibility(base, basis, t) > 0
    with pytest.raises(ValueError):
        check_infeasibility(base, basis, replace(cert, y=tuple(-v for v in cert.y)))


def test_infeasible_synthesis_refutes_H1_for_the_family():
    res = check_tuning(
        3, "hong", (1.0, 2.0, 1.0), options=CheckOptions(samples=2_000), lyapunov="synthesised", synthesis=FAST
    )
    assert res.hypotheses.H1.status is Status.REFUTED and "Farkas" in res.hypotheses.H1.reason
    assert res.synthesis["status"] == "infeasible" and res.refuted and not res.holds


def test_a_non_positive_synthesised_V_is_refuted_on_samples_and_by_the_prover():
    base = make_controller("hong", 2, (1.0, 2.0))
    basis = default_basis(base)
    ctrl = Synthesised(base, basis, tuple(-1.0 if b.name == "W_1" else 0.0 for b in basis))  # F = -W_1 < 0
    problem = Problem(ctrl, HostGains(1.0, 1.0), PAPER_PLANT)
    from certify.sampled.hypotheses import sample_hypotheses

    hyp, _ = sample_hypotheses(problem, S.sample_sphere(base, 2_000, np.random.default_rng(0)).z, starts=6)
    assert hyp.H1.status is Status.REFUTED and hyp.H1.counterexample.claim == "V > 0"
    positivity = ConstantObjective(Constant.POSITIVITY, ctrl)
    m = minimise(positivity, claim=SignClaim(0.0, strict=True, stop=True), max_boxes=20_000, seconds=CEILING)
    assert m.outcome is Outcome.REFUTED


@pytest.fixture(scope="module")
def order_two():
    return certify_tuning(
        2,
        "hong",
        (1.0, 2.0),
        options=CheckOptions(samples=20_000),
        rigor=RigorOptions(max_boxes=50_000, seconds=CEILING, progress=False, keep_boxes=True),
        lyapunov="synthesised",
        synthesis=FAST,
    )


def test_order_two_synthesised_certificate_is_proved_and_rechecks(order_two, tmp_path):
    result, certificate = order_two, order_two.certificate
    h = result.hypotheses
    assert all(g.status is Status.CERTIFIED for g in (h.H1, h.H2, h.H3, result.theorem1))
    assert result.input.lyapunov == "synthesised" and result.synthesis["status"] == "found"
    assert isinstance(lyapunov_controller(result), Synthesised)
    path = tmp_path / "cert.json"
    path.write_text(json.dumps(certificate))
    assert recheck(path).confirmed


def test_a_floor_of_V_is_used_only_as_far_as_the_certificate_proves_it(order_two, tmp_path):
    """docs/theory.md §6.7: the objectives after H1 clip V1 at the floor H1's proof of V > 0 certified; a
    certificate whose floor exceeds its proved bound of V, or lacks that proof, is rejected."""
    certificate = order_two.certificate
    positivity = [c for c in certificate["claims"] if c["objective"]["constant"] == "V"]
    floored = [c for c in certificate["claims"] if c["objective"].get("floor", 0.0) > 0]
    assert len(positivity) == 1 and floored
    assert all(c["objective"]["floor"] <= positivity[0]["bound"] for c in floored)

    def rejected(edit):
        data = json.loads(json.dumps(certificate))
        edit(data)
        out = tmp_path / "floor.json"
        out.write_text(json.dumps(data))
        result = recheck(out)
        return not result.confirmed and "floor" in result.message

    def raise_floor(data):
        claim = next(c for c in data["claims"] if c["objective"].get("floor", 0.0) > 0)
        claim["objective"]["floor"] = 2 * positivity[0]["bound"]

    def drop_positivity(data):
        data["claims"] = [c for c in data["claims"] if c["objective"]["constant"] != "V"]

    assert rejected(raise_floor) and rejected(drop_positivity)


def test_floored_enclosures_contain_the_50_digit_values():
    """The floor clips V1 from below by a certified minimum of V on the cube's faces: every clipped enclosure
    still contains the exact value of each constant at points of its boxes."""
    ctrl = Synthesised(make_controller("hong", 2, (1.0, 2.0)), *_order_two_family())
    rng = np.random.default_rng(3)
    floor = ConstantObjective(Constant.POSITIVITY, ctrl)
    low = minimise(floor, claim=SignClaim(0.0), max_boxes=20_000, seconds=CEILING).lower
    assert low > 0
    for constant in (Constant.C, Constant.A_POS, Constant.DECAY):
        obj = ConstantObjective(constant, ctrl, HostGains(1, 1), A=5.0, floor=low)
        for chart in obj.charts():
            lo = chart.lo + (chart.hi - chart.lo) * rng.random((200, len(chart.lo)))
            hi = np.minimum(lo + 0.05 * rng.random((200, len(chart.lo))), chart.hi)
            num, den = obj.ratio(chart, [Interval(a, b) for a, b in zip(lo.T, hi.T)])
            for i in range(0, 200, 20):
                x = lo[i] + (hi[i] - lo[i]) * rng.random(len(lo[i]))
                with mpmath.workdps(50):
                    n, d = obj.ratio(chart, [mpmath.mpf(float(v)) for v in x], mpmath_namespace)
                assert num.lo[i] <= n <= num.hi[i]
                if den is not None:
                    assert den.lo[i] <= d <= den.hi[i]


def _order_two_family():
    base = make_controller("hong", 2, (1.0, 2.0))
    syn = S.synthesise(base, FAST)
    return syn.lyapunov.basis, syn.lyapunov.theta


def test_host_loop_with_the_synthesised_V1_respects_its_certified_envelope(order_two):
    """The HOST integral term uses d_r V1 of the synthesised V: trajectories of that loop stay below
    W^{1/3}(0) - (d/3) t with the certified A and d."""
    result = order_two
    ctrl, t1 = lyapunov_controller(result), result.theorem1
    h = 2e-3
    sim = simulate(
        ClosedLoop("host", ctrl, HostGains(1.0, 1.0), 1.0),
        sphere_initial_conditions(2, (0.3, 1.0, 3.0), 8, seed=2),
        horizon=12.0,
        h=h,
        record_every=1,
        progress=False,
    )
    root = certificate_root(sim, t1.A)
    envelope = check_envelope(sim.t, root, d_prime=t1.d_certified, time_scale=1.0, floor=20 * h)
    assert np.all(root[0] > 0) and envelope.ok.all(), envelope.worst
    assert converged(sim, tol=1e-3).all()


def test_rigorous_stage_reports_where_a_synthesised_V_is_not_positive():
    """A sampled H1 that the prover refutes at a point with V <= 0 is H1 refuted, with that point."""
    from certify.rigorous.stage import certify_result

    base = make_controller("hong", 2, (1.0, 2.0))
    basis = default_basis(base)
    ctrl = Synthesised(base, basis, tuple(-1.0 if b.name == "W_1" else 0.0 for b in basis))
    given = S.Synthesis("found", ctrl, 0.1, rounds=1, constraints=0, coefficients=len(basis))
    sampled = check_tuning(
        2, "hong", (1.0, 2.0), options=CheckOptions(samples=2_000), lyapunov="synthesised", synthesis=given
    )
    assert sampled.hypotheses.H1.status is Status.REFUTED  # already on samples
    h1 = replace(sampled.hypotheses.H1, status=Status.SAMPLED, c=0.1, counterexample=None)
    pretend = replace(sampled, hypotheses=replace(sampled.hypotheses, H1=h1))
    out, _ = certify_result(
        pretend,
        Problem(ctrl, HostGains(1.0, 1.0), PAPER_PLANT),
        RigorOptions(max_boxes=20_000, seconds=CEILING, progress=False),
    )
    assert out.hypotheses.H1.status is Status.REFUTED and out.hypotheses.H1.counterexample.claim == "V > 0"


def test_printed_modified_hong_has_no_synthesised_V_either():
    """W_r's gradient is unbounded near {w_{r-1} = 0} for the printed reading (docs/theory.md §1.2), whatever F:
    non-finite rows constrain nothing, and the finite ones near the set already refute the family."""
    syn = S.synthesise(make_controller("modified-hong", 3, (1.0, 2.0, 8.0)), FAST)
    assert syn.status == "infeasible" and syn.certificate_check <= 0


@pytest.mark.slow
def test_a_violation_the_synthesis_missed_guides_the_next_synthesis_to_a_proved_V():
    """Counterexample-guided synthesis: a V synthesised from 40 points and checked on one fresh point fails H1
    somewhere (found and confirmed in 50 digits); that point becomes an LP cut, and the next V's H1 is proved."""
    from certify.synthesis.guided import findings

    weak = S.SynthesisOptions(samples=40, positivity_samples=20, fresh=1, batch=1, rounds=2, refine=1, guided_rounds=0)
    first = check_tuning(
        3, "hong", (1.0, 2.0, 12.0), options=CheckOptions(samples=2000), lyapunov="synthesised", synthesis=weak
    )
    assert first.synthesis["status"] == "found" and first.hypotheses.H1.status is Status.REFUTED
    cuts, _ = findings(first)
    assert cuts and cuts[0] == tuple(first.hypotheses.H1.counterexample.point)
    guided = certify_tuning(
        3,
        "hong",
        (1.0, 2.0, 12.0),
        options=CheckOptions(samples=2000),
        rigor=RigorOptions(max_boxes=1_000_000, seconds=CEILING, progress=False),  # its proofs: <= 129 428 boxes
        lyapunov="synthesised",
        synthesis=replace(weak, guided_rounds=3),
    )
    assert guided.hypotheses.H1.status is Status.CERTIFIED and guided.synthesis["guided_rounds"] >= 1
    assert [tuple(c) for c in guided.synthesis["prover_cuts"]][0] == cuts[0]
