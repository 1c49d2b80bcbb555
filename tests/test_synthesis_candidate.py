"""A synthesis whose cutting-plane rounds run out at a positive margin hands its last V on as a candidate
(status ``not_converged``, docs/theory.md §1.3, §1.4): the sampled and rigorous stages decide, and no label calls
the candidate more than it is."""

import json
from dataclasses import replace

import numpy as np
import pytest
from budgets import CEILING

from certify import cli
from certify.api import certify_tuning
from certify.cli_parser import build_parser
from certify.core.results import CheckResult, Status
from certify.pipeline import check_tuning
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions, lyapunov_controller
from certify.statements import _family_verdict
from certify.synthesis import cutting_planes as S
from controllers import components, make_controller
from controllers.synthesised import Synthesised

R3 = (3, "hong", (1.0, 2.0, 8.0))
# 400 initial points and one round: the first V leaves violations of Vdot <= -(rate/2) V in the fresh batch
# (74 of 20 000, seed 0), yet H1 holds for it on samples, and it is proved (below).
ONE_ROUND = S.SynthesisOptions(
    samples=400, positivity_samples=20, batch=20_000, fresh=40_000, cuts=50, rounds=1, guided_rounds=0
)


@pytest.fixture(scope="module")
def candidate():
    order, name, gains = R3
    return S.synthesise(make_controller(name, order, gains), ONE_ROUND)


def test_rounds_that_run_out_at_a_positive_margin_leave_the_last_V_as_a_candidate(candidate):
    syn = candidate
    assert syn.status == "not_converged" and syn.lyapunov is not None
    assert syn.eta > 0 and syn.rate > 0 and syn.rounds == 1 and syn.violations > 0
    assert syn.history == ((syn.history[0][0], syn.rate, syn.violations),)
    assert f"1 rounds left {syn.violations} violations of Vdot <= -(rate/2) V" in syn.message
    assert "candidate, sampled" in syn.message
    # The violations are of the stricter row: at them the candidate may still have Vdot < 0. The candidate keeps
    # the rate at the LP's own points, recomputed here through the controller interface.
    base = make_controller("hong", 3, R3[2])
    t = syn.lyapunov.terms(components(S.sample_sphere(base, 20_000, np.random.default_rng(3)).z))
    vdot = t.V1dot / np.abs(t.V0) ** (base.exponents.lam - 1)
    assert np.any(vdot > -syn.rate / 2 * t.V0)
    record = syn.to_dict()
    assert record["status"] == "not_converged" and record["theta"] == list(syn.lyapunov.theta)


@pytest.fixture(scope="module")
def sampled(candidate):
    """The candidate through the sampled stage (2 000 samples)."""
    order, name, gains = R3
    return check_tuning(
        order, name, gains, options=CheckOptions(samples=2_000), lyapunov="synthesised", synthesis=candidate
    )


def test_a_candidate_goes_through_the_sampled_stage_labelled_as_a_candidate(candidate, sampled):
    res = sampled
    h1 = res.hypotheses.H1
    assert h1.status is Status.SAMPLED and h1.c > 0 and res.synthesis["status"] == "not_converged"
    assert isinstance(lyapunov_controller(res), Synthesised)  # the V is there to prove
    back = CheckResult.from_dict(json.loads(res.to_json()))
    assert back.synthesis["status"] == "not_converged"
    assert lyapunov_controller(back).theta == candidate.lyapunov.theta
    _, text = _family_verdict(res)
    assert text.startswith("candidate V (synthesis not converged)") and "V found" not in text


@pytest.mark.parametrize("kP, confirmed", [(1.0, True), (2.0, False)])
def test_the_family_verdict_asks_h2_only_where_theorem_1_uses_it(sampled, kP, confirmed):
    """Theorem 1 uses H2 only through ``(kP - 1) d_r V1 u0`` (docs/theory.md §2): with H1 and H3 certified and H2
    refuted, the family's verdict is confirmed at ``kP = 1`` (saying H2 is not needed) and not at ``kP = 2``."""
    res, h = sampled, sampled.hypotheses
    certified = replace(h, H1=replace(h.H1, status=Status.CERTIFIED), H3=replace(h.H3, status=Status.CERTIFIED))
    res = replace(res, hypotheses=replace(certified, H2=replace(h.H2, status=Status.REFUTED)))
    verdict, text = _family_verdict(replace(res, input=replace(res.input, kP=kP)))
    assert (verdict.value == "confirmed") is confirmed
    assert ("H2 refuted, not needed at kP = 1" in text) is confirmed


