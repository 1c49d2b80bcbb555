"""Certified extrema by interval global optimisation over the charts of a sphere (docs/theory.md §6).

An :class:`Objective` is a function ``f = num / den`` (``den >= 0`` pointwise, or absent) on a sphere,
homogeneous of degree 0, to be *minimised* (a maximum is the minimum of ``-f``). :func:`minimise`
keeps the leaves of a bisection tree over every chart with a certified lower bound of ``f`` on each
(an interval enclosure, outward rounded), and an upper bound ``U`` of the minimum from sound point
evaluations (the enclosure of ``f`` at a point, its upper end). It refines the leaves with the smallest
lower bounds first, across all charts, in vectorised batches, and closes a leaf once its lower bound
reaches ``U - gap |U|``. The certified value is the smallest lower bound over all leaves: it is valid
whenever the loop stops, can only improve with more budget, and has gap ``(U - L) / |U|``.

A *sign claim* (``threshold``) is the statement ``min f > t`` (``strict``) or ``>= t``: certified once
``L`` passes ``t``, refuted by a point whose enclosure lies at or below it (for every Filippov
selection, the switching parameter staying ``[-1, 1]`` at points).

The batch step (:func:`split_and_bound`) is a pure function of its arguments, so any executor with a
``map`` (this process, a process pool, a Dask cluster) can run it; the driver keeps the leaves.
"""

from __future__ import annotations

import contextlib
import enum
import signal
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from controllers.arith.interval import Interval

from .charts import Chart, bisect, box_params, initial_boxes, point_params
from .forms import FORMS, enclose

__all__ = [
    "Objective",
    "Minimum",
    "Search",
    "Outcome",
    "SignClaim",
    "bounds",
    "lower_bound",
    "minimise",
    "point_upper_bound",
    "split_and_bound",
]

SPLITS = ("collapse", "widest")
TASK_LEAVES = 256  # the fewest leaves a task gets when a round is spread over several workers


class Objective(Protocol):
    """A degree-0 function ``f = num / den`` on a sphere, to minimise."""

    name: str

    def charts(self) -> list[Chart]: ...

    def ratio(self, chart: Chart, params: list) -> tuple[Interval, Interval | None]:
        """Enclosures of ``num`` and ``den`` (``None`` for ``den = 1``) on boxes of ``chart``."""
        ...


@dataclass(frozen=True)
class SignClaim:
    """``min f > threshold`` (``strict``) or ``>= threshold``; ``stop``: stop as soon as the sign is certified
    (the value of the minimum is not wanted, only its sign)."""

    threshold: float = 0.0
    strict: bool = True
    stop: bool = False

    def holds(self, lower: float) -> bool:
        return lower > self.threshold if self.strict else lower >= self.threshold

    def fails(self, upper: float) -> bool:
        return upper <= self.threshold if self.strict else upper < self.threshold


class Outcome(enum.StrEnum):
    """How a minimisation ended: the gap (or the sign claim) was reached, the budget ran out first, leaves that
    cannot be halved any more (no float inside a side) kept it from being reached, or a point refuted the sign."""

    CONVERGED = "converged"
    BUDGET = "budget"
    STUCK = "stuck"
    REFUTED = "refuted"


@dataclass(frozen=True)
class Minimum:
    """A certified lower bound ``lower`` of ``min f`` over the sphere and the best point value ``upper``.

    ``point``/``chart``: where ``upper`` was attained (chart parameters and the chart's label);
    ``leaves``: per chart label, the ``(lo, hi)`` of every leaf (each with a lower bound ``>= lower``), kept
    on request for a certificate.
    """

    name: str
    outcome: Outcome
    lower: float
    upper: float
    point: tuple
    chart: str
    boxes: int
    seconds: float
    open_leaves: int
    leaves: dict = field(default_factory=dict)

    @property
    def gap(self) -> float:
        """``(upper - lower) / |upper|`` (``inf`` when ``upper == 0 != lower``)."""
        if self.upper == self.lower:
            return 0.0
        return (self.upper - self.lower) / abs(self.upper) if self.upper != 0 else np.inf


# -- enclosures of f --------------------------------------------------------------------------------------


