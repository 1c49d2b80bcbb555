"""Re-checkable certificates: each certified statement with the leaves that prove it, and an independent re-check.

A certificate holds, for each statement ``f >= bound`` (``> bound`` if strict) of the rigorous stage, the
objective that defines ``f`` (:class:`~certify.rigorous.objectives.ConstantObjective`: the constant, the
controller and its Lyapunov function, gains, ``A``, ``d'``, ``rho``, its lemmas) and, per chart, the leaves of
the refinement as their midpoint-bisection tree (:mod:`.trees`). :func:`recheck` does not search and trusts no
number it reads (docs/theory.md §6.9): it checks every field (:mod:`.specs`, a synthesised ``V`` homogeneous of
Hong's degree), that every lemma is proved by another claim of the certificate in an acyclic order
(:func:`_unproved_lemma`), rebuilds each chart's leaves from their tree (a tiling of the chart by construction,
whatever rule chose the sides), checks that the denominator of ``f`` is ``>= 0`` on every leaf, and re-evaluates
on every leaf the same enclosure of ``f``. A bad field, an unproved lemma, a tree that is not one of the chart,
or a leaf whose lower bound does not prove the statement, rejects the certificate.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

import numpy as np

from controllers.validation import InvalidParameterError

from ..core.formats import format_of
from .bounding import COMPILED_FORMS, check_kernel
from .charts import box_params
from .forms import FORMS
from .objectives import Constant, ConstantObjective
from .optimise import bounds
from .reference import reference_leaves
from .specs import PROVED_BY
from .trees import decode, encode

__all__ = ["CERTIFICATE_FORMAT", "RecheckResult", "certificate_data", "format_refusal", "recheck", "replay_claims"]

# Changelog of the certificate's format (its number: certify.core.formats):
#   4: one chart of each mirror pair for a mirror-symmetric controller (docs/theory.md §6.6);
#   5: boxes in power charts' parameters (§6.5), the flow margins of Theorem 3 and
#      Proposition 1 in place of their ratios delta0, delta0' (§4, §5);
#   6: power charts for beta < 1 too, objectives with a floor of V (§6.7);
#   7: error coordinates (§6.5), objectives with H1's c as a cap of V1dot (§6.8);
#   8: each chart's leaves as their bisection tree (.trees), about a byte per node
CERTIFICATE_FORMAT = format_of("certificate")
_BATCH = 8192


def certificate_data(evidence) -> dict:
    """The certificate of the certified statements among the evidence (their minimisations kept every leaf).

    Each statement is the one the numpy reference proves on the leaves (docs/theory.md §6.11): the leaves of a
    proof by the compiled kernels, whose enclosures may differ from the reference's, are refined by the reference
    where it does not prove the statement on them (:func:`~certify.rigorous.reference.reference_leaves`), and a
    certified value is stated as the reference's smallest bound when that is lower (a sign claim must hold there),
    so that :func:`recheck` confirms the certificate."""
    claims = []
    for item in evidence:
        if not item.minimum.leaves:
            raise InvalidParameterError("the proof kept no boxes: run it with `keep_boxes=True`.")
        bound = item.bound
        leaves, reference = reference_leaves(item)
        if not (reference > bound if item.strict else reference >= bound):
            if not item.value or not np.isfinite(reference):
                raise InvalidParameterError(
                    f"{item.objective.name}: the numpy reference does not prove the claim on the compiled proof's "
                    f"leaves, refined (bound {reference:.17g} against {bound:.17g}): prove it with the numpy kernel."
                )
            bound = reference
        by_label = {c.label: c for c in item.objective.charts()}
        charts = [encode(by_label[label], lo, hi) for label, (lo, hi) in leaves.items()]
        claims.append(
            dict(objective=item.objective.spec(), form=item.form, bound=bound, strict=item.strict, charts=charts)
        )
    return dict(format=CERTIFICATE_FORMAT, claims=claims)


@dataclass(frozen=True)
class RecheckResult:
    confirmed: bool
    claims: int
    boxes: int
    message: str


def _unproved(objective: ConstantObjective, chart, boxes: tuple, *, statement: dict, kernel: str):
    """Where the lower bound of ``f`` on the leaves, by the statement's enclosure form evaluated by ``kernel``,
    does not prove the statement."""
    low = bounds(objective, chart, boxes[0], hi=boxes[1], form=statement["form"], kernel=kernel)
    return ~(low > statement["bound"]) if statement["strict"] else ~(low >= statement["bound"])


def _replay(
    objective: ConstantObjective,
    chart,
    lo: np.ndarray,
    hi: np.ndarray,
    *,
    statement: dict,
    kernel: str,
    referred: list[int],
) -> str | None:
    """``None`` when the denominator of ``f`` is ``>= 0`` on each leaf of ``chart`` (what the lower bound of
    ``num / den`` assumes, :func:`~certify.rigorous.bounding.lower_bound`: proved here by its natural enclosure in
    the numpy reference, not trusted) and each one's lower bound of ``f``, by the statement's enclosure form
    evaluated by ``kernel``, proves the statement. The statement is what the reference proves
    (:func:`certificate_data`): a leaf the compiled kernels leave open (their powers round apart from the
    reference's, docs/theory.md §6.11) is evaluated again by the reference, and counted in ``referred``."""
    bound, strict, form = statement["bound"], statement["strict"], statement["form"]
    if kernel == "compiled" and form not in COMPILED_FORMS:
        return f"the {form} form has no compiled kernel: recheck with the numpy kernel"
    bad = negative = 0
    for k in range(0, len(lo), _BATCH):
        a, b = lo[k : k + _BATCH], hi[k : k + _BATCH]
        _, den = objective.ratio(chart, box_params(a, b))
        if den is not None:
            negative += int(np.sum(~(den.lo >= 0)))
        open_ = np.flatnonzero(_unproved(objective, chart, (a, b), statement=statement, kernel=kernel))
        if kernel == "compiled" and len(open_):
            referred.append(len(open_))
            open_ = open_[_unproved(objective, chart, (a[open_], b[open_]), statement=statement, kernel="numpy")]
        bad += len(open_)
    if negative:
        return f"{negative} boxes where the denominator of {objective.name} may be negative"
    what = f"f {'>' if strict else '>='} `bound` = {bound!r}"
    return f"{bad} boxes whose enclosure does not prove the statement {what}" if bad else None


def _claim_fields(i: int, item) -> str | None:
    """``None`` when claim ``i`` has exactly the fields of :func:`certificate_data`, each of its kind; else why
    not, naming the field."""
    if not isinstance(item, dict):
        return f"claim {i}: must be an object, got {type(item).__name__}"
    fields = {"objective", "form", "bound", "strict", "charts"}
    if set(item) != fields:
        odd = sorted(set(item) ^ fields)
        return f"claim {i}: fields {', '.join(odd)} missing or unknown (a claim has {', '.join(sorted(fields))})"
    bound = item["bound"]
    if isinstance(bound, bool) or not isinstance(bound, (int, float)) or not np.isfinite(bound):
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


def _check(data, kernel: str) -> RecheckResult:
    if not isinstance(data, dict) or data.get("format") != CERTIFICATE_FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        return RecheckResult(False, 0, 0, format_refusal(found))
    if set(data) - {"generator", "format", "claims"} or not isinstance(data.get("claims"), list):
        odd = ", ".join(sorted(set(data) - {"generator", "format", "claims"})) or "claims"
        return RecheckResult(False, 0, 0, f"a certificate holds `format` and a list `claims`; unknown or bad: {odd}")
    claims, objectives = data["claims"], []
    for i, item in enumerate(claims):
        why = _claim_fields(i, item)
        if why is None:
            try:
                objectives.append(ConstantObjective.from_spec(item["objective"]))
            except InvalidParameterError as exc:
                name = item["objective"].get("constant") if isinstance(item["objective"], dict) else None
                why = f"claim {i} ({name}): {' '.join(str(exc).split())}"
        if why is not None:
            return RecheckResult(False, len(claims), 0, why)
    why = _unproved_lemma(claims, objectives)
    if why is not None:
        return RecheckResult(False, len(claims), 0, why)
    referred = []
    outcome = replay_claims(
        claims, objectives, lambda o, c, b, item: _replay(o, c, *b, statement=item, kernel=kernel, referred=referred)
    )
    if outcome.confirmed and referred:
        message = f"{outcome.message} ({sum(referred)} boxes the compiled kernels left open, by the numpy reference)"
        return replace(outcome, message=message)
    return outcome


def replay_claims(claims: list, objectives: list, replay) -> RecheckResult:
    """Every claim's stored leaves re-evaluated, chart by chart: the charts stored must be the objective's, and
    ``replay(objective, chart, (lo, hi), claim)`` says why a chart's leaves fail their statement (``None``: they
    prove it)."""
    total = 0
    for i, (item, objective) in enumerate(zip(claims, objectives)):
        charts = {c.label: c for c in objective.charts()}
        stored = {c["chart"]: c for c in item["charts"]}
        if len(stored) != len(item["charts"]) or set(stored) != set(charts):
            return RecheckResult(False, len(claims), total, f"claim {i} ({objective.name}): charts missing or unknown")
        for label, chart in charts.items():
            boxes = decode(chart, stored[label])
            why = boxes if isinstance(boxes, str) else replay(objective, chart, boxes, item)
            total += 0 if isinstance(boxes, str) else len(boxes[0])
            if why is not None:
                return RecheckResult(False, len(claims), total, f"claim {i} ({objective.name}) on {label}: {why}")
    return RecheckResult(True, len(claims), total, "every stored box proves its statement")


def format_refusal(found) -> str:
    """Why a certificate of format ``found`` is not read (this version reads :data:`CERTIFICATE_FORMAT` only)."""
    if isinstance(found, int) and not isinstance(found, bool) and 1 <= found < CERTIFICATE_FORMAT:
        return (
            f"certificate format {found} is older than this version's {CERTIFICATE_FORMAT} and is not read (its "
            "boxes are in other charts or lack lemmas); write it again with `certify check --certificate`"
        )
    return f"unknown certificate format {found!r} (this version reads format {CERTIFICATE_FORMAT})"


def _unproved_lemma(claims: list, objectives: list[ConstantObjective]) -> str | None:
    """``None`` when every claim's lemmas (:mod:`certify.rigorous.objectives`) are proved by other claims of the
    same certificate, for the same controller and Lyapunov function: its floor of ``V`` by a claim ``V >= bound``,
    its ``c`` by a claim ``-V1dot / V1^(1/2) >= bound``, each with ``bound`` at least the lemma's value, and, for a
    synthesised ``V``, ``V > 0`` by a claim ``V >= bound > 0`` (``V1 = V^lam / lam`` and H1's ratio mean what they
    say only where ``V > 0``); else which claim's lemma is not. :data:`~.specs.LEMMAS` keeps the order acyclic:
    the claim on ``V`` uses no lemma, the claim on ``c`` only the floor, so no claim proves its own lemma."""

    def controller(spec):
        return {k: spec.get(k) for k in ("controller", "order", "gains", "lyapunov")}

    def proved(constant: str, spec, value: float, strict: bool) -> bool:
        return any(
            o.constant.value == constant
            and o is not obj
            and controller(c["objective"]) == controller(spec)
            and (c["bound"] > value or (c["bound"] >= value and (c["strict"] or not strict)))
            for c, o in zip(claims, objectives)
        )

    for i, (item, obj) in enumerate(zip(claims, objectives)):
        spec = item["objective"]
        for field, constant in PROVED_BY.items():
            value = float(spec.get(field, 0.0))
            if value > 0 and not proved(constant, spec, value, strict=False):
                what = "floor V >=" if field == "floor" else "c: V1dot <= -c V1^(1/2) with c ="
                return f"claim {i} ({obj.name}): its {what} {value:g} is not proved in the certificate"
        if "lyapunov" in spec and obj.constant is not Constant.POSITIVITY and not proved("V", spec, 0.0, strict=True):
            return (
                f"claim {i} ({obj.name}): its synthesised V is not proved positive (no claim V > 0) in the certificate"
            )
    return None


def recheck(path, kernel: str = "numpy") -> RecheckResult:
    """Check the certificate at ``path``: every field validated, the lemma order, the tiling, every stored box
    re-evaluated (module docstring) with ``kernel``: by default the numpy reference namespaces, an implementation
    of the arithmetic independent of the compiled kernels that may have proved it (docs/theory.md §6.11);
    ``compiled`` for speed."""
    check_kernel(kernel, "natural")
    try:
        with open(path) as f:
            data = json.loads(f.read())
    except (OSError, ValueError) as exc:
        return RecheckResult(False, 0, 0, f"unreadable certificate: {exc}")
    return _check(data, kernel)
