"""Synthesised Lyapunov functions ``V = F(z_1..z_{r-1}) + W_r`` for a base controller (docs/theory.md §1.3).

``F = sum_k theta_k phi_k`` is a combination of homogeneous functions of
``z_1..z_{r-1}`` of Hong's degree ``m = B = beta_0 + 1`` (docs/theory.md §1.1):

- :class:`LevelTerm`: Hong's ``W_k`` (``k <= r-1``), with the controller's
  gains or with other *virtual* gains ``l'_1..l'_{k-1}``; its gradient is the
  fused reverse accumulation of :meth:`controllers.hong.Levels.level`;
- :class:`Monomial`: ``prod_i f_i(z_i)``, ``f_i = |z_i|^{a_i}`` or
  ``sig(z_i)^{a_i}``, with ``sum_i a_i p_i = m``; every exponent is ``0``,
  ``>= 1`` for ``sig`` or ``> 1`` for ``|.|``, so ``phi`` is C^1.

``W_r`` is the base controller's last term, the only one with ``z_r``, so
``d_r V = w_r`` and H2 (``d_r V1 u0 = V^{lam-1} w_r u0 <= 0``) holds by
construction. ``V1 = V^lam / lam`` with Hong's ``lam = p_r / m``
(degree ``2 p_{r+1}``). Everything is written over the array namespace, so
the sampler, the branch-and-bound and the simulation use it unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from itertools import combinations

from controllers.arith.floats import numpy_namespace

from .chain_monomials import ChainMonomial, ChainPoint, chain_monomials
from .hong import ControllerTerms, Levels
from .validation import InvalidParameterError

__all__ = [
    "FAMILIES",
    "Family",
    "LevelTerm",
    "Monomial",
    "Synthesised",
    "default_basis",
    "error_basis",
    "family",
    "flow_rows",
    "free_basis",
    "smallest_family",
]


@dataclass(frozen=True)
class LevelTerm:
    """Hong's ``W_k`` of order ``r`` with virtual gains ``l'_1..l'_{k-1}`` (degree ``m``, ``>= 0``)."""

    r: int
    k: int
    gains: tuple = ()

    @cached_property
    def _levels(self) -> Levels:
        return Levels(self.r, tuple(self.gains) + (1.0,) * (self.r - len(self.gains)))

    @property
    def name(self) -> str:
        return f"W_{self.k}" + (f"(l' = {', '.join(f'{g:g}' for g in self.gains)})" if self.gains else "")

    even = True  # Hong's W_k, whatever its gains, is even (docs/theory.md §6.6)

    def spec(self) -> dict:
        return {"kind": "level", "k": self.k, "gains": list(self.gains)}

    def evaluate(self, z, xp):
        """``(phi, (d_1 phi, ..., d_{r-1} phi))`` at ``z`` (at least ``k`` components)."""
        value, grad = self._levels.level(tuple(z), self.k, xp)
        zero = xp.const(0) * z[0]
        return value, tuple(grad) + (zero,) * (self.r - 1 - self.k)


@dataclass(frozen=True)
class Monomial:
    """``prod_i f_i(z_i)`` with ``f_i = sig(z_i)^{a_i}`` (``odd[i]``) or ``|z_i|^{a_i}``."""

    exponents: tuple  # Fractions a_1..a_{r-1}
    odd: tuple  # bools

    @property
    def name(self) -> str:
        parts = [
            f"{'sig' if o else 'abs'}(z{i + 1})^{a}" for i, (a, o) in enumerate(zip(self.exponents, self.odd)) if a != 0
        ]
        return " ".join(parts)

    @property
    def even(self) -> bool:
        """``phi(-z) = phi(z)``: an even number of ``sig`` factors (otherwise ``phi(-z) = -phi(z)``)."""
        return sum(o for a, o in zip(self.exponents, self.odd) if a != 0) % 2 == 0

    def spec(self) -> dict:
        return {"kind": "monomial", "exponents": [str(a) for a in self.exponents], "odd": list(self.odd)}

    def evaluate(self, z, xp):
        factors, slopes = [], []
        for zi, a, o in zip(z, self.exponents, self.odd):
            if a == 0:
                factors.append(None)
                slopes.append(None)
                continue
            factors.append(xp.sig(zi, a) if o else xp.pow_abs(zi, a))
            # d/dz sig(z)^a = a |z|^{a-1}; d/dz |z|^a = a sig(z)^{a-1}.
            slopes.append(xp.const(a) * (xp.pow_abs(zi, a - 1) if o else xp.sig(zi, a - 1)))
        n = len(self.exponents)
        zero = xp.const(0) * z[0]
        value = _product([f for f in factors if f is not None], xp, z[0])
        grad = []
        for j in range(n):
            if factors[j] is None:
                grad.append(zero)
            else:
                grad.append(
                    _product([slopes[j]] + [f for i, f in enumerate(factors) if i != j and f is not None], xp, z[0])
                )
        return value, tuple(grad)


