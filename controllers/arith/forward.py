"""First-order interval enclosures: forward-mode differentiation over :class:`~controllers.arith.interval.Interval`.

A :class:`Forward` is a function of ``k`` parameters on a batch of ``N`` boxes ``X`` (each the product
of the parameters' intervals) with centres ``c`` (the midpoints). It carries three enclosures:

- ``value``: of ``u(x)`` for every ``x in X``, the natural interval extension;
- ``centre``: of ``u(c)``, the same operations at the degenerate box ``[c, c]``;
- ``grad``: shape ``(k,) + value.shape``. In ``"derivative"`` mode, for all ``x, y in X`` there is a
  ``g`` in ``grad`` with ``u(y) - u(x) = g . (y - x)`` (so ``grad`` encloses the gradient and Clarke's
  generalised gradient, and ``u`` is monotone in ``x_i`` where ``grad_i`` has one sign). In ``"slope"``
  mode the same holds for ``x = c`` only (interval slopes, Krawczyk-Neumaier), which stays bounded
  where a derivative does not, if ``u(c)`` keeps away from the singular point.

Either way ``u(X) ⊆ centre + sum_i grad_i (X_i - c_i)``, the centred (mean-value) form.

**Rules.** With the slope property ``u(y) - u(x) = g . (y - x)``:
``(u v)(y) - (u v)(x) = (u(y) - u(x)) v(y) + u(x) (v(y) - v(x))``, so ``grad(u v) = grad u V + U grad v``
(``U`` replaced by the centre ``U_c`` in slope mode, where ``x = c``); for ``q = u / v``,
``q(y) - q(x) = (u(y) - u(x) - q(x) (v(y) - v(x))) / v(y)``, so ``grad q = (grad u - Q grad v) / V``
(``Q`` at the centre in slope mode);
for ``phi(u)``, ``phi(u(y)) - phi(u(x)) = s_phi(u(x), u(y)) (u(y) - u(x))`` with ``s_phi`` enclosed by
:mod:`controllers.arith.slopes`; ``max(u, v)`` differs from ``max`` at ``x`` by a convex combination of
the two differences, so its grad is in the hull of the two grads. Every product of reals is enclosed by
the set-based interval product (``0 * inf = 0``: an unbounded enclosure never holds ``inf`` itself).

**Box-level branches.** The objectives choose per box between the shared Filippov parameter ``s`` and
``sign(g)`` (docs/theory.md §7) with :meth:`ForwardNamespace.possibly_zero` and
:meth:`ForwardNamespace.where`. The function enclosed on a box is the one with the box's choices;
``centre`` and ``grad`` follow the same choices.
The namespace records each choice, and can replay them on sub-boxes (the faces of the monotonicity
test), so that a face is evaluated with its parent box's branches.

The namespace satisfies the contract of :mod:`controllers.arith.floats`; a plain :class:`Interval`
or number mixed in is a constant (zero gradient).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from . import slopes
from .interval import AmbiguousComparisonError, Interval, const, interval_namespace

__all__ = ["MODES", "Forward", "ForwardNamespace", "Replay", "midpoints"]

MODES = ("derivative", "slope")


def _ambiguous(*_):
    raise AmbiguousComparisonError("Comparing first-order enclosures is ambiguous; compare their `value`.")


def _constant(x) -> Interval | None:
    """``x`` as a constant Interval, or ``None`` if it is not a constant of the contract."""
    if isinstance(x, Interval):
        return x
    if isinstance(x, (numbers.Rational, float, np.floating)):
        return const(x)
    if isinstance(x, np.ndarray) and x.dtype.kind == "f":
        return Interval.point(x)
    return None


@dataclass(frozen=True)
class Power:
    """A :class:`Forward` known to equal ``coef * sig(t)^m`` (``odd``) or ``coef * |t|^m`` of one box parameter
    ``t`` (index ``param``, ``coef`` a constant interval of one sign): powers of it are then taken of ``t``
    directly (``|u|^a = |coef|^a |t|^(m a)``), whose derivative stays bounded where ``m a >= 1`` although that
    of ``|u|^a`` does not (docs/theory.md §6.5, the power charts)."""

    param: int
    m: Fraction
    coef: Interval
    odd: bool

    def scaled(self, c: Interval) -> Power | None:
        """The power of ``c * u`` for a constant ``c`` of one sign (``None`` otherwise)."""
        c = _constant(c)
        if c is None or c.shape != () or not (c.lo > 0 or c.hi < 0):
            return None
        return Power(self.param, self.m, self.coef * c, self.odd)


class Forward:
    """``(value, centre, grad)`` of a function of the box parameters (module docstring).

    ``value`` and ``centre`` always undergo the same interval operation, so they are stored stacked as
    one interval ``pair`` of shape ``(2,) + shape`` (one numpy pass for both). Built by
    :meth:`ForwardNamespace.variables`; arithmetic with another :class:`Forward` of the same mode, a
    constant :class:`Interval`, or an ``int``/``float``/``Fraction``. Order comparisons and ``bool()``
    raise :class:`AmbiguousComparisonError`.
    """

    __slots__ = ("pair", "grad", "mode", "power")
    __array_ufunc__ = None  # numpy scalars defer to the reflected operators
    __hash__ = None

    def __init__(self, pair: Interval, grad: Interval, mode: str, power: Power | None = None):
        self.pair, self.grad, self.mode, self.power = pair, grad, mode, power

    @classmethod
    def of(cls, value: Interval, centre: Interval, grad: Interval, mode: str) -> Forward:
        return cls(Interval._new(_stacked(value.lo, centre.lo), _stacked(value.hi, centre.hi)), grad, mode)

    # -- inspection ------------------------------------------------------------------------------

    @property
    def value(self) -> Interval:
        """The enclosure of ``u`` on the boxes."""
        return Interval._new(self.pair.lo[0], self.pair.hi[0])

    @property
    def centre(self) -> Interval:
        """The enclosure of ``u`` at the centres."""
        return Interval._new(self.pair.lo[1], self.pair.hi[1])

    @property
    def lo(self) -> np.ndarray:
        return self.pair.lo[0]

    @property
    def hi(self) -> np.ndarray:
        return self.pair.hi[0]

    @property
    def shape(self) -> tuple[int, ...]:
        return self.pair.shape[1:]

    @property
    def ndim(self) -> int:
        return self.pair.ndim - 1

    def __len__(self) -> int:
        return self.pair.shape[1]

    def __getitem__(self, key) -> Forward:
        key = (slice(None),) + (key if isinstance(key, tuple) else (key,))
        return Forward(self.pair[key], self.grad[key], self.mode)

    def __repr__(self) -> str:
        return f"Forward(mode={self.mode!r}, value={self.value!r}, centre={self.centre!r}, grad={self.grad!r})"

    def centred(self, radius: Interval) -> Interval:
        """``value ∩ (centre + sum_i grad_i radius_i)`` for ``radius = X - c`` (shape ``(k, N)``)."""
        spread = self.grad * radius
        total = self.centre
        for i in range(len(spread)):
            total = total + spread[i]
        return slopes.intersect(self.value, total)

    # -- arithmetic ------------------------------------------------------------------------------

    def _parts(self, other):
        """``other`` as ``(pair, grad or None)``, or ``None`` if unsupported (a constant's pair is itself)."""
        if isinstance(other, Forward):
            if other.mode != self.mode:
                raise TypeError(f"Cannot combine {self.mode} and {other.mode} first-order enclosures.")
            return other.pair, other.grad
        c = _constant(other)
        return None if c is None else (c, None)

    def _new(self, pair, grad) -> Forward:
        return Forward(pair, grad, self.mode)

    def _grads(self, other_grad: Interval) -> tuple[Interval, Interval]:
        """``self.grad`` and ``other_grad`` with as many components (decoupled variables, created after one of
        them was computed, do not enter it: zero components)."""
        return _padded(self.grad, len(other_grad)), _padded(other_grad, len(self.grad))

    def __neg__(self) -> Forward:
        return Forward(-self.pair, -self.grad, self.mode, self.power and self.power.scaled(const(-1)))

    def __pos__(self) -> Forward:
        return self

    def __add__(self, other) -> Forward:
        p = self._parts(other)
        if p is None:
            return NotImplemented
        if p[1] is None:
            return self._new(self.pair + p[0], self.grad)
        gu, gv = self._grads(p[1])
        return self._new(self.pair + p[0], gu + gv)

    __radd__ = __add__

    def __sub__(self, other) -> Forward:
        p = self._parts(other)
        if p is None:
            return NotImplemented
        if p[1] is None:
            return self._new(self.pair - p[0], self.grad)
        gu, gv = self._grads(p[1])
        return self._new(self.pair - p[0], gu - gv)

    def __rsub__(self, other) -> Forward:
        p = self._parts(other)
        if p is None:
            return NotImplemented
        return self._new(p[0] - self.pair, -self.grad)

    def _factor(self) -> Interval:
        """``U`` in ``grad u V + U grad v``: the box's values, the centre's in slope mode."""
        return self.centre if self.mode == "slope" else self.value

    def __mul__(self, other) -> Forward:
        p = self._parts(other)
        if p is None:
            return NotImplemented
        v, gv = p
        if gv is None:
            return Forward(self.pair * v, self.grad * v, self.mode, self.power and self.power.scaled(v))
        # grad(u v) = grad u V + U grad v (module docstring).
        gu, gv = self._grads(gv)
        return self._new(self.pair * v, gu * other.value + self._factor() * gv)

    __rmul__ = __mul__

    def __truediv__(self, other) -> Forward:
        p = self._parts(other)
        if p is None:
            return NotImplemented
        v, gv = p
        q = self._new(self.pair / v, None)
        if gv is None:
            return self._new(q.pair, self.grad / v)
        gu, gv = self._grads(gv)
        return self._new(q.pair, (gu - q._factor() * gv) / other.value)

    def __rtruediv__(self, other) -> Forward:
        p = self._parts(other)
        if p is None:
            return NotImplemented
        q = self._new(p[0] / self.pair, None)
        return self._new(q.pair, -(q._factor() * self.grad) / self.value)

    __lt__ = __le__ = __gt__ = __ge__ = __eq__ = __ne__ = __bool__ = _ambiguous


def _unit_gradients(k: int, n: int) -> list[Interval]:
    """``e_i`` for ``i < k`` on ``n`` boxes: the gradients of the parameters."""
    out = []
    for i in range(k):
        g = np.zeros((k, n))
        g[i] = 1.0
        out.append(Interval._new(g, g.copy()))
    return out


@dataclass(frozen=True)
class Replay:
    """The box-level decisions of an earlier evaluation, made again on sub-boxes of its boxes (the faces of the
    monotonicity test): ``rows[i]`` is the box of that evaluation row ``i`` lies in; ``choices`` its
    :attr:`ForwardNamespace.choices`; ``decoupled`` its :attr:`ForwardNamespace.decoupled`; ``fixes``, per
    decoupled operation, ``-1`` / ``+1`` on the rows where the decoupled value is held at the lower / upper end
    of its range, ``0`` elsewhere (``None``: nowhere)."""

    choices: list
    rows: np.ndarray
    decoupled: list = ()
    fixes: list | None = None


class ForwardNamespace:
    """The :mod:`controllers.arith.floats` contract on :class:`Forward` values (and constants).

    **Arguments:**

    - `mode`: ``"derivative"`` (gradient enclosures valid between any two points of a box, as the
      monotonicity test needs) or ``"slope"`` (slopes from the centre, for the centred form);
    - `replay`: the box-level decisions of an earlier evaluation (:class:`Replay`); ``None`` records them;
    - `decouple`: where a univariate operation's derivative (slope) enclosure is unbounded on a box, its
      output becomes a variable of its own, ranging over its natural enclosure ``Y`` there (module docstring).

    One instance serves one evaluation (it records the decisions made on its boxes).
    """

    name = "forward"

    def __init__(self, mode: str = "derivative", replay: Replay | None = None, decouple: bool = False):
        if mode not in MODES:
            raise ValueError(f"`mode` must be one of {', '.join(MODES)}, got {mode!r}.")
        self.mode = mode
        self._replay = replay
        self._decouple = decouple or (replay is not None and len(replay.decoupled) > 0)
        self.choices: list[np.ndarray] = []
        self.decoupled: list[tuple[np.ndarray, Interval]] = []  # per operation: (rows decoupled, their Y)
        self.extra: list[tuple[int, Interval]] = []  # per decoupled variable: (its operation, its radius Y - y_c)
        self.parameters = 0
        self._params: list[Forward] = []
        self._radius: Interval | None = None  # X - c of the boxes' parameters, shape (k, N)

    def variables(self, lo: np.ndarray, hi: np.ndarray) -> list[Forward]:
        """The ``k`` parameters of the boxes ``[lo, hi]`` (arrays of shape ``(N, k)``), centred at the
        midpoints :func:`midpoints`."""
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        n, k = lo.shape
        self.parameters = k
        mid = midpoints(lo, hi)
        self._radius = Interval(lo.T, hi.T) - Interval.point(mid.T)
        units = _unit_gradients(k, n)
        self._params = [
            Forward.of(Interval(lo[:, i], hi[:, i]), Interval.point(mid[:, i]), units[i], self.mode) for i in range(k)
        ]
        return list(self._params)

    def odd_power(self, t, k: int):
        """``sig(t)^k`` of a box parameter ``t`` (a power chart's coordinate, docs/theory.md §6.5), marked as
        such, so that powers of it are taken of ``t`` directly (:class:`Power`)."""
        out = self.sig(t, k)
        i = next((i for i, p in enumerate(self._params) if p is t), None)
        if i is not None and isinstance(out, Forward):
            out.power = Power(i, Fraction(k), const(1), True)
        return out

    def _of_power(self, x, a: Fraction, odd: bool):
        """``sig(x)^a`` (``odd``) or ``|x|^a`` for ``x`` with a :class:`Power`, from its parameter."""
        pw = x.power
        t, m = self._params[pw.param], pw.m * a
        odd_t = pw.odd and odd  # sig(c sig(t)^m)^a is odd in t; |.|^a, or of an even power, is even
        base = self._unary(
            t,
            lambda u: interval_namespace.sig(u, m) if odd_t else interval_namespace.pow_abs(u, m),
            lambda u: slopes.sig_derivative(u, m) if odd_t else slopes.pow_abs_derivative(u, m),
            lambda c, u: slopes.sig_slope(c, u, m) if odd_t else slopes.pow_abs_slope(c, u, m),
        )
        coef = pw.coef.abs().pow_abs(a)
        if odd and pw.coef.hi < 0:
            coef = -coef
        out = base * coef
        out.power = Power(pw.param, m, coef, odd_t)
        return out

    def radius(self, lo: np.ndarray, hi: np.ndarray) -> Interval:
        """``X - c`` for the boxes' parameters and ``Y - y_c`` for the decoupled variables, shape
        ``(k + m, N)``: what the gradient components multiply in the centred form."""
        mid = midpoints(lo, hi)
        real = Interval(lo.T, hi.T) - Interval.point(mid.T)
        return Interval.concatenate([real] + [r[None, :] for _, r in self.extra])

    const = staticmethod(const)

    def _unary(self, x, natural, derivative, slope):
        if not isinstance(x, Forward):
            return natural(x)
        x = self._tightened(x)
        factor = derivative(x.value) if self.mode == "derivative" else slope(x.centre, x.value)
        out = Forward(natural(x.pair), factor * x.grad, self.mode)
        return self._decoupled(out) if self._decouple else out

    def _tightened(self, x: Forward) -> Forward:
        """``x`` with its value ``u(X)`` narrowed to ``value ∩ (centre + grad . (X - c))`` (both enclose it)
        before a univariate operation: a natural enclosure that straddles the operation's singular point
        (``V`` of a synthesised ``V1 = V^lam / lam`` with large cancelling coefficients) often leaves it under
        the centred one, and then the operation's value and derivative stay bounded (docs/theory.md §6.5)."""
        if self._radius is None or len(x.grad) != len(self._radius):  # decoupled variables: no radius here
            return x
        value = x.centred(self._radius)
        return Forward.of(value, x.centre, x.grad, self.mode)

    def _decoupled(self, out: Forward) -> Forward:
        """``out`` with its rows of unbounded gradient decoupled (recorded), or those of the replayed
        evaluation: there ``out`` ranges over ``Y`` (the recorded one when replayed) as a variable of its own,
        held at an end of ``Y`` where the replay fixes it."""
        t = len(self.decoupled)
        if self._replay is None:
            Y = out.value
            # A variable needs a bounded range: where Y is unbounded the operation stays as it is.
            bounded = np.isfinite(Y.lo) & np.isfinite(Y.hi)
            rows = ~(np.isfinite(out.grad.lo) & np.isfinite(out.grad.hi)).all(axis=0) & bounded
        else:
            if t >= len(self._replay.decoupled):
                raise RuntimeError("The replayed evaluation decouples more operations than the recorded one.")
            mask, parent = self._replay.decoupled[t]
            rows, Y = mask[self._replay.rows], parent[self._replay.rows]
        self.decoupled.append((rows, Y))
        if not rows.any():
            return out
        fix = np.zeros(len(rows), dtype=int)
        if self._replay is not None and self._replay.fixes is not None:
            fix = np.where(rows, self._replay.fixes[t], 0)
        held = Interval.point(np.where(fix < 0, Y.lo, np.where(fix > 0, Y.hi, 0.0)))
        free = rows & (fix == 0)
        value = Interval.where(fix != 0, held, Interval.where(rows, Y, out.value))
        centre = Interval.where(fix != 0, held, out.centre)
        grad = Interval.where(rows, _zero_grad(out), out.grad)
        if free.any():
            self.extra.append((t, Interval.where(free, Y - centre, 0.0)))
            k = self.parameters + len(self.extra)
            unit = np.zeros((1,) + free.shape)
            unit[0, free] = 1.0
            grad = Interval.concatenate([_padded(grad, k - 1), Interval._new(unit, unit.copy())])
        return Forward.of(value, centre, grad, self.mode)

    def abs(self, x):
        if isinstance(x, Forward) and x.power is not None:
            return self._of_power(x, Fraction(1), odd=False)
        return self._unary(x, interval_namespace.abs, slopes.abs_derivative, slopes.abs_slope)

    def sign(self, x):
        return self._unary(x, interval_namespace.sign, slopes.sign_derivative, slopes.sign_slope)

    def pow_abs(self, x, a: int | Fraction):
        a = Fraction(a)
        if a == 0:  # the constant 1, of the shape of x
            return interval_namespace.pow_abs(x.value if isinstance(x, Forward) else x, 0)
        if isinstance(x, Forward) and x.power is not None:
            return self._of_power(x, a, odd=False)
        return self._unary(
            x,
            lambda u: interval_namespace.pow_abs(u, a),
            lambda u: slopes.pow_abs_derivative(u, a),
            lambda c, u: slopes.pow_abs_slope(c, u, a),
        )

    def sig(self, x, a: int | Fraction):
        a = Fraction(a)
        if a == 0:
            return self.sign(x)
        if isinstance(x, Forward) and x.power is not None:
            return self._of_power(x, a, odd=True)
        return self._unary(
            x,
            lambda u: interval_namespace.sig(u, a),
            lambda u: slopes.sig_derivative(u, a),
            lambda c, u: slopes.sig_slope(c, u, a),
        )

    def cbrt(self, x):
        """The real cube root ``sig(x)^{1/3}``."""
        return self.sig(x, Fraction(1, 3))

    def maximum(self, x, y):
        if not isinstance(x, Forward) and not isinstance(y, Forward):
            return interval_namespace.maximum(x, y)
        fx, fy = (v if isinstance(v, Forward) else None for v in (x, y))
        ux, uy = (v.value if isinstance(v, Forward) else _constant(v) for v in (x, y))
        cx, cy = (v.centre if isinstance(v, Forward) else _constant(v) for v in (x, y))
        zero = _zero_grad(fx if fx is not None else fy)
        gx, gy = (zero if f is None else f.grad for f in (fx, fy))
        gx, gy = _padded(gx, len(gy)), _padded(gy, len(gx))
        # max = x where x >= y on the whole box, y where y >= x, else a convex combination of both.
        hull = Interval.hull(gx, gy)
        grad = Interval.where(ux.lo >= uy.hi, gx, Interval.where(uy.lo >= ux.hi, gy, hull))
        return Forward.of(ux.maximum(uy), cx.maximum(cy), grad, self.mode)

    # -- box-level branches (the objectives' switching parameter) --------------------------------------

    def possibly_zero(self, g) -> np.ndarray:
        """Per box, whether ``g`` may vanish on it: recorded, or replayed from the parent boxes."""
        if self._replay is not None:
            choices, rows = self._replay.choices, self._replay.rows
            k = len(self.choices)
            if k >= len(choices):
                raise RuntimeError("The replayed evaluation makes more box-level choices than the recorded one.")
            mask = choices[k][rows]
        else:
            value = g.value if isinstance(g, Forward) else _constant(g)
            mask = (value.lo <= 0) & (value.hi >= 0)
        self.choices.append(mask)
        return mask

    def where(self, mask, a, b):
        """``a`` where ``mask`` (per box), else ``b``; both branches' gradients are selected alike."""
        if not isinstance(a, Forward) and not isinstance(b, Forward):
            return Interval.where(mask, a, b)
        ref = a if isinstance(a, Forward) else b
        (ap, ag), (bp, bg) = ((v.pair, v.grad) if isinstance(v, Forward) else (v, _zero_grad(ref)) for v in (a, b))
        ag, bg = _padded(ag, len(bg)), _padded(bg, len(ag))
        return Forward(Interval.where(mask, ap, bp), Interval.where(mask, ag, bg), ref.mode)


def _stacked(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.stack((a, b))`` for two arrays of one shape, at a fifth of its cost on the engine's small batches."""
    out = np.empty((2,) + a.shape)
    out[0], out[1] = a, b
    return out


def _padded(g: Interval, n: int) -> Interval:
    """``g`` (components along the first axis) with zero components appended up to ``n``."""
    if len(g) >= n:
        return g
    zeros = np.zeros((n - len(g),) + g.shape[1:])
    return Interval._new(np.concatenate([g.lo, zeros]), np.concatenate([g.hi, zeros]))


def _zero_grad(f: Forward) -> Interval:
    z = np.zeros(f.grad.shape)
    return Interval._new(z, z.copy())


def midpoints(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The centre of each box: ``lo/2 + hi/2`` (a float inside ``[lo, hi]``; ``lo`` for a point)."""
    return np.clip(0.5 * lo + 0.5 * hi, lo, hi)
