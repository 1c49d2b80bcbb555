"""Closed loops of the paper and fixed-step batch integrators (docs/theory.md §2-5 and 8).

**Loops.** The state in original time ``t`` is ``X = (z_1, ..., z_r, eta)``,
``eta`` the integral term of the control (the pure loop has no ``eta``). With
``y = D_lambda z`` (docs/theory.md §0) and ``(u0, d_r V1) = controller.feedback(y)``:

==========  =========================================================  ==========================
kind        control ``u`` and integral                                 plant ``z_r'``
==========  =========================================================  ==========================
pure        ``u = u0(y)``                                               ``u``
host        ``u = kP u0(y) + eta``, ``eta' = -kI lambda d_r V1(y)``     ``u`` (Theorem 1)
theorem2    ``u = (kP u0(y) + eta)/gamma_m``, same ``eta``              ``gamma u + phi`` (Theorem 2)
theorem3    ``u = (kP u0(y) + eta)/gamma_d``, ``eta`` reset to 0        ``gamma u + phi`` (Theorem 3)
            at ``t = n h_R/lambda``
prop1       ``u = (kP u0(y) + eta)/gamma_d``, no reset                  ``gamma u + phi`` (Proposition 1)
==========  =========================================================  ==========================

``z_i' = z_{i+1}`` for ``i < r`` always. In the scaled time ``tau = lambda t``
the loop is the extended system of docs/theory.md §2 in ``x = (y, xi)``, with ``xi``
defined as in docs/theory.md §3-5 (:meth:`ClosedLoop.extended_state`).

**Integrators.** Fixed-step explicit Euler (the field's usual check, docs/theory.md §8;
``sign(0) = 0``), vectorised over a batch of initial conditions, an ``(N, n)``
array, and implicit Euler as the accurate option. The reason: on these
homogeneous loops of negative degree the error of a fixed-step explicit scheme
is dominated not by its order but by its discretisation floor near the origin
(``|z_i| ~ h^{r+2-i}``, ``W^{1/3} ~ h``) and by the non-Lipschitz points
(``u0 ~ sig(w_r)^{1/7}`` for r = 4), which bring RK4 down to order ~1.5 (on the
paper's first second RK4 was less accurate than Euler per right-hand-side
evaluation). Implicit Euler follows the decay of ``z`` through the floor: on
the paper's HOST run (Hong, 20 s) with h = 1e-3 the last quarter has
``max |z_i| <= 1e-11`` where explicit Euler with h = 1e-4 stays at ``3e-6``;
it slides on the switching surface of the modified controller instead of
chattering across it, and a too large step cannot make it blow up. What it
does not remove: ``eta`` still moves by about ``kI lambda v1 h`` per step near
the origin, as ``d_r V1`` is discontinuous at ``z = 0`` (single-valued here,
``sign(0) = 0``), so ``W^{1/3}`` keeps a floor ``~ h`` and ``z`` is re-excited now
and then. The chain reduces each implicit step to one scalar equation per
trajectory (:meth:`ClosedLoop.implicit_euler_step`), solved on a bracket in
10-30 evaluations of the feedback (more near the origin): use it for accuracy
checks, explicit Euler for batches. Jump instants (the resets of Theorem 3)
are nodes of the time grid, so they are hit exactly.
"""

from __future__ import annotations

import math
import multiprocessing
import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from certify.core.progress import Progress
from certify.core.results import plain
from certify.core.sphere import face_points
from certify.core.workers import fork_map
from controllers import InvalidParameterError, Weights, components, make_controller
from controllers.arith.floats import NumpyNamespace
from controllers.host import HostGains
from controllers.plants import PlantBounds, Scenario, paper_scenario
from controllers.validation import check_positive

__all__ = [
    "LOOPS",
    "METHODS",
    "PAPER_GAINS",
    "PAPER_RUNS",
    "run_outcome",
    "PAPER_Z0",
    "SCENARIOS",
    "ClosedLoop",
    "Method",
    "Simulation",
    "SimulationNamespace",
    "Solution",
    "constant_gamma_scenario",
    "integrate",
    "loop_report",
    "scenario_loops",
    "simulate",
    "simulate_to_json",
    "sphere_initial_conditions",
    "trajectory_checks",
    "write_paper_data",
]

LOOPS = ("pure", "host", "theorem2", "theorem3", "prop1")
PERTURBED = ("theorem2", "theorem3", "prop1")

PAPER_GAINS = (1.0, 1.0, 4.0, 8.0)
PAPER_Z0 = (-5.0, 2.0, 4.0, 4.0)


def constant_gamma_scenario() -> Scenario:
    """Theorem 2's plant in the paper's setting: ``phi = sin t`` and ``gamma`` constant ``= gamma_m = 2.5``."""
    return Scenario(
        name="paper-constant-gamma",
        phi=np.sin,
        gamma=lambda t: np.full(np.shape(t), 2.5),
        bounds=PlantBounds(gamma_m=2.5, gamma_M=2.5, gammabar=0.0, phibar=1.0, phi_M=1.0),
    )