def _product(items, xp, like):
    out = xp.const(1) + xp.const(0) * like
    for x in items:
        out = out * x
    return out


def _from_spec(base: Levels, i: int, spec) -> LevelTerm | Monomial | ChainMonomial:
    """Basis function ``i`` of a spec read back (a certificate, a checkpoint, a user's file), refused in one line
    naming it unless it is one of the families': Hong's ``W_k`` (``1 <= k <= r-1``, ``k-1`` positive virtual gains),
    a C^1 monomial in ``z_1..z_{r-1}`` of Hong's degree ``m``, ``sum_i a_i p_i = m``, or a chain monomial of degree
    ``m`` (:func:`_chain_from_spec`; the charts and the degree-0 argument assume ``V`` homogeneous of that degree,
    docs/theory.md §1.3, §1.4, §6.9)."""
    r, p, m = base.r, base.weights.p, base.exponents.degree
    where = f"`lyapunov.basis[{i}]`"
    kind = spec.get("kind") if isinstance(spec, dict) else None
    if kind == "level":
        k, gains = spec.get("k"), spec.get("gains")
        if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= r - 1:
            raise InvalidParameterError(f"{where}: W_k needs an integer k in [1, {r - 1}] (r = {r}), got {k!r}")
        if not isinstance(gains, list) or len(gains) != k - 1:
            raise InvalidParameterError(f"{where}: W_{k} needs k - 1 = {k - 1} virtual gains, got {gains!r}")
        if not all(isinstance(g, (int, float)) and not isinstance(g, bool) and 0 < g < float("inf") for g in gains):
            raise InvalidParameterError(f"{where}: the virtual gains of W_{k} must be positive finite numbers")
        return LevelTerm(r, k, tuple(float(g) for g in gains))
    if kind == "chain":
        return _chain_from_spec(base, where, spec)
    if kind != "monomial":
        raise InvalidParameterError(f"{where}: `kind` must be level, monomial or chain, got {kind!r}")
    exponents, odd = spec.get("exponents"), spec.get("odd")
    if not isinstance(exponents, list) or not isinstance(odd, list) or not len(exponents) == len(odd) == r - 1:
        raise InvalidParameterError(f"{where}: a monomial needs r - 1 = {r - 1} exponents and as many `odd` flags")
    try:
        exps = tuple(Fraction(a) for a in exponents if isinstance(a, str))
    except (ValueError, ZeroDivisionError):
        exps = ()
    if len(exps) != r - 1 or not all(isinstance(o, bool) for o in odd):
        raise InvalidParameterError(f"{where}: exponents must be rationals written as strings, `odd` booleans")
    term = Monomial(exps, tuple(odd))
    for a, o in zip(exps, odd):
        if a != 0 and not (a >= 1 if o else a > 1):
            raise InvalidParameterError(f"{where}: {term.name} is not C^1 ({'sig' if o else 'abs'}(.)^{a})")
    degree = sum(a * w for a, w in zip(exps, p))
    if degree != m:
        raise InvalidParameterError(
            f"{where}: {term.name or '1'} has degree sum_i a_i p_i = {degree}, not Hong's m = {m} (r = {r})"
        )
    return term


