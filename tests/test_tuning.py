"""The decay sweep of a check, and the tuning search for the plant's strongest theorem."""

from dataclasses import replace

import numpy as np
import pytest
from budgets import CEILING

import certify.tuning.admissible as admissible
from certify.core.results import Status
from certify.core.workers import LocalPool, serial_map
from certify.pipeline import check_tuning
from certify.sampled.stage import CheckOptions
from certify.simulation.tuned import confirm_tuning, perturbation_scenario
from certify.tuning import TuningOptions, admissible_tuning, tuning_to_dict
from certify.tuning.candidates import Candidate
from certify.tuning.search import SearchSpace, search
from controllers.plants import PAPER_PLANT
from controllers.validation import InvalidParameterError

GOOD = ((1.0, 1.606), 2.0, 1.0)  # Proposition 1 holds on samples for d' < 0.31 d, not at d/2
SMALL = dict(samples=1_500, final_samples=8_000, generations=3, population=3, families=("hong",), proofs=2)


def _check(gains, kP, kI, fraction=0.5, samples=4_000):
    options = CheckOptions(samples=samples, decay_fraction=fraction, initial_state=(1.0, -1.0))
    return check_tuning(2, "hong", gains, kP, kI, PAPER_PLANT, options)


def test_propositions_admissible_decays_are_exactly_the_sweeps_range():
    sweep = _check(*GOOD).decay_sweep.prop1
    low, high = sweep.holds_for
    assert low == 0.0 and 0.2 < high < 0.5
    assert _check(*GOOD, fraction=0.98 * high).prop1.status is Status.SAMPLED
    assert _check(*GOOD, fraction=1.02 * high).prop1.status is Status.REFUTED


def test_the_sweeps_lambda0_at_a_decay_is_the_checks_lambda0_there():
    result = _check(*GOOD)
    sweep = result.decay_sweep
    for f in (0.05, 0.2):
        i = sweep.fractions.index(f)
        assert sweep.prop1.lambda0[i] == pytest.approx(_check(*GOOD, fraction=f).prop1.lambda0, rel=1e-9)
    finite = [time_scale for time_scale in sweep.prop1.lambda0 if time_scale is not None]
    assert finite == sorted(finite)  # lambda0 grows with d'
    assert sweep.prop1.best_fraction == sweep.fractions[0]


def test_a_refutation_says_which_decays_it_refutes():
    scoped = _check(*GOOD).prop1
    assert scoped.status is Status.REFUTED and scoped.reason.startswith("at d' = 0.5 d only:")
    assert "it holds for 0 d < d'" in scoped.reason
    everywhere = _check((1.0, 2.0), 1.0, 1.0)
    for theorem in (everywhere.prop1, everywhere.theorem3):
        assert theorem.status is Status.REFUTED and "fails for every d' in (0, d) too" in theorem.reason


def test_the_reset_condition_needs_the_decay_fraction_the_sweep_states():
    result = _check(*GOOD)
    sweep = result.decay_sweep
    for f, ratio in zip(sweep.fractions, sweep.reset_ratio):
        assert (ratio > 0) == (f > sweep.reset_from)
    i = sweep.fractions.index(0.5)
    assert sweep.reset_ratio[i] * result.theorem2.decay == pytest.approx(result.theorem3.reset_margin, rel=1e-9)


@pytest.mark.slow
def test_the_search_is_the_same_whatever_the_executor():
    template = Candidate(2, "hong", (1.0, 2.0), 1.0, 1.0, PAPER_PLANT, 600, 0)
    space = SearchSpace(template, ((0.5, 5.0),))
    kw = dict(seed=3, generations=2, population=2, deadline=float("inf"), start=template)
    alone = search(space, "prop1", "lambda0", executor_map=serial_map, **kw)
    with LocalPool(2) as pool:
        pooled = search(space, "prop1", "lambda0", executor_map=pool.map, **kw)
    assert [e.candidate for e in alone.evaluations] == [e.candidate for e in pooled.evaluations]
    assert all(1.0 <= e.candidate.kP <= 10.0 and 0.5 <= e.candidate.gains[1] <= 5.0 for e in alone.evaluations)


