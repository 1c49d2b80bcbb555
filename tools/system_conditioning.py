"""How well conditioned a ``V`` of a system's basis can be (docs/theory.md §10.6): the synthesis's first LP
(certify/systems/synthesis.py, docs/theory.md §10.5) with ``eps <= V <= 1`` at its positivity points instead of
``V >= eps`` alone. A margin ``<= 0`` says that no ``V`` of the basis decreasing at the LP's flow points has
``max V / min V <= 1 / eps`` over the positivity points: a sampled statement about the basis (no Farkas
certificate is checked here), and a lower bound on the ratio the rigorous stage must resolve (its enclosures of
``V`` and ``Vdot`` lose that much relative accuracy where ``V`` is smallest). A diagnostic of a problem, not a
benchmark of the code (benchmarks/ times the engine); tests/test_tools.py runs it.

    .venv/bin/python tools/system_conditioning.py examples/discontinuous_integral.py [--system SYSTEM]
        [--degree 8] [--eps 1e-3,1e-4,1e-5] [--samples 20000] [--seed 0]

``--degree``: the basis of :func:`certify.systems.monomials` of that degree (three factors, exponents on a grid
of 1/6) instead of the system's own.
"""

import argparse
import dataclasses
import time
from fractions import Fraction

import numpy as np

from certify.synthesis.lp import solve_margin_lp
from certify.synthesis.options import SynthesisOptions
from certify.systems import load_system, monomials
from certify.systems.symbolic import SymbolicNamespace, variables
from certify.systems.synthesis import CuttingPlaneLoop


def _with_degree(system, degree: int):
    """``system`` with the monomials of ``degree`` as its basis."""
    basis = monomials(system.weights, degree, factors=3, step=Fraction(1, 6))
    x = variables(list(system.states) + [p.name for p in system.perturbations])
    phis = tuple(basis(tuple(x[: len(system.states)]), SymbolicNamespace()))
    return dataclasses.replace(system, basis=phis, lyapunov_degree=Fraction(degree))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("file")
    p.add_argument("--system", default=None)
    p.add_argument("--degree", type=int, default=None)
    p.add_argument("--eps", default="1e-3,1e-4,1e-5")
    p.add_argument("--samples", type=int, default=20_000)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    system = load_system(args.file, args.system)
    if args.degree is not None:
        system = _with_degree(system, args.degree)
    clock = time.process_time()
    loop = CuttingPlaneLoop(
        system, np.random.default_rng(args.seed), samples=args.samples, positivity_samples=args.samples // 4
    )
    print(f"{system.name}: {len(system.basis)} functions, {len(loop.D)} flow and {len(loop.Phi)} positivity points")
    m = len(loop.Phi)
    for eps in (float(e) for e in args.eps.split(",")):
        opts = SynthesisOptions(bound=1e3, eps=eps)
        rows = (np.vstack([loop.Phi, -loop.Phi]), np.concatenate([np.zeros(m), np.full(m, 1 + eps)]))
        _, eta, _, _, _ = solve_margin_lp(loop.D, np.zeros(len(loop.D)), rows, opts)
        verdict = "a V with max/min <= 1/eps" if eta > 0 else "no V with max/min <= 1/eps at these points"
        print(f"  eps {eps:g}: margin {eta:.4g}: {verdict}")
    print(f"CPU {time.process_time() - clock:.0f} s")


if __name__ == "__main__":
    main()
