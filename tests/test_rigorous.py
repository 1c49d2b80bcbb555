"""The rigorous stage end to end: certified statuses, agreement with sampling, user claims, certificates."""

import json

import pytest

from certify.api import certify_tuning
from certify.certificate import recheck
from certify.check import CheckOptions
from certify.cli import main
from certify.results import Status
from certify.rigorous import RigorOptions


@pytest.fixture(scope="module")
def order_two(tmp_path_factory):
    result, certificate = certify_tuning(2, "hong", [1.0, 2.0], options=CheckOptions(samples=20_000),
                                         rigor=RigorOptions(seconds=60, keep_boxes=True), with_certificate=True)
    path = tmp_path_factory.mktemp("cert") / "certificate.json"
    path.write_text(json.dumps(certificate))
    return result, certificate, path


def test_order_two_hong_is_certified(order_two):
    result, _, _ = order_two
    h = result.hypotheses
    assert [g.status for g in (h.H1, h.H2, h.H3, result.theorem1)] == [Status.CERTIFIED] * 4
    assert result.theorem1.d_certified / result.theorem1.d_sampled >= 0.95
    assert result.holds


def test_certified_constants_lie_on_the_safe_side(order_two):
    result, _, _ = order_two
    h, t1 = result.hypotheses, result.theorem1
    assert 0 < h.H1.c_certified <= h.H1.c_sampled
    assert h.H3.v1_certified >= h.H3.v1_sampled
    assert 0 < t1.d_certified <= t1.d_sampled
    assert t1.A > max(t1.A_pos, t1.A_dec)
    if result.theorem2.status is Status.CERTIFIED:
        assert result.theorem2.phi_star_certified <= result.theorem2.phi_star_sampled


def test_certificate_rechecks_and_tampering_is_rejected(order_two, tmp_path):
    _, certificate, path = order_two
    assert recheck(path).confirmed
    flow = next(i for i, c in enumerate(certificate["claims"]) if c["claim"].get("label") == "theorem1")

    def tampered(edit):
        data = json.loads(json.dumps(certificate))
        edit(data)
        out = tmp_path / "tampered.json"
        out.write_text(json.dumps(data))
        return recheck(out)

    def raise_decay(data):
        data["claims"][flow]["claim"]["decay"] *= 1.5

    def drop_box(data):
        chart = data["claims"][flow]["charts"][0]
        del chart["lo"][0], chart["hi"][0]

    def shrink_box(data):
        chart = data["claims"][flow]["charts"][0]
        chart["hi"][0] = [0.5 * (a + b) for a, b in zip(chart["lo"][0], chart["hi"][0])]

    def duplicate_box(data):
        chart = data["claims"][flow]["charts"][0]
        chart["lo"].append(chart["lo"][0])
        chart["hi"].append(chart["hi"][0])

    for edit in (raise_decay, drop_box, shrink_box, duplicate_box):
        outcome = tampered(edit)
        assert not outcome.confirmed, edit.__name__
    assert main(["recheck", str(path)]) == 0


def test_claim_above_the_true_decay_is_refuted(tmp_path):
    out = tmp_path / "r.json"
    code = main(["check", "--order", "2", "--gains", "1,2", "--samples", "5000", "--claim", "d=1.2",
                 "--json", str(out)])
    assert code == 2
    data = json.loads(out.read_text())
    assert data["theorem1"]["status"] == "refuted"
    proof = data["theorem1"]["proofs"][0]
    assert proof["outcome"] == "refuted" and max(abs(c) for c in proof["counterexample"]) == pytest.approx(1.0)
    assert data["theorem2"]["status"] == "not_applicable" and data["theorem2"]["phi_star"] is None


def test_no_rigorous_keeps_sampled_labels(tmp_path):
    out = tmp_path / "s.json"
    assert main(["check", "--order", "2", "--gains", "1,2", "--samples", "5000", "--no-rigorous",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["hypotheses"]["H1"]["status"] == "sampled" and data["theorem1"]["status"] == "sampled"
    assert data["rigorous"] is None
    assert main(["check", "--order", "2", "--gains", "1,2", "--no-rigorous", "--claim", "d=1"]) == 1
