"""The ``certify`` argument parser: commands, options and their domains, ``--config`` files, checks across options.

Every bad input ends as a :class:`UsageError` whose one-line message names the option
(or the file) at fault: argparse's own errors, the domain of each value
(:mod:`certify.cli_arguments`), and the conditions that tie options together
(:func:`check_arguments`), all before any computation starts.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from controllers import CONTROLLERS

from . import __version__
from .cli_arguments import (
    ABOVE_ONE,
    BATCH,
    COUNT,
    OPEN_UNIT,
    ORDER,
    POPULATION,
    POSITIVE,
    PROPORTIONAL_GAIN,
    REAL,
    SAMPLES,
    SEARCH_SEED,
    SEED,
    Domain,
    claim,
    join_negative_values,
    number,
    number_list,
)
from .cli_lyapunov import add_lyapunov, add_synthesis_budget
from .cli_options import dask_option, gains_option, number_option, plant_options, subcommand
from .cli_system import add_system

__all__ = ["COMMANDS", "UsageError", "build_parser", "value_options", "prepare", "apply_config"]

COMMANDS = ("check", "recheck", "paper", "tune", "simulate", "confirm", "system")
TUNING_OBJECTIVES = ("lambda0", "settling", "control")
SCENARIOS = ("pure", "host", "theorem2", "theorem3", "prop1", "paper")


class UsageError(Exception):
    """Bad command-line input: reported in one line, exit code 1."""


class _Parser(argparse.ArgumentParser):
    """Errors become :class:`UsageError` messages that start with the option they concern. Options are
    never abbreviated: an abbreviation would escape ``--config`` and the negative-value rule."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        found = re.fullmatch(r"argument (\S+?)(?:/\S+)?: (.*)", message, re.DOTALL)
        if found is None:
            raise UsageError(message)
        option, text = found.groups()
        if text.startswith("`"):  # a domain message that already names the option
            raise UsageError(text)
        if text.startswith("expected one argument"):
            text = f"expects a value (write `{option}=VALUE` for a value that starts with '-')"
            raise UsageError(f"`{option}` {text}")
        raise UsageError(f"`{option}`: {text}")