@pytest.mark.slow
def test_the_search_reports_each_generation_with_what_it_found(capsys):
    template = Candidate(2, "hong", (1.0, 2.0), 1.0, 1.0, PAPER_PLANT, 600, 0)
    space = SearchSpace(template, ((0.5, 5.0),))
    kw = dict(seed=3, generations=2, population=2, deadline=float("inf"), start=template)
    run = search(space, "theorem2", "lambda0", executor_map=serial_map, progress=True, **kw)
    lines = [line for line in capsys.readouterr().err.splitlines() if "candidates satisfy it" in line]
    assert len(lines) == run.generations + 1  # the first population, then each generation
    values = [e.best["theorem2"]["lambda0"][0] for e in run.evaluations if "theorem2" in e.best]
    assert values and f"best lambda0 so far {min(values):.4g})" in lines[-1]
    search(space, "theorem2", "lambda0", executor_map=serial_map, **kw)
    assert capsys.readouterr().err == ""  # the library is silent unless asked


def test_the_search_seed_is_one_scipys_differential_evolution_accepts():
    """scipy seeds a numpy RandomState with it, which takes [0, 2**32): a larger seed is refused up front, by
    name (it ended in an internal error from inside the search)."""
    assert TuningOptions(seed=2**32 - 1).seed == 2**32 - 1
    with pytest.raises(InvalidParameterError, match="`seed` must be below 2\\*\\*32"):
        TuningOptions(seed=2**32)


def test_an_objective_from_an_initial_state_needs_one():
    with pytest.raises(InvalidParameterError, match="`initial_state`"):
        TuningOptions(objective="settling")


def test_the_perturbation_scenario_reaches_and_respects_every_bound_of_the_plant():
    t = np.linspace(0, 100, 200_001)
    s = perturbation_scenario(PAPER_PLANT, 0.3, 1.1)
    gamma, phi = s.gamma(t), s.phi(t)
    assert gamma.min() == pytest.approx(2.5, abs=1e-6) and gamma.max() == pytest.approx(3.5, abs=1e-6)
    assert np.abs(np.diff(gamma) / np.diff(t)).max() == pytest.approx(0.25, rel=1e-3)
    assert np.abs(phi).max() == pytest.approx(1.0, abs=1e-6)
    assert np.abs(np.diff(phi) / np.diff(t)).max() == pytest.approx(1.0, rel=1e-3)


@pytest.fixture(scope="module")
def tuned():
    """The search at r = 2 for the paper's plant, small budgets, proved, one worker: counts bound it (SMALL's
    generations and samples, 50 000 boxes per constant of a proof, which takes at most 3 974), the clock never."""
    clock = dict(seconds=CEILING, rigorous_seconds=CEILING)
    options = TuningOptions(initial_state=(1.0, -1.0), rigorous_boxes=50_000, workers=1, **clock, **SMALL)
    return admissible_tuning(2, "hong", PAPER_PLANT, options)


@pytest.mark.slow
def test_order_two_gets_proposition_1_certified_for_the_papers_plant(tuned):
    assert tuned.found and tuned.theorem == "prop1"
    c, res = tuned.certified, tuned.certificate
    assert c.status == "certified" and res.rigorous is not None and res.holds
    assert res.prop1.status is Status.CERTIFIED and c.lambda0 == res.prop1.lambda0_certified
    assert res.prop1.flow_margin_certified > 0 and res.prop1.delta0_sampled > PAPER_PLANT.rho
    assert res.input.decay_fraction == c.decay_fraction
    assert [name for name, _ in tuned.stronger] == ["theorem3"]
    data = tuning_to_dict(tuned)
    assert data["theorem_name"] == "Proposition 1" and data["constants"]["lambda0"] == c.lambda0


