"""The super-twisting algorithm with Moreno and Osorio's quadratic Lyapunov function.

Loop (the sliding variable x1 and the integral state x2; weights 2 and 1, degree -1):

    x1' = -k1 sig(x1)^(1/2) + x2,        x2' = -k2 sign(x1)

with k1 = 1.5, k2 = 1.1: the classical setting k1 = 1.5 sqrt(L), k2 = 1.1 L at L = 1, which Seeber and Horn
proved finite-time stable for perturbations |x2'| + ... bounded by L (R. Seeber, M. Horn, "Stability proof for a
well-established super-twisting parameter setting", Automatica 84, 2017, 241-243).

V = zeta^T P zeta with zeta = (sig(x1)^(1/2), x2) and P = (1/2) [[4 k2 + k1^2, -k1], [-k1, 2]], the quadratic
form of J. A. Moreno and M. Osorio ("A Lyapunov approach to second-order sliding mode controllers and
observers", IEEE CDC 2008; "Strict Lyapunov functions for the super-twisting algorithm", IEEE Trans. Automatic
Control 57(4), 2012, 1035-1040), for which Vdot = -|x1|^(-1/2) zeta^T Q zeta with
Q = (k1/2) [[2 k2 + k1^2, -k1], [-k1, 1]]. They bound Vdot <= -gamma V^(1/2) with
gamma = lambda_min(Q) lambda_min(P)^(1/2) / lambda_max(P) (0.0820 here). hostcert certifies the sharp c, the
minimum of -Vdot / V^(1/2) over the sphere, to 1%.

V is not differentiable where x1 = 0 (its gradient holds |x1|^(-1/2)); there x1' = x2 != 0 on the sphere, so
solutions cross that set at isolated instants (docs/theory.md §10.1).

With a perturbation, x2' = -k2 sign(x1) + delta, |delta| <= L (the derivative of a matched perturbation of the
sliding variable): Seeber and Horn prove these gains finite-time stable for L = 1, by another argument. The
Moreno-Osorio V is no proof of that: its Vdot <= -c V^(1/2) holds with c > 0 exactly for
L < L* = min over zeta of zeta^T Q zeta / (|zeta_1| |dV/dx2|) = 0.684058 (`MORENO_OSORIO_PERTURBED`, L = 1, is
refuted at a point). `PERTURBED` synthesises a V of degree 4 from the eight even C^1 monomials of that degree
(exponents on a grid of 1/6) and proves it on the whole sphere for every |delta| <= 1.

Run: certify system examples/super_twisting.py
     certify system examples/super_twisting.py --system PERTURBED
     certify system examples/super_twisting.py --system MORENO_OSORIO_PERTURBED     (refuted, exit 2)
"""

from fractions import Fraction

from certify.systems import define_system, monomials

K1, K2 = Fraction(3, 2), Fraction(11, 10)
HALF = Fraction(1, 2)


def rhs(x, d, xp):
    x1, x2 = x
    delta = d[0] if d else 0
    return [-K1 * xp.sig(x1, HALF) + x2, -K2 * xp.sign(x1) + delta]


def lyapunov(x, xp):
    x1, x2 = x
    zeta1 = xp.sig(x1, HALF)
    p11, p12, p22 = (4 * K2 + K1**2) / 2, -K1 / 2, Fraction(1)
    return p11 * zeta1 * zeta1 + 2 * p12 * zeta1 * x2 + p22 * x2 * x2


LOOP = dict(states={"x1": 2, "x2": 1}, degree=-1, rhs=rhs)  # what the three systems share

SYSTEM = define_system(
    name="super-twisting, k1 = 1.5, k2 = 1.1, Moreno-Osorio V",
    source="Moreno & Osorio, IEEE TAC 57(4) 2012 (V); Seeber & Horn, Automatica 84 2017 (the gains)",
    **LOOP,
    lyapunov=lyapunov,
    lyapunov_degree=2,
)

PERTURBED = define_system(
    name="super-twisting, k1 = 1.5, k2 = 1.1, |delta| <= 1, V of degree 4 synthesised",
    source="Seeber & Horn, Automatica 84 2017 (the gains, stable for |delta| <= 1)",
    **LOOP,
    perturbations={"delta": (-1, 1)},
    basis=monomials((2, 1), 4, step=Fraction(1, 6)),
    lyapunov_degree=4,
)

MORENO_OSORIO_PERTURBED = define_system(
    name="super-twisting, k1 = 1.5, k2 = 1.1, |delta| <= 1, Moreno-Osorio V",
    source=SYSTEM.source,
    **LOOP,
    perturbations={"delta": (-1, 1)},
    lyapunov=lyapunov,
    lyapunov_degree=2,
)