def _add_tuning(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("tuning and plant (defaults: the paper's plant)")
    number_option(
        g, "--order", ORDER, default=None, text="order r of the chain of integrators", metavar="R", required=True
    )
    g.add_argument("--controller", choices=list(CONTROLLERS), default="hong")
    gains_option(g, "--gains", "the gains l_1,...,l_r", "required", required=True)
    number_option(g, "--kp", PROPORTIONAL_GAIN, default=1.0, text="proportional gain kP")
    number_option(g, "--ki", POSITIVE, default=1.0, text="integral gain kI")
    plant_options(g)


def _add_check(sub, common) -> None:
    check = subcommand(sub, "check", common, "constants of Theorems 1-3 and Proposition 1 for one tuning")
    _add_tuning(check)
    number_option(check, "--decay-fraction", OPEN_UNIT, default=0.5, text="d' = fraction * d (Theorem 2)")
    check.add_argument(
        "--A",
        type=number("--A", POSITIVE),
        default=None,
        metavar="X",
        dest="A",
        help=f"A of W = A V^(3/2) - z_r xi: {POSITIVE} (default: the A that maximises d; a plant's theorem may "
        "need an A near max(A_pos, A_dec), as `certify tune` chooses)",
    )
    number_option(check, "--samples", SAMPLES, default=200_000, text="points on the sphere of R^(r+1)", metavar="N")
    number_option(check, "--seed", SEED, default=0, text="seed of the sphere samples", metavar="N")
    number_option(check, "--reset-period", POSITIVE, default=1.0, text="h of Theorem 3 (resets at n h / lambda)")
    check.add_argument("--json", type=Path, metavar="FILE", help="write the result as JSON to this file")
    add_lyapunov(check)
    rig = check.add_argument_group("rigorous stage (interval branch-and-bound over the whole sphere)")
    rig.add_argument("--no-rigorous", action="store_true", help="stop after sampling (every value stays 'sampled')")
    number_option(
        rig,
        "--gap",
        OPEN_UNIT,
        default=0.01,
        text="relative gap between each certified bound and the best value at a point",
    )
    shown = "default {} at r <= 3, {} at r >= 4"
    seconds, boxes = shown.format(120, 600), shown.format(5_000_000, 200_000_000)
    cores = "default the machine's cores, at most 8"
    number_option(rig, "--time-budget", POSITIVE, None, text="seconds per constant", metavar="SECONDS", shown=seconds)
    number_option(rig, "--max-boxes", COUNT, None, text="boxes per constant", metavar="N", shown=boxes)
    rig.add_argument(
        "--claim",
        action="append",
        type=claim,
        default=[],
        metavar="NAME=VALUE",
        help="also prove this value (repeatable, each NAME once): c, A, d or phi_star, each a number > 0, or v1, "
        "a number >= 0; d and phi_star at the check's A. Each claim gets its own verdict; the constants are "
        "computed as without it, and the exit code is 2 unless every claim is certified",
    )
    rig.add_argument(
        "--certificate", type=Path, metavar="FILE", help="write the proof (claims and final boxes) to this file"
    )
    rig.add_argument(
        "--checkpoint",
        type=Path,
        metavar="FILE",
        help="save the rigorous stage's progress to FILE every few seconds and when interrupted",
    )
    rig.add_argument(
        "--resume",
        type=Path,
        metavar="FILE",
        help="continue the run a --checkpoint FILE was written for (same tuning and options)",
    )
    rig.add_argument(
        "--kernel",
        choices=("compiled", "numpy"),
        default="compiled",
        help="who evaluates the interval enclosures: the compiled kernels (default) or the numpy reference "
        "arithmetic (the same enclosures up to the error bound of pow, slower; docs/theory.md §6.11)",
    )
    number_option(rig, "--workers", COUNT, None, text="local processes evaluating the boxes", metavar="N", shown=cores)
    dask_option(rig, "the boxes")


def _add_paper(sub, common) -> None:
    p = subcommand(sub, "paper", common, "the paper's example end to end (the default command)")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("hostcert-report"),
        metavar="DIR",
        help="report folder: new, empty, or an earlier report (default ./hostcert-report)",
    )
    number_option(p, "--samples", SAMPLES, default=200_000, text="sphere samples per check", metavar="N")
    number_option(p, "--time-budget", POSITIVE, default=20.0, text="rigorous seconds per constant", metavar="SECONDS")
    number_option(p, "--tuning-budget", POSITIVE, default=240.0, text="tuning search: seconds", metavar="SECONDS")
    number_option(p, "--r4-budget", POSITIVE, default=600.0, text="r = 4 loop: seconds per constant", metavar="SECONDS")
    number_option(
        p, "--horizon", POSITIVE, default=16.0, text="simulated seconds of the paper's runs", metavar="SECONDS"
    )
    number_option(
        p, "--step", POSITIVE, default=1e-4, text="Euler step of the paper's runs, in seconds", metavar="SECONDS"
    )
    number_option(
        p, "--batch", BATCH, default=24, text="Monte-Carlo initial conditions for the confirmation", metavar="N"
    )
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 2 when a statement of the paper is refuted or uncertified (default: 0 once the report is written)",
    )
    dask_option(p, "the rigorous checks' boxes and the Monte-Carlo starts")