def lower_bound(num: Interval, den: Interval | None) -> np.ndarray:
    """A lower bound of ``num / den`` over each box, for ``den >= 0`` pointwise.

    Where ``den`` may vanish on the box, ``num / den >= num.lo / den.hi >= 0`` if ``num.lo >= 0`` (``+inf`` if
    ``den`` is identically 0 there: no constraint); otherwise nothing better than ``-inf`` is known.
    """
    if den is None:
        return num.lo.copy()
    touches = den.lo <= 0
    with np.errstate(all="ignore"):
        q = (num / den).lo
        n_lo = np.where(num.lo >= 0, num.lo, 1.0)
        d_hi = np.where((den.hi > 0) & (den.hi < np.inf), den.hi, 1.0)
        touching = (Interval(n_lo, n_lo) / Interval(d_hi, d_hi)).lo
    touching = np.where(den.hi > 0, np.where(den.hi < np.inf, np.maximum(touching, 0.0), 0.0), np.inf)
    return np.where(touches, np.where(num.lo >= 0, touching, -np.inf), q)


def point_upper_bound(num: Interval, den: Interval | None) -> np.ndarray:
    """An upper bound of ``f`` at each point (degenerate box), hence of the minimum; ``inf`` where ``den`` may be 0."""
    if den is None:
        return num.hi.copy()
    with np.errstate(all="ignore"):
        return np.where(den.lo > 0, (num / den).hi, np.inf)


def bounds(objective: Objective, chart: Chart, lo: np.ndarray, hi: np.ndarray, form: str = "natural") -> np.ndarray:
    """Lower bounds of ``f`` on the boxes ``[lo, hi]`` of ``chart`` by an enclosure ``form`` of
    :mod:`certify.rigorous.forms`: ``num`` and ``den`` enclosed separately (:func:`lower_bound`) and, where
    ``den`` is certainly positive, the quotient's own enclosure, which keeps their correlation."""
    if form == "natural" or lo.shape[1] == 0:  # no parameter (r = 1): one point, the natural form is exact
        return lower_bound(*objective.ratio(chart, box_params(lo, hi)))

    def f(params, xp):
        num, den = objective.ratio(chart, params, xp)
        return [num] if den is None else [num, den, num / den]

    out = enclose(f, lo, hi, form=form)
    if len(out) == 1:
        return out[0].lo.copy()
    low = lower_bound(out[0], out[1])
    return np.where(out[1].lo > 0, np.maximum(low, out[2].lo), low)


def _point_values(objective: Objective, chart: Chart, points: np.ndarray) -> np.ndarray:
    return point_upper_bound(*objective.ratio(chart, point_params(chart, points)))


# -- the batch step -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Children:
    """What :func:`split_and_bound` returns for a batch of parents of one chart."""

    lo: np.ndarray
    hi: np.ndarray
    lower: np.ndarray
    stuck_lo: np.ndarray  # parents that cannot be halved any more (no float inside a side): final leaves
    stuck_hi: np.ndarray
    stuck_lower: np.ndarray
    best: float  # the smallest point upper bound at the children's midpoints
    best_point: np.ndarray
    boxes: int  # enclosures evaluated


def _axes(objective, chart, lo, hi, lower, split: str) -> np.ndarray:
    """The side to halve per box: the widest, or (``collapse``) the one whose collapse to its midpoint raises
    the lower bound most -- the side the enclosure is most sensitive to, in the units of ``f``."""
    widest = np.argmax(hi - lo, axis=1)
    dim = lo.shape[1]
    if split == "widest" or dim < 2:
        return widest
    mids = 0.5 * lo + 0.5 * hi
    blocks_lo, blocks_hi = [], []
    for j in range(dim):
        clo, chi = lo.copy(), hi.copy()
        clo[:, j] = chi[:, j] = mids[:, j]
        blocks_lo.append(clo)
        blocks_hi.append(chi)
    raised = bounds(objective, chart, np.concatenate(blocks_lo), np.concatenate(blocks_hi)).reshape(dim, len(lo))
    score = np.where(np.isnan(raised), -np.inf, raised)
    tie = score.max(axis=0) == score.min(axis=0)
    return np.where(tie, widest, np.argmax(score, axis=0))


