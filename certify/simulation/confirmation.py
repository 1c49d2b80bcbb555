"""Confirmation of a certificate by simulation (docs/theory.md §8).

The certificate's constants enter as plain numbers: ``A`` (of ``W``),
``d_prime`` (the decay ``Wdot <= -d' W^{2/3}`` of the perturbed loop; ``d``
itself for the pure chain), ``time_scale`` (the time scale the loop runs at), and for
Theorem 3 ``c2 = max_S |d_xi W| / W^{2/3}`` and ``v1 = sup_S |d_r V1|``.

In scaled time ``tau = lambda t``, ``Wdot <= -d' W^{2/3}`` integrates to
``W^{1/3}(tau) <= W^{1/3}(0) - d' tau / 3``; in original time the envelope is
``W^{1/3}(0) - (d' lambda / 3) t`` and the settling bound ``3 W^{1/3}(0) / (d' lambda)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from certify.simulation.integrators import Simulation, simulate
from certify.simulation.loops import ClosedLoop
from certify.theorems.theorem2 import settling_time_bound
from certify.theorems.theorem3 import reset_jump, reset_margin
from controllers import InvalidParameterError, components
from controllers.host import host_terms
from controllers.validation import check_positive

__all__ = [
    "EnvelopeCheck",
    "SettlingCheck",
    "CompensationCheck",
    "ResetCheck",
    "LambdaSearch",
    "certificate_root",
    "settling_times",
    "converged",
    "settled_floor",
    "check_envelope",
    "check_settling",
    "check_compensation",
    "check_resets",
    "bisect_lambda",
    "loop_root",
]

HOLD = 0.1  # a converged trajectory stays below the tolerance over at least this fraction of the horizon


def _readonly(**arrays):
    for a in arrays.values():
        a.setflags(write=False)
    return arrays


def _require_extended_state(sim: Simulation):
    if sim.loop.kind == "pure":
        raise InvalidParameterError("the pure loop has no extended state: `W` applies to the HOST loops only.")


def certificate_root(sim: Simulation, A: float, X=None, t=None) -> np.ndarray:
    """``W^{1/3}`` of the scaled extended state ``(D_lambda z, xi)`` (``ST-LF``), ``(m, N)``.

    At the recorded nodes, or at states ``X`` (``(..., n)``) and times ``t`` if given. The
    cube root keeps the sign: a negative value shows ``A <= A_pos`` (``W`` not positive).
    """
    _require_extended_state(sim)
    if X is None:
        X, t = sim.solution.X, sim.t[:, None]
    return loop_root(sim.loop, A, X, t)


def loop_root(loop, A: float, X, t) -> np.ndarray:
    """``W^{1/3}`` of ``loop``'s scaled extended state at its states ``X`` (``(..., r + 1)``) and times ``t``."""
    x = loop.extended_state(t, X)
    r = loop.r
    with np.errstate(all="ignore"):
        chain = loop.controller.terms(components(x[..., :r])).chain
        return np.cbrt(host_terms(chain, x[..., r], loop.gains).W(check_positive("A", A)))


def settling_times(t: np.ndarray, z: np.ndarray, *, tol: float) -> np.ndarray:
    """Per trajectory, the first recorded time after which ``max_i |z_i| < tol`` at every record; NaN if
    the last record is not below ``tol`` (``t`` (m,), ``z`` (m, N, r) -> (N,))."""
    above = ~(np.max(np.abs(z), axis=-1) < check_positive("tol", tol))  # NaN counts as above
    m = above.shape[0]
    last = m - 1 - np.argmax(above[::-1], axis=0)
    out = np.where(above.any(axis=0), t[np.minimum(last + 1, m - 1)], t[0])
    return np.where(above[-1], np.nan, out)


