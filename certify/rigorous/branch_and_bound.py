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

Boxes are processed depth first in vectorised batches; a box is dropped once
every inequality is certain on it, and otherwise bisected: by default along the
side whose collapse to its midpoint lowers the enclosure most (``split``). A
point whose own (degenerate-box) enclosure violates an inequality is a
counterexample proved in interval arithmetic. A box that cannot be halved any
more (no float inside its sides) and is not decided leaves the claim
uncertified, never certified.
"""

from __future__ import annotations

import enum
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from controllers.arith.interval import certainly_negative, certainly_nonpositive, certainly_positive

from .charts import Chart, bisect, box_params, initial_boxes, point_params

__all__ = ["Outcome", "ProofResult", "prove"]


class Outcome(enum.StrEnum):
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


SPLITS = ("collapse", "widest")


def _pop(stack: list, batch: int):
    """The next ``<= batch`` boxes from the top of the stack of ``(lo, hi)`` chunks (depth first)."""
    lo, hi = stack.pop()
    if len(lo) > batch:
        stack.append((lo[batch:], hi[batch:]))
        return lo[:batch], hi[:batch]
    parts = [(lo, hi)]
    n = len(lo)
    while stack and n + len(stack[-1][0]) <= batch:
        parts.append(stack.pop())
        n += len(parts[-1][0])
    if len(parts) == 1:
        return lo, hi
    return np.concatenate([q[0] for q in parts]), np.concatenate([q[1] for q in parts])


def _push(stack: list, lo: np.ndarray, hi: np.ndarray, batch: int):
    for k in range(0, len(lo), batch):
        stack.append((lo[k : k + batch], hi[k : k + batch]))


def _probe(claim, chart: Chart, lo, hi, values, split: str):
    """One enclosure call on the open boxes' midpoints (for refutation) and, for ``split="collapse"``,
    on each box with one side collapsed to its midpoint.

    **Returns:** ``(axis, refuting)``: the side to halve per box and, per box, whether its midpoint
    violates an inequality (proved in interval arithmetic).

    The collapse rule halves the side whose collapse lowers the largest upper bound of the inequalities
    not yet certain on the box the most: the side the enclosure is most sensitive to, in the units of
    the inequality rather than of the chart (a polar ``e`` and a ``zhat`` side weigh differently, and a
    side the formulas barely depend on is never halved). Ties (e.g. every bound infinite) take the widest.
    """
    n, dim = lo.shape
    mids = 0.5 * lo + 0.5 * hi
    mlo, mhi = mids.copy(), mids.copy()
    if chart.switching:  # the Filippov parameter stays [-1, 1]: a refutation holds for every selection
        mlo[:, -1], mhi[:, -1] = -1.0, 1.0
    blocks_lo, blocks_hi = [mlo], [mhi]
    if split == "collapse" and dim > 1:
        for j in range(dim):
            clo, chi = lo.copy(), hi.copy()
            clo[:, j] = chi[:, j] = mids[:, j]
            blocks_lo.append(clo)
            blocks_hi.append(chi)
    out = claim.enclose(chart, box_params(np.concatenate(blocks_lo), np.concatenate(blocks_hi)))
    refuting = _refuting([g[:n] for g in out], claim.strict)
    widest = np.argmax(hi - lo, axis=1) if dim else np.zeros(n, dtype=int)
    if len(blocks_lo) == 1:
        return widest, refuting
    settled = [certainly_negative(g) if st else certainly_nonpositive(g) for g, st in zip(values, claim.strict)]
    score = np.full((dim, n), -np.inf)
    for done, g in zip(settled, out):
        score = np.where(done, score, np.maximum(score, g.hi[n:].reshape(dim, n)))
    axis = np.argmin(score, axis=0)
    tie = score.min(axis=0) == score.max(axis=0)
    return np.where(tie, widest, axis), refuting


def _prove_chart(
    claim, chart: Chart, max_boxes: int, batch: int, deadline: float, keep: bool, split: str, initial: int
):
    stack = []
    _push(stack, *initial_boxes(chart, initial), batch)
    processed, proved, stuck = 0, [], []
    while stack:
        if processed >= max_boxes or time.monotonic() > deadline:
            lo, hi = (np.concatenate(x) for x in zip(*(stack + stuck)))
            return Outcome.UNCERTIFIED, processed, None, None, len(lo), _worst(claim, chart, lo, hi, batch), ()
        lo, hi = _pop(stack, batch)
        processed += len(lo)
        values = claim.enclose(chart, box_params(lo, hi))
        done = _certain(values, claim.strict)
        if keep:
            proved.append((lo[done], hi[done]))
        if done.all():
            continue
        undone = ~done
        lo, hi = lo[undone], hi[undone]
        values = [g[undone] for g in values]
        axis, bad = _probe(claim, chart, lo, hi, values, split)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            mid = 0.5 * lo[i : i + 1] + 0.5 * hi[i : i + 1]
            point_vals = claim.enclose(chart, point_params(chart, mid))
            violation = max(float(g.lo[0]) for g in point_vals)
            return Outcome.REFUTED, processed, tuple(float(c) for c in chart.point(mid[0])), violation, 0, None, ()
        if lo.shape[1] == 0:
            stuck.append((lo, hi))
            continue
        children_lo, children_hi, blocked = bisect(lo, hi, axis)
        if blocked.any():
            stuck.append((lo[blocked], hi[blocked]))
        _push(stack, children_lo, children_hi, batch)
    if stuck:
        lo, hi = (np.concatenate(x) for x in zip(*stuck))
        return Outcome.UNCERTIFIED, processed, None, None, len(lo), _worst(claim, chart, lo, hi, batch), ()
    final = ()
    if keep:
        final = ((chart.label, np.concatenate([q[0] for q in proved]), np.concatenate([q[1] for q in proved])),)
    return Outcome.CERTIFIED, processed, None, None, 0, None, final


def _worst(claim, chart, lo, hi, batch):
    """The largest upper bound of the inequalities over the boxes ``lo, hi`` (in batches)."""
    worst = -np.inf
    for k in range(0, len(lo), batch):
        values = claim.enclose(chart, box_params(lo[k : k + batch], hi[k : k + batch]))
        worst = max(worst, float(max(np.max(g.hi) for g in values)))
    return worst


def _run(args):
    claim, chart, max_boxes, batch, seconds, keep, split, initial = args
    return chart, _prove_chart(claim, chart, max_boxes, batch, time.monotonic() + seconds, keep, split, initial)


def prove(
    claim,
    *,
    max_boxes: int = 2_000_000,
    seconds: float = 120.0,
    batch: int = 4096,
    workers: int | None = None,
    keep_boxes: bool = False,
    progress: bool | None = None,
    split: str = "collapse",
    initial_boxes: int = 256,
) -> ProofResult:
    """Prove ``claim`` on every chart (in parallel across charts with ``concurrent.futures``).

    **Arguments:**

    - ``max_boxes``, ``seconds``: the budget per chart;
    - ``batch``: boxes per vectorised enclosure;
    - ``workers``: processes (default: one per core, at most one per chart; ``1`` runs in this process);
    - ``keep_boxes``: keep the final proved boxes (for a re-checkable certificate);
    - ``progress``: a line per chart on stderr (default: when stderr is a terminal);
    - ``split``: ``"collapse"`` (halve the side the enclosure is most sensitive to, see :func:`_probe`)
      or ``"widest"`` (the widest side of the box);
    - ``initial_boxes``: each chart starts cut into this many equal boxes (rounded up to a power of 2).

    **Returns:** a :class:`ProofResult`; the first refuted chart (in chart order) ends the proof.
    """
    if split not in SPLITS:
        raise ValueError(f"`split` must be one of {', '.join(SPLITS)}, got {split!r}.")
    for name, value in (("max_boxes", max_boxes), ("batch", batch), ("initial_boxes", initial_boxes)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"`{name}` must be a positive integer, got {value!r}.")
    start = time.perf_counter()
    charts = claim.charts()
    progress = sys.stderr.isatty() if progress is None else progress
    workers = workers or min(len(charts), os.cpu_count() or 1)
    jobs = [(claim, c, max_boxes, batch, seconds, keep_boxes, split, initial_boxes) for c in charts]
    total, undecided, worst, finals = 0, 0, None, []
    pool = ProcessPoolExecutor(max_workers=workers) if workers > 1 else None
    try:
        results = pool.map(_run, jobs) if pool is not None else map(_run, jobs)
        for k, (chart, (outcome, n, point, violation, left, w, final)) in enumerate(results):
            total += n
            finals.extend(final)
            if progress:
                print(
                    f"  {claim.name}: chart {k + 1}/{len(charts)} {chart.label}: {outcome.value}, {n} boxes",
                    file=sys.stderr,
                )
            if outcome is Outcome.REFUTED:
                return ProofResult(
                    claim.name,
                    outcome,
                    total,
                    time.perf_counter() - start,
                    counterexample=point,
                    chart=chart.label,
                    violation=violation,
                )
            if outcome is Outcome.UNCERTIFIED:
                undecided += left
                worst = w if worst is None else max(worst, w)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    outcome = Outcome.UNCERTIFIED if undecided else Outcome.CERTIFIED
    return ProofResult(
        claim.name,
        outcome,
        total,
        time.perf_counter() - start,
        undecided=undecided,
        worst_enclosure=worst,
        final_boxes=tuple(finals),
    )