def split_and_bound(
    objective: Objective,
    chart: Chart,
    lo: np.ndarray,
    hi: np.ndarray,
    lower: np.ndarray,
    split: str = "collapse",
    form: str = "natural",
) -> Children:
    """Halve each parent box (along :func:`_axes`), bound ``f`` on both children (never below the parent's
    bound, which encloses them too) and at their midpoints."""
    if lo.shape[1] == 0:  # a chart with no free parameter (r = 1): its one point is final
        empty = np.empty((0, 0))
        return Children(empty, empty, np.empty(0), lo, hi, lower, np.inf, np.empty(0), 0)
    axis = _axes(objective, chart, lo, hi, lower, split)
    clo, chi, blocked = bisect(lo, hi, axis)
    parent = np.concatenate([lower[~blocked], lower[~blocked]])
    bound = np.maximum(bounds(objective, chart, clo, chi, form), parent) if len(clo) else parent
    best, best_point = np.inf, np.full(lo.shape[1], np.nan)
    if len(clo):
        mids = 0.5 * clo + 0.5 * chi
        values = _point_values(objective, chart, mids)
        i = int(np.argmin(values))
        best, best_point = float(values[i]), mids[i]
    evaluated = len(clo) * 2 + (len(lo) * lo.shape[1] if split == "collapse" and lo.shape[1] > 1 else 0)
    return Children(clo, chi, bound, lo[blocked], hi[blocked], lower[blocked], best, best_point, evaluated)


# -- the driver ---------------------------------------------------------------------------------------------


@dataclass
class _Leaves:
    """Open (to refine) and closed (final) leaves of one chart."""

    chart: Chart
    lo: np.ndarray
    hi: np.ndarray
    lower: np.ndarray
    closed_lo: list = field(default_factory=list)
    closed_hi: list = field(default_factory=list)

    def close(self, mask: np.ndarray, keep: bool) -> float:
        """Move the leaves ``mask`` selects to the closed set; return their smallest lower bound."""
        if not mask.any():
            return np.inf
        if keep:
            self.closed_lo.append(self.lo[mask])
            self.closed_hi.append(self.hi[mask])
        low = float(self.lower[mask].min())
        self.lo, self.hi, self.lower = self.lo[~mask], self.hi[~mask], self.lower[~mask]
        return low


@dataclass
class Search:
    """The state of a minimisation between two rounds: what a checkpoint holds and a resumed run continues."""

    leaves: list[_Leaves]
    closed_min: float = np.inf
    best: tuple = (np.inf, (), "")
    boxes: int = 0
    elapsed: float = 0.0

    @property
    def open_count(self) -> int:
        return sum(len(x.lower) for x in self.leaves)

    @property
    def lower(self) -> float:
        return min([self.closed_min] + [float(x.lower.min()) for x in self.leaves if len(x.lower)])

    def to_arrays(self) -> tuple[dict, dict]:
        """``(arrays, meta)``: numpy arrays per chart and the scalars, for an ``.npz`` file."""
        arrays = {}
        for k, x in enumerate(self.leaves):
            dim = x.lo.shape[1]
            arrays.update(
                {
                    f"open_lo_{k}": x.lo,
                    f"open_hi_{k}": x.hi,
                    f"open_lower_{k}": x.lower,
                    f"closed_lo_{k}": np.concatenate(x.closed_lo) if x.closed_lo else np.empty((0, dim)),
                    f"closed_hi_{k}": np.concatenate(x.closed_hi) if x.closed_hi else np.empty((0, dim)),
                }
            )
        meta = dict(
            charts=[x.chart.label for x in self.leaves],
            closed_min=self.closed_min,
            best=[self.best[0], list(self.best[1]), self.best[2]],
            boxes=self.boxes,
            elapsed=self.elapsed,
        )
        return arrays, meta

    @classmethod
    def from_arrays(cls, charts: list[Chart], arrays, meta: dict) -> Search:
        if meta["charts"] != [c.label for c in charts]:
            raise ValueError("the saved search covers other charts.")
        leaves = []
        for k, chart in enumerate(charts):
            x = _Leaves(chart, arrays[f"open_lo_{k}"], arrays[f"open_hi_{k}"], arrays[f"open_lower_{k}"])
            if len(arrays[f"closed_lo_{k}"]):
                x.closed_lo, x.closed_hi = [arrays[f"closed_lo_{k}"]], [arrays[f"closed_hi_{k}"]]
            leaves.append(x)
        best = (float(meta["best"][0]), tuple(meta["best"][1]), meta["best"][2])
        return cls(leaves, float(meta["closed_min"]), best, int(meta["boxes"]), float(meta["elapsed"]))


