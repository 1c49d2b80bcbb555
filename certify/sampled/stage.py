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
    Counterexample,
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

from .box_program import SolverError, largest_box

__all__ = ["CheckOptions", "check_tuning", "Problem", "LYAPUNOV", "lyapunov_controller"]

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
        for name, low in (("seed", 0), ("refine_starts", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InvalidParameterError(f"`{name}` must be an integer >= {low}, got {value!r}.")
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


def _finite(values: np.ndarray, fill: float) -> np.ndarray:
    return np.where(np.isfinite(values), values, fill)


def _best(values: np.ndarray, k: int) -> np.ndarray:
    k = min(k, len(values))
    return np.argpartition(values, k - 1)[:k]


def _positivity(problem: Problem, z: np.ndarray, V: np.ndarray) -> H1 | None:
    """A synthesised ``V`` is positive only on samples: ``H1`` is refuted where ``V <= 0`` (50 digits)."""
    i = int(np.argmin(V))
    if not V[i] <= 0:
        return None
    with mpmath.workdps(50):
        value = problem.mp_terms(z[i]).V0
    if value > 0:
        return None
    return H1(
        Status.REFUTED,
        c=None,
        argmin=tuple(z[i]),
        counterexample=Counterexample(tuple(z[i]), float(V[i]), mpmath.nstr(value, 20), "V > 0"),
    )


def _hypotheses(problem: Problem, z: np.ndarray, opts: CheckOptions) -> tuple[Hypotheses, np.ndarray]:
    t = problem.chain_at(z)
    n = len(z)

    def h1_ratio(pts):
        tt = problem.chain_at(pts)
        return -tt.V1dot / np.sqrt(tt.V1)

    ratio = _finite(-t.V1dot / np.sqrt(t.V1), -np.inf)
    starts = z[_best(_finite(ratio, -1e300), opts.refine_starts)]
    refined = refine_minimum(h1_ratio, starts)
    all_z = np.concatenate([z, refined])
    all_ratio = np.concatenate([ratio, _finite(h1_ratio(refined), -np.inf)])
    history = tuple((m, float(ratio[:m].min())) for m in (n // 10, n // 3, n))
    h1 = _h1(problem, all_z, all_ratio, history)
    if problem.controller.lyapunov == "synthesised":
        h1 = _positivity(problem, z, t.V0) or h1

    prod = t.drV1 * t.u0
    i2 = int(np.argmax(prod))
    h2 = H2(status=Status.SAMPLED, max_drV1_u0=float(prod[i2]), argmax=tuple(z[i2]))
    if prod[i2] > 0:
        mp = problem.mp_terms(z[i2])
        if mp.drV1 * mp.u0 > 0:
            h2 = H2(
                Status.REFUTED,
                float(prod[i2]),
                tuple(z[i2]),
                Counterexample(tuple(z[i2]), float(prod[i2]), mpmath.nstr(mp.drV1 * mp.u0, 20), "d_r V1 u0 <= 0"),
            )

    absd = np.abs(t.drV1)
    starts = z[_best(-absd, opts.refine_starts)]
    refined = refine_minimum(lambda p: -np.abs(problem.chain_at(p).drV1), starts)
    all_v = np.concatenate([absd, np.abs(problem.chain_at(refined).drV1)])
    i3 = int(np.argmax(all_v))
    arg3 = np.concatenate([z, refined])[i3]
    v1 = float(all_v[i3])
    h3 = H3(
        status=Status.SAMPLED if np.isfinite(v1) else Status.REFUTED,
        v1=v1,
        argmax=tuple(arg3),
        history=tuple((m, float(absd[:m].max())) for m in (n // 10, n // 3, n)),
    )
    return Hypotheses(H1=h1, H2=h2, H3=h3, samples=n), t


def _h1(problem: Problem, z, ratio, history) -> H1:
    """``c = min -V1dot / V1^{1/2}``; refuted when ``V1dot >= 0`` at a point, confirmed in 50 digits."""
    order = np.argsort(ratio)
    for i in order[:20]:
        if ratio[i] > 0:
            break
        mp = problem.mp_terms(z[i])
        if not mp.V1 > 0:
            continue  # V = 0 on the sphere: no ratio here (a synthesised V is refuted by its positivity check)
        with mpmath.workdps(50):
            value = mp.V1dot / mpmath.sqrt(mp.V1)
        if value >= 0:
            return H1(
                Status.REFUTED,
                c=None,
                argmin=tuple(z[i]),
                history=history,
                counterexample=Counterexample(
                    tuple(z[i]), float(-ratio[i]), mpmath.nstr(value, 20), "V1dot / V1^(1/2) < 0"
                ),
            )
    keep = ratio > 0
    i = int(np.flatnonzero(keep)[np.argmin(ratio[keep])]) if keep.any() else int(order[0])
    return H1(Status.SAMPLED, c=float(ratio[i]), argmin=tuple(z[i]), history=history)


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
        why = f"no A makes Wdot < 0 at {tuple(pts[i])}: a = {a:.3g} >= 0 and b = {b:.3g} >= 0"
    else:
        why = (
            f"Wdot < 0 at {tuple(pts[i])} (a = {a:.3g} > 0: V1dot > 0 there) needs A < {-b / a:.4g}, "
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
    starts = pts[_best(_finite(ratio, 1e300), opts.refine_starts)]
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
            starts = pts[_best(-_finite(values, -1e300), opts.refine_starts)]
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


def _flow_margin(h, pieces, A, decay):
    """``beta = (-Wdot_nom - d' W^{2/3}) / W^{2/3}`` and the normaliser ``W^{2/3}``."""
    W23 = np.cbrt(pieces.W(A)) ** 2
    return (-pieces.Wdot(A) - decay * W23) / W23, W23


def _theorem2(problem: Problem, pts, h, pieces, th1: Theorem1, v1: float, opts: CheckOptions) -> Theorem2:
    A, d = th1.A, th1.d
    decay = opts.decay_fraction * d
    beta, W23 = _flow_margin(h, pieces, A, decay)
    tau = np.abs(h.dxi_W(A)) / W23
    with np.errstate(divide="ignore"):
        phi = np.where(tau > 0, beta / tau, np.inf)
    i = int(np.argmin(phi))
    phi_star = float(phi[i])
    c2 = float(tau.max())
    phibar = problem.plant.phibar
    lambda0 = phibar / phi_star
    bound, lam = None, None
    if opts.initial_state is not None:
        lam = lambda0 if lambda0 > 0 else 1.0  # phibar = 0: any lambda > 0 is admissible; the bound uses 1
        bound = settling_time_bound(problem, A, decay, opts.initial_state, lam)
    return Theorem2(
        Status.SAMPLED,
        decay=decay,
        phi_star=phi_star,
        phi_star_paper=(d - decay) / c2,
        c2=c2,
        lambda0=lambda0,
        settling_time_bound=bound,
        settling_time_lambda=lam,
        argmin=tuple(pts[i]),
    )


def settling_time_bound(problem: Problem, A: float, decay: float, z0, lam: float, xi0: float = 0.0) -> float:
    """``T <= 3 W(D_lambda z0, xi0)^{1/3} / (d' lambda)`` (THEORY 3)."""
    y = np.asarray(z0, dtype=float) * problem.controller.weights.time_scaling(lam)
    W = problem.host_at(np.append(y, xi0)[None, :]).W(A)[0]
    return float(3 * np.cbrt(W) / (decay * lam))


def _theorem3(problem: Problem, h, pieces, th1: Theorem1, th2: Theorem2, v1: float, opts: CheckOptions) -> Theorem3:
    A, decay, plant, gains = th1.A, th2.decay, problem.plant, problem.gains
    beta, W23 = _flow_margin(h, pieces, A, decay)
    t_u, t_v, t_xi = (x / W23 for x in h.theorem3_terms(A))
    alpha = gains.kP * t_u + gains.kI * t_v
    with np.errstate(divide="ignore"):
        delta0 = float(np.min(np.where(alpha > 0, beta / alpha, np.inf)))
    c = gains.kI * v1 * opts.reset_period
    try:
        box = largest_box(alpha, t_xi, beta, c)
        box_reason = ""
    except SolverError as exc:  # delta0 and the plant's lambda0 are explicit; only the box corner is lost
        box, box_reason = None, f"no box corner: {exc}"
    ratio_jump = plant.gamma_M / plant.gamma_d * gains.kI * v1
    margin = decay - th2.c2 * ratio_jump
    margin_paper = decay / 2 - th2.c2 * ratio_jump
    rho = plant.rho
    common = dict(
        decay=decay,
        delta0=delta0,
        delta_gamma=2 * delta0 / (1 + delta0),
        phi_star=box and box.phl,
        gamma_tilde=box and box.g,
        box_rho=box and box.rho,
        reset_margin=margin,
        reset_margin_paper=margin_paper,
        reset_period=opts.reset_period,
        lp_constraints=box.constraints if box else 0,
        convergence=(
            "W^(1/3) at reset instants decreases by at least h m_R / 3 per period; "
            "exact convergence only where phi vanishes at reset instants (THEORY 4)"
        ),
    )
    if rho >= delta0:
        return Theorem3(
            Status.REFUTED,
            reason=f"the plant's rho = {rho:.4g} is not below delta0 = {delta0:.4g}"
            + (f"; {box_reason}" if box_reason else ""),
            **common,
        )
    load = (plant.phibar + gains.kI * v1 * opts.reset_period * plant.gammabar / plant.gamma_d) * t_xi
    with np.errstate(divide="ignore"):
        inv = np.where(load > 0, (beta - rho * alpha) / load, np.inf)
    lambda0 = float(1 / inv.min())
    lambda0_paper = None
    if box is not None and rho <= box.rho:
        lambda0_paper = max(plant.phibar / box.phl, plant.gammabar / (plant.gamma_d * box.g))
    if margin <= 0:
        return Theorem3(
            Status.REFUTED,
            lambda0=lambda0,
            lambda0_paper=lambda0_paper,
            reason=f"reset condition (R) fails: m_R = {margin:.4g} <= 0" + (f"; {box_reason}" if box_reason else ""),
            **common,
        )
    return Theorem3(Status.SAMPLED, lambda0=lambda0, lambda0_paper=lambda0_paper, reason=box_reason, **common)


def _prop1(problem: Problem, h, pieces, th1: Theorem1, th2: Theorem2) -> Prop1:
    A, decay, plant = th1.A, th2.decay, problem.plant
    beta, W23 = _flow_margin(h, pieces, A, decay)
    t_rho, t_phi = (x / W23 for x in h.prop1_terms(A))
    with np.errstate(divide="ignore"):
        delta0 = float(np.min(np.where(t_rho > 0, beta / t_rho, np.inf)))
    if plant.phi_M is None:
        return Prop1(Status.NOT_APPLICABLE, decay=decay, delta0=delta0, reason="the plant has no bound `phi_M`")
    rho = plant.rho
    if rho >= delta0:
        return Prop1(
            Status.REFUTED,
            decay=decay,
            delta0=delta0,
            reason=f"the plant's rho = {rho:.4g} is not below delta0' = {delta0:.4g}",
        )
    with np.errstate(divide="ignore"):
        Phi_star = float(np.min(np.where(t_phi > 0, (beta - rho * t_rho) / t_phi, np.inf)))
    Phi = plant.gamma_d * (plant.phibar * plant.gamma_M + plant.phi_M * plant.gammabar) / plant.gamma_m**2
    return Prop1(Status.SAMPLED, decay=decay, delta0=delta0, Phi_star=Phi_star, lambda0=Phi / Phi_star)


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
    if lyapunov not in LYAPUNOV:
        raise InvalidParameterError(f"`lyapunov` must be one of {', '.join(LYAPUNOV)}, got {lyapunov!r}.")
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # singular sets are data here
        return _check(order, controller, gains, kP, kI, plant, options, lyapunov, synthesis)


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


def _check(order, controller, gains, kP, kI, plant, options, lyapunov, synthesis_options) -> CheckResult:
    ctrl = make_controller(controller, order, gains)
    if options.initial_state is None and order == 4:
        options = CheckOptions(**{**options.__dict__, "initial_state": PAPER_INITIAL_STATE})
    inputs = dict(
        order=order,
        controller=controller,
        gains=list(ctrl.gains),
        kP=kP,
        kI=kI,
        plant=dict(
            gamma_m=plant.gamma_m,
            gamma_M=plant.gamma_M,
            gamma_dot_max=plant.gammabar,
            phi_dot_max=plant.phibar,
            phi_max=plant.phi_M,
        ),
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
            return _no_synthesis(inputs, syn)
        ctrl, record = syn.lyapunov, syn.to_dict()
    problem = Problem(ctrl, HostGains(kP, kI), plant)
    rng = np.random.default_rng(options.seed)
    clock = time.perf_counter()
    z = sample_sphere(ctrl, max(options.samples // 2, 50), rng).z
    hyp, t = _hypotheses(problem, z, options)
    timings["hypotheses"] = time.perf_counter() - clock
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
    th2 = _theorem2(problem, pts, h, pieces, th1, v1, options)
    th3 = _theorem3(problem, h, pieces, th1, th2, v1, options)
    pr1 = _prop1(problem, h, pieces, th1, th2)
    timings["theorems2_3_prop1"] = time.perf_counter() - clock
    return CheckResult(inputs, hyp, th1, th2, th3, pr1, timings, synthesis=record)
