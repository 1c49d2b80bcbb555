"""``certify check --lyapunov-from FILE``: a synthesised ``V1`` given, not synthesised (a pinned ``V1``, whose
certificate then reproduces whatever the synthesis returns later; docs/theory.md §1.3, §6.9)."""

from __future__ import annotations

import json
from pathlib import Path

from certify.synthesis.cutting_planes import Synthesis, given_status
from controllers import make_controller
from controllers.synthesised import Synthesised
from controllers.validation import InvalidParameterError

from .cli_parser import UsageError

__all__ = ["given_v1"]


def given_v1(args) -> Synthesis:
    """The synthesised ``V1`` of ``--lyapunov-from FILE`` as a found synthesis (no LP runs; ``not_converged`` for the
    candidate of a synthesis that did not converge, :func:`~certify.synthesis.cutting_planes.given_status`), every
    term checked."""
    path, option = args.lyapunov_from, "`--lyapunov-from`"
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise UsageError(f"{option}: `{path}` is not a readable JSON file ({exc})") from None
    spec = data.get("synthesis") if isinstance(data, dict) and "basis" not in data else data
    if not isinstance(spec, dict) or "basis" not in spec:
        raise UsageError(f"{option}: `{path}` holds no synthesised V1 (`basis` and `theta`)")
    given = data.get("input", {}) if isinstance(data, dict) else {}
    for key, here in (("controller", args.controller), ("order", args.order), ("gains", list(args.gains))):
        if key in given and given[key] != here:
            raise UsageError(f"{option}: `{path}`'s V1 is for {key} {given[key]}, not {here}")
    base = make_controller(args.controller, args.order, args.gains)
    try:
        lyapunov = Synthesised.from_spec(base, spec)
    except InvalidParameterError as exc:
        raise UsageError(f"{option}: `{path}`: {exc}") from None
    n, status = len(lyapunov.basis), given_status(spec)
    candidate = "; a not-converged synthesis's candidate" if status == "not_converged" else ""
    message = f"V1 given by --lyapunov-from {path} (not synthesised here{candidate})"
    return Synthesis(
        status,
        lyapunov,
        eta=None,
        rounds=0,
        constraints=0,
        coefficients=n,
        message=message,
        family=lyapunov.family,
    )
