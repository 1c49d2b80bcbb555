"""Every condition of the theorems, written once over the array namespace (docs/theory.md §2-5).

A condition takes what the controller gives at points of a sphere -- :class:`~controllers.hong.ControllerTerms`
on the sphere of ``R^r``, :class:`~controllers.host.HostTerms` on that of ``R^{r+1}`` -- and returns an array
over the same namespace: float64 for the sampled stage, the synthesis, the tuning and the simulations,
50-digit mpmath to confirm counterexamples, intervals for the proofs. The paper's constants are extrema of
these over the sphere; each ratio is homogeneous of degree 0, each inequality of one degree, so the sphere
decides them everywhere (docs/theory.md §0).

The Theorem 1 functions accept anything with the pieces linear in ``A`` (``W(A) = A P - Q``,
``Wdot(A) = A a + b``): the closed-loop :class:`~controllers.host.HostTerms`, or the sampled stage's
:class:`~certify.sampled.extrema.LyapunovPieces`.

Plant-level numbers (the drift coefficient of Theorem 3, ``Phi`` of Proposition 1, the reset jump and the
margin of condition (R), the settling-time bound) are computed in exact rational arithmetic from their float
operands and rounded to the float on the safe side: upward for a coefficient or a bound that a larger value only
weakens, downward for the margin of (R) (upward with ``upper=True``, for a refutation) (docs/theory.md §6.10).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields
from fractions import Fraction

import numpy as np

from controllers.arith.floats import numpy_namespace
from controllers.arith.interval import Interval
from controllers.arith.powers import up_float
from controllers.host import HostGains
from controllers.plants import PlantBounds

__all__ = [
    "Perturbation",
    "control_parts",
    "decay_parts",
    "decrease_parts",
    "flow_slack",
    "h1_cap_parts",
    "h1_parts",
    "positivity_parts",
    "xi_gain_parts",
    "Theorem",
    "decay_ratio",
    "decrease_ratio",
    "flow_inequality",
    "flow_margin",
    "h1_inequality",
    "h1_ratio",
    "h2_product",
    "h3_inequality",
    "lambda0",
    "per_W23",
    "positivity_ratio",
    "down_float",
    "prop1_Phi",
    "quotient_up",
    "rational",
    "reset_jump",
    "reset_margin",
    "settling_time_bound",
    "theorem3_drift",
    "W23",
    "control_ratio",
    "xi_gain_ratio",
]

_1_2 = Fraction(1, 2)


# -- hypotheses H1-H3 of Theorem 1, on the sphere of R^r (docs/theory.md §2) -------------------------------


def h1_parts(t, xp=numpy_namespace):
    """``(-V1dot, V1^{1/2})``: ``c`` is the minimum of their quotient over the sphere."""
    return -t.V1dot, xp.pow_abs(t.V1, _1_2)


def h1_ratio(t, xp=numpy_namespace):
    """``V1dot / V1^{1/2}``: negative where H1 holds; ``c = min_S (-h1_ratio)``."""
    num, den = h1_parts(t, xp)
    return -(num / den)


def h1_inequality(t, c: float, xp=numpy_namespace):
    """``V1dot + c V1^{1/2}``: H1 with rate ``c`` is ``<= 0`` on the sphere."""
    return t.V1dot + c * xp.pow_abs(t.V1, _1_2)


def h2_product(controller, t, xp=numpy_namespace):
    """``d_r V1 u0`` in the controller's factored form: H2 is ``<= 0`` on the sphere (the paper's Theorem 1
    (ii) has the sign reversed, docs/theory.md §9.2)."""
    return controller.drV1_u0(t, xp)


def h3_inequality(t, v1: float, xp=numpy_namespace):
    """``|d_r V1| - v1``: H3 with bound ``v1`` is ``<= 0`` on the sphere."""
    return xp.abs(t.drV1) - v1


# -- Theorem 1: W = A V^{3/2} - z_r xi, on the sphere of R^{r+1} (paper (3), docs/theory.md §2) ------------


def positivity_parts(h, xp=numpy_namespace):
    """``(z_r xi, V^{3/2})``, the parts of :func:`positivity_ratio`."""
    return h.Q, h.P


def positivity_ratio(h, xp=numpy_namespace):
    """``z_r xi / V^{3/2}``: ``W > 0`` on the sphere iff ``A`` exceeds its maximum ``A_pos``."""
    num, den = positivity_parts(h, xp)
    return num / den


def decrease_parts(h, xp=numpy_namespace):
    """``(b, -a)``, the parts of :func:`decrease_ratio`."""
    return h.b, -h.a


def decrease_ratio(h, xp=numpy_namespace):
    """``b / (-a)`` where ``a < 0``: ``Wdot = A a + b < 0`` there iff ``A`` exceeds it; its maximum is ``A_dec``."""
    num, den = decrease_parts(h, xp)
    return num / den


def h1_cap_parts(h, c: float, xp=numpy_namespace):
    """``(b, (3/2) c V^{1/2} V1^{1/2})``: with H1's ``c``, ``a <= -(3/2) c V^{1/2} V1^{1/2}``, so ``Wdot < 0``
    wherever ``A`` exceeds their quotient; ``A_c`` is its maximum (the proof of Theorem 1, docs/theory.md §6.8)."""
    return h.b, xp.const(Fraction(3, 2)) * xp.const(Fraction(c)) * h.sqrtV * xp.pow_abs(h.chain.V1, _1_2)


def W23(h, A: float, xp=numpy_namespace):
    """``W^{2/3} = |cbrt(W)|^2``, the right-hand side's power in ``Wdot <= -d W^{2/3}``."""
    return xp.pow_abs(xp.cbrt(h.W(A)), 2)


