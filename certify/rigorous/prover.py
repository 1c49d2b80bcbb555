"""One certified extremum at a time: the budget, the executor and the evidence of the rigorous stage.

:class:`Prover` runs :func:`certify.rigorous.optimise.minimise` on an objective of
:mod:`certify.rigorous.objectives` and turns the result into a :class:`~certify.core.results.Proof` in the
constant's own sense (an upper bound for a maximum), seeding the search with the sampled extremum,
evaluated soundly on its chart. It keeps every result for certificates.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import mpmath
import numpy as np

from certify.core.problem import Problem
from certify.core.results import Counterexample, Proof
from certify.theorems.constants import SPECIFICATIONS

from .charts import locate, point_params
from .checkpoint import Checkpoint
from .objectives import Constant, ConstantObjective, Sense
from .optimise import Minimum, Outcome, Search, SignClaim, minimise, point_upper_bound

__all__ = ["Evidence", "Prover", "counterexample_at"]


@dataclass(frozen=True)
class Evidence:
    """A certified statement ``f >= bound`` (``> bound`` if ``strict``) on the sphere and the minimisation behind it;
    ``value``: the bound is the search's own certified value (not a claim's threshold), which a certificate may
    state as the reference arithmetic proves it on the same leaves
    (:func:`certify.rigorous.certificate.certificate_data`)."""

    objective: ConstantObjective
    bound: float
    strict: bool
    minimum: Minimum
    form: str
    value: bool = True


def counterexample_at(problem: Problem, point, constant: Constant, claim: str) -> Counterexample:
    """The 50-digit value of ``constant``'s ``f`` (its specification's: ``V``, ``d_r V1 u0``) at a point of the
    sphere of ``R^r``; H1's is quoted as ``V1dot / V1^{1/2} = -f``, the form of its claim (``< 0``)."""
    from controllers.arith.floats import mpmath_namespace

    with mpmath.workdps(50):
        f = SPECIFICATIONS[constant].value(
            problem.mp_terms(point), ConstantObjective(constant, problem.controller), mpmath_namespace
        )
        value = -f if constant is Constant.C else f
        return Counterexample(tuple(float(c) for c in point), float(value), mpmath.nstr(value, 20), claim)


