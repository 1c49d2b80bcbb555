"""Certificates that cannot be forged (docs/theory.md §6.9; issue 26): for every kind of field a certificate or a
checkpoint holds, a hand-made forgery is rejected with a line that names the field, and random changes to a genuine
certificate's numbers are either rejected or still true (checked in 50 digits at the leaves' centres)."""

import base64
import json
import zlib

import mpmath
import numpy as np
import pytest
from budgets import CEILING
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from certify.api import certify_tuning
from certify.cli import main
from certify.rigorous import certificate as C
from certify.rigorous.bounding import bounds
from certify.rigorous.certificate import recheck
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.specs import CONSTANTS, LEMMAS, PROVED_BY
from certify.rigorous.stage import RigorOptions
from certify.rigorous.trees import LEAF, decode, encode
from certify.sampled.stage import CheckOptions
from certify.synthesis import cutting_planes as S

FAST = S.SynthesisOptions(samples=4_000, positivity_samples=1_000, batch=20_000, fresh=40_000, cuts=200)
RIGOR = RigorOptions(max_boxes=50_000, seconds=CEILING, keep_boxes=True, progress=False)
CHECK_BUDGET = ["--max-boxes", "50000", "--time-budget", str(CEILING)]  # r = 2's proofs take at most 2 214 boxes


@pytest.fixture(scope="module")
def hong():
    """A genuine certificate: r = 2, Hong, l = (1, 2), kP = kI = 1 (H1-H3, Theorems 1 and 2; seconds)."""
    return certify_tuning(2, "hong", [1.0, 2.0], options=CheckOptions(samples=5_000), rigor=RIGOR).certificate


@pytest.fixture(scope="module")
def synthesised():
    """A genuine certificate of a synthesised V for the same tuning: its claims use the floor of V (§6.7)."""
    result = certify_tuning(
        2, "hong", [1.0, 2.0], options=CheckOptions(samples=5_000), rigor=RIGOR, lyapunov="synthesised", synthesis=FAST
    )
    return result.certificate


def codes_of(entry: dict) -> np.ndarray:
    """The level-order codes of a chart entry's tree (:mod:`certify.rigorous.trees`)."""
    return np.frombuffer(zlib.decompress(base64.b64decode(entry["tree"])), dtype=np.uint8).copy()


def with_codes(entry: dict, codes: np.ndarray, leaves: int | None = None) -> None:
    """``entry`` with its tree replaced by ``codes`` (and its count of leaves by ``leaves``), in place."""
    entry["tree"] = base64.b64encode(zlib.compress(np.asarray(codes, dtype=np.uint8).tobytes())).decode()
    entry["leaves"] = int(np.sum(codes == LEAF)) if leaves is None else leaves


def leaves_of(objective: ConstantObjective, claim: dict) -> dict:
    """``{chart label: (lo, hi)}`` of a claim's leaves."""
    charts = {c.label: c for c in objective.charts()}
    return {e["chart"]: decode(charts[e["chart"]], e) for e in claim["charts"]}


def _claim(cert: dict, constant: str) -> dict:
    return next(c for c in cert["claims"] if c["objective"]["constant"] == constant)


def _copy(data):
    return json.loads(json.dumps(data))


def _rechecked(data, tmp_path):
    path = tmp_path / "forged.json"
    path.write_text(json.dumps(data))
    return recheck(path)


def _refined_until_proved(objective: ConstantObjective, claim: dict, rounds: int = 30) -> dict:
    """The forger's tool: the claim's leaves halved (as a bisection tree is) until each one's enclosure of
    ``objective`` proves the claim's bound, or ``rounds`` halvings."""
    out = _copy(claim)
    charts = {c.label: c for c in objective.charts()}
    for i, entry in enumerate(out["charts"]):
        chart = charts[entry["chart"]]
        lo, hi = decode(chart, entry)
        for _ in range(rounds):
            bad = ~(bounds(objective, chart, lo, hi, form=out["form"]) >= out["bound"])
            if not bad.any():
                break
            rows, axis = np.arange(bad.sum()), np.argmax(hi[bad] - lo[bad], axis=1)
            mid = 0.5 * lo[bad][rows, axis] + 0.5 * hi[bad][rows, axis]
            left_hi, right_lo = hi[bad].copy(), lo[bad].copy()
            left_hi[rows, axis], right_lo[rows, axis] = mid, mid
            lo, hi = np.concatenate([lo[~bad], lo[bad], right_lo]), np.concatenate([hi[~bad], left_hi, hi[bad]])
        out["charts"][i] = encode(chart, lo, hi)
    return out


