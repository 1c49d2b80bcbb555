"""Confirmation of a tuning by simulation of the actual perturbed plant (docs/theory.md §8).

The plant is the one the theorem covers (:func:`covered_plant`), not the nominal chain: for Theorem 3 and
Proposition 1 ``gamma(t)`` sweeps ``[gamma_m, gamma_M]``
with ``|gamma'| <= gammabar`` and ``phi(t)`` stays within ``|phi| <= phi_M``, ``|phi'| <= phibar``, as in
the paper's perturbed runs (Section III: ``phi = sin t``, ``gamma = 3 + sin(t/2)/2``), here with every
bound reached: ``gamma = gamma_d + a sin(w_g t + theta_g)``, ``a = (gamma_M - gamma_m)/2``,
``w_g = gammabar / a``; ``phi = phi_M sin(w_phi t + theta_phi)``, ``w_phi = phibar / phi_M``. Monte-Carlo
over initial states (on homogeneous spheres of several radii, and the user's) and over the phases
``(theta_g, theta_phi)``: each trajectory must converge, stay inside the certified envelope
``W^{1/3}(x0) - (d' lambda / 3) t`` and settle before the certified bound ``3 W^{1/3}(x0) / (d' lambda)``.
The phases are shared out among the workers, each simulating its phases' trajectories as one batch (each
trajectory with its own phases) over a window that starts at :data:`FIRST_WINDOW` units of scaled time and
doubles until every trajectory of the batch has converged (settled and stayed below the tolerance over the
window's last tenth), at most up to the largest of its starts' bounds (times :data:`BEYOND`) and at most
``horizon``: certified bounds are often far longer than the settling they bound. Each window continues the
trajectories of the one before (:func:`~certify.simulation.integrators.extend`). A trajectory has settled by
the last window or has broken its bound (or, when ``horizon`` cut the run shorter, is counted as not
converged: the confirmation never passes on a trajectory it did not see settle).
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from certify.core.progress import duration
from certify.core.results import CheckResult
from certify.core.workers import fork_map
from certify.sampled.stage import lyapunov_controller
from certify.simulation.confirmation import loop_root
from certify.simulation.integrators import extend, simulate, sphere_initial_conditions
from certify.simulation.loops import ClosedLoop
from certify.simulation.runs import trajectory_checks
from certify.simulation.steps import loop_rate, scaled_step, settling_radius
from certify.theorems.theorem2 import settling_time_bound
from controllers.host import HostGains
from controllers.plants import PlantBounds, Scenario, Waves
from controllers.validation import check_positive

__all__ = [
    "LOOP_OF",
    "TunedLoop",
    "confirm_loop",
    "confirm_tuning",
    "covered_plant",
    "perturbation_scenario",
]

LOOP_OF = {"theorem2": "theorem2", "theorem3": "theorem3", "prop1": "prop1"}
BEYOND = 1.2  # the simulated horizon past the largest certified settling bound of the starts
FIRST_WINDOW = 1.0  # units of scaled time lambda t of a phase's first simulated window (the windows continue)
FLOOR_CHECK = 10.0  # a settled trajectory's floor must stay this many times inside the tolerance


def covered_plant(theorem: str, plant: PlantBounds) -> PlantBounds:
    """The plant ``theorem``'s certificate covers, the one its confirmation simulates: Theorem 2's has the
    constant, known ``gamma = gamma_m`` its control divides by (docs/theory.md §3); Theorem 3's and
    Proposition 1's are all of ``plant``. (Simulated on a varying ``gamma``, a Theorem 2 tuning is outside its
    certificate: a trajectory leaving the envelope there would refute nothing.)"""
    return replace(plant, gamma_M=plant.gamma_m, gammabar=0.0) if theorem == "theorem2" else plant


def perturbation_scenario(plant: PlantBounds, theta_gamma, theta_phi) -> Scenario:
    """``gamma`` and ``phi`` that reach every bound of ``plant``, with the given phases (module docstring):
    two floats, or two arrays ``(N,)`` giving each trajectory of a batch its own (``gamma(t)`` is then
    ``(..., N)`` for times ``t`` of shape ``(..., 1)`` or a float)."""
    a = (plant.gamma_M - plant.gamma_m) / 2
    w_g = plant.gammabar / a if a > 0 else 0.0
    amplitude = plant.phi_M if plant.phi_M is not None else plant.phibar
    w_phi = plant.phibar / amplitude if amplitude else 0.0
    waves = Waves(
        gamma_centre=plant.gamma_d, gamma_amplitude=a, gamma_frequency=w_g, gamma_phase=theta_gamma,
        phi_amplitude=amplitude, phi_frequency=w_phi, phi_phase=theta_phi,
    )  # fmt: skip
    if np.ndim(theta_gamma) == 0:
        name = f"phases ({theta_gamma:.3g}, {theta_phi:.3g})"
    else:
        name = f"{np.size(theta_gamma)} phase pairs, one per trajectory"
    return Scenario.of_waves(name, waves, plant)


@dataclass(frozen=True)
class TunedLoop:
    """What a confirmation simulates: the loop of ``theorem`` with ``controller`` (and its ``V1``), ``gains``,
    the certificate's ``A`` and decay ``d'``, at the scale ``time_scale``."""

    theorem: str
    controller: object
    gains: HostGains
    A: float
    d_prime: float
    time_scale: float

    @classmethod
    def of_result(cls, result: CheckResult, theorem: str, time_scale: float) -> TunedLoop:
        gains = HostGains(result.input.kP, result.input.kI)
        d_prime = getattr(result, theorem).decay
        return cls(
            theorem, lyapunov_controller(result), gains, A=result.theorem1.A, d_prime=d_prime, time_scale=time_scale
        )


def confirm_tuning(result: CheckResult, theorem: str, time_scale: float, plant: PlantBounds, **options) -> dict:
    """:func:`confirm_loop` for the tuning of ``result``, ``theorem``'s loop at scale ``time_scale``."""
    return confirm_loop(TunedLoop.of_result(result, theorem, time_scale), plant, **options)


