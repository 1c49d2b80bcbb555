"""Benchmark of the confirmation of a tuning by simulation (docs/theory.md §8): batching the phases.

A confirmation step costs about as much for a hundred trajectories as for two dozen (the feedback is about a
hundred small numpy calls), so :func:`certify.simulation.tuned.confirm_loop` simulates each worker's phases
as one batch. This script times, on one worker, the confirmation of the r = 2 reference tuning
(``l = (1, 2)``, ``kP = kI = 1``, Proposition 1's loop on the paper's plant) over one window capped by
``--horizon``, with 1 phase (the baseline) and with ``--phases`` phases, and prints the ratio of their wall
times against the ratio of their trajectory counts (target: the wall-time ratio well below the count ratio;
measured 0.95 for 4 phases, 48 against 12 trajectories, on a shared machine).

Run: ``.venv/bin/python benchmarks/confirmation.py [--phases 4] [--horizon 2] [--repeats 3]``.
Times are the best of a few repeats (the machine may be shared).
"""

from __future__ import annotations

import argparse

from timing import best_of  # benchmarks/timing.py: the scripts' folder is on sys.path

from certify.pipeline import check_tuning
from certify.sampled.stage import CheckOptions
from certify.simulation.tuned import confirm_tuning
from controllers.plants import PAPER_PLANT


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", type=int, default=4)
    parser.add_argument("--horizon", type=float, default=2.0, help="simulated seconds (one window)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    result = check_tuning(2, "hong", (1.0, 2.0), 1.0, 1.0, PAPER_PLANT, CheckOptions(samples=4_000))

    def run(phases):
        return confirm_tuning(
            result, "prop1", 8.0, PAPER_PLANT, per_radius=4, phases=phases, horizon=args.horizon, workers=1
        )

    one = best_of(lambda: run(1), args.repeats)
    many = best_of(lambda: run(args.phases), args.repeats)
    out = run(args.phases)
    print(f"{out['trajectories']} trajectories, {round(out['horizon'] / out['h'])} steps per window")
    print(f"1 phase: {one:.2f} s; {args.phases} phases in one batch: {many:.2f} s")
    print(f"wall-time ratio {many / one:.2f} for {args.phases} times the trajectories")


if __name__ == "__main__":
    main()