@dataclass(frozen=True)
class ClosedLoop:
    """One of the :data:`LOOPS` with its controller, gains, time scale ``lambda`` and plant.

    ``scenario`` is required by the perturbed loops (``theorem2``, ``theorem3``,
    ``prop1``) and refused by ``pure`` and ``host`` (pure chain, ``gamma = 1``,
    ``phi = 0``). ``reset_period`` is ``h`` of docs/theory.md §4 in scaled time (paper:
    ``h = 1``); only ``theorem3`` has one.
    """

    kind: str
    controller: object
    gains: HostGains = HostGains()
    lam: float = 1.0
    scenario: Scenario | None = None
    reset_period: float | None = None

    def __post_init__(self):
        if self.kind not in LOOPS:
            raise InvalidParameterError(f"`kind` must be one of {', '.join(LOOPS)}, got {self.kind!r}.")
        object.__setattr__(self, "lam", check_positive("lam", self.lam))
        if self.kind in PERTURBED and self.scenario is None:
            raise InvalidParameterError(f"`scenario` is required by the {self.kind} loop.")
        if self.kind not in PERTURBED and self.scenario is not None:
            raise InvalidParameterError(f"`scenario` must be None for the {self.kind} loop (pure chain).")
        if self.kind == "theorem3":
            period = 1.0 if self.reset_period is None else self.reset_period
            object.__setattr__(self, "reset_period", check_positive("reset_period", period))
        elif self.reset_period is not None:
            raise InvalidParameterError("`reset_period` applies only to the theorem3 loop.")

    @cached_property
    def _scale(self) -> np.ndarray:
        return Weights(self.r).time_scaling(self.lam)

    @property
    def r(self) -> int:
        return self.controller.r

    @property
    def n(self) -> int:
        """Dimension of the simulated state: ``r`` for the pure loop, ``r + 1`` otherwise."""
        return self.r if self.kind == "pure" else self.r + 1

    @property
    def gain(self) -> float:
        """The divisor of the control: ``1``, ``gamma_m`` (Theorem 2) or ``gamma_d`` (Theorem 3, Proposition 1)."""
        if self.kind == "theorem2":
            return self.scenario.bounds.gamma_m
        if self.kind in ("theorem3", "prop1"):
            return self.scenario.bounds.gamma_d
        return 1.0

    def reset_times(self, horizon: float) -> np.ndarray:
        """The instants ``n h_R / lambda`` (``n >= 1``) in ``(0, horizon]`` where ``eta`` is reset to 0."""
        if self.kind != "theorem3":
            return np.empty(0)
        period = self.reset_period / self.lam
        return np.minimum(np.arange(1, math.floor(horizon / period * (1 + 1e-12)) + 1) * period, horizon)

    def reset(self, t, X):
        """``X`` with ``eta = 0`` (the jump of Theorem 3)."""
        X = X.copy()
        X[..., self.r] = 0.0
        return X

    def plant(self, t):
        """``(gamma(t), phi(t))``; ``(1, 0)`` on the pure chain."""
        if self.scenario is None:
            return 1.0, 0.0
        return self.scenario.gamma(t), self.scenario.phi(t)

    def _feedback(self, z):
        """``(u0, eta')`` at ``z = (z_1, ..., z_r)`` (components, original coordinates)."""
        y = tuple(s * zi for s, zi in zip(self._scale, z))
        with np.errstate(divide="ignore", invalid="ignore"):
            u0, drV1 = self.controller.feedback(y, simulation_namespace)
        # At the origin the formulas give 0 * inf; both are 0 there (u0 is continuous and odd, V1 is C^1 with
        # its minimum at 0).
        origin = np.logical_and.reduce([zi == 0 for zi in y])
        if np.any(origin):
            u0, drV1 = np.where(origin, 0.0, u0), np.where(origin, 0.0, drV1)
        return u0, (-self.gains.kI * self.lam) * drV1

    def _input(self, u0, eta):
        """The plant input ``u`` from ``u0`` and the integral term."""
        if self.kind == "pure":
            return u0
        u = self.gains.kP * u0 + eta
        return u if self.gain == 1.0 else u / self.gain

    def control(self, t, X):
        """The plant input ``u`` and ``eta'`` at states ``X`` of shape ``(..., n)`` (``eta'`` is None for pure)."""
        x = components(X)
        u0, deta = self._feedback(x[: self.r])
        if self.kind == "pure":
            return u0, None
        return self._input(u0, x[self.r]), deta

    def rhs(self, t, X):
        """``dX/dt`` at time ``t`` (a float) for ``X`` of shape ``(N, n)`` or ``(n,)``.

        Vectorisation contract: ``rhs(t, X)[i] == rhs(t, X[i])`` bit for bit (a
        single point is evaluated as a batch of one, so it takes the same numpy
        loops as the batch).
        """
        X = np.asarray(X, dtype=float)
        batch = X.reshape(-1, self.n)
        u, deta = self.control(t, batch)
        gamma, phi = self.plant(t)
        out = np.empty((self.n, batch.shape[0])).T  # columns contiguous, as the integrator keeps X
        out[:, : self.r - 1] = batch[:, 1 : self.r]
        out[:, self.r - 1] = u if self.scenario is None else gamma * u + phi
        if deta is not None:
            out[:, self.r] = deta
        return out.reshape(X.shape)

    def implicit_euler_step(self, t, X, dt):
        """The implicit Euler step: ``X+`` with ``X+ = X + dt rhs(t + dt, X+)``, for ``X`` of shape ``(N, n)``.

        The chain reduces it to one scalar equation per trajectory: ``z_i+ = z_i + dt z_{i+1}+``
        makes every ``z_i+`` affine in ``s = z_r+``, ``eta+ = eta + dt eta'(z+(s))``, and
        ``G(s) = s - z_r - dt (gamma u + phi)(t + dt)`` is solved on a bracket (:func:`_root`).
        Where ``u0`` jumps (the switching surface of the modified controller) ``G`` can jump
        over 0: the step then lands on the surface, ``z_r+`` taking the value in the jump
        (the Filippov, sliding solution) and ``eta+`` the value of one side.
        """
        X = np.asarray(X, dtype=float)
        batch = X.reshape(-1, self.n)
        x, r = components(batch), self.r
        a, c = [np.zeros_like(x[0])], [1.0]  # z_i+ = a_i + c_i s, from i = r down to 1
        for zi in x[: r - 1][::-1]:
            a.insert(0, zi + dt * a[0])
            c.insert(0, dt * c[0])
        gamma, phi = self.plant(t + dt)
        eta = None if self.kind == "pure" else x[r]

        def solve(s):
            u0, deta = self._feedback([ai + ci * s for ai, ci in zip(a, c)])
            eta_next = None if eta is None else eta + dt * deta
            return s - x[r - 1] - dt * (gamma * self._input(u0, eta_next) + phi), eta_next

        move = dt * self.rhs(t, batch)[:, r - 1]  # the explicit step of z_r
        s = _root(lambda s: solve(s)[0], x[r - 1] + move, atol=1e-10 * np.abs(move) + 1e-300)
        out = np.empty((self.n, batch.shape[0])).T
        for i in range(r):
            out[:, i] = a[i] + c[i] * s
        if eta is not None:
            out[:, r] = solve(s)[1]
        return out.reshape(X.shape)

    def extended_state(self, t, X) -> np.ndarray:
        """The scaled extended state ``x = (D_lambda z, xi)`` of docs/theory.md §2-5 (``D_lambda z`` alone for pure).

        ``xi = eta`` (host); ``(gamma/g) eta + phi`` with ``g = gamma_m`` (theorem2, docs/theory.md §3:
        ``eta + phi`` when ``gamma = gamma_m``) or ``g = gamma_d`` (theorem3, docs/theory.md §4);
        ``eta + gamma_d phi/gamma`` (prop1, docs/theory.md §5, ``rem2``). ``t`` broadcasts against ``X[..., 0]``.
        """
        X = np.asarray(X, dtype=float)
        y = X[..., : self.r] * self._scale
        if self.kind == "pure":
            return y
        eta = X[..., self.r]
        gamma, phi = self.plant(np.asarray(t, dtype=float))
        if self.kind == "host":
            xi = eta
        elif self.kind == "prop1":
            xi = eta + self.gain * phi / gamma
        else:
            xi = gamma / self.gain * eta + phi
        return np.concatenate([y, np.broadcast_to(xi, eta.shape)[..., None]], axis=-1)


