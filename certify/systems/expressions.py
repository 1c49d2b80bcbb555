"""A user's formulas in a normal form: sums of monomials in signed powers of atoms (docs/systems.md,
docs/theory.md §10.1).

An :class:`Expr` is a sum of :class:`Term` s, each ``coef * prod_i |a_i|^(e_i) sign(a_i)^(o_i)`` over distinct
atoms ``a_i``: a variable (:class:`Var`, a state or a perturbation), a positive rational constant (:class:`Base`,
for a coefficient such as ``2.7^(2/3)`` that is no rational), or a sum of two or more terms (an :class:`Expr`
kept whole, as in ``sig(x1 + x2)^(1/2)``). The operations of the array namespace contract
(:mod:`controllers.arith.floats`) build normal forms (:mod:`.symbolic` records a user's formula so):

- a product merges the factors of one atom, ``|a|^e sign(a)^o |a|^f sign(a)^p = |a|^(e+f) sign(a)^(o+p mod 2)``,
  and distributes over sums;
- a power of a single term distributes over its factors, ``|c x^2|^(1/2) = |c|^(1/2) |x|``;
- a sum taken as an atom is scaled to leading coefficient 1 (its first term in the canonical order), so that
  ``sig(2 x + 2 y)^a`` and ``sig(x + y)^b`` share their atom; ``sig(s)^1`` of a sum is the sum ``s`` itself.

The identities hold wherever every atom is nonzero; where one vanishes the normal form is the continuous
extension of the formula, where it has one (``sig(x)^(1/2) |x|^(-1/2) = sign(x)``). That is what makes a
derivative's singular factors cancel exactly (:mod:`.calculus`), and what docs/theory.md §10.1 states the
certified inequality for. Every object is immutable and compared by a canonical string ``key``.
"""

from __future__ import annotations

import math
from fractions import Fraction

__all__ = ["Base", "Expr", "Factor", "Term", "Var", "as_fraction", "constant", "power", "total", "variable"]

MAX_TERMS = 20_000  # a normal form larger than this is refused (a product of long sums expands)


def as_fraction(value) -> Fraction:
    """The exact rational of a number of a formula (``int``, ``Fraction``, or a ``float`` as the binary number it
    is); ``bool``, NaN and infinities are refused."""
    if isinstance(value, bool):
        raise TypeError("a formula's number must be a real number, not a bool")
    if isinstance(value, Fraction):
        return value
    if isinstance(value, int):
        return Fraction(value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"a formula's number must be a real number, got {type(value).__name__}") from None
    if not math.isfinite(number):
        raise ValueError(f"a formula's number must be finite, got {number!r}")
    return Fraction(number)


def _text(q: Fraction) -> str:
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


class Atom:
    """What a factor is a power of: compared and hashed by its canonical ``key``."""

    __slots__ = ("key", "variables")

    def __eq__(self, other) -> bool:
        return isinstance(other, Atom) and self.key == other.key

    def __hash__(self) -> int:
        return hash(self.key)


class Var(Atom):
    """Variable ``index`` of a system (its states first, then its perturbations), named ``name``."""

    __slots__ = ("index", "name")

    def __init__(self, index: int, name: str):
        self.index, self.name = index, name
        self.key = f"v{index}"
        self.variables = frozenset((index,))

    def __reduce__(self):
        return Var, (self.index, self.name)


class Base(Atom):
    """A positive rational constant as an atom (``value^e`` with a non-integer ``e``)."""

    __slots__ = ("value",)

    def __init__(self, value: Fraction):
        if not value > 0:
            raise ValueError("a constant atom must be positive")
        self.value = value
        self.key = f"c{_text(value)}"
        self.variables = frozenset()

    def __reduce__(self):
        return Base, (self.value,)


class Factor:
    """``|atom|^exp`` times ``sign(atom)`` if ``odd``: ``sig(atom)^exp`` when odd, ``sign(atom)`` at ``exp = 0``."""

    __slots__ = ("atom", "exp", "odd", "key")

    def __init__(self, atom: Atom, exp: Fraction, odd: bool):
        self.atom, self.exp, self.odd = atom, Fraction(exp), bool(odd)
        self.key = f"{atom.key}^{_text(self.exp)}{'s' if self.odd else ''}"

    def __reduce__(self):
        return Factor, (self.atom, self.exp, self.odd)


class Term:
    """``coef`` times the product of ``factors`` (one per atom); ``fkey`` identifies the product."""

    __slots__ = ("coef", "factors", "fkey")

    def __init__(self, coef: Fraction, factors: tuple[Factor, ...]):
        self.coef = coef
        self.factors = tuple(sorted(factors, key=lambda f: f.key))
        self.fkey = "*".join(f.key for f in self.factors)

    def __reduce__(self):
        return Term, (self.coef, self.factors)