@pytest.mark.slow
def test_the_reset_finding_states_the_necessary_condition_at_its_candidate(tuned):
    reset = tuned.reset
    assert reset["evaluations"] > 0 and not reset["holds"] and reset["best_ratio"] < 0
    ratio = PAPER_PLANT.gamma_M / PAPER_PLANT.gamma_d
    assert reset["kI_needed"] == pytest.approx(9 * ratio**2 * reset["v1"] ** 2 * reset["A"] ** 2 / 8)
    assert "finding about the paper" in reset["text"]


@pytest.mark.slow
def test_the_pareto_front_is_not_dominated(tuned):
    front = tuned.pareto["front"]
    points = tuned.pareto["points"]
    assert front and set(map(tuple, front)) <= set(map(tuple, points))
    for m, time_scale in front:
        assert not any(pm > m and pl < time_scale for pm, pl in points)


@pytest.mark.slow
def test_the_simulated_perturbed_plant_stays_within_the_certificate(tuned):
    c = tuned.certified
    sim = confirm_tuning(
        c.result,
        c.theorem,
        c.lambda0,
        PAPER_PLANT,
        initial_state=(1.0, -1.0),
        per_radius=2,
        phases=2,
        horizon=200.0,  # the search's smallest lambda0 makes the loop slow in original time
        workers=1,
    )
    assert sim["converged"] and sim["envelope_ok"] and sim["settling_ok"]
    start = sim["initial_state"]
    assert start["settling_time"] <= c.settling_time_bound and start["max_abs_u"] <= c.control_bound


@pytest.mark.slow
def test_the_confirmation_window_doubles_until_every_trajectory_converged_and_not_past_the_bound(tuned, monkeypatch):
    """With no cap to speak of, each phase's window doubles from FIRST_WINDOW units of scaled time until its
    trajectories converge (settled before the window's last tenth), never past BEYOND times the largest bound
    (a first window of 0.2 units makes the windows double before the starts of radius 2 settle)."""
    import certify.simulation.tuned as tuned_module
    from certify.simulation.confirmation import HOLD
    from certify.simulation.tuned import BEYOND

    c = tuned.certified
    for radius, first in ((0.02, 10.0), (2.0, 0.2)):
        monkeypatch.setattr(tuned_module, "FIRST_WINDOW", first)
        sim = confirm_tuning(
            c.result, c.theorem, c.lambda0, PAPER_PLANT, per_radius=2, radii=(radius,), phases=2, horizon=1e9,
            workers=1,
        )  # fmt: skip
        assert sim["converged"] and sim["settling_ok"] and sim["min_settling_slack"] > 0
        assert sim["max_settling_time"] <= (1 - HOLD) * sim["horizon"] and sim["horizon"] == max(sim["horizons"])
        cap = BEYOND * sim["max_settling_time_bound"]
        doublings = [np.log2(window * c.lambda0 / first) for window in sim["horizons"]]
        assert all(window <= cap for window in sim["horizons"])
        assert all(abs(k - round(k)) < 1e-9 for k in doublings)  # no window was capped here
        if first < 1:  # the window before the last was too short for some trajectory of its phase
            assert max(doublings) > 0.5 and sim["max_settling_time"] > (1 - HOLD) * sim["horizon"] / 2
        else:
            assert max(doublings) < 0.5


