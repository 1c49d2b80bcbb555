"""A user's homogeneous loop as data (docs/systems.md): states and their weights, the vector field's degree, the
right-hand side, bounded perturbations, and a Lyapunov candidate ``V`` or a basis to synthesise one from.

The same record comes from a Python module (:func:`define_system`, formulas written over the array namespace),
from a TOML file or from a certificate (:func:`system_from_data`, formulas as text, :mod:`.text`); every field
is checked on the way in and a bad one is refused in one line naming it. :func:`system_to_data` writes the exact
data :func:`system_from_data` reads back to the same normal forms (what a certificate holds).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from fractions import Fraction

from certify.synthesis.options import REGULARISE
from controllers.validation import InvalidParameterError

from .expressions import Expr, as_fraction, constant
from .symbolic import SymbolicNamespace, variables
from .text import exact, parse

__all__ = ["Perturbation", "System", "define_system", "system_from_data", "system_to_data"]

_KEYS = {"name", "source", "states", "degree", "rhs", "perturbations", "constants", "lyapunov", "polar", "synthesis"}
_LYAPUNOV_KEYS = {"V", "basis", "degree"}
# What a system may carry for its synthesis (used unless the command line or the caller gives it): the lowest
# value of each integer, the choices of each name.
SYNTHESIS_KEYS = {"seed": 0, "fresh": 100, "rounds": 1, "guided_rounds": 0, "regularise": REGULARISE}


@dataclass(frozen=True)
class Perturbation:
    """A perturbation ``name`` of the right-hand side, any measurable function of time with values in
    ``[lo, hi]`` (a variable of degree 0)."""

    name: str
    lo: Fraction
    hi: Fraction


@dataclass(frozen=True, eq=False)
class System:
    """A homogeneous loop ``x' = f(x, d)`` (module docstring). ``weights[i]`` is the weight of state ``i``,
    ``degree`` that of the vector field (``f_i`` has degree ``degree + weights[i]``); ``lyapunov`` (a candidate
    ``V``) or ``basis`` (functions to synthesise ``V = sum theta_k phi_k`` from) of degree ``lyapunov_degree``;
    ``polar``: states whose faces ``+-1`` are covered in homogeneous polar coordinates of the others
    (docs/theory.md §10.3); ``declared``: the atoms the formulas wrote a ``sign`` of; ``synthesis``: the
    settings it carries (``seed``, ``fresh``, ``rounds``, ``guided_rounds``, ``regularise``, docs/systems.md), as
    pairs. The settings are not part of the system's exact data (a certificate's): they choose how ``V`` is
    searched for, not what is proved."""

    name: str
    states: tuple[str, ...]
    weights: tuple[Fraction, ...]
    degree: Fraction
    rhs: tuple[Expr, ...]
    perturbations: tuple[Perturbation, ...] = ()
    lyapunov: Expr | None = None
    basis: tuple[Expr, ...] = ()
    lyapunov_degree: Fraction | None = None
    polar: tuple[str, ...] = ()
    source: str = ""
    declared: frozenset = field(default=frozenset(), compare=False)
    synthesis: tuple = field(default=(), compare=False)

    @property
    def seed(self) -> int:
        """The seed the system carries (its ``synthesis.seed``), 0 if none: the seed of its checks, samples and
        synthesis unless one is given (``--seed``)."""
        return dict(self.synthesis).get("seed", 0)

    def key(self) -> str:
        """The canonical text of the system's exact data (:func:`system_to_data`), computed once."""
        found = self.__dict__.get("_key")
        if found is None:
            found = json.dumps(system_to_data(self), sort_keys=True)
            object.__setattr__(self, "_key", found)
        return found

    def __eq__(self, other) -> bool:
        return isinstance(other, System) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())

    @property
    def names(self) -> tuple[str, ...]:
        """Every variable's name: the states, then the perturbations."""
        return self.states + tuple(p.name for p in self.perturbations)

    @property
    def variable_degrees(self) -> dict[int, Fraction]:
        """The degree of each variable: the states' weights, 0 for the perturbations."""
        out = dict(enumerate(self.weights))
        out.update({len(self.states) + k: Fraction(0) for k in range(len(self.perturbations))})
        return out

    @property
    def decay_exponent(self) -> Fraction:
        """``1 + degree / m``: ``Vdot <= -c V^(1 + degree/m)`` has both sides of degree ``m + degree``."""
        return 1 + self.degree / self.lyapunov_degree

    def with_lyapunov(self, V: Expr) -> System:
        """The same loop with the candidate ``V`` (a synthesised one) in place of the basis."""
        return replace(self, lyapunov=V, basis=())


