"""The discontinuous integral ("PID-like") controller of a perturbed double integrator, with a synthesised V.

Loop (position x1, velocity x2, the integral state x3 that estimates the perturbation; weights 3, 2, 1,
degree -1):

    x1' = x2,
    x2' = -k1 sig(x1)^(1/3) - k2 sig(x2)^(1/2) + x3,
    x3' = -k3 sign(x1) + delta,          |delta| <= L,

the controller of J. A. Moreno, "Discontinuous integral control for mechanical systems", 14th International
Workshop on Variable Structure Systems (VSS 2016), arXiv:1511.09139, written in the coordinates where the
perturbation's derivative is `delta`. Gains k1 = 2.7 L^(2/3), k2 = 5.345 L^(1/2), k3 = 1.1 L at L = 1: gains
reported as published for this loop in 2025 (that publication could not be obtained and is not quoted here; its
claims are for its authors to state).

V is synthesised by linear programming from the even C^1 monomials of one degree in these weights, with at most
three factors and exponents on a grid of 1/6 (`monomials`), then proved on the whole sphere for every
perturbation value and every Filippov selection at x1 = 0 (docs/theory.md §10.2, §10.5).

- `NOMINAL` (delta = 0), degree 5, 20 functions: V found and certified.
- `DEGREE_5` (|delta| <= 1), the same 20 functions: no V, a Farkas certificate (the LP's margin is -6.6e-6 at
  20 points; exit 2).
- `SYSTEM` (|delta| <= 1), degree 6, 33 functions: a V that holds at 606 751 fresh sample points (with
  `--fresh 50000`), refuted by the prover's sampler next to x1 = 0, at x = (-0.0010657, -0.038409, -1),
  delta = -1 (exit 2). The perturbed loop is not certified by these bases: an honest limit, not a claim
  about the loop. Every V of degree 6 (or 8) that decreases at the synthesis's points has max V / min V > 1e4
  on the sphere, which the interval enclosures do not resolve in millions of boxes (docs/theory.md §10.6).
  With `--guided-rounds 4` (the prover's points fed back as rows of the synthesis, docs/theory.md §10.5) the
  last V's of seeds 0 and 1 at |delta| <= 1 are no longer refuted, but not proved: with `--seed 1`, sampled
  c = 0.011336 and a certified bound of -4.4560 after 5 019 220 boxes (1448 s of CPU; docs/theory.md §10.6).
  `--regularise margin` gives the same V's (for a V with no fixed term its objective is the sparse LP's, to
  0.1%): at seed 0 the same refutation at x = (0.00064506, 0.042218, 1), delta = 0.96875 (docs/theory.md §10.6).
- `PARTIAL` (|delta| <= 0.95, the same gains), degree 6, 33 functions, carrying its synthesis seed 1: V found
  and certified, min V >= 0.00089064 and c >= 0.013876 (best point 0.014016, within the 1% gap, 2 869 260 boxes;
  333 s of CPU); with `--certificate` the same c, and `certify recheck` confirms it (1 397 274 boxes); with
  `--regularise margin` the same c >= 0.013876 (2 869 324 boxes, 565 s of CPU). The
  largest bound of a bisection at these gains (docs/theory.md §10.6):
  with the default seed degree 5 is certified up to 0.475 and refuted at 0.5, degree 6 up to 0.925 and refuted
  at 0.9375 and 0.95; with seed 1 degree 6 is certified at 0.95 and refuted at 0.975 and at 1. A weaker claim
  than the source's: the gains are designed for |delta| <= L = 1 (they scale with L), and this proves the loop
  for 95% of that perturbation, not for all of it.

Run: certify system examples/discontinuous_integral.py --fresh 50000      (the perturbed loop)
     certify system examples/discontinuous_integral.py --system NOMINAL   (delta = 0)
     certify system examples/discontinuous_integral.py --system DEGREE_5  (no V of degree 5: Farkas)
     certify system examples/discontinuous_integral.py --system PARTIAL   (|delta| <= 0.95: certified)
"""

from fractions import Fraction

from certify.systems import define_system, monomials

L = 1  # the perturbation bound; at L = 1 the gains k1 = 2.7 L^(2/3), k2 = 5.345 L^(1/2), k3 = 1.1 L are exact
K1, K2, K3 = Fraction("2.7"), Fraction("5.345"), Fraction("1.1")
WEIGHTS = {"x1": 3, "x2": 2, "x3": 1}
BASIS = monomials(tuple(WEIGHTS.values()), 5, factors=3, step=Fraction(1, 6))  # 20 functions
BASIS_6 = monomials(tuple(WEIGHTS.values()), 6, factors=3, step=Fraction(1, 6))  # 33 functions
SOURCE = "Moreno, Discontinuous integral control for mechanical systems, VSS 2016 (arXiv:1511.09139); gains of 2025"


def rhs(x, d, xp):
    x1, x2, x3 = x
    delta = d[0] if d else 0
    return [x2, -K1 * xp.sig(x1, Fraction(1, 3)) - K2 * xp.sig(x2, Fraction(1, 2)) + x3, -K3 * xp.sign(x1) + delta]


LOOP = dict(source=SOURCE, states=WEIGHTS, degree=-1, rhs=rhs)  # what the systems share
PARTIAL_BOUND = Fraction(19, 20)  # 0.95: the largest |delta| bound certified at these gains (module docstring)

SYSTEM = define_system(
    name="discontinuous integral control, k = (2.7, 5.345, 1.1), |delta| <= 1, V synthesised",
    perturbations={"delta": (-L, L)},
    basis=BASIS_6,
    lyapunov_degree=6,
    **LOOP,
)

NOMINAL = define_system(
    name="discontinuous integral control, k = (2.7, 5.345, 1.1), delta = 0, V synthesised",
    basis=BASIS,
    lyapunov_degree=5,
    **LOOP,
)

DEGREE_5 = define_system(
    name="discontinuous integral control, |delta| <= 1, 20 monomials of degree 5 (no V among them)",
    perturbations={"delta": (-L, L)},
    basis=BASIS,
    lyapunov_degree=5,
    **LOOP,
)

PARTIAL = define_system(
    name="discontinuous integral control, k = (2.7, 5.345, 1.1), |delta| <= 0.95 (of the design's 1), V synthesised",
    perturbations={"delta": (-PARTIAL_BOUND, PARTIAL_BOUND)},
    basis=BASIS_6,
    lyapunov_degree=6,
    synthesis={"seed": 1},  # the seed whose V is certified at 0.95 (the default seed's is refuted there)
    **LOOP,
)
