"""The ``certify`` command line: each command's run, its summary and its exit code.

The parser, the domain of every option and the checks across options are in
:mod:`certify.cli_parser`; bad input never gets past them to a computation.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

from controllers.plants import PlantBounds
from controllers.validation import InvalidParameterError
from reports.model import Verdict
from reports.output import check_file, check_folder, write_folder, write_json

from .cli_checks import check_arguments
from .cli_parser import COMMANDS, UsageError, build_parser, prepare
from .cli_pinned import given_v1
from .core.dask_engine import EngineError, EngineLost
from .core.outputs import PaperRuns, SimulationOutput
from .core.results import Outcome
from .core.table import SHOWN

EXIT_OK, EXIT_ERROR, EXIT_REFUTED = 0, 1, 2


def _plant(args) -> PlantBounds:
    return PlantBounds(
        gamma_m=args.gamma_m,
        gamma_M=args.gamma_M,
        gammabar=args.gammabar,
        phibar=args.phibar,
        phi_M=args.phi_M,
    )


def _summary(result) -> str:
    """The terminal table: each constant, its status, the value the status refers to, the sampled value."""
    h, t1, t2, t3, p1 = result.hypotheses, result.theorem1, result.theorem2, result.theorem3, result.prop1
    from reports.document import claim_rows
    from reports.render import lyapunov_lines

    lines = [f"{'constant':<20} {'status':<15} {'value':>12} {'sampled':>12}"]
    for c in SHOWN:
        group = c.record(result)
        value, sampled = getattr(group, c.key), getattr(group, f"{c.key}_sampled", None)
        status = group.value_status(c.key)
        lines.append(f"{c.short:<20} {status:<15} {_num(value):>12} {_num(sampled):>12}")

    data = result.to_dict()
    if data["claims"]:
        lines.append(f"{'claim':<20} {'status':<15} {'bound':>12} {'at a point':>12}  (each its own verdict)")
    for claim, status, bound, there, why in claim_rows(data):
        lines.append(f"{'claim ' + claim:<20} {status:<15} {bound:>12} {there:>12}  {why}")
    lines += lyapunov_lines(data)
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
            if proof.outcome == Outcome.REFUTED:
                lines.append(
                    f"refuted: {proof.statement} fails at {tuple(round(c, 6) for c in proof.point)}"
                    f" ({proof.chart}; value there at most {_num(proof.best)})"
                )
            elif proof.outcome in (Outcome.BUDGET, Outcome.STUCK):
                lines.append(
                    f"{proof.outcome}: {proof.statement}: bound {_num(proof.bound)}, best {_num(proof.best)} "
                    f"(gap {_num(proof.gap)}, {proof.open_leaves} leaves open){_worst(proof.worst)}"
                )
    for group, label in ((t3, "Th3"), (p1, "Prop1"), (t1, "Th1")):
        if group.reason:
            lines.append(f"{label}: {group.reason}")
    for group, label, m, name in ((t3, "Th3", "m", "delta0"), (p1, "Prop1", "m'", "delta0'")):
        if group.flow_margin_certified is not None:
            rho = PlantBounds(**result.input.plant).rho
            lines.append(
                f"{label}: certified rho = {rho:.6g} < {name}: the flow margin {m} at rho is "
                f">= {group.flow_margin_certified:.6g} on the whole sphere; {name} itself is sampled"
            )
    return "\n".join(lines)


def _worst(worst: dict | None) -> str:
    """Where an unfinished proof's bound comes from: its chart, box, bound and worst point (50 digits)."""
    if not worst:
        return ""
    box = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in zip(worst["lo"], worst["hi"]))
    text = f"; its bound {_num(worst['bound'])} comes from the box {box} of chart {worst['chart']}"
    if "point" in worst:
        text += f", where the worst point found, {tuple(round(c, 6) for c in worst['point'])}, has {worst['value']}"
    return text


def _num(value) -> str:
    return "-" if value is None else f"{value:.6g}"