def confirm_loop(
    tuned: TunedLoop,
    plant: PlantBounds,
    *,
    initial_state=None,
    per_radius: int = 8,
    radii=(0.5, 1.0, 2.0),
    phases: int = 4,
    horizon: float = 20.0,
    steps_per_unit: float = 50.0,
    h: float | None = None,
    tol: float = 1e-3,
    seed: int = 0,
    workers: int = 2,
    progress: bool = False,
) -> dict:
    """Simulate ``tuned`` on the part of ``plant`` its theorem covers (:func:`covered_plant`, the module
    docstring); ``progress``: a line on stderr per window.

    ``phases``: phase pairs drawn with ``seed``; ``horizon``: the longest simulated time (original time; the phases
    are simulated in one batch per worker, over windows that double until its trajectories converge, at most
    :data:`BEYOND` times past its starts' largest settling bound: the module docstring). The step: by default the
    homogeneity-scaled one (:func:`certify.simulation.steps.scaled_step`), ``1 / steps_per_unit`` of the local time
    scale ``rho / (lambda R)`` (``R`` of :func:`~certify.simulation.steps.loop_rate`: a large ``kI`` needs the finer
    step), fixed below the radius of the floor law; where a settled trajectory's floor is not :data:`FLOOR_CHECK`
    times inside the tolerance, that radius is divided by 4 and the window simulated again (not below the
    tolerance's own radius). With ``h``: the fixed step ``h`` (seconds). **Returns:** a JSON-ready summary (counts,
    worst margins, the horizons simulated, the step).
    """
    plant = covered_plant(tuned.theorem, plant)
    z0 = sphere_initial_conditions(tuned.controller.r, radii, per_radius, seed)
    if initial_state is not None:
        z0 = np.vstack([np.asarray(initial_state, dtype=float), z0])
    rng = np.random.default_rng(seed)
    angles = rng.uniform(0, 2 * np.pi, size=(phases, 2))
    rate = loop_rate(tuned.controller, tuned.gains, seed=seed)
    if h is not None:
        check_positive("h", h)
    groups = np.array_split(np.arange(phases), min(workers, phases))
    options = dict(horizon=horizon, h=h, steps_per_unit=steps_per_unit, rate=rate, tol=tol, progress=progress)

    def task(g):
        return _confirm_group(tuned, plant, (groups[g], phases), (z0, angles), **options)

    runs = [run for group in fork_map(task, len(groups), workers) for run in group]
    out = _summary(runs, angles, time_scale=tuned.time_scale, tol=tol, z0=z0, with_initial=initial_state is not None)
    steps = [run["step"] for run in runs]
    step = dict(
        kind="fixed" if h is not None else "scaled",
        h=min(s["h"] for s in steps),
        steps=max(s["steps"] for s in steps),
        refinements=max(s["refinements"] for s in steps),
        floor=max(s["floor"] for s in steps),
    )
    if h is None:
        step.update(rho_min=min(s["rho_min"] for s in steps), rho_tolerance=steps[0]["rho_tolerance"])
    return dict(
        out,
        h=step["h"],
        step=step,
        rate=rate,
        steps_per_unit=steps_per_unit,
        plant=asdict(plant),
        radii=[float(r) for r in radii],
    )