def _rational(value, where: str, positive: bool = False) -> Fraction:
    """A rational number of the data: a number or a formula string of numbers (``"1/3"``)."""
    if isinstance(value, str):
        value = parse(value, {}, where).constant_value
        if value is None:
            raise InvalidParameterError(f"{where}: must be a number")
    try:
        q = as_fraction(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{where}: must be a finite number, got {value!r}") from None
    if positive and not q > 0:
        raise InvalidParameterError(f"{where}: must be > 0, got {value!r}")
    return q


def _name(name, where: str) -> str:
    if not isinstance(name, str) or not name.isidentifier() or name in ("sig", "pow_abs", "abs", "sign", "cbrt", "max"):
        raise InvalidParameterError(f"{where}: `{name}` is not a valid variable name")
    return name


def _table(data, key: str, required: bool = True) -> dict:
    value = data.get(key, {} if not required else None)
    if not isinstance(value, dict) or (required and not value):
        raise InvalidParameterError(f"`{key}` must be a table of {'at least one entry' if required else 'entries'}")
    return value


def _constants(data, names: dict[str, Expr]) -> dict[str, Expr]:
    out = dict(names)
    for key, value in _table(data, "constants", required=False).items():
        where = f"`constants.{key}`"
        if _name(key, where) in out:
            raise InvalidParameterError(f"{where}: `{key}` is already a state or a perturbation")
        expr = parse(value, out, where) if isinstance(value, str) else constant(_rational(value, where))
        if expr.constant_value is None and expr.variables:
            raise InvalidParameterError(f"{where}: a constant must not depend on the state")
        out[key] = expr
    return out


def _perturbations(data) -> tuple[Perturbation, ...]:
    out = []
    for key, value in _table(data, "perturbations", required=False).items():
        where = f"`perturbations.{key}`"
        if not isinstance(value, list) or len(value) != 2:
            raise InvalidParameterError(f"{where}: must be the bounds [lo, hi]")
        lo, hi = (_rational(v, where) for v in value)
        if not lo <= hi:
            raise InvalidParameterError(f"{where}: its bounds must satisfy lo <= hi, got [{lo}, {hi}]")
        out.append(Perturbation(_name(key, where), lo, hi))
    return tuple(out)


def synthesis_settings(table) -> tuple:
    """The ``synthesis`` table of a system (``SYNTHESIS_KEYS``), checked: integers at least each key's lowest,
    names among each key's choices."""
    if not isinstance(table, dict):
        raise InvalidParameterError(f"`synthesis` must be a table (of {', '.join(SYNTHESIS_KEYS)})")
    unknown = sorted(set(table) - set(SYNTHESIS_KEYS))
    if unknown:
        known = ", ".join(SYNTHESIS_KEYS)
        raise InvalidParameterError(f"`synthesis`: unknown fields {', '.join(unknown)} (it may have {known})")
    for key, value in table.items():
        low = SYNTHESIS_KEYS[key]
        if isinstance(low, tuple):
            if value not in low:
                raise InvalidParameterError(f"`synthesis.{key}` must be one of {', '.join(low)}, got {value!r}")
        elif isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise InvalidParameterError(f"`synthesis.{key}` must be an integer >= {low}, got {value!r}")
    return tuple(sorted(table.items()))


def _lyapunov(data, names: dict[str, Expr]) -> tuple[Expr | None, tuple[Expr, ...], Fraction]:
    table = data.get("lyapunov")
    if isinstance(table, dict) and set(table) - _LYAPUNOV_KEYS:
        unknown = ", ".join(sorted(set(table) - _LYAPUNOV_KEYS))
        raise InvalidParameterError(f"`lyapunov`: unknown fields {unknown} (it has `degree` and `V` or `basis`)")
    if not isinstance(table, dict) or "degree" not in table:
        raise InvalidParameterError("`lyapunov` must be a table with `degree` and one of `V` or `basis`")
    if ("V" in table) == ("basis" in table):
        raise InvalidParameterError("`lyapunov` must have exactly one of `V` (a candidate) and `basis` (to synthesise)")
    m = _rational(table["degree"], "`lyapunov.degree`", positive=True)
    if "V" in table:
        return parse(table["V"], names, "`lyapunov.V`"), (), m
    basis = table["basis"]
    if not isinstance(basis, list) or not basis:
        raise InvalidParameterError("`lyapunov.basis` must be a list of formulas")
    return None, tuple(parse(b, names, f"`lyapunov.basis[{k}]`") for k, b in enumerate(basis)), m


def system_from_data(data) -> System:
    """The system of a TOML file's or a certificate's data (module docstring), every field checked."""
    if not isinstance(data, dict):
        raise InvalidParameterError("a system must be a table of fields")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise InvalidParameterError(f"unknown fields: {', '.join(unknown)} (a system has {', '.join(sorted(_KEYS))})")
    name = data.get("name", "")
    if not isinstance(name, str) or not isinstance(data.get("source", ""), str):
        raise InvalidParameterError("`name` and `source` must be strings")
    states = _table(data, "states")
    weights = tuple(_rational(w, f"`states.{s}`", positive=True) for s, w in states.items())
    perturbations = _perturbations(data)
    order = [_name(s, f"`states.{s}`") for s in states] + [p.name for p in perturbations]
    if len(set(order)) != len(order):
        raise InvalidParameterError("`states` and `perturbations` must have distinct names")
    names = _constants(data, dict(zip(order, variables(order))))
    rhs = _table(data, "rhs")
    if list(rhs) != list(states):
        raise InvalidParameterError(f"`rhs` must give one formula per state, in the order {', '.join(states)}")
    xp = SymbolicNamespace()
    parsed = tuple(parse(rhs[s], names, f"`rhs.{s}`", xp=xp) for s in states)
    V, basis, m = _lyapunov(data, names)
    polar = data.get("polar", [])
    settings = synthesis_settings(data.get("synthesis", {}))
    if basis == () and set(dict(settings)) - {"seed"}:
        raise InvalidParameterError("`synthesis`: a system with a candidate V may carry a `seed` only")
    if not isinstance(polar, list) or not set(polar) <= set(states) or len(set(polar)) != len(polar):
        raise InvalidParameterError(f"`polar` must be a list of distinct states among {', '.join(states)}")
    return System(
        name=name or "system",
        states=tuple(states),
        weights=weights,
        degree=_rational(data.get("degree"), "`degree`"),
        rhs=parsed,
        perturbations=perturbations,
        lyapunov=V,
        basis=basis,
        lyapunov_degree=m,
        polar=tuple(polar),
        source=data.get("source", ""),
        declared=frozenset(xp.declared),
        synthesis=settings,
    )


def _q(q: Fraction) -> str:
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


def system_to_data(system: System) -> dict:
    """The exact data of ``system`` (a certificate's ``system``): :func:`system_from_data` reads it back."""
    lyapunov = {"degree": _q(system.lyapunov_degree)}
    if system.lyapunov is not None:
        lyapunov["V"] = exact(system.lyapunov)
    else:
        lyapunov["basis"] = [exact(b) for b in system.basis]
    return dict(
        name=system.name,
        source=system.source,
        states={s: _q(w) for s, w in zip(system.states, system.weights)},
        degree=_q(system.degree),
        perturbations={p.name: [_q(p.lo), _q(p.hi)] for p in system.perturbations},
        rhs={s: exact(f) for s, f in zip(system.states, system.rhs)},
        lyapunov=lyapunov,
        polar=list(system.polar),
    )


def define_system(
    *,
    name: str,
    states: dict,
    degree,
    rhs: Callable,
    lyapunov_degree,
    lyapunov: Callable | None = None,
    basis: Callable | None = None,
    perturbations: dict | None = None,
    polar: tuple = (),
    source: str = "",
    synthesis: dict | None = None,
) -> System:
    """A system from formulas written over the array namespace (a Python system file, docs/systems.md):
    ``rhs(x, d, xp)`` returns the right-hand side (a sequence, one per state) at the states ``x`` and the
    perturbations ``d`` (tuples of the namespace's values); ``lyapunov(x, xp)`` a candidate ``V``, or
    ``basis(x, xp)`` a sequence of functions to synthesise ``V`` from; ``states`` maps each state's name to its
    weight, ``perturbations`` each perturbation's name to its bounds ``(lo, hi)``, ``synthesis`` the settings the
    system carries for its synthesis (``seed``, ``fresh``, ``rounds``, ``guided_rounds``, ``regularise``; with a
    ``basis``)."""
    data = dict(
        name=name,
        source=source,
        states=dict(states),
        degree=degree,
        perturbations={k: list(v) for k, v in (perturbations or {}).items()},
        rhs={s: "0" for s in states},
        lyapunov={
            "degree": lyapunov_degree,
            ("V" if lyapunov is not None else "basis"): "0" if basis is None else ["0"],
        },
        polar=list(polar),
        synthesis=dict(synthesis or {}),
    )
    if (lyapunov is None) == (basis is None):
        raise InvalidParameterError("give exactly one of `lyapunov` (a candidate V) and `basis` (to synthesise V)")
    shell = system_from_data(data)  # every field but the formulas checked
    xp = SymbolicNamespace()
    x = tuple(variables(list(shell.names)))
    n = len(shell.states)
    parts = _traced(lambda: list(rhs(x[:n], x[n:], xp)), "`rhs`")
    if len(parts) != n:
        raise InvalidParameterError(f"`rhs` must return {n} components (one per state), got {len(parts)}")
    V = _traced(lambda: lyapunov(x[:n], xp), "`lyapunov`") if lyapunov is not None else None
    phis = tuple(_traced(lambda: list(basis(x[:n], xp)), "`basis`")) if basis is not None else ()
    return System(
        name=shell.name,
        states=shell.states,
        weights=shell.weights,
        degree=shell.degree,
        rhs=tuple(_as_expr(p, f"`rhs` component {i}") for i, p in enumerate(parts)),
        perturbations=shell.perturbations,
        lyapunov=None if V is None else _as_expr(V, "`lyapunov`"),
        basis=tuple(_as_expr(p, f"`basis` function {k}") for k, p in enumerate(phis)),
        lyapunov_degree=shell.lyapunov_degree,
        polar=shell.polar,
        source=shell.source,
        declared=frozenset(xp.declared),
        synthesis=shell.synthesis,
    )


def _traced(fn: Callable, where: str):
    try:
        return fn()
    except InvalidParameterError:
        raise
    except Exception as exc:  # the user's formula: any error is one line naming it
        raise InvalidParameterError(f"{where}: {type(exc).__name__}: {exc}") from None


def _as_expr(value, where: str) -> Expr:
    if isinstance(value, Expr):
        return value
    try:
        return constant(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"{where}: must be a formula over the namespace, got {type(value).__name__}"
        ) from None
