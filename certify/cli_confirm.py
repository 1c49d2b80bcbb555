"""``certify confirm FILE``: simulate a saved tuning on the actual perturbed plant (docs/theory.md §8).

A tuning takes minutes to hours to prove (r = 4: half an hour per candidate); its confirmation by simulation
can then run later, elsewhere, or with more trajectories, from what ``certify tune --json`` (or the
``report.json`` of ``certify tune --out``) saved: the gains, the synthesised ``V1``'s coefficients, ``A``,
``d'`` and ``lambda0``. A ``certify check --json`` file is accepted too, for one of its theorems. The files are
told apart by their ``kind`` (certify/core/formats.py) and read back typed (``from_dict``).
"""

from __future__ import annotations

import json
from pathlib import Path

from certify.core.outputs import ConfirmationOutput
from certify.core.records import RecordError
from certify.core.results import CheckResult, Status
from certify.simulation.tuned import TunedLoop, confirm_loop
from certify.tuning.record import TuningRecord
from controllers import make_controller
from controllers.host import HostGains
from controllers.plants import PlantBounds
from controllers.validation import InvalidParameterError
from reports.output import GENERATOR, check_file, write_json
from reports.tuning_report import TuningReportFile

__all__ = ["confirmation_line", "saved_loop", "run_confirm"]

_STRONGEST_FIRST = ("prop1", "theorem3", "theorem2")


def _number(value) -> str:
    return "-" if value is None else f"{value:.6g}"


def confirmation_line(out: dict) -> str:
    """One line: what the confirmation simulated and found."""
    p = out["plant"]
    if p["gamma_m"] < p["gamma_M"]:
        plant = "gamma and phi at their bounds"
    else:
        plant = f"gamma = {p['gamma_m']:g} constant, Theorem 2's plant; phi at its bounds"
    return (
        f"simulated on the perturbed plant ({plant}): {out['converged_count']}/"
        f"{out['trajectories']} trajectories converged, "
        f"inside the envelope: {'yes' if out['envelope_ok'] else 'no'}, settled before the bound: "
        f"{_settled(out)}, max |u| = {_number(out['max_abs_u'])} (simulated up to "
        f"{_number(out['horizon'])} s, {_step(out)}){_cut(out)}"
    )


def _step(out: dict) -> str:
    """The step in words: fixed, or scaled with its finest value and the most steps a trajectory took."""
    step = out.get("step") or {}
    if step.get("kind") != "scaled":
        return f"step {_number(out['h'])} s"
    return f"homogeneity-scaled step, finest {_number(out['h'])} s, at most {step['steps']} steps"


def _settled(out: dict) -> str:
    if out["settling_ok"]:
        return "yes"
    broken = out.get("settling_broken")
    if broken is None:  # a confirmation of an earlier version
        return "no"
    return f"no ({broken} broke their bounds)" if broken else "not seen"


def _cut(out: dict) -> str:
    n = out.get("cut_by_horizon", 0)
    if not n:
        return ""
    return (
        f"; {n} of them had not settled when the simulation stopped at {_number(out['horizon'])} s, before their "
        "bounds (counted as not converged; a longer --horizon tells)"
    )