def _confirm_group(tuned: TunedLoop, plant: PlantBounds, which: tuple, batch: tuple, **options) -> list[dict]:
    """The phases ``which[0]`` (of ``which[1]``) of :func:`confirm_loop` as one batch, the starts ``batch[0]`` times
    each phase pair of ``batch[1]`` (a step costs about as much for 100 trajectories as for 24), over windows that
    double until all have converged, each continuing the one before; the step refined where a floor nears the
    tolerance. **Returns:** one dict of per-trajectory checks per phase."""
    (idx, phases), (z0, angles) = which, batch
    horizon, h, tol, progress = options["horizon"], options["h"], options["tol"], options["progress"]
    time_scale, A, d_prime = tuned.time_scale, tuned.A, tuned.d_prime
    th = np.repeat(angles[idx], len(z0), axis=0)
    scenario = perturbation_scenario(plant, th[:, 0], th[:, 1])
    loop = ClosedLoop(LOOP_OF[tuned.theorem], tuned.controller, tuned.gains, time_scale=time_scale, scenario=scenario)
    rule = None
    if h is None:
        rule = scaled_step(loop, tol=tol, steps_per_unit=options["steps_per_unit"], rate=options["rate"])
    rho_tol = settling_radius(loop.r, time_scale, tol)
    starts = np.tile(z0, (len(idx), 1))
    x0 = np.concatenate([starts, np.zeros((len(starts), 1))], axis=1)
    bounds = settling_time_bound(loop_root(loop, A, x0, np.zeros(len(starts))), d_prime, time_scale)
    cap = min(horizon, BEYOND * float(np.max(bounds))) if np.all(np.isfinite(bounds)) else horizon
    T, clock, refinements, sim = min(cap, FIRST_WINDOW / time_scale), time.monotonic(), 0, None
    name = f"phase {idx[0] + 1}" if len(idx) == 1 else f"phases {idx[0] + 1}-{idx[-1] + 1}"

    def say(text):
        if progress:
            print(f"confirmation, {name} of {phases}: {text}", file=sys.stderr, flush=True)

    while True:
        step = dict(h=h) if rule is None else dict(step=rule)
        if sim is None:
            sim = simulate(loop, starts, horizon=T, progress=False, **step)
        else:  # the window doubled: the trajectories continue from where they were
            sim = extend(sim, T, progress=False, **step)
        checks = trajectory_checks(sim, tol=tol, A=A, d_prime=d_prime)
        floor = float(np.nanmax(checks["floor"], initial=0.0))
        say(
            f"{int(np.sum(checks['converged']))} of {len(starts)} trajectories converged in {T:.4g} s "
            f"({T * time_scale:.4g} units of lambda t; {sim.solution.steps} steps), "
            f"{duration(time.monotonic() - clock)}"
        )
        if rule is not None and floor > tol / FLOOR_CHECK and rule.rho_min > rho_tol:
            rule, refinements = replace(rule, rho_min=max(rule.rho_min / 4, rho_tol)), refinements + 1
            say(f"the discretisation floor reached {floor / tol:.3g} tol: the finest step divided by 4")
            sim = None  # the window simulated again from the start, with the finer step
            continue
        if T >= cap or np.all(checks["converged"]):
            break
        T = min(2 * T, cap)
    per_phase = {k: np.split(np.asarray(v), len(idx)) for k, v in checks.items()}
    step = dict(h=sim.solution.h, steps=sim.solution.steps, refinements=refinements, floor=floor / tol)
    if rule is not None:
        step.update(rho_min=rule.rho_min, rho_tolerance=rho_tol)
    return [dict(horizon=np.asarray(T), step=step, **{k: v[j] for k, v in per_phase.items()}) for j in range(len(idx))]


