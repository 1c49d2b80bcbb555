"""Re-checkable certificates: the proved claims with their final boxes, and an independent re-check.

The file holds, for each claim, the parameters of its formulas (controller,
gains, ``A``, decay, coefficients) and, per chart, the leaves of the
bisection tree (``lo``, ``hi``; JSON floats round-trip exactly). ``recheck``
does not search: it replays the deterministic bisection rule (widest side, at
the midpoint) from each chart's box, so the leaves must tile the chart
exactly, and re-evaluates every leaf's enclosure. Any other box, a missing
leaf, or an enclosure that is not certain rejects the certificate.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from controllers import make_controller
from controllers.host import HostGains

from .branch_and_bound import _certain
from .claims import FlowClaim, HypothesisClaim, XiGainClaim
from .interval import Interval

__all__ = ["CERTIFICATE_FORMAT", "certificate_data", "RecheckResult", "recheck"]

CERTIFICATE_FORMAT = 1


def _claim_data(claim) -> dict:
    ctrl = claim.controller
    data = dict(controller=ctrl.name, order=ctrl.r, gains=list(ctrl.gains))
    if isinstance(claim, HypothesisClaim):
        return dict(data, type="hypothesis", hypothesis=claim.hypothesis, value=claim.value)
    return dict(data, type="xi_gain" if isinstance(claim, XiGainClaim) else "flow", kP=claim.gains.kP,
                kI=claim.gains.kI, A=claim.A, decay=claim.decay, label=claim.label,
                coefficients=list(claim.coefficients))


def _claim_from(data: dict):
    ctrl = make_controller(data["controller"], data["order"], data["gains"])
    if data["type"] == "hypothesis":
        return HypothesisClaim(ctrl, data["hypothesis"], data["value"])
    gains = HostGains(data["kP"], data["kI"])
    if data["type"] == "xi_gain":
        return XiGainClaim(ctrl, gains, data["A"], data["decay"])
    return FlowClaim(ctrl, gains, data["A"], data["decay"], data["label"], tuple(data["coefficients"]))


def certificate_data(evidence) -> dict:
    """The certificate of every *certified* claim among ``(claim, ProofResult)`` pairs (kept boxes)."""
    claims = []
    for claim, proof in evidence:
        if proof.outcome.value != "certified":
            continue
        if not proof.final_boxes:
            raise ValueError("the proof kept no boxes: run it with `keep_boxes=True`.")
        charts = [dict(chart=label, lo=lo.tolist(), hi=hi.tolist()) for label, lo, hi in proof.final_boxes]
        claims.append(dict(claim=_claim_data(claim), charts=charts))
    return dict(format=CERTIFICATE_FORMAT, claims=claims)


@dataclass(frozen=True)
class RecheckResult:
    confirmed: bool
    claims: int
    boxes: int
    message: str


def _replay(claim, chart, lo: np.ndarray, hi: np.ndarray) -> str | None:
    """``None`` when the leaves tile ``chart`` by the bisection rule and each is proved, else why not."""
    leaves = {(tuple(a), tuple(b)) for a, b in zip(lo, hi)}
    if len(leaves) != len(lo):
        return "repeated boxes"
    stack, used, internal = [(chart.lo, chart.hi)], 0, 0
    while stack:
        a, b = stack.pop()
        if (tuple(a), tuple(b)) in leaves:
            used += 1
            continue
        internal += 1  # a tree with L leaves has L - 1 inner nodes
        axis = int(np.argmax(b - a)) if len(a) else 0
        if internal > len(lo) or not len(a) or not (a[axis] < 0.5 * (a[axis] + b[axis]) < b[axis]):
            return "the boxes do not tile the chart"
        mid = 0.5 * (a + b)
        left_hi, right_lo = b.copy(), a.copy()
        left_hi[axis] = mid[axis]
        right_lo[axis] = mid[axis]
        stack += [(a, left_hi), (right_lo, b)]
    if used != len(lo):
        return "boxes outside the bisection tree of the chart"
    params = [Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])]
    ok = _certain(claim.enclose(chart, params), claim.strict)
    if not ok.all():
        return f"{int((~ok).sum())} boxes whose enclosure does not prove the claim"
    return None


def recheck(path) -> RecheckResult:
    """Re-evaluate every stored box of the certificate at ``path``."""
    try:
        data = json.loads(open(path).read())
        if data.get("format") != CERTIFICATE_FORMAT:
            return RecheckResult(False, 0, 0, f"unknown certificate format {data.get('format')!r}")
        total = 0
        for item in data["claims"]:
            claim = _claim_from(item["claim"])
            charts = {c.label: c for c in claim.charts()}
            stored = {c["chart"]: c for c in item["charts"]}
            if set(stored) != set(charts):
                return RecheckResult(False, len(data["claims"]), total, f"{claim.name}: charts missing or unknown")
            for label, chart in charts.items():
                n = len(stored[label]["lo"])
                lo = np.asarray(stored[label]["lo"], dtype=float).reshape(n, len(chart.lo))
                hi = np.asarray(stored[label]["hi"], dtype=float).reshape(n, len(chart.lo))
                why = _replay(claim, chart, lo, hi)
                total += len(lo)
                if why is not None:
                    return RecheckResult(False, len(data["claims"]), total, f"{claim.name} on {label}: {why}")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return RecheckResult(False, 0, 0, f"unreadable certificate: {exc}")
    return RecheckResult(True, len(data["claims"]), total, "every stored box proves its claim")
