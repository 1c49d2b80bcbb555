"""The command line's answers to a new user's bad input, one finding at a time: out-of-range claims,
former tracebacks, silently accepted values, ``recheck`` of unusable files, negative-looking values,
messages that name options, ``--config`` values, help texts, and the main job's exit code."""

from __future__ import annotations

import os
import re
from pathlib import Path
from types import SimpleNamespace

import pytest

import certify.cli as cli
import certify.paper
from certify.cli import main
from certify.cli_arguments import claim, join_negative_values
from certify.cli_parser import COMMANDS, build_parser
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from controllers.validation import InvalidParameterError

CHECK = ["check", "--order", "2", "--gains", "1,2", "--samples", "200"]


def _run(args, capfd, folder) -> tuple[int, str, str]:
    """``main(args)`` in ``folder``; its exit code, stdout and stderr (captured at the fd level)."""
    capfd.readouterr()
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        code = main(args)
    finally:
        os.chdir(cwd)
    out, err = capfd.readouterr()
    return code, out, err


def _refused(args, capfd, folder, name: str) -> str:
    """Assert exit 1 with one line on stderr naming ``name``, no traceback and nothing written."""
    code, out, err = _run(args, capfd, folder)
    assert code == 1, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in err, err
    assert not [p for p in folder.iterdir() if p.name != "input"], list(folder.iterdir())
    return lines[0]


@pytest.mark.parametrize("values", [["d=-1", "c=-5"], ["d=nan"], ["A=0"], ["phi_star=inf"], ["v1=-1"], ["c=x"]])
def test_a_claim_outside_the_range_where_the_theorems_mean_something_is_refused(values, capfd, tmp_path):
    args = [*CHECK, "--max-boxes", "100"] + [a for v in values for a in ("--claim", v)]
    _refused(args, capfd, tmp_path, "`--claim")


def test_claim_values_in_range_parse_and_the_library_keeps_its_own_names():
    assert claim("v1=0") == ("v1", 0.0) and claim("d=1e-9") == ("d", 1e-9)
    with pytest.raises(InvalidParameterError, match="`claim d`"):
        RigorOptions(claims=(("d", -1.0),))
    with pytest.raises(InvalidParameterError, match="`decay_fraction`"):
        CheckOptions(decay_fraction=2.0)


@pytest.mark.parametrize(
    "args, name",
    [
        ([*CHECK, "--claim", "d=nan"], "`--claim d`"),
        ([*CHECK, "--max-boxes", "0"], "`--max-boxes`"),
        ([*CHECK, "--seed=-1", "--no-rigorous"], "`--seed`"),
        ([*CHECK, "--seed", "-1", "--no-rigorous"], "`--seed`"),
    ],
)
def test_inputs_that_raised_tracebacks_are_one_line_errors(args, name, capfd, tmp_path):
    _refused(args, capfd, tmp_path, name)


@pytest.mark.parametrize(
    "args, name",
    [
        ([*CHECK, "--time-budget", "-1"], "`--time-budget`"),
        ([*CHECK, "--time-budget", "-1e3"], "`--time-budget`"),
        (["simulate", "--batch", "-3"], "`--batch`"),
        ([*CHECK, "--gap", "1"], "`--gap`"),
        ([*CHECK, "--gap", "0"], "`--gap`"),
        ([*CHECK, "--decay-fraction", "0"], "`--decay-fraction`"),
        ([*CHECK, "--reset-period", "0"], "`--reset-period`"),
        ([*CHECK, "--samples", "99"], "`--samples`"),
        ([*CHECK, "--samples", "150.5"], "`--samples`"),
        ([*CHECK, "--kp", "0.99"], "`--kp`"),
        ([*CHECK, "--ki", "0"], "`--ki`"),
        ([*CHECK, "--phi-max", "-0.1"], "`--phi-max`"),
        ([*CHECK, "--synthesis-fresh", "0"], "`--synthesis-fresh`"),
        ([*CHECK, "--synthesis-bound", "inf"], "`--synthesis-bound`"),
        ([*CHECK, "--lyapunov", "synthesised", "--synthesis-rounds", "0"], "`--synthesis-rounds`"),
        ([*CHECK, "--lyapunov", "synthesised", "--guided-rounds=-1"], "`--guided-rounds`"),
        (["tune", "--order", "2", "--max-gain", "0.5"], "`--max-gain`"),
        (["tune", "--order", "2", "--time-budget", "nan"], "`--time-budget`"),
        (["tune", "--order", "2", "--spread", "1"], "`--spread`"),
        (["tune", "--order", "2", "--population", "1"], "`--population`"),
        (["tune", "--order", "2", "--objective", "settling"], "`--z0`"),
        (["tune", "--order", "2", "--objective", "control", "--z0", "1,2,3"], "`--z0`"),
        (["simulate", "--lambda", "0"], "`--lambda`"),
        (["simulate", "--step", "0"], "`--step`"),
        (["simulate", "--horizon", "-1"], "`--horizon`"),
        (["simulate", "--tolerance", "0"], "`--tolerance`"),
        (["paper", "--tuning-budget", "0"], "`--tuning-budget`"),
        (["paper", "--batch", "1.5"], "`--batch`"),
    ],
)
def test_a_numeric_option_outside_its_domain_exits_one_naming_it(args, name, capfd, tmp_path):
    _refused(args, capfd, tmp_path, name)


