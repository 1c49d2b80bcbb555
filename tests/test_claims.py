"""A user's claims (``--claim NAME=VALUE``): each has its own verdict, apart from the hypothesis or theorem it is
about, and the exit code follows every one of them (docs/theory.md §6.2; issue 26, items 3 and 4)."""

import json

import pytest
from budgets import CEILING

from certify.api import certify_tuning
from certify.cli import main
from certify.core.results import FORMAT, Status
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from reports.document import check_blocks

# r = 2, Hong, l = (1, 2), kP = kI = 1: c = 0.5947245, v1 = 1.7645, d = 0.8955 (at the A that maximises it),
# phi* = 0.1412 at d' = d/2 (best points; the certified bounds are within the 1% gap below or above).
TUNING = (2, "hong", [1.0, 2.0])


def _rigor(claims) -> RigorOptions:
    return RigorOptions(max_boxes=50_000, seconds=CEILING, claims=claims)  # a proof here takes at most 2 210 boxes


@pytest.fixture(scope="module")
def refuted_claims():
    """One check with a claim just beyond each constant's true value."""
    claims = (("c", 0.59473), ("v1", 1.7), ("d", 1.2), ("phi_star", 10.0), ("A", 0.05))
    return certify_tuning(*TUNING, options=CheckOptions(samples=20_000), rigor=_rigor(claims))


def test_a_claim_just_above_the_true_c_is_refuted_while_h1_holds_with_its_computed_c(refuted_claims):
    h1 = refuted_claims.hypotheses.H1
    assert h1.status is Status.CERTIFIED and 0.58 < h1.c_certified < 0.5947245
    claim = refuted_claims.claims[0]
    assert (claim.name, claim.status) == ("c", Status.REFUTED)
    assert claim.point is not None and h1.c_certified <= claim.point_value < 0.59473


def test_each_refuted_claim_leaves_its_hypothesis_or_theorem_holding(refuted_claims):
    r = refuted_claims
    assert [c.status for c in r.claims] == [Status.REFUTED] * 5
    groups = (r.hypotheses.H1, r.hypotheses.H2, r.hypotheses.H3, r.theorem1, r.theorem2)
    assert all(g.status is Status.CERTIFIED for g in groups)
    v1, d, phi, A = r.claims[1:]
    assert v1.point_value > 1.7 >= 0 and d.point_value < 1.2 and phi.point_value < 10.0
    assert r.theorem1.A > 0.05 and "W > 0" in A.reason  # W > 0 fails at A = 0.05, Theorem 1 holds at its own A
    assert not r.holds


def test_claims_appear_with_their_own_verdict_in_the_json_and_the_report(refuted_claims):
    data = json.loads(refuted_claims.to_json())
    assert data["format"] == FORMAT and [c["status"] for c in data["claims"]] == ["refuted"] * 5
    assert data["hypotheses"]["H1"]["status"] == "certified"
    tables = [b for b in check_blocks(data) if type(b).__name__ == "Table" and b.header[0] == "claim"]
    assert len(tables) == 1 and [row[:2] for row in tables[0].rows][0] == ("c >= 0.59473", "refuted")


def test_claims_below_the_true_values_are_certified_from_the_bound_or_by_their_own_proof():
    """``c = 0.593`` lies between the certified bound (1% gap) and the true 0.5947: it needs a proof of its own,
    which certifies it; ``d = 0.5`` follows from the certified bound; ``A = 50`` from Theorem 1 proved at it."""
    claims = (("c", 0.593), ("d", 0.5), ("A", 50.0))
    r = certify_tuning(*TUNING, options=CheckOptions(samples=20_000), rigor=_rigor(claims))
    c, d, A = r.claims
    assert r.hypotheses.H1.c_certified < 0.593 and c.status is Status.CERTIFIED and c.proof is not None
    assert c.proof.bound >= 0.593 >= r.hypotheses.H1.c_certified
    assert d.status is Status.CERTIFIED and d.proof is None and d.bound >= 0.5
    assert A.status is Status.CERTIFIED and 0 < A.bound < r.theorem1.d_certified  # d falls as A grows
    assert r.holds


def test_a_refuted_claim_on_phi_star_exits_two(tmp_path, capsys):
    """``certify check --order 2 --controller hong --gains 1,2 --claim phi_star=10`` once printed 'Th2 phi*
    refuted' and exited 0: the exit code read H1-H3 and Theorem 1 only."""
    out = tmp_path / "r.json"
    args = ["check", "--order", "2", "--controller", "hong", "--gains", "1,2", "--samples", "5000"]
    assert main([*args, "--claim", "phi_star=10", "--json", str(out)]) == 2
    printed = capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["theorem2"]["status"] == "certified" and data["claims"][0]["status"] == "refuted"
    assert any(line.startswith("claim phi_star >= 10") and "refuted" in line for line in printed.splitlines())
    assert main([*args, "--claim", "phi_star=0.1"]) == 0
