"""Charts: boxes of parameters that cover the homogeneous unit spheres (docs/theory.md §0, §6, §7).

- The sphere of ``R^r`` is the surface of the cube: ``2r`` faces ``zhat_axis = side``, each a chart whose
  parameters are the ``r - 1`` free coordinates.
- The sphere of ``R^{r+1}``: the ``2r`` ``z`` faces (free coordinates of ``zhat`` and ``xi in [-1, 1]``), and
  the two ``xi`` faces in homogeneous polar coordinates ``z = delta_eps(zhat)``, ``e = eps^{p_{r+1}} in [0, 1]``,
  one chart per face of ``zhat``: this keeps the enclosures tight down to ``z = 0``.
- For a switching controller a last parameter ``s in [-1, 1]`` stands for ``sign(z_r - v_{r-1})`` wherever a box
  meets the switching surface: one shared Filippov parameter for all its occurrences.

Boxes are ``(lo, hi)`` arrays of shape ``(N, dim)``; they are halved at midpoints only, so the leaves of any
refinement tile the chart as the leaves of a midpoint-bisection tree (what a certificate's re-check verifies).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, replace

import numpy as np

from certify.core.sphere import polar_to_points
from controllers import Weights
from controllers.arith.interval import Interval
from controllers.hong import Exponents

__all__ = [
    "Chart",
    "ChartKind",
    "bisect",
    "box_params",
    "coordinate_powers",
    "extended_charts",
    "initial_boxes",
    "locate",
    "mirror",
    "mirror_params",
    "one_of_each_mirror_pair",
    "parameter",
    "point_params",
    "sphere_charts",
]


class ChartKind(enum.StrEnum):
    """``z``: a face of the sphere of ``R^r``; ``zface``: a ``z`` face of that of ``R^{r+1}`` (``zhat``, ``xi``);
    ``polar``: an ``xi`` face in homogeneous polar coordinates (``zhat``, ``e``, ``xi = +-1``)."""

    Z = "z"
    ZFACE = "zface"
    POLAR = "polar"


@dataclass(frozen=True)
class Chart:
    """A box of parameters covering part of a sphere: the face ``zhat_axis = side`` of ``zhat`` and, for the
    sphere of ``R^{r+1}``, ``xi`` (``zface``) or ``e`` with ``xi = side_xi`` (``polar``)."""

    r: int
    axis: int
    side: int
    kind: ChartKind
    side_xi: int = 0
    switching: bool = False
    powers: tuple[int, ...] = ()  # per coordinate of zhat: z_j = sig(t_j)^k_j of the free parameter t_j (1: z_j)

    @property
    def lo(self) -> np.ndarray:
        extra = {ChartKind.Z: [], ChartKind.ZFACE: [-1.0], ChartKind.POLAR: [0.0]}[self.kind]
        return np.array([-1.0] * (self.r - 1) + extra + ([-1.0] if self.switching else []))

    @property
    def hi(self) -> np.ndarray:
        extra = {ChartKind.Z: [], ChartKind.ZFACE: [1.0], ChartKind.POLAR: [1.0]}[self.kind]
        return np.array([1.0] * (self.r - 1) + extra + ([1.0] if self.switching else []))

    def power(self, j: int) -> int:
        """The power ``k`` of the map ``zhat_j = sig(t)^k`` from the parameter ``t`` of a free coordinate."""
        return self.powers[j] if self.powers else 1

    @property
    def label(self) -> str:
        face = f"zhat{self.axis + 1}={'+' if self.side > 0 else '-'}1"
        maps = [f"zhat{j + 1}=sig(t)^{self.power(j)}" for j in range(self.r) if j != self.axis and self.power(j) > 1]
        face = face + "".join(f", {m}" for m in maps)
        if self.kind is ChartKind.POLAR:
            return f"xi={'+' if self.side_xi > 0 else '-'}1 (polar, {face})"
        return face if self.kind is ChartKind.Z else f"{face}, |xi|<=1"

    def split(self, params, power=None):
        """``(zhat components, extra, s)`` from parameter components (Intervals or floats); ``power(t, k)``
        maps the parameter of a free coordinate of power ``k > 1`` to the coordinate (default ``sig(t)^k``)."""
        free = list(params[: self.r - 1])
        for i, j in enumerate(j for j in range(self.r) if j != self.axis):
            if self.power(j) > 1:
                free[i] = (power or _odd_power)(free[i], self.power(j))
        zhat = free[: self.axis] + [float(self.side)] + free[self.axis :]
        extra = params[self.r - 1] if self.kind is not ChartKind.Z else None
        s = params[-1] if self.switching else None
        return zhat, extra, s

    def point(self, params: np.ndarray) -> np.ndarray:
        """The point of ``R^r`` or ``R^{r+1}`` at float parameters (one row)."""
        zhat, extra, _ = self.split(list(params))
        zhat = np.array(zhat, dtype=float)
        if self.kind is ChartKind.Z:
            return zhat
        if self.kind is ChartKind.ZFACE:
            return np.append(zhat, extra)
        return polar_to_points(Weights(self.r), zhat, float(extra), float(self.side_xi))


def _odd_power(t, k: int):
    """``sig(t)^k`` of a float."""
    return float(np.sign(t) * abs(t) ** k)


def coordinate_powers(r: int) -> tuple[int, ...]:
    """The power ``k_j`` of each coordinate's map ``z_j = sig(t_j)^k_j`` (docs/theory.md §6.5, power charts):
    ``ceil(1 / (beta_{j-1} - 1))`` where Hong's exponent ``beta_{j-1}`` lies in ``(1, 2)``, else 1. The
    energies' derivatives hold ``|z_j|^(beta_{j-1} - 1)``, so a function of them is only Hoelder in ``z_j`` at
    ``z_j = 0``; in ``t_j`` that power becomes ``|t_j|^(k_j (beta_{j-1} - 1))``, with a bounded derivative."""
    beta = Exponents(Weights(r)).beta
    return tuple(math.ceil(1 / b) if b < 1 else math.ceil(1 / (b - 1)) if 1 < b < 2 else 1 for b in beta)


def sphere_charts(r: int, switching: bool, powers: tuple[int, ...] = ()) -> list[Chart]:
    """The ``2r`` charts of the sphere of ``R^r``."""
    return [
        Chart(r, axis, side, ChartKind.Z, switching=switching, powers=powers) for axis in range(r) for side in (1, -1)
    ]


def extended_charts(r: int, switching: bool, powers: tuple[int, ...] = ()) -> list[Chart]:
    """The ``2r`` ``z``-face charts and the ``4r`` polar charts of the sphere of ``R^{r+1}``."""
    faces = [(axis, side) for axis in range(r) for side in (1, -1)]
    charts = [Chart(r, a, s, ChartKind.ZFACE, switching=switching, powers=powers) for a, s in faces]
    charts += [
        Chart(r, a, s, ChartKind.POLAR, side_xi=sx, switching=switching, powers=powers)
        for sx in (1, -1)
        for a, s in faces
    ]
    return charts


def mirror(chart: Chart) -> Chart:
    """The chart of the mirror image ``x -> -x`` of ``chart``'s points: the opposite ``zhat`` face, and for a
    polar chart the opposite ``xi`` face too (docs/theory.md §6.6)."""
    side_xi = -chart.side_xi if chart.kind is ChartKind.POLAR else 0
    return replace(chart, side=-chart.side, side_xi=side_xi)


def mirror_params(chart: Chart, params: np.ndarray) -> np.ndarray:
    """The parameters on :func:`mirror` ``(chart)`` of the mirror images of the points at ``params`` (rows):
    every parameter changes sign (free ``zhat``, ``xi``, the switching parameter) except a polar chart's ``e``."""
    out = -np.asarray(params, dtype=float)
    if chart.kind is ChartKind.POLAR:
        out[..., chart.r - 1] = -out[..., chart.r - 1]
    return out + 0.0