# -- the forgeries of the issue, each reproduced before it is refused ------------------------------------------


def test_a_self_proving_floor_is_refused_by_recheck(synthesised, tmp_path):
    """A synthesised V negative at a point (-1.5 in 50 digits) whose positivity claim is given the floor it
    proves: clipped at the floor, every box 'proves' V >= 1, and every claim built on that floor inherits it."""
    claim = _copy(_claim(synthesised, "V"))
    claim["objective"]["lyapunov"]["theta"] = [-3.0]  # V = -3 W_1 + W_2
    claim["objective"]["floor"], claim["bound"], claim["strict"] = 1.0, 1.0, False
    spec = claim["objective"]
    honest = ConstantObjective.from_spec(dict(spec, floor=0.0))
    chart = honest.charts()[0]
    assert honest.exact(chart, [-1.0]) < -1  # V is negative there, in 50 digits
    forged = ConstantObjective(Constant.POSITIVITY, honest.controller, floor=1.0)  # what the old recheck rebuilt
    charts = {c.label: c for c in forged.charts()}
    assert all(
        (bounds(forged, charts[label], lo, hi) >= 1.0).all() for label, (lo, hi) in leaves_of(forged, claim).items()
    )  # every leaf of the forgery passes the enclosure test: only the lemma order refuses it
    result = _rechecked(dict(format=C.CERTIFICATE_FORMAT, claims=[claim]), tmp_path)
    assert not result.confirmed and "`floor`" in result.message and "claim 0 (V)" in result.message


def test_h1_c_may_not_rest_on_itself(hong, tmp_path):
    data = _copy(hong)
    c = _claim(data, "c")
    c["objective"]["c"] = c["bound"]
    result = _rechecked(data, tmp_path)
    assert not result.confirmed and "`c`" in result.message and "(c)" in result.message


def test_the_lemma_order_is_acyclic():
    """The proof of a lemma uses no lemma proved after it: the floor's (V) none, c's only the floor; and the
    field checks know every constant of the objectives, and only those."""
    order = list(PROVED_BY)  # floor, then c
    for lemma, prover in PROVED_BY.items():
        assert all(order.index(used) < order.index(lemma) for used in LEMMAS[prover])
    assert set(CONSTANTS) == set(LEMMAS) == {k.value for k in Constant}


def test_a_sign_flipped_unit_with_a_huge_bound_is_rejected_naming_unit(hong, tmp_path):
    """The leaves of the genuine proof of d, refined, under Theorem 3's 1/lambda0 with unit = -1: the denominator
    unit |d_xi W| is <= 0, the old lower bound read an identically 0 or negative denominator as 'no constraint'
    (+inf), and the forgery 'proved' 1/lambda0 >= 1e300, though f < 0 at every point."""
    d = _claim(hong, "d")
    spec = dict(d["objective"], constant="inverse_lambda0", unit=-1.0)
    forged_objective = ConstantObjective(
        Constant.THEOREM3_SCALE,
        ConstantObjective.from_spec(d["objective"]).controller,
        ConstantObjective.from_spec(d["objective"]).gains,
        A=spec["A"],
        unit=-1.0,
    )
    claim = _refined_until_proved(forged_objective, dict(_copy(d), objective=spec, bound=1e300))
    chart = forged_objective.charts()[0]
    assert forged_objective.exact(chart, 0.5 * (chart.lo + chart.hi)) < 0
    result = _rechecked(dict(format=C.CERTIFICATE_FORMAT, claims=[claim]), tmp_path)
    assert not result.confirmed and "`unit`" in result.message
    # Even were the field check to miss it, the recheck proves den >= 0 on every leaf instead of assuming it.
    lo, hi = leaves_of(forged_objective, claim)[chart.label]
    why = C._replay(forged_objective, chart, lo, hi, statement=claim, kernel="numpy", referred=[])
    assert why is not None and "denominator" in why


def test_a_negative_c_in_the_A_c_objective_is_rejected_naming_c(hong, tmp_path):
    a = _copy(_claim(hong, "A_pos"))
    a["objective"].update(constant="A_c", c=-1.0)
    a["bound"] = 1e300
    result = _rechecked(dict(format=C.CERTIFICATE_FORMAT, claims=[a]), tmp_path)
    assert not result.confirmed and "`c`" in result.message and "> 0" in result.message


# -- every kind of field ----------------------------------------------------------------------------------------


