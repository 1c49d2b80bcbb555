"""``V = sum_k theta_k phi_k`` for a system from a basis, by the linear programs of :mod:`certify.synthesis.lp`
with cutting planes, or a Farkas certificate that the basis has no such ``V`` (docs/theory.md §1.3, §10.5).

``Vdot = sum_k theta_k (grad phi_k . f)`` is linear in ``theta``. At points ``(x_i, d_i)`` of the sphere and the
perturbations' box (off the switching surfaces, where ``Vdot`` is set-valued) and points ``y_j`` of the sphere, a
first LP maximises a margin ``eta`` with ``Vdot(x_i, d_i) + eta <= 0``, ``V(y_j) >= eps``, ``|theta_k| <= bound``.
With ``eta > 0`` the decay rate (the largest ``rate`` with ``Vdot <= -rate V`` at the points) is maximised and
the smallest ``|theta|_1`` keeping ``keep`` times it is taken; fresh points that violate the constraints at
half the kept values are added until a fresh batch shows none. Everything here is sampled: the rigorous stage
proves the ``V`` found, or not.

With ``eta <= 0`` the LP's dual ``(y, mu)`` bounds the margin of every ``theta`` in the box:
``eta sum y <= bound |D^T y - Phi^T mu|_1 - eps sum mu``. :func:`farkas_bound` recomputes the rows it involves
in interval arithmetic (outward rounding) and the bound in exact rationals from their ends: a bound ``<= 0``
proves that no ``theta`` with ``|theta_k| <= bound`` and ``V >= eps`` at its positivity points makes ``Vdot < 0``
at all its flow points (at ``eps = 0``: no ``V >= 0`` there, whatever its scale).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from fractions import Fraction

import numpy as np

from certify.core.progress import Progress
from certify.sampled.box_program import SolverError
from certify.synthesis.lp import REGULARISERS, solve_margin_lp, solve_rate_lp
from certify.synthesis.options import SynthesisOptions
from controllers.arith.floats import numpy_namespace
from controllers.arith.interval import Interval, interval_namespace
from controllers.validation import InvalidParameterError

from .calculus import lie_derivative, sign_atoms
from .charts import system_charts
from .evaluation import Evaluation
from .expressions import Expr, scale, total
from .objectives import chart_point
from .sampling import chart_samples
from .system import System

__all__ = ["LOOP_KEYS", "CuttingPlaneLoop", "SynthesisResult", "farkas_bound", "synthesis_loop", "synthesise_lyapunov"]

_NEAR = 1e-9  # points this close to a switching surface give no row


@dataclass(frozen=True)
class SynthesisResult:
    """``status``: ``found`` (a ``V`` with margin on the samples), ``infeasible`` (a Farkas certificate that checks),
    ``not_converged`` (with the last ``V`` as a candidate when the rounds ran out with a positive margin, else no
    ``V``); the ``V`` found and its ``theta``, the LP's margin ``eta`` and kept ``rate``, its size,
    the fresh points validated, the Farkas certificate (points, multipliers, its checked bound) and a message."""

    status: str
    lyapunov: Expr | None
    theta: tuple
    eta: float | None
    rate: float | None
    rounds: int
    constraints: int
    coefficients: int
    validated: int
    seconds: float
    farkas: dict | None
    message: str

    def to_dict(self) -> dict:
        out = asdict(self)
        out.pop("lyapunov")
        return out


class _Rows:
    """The LP's rows: ``Vdot_k = grad phi_k . f`` and ``phi_k`` at points, over a namespace."""

    def __init__(self, system: System):
        cache: dict = {}
        self.system = system
        self.flows = [lie_derivative(phi, list(system.rhs), cache) for phi in system.basis]
        self.switching = sign_atoms(total(list(system.rhs)))

    def _columns(self, forms, points: np.ndarray, intervals: bool):
        """The forms at the rows of ``points``: floats, or (``intervals``) the ends of their enclosures."""
        n = len(points)
        if not intervals:
            ev = Evaluation(numpy_namespace, list(points.T))
            cols = [np.broadcast_to(np.asarray(ev(f), dtype=float), (n,)) for f in forms]
            return np.column_stack(cols) if cols else np.zeros((n, 0))
        ev = Evaluation(interval_namespace, [Interval.point(c) for c in points.T])
        outs = [ev(f) for f in forms]
        return (
            np.column_stack([np.broadcast_to(o.lo, (n,)) for o in outs]),
            np.column_stack([np.broadcast_to(o.hi, (n,)) for o in outs]),
        )

    def flow(self, points: np.ndarray, intervals: bool = False):
        return self._columns(self.flows, points, intervals)

    def value(self, points: np.ndarray, intervals: bool = False):
        return self._columns(list(self.system.basis), points, intervals)

    def off_switching(self, points: np.ndarray, near: float = _NEAR) -> np.ndarray:
        """Where every switching atom is farther than ``near`` from 0 (a guided cut: ``near = 0``)."""
        ev = Evaluation(numpy_namespace, list(points.T))
        keep = np.ones(len(points), dtype=bool)
        for a in self.switching:
            keep &= np.abs(np.broadcast_to(np.asarray(ev.atom(a), dtype=float), (len(points),))) > near
        return keep


