"""The rigorous engine on this machine: certified constants by interval global optimisation (docs/theory.md §6).

For each target tuning it runs the rigorous stage's Theorem 1 decay ``d(A)`` (and the hypotheses) with
:func:`certify.rigorous.optimise.minimise` and prints the certified value, its gap, the boxes and the time.
The box count is the machine-independent measure; times are wall clock on a shared machine.

- r = 2, Hong, l = (1, 2), kP = kI = 1: d_cert / d_sampled (target >= 0.99 in <= 1 s);
- r = 3, Hong, l = (1, 2, 40): d at a gap of 1% (target <= 10 s).

    .venv/bin/python benchmarks/rigorous.py [--orders 2,3] [--gap 0.01] [--workers 2] [--seconds 120]
"""

import argparse
import time

from certify.core.workers import LocalPool, serial_map
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.optimise import SignClaim, minimise
from certify.sampled.stage import CheckOptions, check_tuning
from controllers import make_controller
from controllers.host import HostGains

TUNINGS = {2: (1.0, 2.0), 3: (1.0, 2.0, 40.0)}


def run(label, objective, args, executor_map, claim=None, seed=None):
    start = time.perf_counter()
    m = minimise(
        objective,
        gap=args.gap,
        claim=claim,
        max_boxes=args.max_boxes,
        seconds=args.seconds,
        executor_map=executor_map,
        upper=seed,
    )
    wall = time.perf_counter() - start
    print(
        f"  {label:<28} {m.outcome.value:<10} bound {m.lower:>12.6g}  best {m.upper:>12.6g}  gap {m.gap:8.3%}"
        f"  {m.boxes:>10} boxes  {wall:8.2f} s",
        flush=True,
    )
    return m


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--orders", default="2,3")
    parser.add_argument("--gap", type=float, default=0.01)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--max-boxes", type=int, default=50_000_000)
    parser.add_argument("--samples", type=int, default=100_000)
    args = parser.parse_args()
    pool = LocalPool(args.workers) if args.workers > 1 else None
    executor_map = pool.map if pool else serial_map
    try:
        for r in (int(o) for o in args.orders.split(",")):
            gains = TUNINGS[r]
            res = check_tuning(r, "hong", list(gains), options=CheckOptions(samples=args.samples))
            t1 = res.theorem1
            print(
                f"r = {r}, Hong, l = {gains}: sampled c = {res.hypotheses.H1.c:.6g}, A = {t1.A:.6g}, "
                f"d = {t1.d:.6g}; gap {args.gap:g}, {args.workers} workers"
            )
            ctrl = make_controller("hong", r, list(gains))
            run("H1 c", ConstantObjective(Constant.C, ctrl), args, executor_map, SignClaim(0.0))
            m = run(
                "Theorem 1 d(A)",
                ConstantObjective(Constant.DECAY, ctrl, HostGains(1, 1), A=t1.A),
                args,
                executor_map,
                SignClaim(0.0),
            )
            print(f"  d_cert / d_sampled = {m.lower / t1.d:.4f}")
    finally:
        if pool is not None:
            pool.close()


if __name__ == "__main__":
    main()