def _chain_from_spec(base: Levels, where: str, spec: dict) -> ChainMonomial:
    """A chain monomial read back: factors ``[kind, k, a, odd]`` with ``z_k`` (``1 <= k <= r``) or ``w_k``
    (``2 <= k <= r``, not ``w_r`` of a switching last level), ``a`` a rational written as a string, ``odd`` a
    boolean, each factor C^1, and degree ``m`` (docs/theory.md §1.4)."""
    r, m = base.r, base.exponents.degree
    factors = spec.get("factors")
    if not isinstance(factors, list) or not factors:
        raise InvalidParameterError(f"{where}: a chain monomial needs a nonempty list of factors")
    out = []
    for f in factors:
        if not (isinstance(f, list) and len(f) == 4 and f[0] in ("z", "w") and isinstance(f[2], str)):
            raise InvalidParameterError(f"{where}: a factor is [kind z or w, k, exponent as a string, odd], got {f!r}")
        kind, k, a, odd = f
        top = r - 1 if kind == "w" and base.switching else r
        if isinstance(k, bool) or not isinstance(k, int) or not (2 if kind == "w" else 1) <= k <= top:
            raise InvalidParameterError(f"{where}: no chain variable {kind}_{k} at r = {r}")
        try:
            exponent = Fraction(a)
        except (ValueError, ZeroDivisionError):
            raise InvalidParameterError(f"{where}: the exponent {a!r} is no rational") from None
        if not isinstance(odd, bool):
            raise InvalidParameterError(f"{where}: `odd` must be a boolean, got {odd!r}")
        out.append((kind, k, exponent, odd))
    term = ChainMonomial(tuple(out))  # refuses a factor that is not C^1
    if term.degree(base) != m:
        raise InvalidParameterError(f"{where}: {term.name} has degree {term.degree(base)}, not Hong's m = {m}")
    return term


def default_basis(
    base: Levels, scales=(Fraction(1, 4), Fraction(1, 2), 1, 2, 4), grid=(Fraction(0), Fraction(1, 2), Fraction(1))
) -> tuple:
    """The default family for ``base`` (docs/theory.md §1.3): Hong's ``W_k`` with the controller's gains and
    with virtual gains ``s l_{k-1}`` (``s`` in ``scales``), and every even C^1 monomial of degree ``m`` in one or
    two of ``z_1..z_{r-1}`` whose exponents sit on ``grid`` (fractions of their admissible range). Odd monomials
    are left out: the closed loop commutes with ``z -> -z``, so the even part of any ``V`` of the family keeps its
    margin, and an even ``V`` lets the proofs cover half the sphere (docs/theory.md §1.3, §6.6)."""
    r, p, m = base.r, base.weights.p, base.exponents.degree
    n = r - 1
    if n == 0:
        return ()  # r = 1: V = W_1 = |z_1|^{3/2} / (3/2), nothing to synthesise
    terms = [LevelTerm(r, 1)]
    for k in range(2, r):
        own = tuple(base.gains[: k - 1])
        for s in scales:
            terms.append(LevelTerm(r, k, own[:-1] + (float(s * own[-1]),)))
    seen = set()

    def add(exps, odd):
        if any((a == 1 and not o) for a, o in zip(exps, odd) if a != 0):
            return  # |z|^1 is not C^1
        key = (exps, odd)
        if Monomial(exps, odd).even and key not in seen:
            seen.add(key)
            terms.append(Monomial(exps, odd))

    for i in range(n):
        exps = tuple(m / p[i] if j == i else Fraction(0) for j in range(n))
        for o in (True,) if i == 0 else (False, True):  # |z_1|^m = m W_1
            add(exps, tuple(o if j == i else False for j in range(n)))
    for i, j in combinations(range(n), 2):
        top = (m - p[j]) / p[i]  # a_i in [1, top] keeps a_j = (m - a_i p_i) / p_j >= 1
        if top < 1:
            continue
        for t in grid:
            ai = 1 + t * (top - 1)
            aj = (m - ai * p[i]) / p[j]
            exps = tuple(ai if x == i else aj if x == j else Fraction(0) for x in range(n))
            for oi in (False, True):
                for oj in (False, True):
                    add(exps, tuple(oi if x == i else oj if x == j else False for x in range(n)))
    return tuple(terms)


def error_basis(base: Levels, grid: int = 3) -> tuple:
    """The family ``errors`` (docs/theory.md §1.4): :func:`default_basis` and the chain monomials of
    ``z_1..z_{r-1}`` and the errors ``w_2..w_{r-1}`` in up to three factors, exponents in steps of ``1/grid`` of
    their range (:func:`chain_monomials`), but those of the states alone in one or two factors. ``d_r V = w_r``
    still: H2 by construction."""
    r = base.r
    variables = [("z", k) for k in range(1, r)] + [("w", k) for k in range(2, r)]
    extra = tuple(
        phi
        for phi in chain_monomials(base, variables, grid=grid)
        if len(phi.factors) == 3 or any(f[0] == "w" for f in phi.factors)
    )
    return default_basis(base) + extra