def _read(path: Path) -> CheckResult | TuningRecord:
    """The saved check or tuning in ``path``, told apart by its ``kind`` (certify/core/formats.py) and read back
    typed; a file of any other kind or format is refused by name."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InvalidParameterError(f"`{path}`: not a readable JSON file ({exc})") from None
    if not isinstance(data, dict) or not str(data.get("generator", "")).startswith(GENERATOR):
        raise InvalidParameterError(f"`{path}`: not a file written by {GENERATOR}")
    kind = data.get("kind")
    try:
        if kind == "check":
            return CheckResult.from_dict(data)
        if kind == "tuning":
            return TuningRecord.from_dict(data)
        if kind == "tuning report":
            return TuningRecord.from_fields(TuningReportFile.from_dict(data).tuning)
    except RecordError as exc:
        raise InvalidParameterError(f"`{path}`: {exc}") from None
    what = "no `kind` (written by an earlier version?)" if kind is None else f"a file of kind {kind!r}"
    raise InvalidParameterError(
        f"`{path}`: {what}, neither a tuning (`certify tune --json` or `--out`) nor a check (`certify check --json`)"
    )


def _pick(saved: CheckResult | TuningRecord, path: Path, theorem: str | None) -> tuple:
    """``(the check, the theorem, its lambda0, lambda0's status)`` of a saved tuning or check."""
    if isinstance(saved, TuningRecord):
        if saved.loop is None:
            raise InvalidParameterError(f"`{path}`: holds no tuning ({saved.message or 'none found'})")
        if theorem is not None and theorem != saved.theorem:
            raise InvalidParameterError(f"`--theorem`: the tuning in `{path}` is for {saved.theorem}, not {theorem}")
        return saved.loop.certificate, saved.theorem, saved.loop.lambda0, saved.loop.status
    with_scale = [t for t in _STRONGEST_FIRST if getattr(saved, t).lambda0 is not None]
    certified = [t for t in with_scale if getattr(saved, t).status is Status.CERTIFIED]
    theorem = theorem or next(iter(certified or with_scale), None)
    if theorem is None or getattr(saved, theorem).lambda0 is None:
        raise InvalidParameterError(f"`{path}`: no theorem of this check has a lambda0 to simulate at")
    group = getattr(saved, theorem)
    return saved, theorem, group.lambda0, group.status


def saved_loop(path: Path, theorem: str | None = None) -> tuple[TunedLoop, PlantBounds, str]:
    """The loop a saved tuning (or check) certifies, its plant, and what was read (for the user)."""
    check, theorem, time_scale, status = _pick(_read(path), path, theorem)
    try:
        inp = check.input
        controller = make_controller(inp.controller, inp.order, inp.gains)
        if inp.lyapunov == "synthesised":
            from controllers.synthesised import Synthesised

            controller = Synthesised.from_spec(controller, check.synthesis)
        gains = HostGains(inp.kP, inp.kI)
        A, d_prime = check.theorem1.A, getattr(check, theorem).decay
        plant = PlantBounds(**inp.plant)
    except (KeyError, TypeError) as exc:
        raise InvalidParameterError(f"`{path}`: incomplete ({type(exc).__name__}: {exc})") from None
    if A is None or d_prime is None:
        raise InvalidParameterError(f"`{path}`: {theorem} has no certificate (A, d') to simulate against")
    loop = TunedLoop(theorem, controller, gains, A=float(A), d_prime=float(d_prime), time_scale=float(time_scale))
    text = (
        f"{theorem}'s loop, {inp.controller} r = {inp.order}, l = {inp.gains}, kP = {inp.kP:g}, "
        f"kI = {inp.kI:g}, {inp.lyapunov} V1, A = {A:.6g}, d' = {d_prime:.6g}, "
        f"lambda = {time_scale:.6g} ({status})"
    )
    return loop, plant, text


def run_confirm(args) -> int:
    """The ``confirm`` command: 0 when every trajectory converged inside the envelope and before its bound."""
    check_file(args.json, "--json")
    loop, plant, text = saved_loop(args.tuning, args.theorem)
    if args.z0 is not None and len(args.z0) != loop.controller.r:
        raise InvalidParameterError(f"`--z0` must have r = {loop.controller.r} numbers, got {len(args.z0)}")
    if not args.quiet:
        print(f"confirming {text}")
    out = confirm_loop(
        loop,
        plant,
        initial_state=None if args.z0 is None else tuple(args.z0),
        per_radius=args.per_radius,
        radii=tuple(args.radii),
        phases=args.phases,
        horizon=args.horizon,
        h=args.step,
        seed=args.seed,
        workers=args.workers,
        progress=not args.quiet,
    )
    print(confirmation_line(out))
    if args.json is not None:
        write_json(args.json, ConfirmationOutput(source=str(args.tuning), confirmation=out).to_dict(), "--json")
    return 0 if out["converged"] and out["envelope_ok"] and out["settling_ok"] else 2
