"""What an objective read back from a file (a certificate, a checkpoint) may hold: every field that enters a
bound, checked before the objective is rebuilt (docs/theory.md §6.9).

:func:`check_objective_spec` refuses, in one line naming the field, an unknown field or constant, a number that
is not a finite real, a sign that would make :func:`certify.rigorous.bounding.lower_bound` unsound (it assumes
``den >= 0`` pointwise: ``unit > 0`` for Theorem 3's ``1/lambda0``, ``c > 0`` for ``A_c``), ``kP < 1`` or
``kI <= 0``, a field the constant does not use set to anything but its default, and a lemma the constant may not
carry (:data:`LEMMAS`: the positivity of ``V`` proves the floor and uses none; H1's ``c`` uses the floor only).
The controller's gains and order are checked by the controllers, a synthesised ``V`` by
:meth:`controllers.synthesised.Synthesised.from_spec` (homogeneous of Hong's degree, C^1).
"""

from __future__ import annotations

import math

from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.specification import Sphere
from controllers.validation import InvalidParameterError

__all__ = ["CONSTANTS", "LEMMAS", "PROVED_BY", "check_objective_spec"]

# The constants by their names, and the parameters each uses (certify.theorems.constants).
CONSTANTS = tuple(k.value for k in SPECIFICATIONS)
_ON_R_R = tuple(k.value for k, s in SPECIFICATIONS.items() if s.sphere is Sphere.STATE)
_USES = {k.value: s.uses for k, s in SPECIFICATIONS.items()}

# Which objective's claim proves each lemma field (docs/theory.md §6.7, §6.8).
PROVED_BY = {"floor": "V", "c": "c"}

# The lemmas each constant may use. The order floor < c is acyclic: the floor's proof (V) uses no lemma, c's
# proof uses only the floor, so no lemma is ever proved by a claim that rests on it.
LEMMAS = {k.value: s.lemmas for k, s in SPECIFICATIONS.items()}

_FIELDS = {"constant", "controller", "order", "gains", "A", "decay", "rho", "unit", "floor", "c", "kP", "kI"}
_DEFAULTS = dict(A=None, decay=0.0, rho=0.0, unit=1.0, floor=0.0, c=0.0)


def _number(name: str, value, *, low: float, strict: bool, high: float | None = None) -> float:
    """A finite real ``>= low`` (``> low`` if ``strict``) and ``< high``, else an error naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidParameterError(f"`{name}` must be a finite number, got {value!r}")
    value = float(value)
    if (value <= low if strict else value < low) or (high is not None and not value < high):
        side = f"> {low:g}" if strict else f">= {low:g}"
        raise InvalidParameterError(
            f"`{name}` must be {side}{'' if high is None else f' and < {high:g}'}, got {value!r}"
        )
    return value


def check_objective_spec(data) -> str:
    """The constant (its name) of an objective's plain data, once every field has been checked (module docstring)."""
    if not isinstance(data, dict):
        raise InvalidParameterError(f"`objective` must be an object, got {type(data).__name__}")
    unknown = sorted(set(data) - _FIELDS - {"lyapunov"})
    if unknown:
        raise InvalidParameterError(f"`objective` has unknown fields: {', '.join(unknown)}")
    missing = sorted({"constant", "controller", "order", "gains"} - set(data))
    if missing:
        raise InvalidParameterError(f"`objective` lacks the fields: {', '.join(missing)}")
    constant = data["constant"]
    if not isinstance(constant, str) or constant not in CONSTANTS:
        raise InvalidParameterError(f"`constant` must be one of {', '.join(CONSTANTS)}, got {constant!r}")
    order = data["order"]
    if isinstance(order, bool) or not isinstance(order, int) or order < 1:
        raise InvalidParameterError(f"`order` must be an integer >= 1, got {order!r}")
    gains = data["gains"]
    if not isinstance(gains, list) or len(gains) != order:
        raise InvalidParameterError(f"`gains` must be a list of `order` = {order} numbers, got {gains!r}")
    for i, g in enumerate(gains):
        _number(f"gains[{i}]", g, low=0.0, strict=True)
    on_extended = constant not in _ON_R_R
    for name in ("kP", "kI"):
        if (name in data) != on_extended:
            need = "needs" if on_extended else "has no use for"
            raise InvalidParameterError(f"`{name}`: the constant {constant} {need} it")
    if on_extended:
        _number("kP", data["kP"], low=1.0, strict=False)
        _number("kI", data["kI"], low=0.0, strict=True)
    used = set(LEMMAS[constant])
    uses = _USES[constant]
    if "A" in uses:
        used.add("A")
        _number("A", data.get("A"), low=0.0, strict=True)
    if "decay" in uses:
        used.add("decay")
        _number("decay", data.get("decay", 0.0), low=0.0, strict=False)
    if "rho" in uses:
        used.add("rho")
        _number("rho", data.get("rho", 0.0), low=0.0, strict=False, high=1.0)
    if "unit" in uses:
        used.add("unit")  # the denominator unit |d_xi W| must be >= 0 (lower_bound)
        _number("unit", data.get("unit"), low=0.0, strict=True)
    for name in ("floor", "c"):
        if name in used:
            _number(name, data.get(name, 0.0), low=0.0, strict=name in uses)  # A_c divides by its c
    for name, default in _DEFAULTS.items():
        if name not in used and data.get(name, default) != default:
            value = data.get(name)
            if PROVED_BY.get(name) == constant:
                why = f"the claim on {constant} is the proof of that lemma, so it must not rest on it"
            elif name in PROVED_BY:
                why = f"the constant {constant} may not use that lemma (the lemma order, docs/theory.md §6.9)"
            else:
                why = f"the constant {constant} does not use it"
            raise InvalidParameterError(f"`{name}` = {value!r}: {why}")
    if data.get("floor", 0.0) > 0 and "lyapunov" not in data:
        raise InvalidParameterError("`floor`: only a synthesised V has a floor (Hong's V1 is positive by construction)")
    return constant
