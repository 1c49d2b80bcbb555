"""Time of the rigorous stage (interval branch-and-bound, THEORY 6) on this machine, and its box rate
against the float rate of the same claim formulas evaluated with numpy, measured in the same run.

- r = 2, Hong, l = (1, 2), kP = kI = 1: Theorem 1 with d_cert = (1 - margin) d_sampled
  (target <= 10 s, aim 2 s), and H1-H3.
- r = 3, Hong, l = (1, 2, 40) (passes the sampled H1; Hong needs l_3 >= ~28.5 with l = (1, 2, l_3)):
  H1-H3 and Theorem 1 (target <= 2 min).
- r = 4: a short search for a tuning that passes the sampled H1 (l_1..l_3 level by level, then l_4),
  and whatever the rigorous stage makes of it within the budget.

The rate ratio is (boxes proved per second, wall clock, all workers) / (points per second of the same
inequalities evaluated in float64 with numpy, one process, in chunks of the branch-and-bound batch).

    .venv/bin/python benchmarks/rigorous.py [--orders 2,3,4] [--workers 2] [--margin 0.05]
                                            [--seconds 60] [--r4-seconds 20] [--max-boxes 2000000]
                                            [--samples 100000]
"""

import argparse
import time

import numpy as np

from certify.core.problem import Problem
from certify.rigorous.branch_and_bound import prove
from certify.rigorous.claims import FlowClaim, HypothesisClaim
from certify.sampled.stage import CheckOptions, check_tuning
from controllers import components, make_controller
from controllers.host import HostGains
from controllers.plants import PAPER_PLANT

BATCH = 4096
R4_CANDIDATES = [
    (1, 2, 40, 1e5),
    (1, 2, 11, 1e8),
    (1, 1.5, 9, 1e8),
    (1, 1.5, 9, 1e9),
    (1, 1.5, 9, 1e10),
    (1, 1.5, 12, 1e11),
]


def _cube_surface(n: int, dim: int, rng) -> np.ndarray:
    x = rng.uniform(-1, 1, size=(n, dim))
    x[np.arange(n), rng.integers(0, dim, size=n)] = rng.choice([-1.0, 1.0], size=n)
    return x


def float_rate(claim, n: int, rng) -> float:
    """Points per second of the claim's inequalities in float64 at ``n`` points of its sphere."""
    ctrl = claim.controller
    flow = isinstance(claim, FlowClaim)
    pts = _cube_surface(n, ctrl.r + 1 if flow else ctrl.r, rng)
    problem = Problem(ctrl, claim.gains, PAPER_PLANT) if flow else None
    start = time.perf_counter()
    with np.errstate(all="ignore"):
        for k in range(0, n, BATCH):
            x = pts[k : k + BATCH]
            if flow:
                h = problem.host_at(x)
                W = h.W(claim.A)
                _ = (-W, h.Wdot(claim.A) + claim.decay * np.cbrt(W) ** 2)
            else:
                t = ctrl.terms(components(x))
                _ = {
                    "H1": lambda: t.V1dot + claim.value * np.sqrt(t.V1),
                    "H2": lambda: t.drV1 * t.u0,
                    "H3": lambda: np.abs(t.drV1) - claim.value,
                }[claim.hypothesis]()
    return n / (time.perf_counter() - start)


def run(claim, label: str, args, rng):
    p = prove(claim, workers=args.workers, seconds=args.seconds, max_boxes=args.max_boxes, batch=BATCH)
    rate = p.boxes / p.seconds if p.seconds > 0 else float("nan")
    n = int(min(max(p.boxes, BATCH), 1_000_000))
    fr = float_rate(claim, n, rng)
    extra = ""
    if p.outcome.value == "uncertified":
        extra = f", {p.undecided} undecided, worst enclosure {p.worst_enclosure:.3g}"
    elif p.outcome.value == "refuted":
        extra = f", counterexample {p.counterexample} on {p.chart}"
    print(
        f"  {label:<44} {p.outcome.value:<11} {p.seconds:8.2f} s {p.boxes:>10} boxes"
        f"  {rate:>9.0f} boxes/s  float {fr:>10.0f} pts/s  ratio {rate / fr:.4f}{extra}",
        flush=True,
    )
    return p


def tuning(order: int, gains, args, rng, theorem1_margins):
    ctrl = make_controller("hong", order, list(gains))
    start = time.perf_counter()
    res = check_tuning(order, "hong", list(gains), options=CheckOptions(samples=args.samples))
    h, t1 = res.hypotheses, res.theorem1
    print(
        f"r = {order}, Hong, l = {tuple(gains)}, kP = kI = 1 (sampled check {time.perf_counter() - start:.1f} s,"
        f" {args.samples} samples): c = {h.H1.c}, v1 = {h.H3.v1:.6g}, A = {t1.A}, d = {t1.d}"
    )
    m = args.margin
    if h.H1.c is None:
        print(f"  sampled H1 refuted: {h.H1.counterexample}")
        return
    run(HypothesisClaim(ctrl, "H1", (1 - m) * h.H1.c), f"H1 c_cert = {1 - m:g} c", args, rng)
    run(HypothesisClaim(ctrl, "H2"), "H2", args, rng)
    run(HypothesisClaim(ctrl, "H3", (1 + m) * h.H3.v1), f"H3 v1_cert = {1 + m:g} v1", args, rng)
    if t1.d is None:
        print(f"  Theorem 1 not sampled: {t1.status.value} {t1.reason}")
        return
    for mt in theorem1_margins:
        run(FlowClaim(ctrl, HostGains(1, 1), t1.A, (1 - mt) * t1.d), f"Theorem 1 d_cert = {1 - mt:g} d", args, rng)


def search_order_four(args):
    """Candidates from a level-by-level exploration (l_2, l_3 for the truncated level-3 condition, then
    l_4 large); the first that passes the sampled H1 at a few thousand samples, then at full samples."""
    print("r = 4: search for a Hong tuning passing the sampled H1")
    for gains in R4_CANDIDATES:
        res = check_tuning(4, "hong", list(gains), options=CheckOptions(samples=4000))
        print(f"  l = {gains}: sampled H1 {res.hypotheses.H1.status.value}, c = {res.hypotheses.H1.c}")
        if res.hypotheses.H1.c is not None:
            full = check_tuning(4, "hong", list(gains), options=CheckOptions(samples=args.samples))
            if full.hypotheses.H1.c is not None:
                return gains
            print(f"  ... refuted at {args.samples} samples")
    return None


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--orders", default="2,3,4")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--margin", type=float, default=0.05)
    parser.add_argument("--r3-margins", default="0.05,0.10", help="Theorem 1 margins tried at r = 3")
    parser.add_argument("--seconds", type=float, default=60.0, help="budget per chart")
    parser.add_argument("--max-boxes", type=int, default=2_000_000, help="budget per chart")
    parser.add_argument("--r4-seconds", type=float, default=20.0, help="budget per chart at r = 4")
    parser.add_argument("--samples", type=int, default=100_000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    orders = [int(o) for o in args.orders.split(",")]
    print(f"workers = {args.workers}, budget per chart: {args.seconds:g} s or {args.max_boxes} boxes")
    if 2 in orders:
        tuning(2, (1, 2), args, rng, [args.margin])
    if 3 in orders:
        tuning(3, (1, 2, 40), args, rng, [float(x) for x in args.r3_margins.split(",")])
    if 4 in orders:
        gains = search_order_four(args)
        if gains is None:
            print("  none found among the candidates")
        else:
            args.seconds = args.r4_seconds
            tuning(4, gains, args, rng, [args.margin])


if __name__ == "__main__":
    main()