def one_of_each_mirror_pair(charts: list[Chart]) -> list[Chart]:
    """The charts of ``charts`` that keep, of each pair ``chart, mirror(chart)``, the one with ``zhat`` face side
    ``+1`` (``z`` faces) or ``xi = +1`` (polar): enough for a function with ``f(-x) = f(x)`` (§6.6)."""
    return [c for c in charts if (c.side_xi if c.kind is ChartKind.POLAR else c.side) > 0]


def locate(charts: list[Chart], point) -> tuple[Chart, np.ndarray] | None:
    """A chart of ``charts`` holding ``point`` (of ``R^r`` or ``R^{r+1}``, on the sphere) and its parameters there
    (up to rounding: the parameters of a nearby point of the chart); ``None`` if none holds it."""
    x = np.asarray(point, dtype=float)
    r = charts[0].r
    z = x[:r]
    switching, powers = charts[0].switching, charts[0].powers
    on_face = np.flatnonzero(np.abs(z) == 1.0)
    if len(on_face):
        axis = int(on_face[0])
        kind = ChartKind.Z if len(x) == r else ChartKind.ZFACE
        zhat, tail = z, [] if kind is ChartKind.Z else [float(x[r])]
        chart = Chart(r, axis, int(np.sign(z[axis])), kind, switching=switching, powers=powers)
    elif len(x) == r + 1 and abs(x[r]) == 1.0:
        w = Weights(r)
        eps = float(w.norm(z)) if np.any(z) else 0.0
        zhat = w.dilate(z, 1 / eps) if eps > 0 else np.eye(r)[0]
        axis = int(np.argmax(np.abs(zhat)))
        e = eps ** float(w.q)
        zhat, tail = np.clip(zhat, -1.0, 1.0), [min(e, 1.0)]
        chart = Chart(
            r,
            axis,
            int(np.sign(zhat[axis])),
            ChartKind.POLAR,
            side_xi=int(np.sign(x[r])),
            switching=switching,
            powers=powers,
        )
    else:
        return None
    if chart not in charts:
        return None
    free = [parameter(float(zhat[j]), chart.power(j)) for j in range(r) if j != axis]
    params = np.array(free + tail + ([0.0] if switching else []), dtype=float)
    return chart, params


