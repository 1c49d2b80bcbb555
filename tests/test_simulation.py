"""Closed-loop simulation and its confirmation of the certificate (docs/theory.md §2-5, §8)."""

import json

import numpy as np
import pytest
from scipy.linalg import expm

from certify.simulation.confirmation import (
    bisect_lambda,
    certificate_root,
    check_compensation,
    check_envelope,
    check_resets,
    check_settling,
    converged,
    settling_times,
)
from certify.simulation.integrators import KERNELS, METHODS, integrate, simulate, sphere_initial_conditions
from certify.simulation.loops import LOOPS, ClosedLoop, constant_gamma_scenario
from certify.simulation.runs import simulate_to_json
from controllers import InvalidParameterError, Weights, components, faces, make_controller, numpy_namespace
from controllers.host import HostGains, host_terms
from controllers.plants import Scenario, paper_scenario

CONTROLLERS = ("hong", "modified-hong", "modified-hong-v")
GAINS = HostGains(1.0, 1.0)


def make_loop(kind, controller, time_scale=1.0, reset_period=None):
    plant = {"theorem2": constant_gamma_scenario(), "theorem3": paper_scenario(), "prop1": paper_scenario()}.get(kind)
    return ClosedLoop(kind, controller, GAINS, time_scale, plant, reset_period)


# ------------------------------------------------------------------ a sampled certificate, for these tests only
# TODO(certificate): replace by the library's sampled/certified constants (certify.sampled.extrema) once merged.
# A small self-contained estimate of docs/theory.md §2: dense midpoint grids on the 2n faces of the unit sphere of
# R^{r+1} (no point has z = 0, where d_r V1 is undefined), A above A_pos and A_dec, d = min(-Wdot/W^{2/3}),
# d' = d/2. At z = 0 on the xi faces the ratio is 2 kI / A^{2/3} exactly (a = 0, b = -xi^2, W = A V^{3/2});
# it is included because for r >= 2 the minimum sits there (docs/theory.md §6).


def sampled_certificate(ctrl, gains, per_axis):
    """``(A, d', c2, v1)`` from the samples (``c2 = max |d_xi W| / W^{2/3}``, ``v1 = max |d_r V1|``)."""
    r = ctrl.r
    g = (np.arange(per_axis) + 0.5) / per_axis * 2 - 1
    free = np.stack(np.meshgrid(*([g] * r), indexing="ij"), -1).reshape(-1, r)
    x = np.concatenate([f.embed(free) for f in faces(r + 1)])
    t = ctrl.terms(components(x[:, :r]))
    ht = host_terms(t.chain, x[:, r], gains)
    assert np.all(ht.a < 0), "H1 fails on the samples"
    lo = max(np.max(t.chain.zr * ht.xi / (ht.V * ht.sqrtV)), np.max(ht.b / -ht.a))  # A_pos, A_dec
    d, A = max(
        (min(np.min(-ht.Wdot(A) / ht.W(A) ** (2 / 3)), 2 * gains.kI / A ** (2 / 3)), A)
        for A in lo * np.geomspace(1.01, 30, 80)
    )
    c2 = np.max(np.abs(ht.dxi_W(A)) / ht.W(A) ** (2 / 3))
    return A, d / 2, c2, np.max(np.abs(t.drV1))


# ------------------------------------------------------------------ integrators


class LinearFeedback:
    """A smooth stand-in for a controller (same interface): ``u0 = -k . z``, ``d_r V1 = z_r``."""

    name = "linear"

    def __init__(self, k):
        self.r, self.gains = len(k), tuple(k)

    def feedback(self, z, xp=None):
        return -sum(k * zi for k, zi in zip(self.gains, z)), z[-1]


@pytest.mark.parametrize(
    "method", [pytest.param(m, marks=pytest.mark.slow) if METHODS[m].implicit else m for m in METHODS]
)
def test_order_on_a_smooth_problem(method):
    """Error at t = 2 on a linear HOST loop (lambda = 1.3) against h: the slope is the scheme's declared order."""
    time_scale = 1.3
    loop = ClosedLoop("host", LinearFeedback((1.0, 2.0)), GAINS, time_scale)
    D = Weights(2).time_scaling(time_scale)
    M = np.array([[0.0, 1.0, 0.0], [-D[0], -2.0 * D[1], 1.0], [0.0, -time_scale * D[1], 0.0]])  # X' = M X
    x0 = np.array([1.0, -0.5, 0.0])
    exact = expm(2.0 * M) @ x0
    hs = 2.0 / np.array([200, 400, 800, 1600])
    errors = [
        np.max(
            np.abs(simulate(loop, x0[:2], horizon=2.0, h=h, method=method, progress=False).solution.X[-1, 0] - exact)
        )
        for h in hs
    ]
    slope = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert abs(slope - METHODS[method].order) < 0.1, (slope, errors)