def _select(leaves: list[_Leaves], count: int) -> list[np.ndarray]:
    """Per chart, the mask of its leaves among the ``count`` smallest lower bounds overall."""
    sizes = [len(x.lower) for x in leaves]
    all_lower = np.concatenate([x.lower for x in leaves])
    if count < len(all_lower):
        chosen = np.zeros(len(all_lower), dtype=bool)
        chosen[np.argpartition(all_lower, count - 1)[:count]] = True
    else:
        chosen = np.ones(len(all_lower), dtype=bool)
    return np.split(chosen, np.cumsum(sizes)[:-1])


def _serial_map(fn: Callable, items: Iterable) -> Iterable:
    return map(fn, items)


def _task(args):
    return split_and_bound(*args)


def _start(objective: Objective, initial: int, upper, form: str) -> Search:
    search = Search([], best=(np.inf, (), "") if upper is None else upper)
    for chart in objective.charts():
        lo, hi = initial_boxes(chart, initial)
        search.leaves.append(_Leaves(chart, lo, hi, bounds(objective, chart, lo, hi, form)))
        search.boxes += len(lo)
        mids = 0.5 * lo + 0.5 * hi
        values = _point_values(objective, chart, mids)
        i = int(np.argmin(values))
        if values[i] < search.best[0]:
            search.best = (float(values[i]), tuple(float(x) for x in mids[i]), chart.label)
    return search


