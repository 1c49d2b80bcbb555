"""Re-checkable certificates of a system's statements (docs/theory.md §6.9, §10.4).

A system certificate holds, for each statement ``f >= bound`` (``>`` if strict), its objective: the kind (``V``
or ``decay``), the floor of ``V`` it uses and the system itself as exact data (states, weights, degrees, the
right-hand side and ``V`` as text, perturbation bounds), and each chart's leaves as their bisection tree
(:mod:`certify.rigorous.trees`). :func:`recheck_system` trusts no number in it: it reads the system back
through the same checks as a system file (every field, homogeneity term by term in 50 digits), derives
``Vdot`` from ``V`` and the right-hand side again, rebuilds the charts from the system, checks the lemma order
(a decay claim needs a claim ``V >= b > 0`` of the same system with ``b`` at least its floor), decodes the trees
(a tiling of each chart by construction) and re-evaluates every leaf: its denominator's enclosure is ``>= 0``
and its lower bound of ``f`` proves the statement.
"""

from __future__ import annotations

import math

import numpy as np

from certify.core.formats import format_of
from certify.rigorous.bounding import check_kernel
from certify.rigorous.certificate import RecheckResult, replay_claims
from certify.rigorous.charts import box_params
from certify.rigorous.forms import FORMS
from certify.rigorous.optimise import bounds
from certify.rigorous.trees import encode
from controllers.validation import InvalidParameterError

from .checks import check_system
from .objectives import KINDS, SystemObjective
from .system import system_from_data

__all__ = ["SYSTEM_CERTIFICATE_FORMAT", "certificate_data", "recheck_system"]

SYSTEM_CERTIFICATE_FORMAT = format_of("system certificate")
_BATCH = 8192
_CLAIM_FIELDS = {"objective", "form", "bound", "strict", "charts"}


def _reference_bound(objective: SystemObjective, leaves: dict, form: str) -> float:
    """The smallest lower bound of ``f`` over the leaves by the numpy reference (what the re-check computes)."""
    charts = {c.label: c for c in objective.charts()}
    low = np.inf
    for label, (lo, hi) in leaves.items():
        for k in range(0, len(lo), _BATCH):
            b = bounds(objective, charts[label], lo[k : k + _BATCH], hi=hi[k : k + _BATCH], form=form)
            low = min(low, float(b.min()))
    return low


def certificate_data(items, form: str = "monotone") -> dict:
    """The certificate of the proved statements ``items``: ``(objective, minimum, strict)`` whose minimisations kept
    every leaf. Each bound is the smaller of the search's and the numpy reference's on the same leaves
    (docs/theory.md §6.11), so that the re-check confirms it."""
    claims = []
    for objective, minimum, strict in items:
        if not minimum.leaves:
            raise InvalidParameterError("the proof kept no boxes: run it with `keep=True`")
        bound = min(float(minimum.lower), _reference_bound(objective, minimum.leaves, form))
        by_label = {c.label: c for c in objective.charts()}
        charts = [encode(by_label[label], lo, hi) for label, (lo, hi) in minimum.leaves.items()]
        claims.append(dict(objective=objective.spec(), form=form, bound=bound, strict=strict, charts=charts))
    return dict(format=SYSTEM_CERTIFICATE_FORMAT, kind="system", claims=claims)


def _claim_fields(i: int, item) -> str | None:
    if not isinstance(item, dict) or set(item) != _CLAIM_FIELDS:
        odd = sorted(set(item) ^ _CLAIM_FIELDS) if isinstance(item, dict) else ["the claim itself"]
        return f"claim {i}: fields {', '.join(odd)} missing or unknown (a claim has {', '.join(sorted(_CLAIM_FIELDS))})"
    bound = item["bound"]
    if isinstance(bound, bool) or not isinstance(bound, int | float) or not math.isfinite(bound):
        return f"claim {i}: `bound` must be a finite number, got {bound!r}"
    if not isinstance(item["strict"], bool):
        return f"claim {i}: `strict` must be true or false, got {item['strict']!r}"
    if item["form"] not in FORMS:
        return f"claim {i}: `form` must be one of {', '.join(FORMS)}, got {item['form']!r}"
    if not isinstance(item["charts"], list) or not all(
        isinstance(c, dict) and set(c) == {"chart", "leaves", "tree"} for c in item["charts"]
    ):
        return f"claim {i}: `charts` must be a list of objects with `chart`, `leaves` and `tree`"
    return None


