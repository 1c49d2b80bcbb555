"""The conditions between command-line options, checked once they are parsed (counts of gains, bracketed
bounds, exclusive options)."""

from __future__ import annotations

from controllers.plants import PAPER_EXAMPLE, PAPER_PLANT

from .cli_parser import UsageError

__all__ = ["check_arguments"]


def _count(option: str, values, r: int, symbol: str) -> None:
    if values is not None and len(values) != r:
        raise UsageError(f"`{option}` must have --order = {r} entries {symbol}_1,...,{symbol}_{r}, got {len(values)}")


def _check_plant(args) -> None:
    if args.gamma_m > args.gamma_M:
        raise UsageError(f"`--gamma-min` must not exceed `--gamma-max`, got {args.gamma_m:g} > {args.gamma_M:g}")


def _check_simulate(args) -> None:
    options = {"--gamma-min": "gamma_m", "--gamma-max": "gamma_M", "--gamma-dot-max": "gammabar"}
    options |= {"--phi-dot-max": "phibar", "--phi-max": "phi_M"}
    for option, field in options.items():
        value = getattr(PAPER_PLANT, field)
        if getattr(args, field) != value:
            raise UsageError(
                f"`{option}` must be the paper's {value:g} for `simulate`: it runs the paper's "
                "perturbations phi = sin t, gamma = 3 + sin(t/2)/2"
            )
    if args.gains is None:
        if args.order != 4:
            raise UsageError("`--gains` is required when `--order` is not 4 (the default is the paper's r = 4 tuning)")
        args.gains = list(PAPER_EXAMPLE.gains)
    _count("--gains", args.gains, args.order, "l")
    if args.z0 is None and args.order != 4:
        raise UsageError("`--z0` is required when `--order` is not 4 (the paper's initial state is for r = 4)")
    _count("--z0", args.z0, args.order, "z")
    if args.out is not None and args.scenario != "paper":
        raise UsageError("`--out` writes the paper's runs: it needs `--scenario paper`")
    if args.dask is not None and args.batch == 0:
        raise UsageError("`--dask` runs the Monte-Carlo starts: it needs `--batch N` with N >= 1")


def _check_synthesis_rounds(args, synthesises: bool) -> None:
    """``--synthesis-rounds``, ``--guided-rounds`` and ``--regularise`` steer a synthesis; the guided rounds feed
    on the rigorous stage's findings."""
    named = {
        "--synthesis-rounds": args.synthesis_rounds,
        "--guided-rounds": args.guided_rounds,
        "--regularise": args.regularise,
    }
    given = [option for option, value in named.items() if value is not None]
    if given and not synthesises:
        what = (
            "`--lyapunov synthesised` and no `--lyapunov-from`"
            if args.command == "check"
            else "a synthesised V1 (`--families synthesised` or `both`)"
        )
        raise UsageError(f"`{given[0]}` steers the synthesis of a V1: it needs {what}")
    if args.guided_rounds and args.no_rigorous:
        raise UsageError(
            "`--guided-rounds` feeds the rigorous stage's findings back to the synthesis: it needs the rigorous "
            "stage (drop `--no-rigorous`)"
        )


def check_arguments(args) -> None:
    """The conditions between options (counts of gains, bracketed bounds, exclusive options), in place:
    fills ``simulate``'s default gains."""
    if getattr(args, "quiet", False) and getattr(args, "verbose", False):
        raise UsageError("`--quiet` and `--verbose` exclude each other")
    if args.command in ("check", "tune"):
        _check_plant(args)
    if args.command == "check":
        _count("--gains", args.gains, args.order, "l")
        if args.lyapunov_from is not None and args.lyapunov != "synthesised":
            raise UsageError("`--lyapunov-from` gives a synthesised V1: it needs `--lyapunov synthesised`")
        if args.family is not None and (args.lyapunov != "synthesised" or args.lyapunov_from is not None):
            raise UsageError(
                "`--family` chooses the family a V1 is synthesised in: it needs `--lyapunov synthesised`"
                " and no `--lyapunov-from`"
            )
        if args.workers is not None and (args.no_rigorous or args.dask):
            raise UsageError(
                "`--workers` counts the local processes of the rigorous stage: it needs the rigorous stage and "
                "no `--dask` (a cluster has its own workers)"
            )
        _check_synthesis_rounds(args, args.lyapunov == "synthesised" and args.lyapunov_from is None)
        names = [name for name, _ in args.claim]
        if len(set(names)) < len(names):
            raise UsageError(f"`--claim` names each constant once, got {', '.join(names)}")
        if args.no_rigorous and (args.claim or args.certificate or args.checkpoint or args.resume or args.dask):
            raise UsageError(
                "`--claim`, `--certificate`, `--checkpoint`, `--resume` and `--dask` need the rigorous stage "
                "(drop `--no-rigorous`)"
            )
    elif args.command == "tune":
        _count("--start", args.start, args.order, "l")
        if args.objective != "lambda0" and args.z0 is None:
            raise UsageError(f"`--z0` is required by `--objective {args.objective}`")
        _count("--z0", args.z0, args.order, "z")
        lowest = max(args.start or [1.0])
        if args.max_gain < lowest:
            raise UsageError(f"`--max-gain` must be at least every gain of `--start` ({lowest:g}), got {args.max_gain}")
        _check_synthesis_rounds(args, args.families != "hong")
        if args.no_rigorous and args.dask:
            raise UsageError("`--dask` runs the final rigorous check: it needs it (drop `--no-rigorous`)")
    elif args.command == "simulate":
        _check_simulate(args)