def _run_check(args) -> int:
    from certify.rigorous.stage import RigorOptions
    from certify.sampled.stage import CheckOptions

    from .api import certify_tuning

    options = CheckOptions(
        samples=args.samples,
        seed=args.seed,
        decay_fraction=args.decay_fraction,
        reset_period=args.reset_period,
        A=args.A,
    )
    rigor = None
    if not args.no_rigorous:
        rigor = RigorOptions(
            gap=args.gap,
            seconds=args.time_budget,
            max_boxes=args.max_boxes,
            claims=tuple(args.claim),
            keep_boxes=args.certificate is not None,
            checkpoint=args.checkpoint,
            resume=args.resume,
            progress=True if args.verbose else False if args.quiet else None,
            kernel=args.kernel,
            workers=args.workers,
        )
    check_file(args.json, "--json")
    check_file(args.certificate, "--certificate")
    _check_checkpoint_options(args)
    with _engine(args) as engine:
        try:
            result = certify_tuning(
                args.order,
                args.controller,
                args.gains,
                kP=args.kp,
                kI=args.ki,
                plant=_plant(args),
                options=options,
                rigor=None if rigor is None else replace(rigor, engine=engine),
                lyapunov=args.lyapunov,
                synthesis=_synthesis_options(args) if args.lyapunov_from is None else given_v1(args),
                families=None if args.lyapunov_from is not None else _families(args),
            )
        except EngineLost as exc:
            raise EngineLost(f"{exc}; {_resume_hint(args.checkpoint)}") from None
    print(_summary(result))
    if args.json is not None:
        write_json(args.json, result.to_dict(), "--json")
    if args.certificate is not None:
        write_json(args.certificate, result.certificate, "--certificate")
    if args.checkpoint is not None and not args.checkpoint.exists():
        note = f"`--checkpoint`: nothing written to `{args.checkpoint}`: the rigorous stage did not run"
        print(note, file=sys.stderr)
    return EXIT_OK if result.holds else EXIT_REFUTED


def _engine(args):
    """The engine ``--dask`` names, opened (a context manager that closes it), or ``None`` without the option."""
    if args.dask is None:
        return contextlib.nullcontext()
    from .core.dask_engine import dask_engine

    return dask_engine(args.dask)


def _resume_hint(checkpoint: Path | None) -> str:
    if checkpoint is None:
        return "nothing was saved (with `--checkpoint FILE` a rerun with `--resume FILE` continues the search)"
    return f"the search so far is in `{checkpoint}`: `--resume {checkpoint}` continues it, with or without `--dask`"


def _families(args) -> tuple[str, ...] | None:
    """The families a synthesised ``V1`` is searched in: ``--family``, or each in turn (docs/theory.md §1.4)."""
    if args.lyapunov == "hong":
        return None
    from controllers.synthesised import FAMILIES

    return (args.family,) if args.family is not None else tuple(FAMILIES)


def _synthesis_options(args, lyapunov: str | None = None, progress: bool | None = None):
    """The synthesis options of a synthesised ``V1`` (``lyapunov``, default ``--lyapunov``); ``None`` for Hong's.
    ``progress`` (one line per cutting-plane round): given, else with ``--verbose``, or on a terminal unless
    ``--quiet``."""
    if (lyapunov or args.lyapunov) == "hong":
        return None
    from certify.synthesis.options import SynthesisOptions

    if progress is None:
        progress = args.verbose or (not args.quiet and sys.stderr.isatty())
    given = dict(rounds=args.synthesis_rounds, guided_rounds=args.guided_rounds, regularise=args.regularise)
    given = {name: value for name, value in given.items() if value is not None}
    return SynthesisOptions(
        fresh=args.synthesis_fresh, bound=args.synthesis_bound, seed=args.seed, progress=progress, **given
    )


def _run_paper(args) -> int:
    from .paper import PaperOptions, run_paper

    options = PaperOptions(
        samples=args.samples,
        rigorous_seconds=args.time_budget,
        tuning_seconds=args.tuning_budget,
        order_four_seconds=args.r4_budget,
        horizon=args.horizon,
        h=args.step,
        batch=args.batch,
        progress=True if args.verbose else False if args.quiet else None,
    )
    check_folder(args.out, "report.json", "--out")
    with _engine(args) as engine:
        report = run_paper(args.out, options, quiet=args.quiet, engine=engine)
    if args.quiet:
        print(f"report written to {args.out}/ in {report.wall_time:.0f} s")
        return _paper_exit(report, args.strict)
    print("\n".join(paper_summary(report)))
    print(f"\nreport written to {args.out}/ in {report.wall_time:.0f} s")
    return _paper_exit(report, args.strict)


def paper_summary(report) -> list[str]:
    """The lines ``certify paper`` prints without ``--quiet``: the verdicts, each check's table of constants, the
    tuning (or why none was found) and the paper's statements."""
    from reports.render import summary_rows

    lines = [f"[{finding.status}] {finding.subject}. {finding.text}" for finding in report.verdict]
    for check in report.checks:
        i = check["input"]
        lines += [f"\n{i['controller']}, r = {i['order']}, l = {tuple(i['gains'])}"]
        lines += [f"{'constant':<28} {'status':<15} {'value':>12} {'sampled':>12}"]
        lines += [f"{n:<28} {s:<15} {v:>12} {sampled:>12}" for n, s, v, sampled, _ in summary_rows(check)]
    t = report.tuning
    if t.get("found"):
        lines += [f"\nadmissible tuning: {t['message']}: l = {t['gains']}, kP = {t['kP']}, kI = {t['kI']}"]
    else:
        lines += [f"\nadmissible tuning: none found ({t['message']})"]
    return lines + [f"[{s.verdict}] {s.text}" for s in report.statements]


