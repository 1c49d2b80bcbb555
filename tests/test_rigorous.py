"""The rigorous stage end to end: certified statuses, agreement with sampling, user claims, certificates."""

import json

import numpy as np
import pytest
from budgets import CEILING
from test_forgery import codes_of, with_codes

from certify.api import certify_tuning
from certify.cli import main
from certify.core.results import Status
from certify.rigorous.certificate import recheck
from certify.rigorous.stage import RigorOptions
from certify.rigorous.trees import LEAF
from certify.sampled.stage import CheckOptions


@pytest.fixture(scope="module")
def order_two(tmp_path_factory):
    result = certify_tuning(
        2,
        "hong",
        [1.0, 2.0],
        options=CheckOptions(samples=20_000),
        rigor=RigorOptions(max_boxes=50_000, seconds=CEILING, keep_boxes=True),
    )
    certificate = result.certificate
    path = tmp_path_factory.mktemp("cert") / "certificate.json"
    path.write_text(json.dumps(certificate))
    return result, certificate, path


def test_order_two_hong_is_certified(order_two):
    result, _, _ = order_two
    h = result.hypotheses
    assert [g.status for g in (h.H1, h.H2, h.H3, result.theorem1)] == [Status.CERTIFIED] * 4
    assert result.theorem1.d_certified / result.theorem1.d_sampled >= 0.985  # the default gap is 1%
    assert result.holds


def test_certified_constants_lie_on_the_safe_side(order_two):
    result, _, _ = order_two
    h, t1 = result.hypotheses, result.theorem1
    assert 0 < h.H1.c_certified <= h.H1.c_sampled
    assert h.H3.v1_certified >= h.H3.v1_sampled
    assert 0 < t1.d_certified <= t1.d_sampled
    assert t1.A > max(t1.A_pos, t1.A_dec)
    t2 = result.theorem2
    if t2.status is Status.CERTIFIED:  # at d' = fraction x certified d: below the value attained at a point
        proof = t2.proofs[0]
        assert t2.phi_star_certified == proof.bound <= proof.best and t2.decay < 0.5 * t1.d_sampled


def test_certificate_rechecks_and_tampering_is_rejected(order_two, tmp_path):
    _, certificate, path = order_two
    assert recheck(path).confirmed
    flow = next(i for i, c in enumerate(certificate["claims"]) if c["objective"]["constant"] == "d")

    def tampered(edit):
        data = json.loads(json.dumps(certificate))
        edit(data)
        out = tmp_path / "tampered.json"
        out.write_text(json.dumps(data))
        return recheck(out)

    def raise_decay(data):
        data["claims"][flow]["bound"] *= 1.5

    def change_A(data):
        data["claims"][flow]["objective"]["A"] *= 0.5

    def drop_leaf(data):
        data["claims"][flow]["charts"][0]["leaves"] -= 1

    def leaf_for_a_split(data):  # the tree's last inner node made a leaf: its two children left over
        chart = data["claims"][flow]["charts"][0]
        codes = codes_of(chart)
        codes[np.flatnonzero(codes != LEAF)[-1]] = LEAF
        with_codes(chart, codes)

    def split_a_leaf(data):  # a leaf halved: the tree wants two more nodes than it has
        chart = data["claims"][flow]["charts"][0]
        codes = codes_of(chart)
        codes[np.flatnonzero(codes == LEAF)[0]] = 0
        with_codes(chart, codes)

    for edit in (raise_decay, change_A, drop_leaf, leaf_for_a_split, split_a_leaf):
        outcome = tampered(edit)
        assert not outcome.confirmed, edit.__name__
    assert main(["recheck", str(path)]) == 0