@pytest.mark.parametrize(
    "args", [[*CHECK, "--no-rigorous", "--workers", "1"], [*CHECK, "--workers", "2", "--dask", "local"]]
)
def test_check_workers_without_local_boxes_to_evaluate_is_refused_naming_it(args, capfd, tmp_path):
    """``--workers`` counts the rigorous stage's local processes: meaningless without it, or on a cluster."""
    _refused(args, capfd, tmp_path, "`--workers`")


@pytest.mark.parametrize(
    "args, name",
    [
        ([*CHECK, "--synthesis-rounds", "3"], "`--synthesis-rounds`"),  # Hong's V1: nothing is synthesised
        ([*CHECK, "--guided-rounds", "1"], "`--guided-rounds`"),
        (
            [*CHECK, "--lyapunov", "synthesised", "--lyapunov-from", "v.json", "--guided-rounds", "0"],
            "`--guided-rounds`",
        ),
        ([*CHECK, "--lyapunov", "synthesised", "--no-rigorous", "--guided-rounds", "2"], "`--guided-rounds`"),
        (["tune", "--order", "2", "--families", "hong", "--synthesis-rounds", "2"], "`--synthesis-rounds`"),
        ([*CHECK, "--regularise", "margin"], "`--regularise`"),
    ],
)
def test_synthesis_rounds_without_a_synthesis_to_steer_are_refused_naming_the_option(args, name, capfd, tmp_path):
    """The rounds steer a synthesis (and the guided ones feed on the rigorous stage): given without one, they
    would be ignored, so they are refused."""
    _refused(args, capfd, tmp_path, name)


@pytest.mark.parametrize(
    "args",
    [
        [*CHECK, "--dask", "local:0"],
        [*CHECK, "--dask", "tcp://127.0.0.1"],
        ["tune", "--order", "2", "--dask", "udp://127.0.0.1:1"],
        ["simulate", "--batch", "2", "--dask", ""],
        ["paper", "--dask", "cluster"],
        [*CHECK, "--no-rigorous", "--dask", "local"],  # nothing to send: the options exclude each other
        ["tune", "--order", "1", "--no-rigorous", "--dask", "local:2"],
        ["simulate", "--dask", "local"],  # no --batch: no Monte-Carlo starts to send
    ],
)
def test_a_dask_address_of_no_cluster_or_with_nothing_to_send_exits_one_naming_it(args, capfd, tmp_path):
    """Refused before any cluster is started (``local`` would start one)."""
    _refused(args, capfd, tmp_path, "`--dask`")


@pytest.mark.parametrize(
    "content, says",
    [(None, "does not exist"), ("folder", "is a folder"), (b"[1, 2]", "not a certificate"), (b"{", "not JSON")]
    + [(b"\xff\xfe", "not JSON"), (b'{"format": 1}', "not a certificate")],
)
def test_recheck_of_an_unusable_file_is_bad_input_on_stderr(content, says, capfd, tmp_path):
    folder = tmp_path / "input"
    folder.mkdir()
    path = folder / "cert.json"
    if content == "folder":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content)
    code, out, err = _run(["recheck", str(path)], capfd, tmp_path)
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1
    assert str(path) in err and says in err