def _paper_exit(report, strict: bool) -> int:
    """0 once the report is written: its verdicts are its content. With ``strict``, 2 when a statement
    is refuted or uncertified (``confirmed``, ``corrected`` and ``not tested`` pass)."""
    failed = {s.verdict for s in report.statements} & {Verdict.REFUTED, Verdict.UNCERTIFIED}
    return EXIT_REFUTED if strict and failed else EXIT_OK


def _run_tune(args) -> int:
    from .tuning import TuningOptions, admissible_tuning, tuning_record

    families = ("hong", "synthesised") if args.families == "both" else (args.families,)
    options = TuningOptions(
        objective=args.objective,
        initial_state=None if args.z0 is None else tuple(args.z0),
        seconds=args.time_budget,
        start=None if args.start is None else tuple(args.start),
        max_gain=args.max_gain,
        kI_max=args.kI_max,
        spread=args.spread,
        samples=args.samples,
        final_samples=args.final_samples,
        seed=args.seed,
        generations=args.generations,
        population=args.population,
        families=families,
        rigorous=not args.no_rigorous,
        rigorous_seconds=args.proof_seconds,
        proofs=args.proofs,
        workers=args.workers,
        synthesis=_synthesis_options(args, "synthesised", progress=args.verbose),  # the synthesised candidates' V
        progress=not args.quiet,
        proof_progress=True if args.verbose else None,
    )
    check_file(args.json, "--json")
    if args.out is not None:
        check_folder(args.out, "report.json", "--out")
    with _engine(args) as engine:
        tuning = admissible_tuning(args.order, args.controller, _plant(args), replace(options, engine=engine))
    for theorem, why in tuning.stronger:
        print(f"[not reached] {theorem}: {why}")
    record = tuning_record(tuning)
    if args.confirm and tuning.found:
        record = replace(record, confirmation=_confirm(tuning, args))
    if args.json is not None:
        write_json(args.json, record.to_dict(), "--json")
    if args.out is not None:
        _tuning_report(record.fields(), args.out)
    if not tuning.found:
        print(f"no admissible tuning found: {tuning.message} ({tuning.seconds:.0f} s)")
        return EXIT_REFUTED
    c = tuning.certified
    print(
        f"{tuning.message}: l = {tuple(c.gains)}, kP = {c.kP:g}, kI = {c.kI:g}, lambda0 = {_num(c.lambda0)} "
        f"(sampled {_num(c.lambda0_sampled)}), settling bound {_num(c.settling_time_bound)} s, "
        f"|u| <= {_num(c.control_bound)}; {tuning.seconds:.0f} s"
    )
    print(_summary(tuning.certificate))
    return EXIT_OK if c.status == "certified" else EXIT_REFUTED


def _tuning_report(data: dict, out) -> None:
    from reports.tuning_report import write_tuning_report

    from .figure_data import pareto_figure

    figures = [f for f in (pareto_figure(data),) if f is not None]
    print(f"report written to {write_tuning_report(data, figures, out)}/")


def _confirm(tuning, args) -> dict:
    """Simulate the tuning's loop on the actual perturbed plant (docs/theory.md §8) and print the outcome."""
    from certify.simulation.tuned import confirm_tuning

    from .cli_confirm import confirmation_line

    c = tuning.certified
    z0 = None if args.z0 is None else tuple(args.z0)
    kw = dict(initial_state=z0, seed=args.seed, workers=args.workers, progress=not args.quiet)
    out = confirm_tuning(c.result, c.theorem, c.lambda0, tuning.plant, **kw)
    print(confirmation_line(out))
    return out


def _run_confirm(args) -> int:
    from .cli_confirm import run_confirm

    return run_confirm(args)


