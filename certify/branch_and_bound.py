"""Interval branch-and-bound over the faces of the homogeneous unit sphere (THEORY 0, 6, 7).

A :class:`Claim` is a list of inequalities ``g_k(x) <= 0`` (or ``< 0``) between
homogeneous functions of one degree, so proving them on the sphere proves them
everywhere. The sphere is covered by *charts*, each a box of parameters:

- the sphere of ``R^r``: its ``2r`` faces, parameters the ``r - 1`` free coordinates;
- the sphere of ``R^{r+1}``: the ``2r`` ``z`` faces (free coordinates of ``zhat``
  and ``xi in [-1, 1]``), and the two ``xi`` faces in homogeneous polar
  coordinates, one chart per face of ``zhat`` (free coordinates and
  ``e in [0, 1]``), which keeps the enclosures tight down to ``z = 0``.

For a switching controller a last parameter ``s in [-1, 1]`` stands for
``sign(z_r - v_{r-1})`` wherever a box meets the switching surface (THEORY 7:
one shared Filippov parameter for all occurrences).

Boxes are processed in vectorised batches; a box is dropped once every
inequality is certain on it, and otherwise bisected along its widest side. A
point whose own (degenerate-box) enclosure violates an inequality is a
counterexample proved in interval arithmetic.
"""

from __future__ import annotations

import enum
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from .interval import Interval, certainly_negative, certainly_nonpositive, certainly_positive

__all__ = ["Chart", "sphere_charts", "extended_charts", "Outcome", "ProofResult", "prove"]


@dataclass(frozen=True)
class Chart:
    """A box of parameters covering part of a sphere.

    ``axis``, ``side``: the face of ``zhat`` (sphere of ``R^r``). ``kind``: ``"z"`` (sphere of ``R^r``
    alone), ``"zface"`` (``zhat`` and ``xi``) or ``"polar"`` (``zhat``, ``e``, ``xi = side_xi``).
    """

    r: int
    axis: int
    side: int
    kind: str
    side_xi: int = 0
    switching: bool = False

    @property
    def lo(self) -> np.ndarray:
        extra = {"z": [], "zface": [-1.0], "polar": [0.0]}[self.kind]
        return np.array([-1.0] * (self.r - 1) + extra + ([-1.0] if self.switching else []))

    @property
    def hi(self) -> np.ndarray:
        extra = {"z": [], "zface": [1.0], "polar": [1.0]}[self.kind]
        return np.array([1.0] * (self.r - 1) + extra + ([1.0] if self.switching else []))

    @property
    def label(self) -> str:
        face = f"zhat{self.axis + 1}={'+' if self.side > 0 else '-'}1"
        if self.kind == "polar":
            return f"xi={'+' if self.side_xi > 0 else '-'}1 (polar, {face})"
        return face if self.kind == "z" else f"{face}, |xi|<=1"

    def split(self, params):
        """``(zhat components, extra, s)`` from parameter components (Intervals or floats)."""
        free = list(params[: self.r - 1])
        zhat = free[: self.axis] + [float(self.side)] + free[self.axis:]
        k = self.r - 1
        extra = params[k] if self.kind != "z" else None
        s = params[-1] if self.switching else None
        return zhat, extra, s

    def point(self, params: np.ndarray) -> np.ndarray:
        """The point of ``R^r`` or ``R^{r+1}`` at float parameters (one row)."""
        zhat, extra, _ = self.split(list(params))
        zhat = np.array(zhat, dtype=float)
        if self.kind == "z":
            return zhat
        if self.kind == "zface":
            return np.append(zhat, extra)
        e = float(extra)
        return np.append(zhat * e ** np.arange(self.r + 1, 1, -1, dtype=float), float(self.side_xi))


def sphere_charts(r: int, switching: bool) -> list[Chart]:
    return [Chart(r, axis, side, "z", switching=switching) for axis in range(r) for side in (1, -1)]


def extended_charts(r: int, switching: bool) -> list[Chart]:
    faces = [(axis, side) for axis in range(r) for side in (1, -1)]
    charts = [Chart(r, a, s, "zface", switching=switching) for a, s in faces]
    charts += [Chart(r, a, s, "polar", side_xi=sx, switching=switching) for sx in (1, -1) for a, s in faces]
    return charts


class Outcome(str, enum.Enum):
    CERTIFIED = "certified"
    REFUTED = "refuted"
    UNCERTIFIED = "uncertified"


@dataclass(frozen=True)
class ProofResult:
    """How a claim ended on all charts: certified, refuted (with a point) or uncertified (budget spent)."""

    claim: str
    outcome: Outcome
    boxes: int
    seconds: float
    counterexample: tuple | None = None
    chart: str | None = None
    violation: float | None = None  # lower end of the largest violated enclosure at the point (> 0)
    undecided: int = 0
    worst_enclosure: float | None = None  # largest upper bound among undecided boxes
    final_boxes: tuple = ()  # per chart: (label, lo array, hi array) of the proved boxes, if kept


