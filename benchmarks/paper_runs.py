"""Benchmark of the paper's runs (Section III): a controller's three runs as one batch
(``certify.simulation.bundle``) against the three runs one by one, measured in the same run.

The step of a batch of one or three rows costs the ~100 numpy calls of the controller's
formulas, so the bundle should take little more than one run. Prints the best of a few
repeats (the machine may be shared) and the ratio ``three runs alone / bundle``.

Run: ``.venv/bin/python benchmarks/paper_runs.py [--seconds 0.5] [--repeats 3]``.
"""

from __future__ import annotations

import argparse

from timing import best_of  # benchmarks/timing.py: the scripts' folder is on sys.path

from certify.simulation.bundle import simulate_bundle
from certify.simulation.integrators import simulate
from certify.simulation.loops import scenario_loops
from controllers import make_controller
from controllers.plants import PAPER_EXAMPLE


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated seconds (h = 1e-4)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    run = dict(horizon=args.seconds, h=1e-4, record_every=10)
    steps = round(args.seconds / 1e-4)
    for name in ("hong", "modified-hong", "modified-hong-v"):
        loops = scenario_loops("paper", make_controller(name, PAPER_EXAMPLE.order, PAPER_EXAMPLE.gains))
        alone = best_of(
            lambda: [simulate(loop, PAPER_EXAMPLE.z0, progress=False, **run) for loop in loops], args.repeats
        )
        bundle = best_of(lambda: simulate_bundle(loops, PAPER_EXAMPLE.z0, **run), args.repeats)
        print(
            f"{name:16} {steps} steps: three runs alone {alone:.2f} s, bundle {bundle:.2f} s, "
            f"ratio {alone / bundle:.2f} ({1e3 * bundle / steps:.3f} ms per bundle step)"
        )


if __name__ == "__main__":
    main()