class SimulationNamespace(NumpyNamespace):
    """:class:`~controllers.arith.floats.NumpyNamespace` for the inner loop of the simulator.

    Bit-identical results (the same numpy calls on the same float exponents),
    without the per-call ``Fraction`` construction and ``errstate`` context of
    the reference namespace, which on a small batch cost more than the
    arithmetic. The caller owns the floating-point error state (:func:`integrate`
    ignores all errors and checks the state for divergence instead).
    """

    @staticmethod
    def pow_abs(x, a):
        e = float(a)
        ax = np.abs(x)
        if e == 0:
            return np.ones_like(ax)
        return ax ** (int(e) if e > 0 and e.is_integer() else e)

    @classmethod
    def sig(cls, x, a):
        return cls.pow_abs(x, a) * np.sign(x)


simulation_namespace = SimulationNamespace()


# ---------------------------------------------------------------------------------------------- integrators


def _root(G, guess, atol, iterations: int = 200):
    """Per entry, a zero of ``G`` or the point where it changes sign from negative to positive,
    ``G`` being increasing with slope about 1 away from its singular points (``G(s) ~ s``).

    The bracket is ``guess`` and the unit-slope Newton point ``guess - G(guess)``, pushed
    out by doubling until it holds a sign change; it is then shrunk by the Illinois
    variant of regula falsi (superlinear on smooth ``G``), with a bisection every fourth
    iteration so that it always converges, to a width of ``1e-12`` relative plus
    ``atol`` (the resolution of ``G`` where its terms cancel).
    """
    g0 = G(guess)
    reach = -1.01 * g0
    far = guess + reach
    g_far = G(far)
    while np.any(open_ := (g_far * g0 > 0)):
        reach = np.where(open_, 2 * reach, reach)
        far = guess + reach
        g_far = np.where(open_, G(far), g_far)
    forward = reach > 0
    lo, hi = np.where(forward, guess, far), np.where(forward, far, guess)
    g_lo, g_hi = np.where(forward, g0, g_far), np.where(forward, g_far, g0)
    side = np.zeros(lo.shape)
    for k in range(iterations):
        done = (hi - lo <= 1e-12 * np.maximum(np.abs(lo), np.abs(hi)) + atol) | ~np.isfinite(hi - lo)
        if done.all():
            break
        c = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        c = np.where((k % 4 == 3) | ~(c > lo) | ~(c < hi), 0.5 * (lo + hi), c)
        g = G(c)
        left, right = (g < 0) & ~done, (g > 0) & ~done
        g_hi = np.where(left & (side < 0), 0.5 * g_hi, g_hi)  # Illinois: the same end moved twice
        g_lo = np.where(right & (side > 0), 0.5 * g_lo, g_lo)
        lo, g_lo = np.where(left, c, lo), np.where(left, g, g_lo)
        hi, g_hi = np.where(right, c, hi), np.where(right, g, g_hi)
        exact = (g == 0) & ~done
        lo, hi = np.where(exact, c, lo), np.where(exact, c, hi)
        side = np.where(left, -1.0, np.where(right, 1.0, 0.0))
    return 0.5 * (lo + hi)


