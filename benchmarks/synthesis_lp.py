"""Time of the synthesis LP (certify.synthesis) with 10^5 constraints and 100 coefficients, r = 4.

The rows (``Vdot_k(z_i)``, ``phi_k(y_j)`` of a basis of 100 functions), cvxpy's construction
(canonicalisation) and HiGHS's solve are timed separately, against a same-run baseline: a dense
least-squares solve of the same ``Vdot`` matrix (``numpy.linalg.lstsq``).

Target: ``problem.solve()`` (construction and solve) in at most 60 s on this machine.

    .venv/bin/python benchmarks/synthesis_lp.py [--constraints 100000] [--coefficients 100] [--gains 1,1,4,80]
"""

import argparse
import time
from fractions import Fraction

import cvxpy as cp
import numpy as np

from certify.core.sphere import sample_sphere, subsphere_points
from certify.synthesis import cutting_planes as S
from controllers import make_controller
from controllers.synthesised import default_basis


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--constraints", type=int, default=100_000)
    parser.add_argument("--coefficients", type=int, default=100)
    parser.add_argument("--gains", default="1,1,4,80")
    args = parser.parse_args()
    base = make_controller("hong", 4, [float(g) for g in args.gains.split(",")])
    scales = tuple(Fraction(2) ** k for k in range(-4, 5))
    grid = tuple(Fraction(k, 12) for k in range(13))
    basis = default_basis(base, scales=scales, grid=grid)[: args.coefficients]
    if len(basis) < args.coefficients:
        raise SystemExit(f"the enlarged basis has only {len(basis)} functions")
    rng = np.random.default_rng(0)
    n_pos = args.constraints // 5
    opts = S.SynthesisOptions()

    start = time.perf_counter()
    with np.errstate(all="ignore"):
        z = sample_sphere(base, args.constraints - n_pos, rng).z
        y = subsphere_points(base.weights.p[: base.r - 1], n_pos, rng)
        D, d0 = S._rows(base, basis, z)
        Phi = S._values(base, basis, y)
    t_rows = time.perf_counter() - start

    start = time.perf_counter()
    np.linalg.lstsq(D, -d0, rcond=None)
    t_base = time.perf_counter() - start

    def problem():
        theta, eta = cp.Variable(len(basis)), cp.Variable()
        return eta, cp.Problem(
            cp.Maximize(eta),
            [D @ theta + d0 + eta <= 0, eta <= opts.eta_max, Phi @ theta >= opts.eps, cp.abs(theta) <= opts.bound],
        )

    start = time.perf_counter()
    problem()[1].get_problem_data(cp.SCIPY, canon_backend=cp.SCIPY_CANON_BACKEND)
    t_build = time.perf_counter() - start
    eta, lp = problem()
    start = time.perf_counter()
    S._solve(lp, opts, "benchmark LP")  # as certify.synthesis.cutting_planes does: SciPy's HiGHS
    t_total = time.perf_counter() - start
    t_solver = t_total - t_build  # SciPy's HiGHS reports no solve time of its own

    print(f"LP: {len(D) + len(Phi)} constraints x {len(basis)} coefficients, status {lp.status}, eta = {eta.value:.6g}")
    print(f"rows (basis evaluation): {t_rows:.2f} s")
    print(f"construction (cvxpy canonicalisation alone, SciPy backend): {t_build:.2f} s")
    print(f"solve (HiGHS in SciPy: the wall below less the construction): {t_solver:.2f} s")
    print(f"problem.solve() wall, construction included: {t_total:.2f} s (target <= 60 s)")
    print(
        f"baseline lstsq of the same matrix: {t_base:.3f} s; ratios: HiGHS / baseline {t_solver / t_base:.1f}, "
        f"construction / baseline {t_build / t_base:.1f}"
    )


if __name__ == "__main__":
    main()
