"""The optimiser of the tuning search: differential evolution over log-gains (scipy.optimize).

The search variables are ``log l_2, ..., log l_r, log kP, log kI`` (``l_1`` stays the start's: the time
scale ``lambda`` already absorbs one degree of freedom of the gains, paper Theorem 2) and ``log a``, with
``A = (1 + a) max(A_pos, A_dec)``: the ``A`` that maximises ``d`` is rarely the one a plant's theorem needs
(docs/theory.md §5.1, §5.3). Each generation is
one batch of independent candidates, evaluated through ``executor_map(evaluate, candidates)``
(:mod:`.candidates`): a local process pool by default, any engine with a ``map``. Differential evolution is
seeded and its population is evaluated in deferred mode, so a search with the same seed, samples and
generations returns the same result whatever the executor; the time budget only cuts generations short.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import differential_evolution

from certify.core.progress import Progress

from .candidates import Candidate, Evaluation, evaluate, score

__all__ = ["SearchSpace", "SearchRun", "search"]


@dataclass(frozen=True)
class SearchSpace:
    """The box of the search in the original variables: ``gains[k]`` in ``[low, high]`` for ``k >= 1``,
    ``kP`` in ``kP_range`` (``>= 1``, Theorem 1), ``kI`` in ``kI_range``, ``A_above`` (``a`` of the module
    docstring) in ``A_range``; the template gives the rest."""

    template: Candidate
    gain_ranges: tuple
    kP_range: tuple = (1.0, 10.0)
    kI_range: tuple = (1e-3, 1e4)
    A_range: tuple = (1e-2, 1e2)

    def bounds(self) -> list[tuple[float, float]]:
        ranges = [*self.gain_ranges, self.kP_range, self.kI_range, self.A_range]
        return [(float(np.log(lo)), float(np.log(hi))) for lo, hi in ranges]

    def candidate(self, x) -> Candidate:
        """The candidate at the point ``x`` of log-variables (rounded to 4 significant digits)."""
        values = [float(f"{v:.4g}") for v in np.exp(np.asarray(x, dtype=float))]
        gains = (self.template.gains[0], *values[:-3])
        return replace(self.template, gains=gains, kP=max(values[-3], 1.0), kI=values[-2], A_above=values[-1])

    def point(self, candidate: Candidate) -> np.ndarray:
        """The log-variables of ``candidate``, clipped into the box (``A_above`` unset: the box's top)."""
        above = candidate.A_above if candidate.A_above is not None else self.A_range[1]
        x = np.log([*candidate.gains[1:], candidate.kP, candidate.kI, above])
        lo, hi = np.array(self.bounds()).T
        return np.clip(x, lo, hi)


@dataclass(frozen=True)
class SearchRun:
    """Every candidate evaluated, in order, and how the search ended."""

    evaluations: tuple
    generations: int
    seconds: float
    stopped: str


def search(
    space: SearchSpace,
    theorem: str,
    objective: str,
    *,
    executor_map: Callable,
    seed: int,
    generations: int,
    population: int,
    deadline: float,
    start: Candidate | None = None,
    progress: bool = False,
) -> SearchRun:
    """Minimise :func:`~.candidates.score` for ``theorem`` and ``objective`` by differential evolution.

    ``population``: candidates per generation per variable (scipy's ``popsize``); ``start``: a candidate in
    the first generation; ``deadline``: a ``time.perf_counter()`` after which no generation starts;
    ``progress``: one line on stderr per generation evaluated.
    """
    clock = time.perf_counter()
    history: list[Evaluation] = []
    generation = [0]
    label = f"tuning search for {theorem} (sampled; objective {objective})"
    bar = Progress(label, generations + 1, enabled=progress, estimate=False)

    def batch(_, points):  # scipy's `workers`: map the objective over a generation
        candidates = [space.candidate(x) for x in points]
        found = list(executor_map(evaluate, candidates))
        history.extend(found)
        bar.advance(note=_generation_note(found, history, theorem, objective))
        return [score(e, theorem, objective) for e in found]

    def stop(intermediate_result):  # scipy passes the best so far under this name
        generation[0] += 1
        return time.perf_counter() > deadline

    x0 = None if start is None else space.point(start)
    result = differential_evolution(
        lambda x: score(evaluate(space.candidate(x)), theorem, objective),
        space.bounds(),
        x0=x0,
        seed=seed,
        maxiter=generations,
        popsize=population,
        workers=batch,
        updating="deferred",
        polish=False,
        init="latinhypercube",
        tol=1e-3,
        callback=stop,
    )
    bar.close()
    stopped = "time budget" if time.perf_counter() > deadline else ("converged" if result.success else "generations")
    return SearchRun(tuple(history), generation[0], time.perf_counter() - clock, stopped)


def _generation_note(found, history, theorem: str, objective: str) -> str:
    """How many of a generation's candidates satisfy ``theorem`` on the samples, and the best objective yet."""
    holds = sum(objective in e.best.get(theorem, {}) for e in found)
    values = [e.best[theorem][objective][0] for e in history if objective in e.best.get(theorem, {})]
    best = f"best {objective} so far {min(values):.4g}" if values else "none so far"
    return f"{holds} of {len(found)} candidates satisfy it on the samples, {best}"