def parameter(z: float, k: int) -> float:
    """The parameter ``t = sig(z)^(1/k)`` of a coordinate ``z = sig(t)^k`` (up to rounding)."""
    return float(np.sign(z) * abs(z) ** (1.0 / k)) if k > 1 else z


def box_params(lo: np.ndarray, hi: np.ndarray) -> list[Interval]:
    """The parameter components of the boxes ``[lo, hi]`` (``(N, dim)`` arrays) as Intervals."""
    return [Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])]


def point_params(chart: Chart, points: np.ndarray) -> list[Interval]:
    """Degenerate boxes at ``points``; the switching parameter stays ``[-1, 1]``, so a value there holds for
    every Filippov selection and never rests on a rounding-dependent side of the surface."""
    params = [Interval.point(points[:, j]) for j in range(points.shape[1])]
    if chart.switching:
        params[-1] = Interval(-np.ones(len(points)), np.ones(len(points)))
    return params


def bisect(lo: np.ndarray, hi: np.ndarray, axis: np.ndarray):
    """Both halves of each box along its ``axis`` (left halves first); boxes whose side there has no float
    strictly inside cannot be split and come back as the mask ``blocked``."""
    rows = np.arange(len(lo))
    a, b = lo[rows, axis], hi[rows, axis]
    mid = 0.5 * a + 0.5 * b
    ok = (a < mid) & (mid < b)
    lo, hi, mid, rows = lo[ok], hi[ok], mid[ok], np.arange(int(ok.sum()))
    axis = axis[ok]
    left_hi, right_lo = hi.copy(), lo.copy()
    left_hi[rows, axis] = mid
    right_lo[rows, axis] = mid
    return np.concatenate([lo, right_lo]), np.concatenate([left_hi, hi]), ~ok


def initial_boxes(chart: Chart, count: int):
    """The chart's box cut into ``count`` (rounded up to a power of 2) equal boxes, halving the widest side."""
    lo, hi = chart.lo[None, :], chart.hi[None, :]
    while lo.shape[1] and len(lo) < count:
        lo, hi, _ = bisect(lo, hi, np.argmax(hi - lo, axis=1))
    return lo, hi