def test_the_confirmations_step_resolves_the_loops_fastest_rate():
    from certify.sampled.stage import lyapunov_controller
    from certify.simulation.steps import floor_radius, loop_rate
    from controllers.host import HostGains

    result = _check((1.0, 2.0), 1.0, 1.0)
    controller, v1 = lyapunov_controller(result), result.hypotheses.H3.v1
    rates = {kI: loop_rate(controller, HostGains(1.0, kI)) for kI in (1.0, 1e3, 1e4)}
    for kI in (1e3, 1e4):  # the integral's rate kI |d_r V1| dominates: it reaches kI v1 on the samples
        assert 0.95 * kI * v1 <= rates[kI] <= 1.01 * kI * v1
    assert rates[1.0] == 10.0  # the floor: 500 steps per unit of lambda t on the unit sphere
    out = confirm_tuning(result, "prop1", 2.0, PAPER_PLANT, per_radius=1, phases=1, horizon=0.05, workers=1)
    step = out["step"]
    assert step["kind"] == "scaled" and step["refinements"] == 0
    # below the floor law's radius the step is fixed: rho_min / (steps_per_unit lambda R)
    expected = floor_radius(2, 2.0, 1e-3, rate=out["rate"], epsilon=1 / out["steps_per_unit"])
    assert step["rho_min"] == pytest.approx(expected)
    assert out["h"] == pytest.approx(step["rho_min"] / (out["steps_per_unit"] * 2.0 * out["rate"]), rel=1e-12)


def test_the_confirmation_refines_its_step_where_a_settled_floor_nears_the_tolerance(monkeypatch):
    """A floor law with too small a margin puts the settled trajectories' floor near the tolerance (0.3 tol here):
    the confirmation divides the floor radius by 4 and simulates the window again until the floor is 10 times
    inside the tolerance; with the default margin it has nothing to refine."""
    import certify.simulation.steps as steps
    import certify.simulation.tuned as tuned_module

    result = _check((1.0, 2.0), 1.0, 1.0)
    run = dict(per_radius=1, phases=1, horizon=20.0, workers=1)
    monkeypatch.setattr(tuned_module, "FIRST_WINDOW", 40.0)  # records every 0.01 s: they do not cap the step
    default = confirm_tuning(result, "prop1", 2.0, PAPER_PLANT, **run)
    monkeypatch.setattr(steps, "FLOOR_MARGIN", 1.0)
    coarse = confirm_tuning(result, "prop1", 2.0, PAPER_PLANT, **run)
    assert default["converged"] and coarse["converged"]
    assert default["step"]["refinements"] == 0 and coarse["step"]["refinements"] >= 1
    assert coarse["step"]["floor"] <= 0.1 and default["step"]["floor"] <= 0.1
    assert coarse["step"]["rho_min"] < steps.floor_radius(2, 2.0, 1e-3, rate=coarse["rate"], epsilon=0.02, margin=1.0)


def test_a_batch_of_phases_gives_each_trajectory_the_plant_of_its_own_phases():
    from certify.simulation.loops import ClosedLoop
    from controllers import make_controller
    from controllers.host import HostGains

    angles = np.array([[0.3, 1.1], [2.0, 5.9], [4.4, 0.2]])
    X = np.random.default_rng(3).normal(size=(3, 3))
    controller, gains = make_controller("hong", 2, (1.0, 2.0)), HostGains(1.0, 1.0)

    def loop(scenario):
        return ClosedLoop("prop1", controller, gains, time_scale=2.0, scenario=scenario)

    batch = loop(perturbation_scenario(PAPER_PLANT, angles[:, 0], angles[:, 1]))
    for t in (0.0, 7.3):
        alone = [loop(perturbation_scenario(PAPER_PLANT, *a)).rhs(t, x) for a, x in zip(angles, X)]
        np.testing.assert_allclose(batch.rhs(t, X), np.stack(alone), rtol=1e-14, atol=0)
    # one batch of three phases (one worker) or one phase per worker: the same trajectories
    result = _check((1.0, 2.0), 1.0, 1.0)
    runs = [
        confirm_tuning(result, "prop1", 2.0, PAPER_PLANT, per_radius=1, phases=3, horizon=0.3, workers=w)
        for w in (1, 3)
    ]
    assert runs[0]["trajectories"] == runs[1]["trajectories"] == 9
    for key in ("max_abs_u", "max_envelope_violation", "converged_count", "horizons"):
        assert runs[0][key] == pytest.approx(runs[1][key], rel=1e-12)


