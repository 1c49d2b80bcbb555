"""``certify system FILE``: a user's homogeneous loop checked, its ``V`` synthesised if asked, ``V > 0`` and the
decay inequality proved on the whole sphere or refuted at a point (docs/systems.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from certify.synthesis.options import REGULARISE

from .cli_arguments import COUNT, NONNEGATIVE_COUNT, OPEN_UNIT, POSITIVE, SAMPLES, SEED
from .cli_options import number_option, subcommand

__all__ = ["add_system", "run_system", "system_summary"]


def add_system(sub, common) -> None:
    """The parser of ``certify system``."""
    p = subcommand(sub, "system", common, "certify a user's homogeneous sliding-mode loop (docs/systems.md)")
    p.add_argument("file", type=Path, help="the system: a Python module defining SYSTEM, or a TOML file")
    p.add_argument("--system", metavar="NAME", help="the system of a Python file to run (default: SYSTEM)")
    number_option(p, "--samples", SAMPLES, default=20_000, text="sampled points per statement", metavar="N")
    seed = "seed of the checks, the samples and the synthesis"
    number_option(p, "--seed", SEED, None, text=seed, metavar="N", shown="default: the system's synthesis.seed, or 0")
    p.add_argument("--json", type=Path, metavar="FILE", help="write the result as JSON to this file")
    p.add_argument("--out", type=Path, metavar="DIR", help="write the report folder (report.json, .md, .html)")
    rig = p.add_argument_group("rigorous stage (interval branch-and-bound over the whole sphere)")
    rig.add_argument("--no-rigorous", action="store_true", help="stop after sampling (every value stays 'sampled')")
    number_option(rig, "--gap", OPEN_UNIT, default=0.01, text="relative gap of each certified bound")
    number_option(rig, "--time-budget", POSITIVE, 300.0, text="seconds per statement", metavar="SECONDS")
    number_option(rig, "--max-boxes", COUNT, 5_000_000, text="boxes per statement", metavar="N")
    number_option(rig, "--workers", COUNT, 1, text="processes evaluating the boxes", metavar="N")
    claim = "prove Vdot <= -C V^(1 + degree/m) for this C"
    number_option(rig, "--claim-c", POSITIVE, None, text=claim, metavar="C", shown="default: c > 0")
    rig.add_argument("--certificate", type=Path, metavar="FILE", help="write the proof (claims and boxes) to this file")
    rig.add_argument(
        "--kernel",
        choices=("compiled", "numpy"),
        default="compiled",
        help="who evaluates the interval enclosures: the compiled kernels (default) or the numpy reference",
    )
    syn = p.add_argument_group("synthesis of V from the system's basis (docs/theory.md §10.5)")
    carried = "default: the system's synthesis.{}, or {}"
    text = "fresh points a V must satisfy"
    number_option(syn, "--fresh", SAMPLES, None, text=text, metavar="N", shown=carried.format("fresh", 200_000))
    text = "cutting-plane rounds at most"
    number_option(syn, "--rounds", COUNT, None, text=text, metavar="N", shown=carried.format("rounds", 20))
    text = "re-syntheses with the prover's points as LP rows, while a statement is refuted or not proved"
    shown = carried.format("guided_rounds", 0)
    number_option(syn, "--guided-rounds", NONNEGATIVE_COUNT, None, text=text, metavar="N", shown=shown)
    syn.add_argument(
        "--regularise",
        choices=REGULARISE,
        default=None,
        help="the V kept at 0.75 of the best decay rate: least |theta|_1 (sparse) or the widest least value per "
        f"unit of |theta|_1 (margin; docs/theory.md §10.5); {carried.format('regularise', 'sparse')}",
    )


def _number(x) -> str:
    return "-" if x is None else f"{x:.6g}"


def _guided_lines(rounds: list) -> list[str]:
    """A line per guided round (docs/theory.md §10.5): the cuts and rows, the synthesis, each statement."""
    lines = []
    for r in rounds:
        syn, cut = r["synthesis"], ""
        if r["round"]:
            kinds = ", ".join(f"{c['what']} of {'V > 0' if c['kind'] == 'V' else 'the decay'}" for c in r["cuts"])
            cut = f"cuts at the {kinds}: {r['rows']['flow']} flow rows, {r['rows']['positivity']} positivity rows; "
        proved = "; ".join(
            f"{'min V' if s['kind'] == 'V' else 'c'} {s['status']} (bound {_number(s['lower'])}, "
            f"sampled {_number(s['sampled'])})"
            for s in r["statements"]
        )
        same = " (V unchanged, not proved again)" if syn["unchanged"] else ""
        lines.append(f"guided round {r['round']}: {cut}synthesis {syn['status']}{same}; {proved or 'nothing proved'}")
    return lines


def system_summary(result) -> str:
    """The table ``certify system`` prints: each statement with its status, certified and sampled values."""
    lines = [f"system: {result.system.name}"]
    if result.system.lyapunov is not None:
        from certify.systems.text import readable

        lines.append(f"V = {readable(result.system.lyapunov)}")
    lines += _guided_lines(result.guided or [])
    if result.synthesis is not None:
        lines.append(f"synthesis: {result.synthesis.status}: {result.synthesis.message}")
    if result.positivity is None:
        lines.append("no statement was proved: the basis gave no V to prove")
    else:
        lines.append(f"{'statement':<24} {'status':<12} {'certified':>12} {'best point':>12} {'sampled':>12}")
    for s in (result.positivity, result.decay):
        if s is None:
            continue
        name = "min V" if s.kind == "V" else "c"
        lines.append(
            f"{s.text + ': ' + name:<24} {s.status:<12} {_number(s.lower):>12} {_number(s.best):>12} "
            f"{_number(s.sampled['value']):>12}"
        )
        where = s.point if s.status == "refuted" else (s.worst or {}).get("at")
        if where is not None and s.status != "certified":
            at = ", ".join(f"{k} = {v!r}" for k, v in {**where["state"], **where["perturbations"]}.items())
            what = "fails" if s.status == "refuted" else "is worst"
            lines.append(f"  {what} at {at} ({where['chart']}): f = {where['value']} (50 digits)")
    lines += [f"limit: {f.sentence()}" for f in result.findings]
    return "\n".join(lines)


def run_system(args: argparse.Namespace) -> int:
    """Run ``certify system``; 0 when ``V > 0`` and the decay are certified (sampled with ``--no-rigorous``)."""
    from certify.systems import ProofOptions, certify_system, load_system
    from reports.output import check_file, check_folder, write_json

    for option in ("json", "certificate"):
        check_file(getattr(args, option), f"--{option}")
    if args.out is not None:
        check_folder(args.out, "report.json", "--out")
    if args.no_rigorous and (args.certificate or args.claim_c is not None):
        from controllers.validation import InvalidParameterError

        raise InvalidParameterError("`--certificate` and `--claim-c` need the rigorous stage (drop `--no-rigorous`)")
    system = load_system(args.file, args.system)
    options = ProofOptions(
        gap=args.gap,
        max_boxes=args.max_boxes,
        seconds=args.time_budget,
        kernel=args.kernel,
        workers=args.workers,
        keep=args.certificate is not None,
        progress=not args.quiet,
        samples=args.samples,
        seed=args.seed,
        rigorous=not args.no_rigorous,
    )
    given = dict(fresh=args.fresh, rounds=args.rounds, guided_rounds=args.guided_rounds, regularise=args.regularise)
    settings = {k: v for k, v in given.items() if v is not None}
    result = certify_system(system, options, claim_c=args.claim_c, synthesis_options=settings)
    print(system_summary(result))
    if args.json is not None:
        write_json(args.json, result.to_dict(), "--json")
    if args.certificate is not None:
        if result.certificate is None:
            print("certify: no certificate written: nothing was certified", flush=True)
        else:
            write_json(args.certificate, result.certificate, "--certificate")
    if args.out is not None:
        from reports.system_report import write_system_report

        print(f"report written to {write_system_report(result.to_dict(), args.out)}/")
    statements = (result.positivity, result.decay)
    ok = result.certified or (args.no_rigorous and all(s is not None and s.status == "sampled" for s in statements))
    return 0 if ok else 2
