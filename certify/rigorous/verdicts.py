"""What a proof of a constant says of the record that holds it (docs/theory.md §6): the status, and the record's
three fields of the value (issue 30, item 1).

A constant is ``certified`` where its rule holds on the certified bound, ``refuted`` where a point refuted it,
``uncertified`` otherwise; the rule is the specification's (its threshold and strictness:
:meth:`~certify.theorems.specification.Specification.holds`), read on the minimised ``f`` by :func:`rule_claim` and
:func:`rule_holds`. The record then shows the certified value, or the sampled one that stays beside it
(``refuted`` may drop it: H1's ``c`` once ``V1dot >= 0`` is confirmed at a point).
"""

from __future__ import annotations

from certify.core.results import Status
from certify.theorems.specification import Sense, Specification

from .optimise import Outcome, SignClaim

__all__ = ["certified_or_sampled", "rule_claim", "rule_holds", "status_of"]


def rule_claim(spec: Specification, stop: bool = False) -> SignClaim:
    """``spec``'s rule as a claim on the minimised ``f`` (``-f`` for a maximum): a minimum's ``f > t`` is
    ``min f > t``, a maximum's ``f <= t`` is ``min (-f) >= -t``; ``stop``: its sign alone is wanted."""
    t = spec.threshold
    return SignClaim(t if spec.sense is Sense.MIN else 0.0 - t, strict=spec.strict, stop=stop)


def rule_holds(spec: Specification, lower: float) -> bool:
    """Whether ``spec``'s rule holds at its certified bound, from ``lower``, the certified lower bound of the
    minimised ``f`` (the bound of ``f`` itself is ``lower`` for a minimum, ``-lower`` for a maximum)."""
    return bool(spec.holds(lower if spec.sense is Sense.MIN else -lower))


def status_of(holds: bool, outcome: Outcome) -> Status:
    """``certified`` if ``holds``, else ``refuted`` where the search found a refuting point, else ``uncertified``."""
    if holds:
        return Status.CERTIFIED
    return Status.REFUTED if outcome is Outcome.REFUTED else Status.UNCERTIFIED


def certified_or_sampled(record, key: str, bound, status: Status, *, drop_refuted: bool = False) -> dict:
    """The fields ``{key}_sampled`` (the record's sampled value), ``{key}_certified`` (``bound`` if certified) and
    ``key`` (the certified value, else the sampled one, or ``None`` when refuted with ``drop_refuted``) of
    ``record``, for :func:`dataclasses.replace`."""
    ok = status is Status.CERTIFIED
    sampled = getattr(record, key)
    shown = bound if ok else (None if drop_refuted and status is Status.REFUTED else sampled)
    return {f"{key}_sampled": sampled, f"{key}_certified": bound if ok else None, key: shown}
