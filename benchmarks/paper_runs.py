"""Benchmark of the main job's simulations: the paper's nine runs (Section III, ``h = 1e-4``, 16 s) and the
reference's confirmation against its certificate (batch, bisection on lambda), on the compiled kernel (the
default, ``certify.simulation.compiled``) against the numpy kernel, measured in the same run (target, issue 28:
from about 55 s to at most 15 s); then, on the numpy kernel, a controller's three runs as one batch
(``certify.simulation.bundle``) against the three alone.

Prints the best of a few repeats (the machine may be shared).

Run: ``.venv/bin/python benchmarks/paper_runs.py [--workers 2] [--seconds 0.5] [--repeats 3] [--smoke]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from unittest import mock

from timing import best_of  # benchmarks/timing.py: the scripts' folder is on sys.path

from certify.paper import REFERENCE, PaperOptions, confirm_reference
from certify.pipeline import check_tuning
from certify.sampled.stage import CheckOptions
from certify.simulation.bundle import simulate_bundle
from certify.simulation.integrators import simulate
from certify.simulation.loops import scenario_loops
from certify.simulation.runs import write_paper_data
from controllers import make_controller
from controllers.plants import PAPER_EXAMPLE, PAPER_PLANT


def main_job_simulations(reference, workers: int, horizon: float = 16.0) -> None:
    """The paper's runs, then the reference's confirmation, as ``certify paper`` runs them (``horizon``: of both)."""
    with tempfile.TemporaryDirectory() as folder:
        write_paper_data(folder, horizon=horizon, h=1e-4, workers=workers, progress=False)
    confirm_reference(reference, PaperOptions(workers=workers, horizon=horizon), False, None)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated seconds of the bundle comparison")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--smoke", action="store_true", help="a tiny run (CI): 2000 samples, 0.05 s runs, once")
    args = parser.parse_args()
    horizon, samples = (0.05, 2_000) if args.smoke else (16.0, 200_000)
    if args.smoke:
        args.seconds, args.repeats = 0.01, 1
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}; {args.workers} worker(s)")
    reference = check_tuning(*REFERENCE, kP=1.0, kI=1.0, plant=PAPER_PLANT, options=CheckOptions(samples=samples))
    main_job_simulations(reference, args.workers, horizon)  # the kernels compiled and cached
    compiled = best_of(lambda: main_job_simulations(reference, args.workers, horizon), args.repeats)
    why = "the numpy kernel, for the baseline"
    with mock.patch("certify.simulation.compiled.compilable", return_value=why):
        with mock.patch("certify.simulation.bundle.compilable", return_value=why):
            numpy = best_of(lambda: main_job_simulations(reference, args.workers, horizon), 1)
    print(f"the main job's simulations: compiled {compiled:.1f} s, numpy {numpy:.1f} s, ratio {numpy / compiled:.1f}")

    run = dict(horizon=args.seconds, h=1e-4, record_every=10, kernel="numpy")
    steps = round(args.seconds / 1e-4)
    for name in ("hong", "modified-hong", "modified-hong-v"):
        loops = scenario_loops("paper", make_controller(name, PAPER_EXAMPLE.order, PAPER_EXAMPLE.gains))
        alone = best_of(
            lambda: [simulate(loop, PAPER_EXAMPLE.z0, progress=False, **run) for loop in loops], args.repeats
        )
        bundle = best_of(lambda: simulate_bundle(loops, PAPER_EXAMPLE.z0, **run), args.repeats)
        print(
            f"numpy, {name:16} {steps} steps: three runs alone {alone:.2f} s, bundle {bundle:.2f} s, "
            f"ratio {alone / bundle:.2f} ({1e3 * bundle / steps:.3f} ms per bundle step)"
        )


if __name__ == "__main__":
    main()