def _round(
    search: Search, objective: Objective, batch: int, split: str, form: str, keep: bool, executor_map, workers: int
) -> None:
    """Refine the open leaves with the smallest lower bounds, in tasks of at most ``batch`` leaves, spread over at
    least ``workers`` tasks where each keeps :data:`TASK_LEAVES`; the state changes only once every task is back,
    so an interruption (or a lost worker) in between leaves the search as it was before the round."""
    masks = _select(search.leaves, max(batch, workers * TASK_LEAVES, search.open_count // 4))
    size = min(batch, max(TASK_LEAVES, -(-sum(int(m.sum()) for m in masks) // workers)))
    tasks, owners = [], []
    for k, (x, mask) in enumerate(zip(search.leaves, masks)):
        idx = np.flatnonzero(mask)
        for j in range(0, len(idx), size):
            part = idx[j : j + size]
            tasks.append((objective, x.chart, x.lo[part], x.hi[part], x.lower[part], split, form))
            owners.append(k)
    results = list(executor_map(_task, tasks))
    with _signals_deferred():
        _commit(search, masks, owners, results, keep)


@contextlib.contextmanager
def _signals_deferred():
    """Hold back SIGINT, SIGTERM and SIGHUP (in the main thread) while the search is being updated, so that an
    interruption finds it either before or after a round, never in between."""
    main = threading.current_thread() is threading.main_thread()
    blocked = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, blocked) if main else None
    try:
        yield
    finally:
        if previous is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _commit(search: Search, masks, owners, results, keep: bool) -> None:
    for x, mask in zip(search.leaves, masks):
        x.lo, x.hi, x.lower = x.lo[~mask], x.hi[~mask], x.lower[~mask]
    for k, children in zip(owners, results):
        x = search.leaves[k]
        search.boxes += children.boxes
        x.lo = np.concatenate([x.lo, children.lo])
        x.hi = np.concatenate([x.hi, children.hi])
        x.lower = np.concatenate([x.lower, children.lower])
        if len(children.stuck_lo):  # final: no float inside a side
            if keep:
                x.closed_lo.append(children.stuck_lo)
                x.closed_hi.append(children.stuck_hi)
            search.closed_min = min(search.closed_min, float(children.stuck_lower.min()))
        if children.best < search.best[0]:
            search.best = (children.best, tuple(float(v) for v in children.best_point), x.chart.label)


def minimise(
    objective: Objective,
    *,
    gap: float = 0.01,
    claim: SignClaim | None = None,
    upper: tuple[float, tuple, str] | None = None,
    max_boxes: int = 2_000_000,
    seconds: float = 120.0,
    batch: int = 4096,
    initial: int = 64,
    split: str = "collapse",
    form: str = "monotone",
    keep: bool = False,
    executor_map: Callable = _serial_map,
    workers: int = 1,
    progress: Callable | None = None,
    resume: Search | None = None,
    checkpoint: Callable[[Search], None] | None = None,
    checkpoint_every: float = 5.0,
) -> Minimum:
    """Certified ``min f`` to a relative ``gap`` (module docstring).

    **Arguments:**

    - ``claim``: a :class:`SignClaim` decided on the way (refuted by a point, certified by the bound);
    - ``upper``: a known point value ``(value, chart parameters, chart label)`` (e.g. a sampled minimiser,
      evaluated soundly by the caller) to start ``U`` from;
    - ``max_boxes``, ``seconds``: the budget (enclosures evaluated, wall time, both counted over resumed runs);
    - ``batch``: leaves per task; each round refines at least ``batch`` and at most a quarter of the open leaves;
    - ``initial``: each chart starts cut into this many equal boxes;
    - ``split``: ``collapse`` or ``widest`` (:func:`_axes`);
    - ``form``: the enclosure of :mod:`certify.rigorous.forms` that bounds ``f`` on each box (:func:`bounds`);
    - ``keep``: keep every leaf, for a certificate;
    - ``executor_map``: ``map(fn, items)`` that runs the tasks (serially by default); ``workers``: how many run
      at once there (a round is spread over at least as many tasks, each of at least :data:`TASK_LEAVES` leaves);
    - ``progress``: called with ``(lower, upper, boxes, open leaves)`` after each round;
    - ``resume``: a saved :class:`Search` to continue; ``checkpoint``: called with the search between rounds
      every ``checkpoint_every`` seconds, and once more if the run is interrupted (by an exception, such as
      Ctrl-C or the ``SystemExit`` of a signal), with the state before the interrupted round.
    """
    if split not in SPLITS:
        raise ValueError(f"`split` must be one of {', '.join(SPLITS)}, got {split!r}.")
    if form not in FORMS:
        raise ValueError(f"`form` must be one of {', '.join(FORMS)}, got {form!r}.")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"`workers` must be a positive integer, got {workers!r}.")
    start = time.perf_counter()
    search = _start(objective, initial, upper, form) if resume is None else resume
    spent = search.elapsed
    saved = time.monotonic()
    outcome = Outcome.BUDGET
    try:
        while True:
            search.elapsed = spent + time.perf_counter() - start
            U = search.best[0]
            if claim is not None and claim.fails(U):
                outcome = Outcome.REFUTED
                break
            level = U - gap * abs(U) if np.isfinite(U) else np.inf
            if claim is not None and claim.stop:
                level = claim.threshold if not claim.strict else np.nextafter(claim.threshold, np.inf)
            for x in search.leaves:
                search.closed_min = min(search.closed_min, x.close(x.lower >= level, keep))
            if search.open_count == 0:
                outcome = Outcome.CONVERGED if search.closed_min >= level else Outcome.STUCK
                break
            if search.boxes >= max_boxes or search.elapsed > seconds:
                break
            if checkpoint is not None and time.monotonic() - saved > checkpoint_every:
                checkpoint(search)
                saved = time.monotonic()
            _round(search, objective, batch, split, form, keep, executor_map, workers)
            if progress is not None:
                progress(search.lower, search.best[0], search.boxes, search.open_count)
    except BaseException:
        if checkpoint is not None:
            search.elapsed = spent + time.perf_counter() - start
            checkpoint(search)
        raise
    kept = {}
    if keep:
        for x in search.leaves:
            kept[x.chart.label] = (np.concatenate(x.closed_lo + [x.lo]), np.concatenate(x.closed_hi + [x.hi]))
    best = search.best
    return Minimum(
        objective.name,
        outcome,
        search.lower,
        best[0],
        best[1],
        best[2],
        search.boxes,
        search.elapsed,
        search.open_count,
        kept,
    )
