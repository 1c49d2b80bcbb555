"""Re-checkable certificates: the proved claims with their final boxes, and an independent re-check.

The file holds, for each claim, the parameters of its formulas (controller,
gains, ``A``, decay, coefficients) and, per chart, the leaves of the
bisection tree (``lo``, ``hi``; JSON floats round-trip exactly). ``recheck``
does not search: it checks that the leaves tile each chart exactly as the
leaves of a midpoint-bisection tree (:func:`_tiles`, whatever rule chose the
sides), and re-evaluates every leaf's enclosure. An overlapping, missing or
foreign box, or an enclosure that is not certain, rejects the certificate.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from controllers import make_controller
from controllers.arith.interval import Interval
from controllers.host import HostGains
from controllers.synthesised import Synthesised

from .branch_and_bound import _certain
from .claims import FlowClaim, HypothesisClaim, XiGainClaim

__all__ = ["CERTIFICATE_FORMAT", "certificate_data", "RecheckResult", "recheck"]

CERTIFICATE_FORMAT = 1


def _claim_data(claim) -> dict:
    ctrl = claim.controller
    data = dict(controller=ctrl.name, order=ctrl.r, gains=list(ctrl.gains))
    if ctrl.lyapunov == "synthesised":
        data["lyapunov"] = ctrl.spec()
    if isinstance(claim, HypothesisClaim):
        return dict(data, type="hypothesis", hypothesis=claim.hypothesis, value=claim.value)
    return dict(
        data,
        type="xi_gain" if isinstance(claim, XiGainClaim) else "flow",
        kP=claim.gains.kP,
        kI=claim.gains.kI,
        A=claim.A,
        decay=claim.decay,
        label=claim.label,
        coefficients=list(claim.coefficients),
    )


def _claim_from(data: dict):
    ctrl = make_controller(data["controller"], data["order"], data["gains"])
    if "lyapunov" in data:
        ctrl = Synthesised.from_spec(ctrl, data["lyapunov"])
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


def _tiles(chart, lo: np.ndarray, hi: np.ndarray) -> str | None:
    """``None`` when the leaves tile the chart as the leaves of a midpoint-bisection tree, else why not.

    Whatever rule chose the sides, at every inner box of such a tree some side has no leaf
    straddling its midpoint (the side that was split there); splitting there partitions the
    leaves, so a greedy descent decides the tiling in ``O(leaves x depth)``.
    """
    if len(lo) and (np.any(lo < chart.lo) or np.any(hi > chart.hi) or np.any(lo > hi)):
        return "boxes outside the chart"
    stack = [(chart.lo, chart.hi, np.arange(len(lo)))]
    while stack:
        a, b, idx = stack.pop()
        if len(idx) == 1 and np.array_equal(lo[idx[0]], a) and np.array_equal(hi[idx[0]], b):
            continue
        for axis in range(len(a)):
            mid = 0.5 * (a[axis] + b[axis])
            if not a[axis] < mid < b[axis]:
                continue
            left, right = hi[idx, axis] <= mid, lo[idx, axis] >= mid
            if np.all(left | right) and left.any() and right.any():
                upper, lower = b.copy(), a.copy()
                upper[axis] = lower[axis] = mid
                stack += [(a, upper, idx[left]), (lower, b, idx[right])]
                break
        else:
            return "the boxes do not tile the chart"
    return None


def _replay(claim, chart, lo: np.ndarray, hi: np.ndarray) -> str | None:
    """``None`` when the leaves tile ``chart`` and each proves the claim, else why not."""
    why = _tiles(chart, lo, hi)
    if why is not None:
        return why
    params = [Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])]
    ok = _certain(claim.enclose(chart, params), claim.strict)
    if not ok.all():
        return f"{int((~ok).sum())} boxes whose enclosure does not prove the claim"
    return None


def recheck(path) -> RecheckResult:
    """Re-evaluate every stored box of the certificate at ``path``."""
    try:
        data = json.loads(open(path).read())
        if not isinstance(data, dict):
            return RecheckResult(False, 0, 0, f"not a certificate: a JSON {type(data).__name__}, not an object")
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