def test_claim_above_the_true_decay_is_refuted_while_theorem_1_holds(tmp_path):
    out = tmp_path / "r.json"
    code = main(
        ["check", "--order", "2", "--gains", "1,2", "--samples", "5000", "--claim", "d=1.2", "--json", str(out)]
    )
    assert code == 2
    data = json.loads(out.read_text())
    assert data["theorem1"]["status"] == "certified" and data["theorem1"]["d_certified"] < 1.2
    (claim,) = data["claims"]
    assert claim["name"] == "d" and claim["status"] == "refuted"
    assert max(abs(c) for c in claim["point"]) == pytest.approx(1.0)
    assert claim["point_value"] < 1.2  # -Wdot / W^(2/3) is below the claim at the point, proved by intervals
    assert data["theorem2"]["status"] != "not_applicable"


def test_no_rigorous_keeps_sampled_labels(tmp_path):
    out = tmp_path / "s.json"
    assert (
        main(["check", "--order", "2", "--gains", "1,2", "--samples", "5000", "--no-rigorous", "--json", str(out)]) == 0
    )
    data = json.loads(out.read_text())
    assert data["hypotheses"]["H1"]["status"] == "sampled" and data["theorem1"]["status"] == "sampled"
    assert data["rigorous"] is None
    assert main(["check", "--order", "2", "--gains", "1,2", "--no-rigorous", "--claim", "d=1"]) == 1


def _inflated(result, c=None, d=None):
    """The sampled result with an optimistic c or d, as a sampler that missed a thin region gives."""
    from dataclasses import replace

    hyp = result.hypotheses
    if c is not None:
        hyp = replace(hyp, H1=replace(hyp.H1, status=Status.SAMPLED, c=c, proofs=()))
    t1 = result.theorem1 if d is None else replace(result.theorem1, status=Status.SAMPLED, d=d, proofs=())
    return replace(result, hypotheses=hyp, theorem1=t1, rigorous=None)


def test_certified_constants_do_not_depend_on_an_optimistic_sampled_estimate():
    """A sampled c = 2 and d = 3 (the true ones are about 0.59 and 0.89 for l = (1, 2)) change nothing: the
    rigorous stage computes each constant itself, certified within the gap below the best point value."""
    from certify.core.problem import Problem
    from certify.pipeline import check_tuning
    from certify.rigorous.stage import certify_result
    from controllers import make_controller
    from controllers.host import HostGains
    from controllers.plants import PAPER_PLANT

    sampled = check_tuning(2, "hong", [1.0, 2.0], options=CheckOptions(samples=20_000))
    problem = Problem(make_controller("hong", 2, [1.0, 2.0]), HostGains(1.0, 1.0), PAPER_PLANT)
    options = RigorOptions(max_boxes=50_000, seconds=CEILING, progress=False)
    honest, _ = certify_result(sampled, problem, options)
    out, _ = certify_result(_inflated(sampled, c=2.0, d=3.0), problem, options)
    h1, t1 = out.hypotheses.H1, out.theorem1
    assert h1.status is Status.CERTIFIED and h1.counterexample is None
    assert h1.c_certified == honest.hypotheses.H1.c_certified <= sampled.hypotheses.H1.c
    assert t1.status is Status.CERTIFIED and t1.d_certified == honest.theorem1.d_certified <= sampled.theorem1.d
    for proof in (h1.proofs[-1], t1.proofs[-1]):
        assert proof.bound <= proof.best and proof.gap <= options.gap + 1e-12


def test_a_refutation_at_order_one_names_its_point():
    """At r = 1 the sphere is two points, each a chart of no parameters: a refuted claim still says where
    (the summary once failed with a point of None)."""
    res = certify_tuning(
        1,
        "hong",
        [0.5],
        kI=0.72,
        options=CheckOptions(samples=200, seed=1),
        rigor=RigorOptions(max_boxes=10_000, seconds=CEILING, claims=(("c", 2.18),)),
    )
    (claim,) = res.claims
    assert claim.status is Status.REFUTED and res.hypotheses.H1.c_certified < 2.18
    assert claim.point is not None and len(claim.point) == 1 and abs(claim.point[0]) == 1.0