def _euler(system, t, X, dt):
    return X + dt * system.rhs(t, X)


def _implicit_euler(system, t, X, dt):
    return system.implicit_euler_step(t, X, dt)


@dataclass(frozen=True)
class Method:
    """A fixed-step scheme: its order on smooth problems and how it steps a system.

    An implicit method needs the system's ``implicit_euler_step`` (a :class:`ClosedLoop`
    has one); an explicit one only its ``rhs``.
    """

    name: str
    order: int
    implicit: bool
    step: Callable


METHODS = {m.name: m for m in (Method("euler", 1, False, _euler), Method("implicit-euler", 1, True, _implicit_euler))}


@dataclass(frozen=True)
class Solution:
    """Recorded output of :func:`integrate` (arrays are read-only).

    ``t`` (m,), ``X`` (m, N, n): states at the recorded nodes (every
    ``record_every``-th step, every jump instant, the horizon); at a jump
    instant ``X`` is the state after the jump and ``X_before_jump`` (k, N, n)
    the state before it. A trajectory whose state becomes non-finite or
    exceeds ``blowup`` in absolute value is stopped (set to NaN) and marked
    ``diverged`` with its ``divergence_time`` (NaN for the others).
    """

    t: np.ndarray
    X: np.ndarray
    jump_times: np.ndarray
    X_before_jump: np.ndarray
    diverged: np.ndarray
    divergence_time: np.ndarray
    method: str
    h: float
    horizon: float
    steps: int


def _time_grid(horizon: float, h: float, jumps: np.ndarray):
    """Nodes ``k h`` up to the horizon, with the jump instants inserted exactly; and which nodes are jumps."""
    k = math.ceil(horizon / h * (1 - 1e-12))
    nodes = np.minimum(np.arange(k + 1) * h, horizon)
    if jumps.size:
        idx = np.searchsorted(nodes, jumps)
        near = np.concatenate([idx - 1, idx])
        near = near[(near > 0) & (near < nodes.size)]
        close = np.abs(nodes[near][:, None] - jumps[None, :]).min(axis=1) < 1e-9 * h
        nodes = np.union1d(np.delete(nodes, near[close]), jumps)
    is_jump = np.isin(nodes, jumps)
    return nodes, is_jump


def _run(system, X, nodes, is_jump, record, method, jump, blowup, progress):
    """Integrate one chunk of the batch over the grid; returns the recorded pieces."""
    N = X.shape[0]
    records, before = [X.copy()], []
    dead_at = np.full(N, np.nan)
    steps = nodes.size - 1
    with np.errstate(all="ignore"):
        for k in range(steps):
            t = nodes[k]
            X = method.step(system, t, X, nodes[k + 1] - t)
            if is_jump[k + 1]:
                before.append(X.copy())
                X = np.asfortranarray(jump(nodes[k + 1], X))
            if record[k + 1] or k % 64 == 63:
                bad = ~np.all(np.abs(X) <= blowup, axis=1) & np.isnan(dead_at)
                if bad.any():
                    dead_at[bad] = nodes[k + 1]
                    X[bad] = np.nan
            if record[k + 1]:
                records.append(X.copy())
            if progress is not None:
                progress.update(k + 1)
    before = np.stack(before) if before else np.empty((0,) + X.shape)
    return np.stack(records), before, dead_at


def _run_chunk(args):
    """:func:`_run` on one chunk sent to an engine (a module-level function: it travels by name)."""
    return _run(*args)


def _run_chunks(run: tuple, workers: int, engine, bar) -> list:
    """:func:`_run` on chunks of the initial states ``run[1]``: forked (``workers``, the progress ``bar`` on the
    first chunk), or one chunk per worker of ``engine`` (pickled: no bar)."""
    system, x0, *rest = run
    chunks = np.array_split(x0, max(1, min(workers if engine is None else engine.workers, x0.shape[0])))
    if engine is not None:
        return list(engine.map(_run_chunk, [(system, np.asfortranarray(c), *rest, None) for c in chunks]))
    return fork_map(
        lambda i: _run(system, np.asfortranarray(chunks[i]), *rest, bar if i == 0 else None), len(chunks), workers
    )


def _check_workers(workers) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidParameterError(f"`workers` must be a positive integer, got {workers!r}.")
    if workers > 1 and "fork" not in multiprocessing.get_all_start_methods():
        raise InvalidParameterError("`workers` > 1 needs the fork start method, unavailable on this platform.")
    return workers