def test_a_refuted_family_still_gives_no_V_but_its_farkas_certificate():
    syn = S.synthesise(
        make_controller("hong", 3, (1.0, 2.0, 1.0)), replace(ONE_ROUND, samples=4_000, positivity_samples=1_000)
    )
    assert syn.status == "infeasible" and syn.lyapunov is None and syn.certificate_check <= 0


def test_a_pinned_candidate_read_back_stays_a_candidate(candidate, tmp_path, capsys):
    """``--lyapunov-from`` a check of a not-converged synthesis: the V is proved, still labelled a candidate."""
    from certify.cli import main

    order, name, gains = R3
    res = check_tuning(
        order, name, gains, options=CheckOptions(samples=500), lyapunov="synthesised", synthesis=candidate
    )
    path, out = tmp_path / "candidate.json", tmp_path / "again.json"
    path.write_text(res.to_json())
    args = ["check", "--order", "3", "--gains", "1,2,8", "--samples", "500", "--no-rigorous"]
    main([*args, "--lyapunov", "synthesised", "--lyapunov-from", str(path), "--json", str(out)])
    capsys.readouterr()
    again = json.loads(out.read_text())["synthesis"]
    assert again["status"] == "not_converged" and "candidate" in again["message"]
    assert again["theta"] == list(candidate.lyapunov.theta)


@pytest.mark.slow
def test_a_candidate_is_proved_by_the_rigorous_stage_like_a_found_V():
    """The candidate of one round (74 violations of the stricter row) has H1-H3 and Theorem 1 certified (about
    3 000 boxes): the violations of ``Vdot <= -(rate/2) V`` were not violations of H1."""
    order, name, gains = R3
    res = certify_tuning(
        order,
        name,
        gains,
        options=CheckOptions(samples=2_000),
        rigor=RigorOptions(max_boxes=300_000, seconds=CEILING, progress=False),
        lyapunov="synthesised",
        synthesis=ONE_ROUND,
    )
    h = res.hypotheses
    assert res.synthesis["status"] == "not_converged" and h.H1.proofs
    assert all(g.status is Status.CERTIFIED for g in (h.H1, h.H2, h.H3, res.theorem1)) and h.H1.c_certified > 0
    verdict, text = _family_verdict(res)
    assert verdict.value == "confirmed" and "candidate V (synthesis not converged)" in text


@pytest.mark.parametrize(
    "argv",
    [["check", "--order", "4", "--gains", "1,1,4,8", "--lyapunov", "synthesised"], ["tune", "--order", "3"]],
)
def test_the_rounds_given_on_the_command_line_reach_the_synthesis_and_absent_leave_its_defaults(argv):
    """``--synthesis-rounds`` bounds the cutting-plane rounds before a candidate goes on, ``--guided-rounds`` the
    re-syntheses from the prover's findings, ``--regularise`` the last LP; without them the synthesis keeps its
    own defaults."""
    steer = ["--synthesis-rounds", "7", "--guided-rounds", "0", "--regularise", "margin"]
    given = cli._synthesis_options(build_parser().parse_args([*argv, *steer]), "synthesised")
    assert (given.rounds, given.guided_rounds, given.regularise) == (7, 0, "margin")
    default = cli._synthesis_options(build_parser().parse_args(argv), "synthesised")
    defaults = S.SynthesisOptions()
    assert (default.rounds, default.guided_rounds, default.regularise) == (
        defaults.rounds,
        defaults.guided_rounds,
        defaults.regularise,
    )


def test_h2_and_h3_wait_for_the_proof_of_v_positive_and_the_reason_says_so():
    """``V1 = V^lam / lam`` means what it says only where ``V > 0``: when the budget ends before ``V > 0`` is proved
    (200 boxes), H2 and H3 stay sampled with no proof, and H1's reason names why."""
    order, name, gains = R3
    rigor = RigorOptions(max_boxes=200, seconds=CEILING, progress=False)
    res = certify_tuning(
        order,
        name,
        gains,
        options=CheckOptions(samples=2_000),
        rigor=rigor,
        lyapunov="synthesised",
        synthesis=ONE_ROUND,
    )
    h = res.hypotheses
    assert h.H1.status is Status.UNCERTIFIED and [p.constant for p in h.H1.proofs] == ["V"]
    assert "H2 and H3 are not attempted" in h.H1.reason
    assert (h.H2.status, h.H2.proofs, h.H3.status, h.H3.proofs) == (Status.SAMPLED, (), Status.SAMPLED, ())
