"""The decay fraction in words: for which ``d' = f d`` Theorem 3 and Proposition 1 hold on the samples, and
where ``lambda0`` is smallest (the ``decay_sweep`` of a check, docs/theory.md §5.1)."""

from __future__ import annotations

from .text import number

__all__ = ["decay_lines"]


def _range(span) -> str:
    if span is None:
        return "for no d' in (0, d)"
    low, high = span
    return f"for {number(low, 4)} d < d' < {number(high, 4)} d"


def decay_lines(check: dict) -> list[str]:
    """One sentence per theorem of the check's sweep over ``d'`` (empty without a sweep)."""
    sweep = check.get("decay_sweep")
    if not sweep:
        return []
    used = check["input"].get("decay_fraction")
    out = [
        f"Over the decay d' = f d (sampled; this check's constants are at d' = {number(used)} d, and a refutation "
        "there says nothing about another d'):"
    ]
    for key, name in (("prop1", "Proposition 1"), ("theorem3", "Theorem 3")):
        ts = sweep[key]
        text = f"{name} holds {_range(ts['holds_for'])}"
        if ts.get("best_fraction") is not None:
            i = sweep["fractions"].index(ts["best_fraction"])
            best = number(ts["best_fraction"])
            text += (
                f"; lambda0 is smallest at the grid's d' = {best} d: {number(ts['lambda0'][i], 4)} (it grows with d')"
            )
        elif ts.get("reason"):
            text += f" ({ts['reason']})"
        out.append(text + ".")
    out.append(
        f"Condition (R) needs d' > {number(sweep['reset_from'], 4)} d; Theorem 3's flow condition (F) needs "
        f"d' < {number(sweep['flow_to'], 4)} d."
    )
    return out