def test_recheck_of_a_certificate_that_reads_but_does_not_check_exits_two(capfd, tmp_path):
    path = tmp_path / "cert.json"
    path.write_text('{"format": 99, "claims": []}')
    code, out, err = _run(["recheck", str(path)], capfd, tmp_path)
    assert code == 2 and out.startswith("rejected: unknown certificate format") and err == ""


def test_negative_looking_values_reach_the_options_own_check(capfd, tmp_path):
    assert "`l_1` of `--gains`" in _refused([*CHECK, "--gains", "-1,2"], capfd, tmp_path, "--gains")
    assert "`l_1` of `--start`" in _refused(["tune", "--order", "1", "--start", "-1"], capfd, tmp_path, "--start")
    run = ["simulate", "--scenario", "host", "--order", "2", "--gains", "1,2", "--z0", "-1,-0.5"]
    code, _, err = _run([*run, "--horizon", "0.05", "--step", "0.01", "--quiet"], capfd, tmp_path)
    assert code in (0, 2) and "error" not in err
    assert join_negative_values(["--z0", "-5,2", "--gains", "--quiet"], {"--z0", "--gains"}) == [
        "--z0=-5,2",
        "--gains",
        "--quiet",
    ]
    hint = _refused([*CHECK, "--gains"], capfd, tmp_path, "`--gains`")
    assert "--gains=VALUE" in hint


@pytest.mark.parametrize(
    "args, named, internal",
    [
        ([*CHECK, "--gamma-min", "0"], "`--gamma-min`", "gamma_m"),
        ([*CHECK, "--gamma-max", "0"], "`--gamma-max`", "gamma_M"),
        ([*CHECK, "--gamma-min", "4", "--gamma-max", "3"], "`--gamma-min`", "gamma_m"),
        ([*CHECK, "--gamma-dot-max", "-1"], "`--gamma-dot-max`", "gammabar"),
        ([*CHECK, "--phi-dot-max", "-1"], "`--phi-dot-max`", "phibar"),
        ([*CHECK, "--decay-fraction", "2"], "`--decay-fraction`", "decay_fraction"),
        ([*CHECK, "--gains", "1,-2"], "`l_2` of `--gains`", "gains[1]"),
        ([*CHECK, "--gains", "1"], "`--gains` must have --order = 2 entries", "`gains`"),
        ([*CHECK, "--kp", "0.5"], "`--kp`", "`kP`"),
        ([*CHECK, "--reset-period", "0"], "`--reset-period`", "reset_period"),
        (["tune", "--order", "2", "--start", "1,2,3"], "`--start`", "`start`"),
        (["tune", "--order", "2", "--objective", "settling"], "`--z0`", "`initial_state`"),
        (["simulate", "--order", "2", "--gains", "1,2"], "`--z0`", "`z0`"),
        (["paper", "--step", "0"], "`--step`", "`h`"),
    ],
)
def test_messages_name_the_option_not_the_librarys_parameter(args, named, internal, capfd, tmp_path):
    line = _refused(args, capfd, tmp_path, named)
    assert internal not in line


@pytest.mark.parametrize(
    "command, toml, named",
    [
        ("check", "time-budget = -1", "`--time-budget`"),
        ("check", "no-rigorous = 3", "`--no-rigorous`"),
        ("check", 'controller = "bogus"', "`--controller`"),
        ("check", 'claim = ["d=-1"]', "`--claim d`"),
        ("check", "samples = true", "`--samples`"),
        ("check", "quiet = true\nverbose = true", "`--quiet`"),
        ("simulate", "lambda = 0", "`--lambda`"),
    ],
)
def test_config_values_meet_the_domains_of_their_options(command, toml, named, capfd, tmp_path):
    folder = tmp_path / "input"
    folder.mkdir()
    (folder / "run.toml").write_text(toml + "\n")
    args = ["--config", str(folder / "run.toml"), command] + (CHECK[1:] if command == "check" else [])
    _refused(args, capfd, tmp_path, named)