def free_basis(base: Levels, grid: int = 3) -> tuple:
    """The family ``free`` (docs/theory.md §1.4): :func:`error_basis` and the chain monomials that hold ``z_r``, or
    ``w_r`` for Hong's continuous last level, in up to three factors. ``d_r V`` is no longer ``w_r``: H2 is not
    by construction, and is checked like any other hypothesis. (At r = 4, ``l = (1, 1, 4, 8)``, exponents in
    halves of their range gave the LP no positive margin; thirds did.)"""
    r = base.r
    variables = [("z", k) for k in range(1, r + 1)] + [("w", k) for k in range(2, r if base.switching else r + 1)]
    extra = tuple(phi for phi in chain_monomials(base, variables, grid=grid) if phi.uses_last(r))
    return error_basis(base, grid) + extra


@dataclass(frozen=True)
class Family:
    """A family of synthesised ``V`` (docs/theory.md §1.3, §1.4): its basis and whether ``V = F(z_1..z_{r-1}) + W_r``
    (``separable``: then ``d_r V = w_r``, H2 holds by construction, and ``V > 0`` iff ``F > 0`` on the sphere of
    ``R^{r-1}``); ``eps``: for a family that is not, the least ``eps`` of its positivity rows ``V >= eps``;
    ``state_charts``: ``V > 0`` and H3 are proved on charts of ``z``, not of the errors (docs/theory.md §6.5)."""

    name: str
    basis: Callable[[Levels], tuple]
    separable: bool
    summary: str
    eps: float | None = None  # the least positivity floor asked of V at points of the sphere of R^r, if any
    state_charts: bool = False


# The free V is asked to be >= 0.05 on the cube's faces: at r = 4, l = (1, 1, 4, 8), V >= 10^-3 let the LP take V
# down to 8e-4 somewhere, which the prover could not show positive in 32.6 M boxes (the LP's decay rate there:
# 0.2896 with 10^-3, 0.2893 with 0.05; Hong's own V0 is 6e-4 at its least on the faces). Its monomials of z_r are
# only Hoelder where z_r = 0, a curved surface in error coordinates: V > 0 and H3 are proved on charts of z (§6.5).
_FREE = dict(eps=0.05, state_charts=True)
FAMILIES = {
    f.name: f
    for f in (
        Family("energies", default_basis, True, "Hong's W_k with virtual gains and monomials of z_1..z_{r-1}"),
        Family("errors", error_basis, True, "energies and monomials of z_1..z_{r-1}, w_2..w_{r-1}"),
        Family("free", free_basis, False, "errors and monomials holding z_r or w_r (no H2 by construction)", **_FREE),
    )
}


def family(name: str) -> Family:
    """The family called ``name`` (one of :data:`FAMILIES`)."""
    try:
        return FAMILIES[name]
    except KeyError:
        raise InvalidParameterError(f"`family` must be one of {', '.join(FAMILIES)}, got {name!r}.") from None


def smallest_family(basis, r: int) -> str:
    """The first family of :data:`FAMILIES` whose kinds of terms hold ``basis``: ``free`` if a term holds ``z_r``
    or ``w_r``, ``errors`` if one is a chain monomial, else ``energies`` (the label of a ``V`` read back without
    one, docs/theory.md §1.4)."""
    if any(_uses_last(phi, r) for phi in basis):
        return "free"
    return "errors" if any(isinstance(phi, ChainMonomial) for phi in basis) else "energies"


def _term(phi, point: ChainPoint, xp):
    """``(phi, (d_1 phi, ..., d_r phi), d_r phi u0 or None)`` at the point: the terms of ``z_1..z_{r-1}`` have
    ``d_r phi = 0``."""
    r = point.r
    if isinstance(phi, ChainMonomial):
        value, grad = phi.evaluate(point)
        return value, grad, (phi.last_flow(point) if phi.uses_last(r) else None)
    value, grad = phi.evaluate(point.z[: r - 1], xp)
    return value, tuple(grad) + (point.zero,), None


def _flow(grad, z, last):
    """``sum_{j<r} d_j phi z_{j+1}`` (+ ``d_r phi u0``): the contribution of ``phi`` to ``Vdot``."""
    f = grad[0] * z[1]
    for j in range(1, len(z) - 1):
        f = f + grad[j] * z[j + 1]
    return f if last is None else f + last


