"""The sampled stage is generic over the specifications (issue 30, item 1; certify/sampled/extremum.py): its one
extremum gives, on random samples, what the per-constant code it replaced gave (copied here as it stood), bit for
bit where the formula is the same; the rules of the constants and the signs of claims are their specifications';
every specification has a row in the tables of a check (certify/core/table.py)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from certify.core.problem import Problem
from certify.core.refine import refine_minimum
from certify.core.results import Outcome, Proof, Status
from certify.core.sphere import sample_sphere
from certify.core.table import NOT_TABULATED, SHOWN
from certify.rigorous.claims import decide
from certify.rigorous.objectives import ConstantObjective
from certify.rigorous.stage import CLAIMABLE
from certify.rigorous.verdicts import rule_claim, rule_holds
from certify.sampled import extrema as K
from certify.sampled.extremum import SampledParameters, best, finite, sampled_extremum
from certify.sampled.hypotheses import sample_hypotheses
from certify.sampled.theorem1 import extended_samples
from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.hypotheses import h1_ratio
from certify.theorems.specification import Constant, Sense, Specification, Sphere
from certify.theorems.theorem1 import W23, control_ratio, decay_ratio, decrease_ratio, positivity_ratio
from controllers import make_controller
from controllers.host import HostGains
from controllers.plants import PAPER_PLANT
from reports.document import claim_rows, claim_sign

CASES = [("hong", 2, (1, 2)), ("hong", 3, (1, 2, 40)), ("modified-hong", 2, (1, 2)), ("modified-hong", 3, (1, 2, 8))]


def _problem(name, r, gains, kP=1.0, kI=1.0):
    return Problem(make_controller(name, r, list(gains)), HostGains(kP, kI), PAPER_PLANT)


def _samples(problem, seed, n=400):
    return sample_sphere(problem.controller, n, np.random.default_rng(seed)).z


def _old_h1(problem, z, starts):
    """sample_h1's extremum before issue 30 (certify/sampled/hypotheses.py)."""
    t, n = problem.terms_at(z), len(z)

    def c_at(points):
        return -h1_ratio(problem.terms_at(points))

    ratio = finite(-h1_ratio(t), -np.inf)
    refined = refine_minimum(c_at, z[best(finite(ratio, -1e300), starts)])
    all_z = np.concatenate([z, refined])
    all_ratio = np.concatenate([ratio, finite(c_at(refined), -np.inf)])
    return all_z, all_ratio, tuple((m, float(ratio[:m].min())) for m in (n // 10, n // 3, n))


def _old_h3(problem, z, starts):
    """_h3 before issue 30."""
    t, n = problem.terms_at(z), len(z)
    absd = np.abs(t.drV1)
    refined = refine_minimum(lambda p: -np.abs(problem.terms_at(p).drV1), z[best(-absd, starts)])
    all_v = np.concatenate([absd, np.abs(problem.terms_at(refined).drV1)])
    i = int(np.argmax(all_v))
    history = tuple((m, float(absd[:m].max())) for m in (n // 10, n // 3, n))
    return float(all_v[i]), tuple(np.concatenate([z, refined])[i]), history


def _same(a, b) -> bool:
    """Equal bit for bit, NaN and the sign of zero included."""
    return np.array_equal(np.asarray(a).view(np.int64), np.asarray(b).view(np.int64))


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("case", CASES)
def test_h1_and_h3_are_the_old_extrema_bit_for_bit(case, seed):
    problem = _problem(*case)
    z = _samples(problem, seed)
    p = SampledParameters(problem.controller)
    ext = sampled_extremum(SPECIFICATIONS[Constant.C], p, problem.terms_at, z, starts=3)
    all_z, all_ratio, history = _old_h1(problem, z, 3)
    assert _same(ext.points, all_z) and _same(ext.values, all_ratio) and ext.history == history
    assert ext.value == all_ratio.min()
    ext = sampled_extremum(SPECIFICATIONS[Constant.V1], p, problem.terms_at, z, starts=3)
    v1, point, history = _old_h3(problem, z, 3)
    assert (ext.value, ext.point, ext.history) == (v1, point, history)
    hyp, _ = sample_hypotheses(problem, z, 3)
    assert (hyp.H3.v1, hyp.H3.argmax, hyp.H3.history) == (v1, point, history)
    assert hyp.H1.history == _old_h1(problem, z, 3)[2]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("case", CASES)
def test_h2_is_the_old_maximum_of_the_product(case, seed):
    """The factored ``d_r V1 u0`` has the raw product's maximum at the same sample, to rounding (equal where the
    controller has no factored form: a synthesised ``V`` without H2 by construction)."""
    problem = _problem(*case)
    z = _samples(problem, seed)
    t = problem.terms_at(z)
    prod = t.drV1 * t.u0
    hyp, _ = sample_hypotheses(problem, z, 2)
    i = int(np.argmax(prod))
    assert hyp.H2.argmax == tuple(z[i])
    assert hyp.H2.max_drV1_u0 == pytest.approx(float(prod[i]), rel=1e-13, abs=1e-300)
    assert np.all(prod <= 0) and hyp.H2.max_drV1_u0 <= 0  # both forms are nonpositive


@pytest.mark.parametrize("case", CASES[:2])
def test_theorem1_ratios_c2_and_K_are_the_old_ones_bit_for_bit(case):
    problem = _problem(*case, kP=1.2, kI=1.5)
    rng = np.random.default_rng(5)
    z = _samples(problem, 5)
    pts, h = extended_samples(problem, z, problem.terms_at(z), n=600, rng=rng)
    pieces, A = K.LyapunovPieces.of(h), 30.0
    with np.errstate(divide="ignore", invalid="ignore"):
        assert _same(K.theorem1_ratio(Constant.A_POS, pieces), positivity_ratio(pieces))
        assert _same(K.theorem1_ratio(Constant.A_DEC, pieces), decrease_ratio(pieces))
    assert _same(K.theorem1_ratio(Constant.DECAY, pieces, A), decay_ratio(pieces, A))
    tau = np.abs(h.dxi_W(A)) / W23(pieces, A)
    p = SampledParameters(problem.controller, A=A)
    ext = sampled_extremum(SPECIFICATIONS[Constant.C2], p, problem.host_at, pts, starts=0, terms=pieces)
    assert ext.value == float(tau.max()) and ext.point == tuple(pts[int(np.argmax(tau))])
    ext = sampled_extremum(SPECIFICATIONS[Constant.CONTROL], p, problem.host_at, pts, starts=0, terms=h)
    assert ext.value == float(np.max(control_ratio(h, A)))  # the decay sweep's K


@pytest.mark.parametrize("sense", list(Sense))
def test_a_value_that_is_not_finite_counts_as_the_extreme_of_the_sense(sense):
    """A NaN is where a refutation would be: ``-inf`` for a minimum, ``+inf`` for a maximum, never hidden."""
    spec = Specification(Constant.C, sense, Sphere.STATE, lambda t, p, xp: (t, None))
    values = np.linspace(-2.0, 3.0, 20)
    values[13] = np.nan
    points = np.arange(40.0).reshape(20, 2)
    ext = sampled_extremum(spec, None, None, points, starts=0, terms=values)
    assert ext.value == (-np.inf if sense is Sense.MIN else np.inf) and ext.point == (26.0, 27.0)
    assert ext.history == ((2, -2.0 if sense is Sense.MIN else -2.0 + 5 / 19), (6, ext.history[1][1]), (20, ext.value))


@pytest.mark.parametrize("constant", list(Constant))
def test_the_rule_of_a_constant_reads_its_sense(constant):
    """A minimum must exceed its threshold, a maximum stay below it; the claim sign is the sense's."""
    spec = SPECIFICATIONS[constant]
    assert spec.claim_sign == (">=" if spec.sense is Sense.MIN else "<=")
    if spec.threshold is None:
        assert spec.holds(1e300) and not spec.holds(np.inf) and not spec.holds(np.nan)
        return
    up, down = spec.threshold + 1.0, spec.threshold - 1.0
    good, bad = (up, down) if spec.sense is Sense.MIN else (down, up)
    assert spec.holds(good) and not spec.holds(bad)
    assert bool(spec.holds(spec.threshold)) is (not spec.strict)


@pytest.mark.parametrize("name", [n for n in CLAIMABLE if n != "A"])
def test_the_report_writes_each_claim_with_the_sign_decide_uses(name):
    """``name >= value`` in the report iff a certified bound above the value certifies the claim, ``<=`` iff one
    below does (:func:`certify.rigorous.claims.decide`); ``A`` alone is written ``=``."""
    ctrl = make_controller("hong", 2, [1, 2])
    spec = SPECIFICATIONS[Constant(name)]
    obj = ConstantObjective(spec.constant, ctrl, HostGains(1.2, 1.5), A=3.0)
    verdicts = {}
    for bound in (2.0, 0.5):
        proof = Proof(name, "", Outcome.CONVERGED, bound=bound, best=bound, gap=0.0, boxes=1, seconds=0.0, point=(0.5,))
        verdicts[bound] = decide(name, 1.0, obj, proof=proof, prover=None, statement="").status
    above = claim_sign(name) == ">="
    assert claim_sign(name) in (">=", "<=")
    assert verdicts[2.0 if above else 0.5] is Status.CERTIFIED
    assert verdicts[0.5 if above else 2.0] is Status.REFUTED  # its point has the value beyond the claim
    assert claim_sign("A") == "="
    rows = claim_rows({"claims": [{"name": name, "value": 1.0, "status": "certified", "statement": "s"}]})
    assert rows[0][0] == f"{name} {claim_sign(name)} 1"


@pytest.mark.parametrize("constant", [k for k in Constant if SPECIFICATIONS[k].threshold is not None])
def test_the_rigorous_rule_is_the_specifications(constant):
    """The claim the rigorous stage proves a rule with, read back on the minimised ``f``, is the rule itself."""
    spec = SPECIFICATIONS[constant]
    claim = rule_claim(spec)
    for f in (spec.threshold - 1.0, spec.threshold, spec.threshold + 1.0):
        lower = f if spec.sense is Sense.MIN else -f
        assert claim.holds(lower) == bool(spec.holds(f)) == rule_holds(spec, lower)


def test_every_specification_has_a_row_or_a_reason_for_none():
    """Each constant is a row's, or one an assembled row rests on, or not tabulated for a stated reason."""
    shown = {c.constant for c in SHOWN if c.constant is not None}
    rests = {k for c in SHOWN for k in c.rests_on}
    assert all((c.constant is None) == bool(c.assembled) for c in SHOWN)  # an assembled row says what it is
    assert all(c.rests_on for c in SHOWN if c.constant is None)
    assert not shown & set(NOT_TABULATED) and all(NOT_TABULATED.values())
    assert shown | rests | set(NOT_TABULATED) == set(Constant)


@pytest.mark.parametrize("folder", ["r3-prop1", "r4-errors-56"])
def test_every_constant_a_check_proves_is_shown_with_its_sense(folder):
    """In the pinned checks, every proof's constant has a row (or rests under one), and a row's certified value is
    its proof's bound, on the side of the sampled value that the sense says (below a minimum, above a maximum)."""
    check = json.loads((Path(__file__).parents[1] / "certificates" / folder / "check.json").read_text())
    linked = {c.constant for c in SHOWN if c.constant} | {k for c in SHOWN for k in c.rests_on}
    groups = [check["hypotheses"][h] for h in ("H1", "H2", "H3")] + [check[g] for g in ("theorem1", "theorem2")]
    groups += [check["theorem3"], check["prop1"]]
    proved = {p["constant"] for g in groups for p in g.get("proofs") or ()}
    assert proved and proved <= {k.value for k in linked}
    compared = 0
    for c in SHOWN:
        record = c.record(check)
        certified, sampled = record.get(f"{c.key}_certified"), record.get(f"{c.key}_sampled")
        if c.constant is None or certified is None:
            continue
        proof = [p for p in record["proofs"] if p["constant"] == c.constant.value][-1]
        assert proof["bound"] == certified
        if sampled is not None:
            assert certified <= sampled if c.sense is Sense.MIN else certified >= sampled
            compared += 1
    assert compared >= 3


@pytest.mark.parametrize("case", CASES)
def test_the_rigorous_counterexamples_quote_the_old_50_digit_values(case):
    """counterexample_at evaluates the specifications: H1's quoted ``V1dot / V1^{1/2}``, ``d_r V1 u0``, ``V``."""
    import mpmath

    from certify.rigorous.prover import counterexample_at
    from certify.theorems.hypotheses import h2_product
    from controllers.arith.floats import mpmath_namespace

    problem = _problem(*case)
    for point in _samples(problem, 4, n=40)[::7]:
        with mpmath.workdps(50):
            t = problem.mp_terms(point)
            old = {
                Constant.POSITIVITY: t.V0,
                Constant.C: h1_ratio(t, mpmath_namespace),
                Constant.H2: h2_product(problem.controller, t, mpmath_namespace),
            }
        for constant, value in old.items():
            ce = counterexample_at(problem, point, constant, "claim")
            assert (ce.value, ce.value_high_precision) == (float(value), mpmath.nstr(value, 20))


def test_the_sampled_parameters_hold_every_parameter_a_specification_uses():
    """The sampled stage's parameters are the rigorous objective's, by name: each a specification ``uses``."""
    from dataclasses import fields

    sampled = {f.name for f in fields(SampledParameters)}
    assert {u for s in SPECIFICATIONS.values() for u in s.uses} | {"controller"} <= sampled
    assert sampled <= {f.name for f in fields(ConstantObjective)}
