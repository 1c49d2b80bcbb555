"""Documented results that stay true (issue 26, item 10): the pinned r = 3 Proposition 1 tuning in
certificates/r3-prop1/ (its V1, check and certificate) is consistent and rechecks; results the README states
as certified are reproduced by the command it gives (slow tier: `pytest -m slow`)."""

import json
from pathlib import Path

import pytest
from budgets import CEILING

from certify.cli import main
from certify.cli_confirm import saved_loop
from certify.rigorous.certificate import CERTIFICATE_FORMAT, recheck

ROOT = Path(__file__).resolve().parents[1]
PINNED = ROOT / "certificates" / "r3-prop1"
# The command of certificates/r3-prop1/README.md (and of the README), from the repository's root.
R3_PROP1 = ["check", "--order", "3", "--gains", "1,2.378,56.91", "--kp", "1.346", "--ki", "6858"]
R3_PROP1 += ["--lyapunov", "synthesised", "--lyapunov-from", str(PINNED / "v1.json"), "--A", "100"]
R3_PROP1 += ["--decay-fraction", "0.01", "--time-budget", "900"]
# The clock lifted out of reach where a test runs a documented command: its box budget (the default, 5 M per
# constant at r = 3; the pinned check's largest proof took 793 662) ends its proofs, not the machine's load.
BY_BOXES = ["--max-boxes", "5000000", "--time-budget", str(CEILING)]


def _load(name: str) -> dict:
    return json.loads((PINNED / name).read_text())


def test_the_pinned_tuning_certifies_proposition_1_for_the_papers_plant_with_its_own_V1():
    check, v1, certificate = _load("check.json"), _load("v1.json"), _load("certificate.json")
    assert check["input"]["plant"] == dict(gamma_m=2.5, gamma_M=3.5, gammabar=0.25, phibar=1.0, phi_M=1.0)
    assert [check[g]["status"] for g in ("theorem1", "theorem2", "prop1")] == ["certified"] * 3
    assert all(check["hypotheses"][h]["status"] == "certified" for h in ("H1", "H2", "H3"))
    assert check["prop1"]["flow_margin_certified"] > 0 and check["theorem1"]["A"] == 100
    assert {k: check["synthesis"][k] for k in ("basis", "names", "theta")} == v1
    assert certificate["format"] == CERTIFICATE_FORMAT  # a new format must ship a new certificate
    claims = {c["objective"]["constant"]: c for c in certificate["claims"]}
    assert claims["prop1_flow_margin"]["bound"] == check["prop1"]["flow_margin_certified"]
    assert all(c["objective"]["lyapunov"] == v1 for c in certificate["claims"])


def test_the_pinned_tuning_is_a_file_certify_confirm_reads():
    loop, plant, text = saved_loop(PINNED / "check.json")
    assert loop.theorem == "prop1" and loop.A == 100 and plant.gamma_m < plant.gamma_M
    assert "prop1's loop" in text and "certified" in text


def test_the_pinned_certificates_hypotheses_recheck(tmp_path):
    """The claims of H1-H3 alone (thousands of boxes, seconds): V > 0, c, H2, v1."""
    certificate = _load("certificate.json")
    small = [c for c in certificate["claims"] if c["objective"]["constant"] in ("V", "c", "H2", "v1")]
    path = tmp_path / "hypotheses.json"
    path.write_text(json.dumps(dict(format=certificate["format"], claims=small)))
    result = recheck(path)
    assert result.confirmed and result.claims == 4, result.message


R4_PINNED = ROOT / "certificates"
# (family, l_4) of certificates/r4-FAMILY-L4/; energies at 40 is the smallest l_4 certified (docs/theory.md §1.4)
R4_FOLDERS = [("errors", 56), ("errors", 48), ("errors", 44), ("energies", 40)]


def _r4_pinned(family: str, l4: int) -> tuple[dict, dict]:
    folder = R4_PINNED / f"r4-{family}-{l4}"
    return tuple(json.loads((folder / name).read_text()) for name in ("check.json", "v1.json"))


