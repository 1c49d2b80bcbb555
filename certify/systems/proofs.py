"""One statement about a system, sampled then proved (docs/theory.md §6, §10.2): :func:`prove_statement` samples
``f``'s minimum, refutes the claim at a sampled point when the 50-digit value there refutes it, and otherwise
minimises ``f`` over the whole sphere by interval branch-and-bound (:func:`certify.rigorous.optimise.minimise`),
which certifies the claim, refutes it at a point (interval arithmetic, every Filippov selection), or runs out of
budget with a certified bound and the box it comes from.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass

import mpmath
import numpy as np

from certify.core.results import Outcome
from certify.rigorous.bounding import point_values
from certify.rigorous.optimise import Minimum, SignClaim, minimise
from controllers.arith.floats import mpmath_namespace
from controllers.validation import InvalidParameterError

from .evaluation import Evaluation
from .objectives import SystemObjective, chart_point
from .sampling import SampledMinimum, sample_minimum

__all__ = ["ProofOptions", "Statement", "prove_statement"]


@dataclass(frozen=True)
class ProofOptions:
    """Budgets of a system's proofs, per statement: relative ``gap``, ``max_boxes``, ``seconds``; the ``kernel``
    that evaluates the boxes, ``workers`` processes, ``keep`` the leaves for a certificate, ``progress`` lines on
    stderr, ``samples`` and ``seed`` of the sampled stage (``None``: the seed the system carries, 0 if none),
    ``rigorous=False`` to stop after sampling."""

    gap: float = 0.01
    max_boxes: int = 2_000_000
    seconds: float = 300.0
    kernel: str = "compiled"
    workers: int = 1
    keep: bool = False
    progress: bool = False
    samples: int = 20_000
    seed: int | None = None
    rigorous: bool = True

    def __post_init__(self):
        if not (isinstance(self.gap, float | int) and 0 < self.gap < 1):
            raise InvalidParameterError(f"`gap` must lie in (0, 1), got {self.gap!r}")
        if self.seed is not None and (isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0):
            raise InvalidParameterError(f"`seed` must be an integer >= 0 or None, got {self.seed!r}")
        for name in ("max_boxes", "samples", "workers"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidParameterError(f"`{name}` must be an integer >= 1, got {value!r}")
        if not (isinstance(self.seconds, float | int) and self.seconds > 0):
            raise InvalidParameterError(f"`seconds` must be > 0, got {self.seconds!r}")
        if self.kernel not in ("compiled", "numpy"):
            raise InvalidParameterError(f"`kernel` must be compiled or numpy, got {self.kernel!r}")


@dataclass(frozen=True)
class Statement:
    """The outcome of one statement ``f >= threshold`` (``>`` if strict) about ``f = num / den`` (``text``):
    ``status`` (``certified``, ``refuted``, ``uncertified``, ``sampled``), the sampled minimum, the certified
    bound ``lower`` and best point value ``best`` of the rigorous stage, and ``point``: where the claim fails
    (a refutation) or the best point (else), with its state, perturbations and 50-digit value."""

    kind: str
    text: str
    status: str
    sampled: dict
    threshold: float
    strict: bool
    lower: float | None = None
    best: float | None = None
    outcome: str | None = None
    boxes: int = 0
    seconds: float = 0.0
    point: dict | None = None
    worst: dict | None = None

    @property
    def gap(self) -> float | None:
        if self.lower is None or self.best is None or not np.isfinite(self.lower):
            return None
        return 0.0 if self.best == self.lower else (self.best - self.lower) / abs(self.best)

    def to_dict(self) -> dict:
        out = asdict(self)
        out["gap"] = self.gap
        for k in ("lower", "best"):
            if out[k] is not None and not np.isfinite(out[k]):
                out[k] = None
        return out


def _point(objective: SystemObjective, chart, params) -> dict:
    """A chart point for people: the state on the sphere, the perturbations, ``f`` there in 50 digits."""
    state, perturbations = chart_point(objective.system, chart, params)
    exact = objective.exact(chart, params)
    s = objective.system
    return dict(
        chart=chart.label,
        params=[float(p) for p in params],
        state=dict(zip(s.states, (float(x) for x in state))),
        perturbations=dict(zip((p.name for p in s.perturbations), (float(x) for x in perturbations))),
        value=mpmath.nstr(exact, 50) if mpmath.isfinite(exact) else "undefined",
    )


def _sampled(objective: SystemObjective, found: SampledMinimum) -> dict:
    chart = next(c for c in objective.charts() if c.label == found.chart)
    return dict(value=found.value, points=found.points, at=_point(objective, chart, found.params))


def _seed(objective: SystemObjective, found: SampledMinimum) -> tuple | None:
    """The sampled minimiser, evaluated soundly (switching parameters ``[-1, 1]``): a start for ``U``."""
    chart = next(c for c in objective.charts() if c.label == found.chart)
    values, _ = point_values(objective, chart, np.array([found.params]), kernel="numpy")
    return (float(values[0]), found.params, chart.label) if len(values) and np.isfinite(values[0]) else None


def _on_switching(objective: SystemObjective, chart, params) -> bool:
    """Whether a switching atom vanishes at the point (there ``f`` depends on the Filippov selection, and a value
    for one selection refutes nothing the rigorous stage could not refute for all)."""
    atoms = objective.forms().switching
    if not atoms:
        return False
    with mpmath.workdps(50):
        values, switches, polar, _ = objective.values(chart, [mpmath.mpf(float(p)) for p in params], mpmath_namespace)
        ev = Evaluation(mpmath_namespace, values, switches, polar)
        return any(ev.atom(a) == 0 for a in atoms)


def _progress(label: str, enabled: bool):
    if not enabled:
        return None
    last = [time.monotonic()]

    def report(lower, upper, boxes, open_leaves):
        if time.monotonic() - last[0] >= 5.0:
            last[0] = time.monotonic()
            print(f"  {label}: bound {lower:.6g}, best {upper:.6g}, {boxes} boxes, {open_leaves} open", file=sys.stderr)

    return report


def _rigorous(objective: SystemObjective, claim: SignClaim, options: ProofOptions, *, executor_map, seed) -> Minimum:
    return minimise(
        objective,
        gap=options.gap,
        claim=claim,
        upper=seed,
        max_boxes=options.max_boxes,
        seconds=options.seconds,
        kernel=options.kernel,
        keep=options.keep,
        executor_map=executor_map,
        workers=options.workers,
        progress=_progress(objective.name, options.progress),
    )


def prove_statement(
    objective: SystemObjective, text: str, claim: SignClaim, *, options: ProofOptions, executor_map=map
) -> tuple[Statement, Minimum | None]:
    """Sample, then prove ``f >= claim.threshold`` (module docstring); ``text`` is the statement in words."""
    clock = time.perf_counter()
    seed = objective.system.seed if options.seed is None else options.seed
    found = sample_minimum(objective, options.samples, seed)
    sampled = _sampled(objective, found)
    common = dict(kind=objective.kind, text=text, sampled=sampled, threshold=claim.threshold, strict=claim.strict)
    exact = mpmath.mpf(sampled["at"]["value"]) if sampled["at"]["value"] != "undefined" else None
    chart = next(c for c in objective.charts() if c.label == found.chart)
    if exact is not None and claim.fails(float(exact)) and not _on_switching(objective, chart, found.params):
        return Statement(status="refuted", point=sampled["at"], seconds=time.perf_counter() - clock, **common), None
    if not options.rigorous:
        return Statement(status="sampled", seconds=time.perf_counter() - clock, **common), None
    m = _rigorous(objective, claim, options, executor_map=executor_map, seed=_seed(objective, found))
    by_label = {c.label: c for c in objective.charts()}
    point = _point(objective, by_label[m.chart], m.point) if m.chart else None
    if m.outcome is Outcome.REFUTED:
        status = "refuted"
    else:
        status = "certified" if claim.holds(m.lower) else "uncertified"
    worst = None
    if m.worst is not None:
        w = m.worst
        worst = dict(chart=w.chart, lo=list(w.lo), hi=list(w.hi), bound=w.bound)
        if w.point:
            worst["at"] = _point(objective, by_label[w.chart], w.point)
    return Statement(
        status=status,
        lower=float(m.lower),
        best=float(m.upper),
        outcome=m.outcome.value,
        boxes=m.boxes,
        seconds=time.perf_counter() - clock,
        point=point,
        worst=worst,
        **common,
    ), m
