"""The homogeneity-scaled step against a fixed reference step 100 times finer than its finest (docs/theory.md
§8.1): on the paper's runs and on r = 2, 3, 4 tunings, the same verdicts (converged, inside the envelope, before
the bound), settling times within 1% (or two records), and the envelope margins (the least gap between
W^(1/3) and the certified envelope, down to each run's floor) within 1% of W^(1/3)(0)."""

import numpy as np
import pytest

from certify.simulation.confirmation import check_envelope, check_settling, converged, loop_root, settling_times
from certify.simulation.integrators import simulate, sphere_initial_conditions
from certify.simulation.loops import ClosedLoop, scenario_loops
from certify.simulation.steps import scaled_step
from certify.simulation.tuned import perturbation_scenario
from controllers import make_controller
from controllers.host import HostGains
from controllers.plants import PAPER_EXAMPLE, PAPER_PLANT

RECORDS = 1000  # both runs record on the same grid of RECORDS intervals


def _pair(loop, z0, horizon, rule, interval=None):
    """The scaled run and the fixed reference at ``rule.finest / 100`` (rounded down to divide the record grid,
    every ``interval`` seconds, default ``horizon / RECORDS``)."""
    interval = horizon / RECORDS if interval is None else interval
    every = int(np.ceil(interval / (rule.finest(loop.time_scale) / 100)))
    scaled = simulate(loop, z0, horizon=horizon, step=rule, record_interval=interval, progress=False)
    reference = simulate(loop, z0, horizon=horizon, h=interval / every, record_every=every, progress=False)
    np.testing.assert_allclose(scaled.t, reference.t, rtol=1e-9, atol=1e-12)
    assert scaled.solution.kernel == reference.solution.kernel == "compiled"
    return scaled, reference


def _agree(scaled, reference, tol=1e-3, certificate=None):
    """The comparisons of the module docstring; ``certificate``: ``(A, d')`` for the envelope and the bound."""
    np.testing.assert_array_equal(converged(scaled, tol=tol), converged(reference, tol=tol))
    np.testing.assert_array_equal(scaled.solution.diverged, reference.solution.diverged)
    settle = [settling_times(sim.t, sim.z, tol=tol) for sim in (scaled, reference)]
    np.testing.assert_array_equal(np.isnan(settle[0]), np.isnan(settle[1]))
    seen = ~np.isnan(settle[1])
    resolution = 2 * (scaled.t[1] - scaled.t[0])
    assert np.all(np.abs(settle[0] - settle[1])[seen] <= np.maximum(0.01 * settle[1], resolution)[seen]), settle
    if certificate is None:
        return settle
    A, d_prime = certificate
    lam = scaled.loop.time_scale
    roots = [loop_root(sim.loop, A, sim.solution.X, sim.t[:, None]) for sim in (scaled, reference)]
    envelopes = [
        check_envelope(sim.t, root, d_prime=d_prime, time_scale=lam, floor=20 * lam * sim.solution.h)
        for sim, root in zip((scaled, reference), roots)
    ]  # each checked down to its own floor, as the confirmation checks it (certify.simulation.runs)
    np.testing.assert_array_equal(envelopes[0].ok, envelopes[1].ok)
    bounds = [check_settling(sim.t, sim.z, root[0], d_prime=d_prime, time_scale=lam, tol=tol) for sim, root in
              zip((scaled, reference), roots)]  # fmt: skip
    np.testing.assert_array_equal(bounds[0].ok, bounds[1].ok)
    until = np.minimum(envelopes[0].checked_until, envelopes[1].checked_until)
    checked = (reference.t[:, None] < until[None, :]) & (reference.t[:, None] > 0)
    assert np.all(checked.sum(axis=0) > 10)
    margins = []  # the smallest gap below the envelope W^(1/3)(0) - (d' lambda / 3) t, per trajectory
    for root in roots:
        envelope = root[0] - d_prime * lam / 3 * reference.t[:, None]
        margins.append(np.min(np.where(checked, envelope - root, np.inf), axis=0))
    assert np.all(np.abs(margins[0] - margins[1]) <= 0.01 * roots[1][0]), (margins, roots[1][0])
    return settle


@pytest.mark.slow
def test_the_papers_runs_agree_with_a_fixed_step_100_times_finer():
    """Hong's pure, HOST and perturbed runs of Section III (16 s, records every millisecond as the main job's):
    measured 13.411, 13.382, 13.468 s with the scaled step, 13.409, 13.383, 13.408 s with the reference."""
    for loop in scenario_loops("paper", make_controller("hong", 4, PAPER_EXAMPLE.gains)):
        scaled, reference = _pair(loop, PAPER_EXAMPLE.z0, 16.0, scaled_step(loop, tol=1e-3), interval=1e-3)
        settle = _agree(scaled, reference)
        assert np.all(settle[0] < 14.0) and np.all(settle[1] < 14.0)
        if loop.kind == "pure":
            assert round(float(settle[0][0]), 2) == round(float(settle[1][0]), 2) == 13.41