def _certain(values, strict):
    ok = None
    for g, st in zip(values, strict):
        c = certainly_negative(g) if st else certainly_nonpositive(g)
        ok = c if ok is None else ok & c
    return ok


def _refuting(values, strict):
    bad = None
    for g, st in zip(values, strict):
        c = (g.lo >= 0) if st else certainly_positive(g)
        bad = c if bad is None else bad | c
    return bad


def _prove_chart(claim, chart: Chart, max_boxes: int, batch: int, deadline: float, keep: bool):
    lo, hi = chart.lo[None, :], chart.hi[None, :]
    processed, proved_lo, proved_hi = 0, [], []
    while len(lo):
        if processed >= max_boxes or time.monotonic() > deadline:
            return Outcome.UNCERTIFIED, processed, None, None, len(lo), _worst(claim, chart, lo, hi), ()
        take_lo, take_hi = lo[:batch], hi[:batch]
        lo, hi = lo[batch:], hi[batch:]
        processed += len(take_lo)
        params = [Interval(take_lo[:, j], take_hi[:, j]) for j in range(take_lo.shape[1])]
        values = claim.enclose(chart, params)
        done = _certain(values, claim.strict)
        if keep:
            proved_lo.append(take_lo[done])
            proved_hi.append(take_hi[done])
        open_lo, open_hi = take_lo[~done], take_hi[~done]
        if not len(open_lo):
            continue
        mids = 0.5 * (open_lo + open_hi)
        bad = _refuting(claim.enclose(chart, _point_params(chart, mids)), claim.strict)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            point_vals = claim.enclose(chart, _point_params(chart, mids[i:i + 1]))
            violation = max(float(g.lo[0]) for g in point_vals)
            return Outcome.REFUTED, processed, tuple(float(c) for c in chart.point(mids[i])), violation, 0, None, ()
        widths = open_hi - open_lo
        axis = np.argmax(widths, axis=1)
        rows = np.arange(len(open_lo))
        mid = mids[rows, axis]
        left_hi, right_lo = open_hi.copy(), open_lo.copy()
        left_hi[rows, axis] = mid
        right_lo[rows, axis] = mid
        lo = np.concatenate([lo, open_lo, right_lo])
        hi = np.concatenate([hi, left_hi, open_hi])
    final = ()
    if keep:
        final = ((chart.label, np.concatenate(proved_lo), np.concatenate(proved_hi)),)
    return Outcome.CERTIFIED, processed, None, None, 0, None, final


def _point_params(chart: Chart, mids: np.ndarray) -> list:
    """Degenerate boxes at ``mids``; the switching parameter stays ``[-1, 1]``, so a refutation holds
    for every Filippov selection and never rests on a rounding-dependent side of the surface."""
    params = [Interval.point(mids[:, j]) for j in range(mids.shape[1])]
    if chart.switching:
        params[-1] = Interval(-np.ones(len(mids)), np.ones(len(mids)))
    return params


def _worst(claim, chart, lo, hi):
    params = [Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])]
    return float(max(np.max(g.hi) for g in claim.enclose(chart, params)))


def _run(args):
    claim, chart, max_boxes, batch, seconds, keep = args
    return chart, _prove_chart(claim, chart, max_boxes, batch, time.monotonic() + seconds, keep)


def prove(claim, *, max_boxes: int = 2_000_000, seconds: float = 120.0, batch: int = 4096,
          workers: int | None = None, keep_boxes: bool = False, progress: bool | None = None) -> ProofResult:
    """Prove ``claim`` on every chart (in parallel across charts with ``concurrent.futures``).

    **Arguments:** ``max_boxes``, ``seconds``: the budget per chart; ``keep_boxes``: keep the final
    proved boxes (for a re-checkable certificate); ``progress``: a line per chart on stderr
    (default: when stderr is a terminal).
    """
    start = time.perf_counter()
    charts = claim.charts()
    progress = sys.stderr.isatty() if progress is None else progress
    workers = workers or min(len(charts), os.cpu_count() or 1)
    jobs = [(claim, c, max_boxes, batch, seconds, keep_boxes) for c in charts]
    total, undecided, worst, finals = 0, 0, None, []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for k, (chart, (outcome, n, point, violation, left, w, final)) in enumerate(pool.map(_run, jobs)):
            total += n
            finals.extend(final)
            if progress:
                print(f"  {claim.name}: chart {k + 1}/{len(charts)} {chart.label}: {outcome.value}, {n} boxes",
                      file=sys.stderr)
            if outcome is Outcome.REFUTED:
                return ProofResult(claim.name, outcome, total, time.perf_counter() - start, counterexample=point,
                                   chart=chart.label, violation=violation)
            if outcome is Outcome.UNCERTIFIED:
                undecided += left
                worst = w if worst is None else max(worst, w)
    outcome = Outcome.UNCERTIFIED if undecided else Outcome.CERTIFIED
    return ProofResult(claim.name, outcome, total, time.perf_counter() - start, undecided=undecided,
                       worst_enclosure=worst, final_boxes=tuple(finals))