def _run_simulate(args) -> int:
    plant = _plant(args)
    check_file(args.json, "--json")
    if args.out is not None:
        check_folder(args.out, "summary.json", "--out")
    cert = {}
    if args.certificate:
        from certify.pipeline import check_tuning
        from certify.sampled.stage import CheckOptions

        res = check_tuning(
            args.order,
            args.controller,
            args.gains,
            kP=args.kp,
            kI=args.ki,
            plant=plant,
            options=CheckOptions(samples=20_000),
        )
        if res.theorem1.A is None:
            raise UsageError("`--certificate`: Theorem 1 does not apply to this tuning (H1 refuted on samples)")
        cert = dict(A=res.theorem1.A, d_prime=res.theorem2.decay)
    with _engine(args) as engine:
        runs = _simulate(args, cert, engine)
        where = dict(engine="local", workers=1) if engine is None else engine.describe()
    for run in runs:
        print(
            f"{run['scenario']:<9} {run.get('loop', ''):<9} converged={run['converged']} "
            f"settling_time={_num(run['settling_time'])} bound={_num(run['settling_time_bound'])} "
            f"envelope_ok={run['envelope_ok']}"
        )
    if args.out is not None:
        write_folder(args.out, "summary.json", lambda stage: _paper_data(stage, args), "--out")
    if args.json is not None:
        write_json(args.json, SimulationOutput(engine=where, runs=tuple(runs)).to_dict(), "--json")
    return EXIT_OK if all(run["converged"] for run in runs) else EXIT_REFUTED


def _simulate(args, cert: dict, engine) -> list[dict]:
    from certify.simulation.runs import simulate_to_json

    return simulate_to_json(
        args.scenario,
        controller=args.controller,
        r=args.order,
        gains=args.gains,
        kP=args.kp,
        kI=args.ki,
        time_scale=args.time_scale,
        h=args.step,
        horizon=args.horizon,
        z0=args.z0,
        batch=args.batch,
        seed=args.seed,
        tol=args.tolerance,
        progress=not args.quiet,
        engine=engine,
        **cert,
    )


def _run_system(args) -> int:
    from .cli_system import run_system

    return run_system(args)


def _run_recheck(args) -> int:
    from .cli_recheck import run_recheck

    return run_recheck(args)


def _check_checkpoint_options(args) -> None:
    """``--checkpoint`` may replace only a checkpoint of this tool; ``--resume`` must name one."""
    from certify.rigorous.checkpoint import is_checkpoint
    from reports.output import OutputError

    if args.checkpoint is not None:
        path = args.checkpoint
        parent = path.resolve().parent
        if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f"`--checkpoint`: the folder `{parent}` does not exist or is not writable")
        if path.is_dir() or (path.exists() and not is_checkpoint(path)):
            raise OutputError(f"`--checkpoint`: `{path}` exists and is not a checkpoint written by hostcert")
    if args.resume is not None and not is_checkpoint(args.resume):
        raise OutputError(f"`--resume`: `{args.resume}` is not a checkpoint written by hostcert")


def _paper_data(stage: Path, args) -> list[str]:
    """The paper's runs (data and figures) in ``stage``, and their manifest ``summary.json``."""
    from certify.simulation.runs import write_paper_data
    from reports.output import stamp
    from reports.paper_figures import plot_directory

    runs = write_paper_data(stage, horizon=args.horizon, h=args.step, progress=not args.quiet)
    names = sorted(p.name for p in stage.glob("*.npz")) + [p.name for p in plot_directory(stage)] + ["summary.json"]
    (stage / "summary.json").write_text(
        json.dumps(stamp(PaperRuns(files=tuple(names), runs=tuple(runs)).to_dict()), indent=2)
    )
    return names


def _error(message: str) -> int:
    print(f"certify: error: {' '.join(message.split())}", file=sys.stderr)
    return EXIT_ERROR


def main(argv=None) -> int:
    """Run ``certify`` with ``argv`` (default ``sys.argv[1:]``) and return its exit code: 1 for bad input
    (one line on stderr naming the option or file, nothing written) or an internal error, else the
    command's own 0 or 2 (see each command's ``--help``). Never a traceback."""
    from certify.core.workers import Stopped, exit_on_signals

    exit_on_signals()  # SIGTERM, SIGHUP: stop the workers and clean up, as for Ctrl-C
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if not set(COMMANDS) & set(argv) and not {"-h", "--help", "--version"} & set(argv):
            argv = ["paper", *argv]  # `certify [options]` is `certify paper [options]`
        try:
            args = parser.parse_args(prepare(parser, argv))
        except SystemExit as exc:  # --help, --version
            return exc.code if isinstance(exc.code, int) else EXIT_OK
        check_arguments(args)
        run = dict(check=_run_check, recheck=_run_recheck, tune=_run_tune, simulate=_run_simulate, paper=_run_paper)
        run.update(confirm=_run_confirm, system=_run_system)
        return run[args.command](args)
    except (UsageError, InvalidParameterError, EngineError) as exc:
        return _error(str(exc))
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except Stopped as exc:
        _error(f"stopped by {exc.signal}: unfinished outputs were not written (a --checkpoint keeps the proofs')")
        return exc.code
    except Exception as exc:  # a defect of the tool: still one line
        return _error(f"internal error: {type(exc).__name__}: {exc}")


if __name__ == "__main__":
    sys.exit(main())