class Expr(Atom):
    """A sum of terms (module docstring); the operators ``+ - * /`` and unary ``-`` make it a value of the array
    namespace of :mod:`.symbolic`. Comparisons and truth tests raise: a formula must not branch on its data."""

    __slots__ = ("terms",)

    def __init__(self, terms: dict[str, Term]):
        if len(terms) > MAX_TERMS:
            raise ValueError(f"a formula expands to more than {MAX_TERMS} terms: write it with fewer products of sums")
        self.terms = terms
        self.key = "(" + "+".join(sorted(f"{_text(t.coef)}*{t.fkey}" for t in terms.values())) + ")"
        self.variables = frozenset().union(*(f.atom.variables for t in terms.values() for f in t.factors))

    def __reduce__(self):
        return _rebuild, (tuple(self.terms.values()),)

    # -- views ------------------------------------------------------------------------------------------

    def sorted_terms(self) -> list[Term]:
        """The terms in the canonical order (of their products' keys)."""
        return [self.terms[k] for k in sorted(self.terms)]

    @property
    def constant_value(self) -> Fraction | None:
        """The value of a constant expression (no factor at all), else ``None``."""
        if not self.terms:
            return Fraction(0)
        if len(self.terms) == 1:
            (t,) = self.terms.values()
            return t.coef if not t.factors else None
        return None

    # -- arithmetic -------------------------------------------------------------------------------------

    def __add__(self, other):
        return add(self, _coerce(other))

    __radd__ = __add__

    def __sub__(self, other):
        return add(self, scale(_coerce(other), Fraction(-1)))

    def __rsub__(self, other):
        return add(_coerce(other), scale(self, Fraction(-1)))

    def __neg__(self):
        return scale(self, Fraction(-1))

    def __pos__(self):
        return self

    def __mul__(self, other):
        return multiply(self, _coerce(other))

    __rmul__ = __mul__

    def __truediv__(self, other):
        return multiply(self, power(_coerce(other), Fraction(-1), odd=True))

    def __rtruediv__(self, other):
        return multiply(_coerce(other), power(self, Fraction(-1), odd=True))

    def __pow__(self, k):
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise TypeError(
                "`**` takes a nonnegative integer exponent: write |x|^a as pow_abs(x, a), sig(x)^a as sig(x, a)"
            )
        out = constant(1)
        for _ in range(k):
            out = multiply(out, self)
        return out

    def _refuse(self, *_):
        raise TypeError("a system's formula has no order or truth value: it must not branch on its data (use sign)")

    # Atoms are compared by their keys; an expression refuses `==` so that a formula cannot branch on it.
    __eq__ = __ne__ = __lt__ = __le__ = __gt__ = __ge__ = __bool__ = __float__ = __int__ = _refuse
    __hash__ = Atom.__hash__


def _rebuild(terms: tuple[Term, ...]) -> Expr:
    return Expr({t.fkey: t for t in terms})


def _coerce(x) -> Expr:
    return x if isinstance(x, Expr) else constant(x)


def constant(value) -> Expr:
    """The constant ``value`` (exact, :func:`as_fraction`) as an expression."""
    q = as_fraction(value)
    return Expr({"": Term(q, ())}) if q != 0 else Expr({})


def variable(index: int, name: str) -> Expr:
    """The variable ``index`` (named ``name``) as an expression."""
    return Expr({f"v{index}^1s": Term(Fraction(1), (Factor(Var(index, name), Fraction(1), True),))})


def _add_into(out: dict[str, Term], t: Term) -> None:
    found = out.get(t.fkey)
    if found is None:
        out[t.fkey] = t
        return
    coef = found.coef + t.coef
    if coef == 0:
        del out[t.fkey]
    else:
        out[t.fkey] = Term(coef, found.factors)


def add(a: Expr, b: Expr) -> Expr:
    """``a + b``, like terms merged."""
    out = dict(a.terms)
    for t in b.terms.values():
        _add_into(out, t)
    return Expr(out)


def total(parts: list[Expr]) -> Expr:
    """The sum of ``parts``, like terms merged."""
    out: dict[str, Term] = {}
    for part in parts:
        for t in part.terms.values():
            _add_into(out, t)
    return Expr(out)


def scale(a: Expr, c: Fraction) -> Expr:
    """``c a`` for a rational ``c``."""
    if c == 0:
        return Expr({})
    return Expr({k: Term(t.coef * c, t.factors) for k, t in a.terms.items()})