def test_config_keys_are_option_names_even_where_the_python_name_differs(capfd, tmp_path):
    """``lambda`` (stored as ``time_scale``) and a list of claims are accepted from a file."""
    folder = tmp_path / "input"
    folder.mkdir()
    (folder / "run.toml").write_text("lambda = 2\nhorizon = 0.05\nstep = 0.01\nz0 = [1, -1]\n")
    args = ["--config", str(folder / "run.toml"), "simulate", "--scenario", "host", "--order", "2", "--gains", "1,2"]
    code, out, err = _run([*args, "--quiet"], capfd, tmp_path)
    assert code in (0, 2) and "lambda" not in err and "host" in out
    (folder / "run.toml").write_text('order = 1\ngains = [1]\nsamples = 200\nclaim = ["c=0.5", "v1=2"]\n')
    code, out, err = _run(["--config", str(folder / "run.toml"), "check", "--quiet"], capfd, tmp_path)
    assert code in (0, 2) and err.strip() == "", err


def test_an_internal_error_is_one_line_not_a_traceback(capfd, tmp_path, monkeypatch):
    def broken(args):
        raise RuntimeError("boom")

    monkeypatch.setattr(cli, "_run_check", broken)
    line = _refused(CHECK, capfd, tmp_path, "internal error: RuntimeError: boom")
    assert line.startswith("certify: error:")


def _statements(*verdicts):
    return SimpleNamespace(statements=[SimpleNamespace(verdict=v) for v in verdicts], wall_time=1.0)


@pytest.mark.parametrize(
    "verdicts, plain, strict",
    [
        (("confirmed", "refuted", "corrected"), 0, 2),
        (("confirmed", "uncertified"), 0, 2),
        (("confirmed", "corrected", "not tested"), 0, 0),
    ],
)
def test_the_main_job_exits_zero_once_its_report_is_written_and_two_with_strict(
    verdicts, plain, strict, capfd, tmp_path, monkeypatch
):
    """The verdicts are the report's content; only ``--strict`` turns a refuted or uncertified one into 2."""
    monkeypatch.setattr(certify.paper, "run_paper", lambda out, options, quiet, engine: _statements(*verdicts))
    out = str(tmp_path / "report")
    assert _run(["paper", "--out", out, "--quiet"], capfd, tmp_path)[0] == plain
    assert _run(["--out", out, "--quiet"], capfd, tmp_path)[0] == plain  # `certify` alone is `certify paper`
    assert _run(["paper", "--out", out, "--quiet", "--strict"], capfd, tmp_path)[0] == strict


DOMAINS = [  # as the README states them
    ("check", "--order", "an integer >= 1"),
    ("check", "--kp", "a number >= 1"),
    ("check", "--ki", "a number > 0"),
    ("check", "--gamma-dot-max", "a number >= 0"),
    ("check", "--decay-fraction", "a number in (0, 1)"),
    ("check", "--samples", "an integer >= 100"),
    ("check", "--seed", "an integer >= 0"),
    ("check", "--gap", "a number in (0, 1)"),
    ("check", "--time-budget", "a number > 0"),
    ("check", "--max-boxes", "an integer >= 1"),
    ("check", "--claim", "v1, a number >= 0"),
    ("tune", "--max-gain", "a number > 0"),
    ("tune", "--spread", "a number > 1"),
    ("tune", "--population", "an integer >= 2"),
    ("simulate", "--batch", "an integer >= 0"),
    ("simulate", "--z0", "finite numbers"),
    ("paper", "--tuning-budget", "a number > 0"),
    ("check", "--dask", "local:N (a LocalCluster of one worker process per core, or of N, an integer >= 1"),
    ("simulate", "--dask", "tcp://HOST:PORT"),
]


def _actions(command: str):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    return {a.option_strings[0]: a for a in sub._actions if a.option_strings}


@pytest.mark.parametrize("command, option, domain", DOMAINS)
def test_help_states_the_documented_domain(command, option, domain):
    assert domain in _actions(command)[option].help


@pytest.mark.parametrize("command", COMMANDS)
def test_every_numeric_option_of_every_command_names_its_domain_in_help(command, capfd, tmp_path):
    for option, action in _actions(command).items():
        if action.nargs == 0 or action.choices is not None or action.type in (None, Path):
            continue  # flags, choices and paths
        assert re.search(r"(a number|an integer|numbers)", action.help), (option, action.help)
    code, out, _ = _run([command, "--help"], capfd, tmp_path)
    assert code == 0 and out.startswith(f"usage: certify {command}") and "exit codes:" in out