def test_the_papers_pure_hong_run_still_settles_at_13_41_s():
    """The main job's run (explicit Euler, h = 1e-4, on the compiled kernel; a step 100 times finer gives 13.409 s
    too, and the scaled step 13.411 s: the slow tier)."""
    loop = scenario_loops("paper", make_controller("hong", 4, PAPER_EXAMPLE.gains))[0]
    sim = simulate(loop, PAPER_EXAMPLE.z0, horizon=14.0, h=1e-4, record_every=10, progress=False)
    assert sim.solution.kernel == "compiled"
    assert round(float(settling_times(sim.t, sim.z, tol=1e-3)[0]), 2) == 13.41


def _tuned_loop(controller, kP, kI, time_scale, theorem="prop1", phases=2, per_radius=2):
    r = controller.r
    z0 = sphere_initial_conditions(r, (0.5, 1.0, 2.0), per_radius, seed=r)
    th = np.repeat(np.random.default_rng(r).uniform(0, 2 * np.pi, size=(phases, 2)), len(z0), axis=0)
    plant = PAPER_PLANT if theorem == "prop1" else PAPER_PLANT.__class__(2.5, 2.5, 0.0, 1.0, 1.0)
    loop = ClosedLoop(theorem, controller, HostGains(kP, kI), time_scale, perturbation_scenario(plant, *th.T))
    return loop, np.tile(z0, (phases, 1))


@pytest.mark.slow
def test_an_order_2_tuning_agrees_with_a_fixed_step_100_times_finer():
    """r = 2, Hong (1, 2), kP = kI = 1, Proposition 1's loop at lambda = 2 on the paper's plant, two phase pairs."""
    from certify.pipeline import check_tuning
    from certify.sampled.stage import CheckOptions

    result = check_tuning(2, "hong", (1.0, 2.0), 1.0, 1.0, PAPER_PLANT, CheckOptions(samples=4_000))
    loop, z0 = _tuned_loop(make_controller("hong", 2, (1.0, 2.0)), 1.0, 1.0, 2.0)
    scaled, reference = _pair(loop, z0, 8.0, scaled_step(loop, tol=1e-3))
    _agree(scaled, reference, certificate=(result.theorem1.A, result.theorem2.decay))
    assert converged(scaled, tol=1e-3).all()


@pytest.mark.slow
def test_an_order_3_tuning_agrees_with_a_fixed_step_100_times_finer():
    """r = 3, Hong (1, 2, 40), kP = kI = 1, Theorem 2's loop (gamma = gamma_m) at its sampled lambda0."""
    from certify.pipeline import check_tuning
    from certify.sampled.stage import CheckOptions

    result = check_tuning(3, "hong", (1.0, 2.0, 40.0), 1.0, 1.0, PAPER_PLANT, CheckOptions(samples=20_000))
    lam = result.theorem2.lambda0
    loop, z0 = _tuned_loop(make_controller("hong", 3, (1.0, 2.0, 40.0)), 1.0, 1.0, lam, theorem="theorem2")
    scaled, reference = _pair(loop, z0, 60.0 / lam, scaled_step(loop, tol=1e-3))
    _agree(scaled, reference, certificate=(result.theorem1.A, result.theorem2.decay))


# the r = 4 tuning of the README (l = (1, 1, 4, 80), kP = 1.075, kI = 6.672) with the V1 a sampled check
# synthesised for it (`certify check ... --A 2974 --decay-fraction 0.01 --no-rigorous --samples 50000`)
R4_THETA = (0, 0, 0, 0, 287.81356757852643, -15.347924296544388, 0, 0, 0, 130.39177365631062, -11.65264192988447,
            276.65393275389334, 33.84858728702885, 0, 0, -47.34552073798437, 0, 35.72016891946358, 21.611195171890557,
            131.17265700935883, 0, 0)  # fmt: skip


@pytest.mark.slow
def test_the_order_4_tuning_agrees_with_a_fixed_step_100_times_finer():
    """r = 4 at lambda = 184.9, Theorem 2's loop, three starts: the scaled step with the floor radius the
    confirmation refines to (a quarter of the law's: docs/theory.md §8.1)."""
    from dataclasses import replace

    from controllers.synthesised import Synthesised, default_basis

    base = make_controller("hong", 4, (1.0, 1.0, 4.0, 80.0))
    controller = Synthesised(base, default_basis(base), R4_THETA)
    loop, z0 = _tuned_loop(controller, 1.075, 6.672, 184.883, theorem="theorem2", phases=1, per_radius=1)
    rule = scaled_step(loop, tol=1e-3)
    scaled, reference = _pair(loop, z0, 4.0, replace(rule, rho_min=rule.rho_min / 4))
    _agree(scaled, reference, certificate=(2974.0, 0.000645246))
    assert converged(scaled, tol=1e-3).all()