def settled_floor(sim: Simulation, *, tol: float) -> np.ndarray:
    """Per trajectory on its discretisation floor at the end (docs/theory.md §8, §8.1), the largest
    ``max_i |z_i|`` over the last ``HOLD / 2`` of the horizon (for Theorem 3, just before the resets of the last
    ``HOLD`` and at the horizon, where :func:`converged` looks); NaN for the others. On its floor: converged, or,
    with a scaled step, below its ``rho_min`` at those records (the step fixed at its finest: the floor law's
    regime, where a floor above the tolerance keeps it from settling); and no longer decaying (that level at
    least half the one over the twentieth before; Theorem 3's loop, re-excited at each reset, is taken as is)."""
    sol, r = sim.solution, sim.loop.r
    late = sol.t >= (1 - HOLD / 2) * sol.horizon
    if sim.loop.kind == "theorem3":
        resets = sol.jump_times >= (1 - HOLD) * sol.horizon
        z = np.concatenate([sol.X_before_jump[resets, :, :r], sim.z[-1:]])
    else:
        z = sim.z[late]
    level = np.max(np.abs(z), axis=(0, 2))
    before = (sol.t >= (1 - HOLD) * sol.horizon) & ~late
    stalled = level >= 0.5 * np.max(np.abs(sim.z[before]), axis=(0, 2), initial=0.0)  # no longer decaying
    if sim.loop.kind == "theorem3":  # re-excited at every reset: the level before the resets is the floor
        stalled = np.ones_like(level, dtype=bool)
    on_floor = converged(sim, tol=tol)
    if sol.step is not None:
        with np.errstate(invalid="ignore"):
            rho = sim.loop.homogeneous_radius(sol.t[late][:, None], sol.X[late])
        on_floor |= np.all(rho < sol.step.rho_min, axis=0)
    return np.where(on_floor & stalled, level, np.nan)


def converged(sim: Simulation, *, tol: float) -> np.ndarray:
    """Per trajectory: the loop reached ``max_i |z_i| < tol`` and stays there.

    Settled before the last ``HOLD`` fraction of the horizon; for Theorem 3, whose
    resets leave the origin again when ``phi`` does not vanish at them (docs/theory.md §4),
    below ``tol`` just before every reset of that last fraction and at the horizon.
    """
    sol = sim.solution
    if sim.loop.kind != "theorem3":
        settle = settling_times(sol.t, sim.z, tol=tol)
        return settle <= (1 - HOLD) * sol.horizon
    late = sol.jump_times >= (1 - HOLD) * sol.horizon
    z = np.concatenate([sol.X_before_jump[late, :, : sim.loop.r], sim.z[-1:]])
    return np.all(np.max(np.abs(z), axis=-1) < tol, axis=0)


@dataclass(frozen=True)
class EnvelopeCheck:
    """``W^{1/3}(t) <= W^{1/3}(0) - (d' lambda / 3) t`` until ``W^{1/3}`` first reaches ``floor``.

    ``max_violation`` (N,): the largest ``W^{1/3} - envelope`` over the checked
    records (``<= 0`` when respected; ``inf`` for a trajectory that diverged);
    ``checked_until`` (N,): the time the check stopped.
    """

    floor: float
    max_violation: np.ndarray
    checked_until: np.ndarray
    ok: np.ndarray

    @property
    def worst(self) -> float:
        return float(np.max(self.max_violation))


def check_envelope(
    t: np.ndarray, root: np.ndarray, *, d_prime: float, time_scale: float, floor: float
) -> EnvelopeCheck:
    """The decay envelope (docs/theory.md §8 (i)) for ``root = W^{1/3}`` at times ``t`` (``(m,)``, ``(m, N)``).

    ``floor`` is the discretisation floor (``W^{1/3}`` of order ``lambda h`` for Euler,
    docs/theory.md §8): records from the first one at or below it are not checked.
    """
    rate = check_positive("d_prime", d_prime) * check_positive("time_scale", time_scale) / 3
    envelope = root[0] - rate * t[:, None]
    reached = root <= floor
    first = np.where(reached.any(axis=0), np.argmax(reached, axis=0), t.size)
    checked = np.arange(t.size)[:, None] < first
    excess = np.where(np.isnan(root), np.inf, root - envelope)
    worst = np.max(np.where(checked, excess, -np.inf), axis=0)
    until = t[np.minimum(first, t.size - 1)]
    return EnvelopeCheck(floor=floor, **_readonly(max_violation=worst, checked_until=until, ok=worst <= 0))


