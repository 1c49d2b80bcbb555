"""Input checks shared by the controllers, the plants and the CLI.

Every failure raises :class:`InvalidParameterError` (a ``ValueError``) whose
message names the offending argument in backticks.
"""

from __future__ import annotations

import math
import numbers

__all__ = ["InvalidParameterError", "check_order", "check_gains", "check_positive", "check_nonnegative"]


class InvalidParameterError(ValueError):
    """A parameter of a controller, plant or run is out of its domain."""


def check_order(r) -> int:
    if isinstance(r, bool) or not isinstance(r, numbers.Integral):
        raise InvalidParameterError(f"`r` must be an integer >= 1, got {r!r}.")
    if r < 1:
        raise InvalidParameterError(f"`r` must be an integer >= 1, got {r}.")
    return int(r)


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"`{name}` must be a real number, got {value!r}.")
    value = float(value)
    if math.isnan(value):
        raise InvalidParameterError(f"`{name}` must not be NaN.")
    return value


def check_positive(name: str, value) -> float:
    value = _real(name, value)
    if not (value > 0 and math.isfinite(value)):
        raise InvalidParameterError(f"`{name}` must be a positive finite number, got {value}.")
    return value


def check_nonnegative(name: str, value) -> float:
    value = _real(name, value)
    if not (value >= 0 and math.isfinite(value)):
        raise InvalidParameterError(f"`{name}` must be a nonnegative finite number, got {value}.")
    return value


def check_gains(gains, r: int) -> tuple[float, ...]:
    """The gains ``l_1..l_r``: exactly ``r`` positive finite numbers."""
    try:
        gains = tuple(gains)
    except TypeError:
        raise InvalidParameterError(f"`gains` must be a sequence of {r} numbers, got {gains!r}.") from None
    if len(gains) != r:
        raise InvalidParameterError(f"`gains` must have r = {r} entries, got {len(gains)}.")
    return tuple(check_positive(f"gains[{i}]", g) for i, g in enumerate(gains))