def _set(path: str, value):
    """An edit of the claim of constant ``path``'s first part at the field path after it (``d:objective.A``)."""
    constant, _, where = path.partition(":")

    def edit(data):
        node = _claim(data, constant)
        *parents, last = where.split(".")
        for key in parents:
            node = node[int(key)] if key.isdigit() else node[key]
        node[int(last) if last.isdigit() else last] = (
            value(node[int(last) if last.isdigit() else last]) if callable(value) else value
        )

    return edit


def _tree(edit):
    """An edit of the codes of the first chart of the claim on d, its count of leaves kept."""

    def change(data):
        entry = _claim(data, "d")["charts"][0]
        with_codes(entry, edit(codes_of(entry)), leaves=entry["leaves"])

    return change


HONG_FORGERIES = [
    ("raised bound", _set("d:bound", lambda b: 1.5 * b), "does not prove the statement f >= `bound`"),
    ("raised bound of a maximum", _set("v1:bound", lambda b: 0.9 * b), "does not prove the statement f >= `bound`"),
    ("NaN bound", _set("d:bound", float("nan")), "`bound`"),
    ("strict as a string", _set("d:strict", "yes"), "`strict`"),
    ("unknown form", _set("d:form", "magic"), "`form`"),
    ("negative A", _set("d:objective.A", -3.0), "`A`"),
    ("A on an objective without it", _set("c:objective.A", 3.0), "`A`"),
    ("kP below 1", _set("d:objective.kP", 0.5), "`kP`"),
    ("kI of 0", _set("d:objective.kI", 0.0), "`kI`"),
    ("negative decay", _set("phi_star:objective.decay", -0.1), "`decay`"),
    ("rho of 1", _set("phi_star:objective.rho", 1.0), "`rho`"),
    ("a floor for Hong's V1", _set("d:objective.floor", 0.1), "`floor`"),
    ("a gain of 0", _set("d:objective.gains.1", 0.0), "`gains[1]`"),
    ("swapped order", _set("d:objective.order", 3), "`gains`"),
    ("order as a float", _set("d:objective.order", 2.0), "`order`"),
    ("unknown controller", _set("d:objective.controller", "pid"), "`controller`"),
    ("unknown constant", _set("d:objective.constant", "lambda"), "`constant`"),
    ("unknown field", _set("d:objective.margin", 1.0), "unknown fields"),
    ("kP on R^r", _set("c:objective.kP", 1.0), "`kP`"),
    ("a leaf too few", _set("d:charts.0.leaves", lambda n: n - 1), "2 `leaves` - 1"),
    ("leaves as a string", _set("d:charts.0.leaves", "12"), "`leaves`"),
    ("a tree cut short", _tree(lambda c: c[:-1]), "2 `leaves` - 1"),
    ("a split along an axis the chart has not", _tree(lambda c: np.where(c == 0, 9, c)), "halves an axis"),
    ("a tree that is not base64", _set("d:charts.0.tree", "@@@@"), "does not decode"),
    ("boxes in place of a tree", _set("d:charts.0", {"chart": "x", "lo": [], "hi": []}), "`leaves` and `tree`"),
]


@pytest.mark.parametrize("name, edit, says", HONG_FORGERIES, ids=[f[0] for f in HONG_FORGERIES])
def test_a_forged_field_is_rejected_with_a_line_naming_it(hong, tmp_path, name, edit, says):
    data = _copy(hong)
    edit(data)
    result = _rechecked(data, tmp_path)
    assert not result.confirmed and says in result.message and "\n" not in result.message, result.message


def _basis(edit):
    """An edit of the synthesised V of every claim."""

    def change(data):
        for claim in data["claims"]:
            edit(claim["objective"]["lyapunov"])

    return change


def _with_term(term: dict, name: str | None):
    def edit(v):
        v["basis"].append(term)
        v["theta"].append(0.0)
        if name is None:
            v.pop("names")
        else:
            v["names"].append(name)

    return edit


ABS_Z1 = {"kind": "monomial", "exponents": ["1"], "odd": [False]}
SYNTHESISED_FORGERIES = [
    (
        "a term of another degree",
        _basis(_with_term({"kind": "monomial", "exponents": ["2"], "odd": [False]}, None)),
        "degree",
    ),
    ("a term that is not C^1", _basis(lambda v: v.update(basis=[ABS_Z1], names=["abs(z1)^1"])), "not C^1"),
    ("W_k beyond the levels", _basis(lambda v: v["basis"][0].update(k=2)), "W_k"),
    (
        "a monomial of another order",
        _basis(_with_term({"kind": "monomial", "exponents": ["1", "1"], "odd": [True, True]}, None)),
        "r - 1 = 1 exponents",
    ),
    ("names of other terms", _basis(lambda v: v.update(names=["W_2"])), "`lyapunov.names`"),
    ("a NaN coefficient", _basis(lambda v: v.update(theta=[float("nan")])), "`lyapunov.theta[0]`"),
    ("an unknown kind", _basis(lambda v: v["basis"][0].update(kind="spline")), "`kind`"),
]