def _add_tune(sub, common) -> None:
    tune = subcommand(sub, "tune", common, "an admissible tuning for the plant: the strongest theorem, certified")
    tune.description = (
        "Searches l, kP, kI, the decay fraction d'/d and lambda (differential evolution over log-gains on\n"
        "sampled checks) for Theorem 3 if it can hold, otherwise Proposition 1, otherwise Theorem 2, then\n"
        "proves the best candidates with the rigorous stage, best first; a tuning whose proof fails is never\n"
        "returned. The report says why the stronger theorems fail, with the best margins the search found."
    )
    tg = tune.add_argument_group("order, controller and plant (defaults: the paper's plant)")
    number_option(
        tg, "--order", ORDER, default=None, text="order r of the chain of integrators", metavar="R", required=True
    )
    tg.add_argument("--controller", choices=list(CONTROLLERS), default="hong")
    plant_options(tg)
    sg = tune.add_argument_group("what to minimise")
    sg.add_argument(
        "--objective",
        choices=list(TUNING_OBJECTIVES),
        default="lambda0",
        help="smallest lambda0 (default), smallest settling-time bound from --z0, or smallest bound on |u| from --z0",
    )
    sg.add_argument(
        "--z0",
        type=number_list("--z0", "z", REAL),
        metavar="Z1,...,ZR",
        help="initial state of the settling-time and control bounds: r finite numbers (required by those objectives)",
    )
    sg.add_argument(
        "--families",
        choices=["hong", "synthesised", "both"],
        default="both",
        help="Lyapunov families compared: Hong's V1, a synthesised V1 for the best gains, or both (default both)",
    )
    _add_tune_budget(tune.add_argument_group("search and proof budget"))
    tune.add_argument("--no-rigorous", action="store_true", help="return the sampled result only (not certified)")
    tune.add_argument(
        "--confirm",
        action="store_true",
        help="simulate the tuning on the actual perturbed plant (varying gamma and phi at their bounds; Monte-Carlo "
        "over initial states, with --z0, and perturbation phases): converges, stays in the envelope, settles in time",
    )
    tune.add_argument("--json", type=Path, metavar="FILE", help="write the tuning and its certificate to this file")
    tune.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="write a report of the tuning (JSON, Markdown, HTML, the search's trade-off figure) into this folder: "
        "new, empty, or an earlier report",
    )
    add_synthesis_budget(tune)
    dask_option(tune, "the search's candidates and the boxes of the rigorous proofs")


def _add_tune_budget(g) -> None:
    number_option(
        g, "--time-budget", POSITIVE, default=300.0, text="seconds for the whole search and proofs", metavar="SECONDS"
    )
    gains_option(g, "--start", "starting gains of the search", "default 1,...,1")
    number_option(g, "--max-gain", POSITIVE, default=1e9, text="largest gain searched, at least every gain of --start")
    number_option(
        g,
        "--ki-max",
        Domain(1e-3, low_open=True),
        default=1e4,
        text="largest kI searched (lambda0 falls about as 1/kI)",
        dest="kI_max",
    )
    number_option(
        g, "--spread", ABOVE_ONE, default=10.0, text="each l_k (k >= 2) is searched within this factor of the start's"
    )
    number_option(
        g, "--samples", SAMPLES, default=4_000, text="sphere samples per candidate of the search", metavar="N"
    )
    number_option(
        g, "--final-samples", SAMPLES, default=50_000, text="sphere samples of the check before a proof", metavar="N"
    )
    number_option(g, "--generations", COUNT, default=12, text="generations of differential evolution", metavar="N")
    number_option(
        g, "--population", POPULATION, default=5, text="candidates per generation and search variable", metavar="N"
    )
    number_option(
        g, "--proofs", COUNT, default=3, text="candidates the rigorous stage tries per theorem, best first", metavar="N"
    )
    number_option(
        g, "--proof-seconds", POSITIVE, default=20.0, text="rigorous budget per certified constant", metavar="SECONDS"
    )
    number_option(g, "--workers", COUNT, default=2, text="processes evaluating candidates and boxes", metavar="N")
    number_option(g, "--seed", SEARCH_SEED, default=0, text="seed of the search and of the sphere samples", metavar="N")