def _points(system: System, n: int, rng, perturbed: bool) -> np.ndarray:
    """Points of the sphere (and of the perturbations' box, ``perturbed``): rows ``(x, d)`` or ``(x,)``."""
    extras = [(p.name, float(p.lo), float(p.hi)) for p in system.perturbations] if perturbed else []
    polar = tuple(system.states.index(p) for p in system.polar)
    charts = system_charts(system.states, (1,) * len(system.states), polar, extras=extras)
    rows = []
    for chart, count in zip(charts, np.bincount(rng.integers(0, len(charts), n), minlength=len(charts))):
        for p in chart_samples(chart, int(count), rng):
            x, d = chart_point(system, chart, p)
            rows.append(np.concatenate([x, d]) if perturbed else x)
    return np.array(rows).reshape(-1, len(system.states) + (len(system.perturbations) if perturbed else 0))


def _exact(x: float) -> Fraction:
    return Fraction(float(x))


def farkas_bound(rows: _Rows, cert: dict) -> Fraction:
    """The bound ``(bound |D^T y - Phi^T mu|_1 - eps sum mu) / sum y`` on the margin of every ``theta``, from the
    certificate's points and multipliers, with rows enclosed in interval arithmetic (module docstring); ``<= 0``
    proves that the basis has no ``V`` there."""
    z, y = np.array(cert["flow_points"], dtype=float), [Fraction(v) for v in cert["y"]]
    p, mu = np.array(cert["positivity_points"], dtype=float), [Fraction(v) for v in cert["mu"]]
    if any(v < 0 for v in y + mu) or not any(v > 0 for v in y):
        raise InvalidParameterError("a Farkas certificate's multipliers are >= 0 and some y is > 0")
    K = len(rows.flows)
    lo = [Fraction(0)] * K
    hi = [Fraction(0)] * K
    for block, weights, sign in ((z, y, 1), (p, mu, -1)):
        if not len(block):
            continue
        a, b = rows.flow(block, intervals=True) if sign > 0 else rows.value(block, intervals=True)
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise InvalidParameterError("a Farkas certificate's rows are not finite")
        for i, wi in enumerate(weights):
            for k in range(K):
                l, h = (_exact(a[i, k]), _exact(b[i, k])) if sign > 0 else (-_exact(b[i, k]), -_exact(a[i, k]))
                lo[k] += wi * l
                hi[k] += wi * h
    size = sum(max(abs(a), abs(b)) for a, b in zip(lo, hi))
    return (Fraction(cert["bound"]) * size - Fraction(cert["eps"]) * sum(mu)) / sum(y)


def _lyapunov(system: System, theta: np.ndarray) -> Expr:
    top = float(np.max(np.abs(theta))) if len(theta) else 0.0
    parts = [scale(phi, Fraction(float(t))) for phi, t in zip(system.basis, theta) if abs(t) > 1e-9 * top]
    return total(parts)


def _result(status: str, common: dict, **fields) -> SynthesisResult:
    out = dict(lyapunov=None, theta=(), eta=None, rate=None, farkas=None, message="")
    out.update(common, **fields)
    return SynthesisResult(status, **out)


