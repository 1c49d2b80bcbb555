"""The sampled Theorem 1 on the sphere of ``R^{r+1}``: ``A``, ``d`` and where they are attained
(paper Theorem 1 and (3), docs/theory.md §2).

``W = A V^{3/2} - z_r xi`` is positive iff ``A > A_pos``, decreases iff ``A > A_dec``, and the decay
``d(A) = min -Wdot / W^{2/3}`` is maximised over the admissible ``A``. The extrema behind ``A_pos``,
``A_dec`` and ``d`` are refined locally; points within rounding of a switching surface are left out,
as a float evaluation there (``sign(0) = 0``) is no Filippov selection (docs/theory.md §7): the
rigorous stage covers them.

``A`` is an optimisation over ``A`` on top of the extrema of three specifications, not one extremum
(:mod:`.extrema`): their ratios come from the specifications (:func:`~.extrema.theorem1_ratio`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certify.core.problem import Problem
from certify.core.refine import refine_minimum
from certify.core.results import Status, Theorem1
from certify.core.sphere import polar_to_points, sample_extended
from certify.theorems.specification import Constant
from controllers import components
from controllers.host import HostTerms, host_terms

from . import extrema as K
from .extremum import best, finite

__all__ = ["AChoice", "extended_samples", "sample_theorem1", "select_host", "concat_host", "refine_A_bounds"]


def extended_samples(problem: Problem, z: np.ndarray, t, n: int, rng) -> tuple[np.ndarray, HostTerms]:
    """``n`` points of the sphere of ``R^{r+1}`` over the samples ``z`` of that of ``R^r`` (with terms ``t``),
    and the closed-loop pieces there."""
    ext = sample_extended(len(z), n, rng)
    h = host_terms(ext.chain(t.chain), ext.xi, problem.gains)
    return polar_to_points(problem.controller.weights, z[ext.index], ext.e, ext.xi), h


def _host_map(fn, *hs) -> HostTerms:
    """The closed-loop pieces (the fields the constants use) with ``fn`` applied across ``hs`` field by field."""
    chain = type(hs[0].chain)(
        *(fn(*(np.asarray(getattr(h.chain, f)) for h in hs)) for f in ("V1", "V1dot", "u0", "drV1", "zr"))
    )
    return HostTerms(
        chain=chain, gains=hs[0].gains, **{f: fn(*(getattr(h, f) for h in hs)) for f in ("xi", "V", "sqrtV", "a", "b")}
    )


def select_host(h: HostTerms, keep) -> HostTerms:
    """The closed-loop pieces at the points ``keep`` selects."""
    return _host_map(lambda x: x[keep], h)


def concat_host(h: HostTerms, more: HostTerms) -> HostTerms:
    """Samples and refined points in one set of closed-loop pieces."""
    return _host_map(lambda x, y: np.concatenate([x, y]), h, more)


def _off_surface(problem: Problem, points: np.ndarray) -> np.ndarray:
    """``points`` without those within rounding of a switching surface (see the module docstring)."""
    return points[~problem.controller.near_switching(components(points[:, : problem.r]))] if len(points) else points


@dataclass(frozen=True)
class AChoice:
    """How ``A`` is chosen: ``A`` itself, or ``(1 + above) max(A_pos, A_dec)`` (on the samples), or by default
    ``A* = argmax d(A)``. ``A*`` gives the fastest decay; a plant's theorem may want ``A`` near its lower limit
    (docs/theory.md §5.1: ``delta0'`` is at most ``1 / (1 + (3/2) A v1 / sqrt(2 kI))``)."""

    A: float | None = None
    above: float | None = None


def _optimal(pieces: K.LyapunovPieces, choice: AChoice = AChoice()):
    """``(A_pos, A_dec, blocked, A, d(A), argmin index)`` with ``A`` by ``choice``; ``A`` is ``None`` when
    ``blocked``: the indices of points where no ``A`` works, or of the point whose ``A_up`` is below
    ``max(A_pos, A_dec)`` (or below the chosen ``A``); a chosen ``A`` at most ``max(A_pos, A_dec)`` blocks at
    the point that needs more."""
    A_pos, i_pos = K.positivity_bound(pieces)
    A_dec, i_dec, blocked = K.decrease_bound(pieces)
    A_up, i_up = K.increase_limit(pieces)
    if len(blocked):
        return A_pos, A_dec, blocked, None, None, None
    low = max(A_pos, A_dec)
    if A_up <= low:
        return A_pos, A_dec, np.array([i_up]), None, None, None
    if choice.A is None and choice.above is None:
        return (A_pos, A_dec, blocked, *K.optimal_A(pieces, low, A_up))
    A = choice.A if choice.A is not None else (1 + choice.above) * low
    if A <= low or A >= A_up:
        return A_pos, A_dec, np.array([i_up if A >= A_up else (i_pos if A_pos >= A_dec else i_dec)]), A, None, None
    return (A_pos, A_dec, blocked, A, *K.decay_rate(pieces, A))


def _no_A(pts, pieces, A_pos, blocked, A=None) -> Theorem1:
    """Theorem 1 refuted on the samples: at a point ``a >= 0`` and ``b >= 0``, so no ``A`` gives
    ``Wdot < 0``; or ``a > 0`` there, so ``Wdot < 0`` needs an ``A`` below what other points need; or, for a
    chosen ``A``, a point where ``W > 0`` or ``Wdot < 0`` fails at that ``A``."""
    i = int(blocked[0])
    a, b = pieces.a[i], pieces.b[i]
    point = tuple(float(x) for x in pts[i])
    if A is not None:
        why = f"with the chosen A = {A:.6g}, W > 0 or Wdot < 0 fails on the samples at {point}"
        return Theorem1(Status.REFUTED, A_pos=A_pos, A=A, reason=why)
    if b >= 0:
        why = f"no A makes Wdot < 0 at {point}: a = {a:.3g} >= 0 and b = {b:.3g} >= 0"
    else:
        why = (
            f"Wdot < 0 at {point} (a = {a:.3g} > 0: V1dot > 0 there) needs A < {-b / a:.4g}, "
            f"below the A that W > 0 and Wdot < 0 need elsewhere"
        )
    return Theorem1(Status.REFUTED, A_pos=A_pos, reason=why)


def refine_A_bounds(problem: Problem, pts, h: HostTerms, starts: int) -> np.ndarray:
    """Local maximisation of ``z_r xi / V^{3/2}`` and of ``b / (-a)`` from their best samples (``z != 0``):
    a sliver where ``b / (-a)`` peaks would make ``A`` too small."""

    def pos(points):
        return -K.theorem1_ratio(Constant.A_POS, problem.host_at(points))

    def dec(points):
        hh = problem.host_at(points)
        return np.where(hh.a < 0, -K.theorem1_ratio(Constant.A_DEC, hh), np.inf)

    with np.errstate(divide="ignore", invalid="ignore"):
        dec_values = np.where(h.a < 0, K.theorem1_ratio(Constant.A_DEC, h), -np.inf)
        found = []
        for values, fun in ((K.theorem1_ratio(Constant.A_POS, h), pos), (dec_values, dec)):
            x0 = pts[best(-finite(values, -1e300), starts)]
            x0 = x0[np.max(np.abs(x0[:, : problem.r]), axis=1) > 0]
            if len(x0):
                found.append(refine_minimum(fun, x0))
    return np.concatenate(found) if found else np.empty((0, pts.shape[1]))


def sample_theorem1(problem: Problem, pts: np.ndarray, h: HostTerms, samples: int, starts: int, choice=AChoice()):
    """Theorem 1 on the extended samples ``pts`` with pieces ``h``, ``A`` by ``choice`` (:class:`AChoice`).

    **Returns:** ``(Theorem1, points, closed-loop pieces at them, LyapunovPieces of those)``; the points
    include the refined ones.
    """
    keep = ~problem.controller.near_switching(components(pts[:, : problem.r]))
    if not keep.all():
        pts, h = pts[keep], select_host(h, keep)
    extra = _off_surface(problem, refine_A_bounds(problem, pts, h, starts))
    if len(extra):
        pts, h = np.concatenate([pts, extra]), concat_host(h, problem.host_at(extra))
    pieces = K.LyapunovPieces.of(h)
    A_pos, A_dec, blocked, A, d, imin = _optimal(pieces, choice)
    if len(blocked):
        return _no_A(pts, pieces, A_pos, blocked, A=A), pts, h, pieces

    def ratio_at(points, A=A):
        return K.theorem1_ratio(Constant.DECAY, problem.host_at(points), A)

    x0 = pts[best(finite(K.theorem1_ratio(Constant.DECAY, pieces, A), 1e300), starts)]
    x0 = x0[np.max(np.abs(x0[:, : problem.r]), axis=1) > 0]  # z = 0 is kept as sampled
    if len(x0):
        refined = _off_surface(problem, refine_minimum(ratio_at, x0))
        pts, h = np.concatenate([pts, refined]), concat_host(h, problem.host_at(refined))
        pieces = K.LyapunovPieces.of(h)
        A_pos, A_dec, blocked, A, d, imin = _optimal(pieces, choice)
        if len(blocked):
            return _no_A(pts, pieces, A_pos, blocked, A=A), pts, h, pieces
    history = tuple((m, _optimal(pieces.head(m), choice)[4]) for m in (samples // 10, samples // 3)) + ((samples, d),)
    th1 = Theorem1(
        Status.SAMPLED,
        A_pos=A_pos,
        A_dec=A_dec,
        A=A,
        d=d,
        argmin=tuple(float(x) for x in pts[imin]),
        samples=len(pts),
        history=history,
    )
    return th1, pts, h, pieces
