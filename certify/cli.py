"""The ``certify`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from controllers import CONTROLLERS
from controllers.plants import PAPER_PLANT, PlantBounds
from controllers.validation import InvalidParameterError
from reports.output import check_file, check_folder, write_folder, write_json

from . import __version__

EXIT_OK, EXIT_ERROR, EXIT_REFUTED = 0, 1, 2
COMMANDS = ("check", "recheck", "paper", "tune", "simulate")

EPILOG = """exit codes:
  0  every requested claim holds (certified, or holds on the samples for a sampled run)
  2  a claim is refuted or could not be certified
  1  bad input or internal error"""


class UsageError(Exception):
    """Bad command-line input: reported in one line, exit code 1."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _gains(text: str) -> list[float]:
    try:
        return [float(g) for g in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"`--gains` must be comma-separated numbers, got {text!r}") from None


def _add_tuning(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("tuning and plant (defaults: the paper's plant)")
    g.add_argument("--order", type=int, required=True, help="order r of the chain of integrators")
    g.add_argument("--controller", choices=list(CONTROLLERS), default="hong")
    g.add_argument("--gains", type=_gains, required=True, help="l1,...,lr")
    g.add_argument("--kp", type=float, default=1.0, help="proportional gain kP >= 1")
    g.add_argument("--ki", type=float, default=1.0, help="integral gain kI > 0")
    _add_plant(g)


def _add_plant(g) -> None:
    g.add_argument("--gamma-min", type=float, default=PAPER_PLANT.gamma_m)
    g.add_argument("--gamma-max", type=float, default=PAPER_PLANT.gamma_M)
    g.add_argument("--gamma-dot-max", type=float, default=PAPER_PLANT.gammabar)
    g.add_argument("--phi-dot-max", type=float, default=PAPER_PLANT.phibar)
    g.add_argument("--phi-max", type=float, default=PAPER_PLANT.phi_M)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="certify",
        description="Prove or refute finite-time stability of a HOST controller on a perturbed chain of integrators.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"hostcert {__version__}")
    parser.add_argument("--config", type=Path, help="TOML file of options (keys: option names; flags override it)")
    common = argparse.ArgumentParser(add_help=False)
    verbosity = common.add_mutually_exclusive_group()
    verbosity.add_argument("--quiet", action="store_true", help="print only the summary")
    verbosity.add_argument("--verbose", action="store_true", help="also print progress of every stage")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    check = sub.add_parser(
        "check",
        parents=[common],
        help="constants of Theorems 1-3 and Proposition 1 for one tuning",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_tuning(check)
    check.add_argument("--decay-fraction", type=float, default=0.5, help="d' = fraction * d (default 0.5)")
    check.add_argument("--samples", type=int, default=200_000, help="points on the sphere of R^(r+1)")
    check.add_argument("--seed", type=int, default=0)
    check.add_argument("--reset-period", type=float, default=1.0, help="h of Theorem 3 (resets at n h / lambda)")
    check.add_argument("--json", type=Path, help="write the result as JSON to this file")
    _add_lyapunov(check)
    rig = check.add_argument_group("rigorous stage (interval branch-and-bound over the whole sphere)")
    rig.add_argument("--no-rigorous", action="store_true", help="stop after sampling (every value stays 'sampled')")
    rig.add_argument(
        "--margin",
        type=float,
        default=0.05,
        help="certified bounds are (1 -+ margin) times the sampled ones (default 0.05)",
    )
    rig.add_argument("--time-budget", type=float, default=120.0, help="seconds per claim and chart (default 120)")
    rig.add_argument("--max-boxes", type=int, default=2_000_000, help="boxes per claim and chart")
    rig.add_argument(
        "--claim",
        action="append",
        type=_claim,
        default=[],
        metavar="NAME=VALUE",
        help="prove this value instead of the sampled one: c, v1, A, d or phi_star (repeatable)",
    )
    rig.add_argument("--certificate", type=Path, help="write the proof (claims and final boxes) to this file")
    recheck = sub.add_parser(
        "recheck", parents=[common], help="re-evaluate every box of a certificate file independently"
    )
    recheck.add_argument("certificate", type=Path)
    paper = sub.add_parser(
        "paper",
        parents=[common],
        help="the paper's example end to end (the default command)",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_paper_options(paper)
    tune = sub.add_parser(
        "tune",
        parents=[common],
        help="an admissible tuning, level by level, with its certificate",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    tg = tune.add_argument_group("order, controller and plant (defaults: the paper's plant)")
    tg.add_argument("--order", type=int, required=True)
    tg.add_argument("--controller", choices=list(CONTROLLERS), default="hong")
    _add_plant(tg)
    tune.add_argument(
        "--objective",
        choices=["lambda0", "decay"],
        default="lambda0",
        help="smallest Theorem 2 lambda0 (default) or largest d",
    )
    tune.add_argument("--time-budget", type=float, default=300.0, help="seconds for the whole search")
    tune.add_argument("--start", type=_gains, help="starting gains l1,...,lr (lower bounds)")
    tune.add_argument("--max-gain", type=float, default=1e9)
    tune.add_argument("--samples", type=int, default=20_000)
    tune.add_argument("--seed", type=int, default=0)
    tune.add_argument("--no-rigorous", action="store_true", help="return the sampled certificate only")
    tune.add_argument("--json", type=Path, help="write the tuning and its certificate to this file")
    _add_lyapunov(tune)
    simulate = sub.add_parser(
        "simulate",
        parents=[common],
        help="closed-loop simulations of the paper's loops",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    simulate.add_argument(
        "--scenario", choices=["pure", "host", "theorem2", "theorem3", "prop1", "paper"], default="paper"
    )
    sg = simulate.add_argument_group("tuning and plant (defaults: the paper's)")
    sg.add_argument("--order", type=int, default=4)
    sg.add_argument("--controller", choices=list(CONTROLLERS), default="hong")
    sg.add_argument("--gains", type=_gains, default=[1.0, 1.0, 4.0, 8.0])
    sg.add_argument("--kp", type=float, default=1.0)
    sg.add_argument("--ki", type=float, default=1.0)
    _add_plant(sg)
    simulate.add_argument("--lambda", dest="lam", type=float, default=1.0, help="time scale lambda (default 1)")
    simulate.add_argument("--step", type=float, default=1e-4, help="Euler step h in original time")
    simulate.add_argument("--horizon", type=float, default=20.0, help="simulated seconds (default 20)")
    simulate.add_argument("--batch", type=int, default=0, help="Monte-Carlo initial conditions on spheres")
    simulate.add_argument("--seed", type=int, default=0)
    simulate.add_argument("--tolerance", type=float, default=1e-3, help="settling tolerance on max |z_i|")
    simulate.add_argument("--z0", type=_gains, help="initial state z1,...,zr (default the paper's for r = 4)")
    simulate.add_argument(
        "--certificate",
        action="store_true",
        help="check the envelope and settling bound against a sampled certificate of the tuning",
    )
    simulate.add_argument("--json", type=Path, help="write the per-loop results to this file")
    simulate.add_argument("--out", type=Path, help="folder for the paper's run data and figures (scenario paper)")
    return parser


def _add_lyapunov(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("Lyapunov function V1 (issue 6)")
    g.add_argument(
        "--lyapunov",
        choices=["hong", "synthesised"],
        default="hong",
        help="Hong's V1, or V = F + W_r synthesised by linear programming (default hong)",
    )
    g.add_argument(
        "--synthesis-fresh",
        type=int,
        default=1_000_000,
        help="fresh samples that must show no violation of the synthesised V (default 10^6)",
    )
    g.add_argument("--synthesis-bound", type=float, default=1e3, help="bound on |theta_k| (default 1000)")


def _synthesis_options(args):
    from certify.synthesis.cutting_planes import SynthesisOptions

    try:
        return SynthesisOptions(fresh=args.synthesis_fresh, bound=args.synthesis_bound, seed=args.seed)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _add_paper_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out", type=Path, default=Path("hostcert-report"), help="report folder (default ./hostcert-report)"
    )
    p.add_argument("--samples", type=int, default=200_000, help="sphere samples per check")
    p.add_argument("--time-budget", type=float, default=20.0, help="rigorous seconds per claim and chart")
    p.add_argument("--tuning-budget", type=float, default=240.0, help="seconds for the tuning search")
    p.add_argument("--horizon", type=float, default=16.0, help="simulated seconds of the paper's runs")
    p.add_argument("--step", type=float, default=1e-4, help="Euler step of the paper's runs")
    p.add_argument("--batch", type=int, default=24, help="Monte-Carlo initial conditions for the confirmation")


def _claim(text: str) -> tuple[str, float]:
    from certify.rigorous.stage import CLAIMABLE

    name, sep, value = text.partition("=")
    if not sep or name not in CLAIMABLE:
        raise argparse.ArgumentTypeError(f"`--claim` takes NAME=VALUE with NAME in {', '.join(CLAIMABLE)}")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"`--claim {name}` needs a number, got {value!r}") from None


def _plant(args) -> PlantBounds:
    return PlantBounds(
        gamma_m=args.gamma_min,
        gamma_M=args.gamma_max,
        gammabar=args.gamma_dot_max,
        phibar=args.phi_dot_max,
        phi_M=args.phi_max,
    )


def _summary(result) -> str:
    """The terminal table: each constant, its status, the value the status refers to, the sampled value."""
    h, t1, t2, t3, p1 = result.hypotheses, result.theorem1, result.theorem2, result.theorem3, result.prop1
    rows = [
        ("H1  c", h.H1, "c"),
        ("H2  max d_rV1 u0", h.H2, "max_drV1_u0"),
        ("H3  v1", h.H3, "v1"),
        ("Th1 A", t1, "A"),
        ("Th1 d", t1, "d"),
        ("Th2 phi*", t2, "phi_star"),
        ("Th2 lambda0", t2, "lambda0"),
        ("Th3 delta0", t3, "delta0"),
        ("Th3 reset margin", t3, "reset_margin"),
        ("Th3 lambda0", t3, "lambda0"),
        ("Prop1 delta0'", p1, "delta0"),
        ("Prop1 lambda0", p1, "lambda0"),
    ]
    lines = [f"{'constant':<20} {'status':<15} {'value':>12} {'sampled':>12}"]
    for name, group, key in rows:
        value, sampled = getattr(group, key), getattr(group, f"{key}_sampled", None)
        lines.append(f"{name:<20} {group.status.value:<15} {_num(value):>12} {_num(sampled):>12}")
    from reports.render import lyapunov_lines

    lines += lyapunov_lines(result.to_dict())
    if h.H1.reason:
        lines.append(f"H1: {h.H1.reason}")
    if h.H1.counterexample is not None:
        ce = h.H1.counterexample
        lines.append(
            f"H1 counterexample: z = {tuple(round(float(c), 6) for c in ce.point)}, "
            f"V1dot/V1^(1/2) = {ce.value_high_precision} (50 digits)"
        )
    for group in (h.H1, h.H2, h.H3, t1, t2, t3, p1):
        for proof in group.proofs:
            if proof.outcome == "refuted":
                lines.append(
                    f"refuted: {proof.statement} fails at {tuple(round(c, 6) for c in proof.counterexample)}"
                    f" ({proof.chart}; violation >= {proof.violation:.3g})"
                )
            elif proof.outcome == "uncertified":
                lines.append(
                    f"uncertified: {proof.statement} ({proof.undecided} boxes undecided, "
                    f"worst enclosure {proof.worst_enclosure:.3g})"
                )
    for group, label in ((t3, "Th3"), (p1, "Prop1"), (t1, "Th1")):
        if group.reason:
            lines.append(f"{label}: {group.reason}")
    return "\n".join(lines)


def _num(value) -> str:
    return "-" if value is None else f"{value:.6g}"


def _run_check(args) -> int:
    from certify.rigorous.stage import RigorOptions
    from certify.sampled.stage import CheckOptions

    from .api import certify_tuning

    options = CheckOptions(
        samples=args.samples, seed=args.seed, decay_fraction=args.decay_fraction, reset_period=args.reset_period
    )
    rigor = None
    if not args.no_rigorous:
        if not 0 <= args.margin < 1:
            raise UsageError(f"`--margin` must lie in [0, 1), got {args.margin}")
        rigor = RigorOptions(
            margin=args.margin,
            seconds=args.time_budget,
            max_boxes=args.max_boxes,
            claims=tuple(args.claim),
            keep_boxes=args.certificate is not None,
            progress=True if args.verbose else False if args.quiet else None,
        )
    elif args.claim or args.certificate:
        raise UsageError("`--claim` and `--certificate` need the rigorous stage (drop `--no-rigorous`)")
    check_file(args.json, "--json")
    check_file(args.certificate, "--certificate")
    result, certificate = certify_tuning(
        args.order,
        args.controller,
        args.gains,
        args.kp,
        args.ki,
        _plant(args),
        options,
        rigor,
        with_certificate=True,
        lyapunov=args.lyapunov,
        synthesis=_synthesis_options(args),
    )
    print(_summary(result))
    if args.json is not None:
        write_json(args.json, result.to_dict(), "--json")
    if args.certificate is not None:
        write_json(args.certificate, certificate, "--certificate")
    return EXIT_OK if result.holds else EXIT_REFUTED


def _run_paper(args) -> int:
    from .paper import PaperOptions, run_paper

    options = PaperOptions(
        samples=args.samples,
        rigorous_seconds=args.time_budget,
        tuning_seconds=args.tuning_budget,
        horizon=args.horizon,
        h=args.step,
        batch=args.batch,
        progress=True if args.verbose else False if args.quiet else None,
    )
    check_folder(args.out, "report.json", "--out")
    report = run_paper(args.out, options, quiet=args.quiet)
    if args.quiet:
        print(f"report written to {args.out}/ in {report.wall_time:.0f} s")
        return _paper_exit(report)
    for finding in report.verdict:
        print(f"[{finding.status}] {finding.subject}. {finding.text}")
    for check in report.checks:
        i = check["input"]
        print(f"\n{i['controller']}, r = {i['order']}, l = {tuple(i['gains'])}")
        from reports.render import summary_rows

        print(f"{'constant':<28} {'status':<15} {'value':>12} {'sampled':>12}")
        for name, status, value, sampled, _ in summary_rows(check):
            print(f"{name:<28} {status:<15} {value:>12} {sampled:>12}")
    t = report.tuning
    print(f"\nadmissible tuning: {t['message']}: l = {t['gains']}, kP = {t['kP']}, kI = {t['kI']}")
    for s in report.statements:
        print(f"[{s.verdict}] {s.text}")
    print(f"\nreport written to {args.out}/ in {report.wall_time:.0f} s")
    return _paper_exit(report)


def _paper_exit(report) -> int:
    """0 when every statement the run tested was confirmed (or only corrected), 2 otherwise."""
    verdicts = {s.verdict for s in report.statements}
    return EXIT_OK if verdicts <= {"confirmed", "corrected"} else EXIT_REFUTED


def _run_tune(args) -> int:
    from .tuning import TuningOptions, admissible_tuning

    options = TuningOptions(
        objective=args.objective,
        seconds=args.time_budget,
        start=None if args.start is None else tuple(args.start),
        max_gain=args.max_gain,
        samples=args.samples,
        seed=args.seed,
        rigorous=not args.no_rigorous,
        lyapunov=args.lyapunov,
        synthesis=_synthesis_options(args),
    )
    check_file(args.json, "--json")
    tuning = admissible_tuning(args.order, args.controller, _plant(args), options)
    if not tuning.found:
        print(f"no admissible tuning found: {tuning.message}")
        return EXIT_REFUTED
    print(f"gains = {tuning.gains}, kP = {tuning.kP}, kI = {tuning.kI}, lambda = {tuning.lam} ({tuning.message})")
    print(_summary(tuning.certificate))
    if args.json is not None:
        data = dict(
            gains=list(tuning.gains),
            kP=tuning.kP,
            kI=tuning.kI,
            **{"lambda": tuning.lam},
            message=tuning.message,
            levels=[list(v) for v in tuning.levels],
            certificate=tuning.certificate.to_dict(),
        )
        write_json(args.json, data, "--json")
    return EXIT_OK if tuning.certificate.holds and tuning.certificate.rigorous is not None else EXIT_REFUTED


def _run_simulate(args) -> int:
    from certify.simulation.loops import simulate_to_json

    plant = _plant(args)
    if (args.gamma_min, args.gamma_max, args.gamma_dot_max, args.phi_dot_max, args.phi_max) != (
        PAPER_PLANT.gamma_m,
        PAPER_PLANT.gamma_M,
        PAPER_PLANT.gammabar,
        PAPER_PLANT.phibar,
        PAPER_PLANT.phi_M,
    ):
        raise UsageError(
            "`simulate` runs the paper's perturbations (phi = sin t, gamma = 3 + sin(t/2)/2); "
            "plant options other than their bounds are not simulated"
        )
    check_file(args.json, "--json")
    if args.out is not None:
        if args.scenario != "paper":
            raise UsageError("`--out` writes the paper's runs: it needs `--scenario paper`")
        check_folder(args.out, "summary.json", "--out")
    cert = {}
    if args.certificate:
        from certify.sampled.stage import CheckOptions, check_tuning

        res = check_tuning(
            args.order, args.controller, args.gains, args.kp, args.ki, plant, CheckOptions(samples=20_000)
        )
        if res.theorem1.A is None:
            raise UsageError("`--certificate`: Theorem 1 does not apply to this tuning (H1 refuted on samples)")
        cert = dict(A=res.theorem1.A, d_prime=res.theorem2.decay)
    runs = simulate_to_json(
        args.scenario,
        controller=args.controller,
        r=args.order,
        gains=args.gains,
        kP=args.kp,
        kI=args.ki,
        lam=args.lam,
        h=args.step,
        horizon=args.horizon,
        z0=args.z0,
        batch=args.batch,
        seed=args.seed,
        tol=args.tolerance,
        progress=not args.quiet,
        **cert,
    )
    for run in runs:
        print(
            f"{run['scenario']:<9} {run.get('loop', ''):<9} converged={run['converged']} "
            f"settling_time={_num(run['settling_time'])} bound={_num(run['settling_time_bound'])} "
            f"envelope_ok={run['envelope_ok']}"
        )
    if args.out is not None:
        write_folder(args.out, "summary.json", lambda stage: _paper_data(stage, args), "--out")
    if args.json is not None:
        write_json(args.json, dict(format=1, runs=runs), "--json")
    return EXIT_OK if all(run["converged"] for run in runs) else EXIT_REFUTED


def _run_recheck(args) -> int:
    from certify.rigorous.certificate import recheck

    outcome = recheck(args.certificate)
    print(
        f"{'confirmed' if outcome.confirmed else 'rejected'}: {outcome.message} "
        f"({outcome.claims} claims, {outcome.boxes} boxes re-evaluated)"
    )
    return EXIT_OK if outcome.confirmed else EXIT_REFUTED


def _paper_data(stage: Path, args) -> list[str]:
    """The paper's runs (data and figures) in ``stage``, and their manifest ``summary.json``."""
    from certify.simulation.loops import write_paper_data
    from reports.output import stamp
    from reports.paper_figures import plot_directory

    runs = write_paper_data(stage, horizon=args.horizon, h=args.step, progress=not args.quiet)
    names = sorted(p.name for p in stage.glob("*.npz")) + [p.name for p in plot_directory(stage)] + ["summary.json"]
    (stage / "summary.json").write_text(json.dumps(stamp(dict(format=1, files=names, runs=runs)), indent=2))
    return names


def _subparser(parser, command: str):
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[command]


def _apply_config(parser, argv: list[str]) -> list[str]:
    """Read ``--config FILE`` (TOML) into the chosen command's defaults; flags on the line override it."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--config", type=Path)
    known, rest = pre.parse_known_args(argv)
    if known.config is None:
        return argv
    import tomllib

    try:
        config = tomllib.loads(known.config.read_text())
    except OSError as exc:
        raise UsageError(f"`--config` cannot read `{known.config}`: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"`--config` `{known.config}` is not valid TOML: {exc}") from None
    commands = [a for a in rest if not a.startswith("-")]
    command = commands[0] if commands and commands[0] in COMMANDS else "paper"
    if not commands or commands[0] != command:
        rest = [command, *rest]
    sub = _subparser(parser, command)
    dests = {a.dest: a for a in sub._actions if a.option_strings}
    defaults = {}
    for key, value in config.items():
        dest = key.replace("-", "_")
        if dest not in dests or dest == "help":
            raise UsageError(f"`--config`: unknown key `{key}` for `certify {command}`")
        action = dests[dest]
        if isinstance(value, list):
            value = ",".join(str(v) for v in value)
        if action.type is not None and not isinstance(value, bool):
            try:
                value = action.type(str(value))
            except (argparse.ArgumentTypeError, ValueError) as exc:
                raise UsageError(f"`--config`: bad value for `{key}`: {exc}") from None
        defaults[dest] = value
    sub.set_defaults(**defaults)
    for action in sub._actions:  # a required option given by the file is no longer required on the line
        if action.dest in defaults:
            action.required = False
    return rest


def main(argv=None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if not set(COMMANDS) & set(argv) and not {"-h", "--help", "--version"} & set(argv):
            argv = ["paper", *argv]  # `certify [options]` is `certify paper [options]`
        argv = _apply_config(parser, argv)
        args = parser.parse_args(argv)
        if args.command == "check":
            return _run_check(args)
        if args.command == "recheck":
            return _run_recheck(args)
        if args.command == "tune":
            return _run_tune(args)
        if args.command == "simulate":
            return _run_simulate(args)
        return _run_paper(args)
    except (UsageError, InvalidParameterError) as exc:
        print(f"certify: error: {exc}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
