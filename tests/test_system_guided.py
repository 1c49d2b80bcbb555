"""Guided rounds of a system's synthesis (certify/systems/guided.py, docs/theory.md §10.5): the prover's point
becomes a row of the same cutting-plane loop and the next ``V`` satisfies it; ``guided_rounds`` 0 changes
nothing; and the synthesis settings a system carries (its ``synthesis`` table: ``seed``, ``fresh``, ``rounds``,
``guided_rounds``), used unless the caller or the command line gives them, and refused when malformed."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest
from test_cli_errors import _run

from certify.systems import ProofOptions, certify_system, define_system, system_from_data
from certify.systems.guided import cut_points, findings
from certify.systems.synthesis import synthesis_loop, synthesise_lyapunov
from controllers.validation import InvalidParameterError

HALF = Fraction(1, 2)
K1, K2 = Fraction(3, 2), Fraction(11, 10)
# A loop for which few LP points give a first V that the prover refutes (seed 2): 20 flow points, 10
# positivity points, one cutting-plane round on 100 fresh points.
SMALL = dict(samples=20, positivity_samples=10, fresh=100, rounds=1)
LOOP = dict(samples=20, positivity_samples=10)
PROOF = ProofOptions(samples=2000, max_boxes=100_000, kernel="numpy", seed=2)


def _st(**extra):
    """The super-twisting loop with ``|delta| <= 1/2`` and the Moreno-Osorio terms as the basis."""
    return define_system(
        name="st, |delta| <= 1/2",
        states={"x1": 2, "x2": 1},
        degree=-1,
        rhs=lambda x, d, xp: [-K1 * xp.sig(x[0], HALF) + x[1], -K2 * xp.sign(x[0]) + d[0]],
        perturbations={"delta": (-HALF, HALF)},
        basis=lambda x, xp: [xp.abs(x[0]), xp.sig(x[0], HALF) * x[1], x[1] * x[1]],
        lyapunov_degree=2,
        **extra,
    )


def _vdot(loop, points, theta) -> np.ndarray:
    return loop.rows.flow(np.atleast_2d(points)) @ np.asarray(theta)


def test_a_refuted_V_gives_a_row_at_the_provers_point_and_the_next_V_satisfies_it():
    system = _st()
    loop = synthesis_loop(system, seed=2, samples=20, positivity_samples=10)
    first = synthesise_lyapunov(system, loop=loop, fresh=100, rounds=1)
    result = certify_system(system.with_lyapunov(first.lyapunov), PROOF)
    assert result.decay.status == "refuted", result.decay
    found = findings(result.positivity, result.decay)
    assert [f["what"] for f in found] == ["counterexample"] and found[0]["kind"] == "decay"
    point = np.array([*found[0]["state"].values(), *found[0]["perturbations"].values()])
    flow, positivity = cut_points(loop, found, first.theta, first.rate)
    before = len(loop.z)
    assert loop.add(flow, positivity) == (len(flow), 0) and len(loop.z) == before + len(flow)
    # Rows at the prover's point or, where it lies within 1e-9 of x1 = 0 (as here: x1 = -3.2e-20), at the
    # nearest admissible points, x1 = -+1e-6; the first V increases at one of them.
    near = loop.z[before : before + len(flow)]
    near = near[np.max(np.abs(near - point), axis=1) <= 1e-6]
    assert len(near) and np.max(_vdot(loop, near, first.theta)) > 0
    second = synthesise_lyapunov(system, loop=loop, fresh=100, rounds=1)
    assert second.lyapunov is not None and second.theta != first.theta
    assert np.max(_vdot(loop, near, second.theta)) < 0  # the new V decreases there (the LP's sampled constraint)
    assert np.all(_vdot(loop, loop.z[before : before + len(flow)], second.theta) <= 1e-9)  # every cut row


def test_guided_rounds_record_the_cuts_and_end_with_a_certified_V():
    result = certify_system(_st(), PROOF, synthesis_options=dict(SMALL, guided_rounds=2))
    assert result.certified and result.c > 0
    rounds = json.loads(json.dumps(result.to_dict()))["synthesis"]["guided"]  # the JSON of --json
    assert [r["round"] for r in rounds] == list(range(len(rounds))) and 2 <= len(rounds) <= 3
    assert [s["status"] for s in rounds[0]["statements"]] == ["certified", "refuted"]
    for before, after in zip(rounds, rounds[1:]):  # each round cuts at the point of the round before
        assert after["cuts"][0]["state"] == before["statements"][1]["point"]["state"]
        assert after["rows"]["flow"] >= 1 and not after["synthesis"]["unchanged"]
    assert [s["status"] for s in rounds[-1]["statements"]] == ["certified", "certified"]
    assert rounds[-1]["statements"][1]["lower"] == result.c


def _same(a: dict, b: dict) -> bool:
    drop = ("seconds",)

    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if k not in drop}
        if isinstance(x, list | tuple):
            return [strip(v) for v in x]
        return x

    return strip(a) == strip(b)


def test_zero_guided_rounds_change_nothing():
    plain = certify_system(_st(), PROOF, synthesis_options=SMALL)
    zero = certify_system(_st(), PROOF, synthesis_options=dict(SMALL, guided_rounds=0))
    assert plain.decay.status == "refuted" and plain.guided is None and zero.guided is None
    assert "guided" not in zero.to_dict()["synthesis"] and _same(plain.to_dict(), zero.to_dict())


def test_a_system_carries_its_seed_and_budgets_unless_the_caller_gives_them():
    options = ProofOptions(samples=2000, max_boxes=100_000, kernel="numpy")
    carried = certify_system(_st(synthesis=dict(seed=2, rounds=1, fresh=100)), options, synthesis_options=LOOP)
    given = certify_system(_st(), PROOF, synthesis_options=SMALL)
    assert carried.decay.status == "refuted" and _same(carried.to_dict(), given.to_dict())
    zero = ProofOptions(samples=2000, max_boxes=100_000, kernel="numpy", seed=0)
    other = certify_system(_st(synthesis=dict(seed=2)), zero, synthesis_options=SMALL)
    default = certify_system(_st(), zero, synthesis_options=SMALL)
    assert _same(other.to_dict(), default.to_dict()) and not _same(other.to_dict(), given.to_dict())
    guided = certify_system(_st(synthesis=dict(seed=2, guided_rounds=2)), options, synthesis_options=SMALL)
    rounds = guided.to_dict()["synthesis"]["guided"]  # the carried guided_rounds, at the carried seed 2
    assert guided.certified and rounds[0]["statements"][1]["status"] == "refuted" and 2 <= len(rounds) <= 3


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (dict(seeds=1), "unknown fields seeds"),
        (dict(seed=-1), "`synthesis.seed` must be an integer >= 0"),
        (dict(rounds=0), "`synthesis.rounds` must be an integer >= 1"),
        (dict(fresh=10), "`synthesis.fresh` must be an integer >= 100"),
        (dict(guided_rounds=True), "`synthesis.guided_rounds` must be an integer >= 0"),
        (dict(seed=1.5), "`synthesis.seed` must be an integer >= 0"),
        (dict(regularise="least"), "`synthesis.regularise` must be one of sparse, margin, got 'least'"),
    ],
)
def test_a_bad_synthesis_table_is_refused_naming_the_field(table, message):
    with pytest.raises(InvalidParameterError, match=message):
        _st(synthesis=table)


def test_the_margin_regulariser_keeps_the_rate_and_for_a_system_the_sparse_least_value_per_coefficient_size():
    """``regularise="margin"`` keeps the decay rate and maximises ``min V / |theta|_1`` on the LP's positivity
    points (scaled to the sparse LP's least value ``eps``), which for a system's ``V`` is what the sparse LP
    maximises too; carried by the system, it is the one used."""
    system = _st()
    runs = {}
    for name in ("sparse", "margin"):
        loop = synthesis_loop(system, seed=0, samples=400, positivity_samples=200)
        runs[name] = loop, synthesise_lyapunov(system, loop=loop, fresh=100, rounds=1, regularise=name)

    def ratio(name):
        loop, result = runs[name]
        theta = np.asarray(result.theta)
        return np.min(loop.Phi @ theta) / np.abs(theta).sum(), np.min(loop.Phi @ theta)

    (sparse, _), (margin, least) = ratio("sparse"), ratio("margin")
    assert runs["margin"][1].rate == pytest.approx(runs["sparse"][1].rate, rel=1e-6)
    assert margin >= sparse * (1 - 1e-6) and least == pytest.approx(1e-3, rel=1e-6)
    # With no fixed term the ratio is the sparse LP's objective (eps / |theta|_1): the two V's have the same
    # ratio up to the scale's own term (|theta_k| <= s bound, at most 1 / bound of |theta|_1; docs/theory.md §10.6).
    assert margin <= sparse * (1 + 1e-3)
    carried = certify_system(_st(synthesis=dict(regularise="margin")), PROOF, synthesis_options=dict(SMALL))
    given = certify_system(_st(), PROOF, synthesis_options=dict(SMALL, regularise="margin"))
    assert _same(carried.to_dict(), given.to_dict())


def test_a_candidate_V_carries_a_seed_only():
    data = dict(
        states={"x1": 2, "x2": 1},
        degree=-1,
        rhs={"x1": "-1.5*sig(x1, 1/2) + x2", "x2": "-1.1*sign(x1)"},
        lyapunov={"degree": 2, "V": "2.3*abs(x1) - 1.5*sig(x1, 1/2)*x2 + x2**2"},
    )
    assert system_from_data(dict(data, synthesis={"seed": 3})).seed == 3
    with pytest.raises(InvalidParameterError, match="a candidate V may carry a `seed` only"):
        system_from_data(dict(data, synthesis={"guided_rounds": 1}))
    with pytest.raises(InvalidParameterError, match="`synthesis` must be a table"):
        system_from_data(dict(data, synthesis=3))


TOML = """name = "st with a basis"
degree = -1
[states]
x1 = 2
x2 = 1
[rhs]
x1 = "-1.5*sig(x1, 1/2) + x2"
x2 = "-1.1*sign(x1)"
[lyapunov]
degree = 2
basis = ["abs(x1)", "sig(x1, 1/2)*x2", "x2**2"]
[synthesis]
seed = 4
fresh = 2000
"""


def test_the_command_line_takes_the_carried_settings_and_zero_guided_rounds_change_nothing(capfd, tmp_path):
    (tmp_path / "st.toml").write_text(TOML)
    fast = ["system", "st.toml", "--samples", "1000", "--max-boxes", "20000", "--quiet", "--kernel", "numpy"]
    code, out, err = _run([*fast, "--json", "a.json"], capfd, tmp_path)
    assert code == 0 and "guided round" not in out, (out, err)
    code, zero, err = _run([*fast, "--guided-rounds", "0", "--json", "b.json"], capfd, tmp_path)
    assert code == 0 and zero == out, err
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("a.json", "b.json"))
    assert _same(a, b) and a["synthesis"]["validated"] < 2000  # the carried fresh (fresh points off x1 = 0)
    code, seeded, _ = _run([*fast, "--seed", "4", "--fresh", "2000"], capfd, tmp_path)
    assert code == 0 and seeded == out  # the carried seed is --seed 4
    code, one, _ = _run([*fast, "--guided-rounds", "1"], capfd, tmp_path)
    assert code == 0 and "guided round 0: synthesis found; min V certified" in one
