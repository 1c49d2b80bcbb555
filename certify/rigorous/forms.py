"""Interval enclosures of a function on a batch of boxes: the natural form, first-order (centred) forms and
the monotonicity test, behind one entry point :func:`enclose` (docs/theory.md §6).

``f(params, xp)`` is a function written over an array namespace (as an objective's ``ratio``): it takes
one value per box parameter and returns a sequence of values. For boxes ``[lo, hi]`` (arrays of shape
``(N, k)``, centres ``c`` the midpoints) the forms are

- ``natural``: ``f`` on :class:`~controllers.arith.interval.Interval` boxes;
- ``centred``: the mean-value form ``f(c) + sum_i g_i(X) (X_i - c_i)`` with ``g(X)`` the
  forward-mode gradient enclosure (:class:`~controllers.arith.forward.ForwardNamespace`, derivative
  mode) and ``f(c)`` evaluated soundly at the degenerate box, intersected with the natural form;
- ``slope``: the same with interval slopes from the centre in place of ``g(X)`` (slope mode), which stay
  bounded on boxes that touch the singular sets of ``sig(x)^a``, ``a < 1``, while the centre does not;
- ``monotone``: ``centred``, then, for each output, where ``g_i(X)`` has one sign the lower (upper)
  bound is taken on the face of ``X`` where ``x_i`` is smallest (largest) for that sign, the faces of all
  such ``i`` at once (a lower-dimensional box), evaluated again in the centred form with the parent
  box's branch choices.

Overestimation on a box of width ``w``: ``O(w)`` for ``natural``, ``O(w^2)`` for the centred forms where
the gradient enclosure is bounded (Krawczyk-Nickel). Every form contains the natural form's guarantee:
``f(x)`` lies in the result for every ``x`` of the box.
"""

from __future__ import annotations

import numpy as np

from controllers.arith.forward import Forward, ForwardNamespace, midpoints
from controllers.arith.interval import Interval, interval_namespace
from controllers.arith.slopes import intersect

__all__ = ["FORMS", "enclose"]

FORMS = ("natural", "centred", "slope", "monotone")


def _check(lo, hi, form: str):
    if form not in FORMS:
        raise ValueError(f"`form` must be one of {', '.join(FORMS)}, got {form!r}.")
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if lo.ndim != 2 or lo.shape != hi.shape:
        raise ValueError(f"`lo` and `hi` must be arrays of one shape (N, k), got {lo.shape} and {hi.shape}.")
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (lo <= hi).all()):
        raise ValueError("`lo` and `hi` must be finite with `lo <= hi`.")
    return lo, hi


def _radius(lo: np.ndarray, hi: np.ndarray) -> Interval:
    """``X - c`` with outward rounding, shape ``(k, N)``."""
    mid = midpoints(lo, hi)
    return Interval(lo.T, hi.T) - Interval.point(mid.T)


def _natural(f, lo, hi) -> list[Interval]:
    return list(f([Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])], interval_namespace))


def _first_order(f, lo, hi, mode: str, replay=None):
    """``(enclosures, outputs, choices)``: the centred form of each output (the natural one for a constant
    output), the :class:`Forward` outputs themselves, and the box-level choices made."""
    xp = ForwardNamespace(mode, replay)
    outputs = list(f(xp.variables(lo, hi), xp))
    radius = _radius(lo, hi)
    enclosures = [g.centred(radius) if isinstance(g, Forward) else g for g in outputs]
    return enclosures, outputs, xp.choices


def _faces(lo, hi, glo, ghi, upper):
    """One step of the monotonicity test on boxes ``[lo, hi]`` (rows) with gradient enclosures
    ``[glo, ghi]`` (rows, per side): ``(moved, face_lo, face_hi)``. Where ``grad_i`` has one sign on a side
    of positive width, the smallest value lies where ``x_i = lo_i`` if increasing, ``hi_i`` if decreasing,
    the largest (rows with ``upper``) the reverse; ``moved``: the rows with at least one such side."""
    wide = hi > lo
    up = (glo >= 0) & wide
    down = (ghi <= 0) & wide & ~up  # a side the output does not depend on counts as increasing
    to_hi, to_lo = np.where(upper[:, None], up, down), np.where(upper[:, None], down, up)
    return (up | down).any(axis=1), np.where(to_hi, hi, lo), np.where(to_lo, lo, hi)


def _monotone(f, lo, hi, sign_only: bool) -> list[Interval]:
    """The centred form, then one step of the monotonicity test. Each face is evaluated with its box's
    branch choices; a face's lower (upper) bound bounds the box's minimum (maximum). (Repeating the test
    on the faces with their own gradients changed the r = 3 proofs by under 1%: not done.)"""
    enclosures, outputs, choices = _first_order(f, lo, hi, "derivative")
    tasks = []  # (output, upper?, rows, box lo, box hi, gradient lo, gradient hi), one row per face
    for j, g in enumerate(outputs):
        if isinstance(g, Forward):
            e = enclosures[j]
            rows = np.flatnonzero((e.lo <= 0) & (e.hi >= 0)) if sign_only else np.arange(len(lo))
            glo, ghi = g.grad.lo[:, rows].T, g.grad.hi[:, rows].T
            for upper in (False, True):
                tasks.append((np.full(len(rows), j), np.full(len(rows), upper), rows, lo[rows], hi[rows], glo, ghi))
    if not tasks:
        return enclosures
    out, upper, rows, blo, bhi, glo, ghi = (np.concatenate(x) for x in zip(*tasks))
    moved, flo, fhi = _faces(blo, bhi, glo, ghi, upper)
    out, upper, rows, flo, fhi = out[moved], upper[moved], rows[moved], flo[moved], fhi[moved]
    if not len(rows):
        return enclosures
    faces = _first_order(f, flo, fhi, "derivative", replay=(choices, rows))[0]
    result = []
    for j, e in enumerate(enclosures):
        low, high = (out == j) & ~upper, (out == j) & upper
        b_lo, b_hi = e.lo.copy(), e.hi.copy()
        b_lo[rows[low]] = np.maximum(b_lo[rows[low]], faces[j].lo[low])
        b_hi[rows[high]] = np.minimum(b_hi[rows[high]], faces[j].hi[high])
        result.append(intersect(e, Interval(b_lo, b_hi)))
    return result


def enclose(f, lo, hi, *, form: str = "centred", sign_only: bool = False) -> list[Interval]:
    """Enclosures of the outputs of ``f`` on the boxes ``[lo, hi]`` (shape ``(N, k)``) by ``form``.

    **Arguments:**

    - `f`: ``f(params, xp) -> sequence``, written over the array namespace ``xp`` (an objective's
      ``ratio(chart, params, xp)`` with its chart bound); it must make box-level choices only through
      ``xp.possibly_zero`` and ``xp.where``;
    - `lo`, `hi`: finite float arrays of shape ``(N, k)``, ``lo <= hi``;
    - `form`: one of :data:`FORMS` (module docstring);
    - `sign_only`: only the sign of each output is wanted, so the monotonicity test refines only the
      enclosures that contain 0 (the others are returned as the centred form gives them).

    **Returns:** one :class:`Interval` of shape ``(N,)`` per output of ``f``.
    """
    lo, hi = _check(lo, hi, form)
    if form == "natural":
        return _natural(f, lo, hi)
    if form == "monotone":
        return _monotone(f, lo, hi, sign_only)
    return _first_order(f, lo, hi, "derivative" if form == "centred" else form)[0]
