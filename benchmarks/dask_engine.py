"""Dask as the engine of the rigorous stage, against the local pool measured in the same run (docs/cluster.md).

1. Per-task overhead: trivial tasks on ``local:W`` (a ``LocalCluster`` of W processes) and on the local pool
   of W processes; a single task's round trip on each.
2. Overhead target: r = 3, Hong, ``l = (1, 2, 40)``, Theorem 1 (``W > 0`` at the sampled ``A``, then the decay
   ``d(A)``) proved on the local pool and on ``local:W``, alternately ``--repeat`` times each (the machine is
   shared: the best time of each counts): the same bounds and box counts, and the ratio of the proof times
   (target <= 1.3; the cluster's start is reported apart).
3. Scaling past this machine, an *estimate*: an r = 4 proof (H1 ``c`` of the r = 4 tuning
   ``certify tune --order 4`` finds), as a cluster of N = 8, 32, 128 workers would run it (rounds spread over N
   tasks), runs for ``--r4-seconds`` in this process with every task timed; its rounds are replayed on N
   workers (each round: the driver's own time, then the tasks dealt in order to the first free worker, each
   costing its measured time; the scheduler releases one task per measured per-task overhead of 1, so at most
   one task starts per overhead however many workers wait; then the round trip of 1). No cluster of that size
   was used: the speed-ups are the model's, not measurements.

    .venv/bin/python benchmarks/dask_engine.py [--workers 2] [--gap 0.01] [--repeat 2] [--r4-seconds 60]
                                               [--max-boxes 50000000] [--samples 100000] [--smoke]
"""

import argparse
import heapq
import time

import numpy as np

from certify.core.dask_engine import dask_engine
from certify.core.workers import LocalPool
from certify.pipeline import check_tuning
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.optimise import SignClaim, minimise
from certify.sampled.stage import CheckOptions
from controllers import make_controller
from controllers.host import HostGains

R3 = (1.0, 2.0, 40.0)
R4 = (1.0, 1.4142135623730951, 5.7807232279081875, 19524063.320280913)  # what `certify tune --order 4` finds


def _noop(x):
    return x


def per_task(engine, count: int) -> tuple[float, float]:
    """Seconds per trivial task over ``count`` tasks, and the round trip of one task (median of 20)."""
    list(engine.map(_noop, range(engine.workers)))  # warm: the function reaches every worker
    start = time.perf_counter()
    list(engine.map(_noop, range(count)))
    throughput = (time.perf_counter() - start) / count
    trips = []
    for _ in range(20):
        start = time.perf_counter()
        list(engine.map(_noop, [0]))
        trips.append(time.perf_counter() - start)
    return throughput, float(np.median(trips))


def theorem1(engine, A: float, gap: float, max_boxes: int) -> tuple[list, float]:
    """The two minimisations of Theorem 1 for r = 3 (``W > 0`` at ``A``, then ``d(A)``) and their wall time."""
    ctrl, gains = make_controller("hong", 3, list(R3)), HostGains(1.0, 1.0)
    run = dict(gap=gap, executor_map=engine.map, workers=engine.workers, max_boxes=max_boxes, seconds=3600.0)
    start, out = time.perf_counter(), []
    out.append(minimise(ConstantObjective(Constant.A_POS, ctrl, gains), claim=SignClaim(-A, True, True), **run))
    out.append(minimise(ConstantObjective(Constant.DECAY, ctrl, gains, A=A), claim=SignClaim(0.0), **run))
    return out, time.perf_counter() - start


def _same(a, b) -> bool:
    return all((x.outcome, x.lower, x.upper, x.boxes) == (y.outcome, y.lower, y.upper, y.boxes) for x, y in zip(a, b))


def recorded_rounds(seconds: float, gap: float, workers: int) -> tuple[list, object]:
    """The r = 4 proof as ``workers`` would run it, for ``seconds`` in this process: per round, the driver's
    seconds and each task's seconds."""
    objective = ConstantObjective(Constant.C, make_controller("hong", 4, list(R4)))
    rounds, last = [], [time.perf_counter()]

    def timed_map(fn, tasks):
        durations, start = [], time.perf_counter()
        out = []
        for task in tasks:
            clock = time.perf_counter()
            out.append(fn(task))
            durations.append(time.perf_counter() - clock)
        rounds.append([start - last[0], durations])  # the driver's time since the previous round's tasks
        last[0] = time.perf_counter()
        return out

    budget = dict(seconds=seconds, max_boxes=10**10)
    m = minimise(objective, gap=gap, claim=SignClaim(0.0), executor_map=timed_map, workers=workers, **budget)
    return rounds, m