def integrate(
    system,
    x0,
    *,
    horizon: float,
    h: float = 1e-4,
    method: str = "euler",
    jumps=(),
    jump=None,
    record_every: int | None = None,
    blowup: float = 1e12,
    workers: int = 1,
    engine=None,
    progress: bool = True,
) -> Solution:
    """Fixed-step integration of ``X' = system.rhs(t, X)`` from ``X(0) = x0`` over ``[0, horizon]``.

    **Arguments:**

    - ``system``: has ``rhs(t, X)`` for ``X`` of shape ``(N, n)``, elementwise over the batch
      (``rhs(t, X)[i] == rhs(t, X[i])``), which must not modify ``X``; and, for an implicit
      method, ``implicit_euler_step(t, X, dt)``. A :class:`ClosedLoop` has both.
    - ``x0``: ``(N, n)`` batch (or one ``(n,)`` state, recorded as a batch of one).
    - ``h``: the step; the grid is ``t_k = k h``, the last step ends at ``horizon``.
    - ``method``: a key of :data:`METHODS`.
    - ``jumps``, ``jump``: instants in ``(0, horizon]`` inserted as grid nodes, where
      ``X`` is replaced by ``jump(t, X)`` (Theorem 3's resets).
    - ``record_every``: record every so many steps (default: about 2000 records).
    - ``blowup``: a trajectory with a state component above it in absolute value is diverged.
    - ``workers``: processes integrating disjoint slices of the batch (fork start
      method: ``rhs`` and ``jump`` need not be picklable). Threads would not help:
      the step is ~100 small numpy calls and the GIL serialises them. The result
      does not depend on ``workers``.
    - ``engine``: an open :class:`~certify.core.workers.Engine` (a Dask cluster) to integrate the batch on
      instead, one chunk of initial states per worker (``system`` and ``jump`` are pickled with it; the
      result is the same).
    - ``progress``: show progress on stderr when stderr is a terminal.

    **Returns:** a :class:`Solution`.
    """
    if method not in METHODS:
        raise InvalidParameterError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}.")
    if METHODS[method].implicit and not hasattr(system, "implicit_euler_step"):
        raise InvalidParameterError(f"`method` {method!r} needs a `system` with `implicit_euler_step`.")
    horizon, h = check_positive("horizon", horizon), check_positive("h", h)
    x0 = np.array(x0, dtype=float, ndmin=2)
    if x0.ndim != 2 or not np.all(np.isfinite(x0)):
        raise InvalidParameterError("`x0` must be a finite (N, n) array or one (n,) state.")
    jumps = np.sort(np.asarray(jumps, dtype=float))
    if jumps.size and (jumps[0] <= 0 or jumps[-1] > horizon or jump is None):
        raise InvalidParameterError("`jumps` must lie in (0, horizon] and come with a `jump` map.")
    _check_workers(workers)
    nodes, is_jump = _time_grid(horizon, h, jumps)
    steps = nodes.size - 1
    every = max(1, math.ceil(steps / 2000)) if record_every is None else record_every
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise InvalidParameterError(f"`record_every` must be a positive integer, got {record_every!r}.")
    record = (np.arange(steps + 1) % every == 0) | is_jump
    record[-1] = True
    if record.sum() * x0.size > 5e8:
        raise InvalidParameterError("`record_every` is too small: the record would exceed 4 GB.")
    bar = Progress("simulating", steps, enabled=progress and sys.stderr.isatty(), summary=False)  # terminal only
    try:
        parts = _run_chunks((system, x0, nodes, is_jump, record, METHODS[method], jump, blowup), workers, engine, bar)
    finally:
        bar.close()
    fields = dict(
        t=nodes[record],
        X=np.concatenate([p[0] for p in parts], axis=1),
        jump_times=nodes[is_jump],
        X_before_jump=np.concatenate([p[1] for p in parts], axis=1),
        divergence_time=np.concatenate([p[2] for p in parts]),
    )
    fields["diverged"] = ~np.isnan(fields["divergence_time"])
    for a in fields.values():
        a.setflags(write=False)
    return Solution(**fields, method=method, h=h, horizon=horizon, steps=steps)


# ---------------------------------------------------------------------------------------------- loops


@dataclass(frozen=True)
class Simulation:
    """A :class:`ClosedLoop` and its :class:`Solution`, with the signals of the paper's figures."""

    loop: ClosedLoop
    solution: Solution

    @property
    def t(self) -> np.ndarray:
        return self.solution.t

    @property
    def z(self) -> np.ndarray:
        """``z`` in original coordinates, ``(m, N, r)``."""
        return self.solution.X[..., : self.loop.r]

    @property
    def eta(self) -> np.ndarray | None:
        """The integral term ``eta = -kI lambda int d_r V1(D_lambda z)`` (reset in Theorem 3), ``(m, N)``."""
        return None if self.loop.kind == "pure" else self.solution.X[..., self.loop.r]

    def control(self) -> np.ndarray:
        """The plant input ``u`` at the recorded nodes, ``(m, N)``."""
        with np.errstate(invalid="ignore"):
            return self.loop.control(self.t[:, None], self.solution.X)[0]

    def extended_state(self) -> np.ndarray:
        """``x = (D_lambda z, xi)`` at the recorded nodes (docs/theory.md §2-5), ``(m, N, r+1)``."""
        return self.loop.extended_state(self.t[:, None], self.solution.X)

    def scaled_time(self) -> np.ndarray:
        """``tau = lambda t``."""
        return self.loop.lam * self.t


def simulate(
    loop: ClosedLoop,
    z0,
    *,
    horizon: float,
    h: float = 1e-4,
    method: str = "euler",
    record_every: int | None = None,
    blowup: float = 1e12,
    workers: int = 1,
    engine=None,
    progress: bool = True,
) -> Simulation:
    """Simulate ``loop`` from ``z(0) = z0`` (``(N, r)`` or ``(r,)``) and ``eta(0) = 0``.

    Theorem 3's resets are jumps of the grid (:meth:`ClosedLoop.reset_times`).
    The other arguments are those of :func:`integrate`.
    """
    z0 = np.array(z0, dtype=float, ndmin=2)
    if z0.ndim != 2 or z0.shape[1] != loop.r:
        raise InvalidParameterError(f"`z0` must have r = {loop.r} coordinates, got shape {np.shape(z0)}.")
    x0 = z0 if loop.kind == "pure" else np.concatenate([z0, np.zeros((z0.shape[0], 1))], axis=1)
    solution = integrate(
        loop,
        x0,
        horizon=horizon,
        h=h,
        method=method,
        jumps=loop.reset_times(horizon),
        jump=loop.reset,
        record_every=record_every,
        blowup=blowup,
        workers=workers,
        engine=engine,
        progress=progress,
    )
    return Simulation(loop, solution)


