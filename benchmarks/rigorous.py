"""The rigorous engine's targets on this machine (docs/theory.md §6), each beside the natural form, same run.

Box counts are the machine-independent measure; times are wall clock on a shared machine (indicative), with the
CPU time of this process beside them (all of it with ``--workers 1``; the driver's share with a pool).

- ``r2``: Hong, l = (1, 2), kP = kI = 1: Theorem 1's d(A), ``d_cert / d_sampled`` (target >= 0.99 in <= 1 s);
- ``r3``: Hong, l = (1, 2, 40): Theorem 1's d(A) at the gap (target 1% in <= 10 s);
- ``r3-synthesised``: ``certify check --order 3 --gains 1,2,8 --lyapunov synthesised`` with default options
  (target: H1-H3, Theorem 1 and Theorem 2 certified in <= 2 minutes), every proof listed;
- ``r4``: synthesised V for l = (1, 1, 4, l_4), ``--r4-gains`` (default 80): the product's rigorous stage with
  ``--seconds`` per constant, H1-H3 and Theorem 1 (target <= 30 minutes), each proof's outcome, boxes, time
  and gap (``A_c`` and the second ``d`` where the sampled ``A`` is not enough, docs/theory.md §6.8).

For ``r2`` and ``r3`` the natural form (split ``widest``) is then asked to certify the value the default
engine certified (a sign claim at it): its box count beside the engine's is the ratio (target >= 100 at r = 3);
``>=`` where the natural form's budget (``--natural-boxes``) ran out first.

    .venv/bin/python benchmarks/rigorous.py [--targets r2,r3,r3-synthesised,r4] [--gap 0.01] [--workers 2]
                                            [--seconds 600] [--natural-boxes 20000000] [--r4-gains 80] [--smoke]
"""

import argparse
import time

from certify.api import certify_tuning
from certify.core.workers import LocalPool, serial_map
from certify.pipeline import check_tuning, prove_sampled
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.optimise import Outcome, SignClaim, minimise
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from controllers import make_controller
from controllers.host import HostGains
from controllers.plants import PAPER_PLANT

HONG = {"r2": (1.0, 2.0), "r3": (1.0, 2.0, 40.0)}


def run(label, objective, args, executor_map, claim=None, **options):
    """One minimisation, printed on one line; returns it and its wall time."""
    start, cpu = time.perf_counter(), time.process_time()
    m = minimise(
        objective,
        gap=args.gap,
        claim=claim,
        seconds=args.seconds,
        executor_map=executor_map,
        workers=max(1, args.workers),
        **options,
    )
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    print(
        f"  {label:<34} {m.outcome.value:<9} bound {m.lower:>12.6g}  best {m.upper:>12.6g}  gap {m.gap:8.3%}"
        f"  {m.boxes:>10} boxes  {wall:8.2f} s ({cpu:.2f} s CPU here)",
        flush=True,
    )
    if m.worst is not None:  # where the bound of an unfinished search comes from
        w = m.worst
        box = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in zip(w.lo, w.hi))
        print(f"    worst leaf: {w.chart}, box {box}, bound {w.bound:.6g}; best point there {w.point}: {w.value:.6g}")
    return m, wall


def hong_target(name, args, executor_map):
    """``r2`` / ``r3``: Theorem 1's d(A) by the default engine, then the natural form at the value it certified."""
    gains = HONG[name]
    r = len(gains)
    res = check_tuning(r, "hong", list(gains), options=CheckOptions(samples=args.samples))
    t1 = res.theorem1
    print(f"\n{name}: Hong, l = {gains}, sampled A = {t1.A:.6g}, d = {t1.d:.6g}; gap {args.gap:g}")
    obj = ConstantObjective(Constant.DECAY, make_controller("hong", r, list(gains)), HostGains(1, 1), A=t1.A)
    m, wall = run("Theorem 1 d(A), default engine", obj, args, executor_map, SignClaim(0.0))
    print(f"  d_cert / d_sampled = {m.lower / t1.d:.4f}")
    if m.outcome is Outcome.REFUTED or not m.lower > 0:
        return
    claim = SignClaim(m.lower, strict=False, stop=True)
    n, _ = run(
        "natural form at that d",
        obj,
        args,
        executor_map,
        claim,
        form="natural",
        split="widest",
        max_boxes=args.natural_boxes,
    )
    sign = "" if n.lower >= m.lower else ">= "
    print(f"  boxes natural / default engine = {sign}{n.boxes / m.boxes:.1f} (at d = {m.lower:.6g})")


