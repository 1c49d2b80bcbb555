"""Numbers, points and gains written for people: the one formatting every report text uses.

No ``np.float64(...)`` reprs, no ``-0``: a value is printed with ``digits`` significant
digits, zero of either sign as ``0``, a missing value as ``-``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

__all__ = ["number", "point", "gains", "yes_no"]


def number(value, digits: int = 6) -> str:
    """``value`` with ``digits`` significant digits; ``None`` and NaN as ``-``, zero as ``0``."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return yes_no(value)
    if isinstance(value, int):
        return str(value)
    try:
        x = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(x):
        return "-"
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def point(values: Iterable, digits: int = 6) -> str:
    """``(a, b, ...)`` with every coordinate through :func:`number`."""
    return "(" + ", ".join(number(v, digits) for v in values) + ")"


def gains(values: Iterable, digits: int = 4) -> str:
    """Controller gains ``(1, 1, 4, 8)``: short, since gains are chosen, not measured."""
    return point(values, digits)


def yes_no(value) -> str:
    """``yes``/``no`` for a truth value, ``-`` for ``None``."""
    return "-" if value is None else "yes" if value else "no"
