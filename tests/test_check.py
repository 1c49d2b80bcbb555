"""The sampled certificate (docs/theory.md §2-6): hand-computable constants, monotonicity, refutation, LP, JSON, CLI."""

import json

import mpmath
import numpy as np
import pytest

from certify.cli import main
from certify.core.results import Status
from certify.pipeline import check_tuning
from certify.sampled import extrema as K
from certify.sampled.box_program import SolverError, largest_box
from certify.sampled.stage import CheckOptions
from controllers import make_controller
from controllers.arith.floats import mpmath_namespace


@pytest.fixture(scope="module")
def super_twisting():
    return check_tuning(1, "hong", [2.0], kP=1.5, kI=1.2, options=CheckOptions(samples=20_000, seed=1))


def test_order_one_hypotheses_by_hand(super_twisting):
    """r = 1: V1 = (3/2)(2/3)^{2/3}|z|, V1dot = -(3/2)^{1/3} l |z|^{1/2}, so c = l (3/2)^{1/6}, v1 = (3/2)^{1/3}."""
    h = super_twisting.hypotheses
    assert h.H1.status is Status.SAMPLED
    assert h.H1.c == pytest.approx(2.0 * 1.5 ** (1 / 6), rel=1e-12)
    assert h.H3.v1 == pytest.approx(1.5 ** (1 / 3), rel=1e-12)
    assert h.H2.max_drV1_u0 < 0


def _order_one_closed_form(z, xi, l, kP, kI):
    """An independent implementation of docs/theory.md §2 for r = 1."""
    V1 = 1.5 * (2 / 3) ** (2 / 3) * np.abs(z)
    drV1 = 1.5 ** (1 / 3) * np.sign(z)
    u0 = -l * np.sqrt(np.abs(z)) * np.sign(z)
    V = V1 + xi**2 / (2 * kI)
    a = 1.5 * np.sqrt(V) * (drV1 * u0 + (kP - 1) * drV1 * u0)
    b = -(kP * u0 + xi) * xi + kI * z * drV1
    return V, a, b


def test_order_one_theorem1_against_closed_form(super_twisting):
    t1 = super_twisting.theorem1
    s = np.linspace(-1, 1, 200_001)
    z = np.concatenate([np.ones_like(s), -np.ones_like(s), s, s])
    xi = np.concatenate([s, s, np.ones_like(s), -np.ones_like(s)])
    V, a, b = _order_one_closed_form(z, xi, 2.0, 1.5, 1.2)
    assert t1.A_pos == pytest.approx(np.max(z * xi / V**1.5), rel=1e-6)
    W = t1.A * V**1.5 - z * xi
    assert t1.d == pytest.approx(np.min(-(t1.A * a + b) / W ** (2 / 3)), rel=1e-4)
    assert t1.A > max(t1.A_pos, t1.A_dec)


def test_minimum_over_superset_is_never_larger():
    res = check_tuning(2, "hong", [1.0, 2.0], options=CheckOptions(samples=20_000, seed=3))
    c = [v for _, v in res.hypotheses.H1.history]
    v1 = [v for _, v in res.hypotheses.H3.history]
    assert c == sorted(c, reverse=True) and v1 == sorted(v1)
    rng = np.random.default_rng(0)
    pieces = K.LyapunovPieces(
        a=-rng.uniform(0.1, 1, 1000),
        b=rng.normal(size=1000),
        P=rng.uniform(0.5, 1, 1000),
        Q=rng.uniform(-0.2, 0.2, 1000),
    )
    for A in (2.0, 5.0, 50.0):
        assert K.decay_rate(pieces, A)[0] <= K.decay_rate(pieces.head(300), A)[0]


def test_tiny_last_gain_is_refuted_with_confirmed_counterexample():
    res = check_tuning(3, "hong", [1.0, 2.0, 0.01], options=CheckOptions(samples=10_000, seed=0))
    h1 = res.hypotheses.H1
    assert h1.status is Status.REFUTED and h1.c is None
    point = h1.counterexample.point
    assert np.isclose(np.max(np.abs(point)), 1.0)  # on the sphere
    ctrl = make_controller("hong", 3, [1.0, 2.0, 0.01])
    with mpmath.workdps(60):
        t = ctrl.terms(tuple(mpmath.mpf(c) for c in point), mpmath_namespace)
        assert t.V1dot > 0
    assert float(h1.counterexample.value_high_precision) > 0
    assert res.theorem1.status is Status.NOT_APPLICABLE and res.theorem1.d is None
    assert res.refuted


def test_papers_tuning_fails_H1_for_hongs_V1():
    """docs/theory.md §9.10: the paper's simulation tuning is not covered by Theorem 1 with Hong's V1."""
    res = check_tuning(4, "hong", [1, 1, 4, 8], options=CheckOptions(samples=4_000, seed=0))
    assert res.hypotheses.H1.status is Status.REFUTED
    assert float(res.hypotheses.H1.counterexample.value_high_precision) > 0


