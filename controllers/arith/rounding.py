"""Directed one-float steps, the only rounding of the interval arithmetic (:mod:`controllers.arith.interval`,
:mod:`controllers.arith.powers`).

:func:`next_up` and :func:`next_down` are ``np.nextafter(x, +inf)`` and ``np.nextafter(x, -inf)``, bit for bit
on every non-NaN float64 (signed zeros, subnormals, ``+-max float`` and ``+-inf`` included), at a sixth of
numpy's cost: on the IEEE 754 binary64 encoding, viewed as a sign-magnitude integer, the next float towards
``+inf`` is one integer up for ``x >= +0`` and one integer down for ``x < 0`` (a smaller magnitude). The two
ends that leave the encoding's order are mapped first: ``-0.0`` becomes ``+0.0`` (its successor is the least
positive subnormal, as from ``+0.0``) and ``+inf`` becomes the largest float (whose successor is ``+inf``, as
``+inf``'s own). A NaN stays a NaN (the interval constructors reject it). ``next_down(x) = -next_up(-x)``.
Arrays of fewer than 512 elements go to ``np.nextafter`` itself, whose one call costs less there (and which,
stepping from ``+-max float`` to ``+-inf``, sets numpy's overflow flag: callers silence it as before).
"""

from __future__ import annotations

import numpy as np

__all__ = ["next_down", "next_up", "round_out"]

_MAX = np.finfo(np.float64).max
_SMALL = 512  # below this many elements numpy's nextafter (one call) is cheaper than the five of the encoding


def next_up(x) -> np.ndarray:
    """The least float above each element of ``x`` (``+inf`` stays ``+inf``): a fresh float64 array (a numpy
    float for a 0-d ``x``, as numpy returns)."""
    if np.size(x) < _SMALL:
        return np.nextafter(x, np.inf)
    y = np.minimum(x, _MAX, out=np.empty(np.shape(x)))
    y += 0.0  # -0.0 + 0.0 = +0.0 in round-to-nearest; every other float is unchanged
    bits = y.view(np.int64)
    step = bits >> 63  # -1 where the sign bit is set, else 0
    step |= 1  # -1 for x < 0, +1 for x >= +0
    bits += step
    return y


def next_down(x) -> np.ndarray:
    """The greatest float below each element of ``x`` (``-inf`` stays ``-inf``), as :func:`next_up`."""
    if np.size(x) < _SMALL:
        return np.nextafter(x, -np.inf)
    y = next_up(np.negative(x))
    np.negative(y, out=y)
    return y


def round_out(lo, hi, exact_lo=False, exact_hi=False) -> tuple[np.ndarray, np.ndarray]:
    """Move ``lo`` one float towards ``-inf`` and ``hi`` one towards ``+inf``, except where the
    bound is known to be exact (``exact_lo``/``exact_hi`` masks, or ``False``: nowhere)."""
    if np.size(lo) < _SMALL:  # numpy's nextafter and where: fewest calls
        down, up = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
        if exact_lo is not False:
            down = np.where(exact_lo, lo, down)
        if exact_hi is not False:
            up = np.where(exact_hi, hi, up)
        return down, up
    down, up = next_down(lo), next_up(hi)
    if exact_lo is not False:
        np.copyto(down, lo, where=exact_lo)
    if exact_hi is not False:
        np.copyto(up, hi, where=exact_hi)
    return down, up
