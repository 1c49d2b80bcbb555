"""Gains found the way Hong's proof builds them: level by level (the start of the tuning search).

At level ``k < r`` the *truncated* Lyapunov condition is ``V1dot < 0`` on the
manifold ``z_{k+1} = v_k(z_1..z_k)``, ``z_{k+2} = ... = z_r = 0``, where every
error ``w_j`` (``j > k``) vanishes, so ``V1dot`` is ``V0^{lam-1}`` times the
derivative of ``W_1 + ... + W_k`` along the chain of order ``k`` closed by
``v_k``; it is necessary for H1 and does not depend on ``l_{k+1}, ..., l_r``.
Each ``l_k`` is the smallest value on a geometric grid, refined by bisection,
whose truncated margin (:func:`truncated_margin`) on samples is at least a
fraction of the best margin on the grid: a level tuned with no margin leaves
nothing for the next one; ``l_r`` is doubled until H1 holds on the samples.
"""

from __future__ import annotations

import time

import numpy as np

from certify.core.results import Status
from certify.core.sphere import subsphere_points
from certify.sampled.stage import CheckOptions, check_h1
from certify.theorems.hypotheses import h1_ratio
from controllers import Weights, make_controller

__all__ = ["level_gains", "truncated_ratio", "truncated_margin"]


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


def level_gains(
    order: int,
    controller: str,
    start,
    *,
    samples: int,
    seed: int,
    max_gain: float,
    fraction: float = 0.5,
    deadline: float = float("inf"),
) -> tuple[list | None, tuple, str]:
    """Gains ``l`` from ``start`` (lower bounds), level by level, then ``l_r`` doubled until H1 holds on
    ``samples``. **Returns:** ``(gains or None, levels, message)``; ``levels``: ``(k, l_k, truncated margin)``."""
    r, gains, levels = order, list(start), []
    rng = np.random.default_rng(seed)
    for k in range(2, r + 1):
        zk = subsphere_points(Weights(r).p[:k], samples, rng)

        def margin_of(g, k=k, zk=zk):
            if time.perf_counter() > deadline:
                raise TimeoutError
            return truncated_margin(truncated_ratio(controller, r, gains[: k - 1] + [g] + gains[k:], k=k, zk=zk))

        try:
            found = _smallest_gain(margin_of, gains[k - 1], max_gain, fraction)
        except TimeoutError:
            return None, tuple(levels), f"time budget spent at level {k}"
        if found is None:
            return None, tuple(levels), f"no gain l_{k} <= {max_gain:g} satisfies the level-{k} condition"
        gains[k - 1] = float(found[0])
        levels.append((k, float(found[0]), float(found[1])))
    check = CheckOptions(samples=samples, seed=seed)
    while check_h1(r, controller, gains, check).status is Status.REFUTED:  # the thorough sampler found more
        gains[-1] *= 2
        if gains[-1] > max_gain or time.perf_counter() > deadline:
            return None, tuple(levels), f"H1 still refuted on the samples at l_{r} = {gains[-1] / 2:g}"
    return gains, tuple(levels), "level by level"