def decay_parts(h, A: float, xp=numpy_namespace):
    """``(-Wdot, W^{2/3})``, the parts of :func:`decay_ratio`."""
    return -h.Wdot(A), W23(h, A, xp)


def decay_ratio(h, A: float, xp=numpy_namespace):
    """``-Wdot / W^{2/3}``: ``d(A)`` is its minimum over the sphere."""
    num, den = decay_parts(h, A, xp)
    return num / den


def flow_margin(h, A: float, decay: float, xp=numpy_namespace):
    """``(-Wdot - d' W^{2/3}) / W^{2/3}``: the slack of the decay ``d'`` in units of ``W^{2/3}``, which the
    perturbation terms (also divided by ``W^{2/3}``) may use up (docs/theory.md §3-5)."""
    w23 = W23(h, A, xp)
    return (-h.Wdot(A) - decay * w23) / w23


def xi_gain_parts(h, A: float, xp=numpy_namespace):
    """``(|d_xi W|, W^{2/3})``, the parts of :func:`xi_gain_ratio`."""
    return xp.abs(h.dxi_W(A, xp)), W23(h, A, xp)


def xi_gain_ratio(h, A: float, xp=numpy_namespace):
    """``|d_xi W| / W^{2/3}``: its maximum is ``c2`` (reset jumps, Theorem 3), and ``phi* = min flow_margin /
    xi_gain_ratio`` (Theorem 2)."""
    num, den = xi_gain_parts(h, A, xp)
    return num / den


def control_parts(h, A: float, xp=numpy_namespace):
    """``(kP |u0| + |xi|, W^{1/3})``, the parts of :func:`control_ratio`."""
    return h.gains.kP * xp.abs(h.chain.u0) + xp.abs(h.xi), xp.cbrt(h.W(A))


def control_ratio(h, A: float, xp=numpy_namespace):
    """``(kP |u0| + |xi|) / W^{1/3}`` (degree 0): with ``K`` its maximum, ``kP |u0(y)| + |xi| <= K W^{1/3}``
    everywhere, and ``W`` does not grow along the flow, so the control stays below ``K W(x0)^{1/3}`` plus
    the perturbation part (paper Remark 3, made quantitative: docs/theory.md §5.2)."""
    num, den = control_parts(h, A, xp)
    return num / den