def test_no_minimisation_runs_past_the_deadline():
    """With the deadline already passed, each proof stops after bounding its starting boxes (64 per chart, the
    start's soundly evaluated centres): no constant is certified that needs a search, none is refuted. (A deadline in
    the past: no load changes what it stops.)"""
    import time

    from certify.rigorous.optimise import Outcome

    result = certify_tuning(
        2, "hong", [1.0, 2.0], options=CheckOptions(samples=5_000), rigor=RigorOptions(deadline=time.perf_counter())
    )
    proofs = [p for group in (result.hypotheses.H1, result.theorem1) for p in group.proofs]
    assert proofs and all(p.boxes <= 64 * 12 for p in proofs)
    assert all(p.outcome in (Outcome.BUDGET, Outcome.CONVERGED) for p in proofs)
    assert result.theorem1.status is not Status.REFUTED
    assert any(p.outcome is Outcome.BUDGET for p in proofs)


def test_proposition_1_with_rho_above_delta0_prime_is_refuted_at_a_point_of_negative_flow_margin(order_two):
    """r = 2, Hong, l = (1, 2), kP = kI = 1 at d' = d/2: delta0' = 0.069 < rho = 1/6 (docs/theory.md §5.1). The
    flow margin's sign claim is refuted by a point, where, recomputed here in 50 digits from the closed-loop
    terms, -Wdot - d' W^(2/3) < rho |d_r W (kP u0 + xi)|, and the reason gives delta0' there."""
    import re

    import mpmath

    from certify.core.results import Outcome
    from certify.rigorous.charts import locate
    from certify.rigorous.objectives import Constant, ConstantObjective, host_on
    from certify.theorems.theorem1 import W23
    from controllers import make_controller
    from controllers.arith.floats import mpmath_namespace
    from controllers.host import HostGains
    from controllers.plants import PAPER_PLANT

    result, _, _ = order_two
    p1, rho = result.prop1, PAPER_PLANT.rho
    assert p1.status is Status.REFUTED and p1.delta0_sampled < rho
    proof = p1.proofs[0]
    assert proof.constant == "prop1_flow_margin" and proof.outcome is Outcome.REFUTED and proof.best <= 0
    assert p1.flow_margin_certified is None
    gains, A = HostGains(1.0, 1.0), result.theorem1.A
    objective = ConstantObjective(Constant.PROP1_MARGIN, make_controller("hong", 2, [1.0, 2.0]), gains, A, p1.decay)
    chart, params = locate(objective.charts(), proof.point)
    with mpmath.workdps(50):
        xp = mpmath_namespace
        h = host_on(objective.controller, gains, chart, [mpmath.mpf(float(x)) for x in params], xp=xp)
        slack = -h.Wdot(A) - p1.decay * W23(h, A, xp)
        gain = h.prop1_terms(A, xp).gain
        assert gain > 0 and slack < rho * gain
        stated = float(re.search(r"delta0' = (\S+) there \(50 digits\)", p1.reason).group(1))
        assert stated == pytest.approx(float(slack / gain), rel=1e-4) and stated < rho


def test_the_theorems_after_a_theorem_1_the_rigorous_stage_refutes_are_not_applicable():
    """``--A 1``, below ``A_pos``: a point refutes ``W > 0``, and Theorems 2, 3 and Proposition 1, which rest on
    Theorem 1, are not applicable, each saying why."""
    res = certify_tuning(
        2,
        "hong",
        [1.0, 2.0],
        options=CheckOptions(samples=2_000, A=1.0),
        rigor=RigorOptions(max_boxes=20_000, seconds=CEILING, progress=False),
    )
    assert res.theorem1.status is Status.REFUTED and res.theorem1.A == 1.0
    for theorem in (res.theorem2, res.theorem3, res.prop1):
        assert theorem.status is Status.NOT_APPLICABLE
        assert theorem.reason == "Theorem 1 is refuted by the rigorous stage"