@pytest.mark.parametrize("name, edit, says", SYNTHESISED_FORGERIES, ids=[f[0] for f in SYNTHESISED_FORGERIES])
def test_a_forged_synthesised_V_is_rejected_naming_its_term(synthesised, tmp_path, name, edit, says):
    data = _copy(synthesised)
    edit(data)
    result = _rechecked(data, tmp_path)
    assert not result.confirmed and says in result.message and "lyapunov" in result.message, result.message


def test_h2_and_h3_of_a_synthesised_V_are_proved_with_the_floor_its_positivity_claim_proves(synthesised):
    """``d_r V1 = V^(lam-1) d_r V`` has no finite enclosure where a box's enclosure of ``V`` reaches 0; clipped at
    the proved floor (§6.7) it has, as H1's ``c`` has."""
    by_constant = {c["objective"]["constant"]: c for c in synthesised["claims"]}
    floor = by_constant["V"]["bound"]
    assert floor > 0 and by_constant["V"]["objective"].get("floor", 0.0) == 0.0
    assert by_constant["H2"]["objective"]["floor"] == by_constant["v1"]["objective"]["floor"] == floor


def test_a_synthesised_V_must_be_proved_positive_in_the_certificate(synthesised, tmp_path):
    data = _copy(synthesised)
    data["claims"] = [c for c in data["claims"] if c["objective"]["constant"] in ("H2", "v1")]
    for claim in data["claims"]:
        claim["objective"]["floor"] = 0.0  # without the claim V > 0, no floor either
    result = _rechecked(data, tmp_path)
    assert not result.confirmed and "not proved positive" in result.message


@pytest.mark.parametrize(
    "edit, says",
    [
        (lambda d: d.update(format=99), "unknown certificate format 99"),
        (lambda d: d.update(format=6), "certificate format 6 is older"),
        (lambda d: d.update(format="7"), "unknown certificate format '7'"),
        (lambda d: d.update(extra=1), "unknown or bad: extra"),
        (lambda d: d["claims"].append(d["claims"][0] | {"tag": 1}), "fields tag"),
        (lambda d: d["claims"][0]["charts"].append(d["claims"][0]["charts"][0]), "charts missing or unknown"),
    ],
)
def test_a_certificate_of_another_format_or_shape_is_refused_by_name(hong, tmp_path, edit, says):
    data = _copy(hong)
    edit(data)
    result = _rechecked(data, tmp_path)
    assert not result.confirmed and says in result.message, result.message


def test_the_genuine_certificates_recheck(hong, synthesised, tmp_path):
    assert _rechecked(hong, tmp_path).confirmed and _rechecked(synthesised, tmp_path).confirmed


# -- what `certify recheck` reads ------------------------------------------------------------------------------


def test_recheck_refuses_a_checkpoint_a_report_or_a_check_result_by_name(tmp_path, capfd):
    check = ["check", "--order", "2", "--gains", "1,2", "--samples", "2000", *CHECK_BUDGET, "--quiet"]
    ck, out = tmp_path / "ck.npz", tmp_path / "out.json"
    assert main([*check, "--checkpoint", str(ck), "--json", str(out)]) == 0
    capfd.readouterr()
    for path, says in ((ck, "is a checkpoint"), (out, "is a check's result")):
        assert main(["recheck", str(path)]) == 1
        err = capfd.readouterr().err
        assert says in err and str(path) in err and len(err.strip().splitlines()) == 1
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"generator": "hostcert 0", "format": 3, "checks": [], "statements": []}))
    assert main(["recheck", str(report)]) == 1 and "is a report" in capfd.readouterr().err


# -- stale checkpoints ------------------------------------------------------------------------------------------