def _integer_root(k: int, r: int) -> int | None:
    """The integer ``k^(1/r)`` (``k >= 1``) if there is one (Newton's method on integers)."""
    x = 1 << -(-k.bit_length() // r)  # >= the root
    while True:
        y = ((r - 1) * x + k // x ** (r - 1)) // r
        if y >= x:
            return x if x**r == k else None
        x = y


def _rational_root(q: Fraction, e: Fraction) -> Fraction | None:
    """``q^e`` when it is rational (``q > 0``), else ``None``."""
    num, den = (_integer_root(k, e.denominator) for k in (q.numerator, q.denominator))
    return None if num is None or den is None else Fraction(num, den) ** e.numerator


def _constant_power(value: Fraction, e: Fraction) -> tuple[Fraction, tuple[Factor, ...]]:
    """``value^e`` (``value > 0``) as a rational coefficient and at most one constant factor ``b^f``, ``0 < f < 1``."""
    whole = math.floor(e)
    coef, rest = value**whole, e - whole
    if rest == 0:
        return coef, ()
    exact = _rational_root(value, rest)
    if exact is not None:
        return coef * exact, ()
    return coef, (Factor(Base(value), rest, False),)


def _merged(factors: dict[str, Factor], f: Factor) -> Fraction:
    """Merge ``f`` into ``factors`` (by atom); return the rational the merge moved into the coefficient."""
    key = f.atom.key
    g = factors.pop(key, None)
    exp, odd = (f.exp, f.odd) if g is None else (g.exp + f.exp, g.odd ^ f.odd)
    if isinstance(f.atom, Base):
        coef, rest = _constant_power(f.atom.value, exp)
        for h in rest:
            factors[key] = h
        return coef
    if exp != 0 or odd:
        factors[key] = Factor(f.atom, exp, odd)
    return Fraction(1)


def multiply_terms(s: Term, t: Term) -> Term:
    """The product of two terms, their factors merged atom by atom."""
    factors = {f.atom.key: f for f in s.factors}
    coef = s.coef * t.coef
    for f in t.factors:
        coef *= _merged(factors, f)
    return Term(coef, tuple(factors.values()))


def multiply(a: Expr, b: Expr) -> Expr:
    """``a b``, distributed over both sums."""
    if len(a.terms) * len(b.terms) > MAX_TERMS:
        raise ValueError(f"a product expands to more than {MAX_TERMS} terms: write it with fewer products of sums")
    out: dict[str, Term] = {}
    for s in a.terms.values():
        for t in b.terms.values():
            for u in _expanded(multiply_terms(s, t)).terms.values():
                _add_into(out, u)
    return Expr(out)


def _term_power(t: Term, e: Fraction, odd: bool) -> Expr:
    """``|t|^e sign(t)^odd`` of one term, distributed over its factors."""
    c = t.coef
    coef, factors = _constant_power(abs(c), e)
    if odd and c < 0:
        coef = -coef
    out = {f.atom.key: f for f in factors}
    for f in t.factors:
        coef *= _merged(out, Factor(f.atom, f.exp * e, f.odd and odd))
    return _expanded(Term(coef, tuple(out.values())))


def _single(t: Term) -> Expr:
    return Expr({t.fkey: t})


def _expanded(t: Term) -> Expr:
    """``t`` with a factor ``sig(s)^1`` of a sum ``s`` replaced by ``s`` itself, distributed: the two are one
    function, and one normal form (``sig(x + y, 1)`` reads back from its text ``(x + y)`` as ``x + y``)."""
    for f in t.factors:
        if isinstance(f.atom, Expr) and f.exp == 1 and f.odd:
            rest = Term(t.coef, tuple(g for g in t.factors if g is not f))
            return multiply(_single(rest), f.atom)
    return _single(t)


def power(a: Expr, e: Fraction, odd: bool) -> Expr:
    """``|a|^e`` (``sig(a)^e`` if ``odd``; ``sign(a)`` at ``e = 0``): distributed over a single term, a factor of the
    sum scaled to leading coefficient 1 otherwise. ``|0|^e`` is refused for ``e < 0`` (an infinite constant)."""
    e = Fraction(e)
    if e == 0 and not odd:
        return constant(1)
    if not a.terms:
        if e < 0:
            raise ZeroDivisionError("a negative power (or a division) of the constant 0")
        return Expr({})
    if len(a.terms) == 1:
        (t,) = a.terms.values()
        return _term_power(t, e, odd)
    lead = a.terms[min(a.terms)].coef
    unit = scale(a, 1 / lead)
    head = _term_power(Term(lead, ()), e, odd)
    return multiply(head, _single(Term(Fraction(1), (Factor(unit, e, odd),))))