def sphere_initial_conditions(r: int, radii, per_radius: int, seed: int = 0) -> np.ndarray:
    """Seeded points on the homogeneous spheres ``{N(z) = rho}`` of R^r (docs/theory.md §0), ``per_radius``
    for each ``rho``.

    A face of the cube ``[-1, 1]^r`` is drawn uniformly, then a uniform point on it,
    then ``delta_rho`` maps it to the sphere of radius ``rho``. Shape ``(len(radii) * per_radius, r)``.
    """
    rng = np.random.default_rng(seed)
    w = Weights(r)
    out = [w.dilate(face_points(r, per_radius, rng), check_positive("radii", rho)) for rho in radii]
    return np.concatenate(out)


# ---------------------------------------------------------------------------------------------- reports

SCENARIOS = ("pure", "host", "theorem2", "theorem3", "prop1", "paper")


def scenario_loops(
    scenario: str,
    controller,
    *,
    gains: HostGains = HostGains(),
    lam: float = 1.0,
    perturbed: str = "prop1",
    reset_period: float | None = None,
) -> list[ClosedLoop]:
    """The loops a scenario of :data:`SCENARIOS` simulates, with the paper's plant where one is needed.

    ``theorem3`` and ``prop1`` use :func:`controllers.plants.paper_scenario`; ``theorem2``
    uses :func:`constant_gamma_scenario` (its hypothesis ``gamma = gamma_m``). ``paper``
    is the paper's section ``Simulations``: ``pure``, ``host`` and one perturbed loop,
    ``perturbed`` (default ``prop1``: the paper's perturbed run has a continuous integral
    action and no reset, and ``phi = sin t`` is bounded, as Proposition 1 requires).
    """
    if scenario not in SCENARIOS:
        raise InvalidParameterError(f"`scenario` must be one of {', '.join(SCENARIOS)}, got {scenario!r}.")
    if perturbed not in PERTURBED:
        raise InvalidParameterError(f"`perturbed` must be one of {', '.join(PERTURBED)}, got {perturbed!r}.")
    kinds = ("pure", "host", perturbed) if scenario == "paper" else (scenario,)

    def loop(kind):
        plant = constant_gamma_scenario() if kind == "theorem2" else paper_scenario() if kind in PERTURBED else None
        return ClosedLoop(kind, controller, gains, lam, plant, reset_period if kind == "theorem3" else None)

    return [loop(kind) for kind in kinds]


def trajectory_checks(sim: Simulation, *, tol: float, A=None, d_prime=None, floor_factor: float = 20.0) -> dict:
    """Per-trajectory arrays ``(N,)`` of the confirmation of docs/theory.md §8 (i)-(iii) for a simulation.

    Keys: ``converged``, ``diverged``, ``settling_time``, ``final_abs_z`` (N, r),
    ``max_abs_u``; with a certificate (``A``, ``d_prime``) ``settling_time_bound``,
    ``envelope_ok``, ``max_envelope_violation`` (not for the pure loop, which has no
    ``W``, nor for Theorem 3, whose ``W`` jumps at resets: :func:`loop_report` checks
    its resets instead, docs/theory.md §4); for the
    perturbed loops ``final_u_plus_phi_over_gamma`` and its largest modulus after settling.
    The envelope floor is ``floor_factor lambda h`` (Euler's floor ``W^{1/3} ~ lambda h``
    measured at 2.4 (r = 1) and 9 (r = 2) times ``lambda h``).
    """
    from .confirmation import (
        certificate_root,
        check_compensation,
        check_envelope,
        check_settling,
        converged,  # confirmation imports this module
        settling_times,
    )

    loop, sol = sim.loop, sim.solution
    settle = settling_times(sol.t, sim.z, tol=tol)
    with np.errstate(invalid="ignore"):
        out = dict(
            converged=converged(sim, tol=tol),
            diverged=sol.diverged,
            settling_time=settle,
            final_abs_z=np.abs(sim.z[-1]),
            max_abs_u=np.nanmax(np.abs(sim.control()), axis=0),
        )
    certified = A is not None and d_prime is not None and loop.kind not in ("pure", "theorem3")
    if certified:
        root = certificate_root(sim, A)
        env = check_envelope(sol.t, root, d_prime=d_prime, lam=loop.lam, floor=floor_factor * loop.lam * sol.h)
        bound = check_settling(sol.t, sim.z, root[0], d_prime=d_prime, lam=loop.lam, tol=tol)
        out.update(
            settling_time_bound=bound.bound,
            settling_ok=bound.ok,
            envelope_ok=env.ok,
            max_envelope_violation=env.max_violation,
        )
    if loop.scenario is not None:
        comp = check_compensation(sim, after=settle)
        out.update(
            final_u_plus_phi_over_gamma=comp.final_residual, max_u_plus_phi_over_gamma_after_settling=comp.max_residual
        )
    return out


def _describe(loop: ClosedLoop, sim: Simulation, scenario: str) -> dict:
    return dict(
        scenario=scenario,
        loop=loop.kind,
        controller=loop.controller.name,
        r=loop.r,
        gains=loop.controller.gains,
        kP=loop.gains.kP,
        kI=loop.gains.kI,
        plant=None if loop.scenario is None else loop.scenario.name,
        gain_divisor=loop.gain,
        reset_period=loop.reset_period,
        method=sim.solution.method,
        **{"lambda": loop.lam},
        h=sim.solution.h,
        T=sim.solution.horizon,
    )


