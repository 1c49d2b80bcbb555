"""What a proof of a constant says of the record that holds it (docs/theory.md §6): the status, and the record's
three fields of the value (issue 30, item 1).

A constant is ``certified`` where its rule holds on the certified bound, ``refuted`` where a point refuted it,
``uncertified`` otherwise. The record then shows the certified value, or the sampled one that stays beside it
(``refuted`` may drop it: H1's ``c`` once ``V1dot >= 0`` is confirmed at a point).
"""

from __future__ import annotations

from certify.core.results import Status

from .optimise import Outcome

__all__ = ["certified_or_sampled", "status_of"]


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