def _summary(runs, angles, time_scale, tol, z0, with_initial) -> dict:
    def all_of(key):
        return bool(all(np.all(run[key]) for run in runs if key in run))

    def worst(key, fn=np.max):
        return _extreme([run[key] for run in runs if key in run], fn)

    slack = [run["settling_time_bound"] - run["settling_time"] for run in runs if "settling_time_bound" in run]
    out = dict(
        trajectories=int(len(z0) * len(runs)),
        initial_states=int(len(z0)),
        phases=[list(map(float, a)) for a in angles],
        time_scale=float(time_scale),
        horizon=max(float(run["horizon"]) for run in runs),
        horizons=[float(run["horizon"]) for run in runs],
        tolerance=tol,
        converged=all_of("converged"),
        converged_count=int(sum(np.sum(run["converged"]) for run in runs)),
        envelope_ok=all_of("envelope_ok"),
        settling_ok=all_of("settling_ok"),
        max_envelope_violation=worst("max_envelope_violation"),
        max_settling_time=worst("settling_time"),
        min_settling_slack=_extreme(slack, np.min),
        max_settling_time_bound=worst("settling_time_bound"),
        max_abs_u=worst("max_abs_u"),
        cut_by_horizon=sum(_cut_by_horizon(run) for run in runs),
    )
    late = sum(int(np.sum(~run["settling_ok"])) for run in runs if "settling_ok" in run)
    out["settling_broken"] = late - out["cut_by_horizon"]  # settled after the bound, or not by a horizon past it
    if with_initial:  # the first trajectory of each phase starts at the user's initial state
        out["initial_state"] = {
            key: _extreme([run[key][:1] for run in runs], np.max)
            for key in ("max_abs_u", "settling_time", "settling_time_bound")
        }
    return out


def _cut_by_horizon(run: dict) -> int:
    """How many trajectories of a phase had not settled when its simulation stopped, before their bounds: they
    count as not converged, though nothing says they would break their bounds."""
    if "settling_time_bound" not in run:
        return 0
    unsettled = np.isnan(run["settling_time"])
    return int(np.sum(unsettled & (run["settling_time_bound"] > run["horizon"])))


def _extreme(arrays, fn) -> float | None:
    """``fn`` (``np.max``, ``np.min``) over the finite values of ``arrays``; ``None`` when there is none (no
    trajectory settled, say): JSON has no NaN."""
    values = np.concatenate([np.ravel(a) for a in arrays]) if arrays else np.empty(0)
    values = values[np.isfinite(values)]
    return float(fn(values)) if values.size else None