def _add_simulate(sub, common) -> None:
    sim = subcommand(sub, "simulate", common, "closed-loop simulations of the paper's loops")
    sim.add_argument("--scenario", choices=list(SCENARIOS), default="paper")
    sim.description = (
        "The loops run the paper's perturbations phi = sin t and gamma = 3 + sin(t/2)/2,\n"
        "so the plant options accept only the paper's bounds (their defaults)."
    )
    sg = sim.add_argument_group("tuning and plant (defaults: the paper's)")
    number_option(sg, "--order", ORDER, default=4, text="order r of the chain of integrators", metavar="R")
    sg.add_argument("--controller", choices=list(CONTROLLERS), default="hong")
    gains_option(sg, "--gains", "the gains l_1,...,l_r", "default the paper's 1,1,4,8, for --order 4 only")
    number_option(sg, "--kp", PROPORTIONAL_GAIN, default=1.0, text="proportional gain kP")
    number_option(sg, "--ki", POSITIVE, default=1.0, text="integral gain kI")
    plant_options(sg)
    number_option(sim, "--lambda", POSITIVE, default=1.0, text="time scale lambda", dest="time_scale")
    number_option(
        sim, "--step", POSITIVE, default=1e-4, text="Euler step h in original time, in seconds", metavar="SECONDS"
    )
    number_option(sim, "--horizon", POSITIVE, default=20.0, text="simulated seconds", metavar="SECONDS")
    number_option(sim, "--batch", BATCH, default=0, text="Monte-Carlo initial conditions on spheres", metavar="N")
    number_option(sim, "--seed", SEED, default=0, text="seed of the Monte-Carlo initial conditions", metavar="N")
    number_option(sim, "--tolerance", POSITIVE, default=1e-3, text="settling tolerance on max |z_i|")
    sim.add_argument(
        "--z0",
        type=number_list("--z0", "z", REAL),
        metavar="Z1,...,ZR",
        help="initial state: r comma-separated finite numbers (default the paper's -5,2,4,4, for --order 4 only)",
    )
    sim.add_argument(
        "--certificate",
        action="store_true",
        help="check the envelope and settling bound against a sampled certificate of the tuning",
    )
    sim.add_argument("--json", type=Path, metavar="FILE", help="write the per-loop results to this file")
    sim.add_argument(
        "--out", type=Path, metavar="DIR", help="folder for the paper's run data and figures (scenario paper)"
    )
    dask_option(sim, "chunks of the Monte-Carlo starts (--batch)")


def _add_confirm(sub, common) -> None:
    c = subcommand(sub, "confirm", common, "simulate a saved tuning on the actual perturbed plant")
    c.description = (
        "Simulates the loop a saved tuning certifies on the plant its theorem covers (gamma(t) sweeping\n"
        "[gamma_m, gamma_M] at |gamma'| = gammabar, or gamma = gamma_m for Theorem 2; phi(t) at its bounds;\n"
        "Monte-Carlo over initial states and perturbation phases): every trajectory must\n"
        "converge, stay inside the certified envelope and settle before its bound (docs/theory.md §8)."
    )
    c.add_argument(
        "tuning", type=Path, help="a file of `certify tune --json`, `tune --out`'s report.json, or `check --json`"
    )
    c.add_argument("--theorem", choices=["theorem2", "theorem3", "prop1"], help="for a check: the theorem's loop")
    c.add_argument(
        "--z0",
        type=number_list("--z0", "z", REAL),
        metavar="Z1,...,ZR",
        help="an initial state among the simulated ones: r comma-separated finite numbers",
    )
    number_option(c, "--phases", COUNT, default=4, text="perturbation phase pairs", metavar="N")
    number_option(c, "--per-radius", COUNT, default=8, text="initial states on each sphere", metavar="N")
    c.add_argument(
        "--radii",
        type=number_list("--radii", "rho", POSITIVE),
        default=[0.5, 1.0, 2.0],
        metavar="RHO1,...",
        help="radii of the homogeneous spheres of the initial states: comma-separated numbers > 0 (default 0.5,1,2)",
    )
    number_option(c, "--horizon", POSITIVE, default=20.0, text="longest simulated time", metavar="SECONDS")
    fixed = "a fixed Euler step instead of the homogeneity-scaled one (docs/theory.md §8.1)"
    number_option(c, "--step", POSITIVE, default=None, text=fixed, metavar="SECONDS", shown="default: scaled")
    number_option(c, "--seed", SEED, default=0, text="seed of the initial states and phases", metavar="N")
    number_option(c, "--workers", COUNT, default=2, text="processes simulating the phases", metavar="N")
    c.add_argument("--json", type=Path, metavar="FILE", help="write the confirmation to this file")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="certify",
        description="Prove or refute finite-time stability of a HOST controller on a perturbed chain of integrators.",
        epilog="`certify` with no command runs `certify paper`, the main job.\n"
        "exit codes: see `certify COMMAND --help`; 1 is always bad input (one line on\n"
        "stderr naming the option or file) or an internal error.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"hostcert {__version__}")
    parser.add_argument(
        "--config", type=Path, metavar="FILE", help="TOML file of options (keys: option names; flags override it)"
    )
    common = argparse.ArgumentParser(add_help=False)
    verbosity = common.add_mutually_exclusive_group()
    verbosity.add_argument("--quiet", action="store_true", help="print only the summary")
    verbosity.add_argument("--verbose", action="store_true", help="also print progress of every stage")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    _add_check(sub, common)
    recheck = subcommand(sub, "recheck", common, "re-evaluate every box of a certificate file independently")
    recheck.add_argument("certificate", type=Path, help="a file of `certify check` or `certify system --certificate`")
    recheck.add_argument(
        "--kernel",
        choices=("numpy", "compiled"),
        default="numpy",
        help="who re-evaluates the boxes: the numpy reference arithmetic (default: independent of the compiled "
        "kernels that proved the certificate) or the compiled kernels (faster; the leaves they leave open are "
        "evaluated again by the reference, and counted)",
    )
    _add_paper(sub, common)
    _add_tune(sub, common)
    _add_simulate(sub, common)
    _add_confirm(sub, common)
    add_system(sub, common)
    return parser