def _infeasible(rows: _Rows, lp, common: dict, opts: SynthesisOptions) -> SynthesisResult:
    """Margin ``<= 0``: the dual at ``eps`` when it proves ``<= 0``, else at ``eps = 0`` (a stronger statement, but
    its LP is degenerate, ``theta = 0`` optimal, and the simplex took minutes on 23 000 rows where the other took
    seconds)."""
    (D, z), (Phi, yp) = lp
    for eps in (opts.eps, 0.0):
        _, eta, dual_y, mu, _ = solve_margin_lp(D, np.zeros(len(D)), (Phi, np.zeros(len(Phi))), opts, eps=eps)
        # Multipliers below 1e-9 of the largest are dropped: the bound is recomputed from what is kept, so
        # this changes its value, never its validity.
        top = max(float(np.max(dual_y, initial=0.0)), float(np.max(mu, initial=0.0)))
        iy, imu = np.flatnonzero(dual_y > 1e-9 * top), np.flatnonzero(mu > 1e-9 * top)
        cert = dict(
            flow_points=z[iy].tolist(),
            y=dual_y[iy].tolist(),
            positivity_points=yp[imu].tolist(),
            mu=mu[imu].tolist(),
            bound=opts.bound,
            eps=eps,
        )
        value = farkas_bound(rows, cert) if len(iy) else Fraction(1)
        if value <= 0:
            cert["checked_bound"] = float(value)
            message = (
                f"no V = sum theta_k phi_k with |theta_k| <= {opts.bound:g} and V >= {eps:g} at the certificate's "
                f"{len(imu)} points of the sphere makes Vdot < 0 at all its {len(iy)} points (Farkas bound "
                f"{float(value):.4g} <= 0, rows in interval arithmetic)"
            )
            return _result("infeasible", common, eta=eta, farkas=cert, message=message)
    message = f"the LP margin is <= 0 but its dual does not check (bound {float(value):.4g} > 0)"
    return _result("not_converged", common, eta=eta, message=message)