def test_box_program_satisfies_every_sampled_constraint():
    rng = np.random.default_rng(5)
    alpha, tau, beta = rng.uniform(0, 3, 5000), rng.uniform(0, 2, 5000), rng.uniform(0.1, 1, 5000)
    box = largest_box(alpha, tau, beta, c=0.7)
    assert box.rho > 0 and box.phl > 0 and box.g > 0
    assert np.all(alpha * box.rho + tau * (box.phl + 0.7 * box.g) <= beta)
    assert box.constraints < 50  # only hull vertices enter the program


def test_box_program_unbounded_is_an_error():
    tau, beta = np.ones(10), np.ones(10)
    with pytest.raises(SolverError, match="unbounded"):
        largest_box(np.zeros(10), tau, beta, c=1.0)  # rho appears in no constraint


def test_box_program_inaccurate_status_is_an_error(monkeypatch):
    import cvxpy as cp

    def inaccurate(self, *args, **kwargs):
        self._status = cp.OPTIMAL_INACCURATE

    monkeypatch.setattr(cp.Problem, "solve", inaccurate)
    with pytest.raises(SolverError, match="optimal_inaccurate"):
        largest_box(np.ones(10), np.ones(10), np.ones(10), c=1.0)


def test_json_round_trip_and_field_names(tmp_path):
    out = tmp_path / "out.json"
    code = main(
        [
            "check",
            "--order",
            "2",
            "--controller",
            "hong",
            "--gains",
            "1,2",
            "--samples",
            "5000",
            "--no-rigorous",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    data = json.loads(out.read_text())
    assert isinstance(data["format"], int)
    assert set(data["input"]) >= {"order", "controller", "gains", "kP", "kI", "plant", "samples", "seed"}
    assert set(data["hypotheses"]["H1"]) >= {"status", "c", "counterexample", "value"}
    assert set(data["hypotheses"]["H2"]) >= {"status", "max_drV1_u0"}
    assert set(data["hypotheses"]["H3"]) >= {"status", "v1"}
    assert set(data["theorem1"]) >= {"status", "A_pos", "A_dec", "A", "d"}
    assert set(data["theorem2"]) >= {"status", "decay", "phi_star", "phi_star_paper", "lambda0"}
    assert set(data["theorem3"]) >= {
        "status",
        "delta0",
        "phi_star",
        "gamma_tilde",
        "reset_margin",
        "lambda0",
        "lambda0_paper",
    }
    assert set(data["prop1"]) >= {"status", "delta0", "Phi_star", "lambda0"}
    assert data["theorem1"]["status"] == "sampled"
    assert json.loads(json.dumps(data)) == data


def test_cli_exit_codes(tmp_path, capsys):
    assert main(["check", "--order", "3", "--gains", "1,2,0.01", "--samples", "2000", "--no-rigorous"]) == 2
    assert main(["check", "--order", "2", "--gains", "1"]) == 1
    assert "`--gains`" in capsys.readouterr().err
    assert main(["check", "--order", "2", "--gains", "1,2", "--gamma-min", "4", "--gamma-max", "3"]) == 1
    assert main(["check", "--order", "0", "--gains", "1"]) == 1
    assert main(["check", "--order", "2", "--gains", "1,x"]) == 1


def test_refined_A_dec_covers_the_sliver_the_rigorous_stage_found():
    """r = 4, l = (1, 1.5, 9, 1e9): with A_dec taken from raw samples (1.598e8) the rigorous stage
    refuted Theorem 1 at a point where b/(-a) = 1.604e8 in 50 digits (benchmarks/rigorous.py).
    Refining A_dec's extremum locally must reach past that attained value. (H1 fails for this tuning,
    see the next test, so A_dec is computed here directly.)"""
    import numpy as np

    from certify.core.problem import Problem
    from certify.core.sphere import sample_sphere
    from certify.sampled import extrema as K
    from certify.sampled.theorem1 import concat_host, extended_samples, refine_A_bounds
    from controllers import make_controller
    from controllers.host import HostGains
    from controllers.plants import PAPER_PLANT

    problem = Problem(make_controller("hong", 4, [1.0, 1.5, 9.0, 1e9]), HostGains(1.0, 1.0), PAPER_PLANT)
    opts, rng = CheckOptions(samples=200_000, seed=0), np.random.default_rng(0)
    z = sample_sphere(problem.controller, 100_000, rng).z
    with np.errstate(all="ignore"):
        t = problem.terms_at(z)
        pts, h = extended_samples(problem, z, t, opts.samples, rng)
        raw = K.decrease_bound(h)[0]
        extra = refine_A_bounds(problem, pts, h, opts.refine_starts)
        refined = K.decrease_bound(concat_host(h, problem.host_at(extra)))[0]
    assert refined >= raw and refined > 1.604e8  # (with today's sampler the raw samples already pass it)


def test_hongs_V1_fails_H1_for_the_large_gain_tuning_of_order_four():
    """At this point V1dot / V1^(1/2) = +0.0978 in 50 digits, so H1 fails for l = (1, 1.5, 9, 1e9) with Hong's V1
    (a sampled run found it first)."""
    import mpmath

    from controllers import make_controller
    from controllers.arith.floats import mpmath_namespace

    ctrl = make_controller("hong", 4, [1.0, 1.5, 9.0, 1e9])
    point = (0.06223161503757677, 0.5246633455412671, -1.0, -0.001041668609497397)
    with mpmath.workdps(50):
        t = ctrl.terms(tuple(mpmath.mpf(c) for c in point), mpmath_namespace)
        assert t.V1dot / mpmath.sqrt(t.V1) > mpmath.mpf("0.0977")
    # The violation sits in a sliver near {w_3 = 0} on the face z_3 = -1 (w_3 = -3.6e-11 there): the sampler
    # meets it for some seeds and not others; given the point, the sampled stage refutes H1 with it.
    from certify.core.problem import Problem
    from certify.core.sphere import sample_sphere
    from certify.sampled.hypotheses import sample_hypotheses
    from controllers.host import HostGains
    from controllers.plants import PAPER_PLANT

    z = np.concatenate([sample_sphere(ctrl, 2000, np.random.default_rng(0)).z, [point]])
    hyp, _ = sample_hypotheses(Problem(ctrl, HostGains(1.0, 1.0), PAPER_PLANT), z, starts=6)
    assert hyp.H1.status is Status.REFUTED and float(hyp.H1.counterexample.value_high_precision) > 0.0977


def test_a_grid_of_integral_gains_gives_the_results_of_separate_checks():
    """H1-H3 are sampled once for the grid; every result is the one check_tuning gives for its (kP, kI)."""
    from certify.pipeline import check_integral_gains

    options, grid = CheckOptions(samples=3000), [(1.0, 0.5), (2.0, 1.0)]
    together = check_integral_gains(2, "hong", [1, 2], grid, options=options)
    for (kP, kI), result in zip(grid, together):
        alone = check_tuning(2, "hong", [1, 2], kP, kI, options=options).to_dict()
        grouped = result.to_dict()
        alone.pop("timings"), grouped.pop("timings")
        assert grouped == alone and grouped["input"]["kI"] == kI
    assert together[0].theorem1.A != together[1].theorem1.A


def _theorem1_at(**choice):
    options = CheckOptions(samples=20_000, decay_fraction=0.05, **choice)
    return check_tuning(3, "hong", [1.0, 2.0, 40.0], kP=1.0, kI=1000.0, options=options)


@pytest.mark.slow
def test_a_chosen_A_is_the_one_the_theorems_use_and_one_too_small_is_refuted():
    free = _theorem1_at()
    low = max(free.theorem1.A_pos, free.theorem1.A_dec)
    above = _theorem1_at(A_above=0.1)
    assert above.theorem1.A == pytest.approx(1.1 * max(above.theorem1.A_pos, above.theorem1.A_dec), rel=1e-12)
    fixed = _theorem1_at(A=2 * low)
    assert fixed.theorem1.A == 2 * low and fixed.input.A == 2 * low and 0 < fixed.theorem1.d < free.theorem1.d
    small = _theorem1_at(A=0.5 * low)
    assert small.theorem1.status is Status.REFUTED and "chosen A" in small.theorem1.reason


@pytest.mark.slow
def test_an_A_near_its_lower_limit_gives_proposition_1_more_room_than_the_fastest_decay():
    """docs/theory.md §5.1: delta0' <= 1 / (1 + (3/2) A v1 / sqrt(2 kI)) falls with A, and the A that maximises
    d is far above max(A_pos, A_dec) at a large kI (r = 3, l = (1, 2, 40), kI = 1000)."""
    free, near = _theorem1_at(), _theorem1_at(A_above=0.1)
    assert near.theorem1.A < free.theorem1.A / 10
    assert near.decay_sweep.prop1.delta0[0] > 10 * free.decay_sweep.prop1.delta0[0]


def test_check_takes_A_from_the_command_line(tmp_path):
    path = tmp_path / "r.json"
    args = ["check", "--order", "2", "--gains", "1,2", "--samples", "5000", "--no-rigorous", "--quiet"]
    assert main([*args, "--A", "7.5", "--json", str(path)]) in (0, 2)
    assert json.loads(path.read_text())["theorem1"]["A"] == 7.5
    assert main([*args, "--A", "-1"]) == 1
