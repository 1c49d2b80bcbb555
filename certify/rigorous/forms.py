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
- ``monotone``: ``centred``, then, for each output (and each end asked for), where ``g_i(X)`` has one sign
  the lower (upper) bound is taken on the face of ``X`` where ``x_i`` is smallest (largest) for that sign,
  the faces of all such ``i`` at once (a lower-dimensional box), evaluated again in the centred form with the parent
  box's branch choices.

Overestimation on a box of width ``w``: ``O(w)`` for ``natural``, ``O(w^2)`` for the centred forms where
the gradient enclosure is bounded (Krawczyk-Nickel). Every form contains the natural form's guarantee:
``f(x)`` lies in the result for every ``x`` of the box.
"""

from __future__ import annotations

import numpy as np

from controllers.arith.forward import Forward, ForwardNamespace, Replay, _padded
from controllers.arith.interval import Interval, interval_namespace
from controllers.arith.slopes import intersect

__all__ = ["FORMS", "enclose", "enclose_and_smear"]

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


def _natural(f, lo, hi) -> list[Interval]:
    return list(f([Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])], interval_namespace))


def _first_order(f, lo, hi, mode: str, replay: Replay | None = None, decouple: bool = False):
    """``(enclosures, outputs, namespace)``: the centred form of each output (the natural one for a constant
    output), the :class:`Forward` outputs themselves, and the namespace with the decisions it made."""
    xp = ForwardNamespace(mode, replay, decouple)
    outputs = list(f(xp.variables(lo, hi), xp))
    radius = xp.radius(lo, hi)
    enclosures = [g.centred(radius[: len(g.grad)]) if isinstance(g, Forward) else g for g in outputs]
    return enclosures, outputs, xp


def _smear(outputs, radius: Interval) -> list[np.ndarray | None]:
    """Per output, ``sup |g_i| w_i`` per box and component (shape ``(N, k + m)``: the box's sides, then the
    decoupled variables): how much the output can change along each, to first order (``None`` for a
    constant output)."""
    width = radius.hi - radius.lo
    out = []
    for g in outputs:
        if not isinstance(g, Forward):
            out.append(None)
            continue
        spread = np.zeros(width.shape)
        n = len(g.grad)
        w = width[:n]
        with np.errstate(invalid="ignore"):  # an unbounded gradient along a side of width 0 changes nothing
            spread[:n] = np.where(w > 0, np.maximum(np.abs(g.grad.lo), np.abs(g.grad.hi)) * w, 0.0)
        out.append(spread.T)
    return out


def _directions(wide, glo, ghi, upper):
    """One step of the monotonicity test on rows with gradient enclosures ``[glo, ghi]`` (per component, of
    positive width where ``wide``): ``(to_lo, to_hi)``, the components to move to their lower / upper end.
    Where ``grad_i`` has one sign the smallest value lies at the lower end if increasing, the upper if
    decreasing; the largest (rows with ``upper``) the reverse."""
    up = (glo >= 0) & wide
    down = (ghi <= 0) & wide & ~up  # a component the output does not depend on counts as increasing
    return np.where(upper[:, None], down, up), np.where(upper[:, None], up, down)


def _wanted(e: Interval, end: str | None, threshold) -> tuple[np.ndarray, np.ndarray]:
    """Rows whose lower / upper end the monotonicity test refines: none, or those with the end wanted and (with a
    ``threshold``) on the wrong side of it (a lower end below it, an upper end above it)."""
    n = len(e.lo)
    low = np.full(n, end in ("lo", "both"))
    high = np.full(n, end in ("hi", "both"))
    if threshold is not None:
        low &= e.lo < threshold
        high &= e.hi > threshold
    return low, high


def _face_tasks(enclosures, outputs, ends, thresholds, total: int):
    """``(output, upper?, rows, gradient lo, gradient hi)``, one row per face to evaluate."""
    tasks = []
    for j, g in enumerate(outputs):
        if not isinstance(g, Forward):
            continue
        grad = _padded(g.grad, total)
        for upper, rows in zip((False, True), _wanted(enclosures[j], ends[j], thresholds[j])):
            rows = np.flatnonzero(rows)
            if len(rows):
                tasks.append(
                    (np.full(len(rows), j), np.full(len(rows), upper), rows, grad.lo[:, rows].T, grad.hi[:, rows].T)
                )
    return tasks


def _monotone(f, lo, hi, ends, thresholds, decouple: bool):
    """The centred form, then one step of the monotonicity test on the ends wanted (:func:`enclose`), over the
    box's sides and its decoupled variables. Each face is evaluated with its box's decisions (branch choices,
    decoupled operations and their ranges), a decoupled variable held at the end the test chose; a face's lower
    (upper) bound bounds the box's minimum (maximum). (Repeating the test on the faces with their own
    gradients changed the r = 3 proofs by under 1%: not done.)"""
    enclosures, outputs, xp = _first_order(f, lo, hi, "derivative", decouple=decouple)
    radius, k = xp.radius(lo, hi), lo.shape[1]
    smear = _smear(outputs, radius)
    ends = ends if ends is not None else ["both"] * len(outputs)
    thresholds = thresholds if thresholds is not None else [None] * len(outputs)
    tasks = _face_tasks(enclosures, outputs, ends, thresholds=thresholds, total=len(radius))
    if not tasks:
        return enclosures, smear
    out, upper, rows, glo, ghi = (np.concatenate(x) for x in zip(*tasks))
    wide = (radius.hi > radius.lo).T[rows]
    to_lo, to_hi = _directions(wide, glo, ghi, upper)
    moved = (to_lo | to_hi).any(axis=1)
    out, upper, rows, to_lo, to_hi = out[moved], upper[moved], rows[moved], to_lo[moved], to_hi[moved]
    if not len(rows):
        return enclosures, smear
    flo = np.where(to_hi[:, :k], hi[rows], lo[rows])
    fhi = np.where(to_lo[:, :k], lo[rows], hi[rows])
    fixes = [np.zeros(len(rows), dtype=int) for _ in xp.decoupled]
    for d, (t, _) in enumerate(xp.extra):
        fixes[t] = np.where(to_lo[:, k + d], -1, np.where(to_hi[:, k + d], 1, fixes[t]))
    faces = _first_order(f, flo, fhi, "derivative", replay=Replay(xp.choices, rows, xp.decoupled, fixes))[0]
    result = []
    for j, e in enumerate(enclosures):
        low, high = (out == j) & ~upper, (out == j) & upper
        b_lo, b_hi = e.lo.copy(), e.hi.copy()
        b_lo[rows[low]] = np.maximum(b_lo[rows[low]], faces[j].lo[low])
        b_hi[rows[high]] = np.minimum(b_hi[rows[high]], faces[j].hi[high])
        result.append(intersect(e, Interval(b_lo, b_hi)))
    return result, smear


def enclose(f, lo, hi, *, form: str = "centred", ends=None, thresholds=None, decouple: bool = False) -> list[Interval]:
    """Enclosures of the outputs of ``f`` on the boxes ``[lo, hi]`` (shape ``(N, k)``) by ``form``.

    **Arguments:**

    - `f`: ``f(params, xp) -> sequence``, written over the array namespace ``xp`` (an objective's
      ``ratio(chart, params, xp)`` with its chart bound); it must make box-level choices only through
      ``xp.possibly_zero`` and ``xp.where``;
    - `lo`, `hi`: finite float arrays of shape ``(N, k)``, ``lo <= hi``;
    - `form`: one of :data:`FORMS` (module docstring);
    - `ends`: per output, the end the monotonicity test refines: ``"lo"``, ``"hi"``, ``"both"`` (the default
      for every output) or ``None`` (the centred form as it is); each face costs an evaluation, so a caller
      that uses one end of an output asks for that end only;
    - `thresholds`: per output ``None`` or a number: only a lower end below it, an upper end above it, is
      refined (``0`` when only signs matter; a minimisation's closing level when only a lower bound short
      of it needs improving);
    - `decouple`: first-order forms only: the output of a univariate operation whose derivative (slope)
      enclosure is unbounded on a box becomes a variable of its own there (:class:`ForwardNamespace`), so the
      gradient stays bounded and the monotonicity test can hold it at an end of its range.

    **Returns:** one :class:`Interval` of shape ``(N,)`` per output of ``f``.
    """
    return enclose_and_smear(f, lo, hi, form=form, ends=ends, thresholds=thresholds, decouple=decouple)[0]


def enclose_and_smear(f, lo, hi, *, form: str = "centred", ends=None, thresholds=None, decouple: bool = False):
    """:func:`enclose`, and per output the smear ``sup |g_i(X)| w_i`` of each side of each box and then of each
    decoupled variable (shape ``(N, k + m)``; ``None`` for the natural form or a constant output): the side
    along which a first-order form says the output varies most, which a branch-and-bound halves first."""
    lo, hi = _check(lo, hi, form)
    if form == "natural":
        enclosures = _natural(f, lo, hi)
        return enclosures, [None] * len(enclosures)
    if form == "monotone":
        return _monotone(f, lo, hi, ends=ends, thresholds=thresholds, decouple=decouple)
    enclosures, outputs, xp = _first_order(f, lo, hi, "derivative" if form == "centred" else form, decouple=decouple)
    return enclosures, _smear(outputs, xp.radius(lo, hi))
