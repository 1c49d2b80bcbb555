"""Admissible tunings, found the way Hong's proof builds them: level by level.

At level ``k < r`` the *truncated* Lyapunov condition is ``V1dot < 0`` on the
manifold ``z_{k+1} = v_k(z_1..z_k)``, ``z_{k+2} = ... = z_r = 0``, where every
error ``w_j`` (``j > k``) vanishes, so ``V1dot`` is ``V0^{lam-1}`` times the
derivative of ``W_1 + ... + W_k`` along the chain of order ``k`` closed by
``v_k``; it is necessary for H1 and does not depend on ``l_{k+1}, ..., l_r``.
Each ``l_k`` is the smallest value on a geometric grid, refined by bisection,
whose truncated margin (:func:`truncated_margin`) on samples is at least a
fraction of the best margin on the grid: a level tuned with no margin leaves
nothing for the next one; ``l_r`` is
chosen the same way for the full H1. Then ``kP, kI`` are picked on a grid for
the objective, and the result is checked (rigorously where the budget allows).
A tuning whose certificate is refuted is never returned.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from certify.core.conditions import h1_ratio
from certify.core.results import CheckResult, Status
from certify.core.sphere import subsphere_points
from certify.core.workers import Engine
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions, check_h1, check_integral_gains
from certify.synthesis.cutting_planes import SynthesisOptions, synthesise
from controllers import Weights, make_controller
from controllers.plants import PAPER_PLANT, PlantBounds
from controllers.validation import InvalidParameterError, check_order, check_positive

from .api import prove_sampled

__all__ = ["TuningOptions", "Tuning", "admissible_tuning", "truncated_ratio", "truncated_margin"]

OBJECTIVES = ("lambda0", "decay")


@dataclass(frozen=True)
class TuningOptions:
    """``objective``: ``lambda0`` (smallest Theorem 2 scale) or ``decay`` (largest ``d``); ``engine``: an open
    :class:`~certify.core.workers.Engine` (a Dask cluster; its opener closes it) for the final rigorous check."""

    objective: str = "lambda0"
    seconds: float = 300.0
    start: tuple | None = None  # a starting tuning l_1..l_r (lower bounds for the search)
    max_gain: float = 1e9
    margin_fraction: float = 0.5  # each l_k needs this fraction of the best truncated margin of its level
    samples: int = 20_000
    seed: int = 0
    kP_grid: tuple = (1.0, 1.5, 2.0)
    kI_grid: tuple = (0.25, 0.5, 1.0, 2.0)
    rigorous: bool = True
    rigorous_seconds: float | None = None  # per claim and chart of the final check (None: a tenth of what is left)
    lyapunov: str = "hong"  # or "synthesised": only l_r is searched, the other gains are `start`'s
    synthesis: SynthesisOptions = SynthesisOptions()
    engine: Engine | None = None

    def __post_init__(self):
        if self.lyapunov not in ("hong", "synthesised"):
            raise InvalidParameterError(f"`lyapunov` must be hong or synthesised, got {self.lyapunov!r}.")
        if self.objective not in OBJECTIVES:
            raise InvalidParameterError(f"`objective` must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}.")
        CheckOptions(samples=self.samples, seed=self.seed)  # validates `samples` and `seed`
        check_positive("seconds", self.seconds)
        check_positive("max_gain", self.max_gain)
        if not 0 < self.margin_fraction <= 1:
            raise InvalidParameterError(f"`margin_fraction` must lie in (0, 1], got {self.margin_fraction!r}.")
        if self.start is not None:
            start = [check_positive(f"start[{i}]", g) for i, g in enumerate(self.start)]
            if max(start, default=1.0) > self.max_gain:  # each level searches from its start up to max_gain
                raise InvalidParameterError(f"`max_gain` must be at least every gain of `start`, got {self.max_gain}.")
        elif self.max_gain < 1:
            raise InvalidParameterError(f"`max_gain` must be at least the default start 1, got {self.max_gain}.")


@dataclass(frozen=True)
class Tuning:
    """An admissible tuning (or why none was found) and the certificate it carries."""

    found: bool
    gains: tuple | None
    kP: float | None
    kI: float | None
    lam: float | None
    certificate: CheckResult | None
    levels: tuple  # per level: (k, l_k, truncated margin); synthesised family: ((r, l_r, LP margin eta),)
    seconds: float
    message: str


def truncated_ratio(controller_name: str, r: int, gains, k: int, zk: np.ndarray) -> np.ndarray:
    """``V1dot / V1^{1/2}`` on the level-``k`` manifold at the points ``zk`` (all negative: the condition holds)."""
    ctrl = make_controller(controller_name, r, gains)
    n = len(zk)
    z = np.zeros((n, r))
    z[:, :k] = zk
    if k < r:
        padded = z.copy()
        z[:, k] = ctrl.terms(tuple(padded.T)).v[k - 1]
    ratio = h1_ratio(ctrl.terms(tuple(z.T)))
    return ratio[np.isfinite(ratio)]


def truncated_margin(ratio: np.ndarray) -> float:
    """``-max(ratio) / median(|ratio|)``: positive when the condition holds, scale-free."""
    return float(-np.max(ratio) / np.median(np.abs(ratio)))


def _smallest_gain(margin_of, low: float, high: float, fraction: float) -> tuple[float, float] | None:
    """Smallest gain ``g >= low`` whose margin is at least ``fraction`` of the best margin on the grid
    ``low * 2^j <= high``, refined by bisection on the grid step; ``(g, margin)``, or ``None`` if no
    grid gain has a positive margin."""
    grid = low * 2.0 ** np.arange(int(np.log2(high / low)) + 1)
    margins = np.array([margin_of(g) for g in grid])
    best = margins.max()
    if not best > 0:
        return None
    j = int(np.flatnonzero(margins >= fraction * best)[0])
    if j == 0:
        return grid[0], margins[0]
    lo, hi, m_hi = grid[j - 1], grid[j], margins[j]
    for _ in range(6):
        mid = np.sqrt(lo * hi)
        m = margin_of(mid)
        lo, hi, m_hi = (lo, mid, m) if m >= fraction * best else (mid, hi, m_hi)
    return hi, m_hi


def admissible_tuning(
    order: int, controller: str = "hong", plant: PlantBounds = PAPER_PLANT, options: TuningOptions = TuningOptions()
) -> Tuning:
    """Gains ``l``, ``kP``, ``kI`` and a scale ``lambda`` whose certificate is not refuted."""
    r = check_order(order)
    start = time.perf_counter()
    rng = np.random.default_rng(options.seed)
    gains = list(options.start) if options.start is not None else [1.0] * r
    if len(gains) != r:
        raise InvalidParameterError(f"`start` must have r = {r} gains, got {len(gains)}.")
    if options.lyapunov == "synthesised":
        return _synthesised_tuning(r, controller, gains, plant, options, start)
    levels = []
    for k in range(2, r + 1):
        zk = subsphere_points(Weights(r).p[:k], options.samples, rng)

        def margin_of(g, k=k, zk=zk):
            if time.perf_counter() - start > options.seconds:
                raise TimeoutError
            return truncated_margin(truncated_ratio(controller, r, gains[: k - 1] + [g] + gains[k:], k, zk))

        try:
            found = _smallest_gain(margin_of, gains[k - 1], options.max_gain, options.margin_fraction)
        except TimeoutError:
            return Tuning(
                False,
                None,
                None,
                None,
                None,
                None,
                tuple(levels),
                time.perf_counter() - start,
                f"time budget spent at level {k}",
            )
        if found is None:
            return Tuning(
                False,
                None,
                None,
                None,
                None,
                None,
                tuple(levels),
                time.perf_counter() - start,
                f"no gain l_{k} <= {options.max_gain:g} satisfies the level-{k} condition",
            )
        gains[k - 1] = float(found[0])
        levels.append((k, float(found[0]), float(found[1])))
    check = CheckOptions(samples=options.samples, seed=options.seed)
    while check_h1(r, controller, gains, check).status is Status.REFUTED:  # the thorough sampler found more
        gains[-1] *= 2
        if gains[-1] > options.max_gain or time.perf_counter() - start > options.seconds:
            return Tuning(
                False,
                None,
                None,
                None,
                None,
                None,
                tuple(levels),
                time.perf_counter() - start,
                f"H1 still refuted on the samples at l_{r} = {gains[-1] / 2:g}",
            )
    return _integral_gains(r, controller, gains, plant, options, levels, start)


def _synthesised_tuning(r, controller, gains, plant, options, start) -> Tuning:
    """The smallest ``l_r`` (doubling from ``start``'s, then 4 geometric bisection steps) for which a
    synthesised ``V`` is found, then the integral gains for it."""
    found = {}

    def synthesis_at(g):
        if time.perf_counter() - start > options.seconds:
            raise TimeoutError
        found[g] = synthesise(make_controller(controller, r, gains[:-1] + [g]), options.synthesis)
        return found[g].status == "found"

    g, low = gains[-1], None
    try:
        while not synthesis_at(g):
            low, g = g, 2 * g
            if g > options.max_gain:
                return Tuning(
                    False,
                    None,
                    None,
                    None,
                    None,
                    None,
                    (),
                    time.perf_counter() - start,
                    f"no synthesised V for l_{r} <= {options.max_gain:g}",
                )
        for _ in range(4 if low is not None else 0):
            mid = float(np.sqrt(low * g))
            low, g = (low, mid) if synthesis_at(mid) else (mid, g)
    except TimeoutError:
        if not any(s.status == "found" for s in found.values()):
            return Tuning(
                False,
                None,
                None,
                None,
                None,
                None,
                (),
                time.perf_counter() - start,
                f"time budget spent searching l_{r}",
            )
        g = min(k for k, s in found.items() if s.status == "found")
    gains[-1] = g
    levels = ((r, g, found[g].eta),)
    return _integral_gains(r, controller, gains, plant, options, levels, start, found[g])


def _score(result: CheckResult, objective: str) -> float:
    if result.theorem1.status in (Status.REFUTED, Status.NOT_APPLICABLE) or result.theorem1.d is None:
        return np.inf
    if objective == "decay":
        return -result.theorem1.d
    lam = result.theorem2.lambda0
    return np.inf if lam is None else lam


def _integral_gains(r, controller, gains, plant, options, levels, start, synthesis=None) -> Tuning:
    check = CheckOptions(samples=options.samples, seed=options.seed)
    family = dict(lyapunov=options.lyapunov, synthesis=synthesis) if synthesis is not None else {}
    grid = [(kP, kI) for kP in options.kP_grid for kI in options.kI_grid]
    results = check_integral_gains(r, controller, gains, grid, plant, check, **family)  # H1-H3 sampled once
    best = None
    for (kP, kI), res in zip(grid, results):
        score = _score(res, options.objective)
        if best is None or score < best[0]:
            best = (score, kP, kI, res)
    score, kP, kI, res = best
    if not np.isfinite(score):
        return Tuning(
            False,
            None,
            None,
            None,
            None,
            res,
            tuple(levels),
            time.perf_counter() - start,
            "the level-by-level gains do not satisfy H1 on the samples",
        )
    if options.rigorous:
        left = max(options.seconds - (time.perf_counter() - start), 10.0)
        seconds = left / 10 if options.rigorous_seconds is None else options.rigorous_seconds
        rigor = RigorOptions(seconds=seconds, progress=False, engine=options.engine)
        res = prove_sampled(res, plant, rigor)[0]  # the grid's sampled result, not sampled again
        if res.hypotheses.H1.status is Status.REFUTED or res.theorem1.status is Status.REFUTED:
            return Tuning(
                False,
                None,
                None,
                None,
                None,
                res,
                tuple(levels),
                time.perf_counter() - start,
                "the rigorous stage refuted the sampled tuning",
            )
    lam = res.theorem2.lambda0
    return Tuning(
        True,
        tuple(gains),
        kP,
        kI,
        lam,
        res,
        tuple(levels),
        time.perf_counter() - start,
        "certified" if res.holds and res.rigorous is not None else "sampled (not proved)",
    )
