"""``certify recheck FILE``: the file refused by name unless it is a certificate, then re-checked
(docs/theory.md §6.9)."""

from __future__ import annotations

import json
from pathlib import Path

from .cli_parser import UsageError

__all__ = ["run_recheck"]

# The other outputs of this tool, by their `kind` (certify/core/formats.py).
_OUTPUTS = {
    "report": "a report (`report.json` of `certify paper`)",
    "check": "a check's result (`check --json`)",
    "tuning": "a tuning (`tune --json`)",
    "tuning report": "a tuning's report (`report.json` of `tune --out`)",
    "simulation": "a simulation summary (`simulate --json`)",
    "paper runs": "the paper's runs (`summary.json` of `simulate --out`)",
    "confirmation": "a confirmation (`confirm --json`)",
    "system result": "a system's result (`system --json`)",
    "system report": "a system's report (`report.json` of `system --out`)",
}
# The same outputs in the formats before their `kind`, by a top-level field each has and a certificate has not.
_NOT_CERTIFICATES = (
    ({"checks", "statements"}, "a report (`report.json` of `certify paper`)"),
    ({"hypotheses", "theorem1"}, "a check's result (`check --json`)"),
    ({"found", "theorem"}, "a tuning (`tune --json` or its report's `report.json`)"),
    ({"runs"}, "a simulation summary (`simulate --json`)"),
)


def _check_certificate_file(path: Path) -> None:
    """Refuse, naming the file and what it is, a certificate that is missing, a folder, unreadable, a checkpoint,
    not JSON, another output of this tool, or not an object with ``format`` and ``claims`` (bad input); one that
    reads is re-checked, and may be rejected (an unknown or older ``format`` first)."""
    from certify.rigorous.checkpoint import is_checkpoint

    what = f"certificate `{path}`"
    if not path.exists():
        raise UsageError(f"{what} does not exist")
    if path.is_dir():
        raise UsageError(f"{what} is a folder, not a file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise UsageError(f"{what} cannot be read: {exc.strerror}") from None
    if is_checkpoint(path):
        raise UsageError(f"{what} is a checkpoint (`--checkpoint`), not a certificate: `--resume` it instead")
    try:
        data = json.loads(raw)
    except ValueError as exc:  # not UTF-8, or not JSON
        raise UsageError(f"{what} is not JSON: {exc}") from None
    if isinstance(data, dict) and data.get("kind") in _OUTPUTS:
        raise UsageError(
            f"{what} is {_OUTPUTS[data['kind']]}, not a certificate (`check --certificate FILE` writes one)"
        )
    for fields, kind in _NOT_CERTIFICATES:
        if isinstance(data, dict) and fields <= set(data):
            raise UsageError(f"{what} is {kind}, not a certificate (`check --certificate FILE` writes one)")
    if not isinstance(data, dict) or not {"format", "claims"} <= set(data):
        kind = "an object" if isinstance(data, dict) else f"a JSON {type(data).__name__}"
        raise UsageError(f"{what} is not a certificate: {kind} without `format` and `claims`")


def run_recheck(args) -> int:
    """Re-check the certificate file of ``args``; 0 when confirmed, 2 when rejected (bad input raises)."""
    from certify.rigorous.certificate import recheck

    _check_certificate_file(args.certificate)
    data = json.loads(args.certificate.read_bytes())
    if isinstance(data, dict) and data.get("kind") == "system":  # a user's system (docs/systems.md)
        from certify.systems import recheck_system

        outcome = recheck_system(data, kernel=args.kernel)
    else:
        outcome = recheck(args.certificate, kernel=args.kernel)
    print(
        f"{'confirmed' if outcome.confirmed else 'rejected'}: {outcome.message} "
        f"({outcome.claims} claims, {outcome.boxes} boxes re-evaluated)"
    )
    return 0 if outcome.confirmed else 2