def flow_rows(base: Levels, basis, z, xp=numpy_namespace, switch=None):
    """What the synthesis LP needs at ``z`` (components): per basis function ``phi_k`` its value and ``Vdot``
    contribution ``sum_{j<r} d_j phi_k z_{j+1} + d_r phi_k u0``, and the fixed part ``W_r`` with
    ``sum_{j<r} d_j W_r z_{j+1} + w_r u0``. Returns ``(values, flows, W_r, flow_r)``."""
    r = base.r
    z, v, w, top, grad_r = base.last_level(z, xp, switch)
    flow_r = top.flow
    for j in range(r - 1):
        flow_r = grad_r[j] * z[j + 1] + flow_r
    point = ChainPoint(base, z, v, w, top=top, xp=xp)
    values, flows = [], []
    for phi in basis:
        value, grad, last = _term(phi, point, xp)
        values.append(value)
        flows.append(_flow(grad, z, last))
    return values, flows, top.W, flow_r


class Synthesised:
    """The base controller with ``V1`` replaced by ``(sum_k theta_k phi_k + W_r)^lam / lam`` (docs/theory.md §1.3).

    Same interface as the controllers (``terms``, ``feedback``, ``u0``): the feedback ``u0`` is the
    base controller's; only the Lyapunov function changes. ``family``: the name of the family of
    :data:`FAMILIES` the basis comes from (read back, it must hold the basis: :func:`smallest_family`).
    """

    lyapunov = "synthesised"

    def __init__(self, base: Levels, basis, theta, family: str = "energies"):
        if len(basis) != len(theta):
            raise InvalidParameterError(
                f"`theta` must have one coefficient per basis function ({len(basis)}), got {len(theta)}."
            )
        self.base = base
        self.basis = tuple(basis)
        self.theta = tuple(float(t) for t in theta)
        self.family = family
        self.name, self.r, self.gains, self.switching = base.name, base.r, base.gains, base.switching
        self.weights, self.exponents = base.weights, base.exponents

    def __repr__(self):
        return f"Synthesised({self.base!r}, {len(self.basis)} basis functions)"

    @property
    def mirror_symmetric(self) -> bool:
        """``V(-z) = V(z)``: the base controller's symmetry and only even basis functions with a nonzero
        coefficient (docs/theory.md §6.6)."""
        return self.base.mirror_symmetric and all(phi.even for phi, t in zip(self.basis, self.theta) if t != 0)

    @property
    def state_charts(self) -> bool:
        """``V > 0`` and H3 are proved on charts of ``z`` (its family's :attr:`Family.state_charts`)."""
        return family(self.family).state_charts

    @property
    def h2_by_construction(self) -> bool:
        """``d_r V = w_r``: no basis function with a nonzero coefficient depends on ``z_r`` (docs/theory.md §1.3)."""
        return not any(_uses_last(phi, self.r) for phi, t in zip(self.basis, self.theta) if t != 0)

    def spec(self) -> dict:
        return {
            "family": self.family,
            "basis": [phi.spec() for phi in self.basis],
            "names": [phi.name for phi in self.basis],
            "theta": list(self.theta),
        }

    @classmethod
    def from_spec(cls, base: Levels, spec: dict) -> Synthesised:
        """The ``V`` of :meth:`spec`, every basis function checked (:func:`_from_spec`), ``theta`` finite and
        ``names`` (when given) those of the basis."""
        basis, theta = spec.get("basis"), spec.get("theta")
        if not isinstance(basis, list) or not isinstance(theta, list):
            raise InvalidParameterError("`lyapunov` needs the lists `basis` and `theta`")
        terms = tuple(_from_spec(base, i, s) for i, s in enumerate(basis))
        for i, t in enumerate(theta):
            if isinstance(t, bool) or not isinstance(t, (int, float)) or not abs(t) < float("inf"):
                raise InvalidParameterError(f"`lyapunov.theta[{i}]` must be a finite number, got {t!r}")
        names = spec.get("names")
        if names is not None and list(names) != [phi.name for phi in terms]:
            raise InvalidParameterError("`lyapunov.names` are not the names of its basis functions")
        least = smallest_family(terms, base.r)
        name = spec.get("family", least)
        if name not in FAMILIES:
            raise InvalidParameterError(f"`lyapunov.family` must be one of {', '.join(FAMILIES)}, got {name!r}")
        if list(FAMILIES).index(name) < list(FAMILIES).index(least):
            raise InvalidParameterError(f"`lyapunov.family` is {name!r}, but its basis has terms only {least!r} holds")
        return cls(base, terms, theta, family=name)

    def _F(self, z, v, w, top, grad_r, xp):
        """``F = V - W_r``, the gradient ``(d_1 V, ..., d_r V)`` and ``d_r V u0`` (fused where the terms allow) at
        the levels of :meth:`Levels.last_level` (``grad_r``: the gradient of ``W_r``)."""
        point = ChainPoint(self.base, z, v, w, top=top, xp=xp)
        r, zero = self.r, point.zero
        # The order of the operations is that of the separable V = F + W_r before the chain monomials, so that its
        # enclosures, and the certificates re-checked from them, are unchanged to the last bit.
        F, grad_F, dr, last = zero, [zero] * (r - 1), top.w, top.flow
        for th, phi in zip(self.theta, self.basis):
            if th == 0:
                continue
            value, g, flow = _term(phi, point, xp)
            F = F + th * value
            grad_F = [a + th * b for a, b in zip(grad_F, g[: r - 1])]
            if flow is not None:  # phi holds z_r
                dr = dr + th * g[r - 1]
                last = last + th * flow
        return F, [a + b for a, b in zip(grad_F, grad_r[:-1])] + [dr], last

    def terms(
        self, z, xp=numpy_namespace, switch=None, floor: float = 0.0, errors: tuple[int, ...] = ()
    ) -> ControllerTerms:
        """docs/theory.md §1's quantities with the synthesised ``V`` in place of ``V0`` (``W = (V - W_r, W_r)``);
        ``floor``: a certified lower bound of ``V`` at these ``z`` (the rigorous engine's lemma, docs/theory.md
        §6.7), at which the enclosures of ``V`` are clipped before ``V^lam`` and ``V^(lam - 1)`` are taken;
        ``errors``: the levels whose entry of ``z`` is the error ``w_k`` (:meth:`Levels.levels`)."""
        if len(z) != self.r:
            raise InvalidParameterError(f"`z` must have r = {self.r} components, got {len(z)}.")
        z, v, w, top, grad_r = self.base.last_level(z, xp, switch, errors)
        F, grad0, flow = self._F(z, v, w, top=top, grad_r=grad_r, xp=xp)
        V = F + top.W
        if floor > 0 and xp.name in ("interval", "forward"):
            V = xp.maximum(V, xp.const(Fraction(floor)))
        lam = self.exponents.lam
        P = xp.pow_abs(V, lam - 1)
        for j in range(self.r - 1):
            flow = grad0[j] * z[j + 1] + flow
        return ControllerTerms(
            z=tuple(z),
            v=tuple(v) + (top.u0,),
            w=tuple(w) + (top.w,),
            W=(F, top.W),
            V0=V,
            V1=xp.pow_abs(V, lam) / xp.const(lam),
            grad_V1=tuple(P * g for g in grad0),
            V1dot=P * flow,
        )

    def u0(self, z, xp=numpy_namespace):
        return self.base.u0(z, xp)

    def drV1_u0(self, terms: ControllerTerms, xp=numpy_namespace):
        """``d_r V1 u0``: the base controller's factored form ``-l_r V^{lam-1} |w_r|^{1 + a_r} <= 0`` when
        ``d_r V = w_r`` (H2 by construction), else the product itself (docs/theory.md §1.3, §1.4)."""
        if self.h2_by_construction:
            return self.base.drV1_u0(terms, xp)
        return terms.drV1 * terms.u0

    def near_switching(self, z, rtol: float = 1e-9):
        return self.base.near_switching(z, rtol)

    def feedback(self, z, xp=numpy_namespace):
        """``(u0, d_r V1) = (u0, V^{lam-1} d_r V)``."""
        v, w, _ = self.base.lower_levels(z, xp)
        top = self.base.top_level(z, v, xp, None)
        zero = xp.const(0) * z[0]
        # Only d_r V is needed: the gradient of W_r is left out.
        F, grad, _ = self._F(z, v, w, top=top, grad_r=(zero,) * self.r, xp=xp)
        return top.u0, xp.pow_abs(F + top.W, self.exponents.lam - 1) * grad[-1]


def _uses_last(phi, r: int) -> bool:
    return isinstance(phi, ChainMonomial) and phi.uses_last(r)