# Every numeric option and its documented domain: (low, low_open, high, high_open, integer).
POS, NONNEG, SEED = (0, True, None, False, False), (0, False, None, False, False), (0, False, None, False, True)
SEARCH_SEED = (0, False, 2**32 - 1, False, True)  # scipy's differential evolution seeds a numpy RandomState
PLANT = {
    "--gamma-min": POS,
    "--gamma-max": POS,
    "--gamma-dot-max": NONNEG,
    "--phi-dot-max": NONNEG,
    "--phi-max": NONNEG,
}
ORDER, COUNT, SAMPLES = (1, False, None, False, True), (1, False, None, False, True), (100, False, None, False, True)
LYAPUNOV = {
    "--synthesis-rounds": COUNT,
    "--guided-rounds": SEED,
    "--synthesis-fresh": COUNT,
    "--synthesis-bound": POS,
}
NUMERIC = {
    "check": {
        "--order": ORDER,
        "--kp": (1, False, None, False, False),
        "--ki": POS,
        **PLANT,
        "--decay-fraction": (0, True, 1, True, False),
        "--A": POS,
        "--samples": SAMPLES,
        "--seed": SEED,
        "--reset-period": POS,
        **LYAPUNOV,
        "--gap": (0, True, 1, True, False),
        "--time-budget": POS,
        "--max-boxes": COUNT,
        "--workers": COUNT,
    },
    "tune": {
        "--order": ORDER,
        **PLANT,
        "--time-budget": POS,
        "--max-gain": POS,
        "--samples": SAMPLES,
        "--seed": SEARCH_SEED,
    }
    | {"--ki-max": (1e-3, True, None, False, False)}
    | {"--spread": (1, True, None, False, False), "--final-samples": SAMPLES, "--generations": COUNT}
    | {"--population": (2, False, None, False, True), "--proofs": COUNT, "--proof-seconds": POS, "--workers": COUNT}
    | LYAPUNOV,
    "simulate": {"--order": ORDER, "--kp": (1, False, None, False, False), "--ki": POS, **PLANT, "--lambda": POS}
    | {"--step": POS, "--horizon": POS, "--batch": SEED, "--seed": SEED, "--tolerance": POS},
    "paper": {"--samples": SAMPLES, "--time-budget": POS, "--tuning-budget": POS, "--horizon": POS, "--step": POS}
    | {"--batch": SEED, "--r4-budget": POS},
}
BASE = dict(check=[*CHECK, "--no-rigorous"], tune=["tune", "--order", "1", "--no-rigorous"], simulate=["simulate"])
LISTS = {"--gains", "--start", "--z0", "--claim"}
ADDRESSES = {"--dask"}  # no number: test_a_dask_address_of_no_cluster_or_with_nothing_to_send_exits_one_naming_it


def _just_outside(domain) -> list[str]:
    low, low_open, high, high_open, integer = domain
    values = ["nan", "inf", "-inf", "x", ""]
    if low is not None:
        values.append(str(low) if low_open else str(low - 1) if integer else repr(low - 1e-9))
    if high is not None:
        values.append(str(high) if high_open else str(high + 1) if integer else repr(high + 1e-9))
    if integer:
        values.append(repr(low + 0.5))
    return values


@pytest.mark.parametrize("command", sorted(NUMERIC))
def test_the_domain_table_covers_every_numeric_option(command):
    numeric = {
        o for o, a in _actions(command).items() if a.nargs != 0 and a.choices is None and a.type not in (None, Path)
    }
    assert numeric - LISTS - ADDRESSES == set(NUMERIC[command])


@pytest.mark.parametrize("command, option", [(c, o) for c, options in NUMERIC.items() for o in options])
def test_each_value_just_outside_an_options_domain_is_refused_naming_it(command, option, capfd, tmp_path):
    base = BASE.get(command, ["paper", "--out", str(tmp_path / "report")])
    for value in _just_outside(NUMERIC[command][option]):
        _refused([*base, f"{option}={value}"], capfd, tmp_path, f"`{option}`")
