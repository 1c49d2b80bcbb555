"""The sweep over the decay fraction d'/d from one set of sampled pieces, against one sampled check per
fraction (the way to get the same numbers without the sweep), measured in the same run.

Both give Proposition 1's lambda0 at every fraction of the sweep's grid; the script checks that they
agree and prints the time ratio.

    .venv/bin/python benchmarks/decay_sweep.py [--samples 20000] [--gains 1,1.606] [--kp 2] [--ki 1] [--smoke]
"""

import argparse
import time

import numpy as np

from certify.pipeline import check_tuning
from certify.sampled.decay_sweep import DECAY_FRACTIONS
from certify.sampled.stage import CheckOptions
from controllers.plants import PAPER_PLANT


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=20_000)
    parser.add_argument("--gains", default="1,1.606")
    parser.add_argument("--kp", type=float, default=2.0)
    parser.add_argument("--ki", type=float, default=1.0)
    parser.add_argument("--smoke", action="store_true", help="a tiny run (CI): 1000 samples")
    args = parser.parse_args()
    if args.smoke:
        args.samples = 1_000
    gains = [float(g) for g in args.gains.split(",")]
    r = len(gains)

    def check(fraction):
        options = CheckOptions(samples=args.samples, decay_fraction=fraction)
        return check_tuning(r, "hong", gains, args.kp, args.ki, PAPER_PLANT, options)

    check(0.5)  # warm-up (imports, caches)
    start = time.perf_counter()
    sweep = check(0.5).decay_sweep
    t_sweep = time.perf_counter() - start

    start = time.perf_counter()
    one_by_one = [check(f).prop1.lambda0 for f in DECAY_FRACTIONS]
    t_each = time.perf_counter() - start

    agree = all(
        (a is None and b is None) or (a is not None and b is not None and np.isclose(a, b, rtol=1e-9))
        for a, b in zip(sweep.prop1.lambda0, one_by_one)
    )
    print(
        f"r = {r}, l = {gains}, kP = {args.kp}, kI = {args.ki}, {args.samples} samples, "
        f"{len(DECAY_FRACTIONS)} fractions"
    )
    print(f"one check with its sweep: {t_sweep:.2f} s; one check per fraction: {t_each:.2f} s")
    print(f"ratio (per fraction / sweep): {t_each / t_sweep:.1f}; Proposition 1's lambda0 agree: {agree}")


if __name__ == "__main__":
    main()
