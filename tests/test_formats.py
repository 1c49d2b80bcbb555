"""Every file the tool writes has its format's number from one registry (certify/core/formats.py; issue 30,
item 3): no writer hard-codes one, and every kind of the registry is written somewhere. A check's JSON reads back
(``CheckResult.from_dict``) to the result that wrote it."""

import ast
import dataclasses
import enum
import json
import re
import types
import typing

import pytest
from budgets import CEILING
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_codebase import _modules

from certify.api import certify_tuning
from certify.core.formats import FORMATS
from certify.core.records import RecordError
from certify.core.results import CheckResult, Status
from certify.pipeline import check_tuning
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions

FINITE = st.floats(allow_nan=False, allow_infinity=False)

REGISTRY = "certify.core.formats"


def hard_coded_formats(source: str) -> list[str]:
    """The places in ``source`` that give a format's number as a literal: ``format=4``, ``{"format": 4}``,
    ``FORMAT = 4`` (any name ending in ``FORMAT``)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.keyword) and node.arg == "format" and isinstance(node.value, ast.Constant):
            found.append(ast.unparse(node))
        elif isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "format" and isinstance(value, ast.Constant):
                    found.append(ast.unparse(node))
        elif isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant):
            names = [t.id for t in node.targets if isinstance(t, ast.Name)]
            if any(n.endswith("FORMAT") for n in names) and isinstance(node.value.value, int):
                found.append(ast.unparse(node))
    return found


def test_the_finder_finds_each_way_of_hard_coding_a_format():
    source = 'a = dict(format=1, x=2)\nb = {"format": 3}\nFORMAT = 4\nCHECK_FORMAT = 5\nc = dict(format=f(1))\n'
    assert sorted(hard_coded_formats(source)) == sorted(["format=1", "{'format': 3}", "FORMAT = 4", "CHECK_FORMAT = 5"])


@pytest.mark.parametrize("name", sorted(set(_modules()) - {REGISTRY}))
def test_no_module_hard_codes_a_format_number(name):
    assert not hard_coded_formats(_modules()[name].read_text()), name


def test_every_kind_of_the_registry_is_written():
    sources = "\n".join(path.read_text() for name, path in _modules().items() if name != REGISTRY)
    used = set(re.findall(r'(?:format_of|header)\(\s*"([^"]+)"\s*\)', sources))
    used |= set(re.findall(r'KIND: ClassVar\[str\] = "([^"]+)"', sources))
    assert used == set(FORMATS)


# -- a check result reads back from its JSON (CheckResult.from_dict) -------------------------------------------------

JSON_SCALARS = st.none() | st.booleans() | st.integers(-(2**53), 2**53) | st.text(max_size=4) | FINITE
JSON = st.recursive(
    JSON_SCALARS, lambda inner: st.lists(inner, max_size=2) | st.dictionaries(st.text(max_size=3), inner, max_size=2)
)


def records(hint) -> st.SearchStrategy:
    """Values of the type hint ``hint`` whose plain form is JSON (finite floats; free ``dict`` fields JSON)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return st.one_of(*(st.none() if a is type(None) else records(a) for a in args))
    if dataclasses.is_dataclass(hint):
        hints = typing.get_type_hints(hint)
        fields = [f.name for f in dataclasses.fields(hint) if f.init and f.repr]  # not CheckResult.certificate
        return st.builds(hint, **{name: records(hints[name]) for name in fields})
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return st.sampled_from(list(hint))
    if hint is tuple:
        return st.lists(JSON_SCALARS, max_size=3).map(tuple)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return st.lists(records(args[0]), max_size=2).map(tuple)
        return st.tuples(*(records(a) for a in args))
    return {float: FINITE, int: st.integers(-(2**53), 2**53), str: st.text(max_size=6), bool: st.booleans()}.get(
        hint, st.dictionaries(st.text(max_size=3), JSON, max_size=3) if hint is dict else None
    )


def _through_json(data: dict) -> dict:
    return json.loads(json.dumps(data, allow_nan=False))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(result=records(CheckResult))
def test_a_check_result_written_and_read_back_is_equal(result):
    """Every field of every record (statuses, outcomes, proofs, claims, counterexamples, the decay sweep) comes
    back as it was written, through JSON text."""
    assert CheckResult.from_dict(_through_json(result.to_dict())) == result


@pytest.mark.parametrize("tuning", [(1, [1.0], None), (2, [1.0, 2.0], (("c", 0.5), ("A", 40.0)))], ids=["r1", "r2"])
def test_a_real_check_reads_back_to_the_same_json_and_the_same_records(tuning):
    """A check as the product makes it (numpy numbers, a decay sweep; at r = 2 rigorous, with claims) reads back
    to a result that writes the same JSON, and whose records (the typed input too; all but the free dicts) equal the
    original's."""
    r, gains, claims = tuning
    rigor = None if claims is None else RigorOptions(max_boxes=50_000, seconds=CEILING, claims=claims)
    result = certify_tuning(r, "hong", gains, options=CheckOptions(samples=2_000), rigor=rigor)
    data = _through_json(result.to_dict())
    back = CheckResult.from_dict(data)
    assert back.to_dict() == data
    for name in ("input", "hypotheses", "theorem1", "theorem2", "theorem3", "prop1", "decay_sweep", "claims"):
        assert getattr(back, name) == getattr(result, name), name
    assert claims is None or {c.status for c in back.claims} == {Status.CERTIFIED}


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.update(format=3), "format 3"),
        (lambda d: d["theorem1"].update(status="proved"), r"theorem1\.status: 'proved' is no Status"),
        (lambda d: d["hypotheses"]["H2"].update(extra=1), "H2 has no field extra"),
        (lambda d: d["hypotheses"]["H3"].update(v1="big"), r"H3\.v1: a float expected"),
        (lambda d: d["theorem2"].pop("status"), "status"),
    ],
)
def test_what_is_no_check_result_is_refused_naming_the_field(edit, match):
    data = _through_json(check_tuning(1, "hong", [1.0], options=CheckOptions(samples=200)).to_dict())
    edit(data)
    with pytest.raises(RecordError, match=match):
        CheckResult.from_dict(data)