@pytest.mark.parametrize(("family", "l4"), R4_FOLDERS)
def test_a_pinned_r4_check_certifies_H1_to_H3_and_theorems_1_2_with_its_V1(family, l4):
    """certificates/r4-FAMILY-L4/: its check is of the pinned V1 at l = (1, 1, 4, L4) and certifies H1-H3 and
    Theorems 1-2 (its proof, 20 M boxes, is the folder's command: minutes, not run here)."""
    check, v1 = _r4_pinned(family, l4)
    assert check["input"]["gains"] == [1.0, 1.0, 4.0, l4] and check["synthesis"]["family"] == v1["family"] == family
    assert {k: check["synthesis"][k] for k in ("basis", "names", "theta")} == {
        k: v1[k] for k in ("basis", "names", "theta")
    }
    assert all(check["hypotheses"][h]["status"] == "certified" for h in ("H1", "H2", "H3"))
    assert check["theorem1"]["status"] == check["theorem2"]["status"] == "certified"
    assert 0 < check["hypotheses"]["H1"]["c_certified"] < check["hypotheses"]["H1"]["c_sampled"]


@pytest.mark.slow
@pytest.mark.parametrize(("family", "l4"), R4_FOLDERS)
def test_the_sampled_stage_on_a_pinned_r4_V1_gives_the_recorded_c(tmp_path, family, l4):
    """The sampled stage on certificates/r4-FAMILY-L4/v1.json finds the sampled c its check recorded."""
    check, _ = _r4_pinned(family, l4)
    out = tmp_path / "sampled.json"
    command = ["check", "--order", "4", "--gains", f"1,1,4,{l4}", "--lyapunov", "synthesised", "--quiet"]
    v1 = R4_PINNED / f"r4-{family}-{l4}" / "v1.json"
    command += ["--lyapunov-from", str(v1), "--no-rigorous", "--json", str(out)]
    main(command)
    sampled = json.loads(out.read_text())
    assert sampled["hypotheses"]["H1"]["c"] == check["hypotheses"]["H1"]["c_sampled"]


@pytest.mark.parametrize("kernel", [pytest.param(k, marks=pytest.mark.slow) for k in ("numpy", "compiled")])
def test_the_pinned_decay_claim_rechecks_with_either_kernel_and_a_higher_bound_is_refused(tmp_path, kernel):
    """Theorem 1's ``d`` with its lemmas (``V``'s floor, ``c``): stated at the reference's smallest bound, so some
    leaves sit exactly at it. The compiled kernels' powers round apart from the reference's and leave such leaves
    open; the reference closes them, and says so (docs/theory.md §6.11). A bound one float higher is refused by
    both."""
    certificate = _load("certificate.json")
    small = [c for c in certificate["claims"] if c["objective"]["constant"] in ("V", "c", "d")]
    path = tmp_path / "decay.json"
    path.write_text(json.dumps(dict(format=certificate["format"], claims=small)))
    result = recheck(path, kernel=kernel)
    assert result.confirmed and result.claims == 3, result.message
    assert ("left open, by the numpy reference" in result.message) == (kernel == "compiled"), result.message
    small[2] = dict(small[2], bound=small[2]["bound"] * 1.001)
    path.write_text(json.dumps(dict(format=certificate["format"], claims=small)))
    forged = recheck(path, kernel=kernel)
    assert not forged.confirmed and forged.message.startswith("claim 2 (d)"), forged.message


@pytest.mark.slow
def test_the_pinned_r3_proposition_1_certificate_rechecks(capsys):
    """Every claim, 844 313 leaves: about 2 minutes on 2 shared cores."""
    assert main(["recheck", str(PINNED / "certificate.json")]) == 0
    assert capsys.readouterr().out.startswith("confirmed")


@pytest.mark.slow
def test_the_pinned_r3_proposition_1_command_still_certifies_it(tmp_path):
    """The command that wrote the pinned check (about 3 minutes on 2 shared cores)."""
    out = tmp_path / "check.json"
    assert main([*R3_PROP1, *BY_BOXES, "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["prop1"]["status"] == "certified" and data["prop1"]["flow_margin_certified"] > 0


@pytest.mark.slow
def test_the_readmes_r3_synthesised_example_certifies_theorems_1_and_2(tmp_path):
    """README, 'Synthesised Lyapunov functions': `certify check --order 3 --gains 1,2,8 --lyapunov synthesised`
    certifies H1-H3, Theorem 1 and Theorem 2 with default options (about a minute; the clock lifted, BY_BOXES). A
    synthesis that returns another V1 for which this fails makes this test fail, not the README silently wrong."""
    out = tmp_path / "check.json"
    readme = ["check", "--order", "3", "--gains", "1,2,8", "--lyapunov", "synthesised"]
    code = main([*readme, *BY_BOXES, "--json", str(out)])
    data = json.loads(out.read_text())
    assert code == 0 and data["theorem2"]["status"] == "certified"