class CuttingPlaneLoop:
    """The cutting-plane loop's state: the points and rows of the LP (module docstring)."""

    def __init__(self, system: System, rng, *, samples: int, positivity_samples: int):
        self.system, self.rng, self.rows = system, rng, _Rows(system)
        z = _points(system, samples, rng, perturbed=True)
        z = z[self.rows.off_switching(z)]
        D = self.rows.flow(z)
        finite = np.all(np.isfinite(D), axis=1)
        self.z, self.D = z[finite], D[finite]
        self.yp = _points(system, positivity_samples, rng, perturbed=False)
        self.Phi = self.rows.value(self.yp)

    def solve(self, opts: SynthesisOptions, keep: float):
        """``(theta, eta, rate)``: the margin LP, then (``eta > 0``) the rate LPs and the ``theta`` of
        ``opts.regularise`` at ``keep`` times that rate."""
        n, positivity = len(self.D), (self.Phi, np.zeros(len(self.Phi)))
        theta, eta, _, _, _ = solve_margin_lp(self.D, np.zeros(n), positivity, opts)
        if eta <= 0:
            return theta, eta, None
        lp_rows = (self.D, np.zeros(n), self.rows.value(self.z[:, : len(self.system.states)]), np.zeros(n))
        theta, rate, _ = solve_rate_lp(lp_rows, positivity, opts, theta)
        return REGULARISERS[opts.regularise](lp_rows, positivity, opts, keep * rate), eta, keep * rate

    def violations(self, theta, rate: float, *, fresh: int, eps: float):
        """Fresh points and their scores, ``> 0`` where ``Vdot + rate V / 2 > 0`` or ``V < eps / 2``."""
        n = len(self.system.states)
        fz = _points(self.system, fresh, self.rng, perturbed=True)
        fz = fz[self.rows.off_switching(fz)]
        fy = _points(self.system, max(fresh // 4, 1), self.rng, perturbed=False)
        with np.errstate(all="ignore"):
            vz = self.rows.flow(fz) @ theta + rate / 2 * (self.rows.value(fz[:, :n]) @ theta)
            vy = eps / 2 - self.rows.value(fy) @ theta
        return (fz, np.nan_to_num(vz, nan=np.inf)), (fy, np.nan_to_num(vy, nan=np.inf))

    def cut(self, flow, positivity, cuts: int) -> None:
        """Add the ``cuts`` worst violations of each kind as rows."""
        (fz, vz), (fy, vy) = flow, positivity
        iz = np.argsort(-vz)[: min(cuts, int((vz > 0).sum()))]
        iy = np.argsort(-vy)[: min(cuts, int((vy > 0).sum()))]
        self.add(fz[iz], fy[iy])

    def add(self, flow_points: np.ndarray, positivity_points: np.ndarray) -> tuple[int, int]:
        """Rows at given points (the guided rounds' cuts, docs/theory.md §10.5): ``Vdot`` rows at the flow points
        ``(x, d)`` where no switching atom is 0 (a cut may lie within ``1e-9`` of a surface: it stands for the
        one-sided limit there) and the rows are finite, positivity rows at the states ``y``; the numbers of rows
        added."""
        fz = np.asarray(flow_points, dtype=float).reshape(-1, self.z.shape[1])
        fz = fz[self.rows.off_switching(fz, near=0.0)]
        new = self.rows.flow(fz)
        ok = np.all(np.isfinite(new), axis=1)
        self.D, self.z = np.concatenate([self.D, new[ok]]), np.concatenate([self.z, fz[ok]])
        fy = np.asarray(positivity_points, dtype=float).reshape(-1, self.yp.shape[1])
        self.Phi, self.yp = np.concatenate([self.Phi, self.rows.value(fy)]), np.concatenate([self.yp, fy])
        return int(ok.sum()), len(fy)


LOOP_KEYS = ("seed", "samples", "positivity_samples")  # the keywords of synthesis_loop


def synthesis_loop(system: System, *, seed: int = 0, samples: int = 20_000, positivity_samples: int = 5_000):
    """The loop's first rows: ``samples`` flow points and ``positivity_samples`` points of the sphere, drawn with
    ``seed`` (what :func:`synthesise_lyapunov` starts from without a ``loop``)."""
    rng = np.random.default_rng(seed)
    return CuttingPlaneLoop(system, rng, samples=samples, positivity_samples=positivity_samples)


def synthesise_lyapunov(
    system: System,
    *,
    seed: int = 0,
    samples: int = 20_000,
    positivity_samples: int = 5_000,
    fresh: int = 200_000,
    rounds: int = 20,
    cuts: int = 2_000,
    bound: float = 1e3,
    eps: float = 1e-3,
    keep: float = 0.75,
    regularise: str = "sparse",
    progress: bool = False,
    loop: CuttingPlaneLoop | None = None,
) -> SynthesisResult:
    """Synthesise ``V`` from ``system.basis`` (module docstring). ``loop``: go on from that loop's rows and random
    state (a guided round, docs/theory.md §10.5) instead of drawing ``samples`` and ``positivity_samples`` with
    ``seed``; ``regularise``: the last LP's objective (:data:`certify.synthesis.options.REGULARISE`)."""
    if not system.basis:
        raise InvalidParameterError("`lyapunov.basis`: the system has no basis to synthesise V from")
    clock, opts = time.perf_counter(), SynthesisOptions(bound=bound, eps=eps, regularise=regularise)
    if loop is None:
        loop = synthesis_loop(system, seed=seed, samples=samples, positivity_samples=positivity_samples)
    bar = Progress(f"synthesising V from {len(system.basis)} functions", rounds, enabled=progress, estimate=False)
    validated, rate = 0, None
    for r in range(1, rounds + 1):
        size = len(loop.D) + len(loop.Phi)
        common = dict(rounds=r, constraints=size, coefficients=len(system.basis), validated=validated)
        common["seconds"] = time.perf_counter() - clock
        try:
            theta, eta, rate = loop.solve(opts, keep)
        except SolverError as exc:
            bar.close()
            return _result("not_converged", common, rate=rate, message=str(exc))
        if eta <= 0:
            bar.close(note=f"LP margin {eta:.3g} <= 0")
            return _infeasible(loop.rows, ((loop.D, loop.z), (loop.Phi, loop.yp)), common, opts)
        flow, positivity = loop.violations(theta, rate, fresh=fresh, eps=eps)
        validated += len(flow[0])
        bad = int((flow[1] > 0).sum() + (positivity[1] > 0).sum())
        bar.advance(
            note=f"round {r}: {size} rows, {bad} violations in {len(flow[0]) + len(positivity[0])} fresh points"
        )
        if not bad:
            bar.close()
            common.update(validated=validated, seconds=time.perf_counter() - clock)
            message = f"decay rate {rate:.4g} on the LP's points, {validated} fresh points with no violation"
            V = _lyapunov(system, theta)
            return _result(
                "found", common, lyapunov=V, theta=tuple(theta.tolist()), eta=eta, rate=rate, message=message
            )
        loop.cut(flow, positivity, cuts)
    bar.close()
    common.update(seconds=time.perf_counter() - clock)
    message = (
        f"{rounds} rounds left violations of Vdot <= -(rate/2) V at fresh points; the last V (margin {eta:.3g} on "
        "the LP's points) goes to the proof as a candidate"
    )
    V = _lyapunov(system, theta)
    return _result(
        "not_converged", common, lyapunov=V, theta=tuple(theta.tolist()), eta=eta, rate=rate, message=message
    )