def _objective(spec) -> SystemObjective:
    """The objective of a claim's data, every field checked (bad input raises, naming the field)."""
    if not isinstance(spec, dict) or set(spec) != {"kind", "floor", "system"}:
        raise InvalidParameterError("`objective` must have exactly the fields `kind`, `floor` and `system`")
    if spec["kind"] not in KINDS:
        raise InvalidParameterError(f"`kind` must be one of {', '.join(KINDS)}, got {spec['kind']!r}")
    floor = spec["floor"]
    if isinstance(floor, bool) or not isinstance(floor, int | float) or not math.isfinite(floor) or floor < 0:
        raise InvalidParameterError(f"`floor` must be a finite number >= 0, got {floor!r}")
    if spec["kind"] == "V" and floor != 0:
        raise InvalidParameterError("`floor`: the claim on V is the proof of the floor, so it must not rest on one")
    system = system_from_data(spec["system"])
    if system.lyapunov is None:
        raise InvalidParameterError("`system.lyapunov`: a certificate's system has its V (not a basis)")
    check_system(system)
    return SystemObjective(system, spec["kind"], float(floor))


def _unproved_lemma(claims: list, objectives: list[SystemObjective]) -> str | None:
    """``None`` when every decay claim has a claim ``V >= b`` of the same system with ``b > 0`` and ``b`` at
    least its floor (``V^(1 + degree/m)`` and the floor mean what they say only then)."""
    for i, obj in enumerate(objectives):
        if obj.kind != "decay":
            continue
        need = max(obj.floor, 0.0)
        proved = any(
            o.kind == "V" and o.system.key() == obj.system.key() and (c["bound"] > need or (c["bound"] >= need > 0))
            for c, o in zip(claims, objectives)
        )
        if not proved:
            floor = f" with the floor {need:g}" if need else ""
            return f"claim {i} (decay): V > 0{floor} is not proved in the certificate"
    return None


def _replay(objective: SystemObjective, chart, boxes, *, statement: dict, kernel: str) -> str | None:
    lo, hi = boxes
    bound, strict, form = statement["bound"], statement["strict"], statement["form"]
    bad = negative = 0
    for k in range(0, len(lo), _BATCH):
        a, b = lo[k : k + _BATCH], hi[k : k + _BATCH]
        _, den = objective.ratio(chart, box_params(a, b))
        if den is not None:
            negative += int(np.sum(~(den.lo >= 0)))
        low = bounds(objective, chart, a, hi=b, form=form, kernel=kernel)
        bad += int(np.sum(~(low > bound) if strict else ~(low >= bound)))
    if negative:
        return f"{negative} boxes where the denominator of {objective.name} may be negative"
    what = f"f {'>' if strict else '>='} `bound` = {bound!r}"
    return f"{bad} boxes whose enclosure does not prove the statement {what}" if bad else None


def recheck_system(data, kernel: str = "numpy") -> RecheckResult:
    """Check a system certificate's data (module docstring) with ``kernel`` (the numpy reference by default)."""
    check_kernel(kernel, "natural")
    if not isinstance(data, dict) or data.get("kind") != "system":
        return RecheckResult(False, 0, 0, "not a system certificate (`kind` must be `system`)")
    if data.get("format") != SYSTEM_CERTIFICATE_FORMAT:
        found = data.get("format")
        return RecheckResult(
            False, 0, 0, f"unknown system certificate format {found!r} (this version reads {SYSTEM_CERTIFICATE_FORMAT})"
        )
    extra = set(data) - {"generator", "format", "kind", "claims"}
    if extra or not isinstance(data.get("claims"), list) or not data["claims"]:
        odd = ", ".join(sorted(extra)) or "claims"
        return RecheckResult(
            False, 0, 0, f"a system certificate holds `format`, `kind` and a list `claims`; bad: {odd}"
        )
    claims, objectives = data["claims"], []
    for i, item in enumerate(claims):
        why = _claim_fields(i, item)
        if why is None:
            try:
                objectives.append(_objective(item["objective"]))
            except InvalidParameterError as exc:
                why = f"claim {i}: {' '.join(str(exc).split())}"
        if why is not None:
            return RecheckResult(False, len(claims), 0, why)
    why = _unproved_lemma(claims, objectives)
    if why is not None:
        return RecheckResult(False, len(claims), 0, why)
    return replay_claims(claims, objectives, lambda o, c, b, item: _replay(o, c, b, statement=item, kernel=kernel))