def test_a_theorem_2_tuning_is_confirmed_on_the_constant_gamma_its_certificate_covers():
    from dataclasses import asdict

    from certify.simulation.tuned import covered_plant

    plant = covered_plant("theorem2", PAPER_PLANT)
    assert (plant.gamma_m, plant.gamma_M, plant.gammabar) == (2.5, 2.5, 0.0) and plant.phibar == PAPER_PLANT.phibar
    gamma = perturbation_scenario(plant, 0.3, 1.1).gamma(np.linspace(0, 50, 1001))
    assert np.all(gamma == 2.5)
    assert covered_plant("prop1", PAPER_PLANT) == covered_plant("theorem3", PAPER_PLANT) == PAPER_PLANT
    result = _check((1.0, 2.0), 1.0, 1.0)
    for theorem, simulated in (("theorem2", plant), ("prop1", PAPER_PLANT)):
        out = confirm_tuning(result, theorem, 8.0, PAPER_PLANT, per_radius=1, phases=1, horizon=0.05, workers=1)
        assert out["plant"] == asdict(simulated)


def test_a_confirmation_cut_short_by_its_horizon_says_so_and_breaks_no_bound():
    from certify.cli_confirm import confirmation_line

    result = _check((1.0, 2.0), 1.0, 1.0)
    out = confirm_tuning(result, "prop1", 2.0, PAPER_PLANT, per_radius=1, phases=2, horizon=0.3, workers=1)
    assert out["converged_count"] == 0 and not out["settling_ok"]  # 0.3 s: nothing has settled
    assert out["max_settling_time_bound"] > out["horizon"]
    assert out["cut_by_horizon"] == out["trajectories"] == 6 and out["settling_broken"] == 0
    line = confirmation_line(out)
    assert "settled before the bound: not seen" in line and "6 of them had not settled" in line


@pytest.mark.slow
def test_a_candidate_whose_proof_fails_is_never_returned(monkeypatch):
    real, calls = admissible.certify_candidate, []

    def first_fails(evaluation, theorem, options, left):
        out = real(evaluation, theorem, options, left)
        calls.append(out)
        return replace(out, holds=False, status="uncertified", reason="made to fail") if len(calls) == 1 else out

    monkeypatch.setattr(admissible, "certify_candidate", first_fails)
    options = TuningOptions(seconds=CEILING, rigorous=False, workers=1, **SMALL)
    t = admissible_tuning(2, "hong", PAPER_PLANT, options)
    assert len(calls) >= 2 and t.tried[0]["reason"] == "made to fail"
    first = calls[0]
    assert t.found and (t.gains, t.kP, t.kI) != (first.gains, first.kP, first.kI)


def test_a_failed_proof_says_which_hypothesis_stopped_it_and_where_its_bound_was():
    from certify.core.results import Outcome, Proof
    from certify.tuning.certification import _first_unproved

    result = _check((1.0, 2.0), 1.0, 1.0)
    c = Proof(
        "c", "V1dot <= -c V1^(1/2)", Outcome.BUDGET, bound=-0.257, best=0.25, gap=None, boxes=24_000_000, seconds=696
    )
    h1 = replace(result.hypotheses.H1, status=Status.UNCERTIFIED, proofs=(c,))
    stopped = replace(result, hypotheses=replace(result.hypotheses, H1=h1))
    assert _first_unproved(stopped) == "H1 uncertified: c's bound -0.257 (best point 0.25) after 24000000 boxes, 696 s"
    sampled = _first_unproved(result)  # a sampled result: nothing of it was attempted by the rigorous stage
    assert sampled == "H1 sampled: not attempted"


