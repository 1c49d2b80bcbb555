"""The sampled certificate of a tuning: hypotheses H1-H3, Theorems 1-3 and Proposition 1 (THEORY 2-6).

:func:`check_tuning` samples both spheres, refines every extremum locally,
confirms counterexamples in 50-digit arithmetic and returns a frozen
:class:`~certify.core.results.CheckResult` in which every value is labelled
``sampled``, ``refuted`` or ``not_applicable`` (``certified`` is the rigorous
stage's, ``certify.rigorous.stage``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mpmath
import numpy as np

from certify.core.refine import refine_minimum
from certify.core.results import (
    H1,
    H2,
    H3,
    CheckResult,
    Hypotheses,
    Prop1,
    Status,
    Theorem1,
    Theorem2,
    Theorem3,
)
from certify.core.sphere import polar_to_points, sample_extended, sample_sphere
from certify.sampled import extrema as K
from certify.synthesis.cutting_planes import Synthesis, SynthesisOptions, synthesise
from controllers import components, make_controller
from controllers.arith.floats import mpmath_namespace
from controllers.host import HostGains, host_terms
from controllers.plants import PAPER_PLANT, PlantBounds
from controllers.validation import InvalidParameterError, check_positive
from reports.text import point

from .hypotheses import best, finite, hypotheses, hypothesis_h1
from .perturbed import prop1, theorem2, theorem3

__all__ = [
    "CheckOptions",
    "check_tuning",
    "check_h1",
    "check_integral_gains",
    "Problem",
    "LYAPUNOV",
    "lyapunov_controller",
]

LYAPUNOV = ("hong", "synthesised")

PAPER_INITIAL_STATE = (-5.0, 2.0, 4.0, 4.0)


@dataclass(frozen=True)
class CheckOptions:
    """How hard to look. ``samples`` points on the sphere of ``R^{r+1}``, half as many on that of ``R^r``."""

    samples: int = 200_000
    seed: int = 0
    decay_fraction: float = 0.5
    reset_period: float = 1.0
    refine_starts: int = 6
    initial_state: tuple | None = None

    def __post_init__(self):
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 100:
            raise InvalidParameterError(f"`samples` must be an integer >= 100, got {self.samples!r}.")
        if not (0 < self.decay_fraction < 1):
            raise InvalidParameterError(f"`decay_fraction` must lie in (0, 1), got {self.decay_fraction}.")
        check_positive("reset_period", self.reset_period)


@dataclass(frozen=True)
class Problem:
    """A tuning to check: the controller, the HOST gains and the plant bounds."""

    controller: object
    gains: HostGains
    plant: PlantBounds

    @property
    def r(self) -> int:
        return self.controller.r

    def chain_at(self, z: np.ndarray):
        """Controller terms at ``z``; the printed modified Hong reading is singular (``inf``, NaN)
        on ``{w_{r-1} = 0}``, which the constants treat as data, so numpy is not asked to warn."""
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            return self.controller.terms(components(z))

    def host_at(self, x: np.ndarray):
        """Closed-loop pieces at points ``x = (z, xi)`` of shape ``(N, r+1)``."""
        t = self.chain_at(x[..., : self.r])
        return host_terms(t.chain, x[..., self.r], self.gains)

    def mp_terms(self, point):
        with mpmath.workdps(50):
            z = tuple(mpmath.mpf(float(c)) for c in point[: self.r])
            return self.controller.terms(z, mpmath_namespace)

    def mp_host(self, point):
        t = self.mp_terms(point)
        with mpmath.workdps(50):
            return host_terms(t.chain, mpmath.mpf(float(point[self.r])), self.gains, mpmath_namespace)


def _extended_points(problem, z, t, opts, rng):
    ext = sample_extended(len(z), opts.samples, rng)
    h = host_terms(ext.chain(t.chain), ext.xi, problem.gains)
    pts = polar_to_points(problem.controller.weights, z[ext.index], ext.e, ext.xi)
    return pts, h


def _pieces(h) -> K.LyapunovPieces:
    return K.LyapunovPieces(a=h.a, b=h.b, P=h.V * h.sqrtV, Q=h.chain.zr * h.xi)


def _optimal(pieces: K.LyapunovPieces):
    """``(A_pos, A_dec, blocked, A*, d(A*), argmin index)``; ``A*`` is ``None`` when ``blocked``: the
    indices of points where no ``A`` works, or of the point whose ``A_up`` is below ``max(A_pos, A_dec)``."""
    A_pos, _ = K.positivity_bound(pieces)
    A_dec, _, blocked = K.decrease_bound(pieces)
    A_up, i_up = K.increase_limit(pieces)
    if len(blocked):
        return A_pos, A_dec, blocked, None, None, None
    if A_up <= max(A_pos, A_dec):
        return A_pos, A_dec, np.array([i_up]), None, None, None
    return (A_pos, A_dec, blocked, *K.optimal_A(pieces, max(A_pos, A_dec), A_up))


def _no_A(pts, pieces, A_pos, blocked) -> Theorem1:
    """Theorem 1 refuted on the samples: at a point ``a >= 0`` and ``b >= 0``, so no ``A`` gives
    ``Wdot < 0``; or ``a > 0`` there, so ``Wdot < 0`` needs an ``A`` below what other points need."""
    i = int(blocked[0])
    a, b = pieces.a[i], pieces.b[i]
    if b >= 0:
        why = f"no A makes Wdot < 0 at {point(pts[i])}: a = {a:.3g} >= 0 and b = {b:.3g} >= 0"
    else:
        why = (
            f"Wdot < 0 at {point(pts[i])} (a = {a:.3g} > 0: V1dot > 0 there) needs A < {-b / a:.4g}, "
            f"below the A that W > 0 and Wdot < 0 need elsewhere"
        )
    return Theorem1(Status.REFUTED, A_pos=A_pos, reason=why)


def _theorem1(problem: Problem, pts, h, opts: CheckOptions):
    keep = ~problem.controller.near_switching(components(pts[:, : problem.r]))
    if not keep.all():  # float formulas on a switching surface are no Filippov selection (THEORY 7)
        pts, h = pts[keep], _select_host(h, keep)
    # Refine the extrema behind A_pos and A_dec: a sliver where b/(-a) peaks makes A too small.
    extra = _refine_A_bounds(problem, pts, _pieces(h), opts)
    extra = _off_surface(problem, extra)
    if len(extra):
        pts, h = np.concatenate([pts, extra]), _concat_host(h, problem.host_at(extra))
    pieces = _pieces(h)
    A_pos, A_dec, blocked, A, d, imin = _optimal(pieces)
    if len(blocked):
        return _no_A(pts, pieces, A_pos, blocked), pts, h, None

    def ratio_at(points, A=A):
        hh = problem.host_at(points)
        return -hh.Wdot(A) / np.cbrt(hh.W(A)) ** 2

    ratio = -pieces.Wdot(A) / np.cbrt(pieces.W(A)) ** 2
    starts = pts[best(finite(ratio, 1e300), opts.refine_starts)]
    starts = starts[np.max(np.abs(starts[:, : problem.r]), axis=1) > 0]  # z = 0 is kept as sampled
    if len(starts):
        refined = _off_surface(problem, refine_minimum(ratio_at, starts))
        pts, h = np.concatenate([pts, refined]), _concat_host(h, problem.host_at(refined))
        pieces = _pieces(h)
        A_pos, A_dec, blocked, A, d, imin = _optimal(pieces)
        if len(blocked):
            return _no_A(pts, pieces, A_pos, blocked), pts, h, None
    n = opts.samples
    history = tuple((m, _optimal(pieces.head(m))[4]) for m in (n // 10, n // 3)) + ((n, d),)
    th1 = Theorem1(
        Status.SAMPLED, A_pos=A_pos, A_dec=A_dec, A=A, d=d, argmin=tuple(pts[imin]), samples=len(pts), history=history
    )
    return th1, pts, h, pieces


def _off_surface(problem: Problem, points: np.ndarray) -> np.ndarray:
    """Refined points without those a local search drove onto a switching surface, where the float
    formulas (``sign(0) = 0``) evaluate no Filippov selection (THEORY 7); the rigorous stage covers it."""
    return points[~problem.controller.near_switching(components(points[:, : problem.r]))] if len(points) else points


def _refine_A_bounds(problem: Problem, pts, pieces, opts: CheckOptions) -> np.ndarray:
    """Local maximisation of ``z_r xi / V^{3/2}`` and of ``b / (-a)`` from their best samples (``z != 0``)."""

    def pos(points):
        hh = problem.host_at(points)
        return -(hh.chain.zr * hh.xi) / (hh.V * hh.sqrtV)

    def dec(points):
        hh = problem.host_at(points)
        return np.where(hh.a < 0, hh.b / np.where(hh.a < 0, hh.a, -1.0), np.inf)  # = -b/(-a)

    with np.errstate(divide="ignore", invalid="ignore"):
        neg = pieces.a < 0
        dec_ratio = np.where(neg, pieces.b / np.where(neg, -pieces.a, 1.0), -np.inf)
        found = []
        for values, fun in ((pieces.Q / pieces.P, pos), (dec_ratio, dec)):
            starts = pts[best(-finite(values, -1e300), opts.refine_starts)]
            starts = starts[np.max(np.abs(starts[:, : problem.r]), axis=1) > 0]
            if len(starts):
                found.append(refine_minimum(fun, starts))
    return np.concatenate(found) if found else np.empty((0, pts.shape[1]))


def _host_map(fn, *hs):
    """The closed-loop pieces (the fields the constants use) with ``fn`` applied across ``hs`` field by field."""
    from controllers.host import HostTerms

    chain = type(hs[0].chain)(
        *(fn(*(np.asarray(getattr(h.chain, f)) for h in hs)) for f in ("V1", "V1dot", "u0", "drV1", "zr"))
    )
    return HostTerms(
        chain=chain, gains=hs[0].gains, **{f: fn(*(getattr(h, f) for h in hs)) for f in ("xi", "V", "sqrtV", "a", "b")}
    )


def _select_host(h, keep):
    """The closed-loop pieces at the points ``keep`` selects."""
    return _host_map(lambda x: x[keep], h)


def _concat_host(h, hr):
    """Samples and refined points in one set of closed-loop pieces."""
    return _host_map(lambda x, y: np.concatenate([x, y]), h, hr)


def check_tuning(
    order: int,
    controller: str,
    gains,
    kP: float = 1.0,
    kI: float = 1.0,
    plant: PlantBounds = PAPER_PLANT,
    options: CheckOptions = CheckOptions(),
    lyapunov: str = "hong",
    synthesis: SynthesisOptions | Synthesis = SynthesisOptions(),
) -> CheckResult:
    """The sampled certificate of the HOST tuning ``(controller, l = gains, kP, kI)`` for ``plant``.

    ``lyapunov``: ``hong`` (Hong's ``V1``) or ``synthesised`` (``V = F + W_r`` found by
    :func:`certify.synthesis.cutting_planes.synthesise` with ``synthesis``, or given as a :class:`Synthesis` for
    this controller; the result's ``synthesis`` records it).

    **Returns:** a :class:`CheckResult`; hypotheses that fail are ``refuted`` with a counterexample
    confirmed in 50-digit arithmetic, and whatever depends on them is ``not_applicable``.
    """
    return check_integral_gains(order, controller, gains, ((kP, kI),), plant, options, lyapunov, synthesis)[0]


def check_h1(order: int, controller: str, gains, options: CheckOptions = CheckOptions()) -> H1:
    """H1 of Hong's ``V1`` on samples alone: the ``hypotheses.H1`` that :func:`check_tuning` gives for these
    gains (the same samples and refinement), without H2, H3 and the theorems."""
    ctrl = make_controller(controller, order, gains)
    z = sample_sphere(ctrl, max(options.samples // 2, 50), np.random.default_rng(options.seed)).z
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return hypothesis_h1(Problem(ctrl, HostGains(), PAPER_PLANT), z, options)


def check_integral_gains(
    order: int,
    controller: str,
    gains,
    integral_gains,
    plant: PlantBounds = PAPER_PLANT,
    options: CheckOptions = CheckOptions(),
    lyapunov: str = "hong",
    synthesis: SynthesisOptions | Synthesis = SynthesisOptions(),
) -> list[CheckResult]:
    """:func:`check_tuning` for each pair ``(kP, kI)`` of ``integral_gains``, in order; each result is the
    one :func:`check_tuning` returns for it. ``V1`` and the hypotheses H1-H3 do not depend on ``kP, kI``
    (docs/theory.md §2): they are sampled, refined and confirmed once for all pairs."""
    if lyapunov not in LYAPUNOV:
        raise InvalidParameterError(f"`lyapunov` must be one of {', '.join(LYAPUNOV)}, got {lyapunov!r}.")
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # singular sets are data here
        base = _hypotheses_of(order, controller, gains, options, lyapunov, synthesis)
        return [_check(base, float(kP), float(kI), plant) for kP, kI in integral_gains]


def lyapunov_controller(result: CheckResult):
    """The controller object a result was computed with: the base controller, or it with the synthesised ``V1``."""
    inp = result.input
    base = make_controller(inp["controller"], inp["order"], inp["gains"])
    if inp.get("lyapunov", "hong") == "hong":
        return base
    from controllers.synthesised import Synthesised

    if result.synthesis is None or result.synthesis.get("status") != "found":
        raise InvalidParameterError("this result has no synthesised Lyapunov function.")
    return Synthesised.from_spec(base, result.synthesis)


def _no_synthesis(inputs, syn) -> CheckResult:
    """H1 for the family: ``refuted`` with an exactly checked Farkas certificate, else ``not_applicable``."""
    status = Status.REFUTED if syn.status == "infeasible" else Status.NOT_APPLICABLE
    reason = f"synthesis {syn.status}: {syn.message}"
    h1 = H1(status, c=None, argmin=None, reason=reason)
    na = H2(Status.NOT_APPLICABLE, max_drV1_u0=None, argmax=())
    h3 = H3(Status.NOT_APPLICABLE, v1=None, argmax=())
    why = "no synthesised Lyapunov function"
    return CheckResult(
        inputs,
        Hypotheses(h1, na, h3, samples=0),
        Theorem1(Status.NOT_APPLICABLE, reason=why),
        Theorem2(Status.NOT_APPLICABLE, reason=why),
        Theorem3(Status.NOT_APPLICABLE, reason=why),
        Prop1(Status.NOT_APPLICABLE, reason=why),
        {"synthesis": syn.seconds},
        synthesis=syn.to_dict(),
    )


@dataclass(frozen=True)
class _Sampled:
    """What a check shares across integral gains: the controller (with its ``V1``), the sphere samples of
    ``R^r``, the hypotheses there, and the random stream as it stood after drawing them."""

    inputs: dict
    controller: object
    options: CheckOptions
    z: np.ndarray | None
    terms: object
    hypotheses: Hypotheses | None
    rng_state: dict | None
    timings: dict
    record: dict | None
    no_synthesis: Synthesis | None = None


def _hypotheses_of(order, controller, gains, options, lyapunov, synthesis_options) -> _Sampled:
    ctrl = make_controller(controller, order, gains)
    if options.initial_state is None and order == 4:
        options = CheckOptions(**{**options.__dict__, "initial_state": PAPER_INITIAL_STATE})
    inputs = dict(
        order=order,
        controller=controller,
        gains=list(ctrl.gains),
        samples=options.samples,
        seed=options.seed,
        decay_fraction=options.decay_fraction,
        reset_period=options.reset_period,
        lyapunov=lyapunov,
        initial_state=None if options.initial_state is None else list(options.initial_state),
    )
    timings, record = {}, None
    if lyapunov == "synthesised":
        if isinstance(synthesis_options, Synthesis):
            syn = synthesis_options
            if syn.lyapunov is not None and (syn.lyapunov.name, syn.lyapunov.gains) != (ctrl.name, ctrl.gains):
                raise InvalidParameterError("`synthesis` was found for another controller or other gains.")
        else:
            syn = synthesise(ctrl, synthesis_options)
        timings["synthesis"] = syn.seconds
        if syn.lyapunov is None:
            return _Sampled(inputs, ctrl, options, None, None, None, None, timings, None, no_synthesis=syn)
        ctrl, record = syn.lyapunov, syn.to_dict()
    rng = np.random.default_rng(options.seed)
    clock = time.perf_counter()
    z = sample_sphere(ctrl, max(options.samples // 2, 50), rng).z
    hyp, t = hypotheses(Problem(ctrl, HostGains(), PAPER_PLANT), z, options)
    timings["hypotheses"] = time.perf_counter() - clock
    return _Sampled(inputs, ctrl, options, z, t, hyp, rng.bit_generator.state, timings, record)


def _inputs(base: _Sampled, kP: float, kI: float, plant: PlantBounds) -> dict:
    i = dict(base.inputs)
    head = {k: i.pop(k) for k in ("order", "controller", "gains")}
    bounds = dict(
        gamma_m=plant.gamma_m,
        gamma_M=plant.gamma_M,
        gamma_dot_max=plant.gammabar,
        phi_dot_max=plant.phibar,
        phi_max=plant.phi_M,
    )
    return dict(**head, kP=kP, kI=kI, plant=bounds, **i)


def _check(base: _Sampled, kP: float, kI: float, plant: PlantBounds) -> CheckResult:
    inputs, hyp, record, options = _inputs(base, kP, kI, plant), base.hypotheses, base.record, base.options
    if base.no_synthesis is not None:
        return _no_synthesis(inputs, base.no_synthesis)
    timings = dict(base.timings)
    problem = Problem(base.controller, HostGains(kP, kI), plant)
    rng = np.random.default_rng(options.seed)
    rng.bit_generator.state = base.rng_state
    z, t = base.z, base.terms
    if not hyp.hold:
        na = "a hypothesis of Theorem 1 is refuted"
        return CheckResult(
            inputs,
            hyp,
            Theorem1(Status.NOT_APPLICABLE, reason=na),
            Theorem2(Status.NOT_APPLICABLE, reason=na),
            Theorem3(Status.NOT_APPLICABLE, reason=na),
            Prop1(Status.NOT_APPLICABLE, reason=na),
            timings,
            synthesis=record,
        )
    clock = time.perf_counter()
    pts, h = _extended_points(problem, z, t, options, rng)
    th1, pts, h, pieces = _theorem1(problem, pts, h, options)
    timings["theorem1"] = time.perf_counter() - clock
    if th1.status is Status.REFUTED:
        na = "Theorem 1 is refuted"
        return CheckResult(
            inputs,
            hyp,
            th1,
            Theorem2(Status.NOT_APPLICABLE, reason=na),
            Theorem3(Status.NOT_APPLICABLE, reason=na),
            Prop1(Status.NOT_APPLICABLE, reason=na),
            timings,
            synthesis=record,
        )
    clock = time.perf_counter()
    v1 = hyp.H3.v1
    th2 = theorem2(problem, pts, h, pieces, th1, v1, options)
    th3 = theorem3(problem, h, pieces, th1, th2, v1, options)
    pr1 = prop1(problem, h, pieces, th1, th2)
    timings["theorems2_3_prop1"] = time.perf_counter() - clock
    return CheckResult(inputs, hyp, th1, th2, th3, pr1, timings, synthesis=record)