class Theorem(enum.StrEnum):
    """Which flow condition: the nominal one of Theorem 1, or that of a perturbed plant."""

    THEOREM1 = "theorem1"
    THEOREM2 = "theorem2"
    THEOREM3 = "theorem3"
    PROP1 = "prop1"


@dataclass(frozen=True)
class Perturbation:
    """The perturbation part of a flow condition ``Wdot + d' W^{2/3} + load <= 0`` (docs/theory.md §3-5).

    ``rho``: the plant's relative spread ``(gamma_M - gamma_m)/(gamma_M + gamma_m)`` (Theorem 3, Proposition 1).
    ``drift``: the coefficient of ``|d_xi W|``: Theorem 2 ``phibar / lambda`` (``phi*`` at ``lambda0``),
    Theorem 3 :func:`theorem3_drift`, Proposition 1 ``Phi / lambda`` (:func:`prop1_Phi`).
    """

    theorem: Theorem = Theorem.THEOREM1
    rho: float = 0.0
    drift: float = 0.0

    def gain(self, terms, gains: HostGains):
        """The coefficient of ``rho`` among the perturbation ``terms`` (``h.theorem3_terms``, ``h.prop1_terms``, or
        those divided by ``W^{2/3}``, :func:`per_W23`): Theorem 3 ``kP |d_r W u0| + kI |d_xi W d_r V1|``,
        Proposition 1 ``|d_r W (kP u0 + xi)|``."""
        if self.theorem is Theorem.THEOREM3:
            return gains.kP * terms.gain + gains.kI * terms.integral
        return terms.gain

    def load(self, h, A: float, gains: HostGains, xp=numpy_namespace):
        """The perturbation terms at the points of ``h``, weighted by their coefficients."""
        if self.theorem is Theorem.THEOREM1:
            return None
        if self.theorem is Theorem.THEOREM2:
            return self.drift * xp.abs(h.dxi_W(A, xp))
        t = h.theorem3_terms(A, xp) if self.theorem is Theorem.THEOREM3 else h.prop1_terms(A, xp)
        # rho times the gain, not (rho kP) and (rho kI): over intervals, a float product of the coefficients
        # would be rounded, not enclosed
        return self.rho * self.gain(t, gains) + self.drift * t.drift


def per_W23(terms, w23):
    """The perturbation terms (``Theorem3Terms``, ``Prop1Terms``) each divided by ``W^{2/3}`` (the sampled stage's
    flow conditions, docs/theory.md §3-5)."""
    return type(terms)(**{f.name: getattr(terms, f.name) / w23 for f in fields(terms)})


def flow_inequality(h, A: float, decay: float, perturbation: Perturbation = Perturbation(), xp=numpy_namespace):
    """``Wdot + d' W^{2/3} + load``: the flow condition holds where it is ``<= 0``."""
    g = h.Wdot(A) + decay * W23(h, A, xp)
    load = perturbation.load(h, A, h.gains, xp)
    return g if load is None else g + load


def flow_slack(h, A: float, decay: float, perturbation: Perturbation = Perturbation(), xp=numpy_namespace):
    """``-(Wdot + d' W^{2/3} + load)``: what the flow condition leaves, ``>= 0`` where it holds; the numerator
    of ``phi*``, of the flow margins ``m`` and ``m'``, of ``1/lambda0`` and of ``Phi*`` (docs/theory.md §3-5)."""
    return -flow_inequality(h, A, decay, perturbation=perturbation, xp=xp)


# -- plant-level numbers, rounded on the safe side (docs/theory.md §3-5, §6.10) -------------------------------


def rational(x) -> Fraction:
    """The exact rational value of a float (or an int)."""
    return Fraction(float(x))


def down_float(q: Fraction) -> float:
    """The greatest float ``<= q``."""
    return -up_float(-q)


def theorem3_drift(plant: PlantBounds, kI: float, v1: float, reset_period: float, time_scale: float = 1.0) -> float:
    """``(phibar + kI v1 h gammabar / gamma_d) / lambda``, rounded up: the coefficient of ``|d_xi W|`` in (F) at scale
    ``lambda`` (paper (9) with ``gammabar``, which the paper's ``lambda0`` omits, docs/theory.md §9.5)."""
    gamma_d = (rational(plant.gamma_M) + rational(plant.gamma_m)) / 2
    drift = (
        rational(plant.phibar)
        + rational(kI) * rational(v1) * rational(reset_period) * rational(plant.gammabar) / gamma_d
    )
    return up_float(drift / rational(time_scale))