def _proofs(groups) -> None:
    """Each group's status and every proof behind it."""
    for label, group in groups:
        print(f"  {label:<10} {group.status.value}")
        for p in group.proofs:
            print(
                f"    {p.constant:<16} {p.outcome:<10} bound {_num(p.bound)} gap {_num(p.gap)} {p.boxes} boxes"
                f" {p.seconds:.1f} s"
            )


def synthesised_r3(args):
    """``r3-synthesised``: the product with its default options, every proof listed."""
    start = time.perf_counter()
    res = certify_tuning(3, "hong", [1.0, 2.0, 8.0], rigor=RigorOptions(workers=args.workers), lyapunov="synthesised")
    wall = time.perf_counter() - start
    print(f"\nr3-synthesised: l = (1, 2, 8), default options: {wall:.1f} s in all (sampling and synthesis included)")
    groups = [("H1", res.hypotheses.H1), ("H2", res.hypotheses.H2), ("H3", res.hypotheses.H3)]
    _proofs(groups + [("Theorem 1", res.theorem1), ("Theorem 2", res.theorem2)])


def _num(x) -> str:
    return "-" if x is None else f"{x:.6g}"


def synthesised_r4(args):
    """``r4``: the product's rigorous stage (``--seconds`` and ``--max-boxes`` per constant) on the synthesised V,
    every proof of H1-H3 and Theorem 1 listed, and the time to Theorem 1: sampling and synthesis, then the
    proofs' own times (the later theorems run after it)."""
    gains = [1.0, 1.0, 4.0, args.r4_gains]
    start = time.perf_counter()
    res = check_tuning(4, "hong", gains, options=CheckOptions(samples=args.samples), lyapunov="synthesised")
    print(f"\nr4: synthesised V, l = {tuple(gains)}: sampled in {time.perf_counter() - start:.1f} s")
    if res.synthesis is None or res.synthesis.get("status") != "found":
        print(f"  no synthesised V: {res.hypotheses.H1.reason}")
        return
    sampled = time.perf_counter() - start
    rigor = RigorOptions(seconds=args.seconds, max_boxes=args.max_boxes, workers=args.workers, progress=True)
    res, _ = prove_sampled(res, PAPER_PLANT, rigor)
    groups = [("H1", res.hypotheses.H1), ("H2", res.hypotheses.H2), ("H3", res.hypotheses.H3)]
    groups.append(("Theorem 1", res.theorem1))
    _proofs(groups)
    proofs = sum(p.seconds for _, group in groups for p in group.proofs)
    t1 = res.theorem1
    print(f"  A = {t1.A:.6g}, d = {_num(t1.d_certified)}: {sampled + proofs:.1f} s to Theorem 1 (sampling included)")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--targets", default="r2,r3,r3-synthesised")
    parser.add_argument("--gap", type=float, default=0.01)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=600.0, help="budget per minimisation")
    parser.add_argument("--max-boxes", type=int, default=200_000_000, help="budget per minimisation (r4)")
    parser.add_argument("--natural-boxes", type=int, default=20_000_000, help="the natural form's budget")
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--r4-gains", type=float, default=80.0, help="l_4 of l = (1, 1, 4, l_4)")
    parser.add_argument(
        "--smoke", action="store_true", help="a tiny run (CI): r2 alone, 5000 samples, one worker, 50000 natural boxes"
    )
    args = parser.parse_args()
    if args.smoke:
        args.targets, args.samples, args.workers, args.natural_boxes = "r2", 5_000, 1, 50_000
    targets = args.targets.split(",")
    pool = LocalPool(args.workers) if args.workers > 1 else None
    executor_map = pool.map if pool else serial_map
    try:
        for name in targets:
            if name in HONG:
                hong_target(name, args, executor_map)
            elif name == "r4":
                synthesised_r4(args)
            elif name != "r3-synthesised":
                raise SystemExit(f"--targets: unknown target {name!r}")
    finally:
        if pool is not None:
            pool.close()
    if "r3-synthesised" in targets:  # the product makes its own pool
        synthesised_r3(args)


if __name__ == "__main__":
    main()