def loop_report(
    sim: Simulation, *, scenario: str, tol: float, A=None, d_prime=None, c2=None, v1=None, floor_factor: float = 20.0
) -> dict:
    """The JSON-ready dict of one simulated trajectory (batch of one) of :func:`simulate_to_json`."""
    if sim.solution.X.shape[1] != 1:
        raise InvalidParameterError("`loop_report` describes a single trajectory.")
    checks = trajectory_checks(sim, tol=tol, A=A, d_prime=d_prime, floor_factor=floor_factor)
    report = _describe(sim.loop, sim, scenario)
    report.update(z0=sim.z[0, 0], tol=tol, settling_time_bound=None, envelope_ok=None, max_envelope_violation=None)
    report.update({k: v[0] for k, v in checks.items()})
    if sim.loop.kind == "theorem3" and None not in (A, d_prime, c2, v1):
        from .confirmation import check_resets

        slack = floor_factor * sim.loop.lam * sim.solution.h
        resets = check_resets(sim, A=A, d_prime=d_prime, c2=c2, v1=v1, slack=slack)
        report["resets"] = dict(
            count=resets.times.size,
            all_ok=bool(np.all(resets.ok)),
            m_R=resets.m_R,
            max_xi_jump=np.max(resets.xi_jump, initial=0.0),
            xi_jump_bound=resets.xi_jump_bound,
            max_excursion=np.max(resets.excursion, initial=0.0),
            root_jump_bound=resets.root_jump_bound,
        )
    return plain(report)


def _batch_summary(checks: dict) -> dict:
    def ok(key):
        return None if key not in checks else int(np.sum(checks[key]))

    settle = checks["settling_time"]
    summary = dict(
        count=int(settle.size),
        converged=ok("converged"),
        diverged=ok("diverged"),
        settling_time_max=np.nanmax(settle, initial=-np.inf),
        settling_time_median=np.nanmedian(settle) if np.any(np.isfinite(settle)) else None,
        envelope_ok=ok("envelope_ok"),
        settling_ok=ok("settling_ok"),
    )
    if "settling_time_bound" in checks:
        summary["max_envelope_violation"] = np.max(checks["max_envelope_violation"])
        summary["max_settling_ratio"] = np.nanmax(settle / checks["settling_time_bound"], initial=-np.inf)
    return plain(summary)


def simulate_to_json(
    scenario: str = "paper",
    *,
    controller: str = "hong",
    r: int = 4,
    gains=PAPER_GAINS,
    kP: float = 1.0,
    kI: float = 1.0,
    lam: float = 1.0,
    h: float = 1e-4,
    horizon: float = 20.0,
    z0=None,
    method: str = "euler",
    perturbed: str = "prop1",
    reset_period: float | None = None,
    tol: float = 1e-3,
    A: float | None = None,
    d_prime: float | None = None,
    c2: float | None = None,
    v1: float | None = None,
    floor_factor: float = 20.0,
    batch: int = 0,
    radii=(0.5, 1.0, 2.0),
    seed: int = 0,
    lam0: float | None = None,
    lam_min: float | None = None,
    lambda_iterations: int = 8,
    workers: int = 1,
    engine=None,
    progress: bool = True,
    trajectories: list | None = None,
) -> list[dict]:
    """Simulate the loops of ``scenario`` (:func:`scenario_loops`) and report each as a JSON-ready dict.

    Every dict has ``scenario, loop, controller, lambda, h, T, converged, settling_time,
    settling_time_bound`` (None without a certificate ``A``, ``d_prime``), ``envelope_ok``,
    ``max_envelope_violation``, ``final_abs_z``, ``max_abs_u`` and, for perturbed loops,
    ``final_u_plus_phi_over_gamma``, all for the single initial state ``z0`` (default:
    the paper's ``(-5, 2, 4, 4)``, ``r = 4`` only). ``lam`` defaults to 1, the scale of the
    paper's own runs (they use the HOST feedback with no time scaling). With ``batch > 0``,
    ``monte_carlo`` summarises a seeded batch on the homogeneous spheres ``radii``
    (:func:`sphere_initial_conditions`); with ``lam0`` (perturbed loops),
    ``lambda_search`` is :func:`certify.simulation.confirmation.bisect_lambda` on that batch (or on
    ``z0``) down to ``lam_min`` (default ``lam0 / 100``), ``lambda_iterations`` bisection steps (the run
    at ``lam`` is not repeated when ``lam0 = lam``). ``trajectories``, a list, receives the
    :class:`Simulation` from ``z0`` of each loop (for a figure, without simulating it again). Theorem 3 runs also report
    ``resets`` when ``c2`` and ``v1`` are given. ``engine`` (see :func:`integrate`) runs the batch and the bisection's
    trials in chunks of starts.
    """
    from .confirmation import bisect_lambda  # confirmation imports this module

    ctrl = make_controller(controller, r, gains)
    if z0 is None:
        if r != 4:
            raise InvalidParameterError("`z0` is required when r != 4 (the paper's initial state is for r = 4).")
        z0 = PAPER_Z0
    loops = scenario_loops(
        scenario, ctrl, gains=HostGains(kP, kI), lam=lam, perturbed=perturbed, reset_period=reset_period
    )
    run = dict(horizon=horizon, h=h, method=method, progress=progress)
    cert = dict(tol=tol, A=A, d_prime=d_prime, floor_factor=floor_factor)
    mc = sphere_initial_conditions(r, radii, math.ceil(batch / len(radii)), seed)[:batch] if batch > 0 else None
    reports = []
    for loop in loops:
        sim = simulate(loop, z0, **run)
        if trajectories is not None:
            trajectories.append(sim)
        report = loop_report(sim, scenario=scenario, c2=c2, v1=v1, **cert)
        measured = {lam: float(bool(report["converged"]))}  # the fraction converged at lam, on the search's batch
        if mc is not None:
            checks = trajectory_checks(simulate(loop, mc, workers=workers, engine=engine, **run), **cert)
            report["monte_carlo"] = dict(radii=list(radii), seed=seed, **_batch_summary(checks))
            measured = {lam: float(np.mean(checks["converged"]))}
        if lam0 is not None and loop.scenario is not None:
            search = bisect_lambda(
                lambda s, loop=loop: replace(loop, lam=s),
                z0 if mc is None else mc,
                lam0=lam0,
                lam_min=lam0 / 100 if lam_min is None else lam_min,
                tau_horizon=horizon * lam,
                tau_step=h * lam,
                tol=tol,
                iterations=lambda_iterations,
                method=method,
                workers=workers,
                engine=engine,
                measured=measured,
            )
            report["lambda_search"] = plain(
                dict(
                    lam0=search.lam0,
                    converged_at_lam0=search.converged_at_lam0,
                    lam_emp=search.lam_emp,
                    lam_fail=search.lam_fail,
                    ratio=search.ratio,
                    trials=search.trials,
                )
            )
        reports.append(report)
    return reports