def _edited_checkpoint(ck, tmp_path, edit):
    with np.load(ck, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    edit(meta)
    arrays["meta"] = np.array(json.dumps(meta))
    out = tmp_path / "stale.npz"
    np.savez(out, **arrays)
    return out


def test_a_stale_checkpoint_is_refused_on_resume(tmp_path, capfd):
    """A checkpoint of other code (its fingerprint), of another version, or whose finished minimisation is not
    this run's (another objective spec: the V1 another synthesis gave) is refused, not silently reused."""
    check = ["check", "--order", "2", "--gains", "1,2", "--samples", "2000", *CHECK_BUDGET, "--quiet"]
    ck = tmp_path / "ck.npz"
    assert main([*check, "--checkpoint", str(ck)]) == 0

    def other_code(meta):
        meta["code"] = "0" * 16

    def other_version(meta):
        meta["version"] = "0.0.1"

    def other_objective(meta):
        key = json.loads(meta["calls"][0]["key"])
        key["objective"]["gains"] = [1.0, 2.5]
        meta["calls"][0]["key"] = json.dumps(key, sort_keys=True)

    for edit, says in (
        (other_code, "code 0000"),
        (other_version, "hostcert 0.0.1"),
        (other_objective, "minimisation 0"),
    ):
        stale = _edited_checkpoint(ck, tmp_path, edit)
        capfd.readouterr()
        assert main([*check, "--resume", str(stale)]) == 1
        err = capfd.readouterr().err
        assert "`--resume`" in err and says in err and len(err.strip().splitlines()) == 1, err


# -- random changes to a genuine certificate: rejected, or still true ------------------------------------------

NUMBERS = (
    "bound",
    "objective.A",
    "objective.kP",
    "objective.kI",
    "objective.decay",
    "objective.c",
    "objective.gains.0",
    "objective.gains.1",
    "tree",
)
FACTORS = st.sampled_from([0.0, -1.0, 0.5, 0.999, 1.0 - 2**-40, 1.0 + 2**-40, 1.001, 2.0, 1e300, float("inf")])


def _true_at_leaf_centres(claim: dict, rng: np.random.Generator, leaves: int = 12) -> bool:
    """``f >= bound`` (``>`` if strict) at 50 digits at the centres of some leaves of each chart (``f``
    undefined, ``nan``, where its denominator vanishes: no constraint there)."""
    objective = ConstantObjective.from_spec(claim["objective"])
    charts = {c.label: c for c in objective.charts()}
    bound = mpmath.mpf(claim["bound"])
    for label, (lo, hi) in leaves_of(objective, claim).items():
        for i in rng.choice(len(lo), size=min(leaves, len(lo)), replace=False):
            value = objective.exact(charts[label], 0.5 * (lo[i] + hi[i]))
            if mpmath.isnan(value):
                continue
            if not (value > bound if claim["strict"] else value >= bound):
                return False
    return True


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    constant=st.sampled_from(["c", "v1", "A_pos", "d", "phi_star"]),
    field=st.sampled_from(NUMBERS),
    factor=FACTORS,
    seed=st.integers(0, 2**32 - 1),
)
def test_a_changed_number_of_a_genuine_certificate_is_rejected_or_still_true(
    hong, tmp_path, constant, field, factor, seed
):
    claim = _copy(_claim(hong, constant))
    rng = np.random.default_rng(seed)
    if field == "tree":  # one node's code changed: another split axis, a leaf, or no axis of the chart
        entry = claim["charts"][rng.integers(len(claim["charts"]))]
        codes = codes_of(entry)
        codes[rng.integers(len(codes))] = rng.choice([0, 1, 2, 3, LEAF])
        with_codes(entry, codes, leaves=entry["leaves"] if factor < 1 else None)
    else:
        node, *path = field.split(".")
        target = claim
        for key in ([node] + path)[:-1]:
            target = target[int(key)] if key.isdigit() else target[key]
        last = ([node] + path)[-1]
        key = int(last) if last.isdigit() else last
        if isinstance(target, dict) and key not in target:
            return  # a field this claim does not have
        old = target[key]
        target[key] = (old if old else 1.0) * factor
    result = _rechecked(dict(format=C.CERTIFICATE_FORMAT, claims=[claim]), tmp_path)
    if result.confirmed:
        assert _true_at_leaf_centres(claim, rng), (constant, field, factor)


def test_a_users_V1_of_another_degree_is_refused_naming_its_term(tmp_path, capfd):
    """``check --lyapunov-from FILE``: a V1 given by a user goes through the same checks as one read back."""
    path = tmp_path / "v1.json"
    path.write_text(json.dumps({"basis": [{"kind": "monomial", "exponents": ["2"], "odd": [False]}], "theta": [1.0]}))
    args = ["check", "--order", "2", "--gains", "1,2", "--lyapunov", "synthesised", "--samples", "200"]
    code = main([*args, "--lyapunov-from", str(path)])
    err = capfd.readouterr().err
    assert code == 1 and len(err.strip().splitlines()) == 1
    assert "`--lyapunov-from`" in err and "`lyapunov.basis[0]`" in err and "degree" in err