@pytest.mark.parametrize("kind", ["pure", "host", "theorem3", "prop1"])
@pytest.mark.parametrize("name", ["hong", "modified-hong-v"])
@pytest.mark.parametrize("r", [1, 4])
def test_implicit_step_solves_the_implicit_equation(kind, name, r):
    """X+ = X + dt rhs(t + dt, X+), except where the step slides on modified Hong's switching surface."""
    loop = make_loop(kind, make_controller(name, r, (1.0, 1.0, 4.0, 8.0)[-r:]), time_scale=1.5)
    X = np.random.default_rng(1).normal(size=(100, loop.n)) * 2
    dt = 1e-2
    Xn = loop.implicit_euler_step(0.4, X, dt)
    solved = np.all(np.isclose(Xn, X + dt * loop.rhs(0.4 + dt, Xn), rtol=1e-9, atol=1e-12), axis=1)
    y = Xn[:, :r] * Weights(r).time_scaling(1.5)
    v = loop.controller.terms(components(y)).v[r - 2] if r > 1 else 0.0
    on_surface = np.abs(y[:, r - 1] - v) <= 1e-9 * np.abs(v)
    assert np.all(solved | on_surface)
    assert name == "modified-hong-v" or solved.all()


@pytest.mark.slow
def test_implicit_euler_goes_below_the_explicit_floor():
    """docs/theory.md §8: explicit Euler stalls at |z_i| ~ h^{r+2-i}; implicit Euler takes z far lower (its eta still
    moves by ~ kI v1 h per step, d_r V1 being discontinuous at z = 0, and re-excites z now and then)."""
    loop = make_loop("host", make_controller("hong", 2, (1.0, 2.0)))
    floor = {}
    for method in METHODS:
        sim = simulate(loop, (1.0, -1.0), horizon=8.0, h=1e-2, method=method, record_every=1, progress=False)
        floor[method] = np.median(np.max(np.abs(sim.z[sim.t > 6.0, 0]), axis=1))
    assert floor["implicit-euler"] < 1e-4 * floor["euler"], floor


@pytest.mark.parametrize("kind", LOOPS)
@pytest.mark.parametrize("name", CONTROLLERS)
def test_batch_and_single_agree_exactly(kind, name):
    """rhs(t, X)[i] == rhs(t, X[i]) bit for bit, for every loop and controller."""
    loop = make_loop(kind, make_controller(name, 3, (1.0, 2.0, 3.0)), time_scale=1.7)
    X = np.random.default_rng(0).normal(size=(64, loop.n)) * 2
    F = loop.rhs(0.3, X)
    assert F.shape == X.shape
    for i in range(X.shape[0]):
        assert np.array_equal(F[i], loop.rhs(0.3, X[i]))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_the_origin_is_an_equilibrium_of_the_pure_and_host_loops(name):
    """At z = 0 the formulas of u0 and d_r V1 give 0 * inf; the loop uses their limits (0), so a start at
    the origin stays there (it was once reported diverged), and a start beside it is unaffected."""
    for kind in ("pure", "host"):
        loop = make_loop(kind, make_controller(name, 3, (1.0, 2.0, 3.0)), time_scale=1.0)
        X = np.zeros((2, loop.n))
        X[1, 0] = 1e-3
        F = loop.rhs(0.0, X)
        assert np.array_equal(F[0], np.zeros(loop.n))
        assert np.all(np.isfinite(F[1])) and np.any(F[1] != 0)
        sim = simulate(loop, np.zeros(3), horizon=0.5, h=1e-3, record_every=50, progress=False)
        assert not sim.solution.diverged.any()
        assert np.array_equal(sim.solution.X[-1], np.zeros((1, loop.n)))


@pytest.mark.slow
def test_batch_single_and_workers_give_the_same_trajectories():
    loop = make_loop("theorem3", make_controller("hong", 2, (1.0, 2.0)), time_scale=1.3)
    z0 = sphere_initial_conditions(2, (0.5, 2.0), 3, seed=4)
    for method in METHODS:
        run = dict(horizon=2.0, h=1e-2, record_every=7, method=method, progress=False)
        batch = simulate(loop, z0, **run).solution
        assert np.array_equal(simulate(loop, z0, workers=2, **run).solution.X, batch.X)
        for i in range(z0.shape[0]):
            single = simulate(loop, z0[i], **run).solution
            assert np.array_equal(single.X[:, 0], batch.X[:, i])
            assert np.array_equal(single.X_before_jump[:, 0], batch.X_before_jump[:, i])


def test_resets_are_hit_exactly_and_zero_the_integral():
    loop = make_loop("theorem3", make_controller("hong", 2, (1.0, 2.0)), time_scale=3.0, reset_period=0.7)
    sim = simulate(loop, (1.0, -0.5), horizon=3.0, h=1e-3, record_every=100, progress=False)
    sol = sim.solution
    expected = np.arange(1, 13) * (0.7 / 3.0)
    assert np.array_equal(sol.jump_times, expected)  # n h_R / lambda
    at = np.nonzero(np.isin(sol.t, expected))[0]
    assert at.size == expected.size
    assert np.all(sim.eta[at, 0] == 0.0)
    assert np.all(sol.X_before_jump[:, 0, 2] != 0.0)
    assert np.array_equal(sol.X[at, 0, :2], sol.X_before_jump[:, 0, :2])  # z is continuous at a reset
    # 0.7, 1.4, 2.1, 2.8 are grid nodes k h (to rounding) and replace them; the 8 others split a step in two
    assert sol.steps == 3000 + 8