def _subparser(parser, command: str) -> argparse.ArgumentParser:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[command]


def value_options(parser) -> set[str]:
    """The option strings, of every command, that take a value."""
    parsers = [parser, *(_subparser(parser, c) for c in COMMANDS)]
    return {s for p in parsers for a in p._actions if a.option_strings and a.nargs != 0 for s in a.option_strings}


def prepare(parser, argv: list[str]) -> list[str]:
    """``argv`` with negative-looking values joined to their options, ``--config`` read into the defaults."""
    return apply_config(parser, join_negative_values(argv, value_options(parser)))


def _config_value(action: argparse.Action, key: str, value, where: str):
    """A ``--config`` value as the option's own parsing would give it, or a :class:`UsageError`."""
    if action.nargs == 0:  # a flag
        if not isinstance(value, bool):
            raise UsageError(f"{where}: `--{key}` is a flag: true or false, got {value!r}")
        return value
    if isinstance(action, argparse._AppendAction):
        return [_config_item(action, key, item, where) for item in (value if isinstance(value, list) else [value])]
    if isinstance(value, list):
        value = ",".join(str(v) for v in value)
    return _config_item(action, key, value, where)


def _config_item(action: argparse.Action, key: str, value, where: str):
    if isinstance(value, bool | dict | list):
        raise UsageError(f"{where}: `--{key}` takes a value, not {value!r}")
    if action.choices is not None and value not in action.choices:
        raise UsageError(f"{where}: `--{key}` must be one of {', '.join(map(str, action.choices))}, got {value!r}")
    if action.type is None:
        return value
    try:
        return action.type(str(value))
    except (argparse.ArgumentTypeError, ValueError) as exc:
        raise UsageError(f"{where}: {exc}") from None


def apply_config(parser, argv: list[str]) -> list[str]:
    """Read ``--config FILE`` (TOML) into the chosen command's defaults; flags on the line override it."""
    pre = _Parser(add_help=False)
    pre.add_argument("--config", type=Path)
    known, rest = pre.parse_known_args(argv)
    if known.config is None:
        return argv
    import tomllib

    where = f"`--config` `{known.config}`"
    try:
        config = tomllib.loads(known.config.read_bytes().decode())
    except OSError as exc:
        raise UsageError(f"`--config` cannot read `{known.config}`: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise UsageError(f"{where} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{where} is not valid TOML: {exc}") from None
    commands = [a for a in rest if not a.startswith("-")]
    command = commands[0] if commands and commands[0] in COMMANDS else "paper"
    if not commands or commands[0] != command:
        rest = [command, *rest]
    sub = _subparser(parser, command)
    options = {s[2:]: a for a in sub._actions if not isinstance(a, argparse._HelpAction) for s in a.option_strings}
    defaults = {}
    for key, value in config.items():
        action = options.get(key.replace("_", "-"))
        if action is None:
            raise UsageError(f"{where}: unknown key `{key}` for `certify {command}`")
        defaults[action.dest] = _config_value(action, key.replace("_", "-"), value, where)
    sub.set_defaults(**defaults)
    for action in sub._actions:  # a required option given by the file is no longer required on the line
        if action.dest in defaults:
            action.required = False
    return rest
