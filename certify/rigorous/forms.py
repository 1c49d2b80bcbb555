"""Interval enclosures of a function on a batch of boxes: the natural form, first-order (centred) forms and
the monotonicity test, behind one entry point :func:`enclose` (docs/theory.md §6).

``f(params, xp)`` is a function written over an array namespace (as the claims' ``enclose``): it takes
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

import functools
from dataclasses import dataclass

import numpy as np

from controllers.arith.forward import Forward, ForwardNamespace, midpoints
from controllers.arith.interval import Interval, interval_namespace
from controllers.arith.slopes import intersect

__all__ = ["FORMS", "enclose", "FormClaim"]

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


def _faces(lo, hi, grad: Interval):
    """The faces of the monotonicity test for one output: ``(rows, lower_lo, lower_hi, upper_lo, upper_hi)``
    for the boxes with at least one monotone side (``grad_i`` of one sign, side of positive width)."""
    wide = (hi > lo).T
    up = (grad.lo >= 0) & wide
    down = (grad.hi <= 0) & wide & ~up  # a side the output does not depend on counts as increasing
    rows = np.flatnonzero((up | down).any(axis=0))
    up, down = up[:, rows].T, down[:, rows].T
    blo, bhi = lo[rows], hi[rows]
    # Smallest value: x_i = lo_i where increasing, hi_i where decreasing; largest: the reverse.
    low = (np.where(down, bhi, blo), np.where(up, blo, bhi))
    high = (np.where(up, bhi, blo), np.where(down, blo, bhi))
    return rows, low, high


def _monotone(f, lo, hi) -> list[Interval]:
    enclosures, outputs, choices = _first_order(f, lo, hi, "derivative")
    parts, plan = [], []
    for j, g in enumerate(outputs):
        if not isinstance(g, Forward):
            continue
        rows, low, high = _faces(lo, hi, g.grad)
        if len(rows):
            plan.append((j, rows, len(parts)))
            parts.extend([low, high])
    if not plan:
        return enclosures
    face_lo = np.concatenate([p[0] for p in parts])
    face_hi = np.concatenate([p[1] for p in parts])
    parents = np.concatenate([rows for _, rows, _ in plan for _ in (0, 1)])
    faces, _, _ = _first_order(f, face_lo, face_hi, "derivative", replay=(choices, parents))
    starts = np.cumsum([0] + [len(p[0]) for p in parts])
    out = list(enclosures)
    for j, rows, k in plan:
        low = faces[j][starts[k] : starts[k + 1]]
        high = faces[j][starts[k + 1] : starts[k + 2]]
        lo_j, hi_j = out[j].lo.copy(), out[j].hi.copy()
        lo_j[rows] = np.maximum(lo_j[rows], low.lo)
        hi_j[rows] = np.minimum(hi_j[rows], high.hi)
        out[j] = intersect(out[j], Interval(lo_j, hi_j))
    return out


def enclose(f, lo, hi, *, form: str = "centred") -> list[Interval]:
    """Enclosures of the outputs of ``f`` on the boxes ``[lo, hi]`` (shape ``(N, k)``) by ``form``.

    **Arguments:**

    - `f`: ``f(params, xp) -> sequence``, written over the array namespace ``xp`` (the claims'
      ``enclose(chart, params, xp)`` with its chart bound); it must make box-level choices only through
      ``xp.possibly_zero`` and ``xp.where``;
    - `lo`, `hi`: finite float arrays of shape ``(N, k)``, ``lo <= hi``;
    - `form`: one of :data:`FORMS` (module docstring).

    **Returns:** one :class:`Interval` of shape ``(N,)`` per output of ``f``.
    """
    lo, hi = _check(lo, hi, form)
    if form == "natural":
        return _natural(f, lo, hi)
    if form == "monotone":
        return _monotone(f, lo, hi)
    return _first_order(f, lo, hi, "derivative" if form == "centred" else form)[0]


@dataclass(frozen=True)
class FormClaim:
    """A claim of :mod:`certify.rigorous.claims` whose :meth:`enclose` uses ``form``: what
    :func:`certify.rigorous.branch_and_bound.prove` needs (``name``, ``strict``, ``charts``, ``enclose``)."""

    claim: object
    form: str = "centred"

    def __post_init__(self):
        if self.form not in FORMS:
            raise ValueError(f"`form` must be one of {', '.join(FORMS)}, got {self.form!r}.")

    @property
    def name(self) -> str:
        return self.claim.name

    @property
    def strict(self):
        return self.claim.strict

    def charts(self):
        return self.claim.charts()

    def enclose(self, chart, params):
        if not params:  # a chart without parameters (r = 1): one point, the natural form is exact
            return self.claim.enclose(chart, params)
        lo = np.stack([p.lo for p in params], axis=1)
        hi = np.stack([p.hi for p in params], axis=1)
        return enclose(functools.partial(self.claim.enclose, chart), lo, hi, form=self.form)