def test_time_scaling_is_the_scaled_system_mapped_back():
    """Simulating with lambda == simulating y = D_lambda z in tau = lambda t with phi(tau/lambda), gamma(tau/lambda)."""
    time_scale, h, T = 2.5, 1e-3, 1.5
    ctrl = make_controller("hong", 3, (1.0, 2.0, 3.0))
    plant = paper_scenario()
    scaled_plant = Scenario(
        "scaled", lambda tau: plant.phi(tau / time_scale), lambda tau: plant.gamma(tau / time_scale), plant.bounds
    )
    z0 = sphere_initial_conditions(3, (1.0,), 4, seed=2)
    D = Weights(3).time_scaling(time_scale)
    for kind in ("pure", "host", "prop1"):
        original = simulate(
            ClosedLoop(kind, ctrl, GAINS, time_scale, plant if kind == "prop1" else None),
            z0,
            horizon=T,
            h=h,
            record_every=10,
            progress=False,
        )
        scaled = simulate(
            ClosedLoop(kind, ctrl, GAINS, 1.0, scaled_plant if kind == "prop1" else None),
            z0 * D,
            horizon=time_scale * T,
            h=time_scale * h,
            record_every=10,
            progress=False,
        )
        np.testing.assert_allclose(scaled.t, time_scale * original.t, rtol=1e-12)
        np.testing.assert_allclose(scaled.z / D, original.z, rtol=1e-9, atol=1e-10)
        if kind != "pure":
            np.testing.assert_allclose(scaled.eta, original.eta, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(scaled.extended_state(), original.extended_state(), rtol=1e-9, atol=1e-10)


# ------------------------------------------------------------------ the certificate along trajectories


@pytest.mark.parametrize("r, gains, per_axis, horizon", [(1, (1.0,), 4000, 8.0), (2, (1.0, 2.0), 200, 12.0)])
@pytest.mark.parametrize("time_scale", [1.0, 2.0])
def test_envelope_and_settling_bound(r, gains, per_axis, horizon, time_scale):
    """r = 1 (super-twisting) and r = 2 (Hong): every trajectory of a seeded batch on spheres of three radii
    stays below the decay envelope until the Euler floor, and settles before 3 W(x0)^{1/3} / (d' lambda)."""
    ctrl = make_controller("hong", r, gains)
    A, d_prime, _, _ = sampled_certificate(ctrl, GAINS, per_axis)
    h = 2e-3 / time_scale
    sim = simulate(
        ClosedLoop("host", ctrl, GAINS, time_scale),
        sphere_initial_conditions(r, (0.3, 1.0, 3.0), 12, seed=r),
        horizon=horizon / time_scale,
        h=h,
        record_every=1,
        progress=False,
    )
    root = certificate_root(sim, A)
    assert np.all(root[0] > 0)
    envelope = check_envelope(sim.t, root, d_prime=d_prime, time_scale=time_scale, floor=20 * time_scale * h)
    assert envelope.ok.all(), envelope.worst
    assert np.all(envelope.checked_until < sim.t[-1])  # the floor is reached: the check covered the transient
    settling = check_settling(sim.t, sim.z, root[0], d_prime=d_prime, time_scale=time_scale, tol=1e-3)
    assert settling.ok.all(), (settling.observed, settling.bound)
    assert converged(sim, tol=1e-3).all()


def test_envelope_reports_its_largest_violation():
    t = np.linspace(0, 1, 5)
    root = np.array([[1.0, 1.0], [0.9, 1.0], [0.8, 0.9], [0.01, 0.9], [0.5, 0.9]])
    check = check_envelope(t, root, d_prime=0.6, time_scale=1.0, floor=0.05)  # envelope 1 - 0.2 t
    np.testing.assert_allclose(check.max_violation, [0.0, 0.1])
    np.testing.assert_array_equal(check.ok, [True, False])
    np.testing.assert_array_equal(check.checked_until, [0.75, 1.0])  # the first record stops at the floor


def test_settling_time_is_the_last_entry_below_tolerance():
    t = np.arange(5.0)
    z = np.array([[5.0, 1.0], [0.0, 1.0], [2.0, 0.0], [0.0, 0.0], [0.0, 3.0]])[..., None]
    np.testing.assert_array_equal(settling_times(t, z, tol=0.5), [3.0, np.nan])


def test_perturbed_loop_compensates_the_perturbation():
    """Proposition 1 (and Theorem 2): after convergence u = -phi/gamma (paper, Figure s_u)."""
    ctrl = make_controller("hong", 2, (1.0, 2.0))
    for kind in ("prop1", "theorem2"):
        sim = simulate(
            make_loop(kind, ctrl, time_scale=2.0),
            sphere_initial_conditions(2, (1.0,), 4, seed=0),
            horizon=8.0,
            h=1e-3,
            record_every=10,
            progress=False,
        )
        settle = settling_times(sim.t, sim.z, tol=1e-3)
        assert np.all(settle < 6.0)
        comp = check_compensation(sim, after=settle)
        assert np.all(comp.max_residual < 0.05) and np.all(comp.final_residual < 0.01), comp


def test_reset_excursions_within_the_bound():
    """Theorem 3: each reset moves xi by at most (gamma_M/gamma_d) kI v1 h and W^{1/3} by at most c2/3 of that."""
    ctrl = make_controller("hong", 2, (1.0, 2.0))
    A, d_prime, c2, v1 = sampled_certificate(ctrl, GAINS, 200)
    sim = simulate(
        make_loop("theorem3", ctrl, time_scale=3.0),
        sphere_initial_conditions(2, (0.5, 2.0), 3, seed=9),
        horizon=4.0,
        h=1e-3,
        record_every=5,
        progress=False,
    )
    check = check_resets(sim, A=A, d_prime=d_prime, c2=c2, v1=v1, slack=20 * 3.0 * 1e-3)
    assert check.times.size == 12
    assert check.ok.all()
    assert np.all(check.root_after <= check.root_before + check.root_jump_bound)


def test_lambda_bisection_brackets_the_empirical_scale():
    ctrl = make_controller("hong", 1, (1.5,))
    z0 = sphere_initial_conditions(1, (0.5, 2.0), 3, seed=3)
    search = bisect_lambda(
        lambda time_scale: make_loop("prop1", ctrl, time_scale),
        z0,
        lam0=4.0,
        lam_min=0.01,
        tau_horizon=12.0,
        tau_step=4e-3,
        tol=1e-3,
        iterations=4,
    )
    assert search.converged_at_lam0
    assert search.lam_emp is not None and search.lam_emp <= 4.0 and search.ratio >= 1.0
    assert search.lam_fail is not None and search.lam_fail < search.lam_emp
    fractions = dict(search.trials)
    assert fractions[search.lam_emp] == 1.0 and fractions[search.lam_fail] < 1.0


# ------------------------------------------------------------------ entry point and validation


def test_simulate_to_json_reports_every_loop():
    reports = simulate_to_json(
        "paper",
        r=2,
        gains=(1.0, 2.0),
        z0=(1.0, -1.0),
        h=2e-3,
        horizon=6.0,
        A=30.0,
        d_prime=0.6,
        batch=6,
        progress=False,
    )
    assert [r["loop"] for r in reports] == ["pure", "host", "prop1"]
    keys = {
        "scenario",
        "controller",
        "lambda",
        "h",
        "T",
        "converged",
        "settling_time",
        "settling_time_bound",
        "envelope_ok",
        "max_envelope_violation",
        "final_abs_z",
    }
    for report in reports:
        assert keys <= report.keys()
        assert report["converged"] is True and report["monte_carlo"]["count"] == 6
    assert reports[0]["settling_time_bound"] is None  # the pure loop has no W certificate
    assert reports[1]["settling_time_bound"] > reports[1]["settling_time"]
    assert "final_u_plus_phi_over_gamma" in reports[2]
    json.dumps(reports)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(kind="pid"), "`kind`"),
        (dict(kind="prop1"), "`scenario` is required"),
        (dict(kind="host", scenario=paper_scenario()), "`scenario` must be None"),
        (dict(kind="host", reset_period=1.0), "`reset_period`"),
        (dict(kind="host", time_scale=0.0), "`time_scale`"),
    ],
)
def test_bad_loops(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        ClosedLoop(controller=make_controller("hong", 2, (1.0, 2.0)), **kwargs)


def test_bad_runs():
    loop = make_loop("host", make_controller("hong", 2, (1.0, 2.0)))
    with pytest.raises(InvalidParameterError, match="`method`"):
        simulate(loop, (1.0, 0.0), horizon=1.0, method="rk45")
    with pytest.raises(InvalidParameterError, match="`z0`"):
        simulate(loop, (1.0, 0.0, 0.0), horizon=1.0)
    with pytest.raises(InvalidParameterError, match="`jumps`"):
        integrate(loop, np.zeros((1, 3)), horizon=1.0, jumps=(2.0,), jump=loop.reset)
    with pytest.raises(InvalidParameterError, match="`implicit_euler_step`"):
        integrate(Blowup(), np.zeros((1, 1)), horizon=1.0, method="implicit-euler")
    with pytest.raises(InvalidParameterError, match="`horizon`"):
        simulate(loop, (1.0, 0.0), horizon=-1.0)


class Blowup:
    """x' = x^2: from x(0) = 1 the solution blows up at t = 1."""

    @staticmethod
    def rhs(t, X):
        return X * X


def test_divergence_is_data():
    sol = integrate(Blowup(), np.array([[1.0], [-1.0]]), horizon=2.0, h=1e-3, progress=False)
    assert sol.diverged.tolist() == [True, False]
    assert 0.9 < sol.divergence_time[0] < 1.2 and np.isnan(sol.divergence_time[1])
    assert np.isnan(sol.X[-1, 0, 0]) and np.isfinite(sol.X[-1, 1, 0])


@pytest.mark.parametrize("name", CONTROLLERS)
@pytest.mark.parametrize("r", [1, 2, 4, 6])
def test_simulation_namespace_is_bit_identical_to_numpy(name, r):
    from controllers.arith.fast_floats import simulation_namespace

    ctrl = make_controller(name, r, np.linspace(1.0, 3.0, r))
    z = np.random.default_rng(r).normal(size=(200, r)) * 3
    z[:5, 0] = 0.0
    with np.errstate(all="ignore"):
        for fast, ref in zip(ctrl.feedback(components(z), simulation_namespace), ctrl.feedback(components(z))):
            assert np.array_equal(fast, ref, equal_nan=True)


def test_paper_figures_from_saved_data(tmp_path):
    from certify.simulation.runs import write_paper_data
    from reports.paper_figures import plot_directory

    reports = write_paper_data(tmp_path, controllers=("hong",), h=1e-3, horizon=0.2, record_every=5, progress=False)
    assert [r["loop"] for r in reports] == ["pure", "host", "prop1"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hong_host.npz", "hong_perturbed.npz", "hong_pure.npz"]
    pngs = plot_directory(tmp_path)
    assert [p.name for p in pngs] == ["hong_host.png", "hong_perturbed.png", "hong_pure.png"]
    assert all(p.stat().st_size > 10_000 for p in pngs)


@pytest.mark.parametrize("name", ["hong", "modified-hong"])
def test_a_bundle_of_loops_gives_each_loop_its_own_trajectory_bit_for_bit(name):
    """The paper's three runs of a controller in one batch (certify.simulation.bundle) are the runs alone."""
    from certify.simulation.bundle import simulate_bundle
    from certify.simulation.loops import scenario_loops
    from controllers.plants import PAPER_EXAMPLE

    loops = scenario_loops("paper", make_controller(name, PAPER_EXAMPLE.order, PAPER_EXAMPLE.gains))
    run = dict(horizon=0.05, h=1e-4, record_every=7, kernel="numpy")
    for alone, together in zip(
        (simulate(loop, PAPER_EXAMPLE.z0, progress=False, **run) for loop in loops),
        simulate_bundle(loops, PAPER_EXAMPLE.z0, **run),
    ):
        assert together.loop is alone.loop and together.solution.X.shape == alone.solution.X.shape
        assert np.array_equal(together.solution.X, alone.solution.X)
        assert np.array_equal(together.control(), alone.control())


# ------------------------------------------------------------------ the homogeneity-scaled step (docs/theory.md §8)


def _rule(loop, **kw):
    from certify.simulation.steps import scaled_step

    return scaled_step(loop, tol=1e-3, **kw)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", CONTROLLERS)
def test_the_scaled_euler_map_commutes_with_the_dilation(method, name):
    """With h = epsilon rho(x) / (lambda R) the Euler map of the nominal loop is homogeneous of degree 0:
    one step from psi_e(x) is psi_e of one step from x (docs/theory.md §8), at every scale e."""
    from certify.simulation.steps import ScaledStep

    loop = make_loop("host", make_controller(name, 3, (1.0, 2.0, 3.0)))
    rule = ScaledStep(epsilon=0.02, rate=10.0, rho_min=1e-12)
    weights = Weights(3)
    X = np.random.default_rng(5).normal(size=(40, 4))

    def step(X):
        h = rule.steps(loop.homogeneous_radius(0.0, X), 1.0)
        return METHODS[method].step(loop, 0.0, X, h)

    with np.errstate(all="ignore"):
        reference = step(X)
        for e in (1e-3, 0.2, 7.0, 1e4):
            np.testing.assert_allclose(step(weights.dilate(X, e)), weights.dilate(reference, e), rtol=1e-9)


def test_the_radius_is_that_of_the_scaled_extended_state():
    from certify.simulation.steps import homogeneous_radius

    loop = make_loop("prop1", make_controller("hong", 2, (1.0, 2.0)), time_scale=3.0)
    X = np.random.default_rng(2).normal(size=(30, 3))
    t = np.linspace(0.0, 2.0, 30)
    x = loop.extended_state(t, X)
    expected = np.max(np.abs(x) ** np.array([1 / 3, 1 / 2, 1.0]), axis=1)  # q / p_i = 1/(r + 2 - i)
    np.testing.assert_allclose(loop.homogeneous_radius(t, X), expected, rtol=1e-14)
    np.testing.assert_allclose(homogeneous_radius(Weights(2).dilate(x, 5.0), Weights(2)), 5 ** (1 / 3) * expected)


def test_the_scaled_step_is_clipped_by_the_perturbations_and_the_floor():
    """h is epsilon of the local time scale between its clips: at most epsilon times the perturbations' own time
    scale (phi = sin t: 1 s), and fixed below the floor law's radius."""
    loop = make_loop("prop1", make_controller("hong", 2, (1.0, 2.0)), time_scale=2.0)
    rule = _rule(loop)
    assert rule.h_max == pytest.approx(0.02)  # 50 steps per radian of sin t (gamma's own scale is 2 s)
    lam, R = 2.0, rule.rate
    rho = np.array([0.0, rule.rho_min / 2, rule.rho_min, 3 * rule.rho_min, 1e9])
    expected = np.minimum(0.02 / (lam * R) * np.maximum(rho, rule.rho_min), 0.02)
    np.testing.assert_array_equal(rule.steps(rho, lam), expected)
    assert rule.finest(lam) == expected[0] == expected[1] == expected[2] < expected[3] < expected[4] == 0.02
    assert _rule(make_loop("host", loop.controller)).h_max == np.inf  # the pure chain has no perturbation


@pytest.mark.parametrize("kind", ["pure", "host"])
def test_a_start_at_the_origin_stays_there_and_one_inside_the_tolerance_settles_at_zero(kind):
    loop = make_loop(kind, make_controller("hong", 3, (1.0, 2.0, 3.0)), time_scale=1.5)
    # the sphere of radius 1e-10: |z_i| <= 1e-10^(p_i) <= 1e-5, far enough inside the tolerance 1e-3 for the transient
    inside = sphere_initial_conditions(3, (1e-10,), 4, seed=3)
    z0 = np.vstack([np.zeros(3), inside])
    sim = simulate(loop, z0, horizon=2.0, step=_rule(loop), progress=False)
    assert np.array_equal(sim.solution.X[:, 0], np.zeros((sim.t.size, loop.n)))
    assert sim.solution.step_counts[0] > 0 and not sim.solution.diverged.any()
    np.testing.assert_array_equal(settling_times(sim.t, sim.z, tol=1e-3), np.zeros(5))
    assert converged(sim, tol=1e-3).all()


@pytest.mark.slow
def test_with_the_scaled_step_batch_single_and_workers_give_the_same_trajectories():
    """Each trajectory steps on its own time: the others, the chunks and the workers change nothing, bit for bit."""
    loop = make_loop("theorem3", make_controller("hong", 2, (1.0, 2.0)), time_scale=1.3)
    z0 = sphere_initial_conditions(2, (0.5, 2.0), 3, seed=4)
    for method in METHODS:
        run = dict(horizon=0.6, step=_rule(loop), record_interval=0.01, method=method, progress=False)
        batch = simulate(loop, z0, **run).solution
        assert np.array_equal(simulate(loop, z0, workers=2, **run).solution.X, batch.X)
        for i in range(z0.shape[0]):
            single = simulate(loop, z0[i], **run).solution
            assert np.array_equal(single.X[:, 0], batch.X[:, i])
            assert np.array_equal(single.X_before_jump[:, 0], batch.X_before_jump[:, i])
            assert single.step_counts[0] == batch.step_counts[i]


def test_with_the_scaled_step_resets_are_hit_exactly_and_zero_the_integral():
    loop = make_loop("theorem3", make_controller("hong", 2, (1.0, 2.0)), time_scale=3.0, reset_period=0.7)
    sim = simulate(loop, (1.0, -0.5), horizon=3.0, step=_rule(loop), record_interval=0.1, progress=False)
    sol = sim.solution
    expected = np.arange(1, 13) * (0.7 / 3.0)
    assert np.array_equal(sol.jump_times, expected)
    at = np.nonzero(np.isin(sol.t, expected))[0]
    assert at.size == expected.size and np.all(sim.eta[at, 0] == 0.0) and np.all(sol.X_before_jump[:, 0, 2] != 0)
    assert np.array_equal(sol.X[at, 0, :2], sol.X_before_jump[:, 0, :2])
    records = np.union1d(np.round(np.arange(31) * 0.1, 9), np.round(expected, 9))  # every 0.1 s, and the resets
    assert np.array_equal(np.round(sol.t, 9), records)


def test_with_the_scaled_step_a_bundle_gives_each_loop_its_own_trajectory_bit_for_bit():
    from certify.simulation.bundle import simulate_bundle
    from certify.simulation.loops import scenario_loops
    from controllers.plants import PAPER_EXAMPLE

    loops = scenario_loops("paper", make_controller("hong", PAPER_EXAMPLE.order, PAPER_EXAMPLE.gains))
    run = dict(horizon=0.5, step=_rule(loops[1]), record_interval=0.01, kernel="numpy")
    for alone, together in zip(
        (simulate(loop, PAPER_EXAMPLE.z0, progress=False, **run) for loop in loops),
        simulate_bundle(loops, PAPER_EXAMPLE.z0, **run),
    ):
        assert np.array_equal(together.solution.X, alone.solution.X)
        assert together.solution.steps == alone.solution.steps


def test_a_scaled_step_and_a_fixed_one_exclude_each_other():
    loop = make_loop("host", make_controller("hong", 2, (1.0, 2.0)))
    with pytest.raises(InvalidParameterError, match="not both"):
        simulate(loop, (1.0, 0.0), horizon=1.0, h=1e-3, step=_rule(loop))
    with pytest.raises(InvalidParameterError, match="`record_interval`"):
        simulate(loop, (1.0, 0.0), horizon=1.0, h=1e-3, record_interval=0.1)
    with pytest.raises(InvalidParameterError, match="`record_every`"):
        simulate(loop, (1.0, 0.0), horizon=1.0, step=_rule(loop), record_every=3)
    with pytest.raises(InvalidParameterError, match="`homogeneous_radius`"):
        integrate(Blowup(), np.zeros((1, 1)), horizon=1.0, step=_rule(loop))


# ------------------------------------------------------------------ the compiled kernel (certify.simulation.compiled)


def _synthesised(r):
    from controllers.synthesised import LevelTerm, Monomial, Synthesised

    base = make_controller("hong", r, (1.0, 1.0, 4.0, 80.0)[-r:] if r < 4 else (1.0, 1.0, 4.0, 80.0))
    from fractions import Fraction

    basis = (
        LevelTerm(r, 1),
        Monomial((Fraction(0),) * (r - 2) + (base.exponents.degree / base.weights.p[r - 2],), (False,) * (r - 1)),
    )
    return Synthesised(base, basis, (0.7, 1.3))


def _compiled_feedback_at(ctrl, z):
    from certify.simulation.compiled import compiled_feedback, feedback_kernel

    program = compiled_feedback(ctrl)
    t = program.tape
    regs, tape = np.empty(max(t.slots, 1)), (t.code, t.slot, t.consts, t.outputs, program.nint, program.af)
    return np.array([feedback_kernel(tape, y, regs) for y in z])


def _feedback_controller(name, r):
    if name != "synthesised":
        return make_controller(name, r, np.linspace(1.0, 3.0, r))
    from controllers.synthesised import Synthesised, default_basis

    base = make_controller("hong", r, (1.0, 1.0, 4.0, 80.0)[4 - r :])
    basis = default_basis(base)
    return Synthesised(base, basis, np.linspace(0.2, 1.0, len(basis)))


@pytest.mark.parametrize("r", [1, 2, 3, 4])
@pytest.mark.parametrize("name", CONTROLLERS + ("synthesised",))
def test_the_compiled_feedback_equals_the_numpy_feedback(name, r):
    """On uniform sphere points and on the strata z_j = 0, dilated to radii 1e-6 to 1e3, (u0, d_r V1) of the
    compiled tape equal numpy's to 1e-13 relative (to the outputs' size at that radius, where a value cancels far
    below it: d_r V1 = V^(lam - 1) w_r, w_r a difference of powers). At the origin both are 0."""
    from certify.core.sphere import face_points

    if name == "synthesised" and r == 1:
        pytest.skip("r = 1 has nothing to synthesise")
    ctrl = _feedback_controller(name, r)
    rng = np.random.default_rng(r)
    uniform = face_points(r, 2000, rng)
    strata = face_points(r, 1000, rng)
    strata[rng.random(strata.shape) < 0.4] = 0.0
    strata = Weights(r).project(strata[np.any(strata != 0, axis=1)])
    for radius in (1e-6, 1.0, 1e3):
        z = Weights(r).dilate(np.concatenate([uniform, strata]), radius)
        with np.errstate(all="ignore"):
            reference = np.stack(ctrl.feedback(components(z)), axis=1)
        keep = ~np.asarray(ctrl.near_switching(components(z), rtol=1e-9))  # the sign of ~0 is no formula's
        difference = np.abs(_compiled_feedback_at(ctrl, z) - reference)[keep]
        size = np.abs(reference[keep]) + np.median(np.abs(reference[keep]), axis=0)
        assert np.all(difference <= 1e-13 * size), (radius, np.max(difference / size, axis=0))
        assert np.mean(difference <= 1e-13 * np.abs(reference[keep])) > 0.998  # nearly everywhere of the value too
    assert tuple(_compiled_feedback_at(ctrl, np.zeros((1, r)))[0]) == (0.0, 0.0)


@pytest.mark.parametrize("r", [2, 3, 4])
@pytest.mark.parametrize("name", CONTROLLERS + ("synthesised",))
def test_the_compiled_feedback_is_as_accurate_as_numpy_near_the_error_zero_sets(name, r):
    """Near w_k = 0 (z_k beside v_(k-1), where the modified controller switches at k = r) the feedback cancels and
    neither float evaluation has 13 digits: against 50-digit arithmetic at the same float points the compiled
    one's relative errors are numpy's, at the median, the 90th and 99th percentiles and the largest (within a
    factor 2, or 1e-15)."""
    import mpmath

    from certify.core.sphere import face_points
    from controllers.arith.floats import mpmath_namespace

    ctrl = _feedback_controller(name, r)
    rng = np.random.default_rng(10 + r)
    z = face_points(r, 150, rng)
    k = rng.integers(1, r, size=len(z))  # z_(k+1) moved next to v_k
    for i in range(len(z)):
        v = ctrl.lower_levels(tuple(z[i]), numpy_namespace)[0][k[i] - 1] if hasattr(ctrl, "lower_levels") else None
        v = v if v is not None else ctrl.base.lower_levels(tuple(z[i]), numpy_namespace)[0][k[i] - 1]
        z[i, k[i]] = v * (1 + rng.choice([-1, 1]) * 10.0 ** rng.uniform(-12, -3))
    with np.errstate(all="ignore"):
        reference = np.stack(ctrl.feedback(components(z)), axis=1)
    with mpmath.workdps(50):
        exact = np.array(
            [[float(v) for v in ctrl.feedback(tuple(mpmath.mpf(c) for c in row), mpmath_namespace)] for row in z]
        )
    compiled = _compiled_feedback_at(ctrl, z)
    quantiles = [0.5, 0.9, 0.99, 1.0]
    ours, numpys = (np.quantile(np.abs(f - exact) / np.abs(exact), quantiles, axis=0) for f in (compiled, reference))
    assert np.all(ours <= 2 * numpys + 1e-15), (ours, numpys)


@pytest.mark.parametrize("kind", LOOPS)
@pytest.mark.parametrize("name", CONTROLLERS)
def test_the_compiled_loop_follows_the_numpy_loop_step_for_step(kind, name):
    """The compiled kernel integrates each loop as the numpy one does, with the fixed and with the scaled step:
    the same records to rounding over the first ten steps, the same step counts."""
    loop = make_loop(kind, make_controller(name, 3, (1.0, 2.0, 3.0)), time_scale=1.7)
    z0 = sphere_initial_conditions(3, (0.5, 2.0), 2, seed=6)
    for run in (dict(h=1e-3, record_every=1), dict(step=_rule(loop), record_interval=1e-3)):
        sims = {k: simulate(loop, z0, horizon=0.01, kernel=k, progress=False, **run).solution for k in KERNELS}
        compiled, reference = sims["compiled"], sims["numpy"]
        assert compiled.kernel == "compiled" and reference.kernel == "numpy"
        np.testing.assert_array_equal(compiled.t, reference.t)
        np.testing.assert_allclose(compiled.X, reference.X, rtol=1e-11, atol=1e-13)
        assert np.array_equal(compiled.step_counts, reference.step_counts)


@pytest.mark.parametrize(
    "kind, name",
    [
        pytest.param(kind, name, marks=() if (kind, name) == ("pure", "hong") else pytest.mark.slow)  # seconds each
        for kind, name in [(kind, "hong") for kind in LOOPS]
        + [("theorem3", "modified-hong-v"), ("prop1", "modified-hong")]
    ],
)
def test_the_compiled_loop_reaches_the_numpy_loops_verdicts(kind, name):
    """Over 6 s, where the floor's chattering amplifies the powers' last ulps, the compiled and numpy loops
    converge alike, settle within 1% of each other (the final approach grazes the tolerance, docs/theory.md
    §8.1), reset at the same instants and take the same number of steps to 1%."""
    loop = make_loop(kind, make_controller(name, 3, (1.0, 2.0, 3.0)), time_scale=1.7)
    z0 = sphere_initial_conditions(3, (0.5, 2.0), 2, seed=6)
    for run in (dict(h=1e-3), dict(step=_rule(loop))):
        sims = {k: simulate(loop, z0, horizon=6.0, kernel=k, progress=False, **run) for k in KERNELS}
        np.testing.assert_array_equal(converged(sims["compiled"], tol=1e-3), converged(sims["numpy"], tol=1e-3))
        settle = {k: settling_times(sim.t, sim.z, tol=1e-3) for k, sim in sims.items()}
        np.testing.assert_allclose(settle["compiled"], settle["numpy"], rtol=0.01)
        assert np.array_equal(sims["compiled"].solution.jump_times, sims["numpy"].solution.jump_times)
        counts = [sim.solution.step_counts for sim in sims.values()]
        assert np.all(np.abs(counts[0] - counts[1]) <= 0.01 * counts[1])


def test_the_compiled_kernel_is_refused_where_it_does_not_apply():
    loop = make_loop("host", make_controller("hong", 2, (1.0, 2.0)))
    with pytest.raises(InvalidParameterError, match="explicit Euler only"):
        simulate(loop, (1.0, 0.0), horizon=0.1, h=1e-3, method="implicit-euler", kernel="compiled")
    custom = Scenario("custom", np.sin, lambda t: 2.0 + 0 * np.asarray(t), paper_scenario().bounds)
    with pytest.raises(InvalidParameterError, match="no closed form"):
        simulate(ClosedLoop("prop1", loop.controller, GAINS, 1.0, custom), (1.0, 0.0), horizon=0.1, kernel="compiled")
    with pytest.raises(InvalidParameterError, match="`kernel`"):
        simulate(loop, (1.0, 0.0), horizon=0.1, kernel="fortran")
    assert simulate(loop, (1.0, 0.0), horizon=0.1, method="implicit-euler", progress=False).solution.kernel == "numpy"


@pytest.mark.parametrize("kernel", KERNELS)
def test_a_simulation_extended_is_the_simulation_over_the_longer_horizon(kernel):
    """extend() continues the trajectories from their last records: the records and step counts of one run over
    [0, 1.2] (Proposition 1's loop: the perturbations run on in absolute time), and for Theorem 3's the same
    resets, on either side of the seam at 0.5 s."""
    from certify.simulation.integrators import extend

    ctrl, z0 = make_controller("hong", 2, (1.0, 2.0)), sphere_initial_conditions(2, (0.5, 2.0), 2, seed=8)
    resets = make_loop("theorem3", ctrl, time_scale=1.3, reset_period=0.3)
    run = dict(h=1e-3, record_every=10, kernel=kernel)
    whole = simulate(resets, z0, horizon=1.2, progress=False, **run).solution
    part = extend(simulate(resets, z0, horizon=0.5, progress=False, **run), 1.2, progress=False, **run).solution
    np.testing.assert_allclose(part.jump_times, whole.jump_times, rtol=1e-12)
    assert part.jump_times.size == 5 and part.X_before_jump.shape == whole.X_before_jump.shape
    loop = make_loop("prop1", ctrl, time_scale=1.3)
    whole = simulate(loop, z0, horizon=1.2, progress=False, **run).solution
    part = extend(simulate(loop, z0, horizon=0.5, progress=False, **run), 1.2, progress=False, **run).solution
    np.testing.assert_allclose(part.t, whole.t, rtol=1e-12)
    early = whole.t <= 1.0  # later the floor's chattering amplifies the seam's last ulps
    np.testing.assert_allclose(part.X[early], whole.X[early], rtol=1e-9, atol=1e-12)
    assert np.array_equal(part.step_counts, whole.step_counts) and part.horizon == 1.2