@dataclass(frozen=True)
class SettlingCheck:
    """Observed settling time (tolerance ``tol``) against ``3 W^{1/3}(x0) / (d' lambda)``
    (docs/theory.md §3, §8 (ii))."""

    tol: float
    observed: np.ndarray
    bound: np.ndarray
    ok: np.ndarray


def check_settling(
    t: np.ndarray, z: np.ndarray, root0: np.ndarray, *, d_prime: float, time_scale: float, tol: float
) -> SettlingCheck:
    """``z`` (m, N, r) in original coordinates, ``root0 = W^{1/3}`` of the scaled initial extended state (N,)."""
    observed = settling_times(t, z, tol=tol)
    bound = settling_time_bound(root0, check_positive("d_prime", d_prime), check_positive("time_scale", time_scale))
    return SettlingCheck(tol=tol, **_readonly(observed=observed, bound=bound, ok=observed <= bound))


@dataclass(frozen=True)
class CompensationCheck:
    """``u + phi/gamma`` (docs/theory.md §8 (iii)): its largest modulus over the records from ``after`` on,
    and at the end."""

    after: np.ndarray
    max_residual: np.ndarray
    final_residual: np.ndarray


def check_compensation(sim: Simulation, *, after: np.ndarray) -> CompensationCheck:
    """The residual of ``u -> -phi/gamma`` from the times ``after`` (N,) on (NaN where ``after`` is NaN)."""
    if sim.loop.scenario is None:
        raise InvalidParameterError("`u + phi/gamma` applies to the perturbed loops only.")
    gamma, phi = sim.loop.plant(sim.t[:, None])  # (m, 1), or (m, N) when each trajectory has its own phases
    residual = np.abs(sim.control() + phi / gamma)
    late = sim.t[:, None] >= np.asarray(after)[None, :]
    worst = np.max(np.where(late, residual, -np.inf), axis=0)
    worst = np.where(np.isnan(after), np.nan, worst)
    return CompensationCheck(
        **_readonly(after=np.asarray(after, dtype=float).copy(), max_residual=worst, final_residual=residual[-1].copy())
    )


@dataclass(frozen=True)
class ResetCheck:
    """The resets of Theorem 3 against docs/theory.md §4.

    At a reset ``xi`` jumps by ``|Dxi| <= (gamma_M/gamma_d) kI v1 h`` (``xi_jump_bound``)
    and ``W^{1/3}`` by at most ``(c2/3)`` times that (``root_jump_bound``); as ``W^{1/3}``
    decreases between resets, the excursion over the following period (the largest
    ``W^{1/3}`` recorded in ``[t_n, t_{n+1})``) is at most ``root_before + root_jump_bound``.
    ``m_R = d' - c2 (gamma_M/gamma_d) kI v1`` is the margin of condition (R).
    Arrays are ``(k, N)`` over the ``k`` reset instants ``times``.
    """

    times: np.ndarray
    xi_jump: np.ndarray
    xi_jump_bound: float
    root_before: np.ndarray
    root_after: np.ndarray
    root_jump_bound: float
    excursion: np.ndarray
    ok: np.ndarray
    m_R: float