@pytest.mark.slow
def test_no_candidate_beats_the_necessary_bound_on_delta0_prime(tuned):
    from certify.tuning.findings import prop1_bound

    # the bound is the ratio's limit at z -> 0, xi = +-1 along the zhat where |d_r V1| = v1, which 1500 samples
    # only approach: a sampled minimum may exceed it by the ratio's change over the sample spacing (up to 0.8%
    # seen over the search's candidates, whose A and kI now span far wider ranges)
    scored = [e for e in tuned.evaluations if e.delta0_prime is not None]
    assert scored and all(e.delta0_prime <= prop1_bound(e) * (1 + 2e-2) for e in scored)


@pytest.mark.slow
def test_tune_confirm_simulates_the_returned_tuning_on_the_perturbed_plant(tuned, monkeypatch, tmp_path, capsys):
    import functools
    import json

    import certify.simulation.tuned as sim
    import certify.tuning
    from certify.cli import main

    monkeypatch.setattr(certify.tuning, "admissible_tuning", lambda *a, **k: tuned)
    small = functools.partial(sim.confirm_tuning, per_radius=2, phases=2, horizon=200.0)
    monkeypatch.setattr(sim, "confirm_tuning", small)
    path = tmp_path / "t.json"
    code = main(["tune", "--order", "2", "--z0", "1,-1", "--confirm", "--workers", "1", "--json", str(path)])
    out = json.loads(path.read_text())["confirmation"]
    assert code == 0 and out["time_scale"] == tuned.certified.lambda0
    assert out["trajectories"] == 2 * out["initial_states"] and out["converged"] and out["envelope_ok"]
    assert f"{out['converged_count']}/{out['trajectories']} trajectories converged" in capsys.readouterr().out


@pytest.mark.slow
def test_tune_writes_a_report_folder_and_never_a_folder_it_did_not_write(tuned, monkeypatch, tmp_path, capsys):
    import json

    import certify.tuning
    from certify.cli import main

    monkeypatch.setattr(certify.tuning, "admissible_tuning", lambda *a, **k: tuned)
    out = tmp_path / "report"
    assert main(["tune", "--order", "2", "--workers", "1", "--out", str(out)]) == 0
    data = json.loads((out / "report.json").read_text())
    assert sorted(data["files"]) == sorted(p.name for p in out.iterdir())
    assert {"report.md", "report.html", "tuning_pareto.png"} <= set(data["files"])
    assert data["tuning"]["theorem"] == "prop1" and data["tuning"]["constants"]["lambda0"] == tuned.certified.lambda0
    md = (out / "report.md").read_text()
    assert "Proposition 1 is certified" in md and "Trade-off of the tuning search" in md
    assert "data:image/png;base64," in (out / "report.html").read_text()
    (out / "mine.txt").write_text("the user's")
    assert main(["tune", "--order", "2", "--workers", "1", "--out", str(out)]) == 0  # an earlier report: replaced
    assert (out / "mine.txt").read_text() == "the user's"
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.md").write_text("keep")

    def never(*a, **k):
        raise AssertionError("the search ran before the folder was refused")

    monkeypatch.setattr(certify.tuning, "admissible_tuning", never)
    capsys.readouterr()
    assert main(["tune", "--order", "2", "--out", str(foreign)]) == 1
    assert "--out" in capsys.readouterr().err and [p.name for p in foreign.iterdir()] == ["notes.md"]


@pytest.mark.slow
def test_a_tuning_report_without_proposition_1_points_says_why_it_has_no_figure(tuned):
    from certify.figure_data import pareto_figure
    from reports.blocks import markdown_of
    from reports.tuning_report import tuning_document

    data = tuning_to_dict(tuned)
    assert pareto_figure(data) is not None and "No trade-off figure" not in markdown_of(
        tuning_document(data, [pareto_figure(data)])
    )
    data["pareto"] = dict(points=[], front=[], theorem="prop1")  # r = 4's search: no candidate had delta0' > rho
    assert pareto_figure(data) is None
    assert "No trade-off figure: its points are the candidates that satisfy Proposition 1" in markdown_of(
        tuning_document(data, [])
    )