def prop1_Phi(plant: PlantBounds) -> float:
    """``Phi = gamma_d (phibar gamma_M + phi_M gammabar) / gamma_m^2``, rounded up; the coefficient of ``|d_xi W|`` in
    Proposition 1's flow condition is ``Phi / lambda``."""
    gamma_d = (rational(plant.gamma_M) + rational(plant.gamma_m)) / 2
    return up_float(
        gamma_d
        * (rational(plant.phibar) * rational(plant.gamma_M) + rational(plant.phi_M) * rational(plant.gammabar))
        / rational(plant.gamma_m) ** 2
    )


def _jump(plant: PlantBounds, kI: float, v1: float, reset_period: float) -> Fraction:
    gamma_d = (rational(plant.gamma_M) + rational(plant.gamma_m)) / 2
    return rational(plant.gamma_M) / gamma_d * rational(kI) * rational(v1) * rational(reset_period)


def reset_jump(plant: PlantBounds, kI: float, v1: float, reset_period: float = 1.0) -> float:
    """``(gamma_M / gamma_d) kI v1 h``, rounded up: the bound on ``|Delta xi|`` at a reset of Theorem 3."""
    return up_float(_jump(plant, kI, v1, reset_period))


def reset_margin(
    decay: float, c2: float, plant: PlantBounds, kI: float, v1: float, share: float = 1.0, upper: bool = False
) -> float:
    """``m_R = share d' - c2 (gamma_M / gamma_d) kI v1``: condition (R) holds iff it is positive. ``share = 1``
    is the net decrease of ``W^{1/3}`` over a reset period; the paper's margin (the jump at most half the fall)
    is ``share = 1/2`` (docs/theory.md §4). Rounded down (a lower bound of the true margin when ``c2`` and ``v1``
    are upper bounds of theirs), or up with ``upper`` (an upper bound when they are values attained at points)."""
    exact = rational(share) * rational(decay) - rational(c2) * _jump(plant, kI, v1, 1.0)
    return up_float(exact) if upper else down_float(exact)


def quotient_up(num: float, den: float) -> float:
    """``num / den`` rounded up (``den > 0``): :func:`lambda0` and the like, where larger is safe."""
    return up_float(rational(num) / rational(den))


def lambda0(drift, phi_star, *, certified: bool):
    """``lambda0 = drift / phi*``, the least time scale whose perturbation ``drift / lambda`` the flow condition's
    ``phi*`` covers (paper (6), (9); docs/theory.md §3-5): Theorem 2 ``phibar / phi*``, Proposition 1
    ``Phi / Phi*``, Theorem 3 ``1 / (1/lambda0)`` (its drift at ``lambda = 1`` is in the minimised ratio).
    ``certified``: ``phi*`` a certified lower bound, the quotient rounded up in exact rationals
    (:func:`quotient_up`); else the float quotient of sampled values, elementwise on arrays."""
    return quotient_up(drift, phi_star) if certified else drift / phi_star


def settling_time_bound(root0, decay: float, time_scale: float = 1.0):
    """``T <= 3 W(x0)^{1/3} / (d' lambda)`` from ``root0 = W(x0)^{1/3}`` of the scaled initial extended state
    (integrating ``Wdot <= -d' W^{2/3}`` in scaled time, docs/theory.md §2-3), rounded up (outward interval
    arithmetic; a root that is not finite stays as it is); elementwise on arrays."""
    root0 = np.asarray(root0, dtype=float)
    finite = np.isfinite(root0)
    root = Interval.point(np.where(finite, root0, 0.0))
    bound = np.where(finite, (root * 3.0 / (Interval.point(np.asarray(float(decay))) * float(time_scale))).hi, root0)
    return bound if bound.ndim else float(bound)