class Prover:
    """Minimisations under one budget (``seconds``, ``max_boxes`` per constant, none past ``deadline``, a
    ``time.perf_counter()`` reading) and relative ``gap``, their tasks run by ``executor_map`` on ``workers``
    processes."""

    def __init__(
        self,
        problem: Problem,
        *,
        gap: float,
        seconds: float,
        max_boxes: int,
        deadline: float | None = None,
        keep: bool,
        executor_map: Callable,
        progress: bool,
        checkpoint: Checkpoint | None = None,
        form: str = "monotone",
        workers: int = 1,
        kernel: str = "compiled",
    ):
        self.problem = problem
        self.gap, self.seconds, self.max_boxes, self.keep = gap, seconds, max_boxes, keep
        self.deadline = deadline
        self.executor_map, self.workers, self.progress, self.checkpoint = executor_map, workers, progress, checkpoint
        self.evidence: list[Evidence] = []
        self.calls = 0
        self.form, self.kernel = form, kernel

    def _seed(self, objective: ConstantObjective, point) -> tuple | None:
        """The sampled extremum ``point``, located on a chart and evaluated soundly: a start for ``U``."""
        if point is None:
            return None
        charts = objective.charts()  # one of each mirror pair for a symmetric f: the point or its image is there
        found = locate(charts, point) or locate(charts, -np.asarray(point, dtype=float))
        if found is None:
            return None
        chart, params = found
        value = float(point_upper_bound(*objective.ratio(chart, point_params(chart, params[None, :])))[0])
        return (value, tuple(params), chart.label) if np.isfinite(value) else None

    def __call__(
        self, objective: ConstantObjective, statement: str, claim: SignClaim | None = None, seed=None, share=1.0
    ) -> tuple[Minimum, Proof]:
        """Minimise ``objective`` (``share``: the fraction of the budget per constant it gets) and record it."""
        clock = time.perf_counter()
        m = self._minimise(objective, claim, seed, share)
        proof = self.record(objective, m, statement)
        if self.progress:
            bound = "-" if proof.bound is None else f"{proof.bound:.6g}"
            print(
                f"  {objective.name}: {m.outcome.value}, bound {bound}, gap {proof.gap or 0:.2%}, {m.boxes} boxes, "
                f"{time.perf_counter() - clock:.1f} s",
                file=sys.stderr,
                flush=True,
            )
        if m.outcome is not Outcome.REFUTED and np.isfinite(m.lower):
            stop = claim is not None and claim.stop
            bound = claim.threshold if stop else m.lower
            strict = claim.strict if stop else False
            if not stop or claim.holds(m.lower):
                self.evidence.append(Evidence(objective, bound, strict, minimum=m, form=self.form, value=not stop))
        return m, proof

    def _minimise(self, objective: ConstantObjective, claim: SignClaim | None, seed, share: float = 1.0) -> Minimum:
        """The minimisation, or what the checkpoint being resumed has of it (finished, or its search to continue)."""
        index, cp = self.calls, self.checkpoint
        self.calls += 1
        claim_data = None if claim is None else [claim.threshold, claim.strict, claim.stop]
        key = json.dumps(
            dict(objective=objective.spec(), claim=claim_data, gap=self.gap, keep=self.keep), sort_keys=True
        )
        saved = cp.lookup(index, key, objective.charts()) if cp is not None else None
        if isinstance(saved, Minimum):
            m = saved
        else:
            m = minimise(
                objective,
                gap=self.gap,
                claim=claim,
                upper=self._seed(objective, seed),
                max_boxes=max(1, int(share * self.max_boxes)),
                seconds=self._seconds(saved, share),
                keep=self.keep,
                form=self.form,
                kernel=self.kernel,
                executor_map=self.executor_map,
                workers=self.workers,
                resume=saved,
                checkpoint=None if cp is None else (lambda search: cp.progress(index, key, search)),
                checkpoint_every=5.0 if cp is None else cp.every,
            )
        if cp is not None:
            cp.finished(index, key, m)
        return m

    def _seconds(self, resumed: Search | None, share: float = 1.0) -> float:
        """This minimisation's budget (counted over a ``resumed`` search's earlier runs): ``share`` of
        ``seconds``, and no more than is left before the deadline."""
        if self.deadline is None:
            return share * self.seconds
        spent = resumed.elapsed if resumed is not None else 0.0
        return max(0.0, min(share * self.seconds, spent + self.deadline - time.perf_counter()))

    def point_of(self, objective: ConstantObjective, m: Minimum) -> tuple | None:
        """The point of ``R^r`` or ``R^{r+1}`` where ``m``'s best value was attained (a chart of no parameters,
        as at ``r = 1``, is one point)."""
        if not m.chart:
            return None
        chart = next(c for c in objective.charts() if c.label == m.chart)
        return tuple(float(x) for x in chart.point(np.asarray(m.point)))

    def record(self, objective: ConstantObjective, m: Minimum, statement: str) -> Proof:
        sign = -1.0 if objective.sense is Sense.MAX else 1.0
        bound = sign * m.lower if np.isfinite(m.lower) else None
        best = sign * m.upper if np.isfinite(m.upper) else None
        gap = m.gap if bound is not None and best is not None else None
        return Proof(
            constant=objective.name,
            statement=statement,
            outcome=m.outcome,
            bound=bound,
            best=best,
            gap=gap,
            boxes=m.boxes,
            seconds=m.seconds,
            point=self.point_of(objective, m),
            chart=m.chart or None,
            open_leaves=m.open_leaves,
            worst=self.worst_of(objective, m),
        )

    def worst_of(self, objective: ConstantObjective, m: Minimum) -> dict | None:
        """Where an unfinished proof's bound comes from (:attr:`Proof.worst`), in the constant's own sense."""
        w = m.worst
        if w is None:
            return None
        sign = -1 if objective.sense is Sense.MAX else 1
        chart = next(c for c in objective.charts() if c.label == w.chart)
        found = dict(chart=w.chart, lo=list(w.lo), hi=list(w.hi), bound=sign * w.bound)
        if w.point:
            with mpmath.workdps(50):  # the sign too: at the default precision it would round to 53 bits
                exact = objective.exact(chart, w.point)
                value = mpmath.nstr(sign * exact, 50) if mpmath.isfinite(exact) else "undefined"
            found.update(params=list(w.point), point=[float(x) for x in chart.point(np.asarray(w.point))], value=value)
        return found