@pytest.mark.slow
def test_a_saved_tuning_is_confirmed_later_as_the_tune_would_have(tuned, tmp_path, capsys):
    import json

    from certify.cli import main
    from certify.tuning import TuningRecord, tuning_record
    from reports.output import write_json
    from reports.tuning_report import TuningReportFile

    c = tuned.certified
    saved = tmp_path / "t.json"
    write_json(saved, tuning_record(tuned).to_dict(), "--json")
    written = {k: v for k, v in json.loads(saved.read_text()).items() if k != "generator"}
    assert TuningRecord.from_dict(written).to_dict() == written  # reads back to the record that wrote it
    report = tmp_path / "report.json"  # as `tune --out` writes it
    write_json(report, TuningReportFile(tuning=tuning_to_dict(tuned), files=()).to_dict(), "--json")
    small = dict(per_radius=1, phases=1, workers=1, horizon=200.0)
    direct = confirm_tuning(c.result, c.theorem, c.lambda0, PAPER_PLANT, **small)
    for path in (saved, report):
        out = tmp_path / f"confirmed-{path.stem}.json"
        argv = ["confirm", str(path), "--phases", "1", "--per-radius", "1", "--workers", "1", "--horizon", "200"]
        assert main([*argv, "--json", str(out)]) == 0
        confirmation = json.loads(out.read_text())["confirmation"]
        assert confirmation["h"] == direct["h"] and confirmation["horizons"] == direct["horizons"]
        assert confirmation["converged_count"] == direct["converged_count"] == direct["trajectories"]
    capsys.readouterr()
    assert main(["confirm", str(saved), "--theorem", "theorem2"]) == 1
    assert "is for prop1, not theorem2" in capsys.readouterr().err


@pytest.mark.slow
def test_a_start_given_for_the_synthesised_family_alone_is_the_searchs_centre():
    """Hong's levels would raise l_2 = 1.2 (to about 1.6 at r = 2): they are conditions on Hong's V1, not on
    the synthesised family's, so the start is kept as given."""
    start = (1.0, 1.2)
    small = dict(SMALL, families=("synthesised",), generations=1, population=2, samples=600)
    options = TuningOptions(seconds=CEILING, rigorous=False, workers=1, start=start, spread=1.5, **small)
    t = admissible_tuning(2, "hong", PAPER_PLANT, options)
    assert t.levels == () and any(e.candidate.gains == start for e in t.evaluations)
    assert all(0.8 - 1e-12 <= e.candidate.gains[1] <= 1.8 + 1e-12 for e in t.evaluations)
    assert all(e.candidate.lyapunov == "synthesised" for e in t.evaluations)
    hong = admissible_tuning(2, "hong", PAPER_PLANT, replace(options, families=("hong",)))
    assert hong.levels and hong.levels[0][1] > 1.2  # what the levels do to the same start


@pytest.mark.slow
def test_the_report_never_says_theorem_2_holds_for_a_plant_whose_gamma_varies(tuned):
    from reports.blocks import markdown_of
    from reports.tuning_section import tuning_blocks

    data = tuning_to_dict(tuned)
    assert "Proposition 1 is certified for the plant" in markdown_of(tuning_blocks(data))
    data.update(theorem="theorem2", theorem_name="Theorem 2")
    text = markdown_of(tuning_blocks(data))
    assert "Theorem 2 is certified (rho" in text and "not this plant's varying gamma" in text


@pytest.mark.slow
def test_the_search_keeps_kI_within_its_limit():
    options = TuningOptions(seconds=CEILING, rigorous=False, workers=1, kI_max=0.5, **SMALL)
    t = admissible_tuning(2, "hong", PAPER_PLANT, options)
    assert t.evaluations and all(e.candidate.kI <= 0.5 for e in t.evaluations)
    assert max(e.candidate.kI for e in t.evaluations) > 0.05  # the limit is reached for, not the old default
    with pytest.raises(InvalidParameterError):
        TuningOptions(kI_max=1e-4)