def check_resets(sim: Simulation, *, A: float, d_prime: float, c2: float, v1: float, slack: float = 0.0) -> ResetCheck:
    """Check every reset of a ``theorem3`` simulation; ``slack`` absorbs the discretisation floor."""
    loop, sol = sim.loop, sim.solution
    if loop.kind != "theorem3":
        raise InvalidParameterError("`check_resets` applies to the theorem3 loop only.")
    bounds, kI = loop.scenario.bounds, loop.gains.kI
    xi_bound = reset_jump(bounds, kI, check_positive("v1", v1), loop.reset_period)
    root_bound = check_positive("c2", c2) / 3 * xi_bound
    t = sol.jump_times[:, None]
    before, after = sol.X_before_jump, sol.X[np.isin(sol.t, sol.jump_times)]
    xi_jump = np.abs(loop.extended_state(t, after)[..., loop.r] - loop.extended_state(t, before)[..., loop.r])
    root_before, root_after = certificate_root(sim, A, before, t), certificate_root(sim, A, after, t)
    root = certificate_root(sim, A)
    period = np.searchsorted(sol.jump_times, sol.t, side="right") - 1  # the reset each record follows
    excursion = (
        np.stack([np.max(root[period == k], axis=0) for k in range(sol.jump_times.size)])
        if t.size
        else np.empty((0, root.shape[1]))
    )
    ok = (xi_jump <= xi_bound * (1 + 1e-12)) & (excursion <= root_before + root_bound + slack)
    m_R = reset_margin(d_prime, c2, bounds, kI=kI, v1=v1)
    arrays = _readonly(
        times=sol.jump_times.copy(),
        xi_jump=xi_jump,
        root_before=root_before,
        root_after=root_after,
        excursion=excursion,
        ok=ok,
    )
    return ResetCheck(**arrays, xi_jump_bound=xi_bound, root_jump_bound=root_bound, m_R=float(m_R))


@dataclass(frozen=True)
class LambdaSearch:
    """The empirical time scale (docs/theory.md §8 (iv)).

    ``converged_at_lam0``: every trajectory converged at the certified ``lam0``.
    ``lam_emp``: the smallest ``lambda`` tried at which every trajectory converged,
    ``lam_fail`` the largest tried below it at which one did not (None if none
    failed down to ``lam_min``); ``ratio = lam0 / lam_emp``. ``trials``: ``(lambda,
    fraction converged)`` in the order tried.
    """

    lam0: float
    converged_at_lam0: bool
    lam_emp: float | None
    lam_fail: float | None
    ratio: float | None
    trials: tuple


def bisect_lambda(
    make_loop: Callable[[float], ClosedLoop],
    z0,
    *,
    lam0: float,
    lam_min: float,
    tau_horizon: float,
    tau_step: float,
    tol: float,
    iterations: int = 8,
    method: str = "euler",
    workers: int = 1,
    engine=None,
    measured: dict | None = None,
) -> LambdaSearch:
    """Geometric bisection on ``lambda`` in ``[lam_min, lam0]`` for the smallest scale at which the batch ``z0``
    still converges (assumes convergence is monotone in ``lambda``).

    Each trial runs ``make_loop(lambda)`` with step ``tau_step / lambda`` up to
    ``tau_horizon / lambda``: the same step and horizon in scaled time, so that the
    trials differ only in the perturbation the scaled loop sees. ``measured`` maps a ``lambda``
    to the fraction of the batch already found converging in that very trial (it is not run again).
    ``workers``, ``engine``: where each trial's batch is integrated (:func:`~certify.simulation.loops.integrate`).
    """
    lam0, lam_min = check_positive("lam0", lam0), check_positive("lam_min", lam_min)
    if lam_min >= lam0:
        raise InvalidParameterError(f"`lam_min` must be below `lam0`, got {lam_min} >= {lam0}.")
    trials = []

    def fraction(time_scale):
        if measured and time_scale in measured:
            trials.append((time_scale, float(measured[time_scale])))
            return trials[-1][1]
        sim = simulate(
            make_loop(time_scale),
            z0,
            horizon=tau_horizon / time_scale,
            h=tau_step / time_scale,
            method=method,
            workers=workers,
            engine=engine,
            progress=False,
        )
        f = float(np.mean(converged(sim, tol=tol)))
        trials.append((time_scale, f))
        return f

    at_lam0 = fraction(lam0) == 1.0
    if not at_lam0:
        return LambdaSearch(lam0, False, None, lam_fail=None, ratio=None, trials=tuple(trials))
    good, bad = lam0, lam_min
    if fraction(lam_min) == 1.0:
        return LambdaSearch(lam0, True, lam_min, lam_fail=None, ratio=lam0 / lam_min, trials=tuple(trials))
    for _ in range(iterations):
        mid = float(np.sqrt(good * bad))
        if fraction(mid) == 1.0:
            good = mid
        else:
            bad = mid
    return LambdaSearch(lam0, True, good, lam_fail=bad, ratio=lam0 / good, trials=tuple(trials))
