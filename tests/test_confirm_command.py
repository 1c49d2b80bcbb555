"""`certify confirm FILE`: a saved tuning (or check) is simulated exactly as the run that wrote it would have."""

import json

import pytest

from certify.cli import main
from certify.core.outputs import ConfirmationOutput, SimulationOutput
from certify.pipeline import check_tuning
from certify.sampled.stage import CheckOptions
from certify.simulation.tuned import confirm_tuning
from certify.synthesis.options import SynthesisOptions
from certify.tuning import TuningRecord
from controllers.plants import PAPER_PLANT
from reports.output import write_json

NONE_FOUND = TuningRecord(
    found=False,
    order=2,
    theorem=None,
    theorem_name=None,
    message="no candidate satisfies a theorem",
    objective="lambda0",
    plant={},
    loop=None,
    stronger=(),
    reset_condition=None,
    pareto=None,
    tried=(),
    search=None,
    levels=(),
    seconds=1.0,
)
SMALL = ["--phases", "1", "--per-radius", "1", "--workers", "1", "--horizon", "200"]
SIMULATED = dict(per_radius=1, phases=1, workers=1, horizon=200.0)


@pytest.fixture(scope="module")
def synthesised_check(tmp_path_factory):
    """A sampled check at r = 2 with a synthesised V1, saved as `certify check --json` saves it."""
    synthesis = SynthesisOptions(samples=2_000, positivity_samples=1_000, batch=5_000, fresh=20_000, rounds=4)
    result = check_tuning(
        2,
        "hong",
        (1.0, 2.0),
        kP=1.5,
        kI=1.0,
        plant=PAPER_PLANT,
        options=CheckOptions(samples=4_000, decay_fraction=0.2),
        lyapunov="synthesised",
        synthesis=synthesis,
    )
    path = tmp_path_factory.mktemp("check") / "check.json"
    write_json(path, result.to_dict(), "--json")
    return result, path


def test_a_saved_check_is_confirmed_as_the_result_in_memory_is(synthesised_check, tmp_path, capsys):
    result, path = synthesised_check
    assert result.input.lyapunov == "synthesised" and result.theorem2.lambda0 is not None
    out = tmp_path / "confirmation.json"
    code = main(["confirm", str(path), "--theorem", "theorem2", "--json", str(out), *SMALL])
    written = {k: v for k, v in json.loads(out.read_text()).items() if k != "generator"}
    record = ConfirmationOutput.from_dict(written)  # the file reads back to the record that writes it
    assert json.loads(json.dumps(record.to_dict())) == written and record.source == str(path)
    saved = record.confirmation
    direct = confirm_tuning(result, "theorem2", result.theorem2.lambda0, PAPER_PLANT, **SIMULATED)
    assert code == (0 if direct["converged"] and direct["envelope_ok"] and direct["settling_ok"] else 2)
    for key in ("h", "rate", "horizons", "converged_count", "max_abs_u", "max_settling_time"):
        assert saved[key] == pytest.approx(direct[key], rel=1e-12), key
    printed = capsys.readouterr()
    assert "synthesised V1" in printed.out
    windows = [line for line in printed.err.splitlines() if line.startswith("confirmation, phase 1 of 1:")]
    assert windows  # a line per simulated window, the last one with the outcome
    assert f"{saved['converged_count']} of {saved['initial_states']} trajectories converged" in windows[-1]


def test_a_check_is_confirmed_for_its_strongest_theorem_with_a_time_scale(synthesised_check, capsys):
    result, path = synthesised_check
    main(["confirm", str(path), *SMALL, "--horizon", "0.01"])
    expected = next(t for t in ("prop1", "theorem3", "theorem2") if getattr(result, t).lambda0 is not None)
    assert f"confirming {expected}'s loop" in capsys.readouterr().out