PAPER_RUNS = ("pure", "host", "perturbed")


def write_paper_data(
    directory,
    *,
    controllers=("hong", "modified-hong", "modified-hong-v"),
    perturbed: str = "prop1",
    lam: float = 1.0,
    h: float = 1e-4,
    horizon: float = 20.0,
    record_every: int = 10,
    method: str = "euler",
    tol: float = 1e-3,
    workers: int = 1,
    progress: bool = True,
) -> list[dict]:
    """Simulate the paper's section ``Simulations`` (r = 4, ``l = (1, 1, 4, 8)``, ``kP = kI = 1``,
    ``z(0) = (-5, 2, 4, 4)``) for each controller and save, per run of :data:`PAPER_RUNS`,
    ``<controller>_<run>.npz`` (``t``, ``z``, ``u``, ``eta``, ``u_ref = -phi/gamma``) in the existing
    folder ``directory``; returns the :func:`loop_report` dicts. A controller's three runs are one batch
    (:mod:`certify.simulation.bundle`, bit for bit the runs alone); ``workers`` processes share the
    controllers; with ``progress``, one line per finished controller on stderr (a bar on a terminal).
    """
    from .bundle import simulate_bundle  # bundle imports this module

    directory = Path(directory)
    controllers, loop_options = tuple(controllers), dict(lam=lam, perturbed=perturbed)
    runs = {
        name: list(zip(PAPER_RUNS, scenario_loops("paper", make_controller(name, 4, PAPER_GAINS), **loop_options)))
        for name in controllers
    }
    options = dict(horizon=horizon, h=h, method=method, record_every=record_every)

    def task(i):  # the three runs of one controller, in one batch for an explicit method
        name = controllers[i]
        loops = [loop for _, loop in runs[name]]
        if METHODS[method].implicit:
            sims = [simulate(loop, PAPER_Z0, progress=False, **options) for loop in loops]
        else:
            sims = simulate_bundle(loops, PAPER_Z0, **options)
        return [_save_run(directory, name, run, sim, lam, h, method, tol) for (run, _), sim in zip(runs[name], sims)]

    with Progress("simulating the paper's runs", sum(len(r) for r in runs.values()), enabled=progress) as bar:

        def done(i, reports):
            outcomes = ", ".join(f"{run}: {run_outcome(rep)}" for (run, _), rep in zip(runs[controllers[i]], reports))
            bar.advance(len(reports), note=f"{controllers[i]}: {outcomes}")

        return [rep for reps in fork_map(task, len(controllers), _check_workers(workers), done) for rep in reps]


def _save_run(directory: Path, name: str, run: str, sim: Simulation, lam: float, h: float, method: str, tol: float):
    """Write one paper run to ``<name>_<run>.npz`` and return its :func:`loop_report`."""
    loop = sim.loop
    nan = np.full(sim.t.shape, np.nan)
    gamma, phi = loop.plant(sim.t)
    np.savez_compressed(
        directory / f"{name}_{run}.npz",
        t=sim.t,
        z=sim.z[:, 0],
        u=sim.control()[:, 0],
        eta=nan if sim.eta is None else sim.eta[:, 0],
        u_ref=nan if loop.scenario is None else -phi / gamma,
        run=run,
        loop=loop.kind,
        controller=name,
        gains=PAPER_GAINS,
        z0=PAPER_Z0,
        lam=lam,
        h=h,
        method=method,
    )
    return loop_report(sim, scenario="paper", tol=tol)


def run_outcome(report: dict) -> str:
    """``converged at t = 13.4 s`` or ``not converged, max|z| = 470 at t = 16 s``: one run in words."""
    if report.get("converged"):
        return f"converged at t = {report['settling_time']:.3g} s"
    final = np.asarray(report.get("final_abs_z", np.nan), dtype=float)
    worst = float(np.nanmax(final)) if np.isfinite(final).any() else float("nan")
    return f"not converged, max|z| = {worst:.3g} at t = {report['T']:.3g} s"