def replay(rounds: list, workers: int, overhead: float, trip: float) -> float:
    """Modelled wall time of ``rounds`` on ``workers``: list scheduling in task order, the ``i``-th task of a round
    released by the scheduler no sooner than ``i * overhead`` (module docstring)."""
    total = 0.0
    for driver, durations in rounds:
        free = [0.0] * min(workers, len(durations))
        for i, d in enumerate(durations, 1):
            heapq.heappush(free, max(heapq.heappop(free), i * overhead) + d)
        total += driver + max(free) + trip
    return total


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--gap", type=float, default=0.01)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--tasks", type=int, default=2000, help="trivial tasks for the per-task overhead")
    parser.add_argument("--r4-seconds", type=float, default=60.0)
    parser.add_argument("--max-boxes", type=int, default=50_000_000, help="budget of each r = 3 minimisation")
    parser.add_argument("--samples", type=int, default=100_000, help="sphere samples of the r = 3 check")
    parser.add_argument(
        "--smoke", action="store_true", help="a tiny run (CI): 5000 samples, 20000 boxes, 50 tasks, once, r = 4 for 1 s"
    )
    args = parser.parse_args()
    if args.smoke:
        args.samples, args.max_boxes, args.tasks, args.repeat, args.r4_seconds = 5_000, 20_000, 50, 1, 1.0
    W = args.workers
    sampled = check_tuning(3, "hong", list(R3), options=CheckOptions(samples=args.samples)).theorem1
    print(f"r = 3, Hong, l = {R3}: sampled A = {sampled.A:.6g}, d = {sampled.d:.6g}; gap {args.gap:g}, {W} workers")
    times, found, overhead = {"local pool": [], f"local:{W}": []}, {}, {}
    for _ in range(args.repeat):
        with LocalPool(W) as pool:
            overhead["local pool"] = per_task(pool, args.tasks)
            found["local pool"], t = theorem1(pool, sampled.A, args.gap, args.max_boxes)
            times["local pool"].append(t)
        start = time.perf_counter()
        with dask_engine(f"local:{W}") as engine:
            t_start = time.perf_counter() - start
            overhead[f"local:{W}"] = per_task(engine, args.tasks)
            found[f"local:{W}"], t = theorem1(engine, sampled.A, args.gap, args.max_boxes)
            times[f"local:{W}"].append(t)
    (pool_task, pool_trip), (dask_task, dask_trip) = overhead.values()
    print(f"1. per task: local pool {1e3 * pool_task:.3f} ms, Dask {1e3 * dask_task:.3f} ms (throughput, {W} workers)")
    print(f"   one task's round trip: local pool {1e3 * pool_trip:.3f} ms, Dask {1e3 * dask_trip:.3f} ms")
    for label, ms in found.items():
        line = ", ".join(f"{m.name} {m.outcome.value} [{m.lower:.6g}, {m.upper:.6g}] {m.boxes} boxes" for m in ms)
        print(f"2. {label:<10} {line}")
    print(f"   same bounds and boxes on both engines: {_same(*found.values())}")
    (t_local, t_dask) = (min(t) for t in times.values())
    shown = {k: ", ".join(f"{t:.1f}" for t in v) for k, v in times.items()}
    print(
        f"   proof times (s): local pool {shown['local pool']}; local:{W} {shown[f'local:{W}']} "
        f"(+ {t_start:.1f} s to start the cluster)"
    )
    print(f"   ratio Dask / local pool, best of {args.repeat}: {t_dask / t_local:.3f} (target <= 1.3)")
    print(f"3. r = 4, Hong, l = {tuple(float(f'{g:.4g}') for g in R4)}, H1 c, {args.r4_seconds:g} s each")
    for workers in (8, 32, 128):
        rounds, m = recorded_rounds(args.r4_seconds, args.gap, workers)
        tasks = [d for _, durations in rounds for d in durations]
        driver = sum(d for d, _ in rounds)
        serial, modelled = driver + sum(tasks), replay(rounds, workers, dask_task, dask_trip)
        print(
            f"   as {workers:>3} workers run it: {m.outcome.value}, bound {m.lower:.6g}, best {m.upper:.6g}, {m.boxes} "
            f"boxes, {len(tasks)} tasks in {len(rounds)} rounds ({len(tasks) / len(rounds):.1f} per round on average, "
            f"{len(rounds[-1][1])} in the last), {np.mean(tasks) * 1e3:.1f} ms of work per task "
            f"(median {np.median(tasks) * 1e3:.1f} ms), "
            f"driver {driver:.1f} s of {serial:.1f} s"
        )
        print(
            f"   estimate on {workers:>3} workers: {modelled:.1f} s for these rounds, speed-up {serial / modelled:.1f} "
            f"over one process, {m.boxes / modelled:.3g} boxes/s (a model from measured task times, not a measurement)"
        )


if __name__ == "__main__":
    main()