def test_what_is_not_a_saved_tuning_is_refused_naming_the_file(synthesised_check, tmp_path, capsys):
    _, path = synthesised_check
    foreign = tmp_path / "foreign.json"
    foreign.write_text(json.dumps({"found": True}))
    none_found = tmp_path / "none.json"
    write_json(none_found, NONE_FOUND.to_dict(), "--json")
    simulation = tmp_path / "simulation.json"  # a check's keys, but of kind `simulation`: told apart by its kind
    check = json.loads(path.read_text())
    write_json(
        simulation,
        dict(
            SimulationOutput(engine={}, runs=()).to_dict(), **{"input": check["input"], "theorem1": check["theorem1"]}
        ),
        "--json",
    )
    earlier = tmp_path / "earlier.json"  # a check as format 4 wrote it: no `kind`
    write_json(earlier, {k: v for k, v in dict(check, format=4).items() if k != "kind"}, "--json")
    odd = tmp_path / "odd.json"
    write_json(odd, dict(check, theorem1=dict(check["theorem1"], status="proved")), "--json")
    cases = [
        ([str(simulation)], "a file of kind 'simulation', neither a tuning"),
        ([str(earlier)], "no `kind` (written by an earlier version?), neither a tuning"),
        ([str(odd)], "theorem1.status: 'proved' is no Status"),
        ([str(foreign)], "not a file written by hostcert"),
        ([str(tmp_path / "missing.json")], "not a readable JSON file"),
        ([str(none_found)], "holds no tuning (no candidate satisfies a theorem)"),
        ([str(path), "--z0", "1,2,3"], "`--z0` must have r = 2 numbers"),
    ]
    for argv, message in cases:
        capsys.readouterr()
        assert main(["confirm", *argv, *SMALL]) == 1
        err = capsys.readouterr().err
        assert message in err and len(err.splitlines()) == 1, err


def test_the_initial_states_radii_are_the_users_and_a_radius_must_be_positive(synthesised_check, tmp_path, capsys):
    result, path = synthesised_check
    out = tmp_path / "small.json"
    main(["confirm", str(path), "--theorem", "theorem2", "--radii", "0.05,0.2", "--json", str(out), *SMALL])
    saved = json.loads(out.read_text())["confirmation"]
    direct = confirm_tuning(result, "theorem2", result.theorem2.lambda0, PAPER_PLANT, radii=(0.05, 0.2), **SIMULATED)
    assert saved["radii"] == direct["radii"] == [0.05, 0.2] and saved["initial_states"] == 2
    for key in ("horizons", "converged_count", "max_abs_u", "max_settling_time_bound"):
        assert saved[key] == pytest.approx(direct[key], rel=1e-12), key
    default = confirm_tuning(result, "theorem2", result.theorem2.lambda0, PAPER_PLANT, **SIMULATED)
    assert direct["max_settling_time_bound"] < default["max_settling_time_bound"]  # the bound grows with the radius
    capsys.readouterr()
    assert main(["confirm", str(path), "--radii", "0.5,-1", *SMALL]) == 1
    assert "`rho_2` of `--radii`" in capsys.readouterr().err


def test_confirm_takes_the_scaled_step_unless_given_a_fixed_one(synthesised_check, tmp_path, capsys):
    _, path = synthesised_check
    saved = {}
    for name, extra in (("scaled", []), ("fixed", ["--step", "0.001"])):
        out = tmp_path / f"{name}.json"
        main(["confirm", str(path), "--theorem", "theorem2", "--json", str(out), *SMALL, "--horizon", "0.5", *extra])
        saved[name] = json.loads(out.read_text())["confirmation"]
    assert saved["scaled"]["step"]["kind"] == "scaled" and saved["scaled"]["h"] == saved["scaled"]["step"]["h"]
    assert saved["fixed"]["step"]["kind"] == "fixed" and saved["fixed"]["h"] == 0.001
    assert "homogeneity-scaled step, finest" in capsys.readouterr().out
    assert main(["confirm", str(path), "--step", "0", *SMALL]) == 1
    assert "`--step`" in capsys.readouterr().err
