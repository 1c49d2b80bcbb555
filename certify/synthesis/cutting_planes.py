"""Synthesis of ``V = F + W_r`` by linear programming with cutting planes (docs/theory.md §2: any ``V1`` with H1-H3).

``Vdot`` and ``F`` are linear in ``theta`` (``controllers.synthesised``). On
points ``z_i`` of the sphere of ``R^r`` and ``y_j`` of that of ``R^{r-1}``, a first LP decides
whether the family can work there at all::

    maximise eta  s.t.  sum_k theta_k Vdot_k(z_i) + Vdot_r(z_i) + eta <= 0,
                        sum_k theta_k phi_k(y_j) >= eps,   |theta_k| <= bound,   eta <= eta_max

(cvxpy with HiGHS as SciPy ships it; only status OPTIMAL is accepted; the solver prints nothing). When
its margin is positive, the decay rate, the largest ``rate`` with ``Vdot(z_i) <= -rate V(z_i)``, is
maximised from its solution (:func:`certify.synthesis.lp.solve_rate_lp`), and a last LP takes the smallest
``|theta|_1`` keeping ``keep`` times that rate. The rate, not the margin, is what the H1 ratio
``V1dot / V1^{1/2} = sqrt(lam) V^{lam/2} Vdot / V`` sees: a margin ``eta`` is met by large ``theta`` with
``V`` large, where the ratio is small (at r = 4 it ranged over four decades). Fresh samples that violate
the constraints at half the kept values (``Vdot > -rate V / 2`` or ``F < eps/2``) are added as cutting
planes until ``fresh`` new samples show none, and neither does a local maximisation of the violation
from the worst of them; when the rounds run out first, the last ``V`` goes on as a candidate (``not_converged``).
Everything here is *sampled*: the rigorous stage proves the resulting ``V1`` or not.

When the margin is ``<= 0`` the LP's dual is a Farkas certificate, checked in exact
rationals (:mod:`certify.synthesis.farkas`): no member of the family makes ``Vdot < 0`` at its
points. The programs themselves are in :mod:`certify.synthesis.lp`.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, replace

import numpy as np

from certify.core.progress import Progress
from certify.core.refine import refine_minimum
from certify.core.sphere import sample_sphere, subsphere_points
from certify.synthesis.farkas import Infeasibility, check_infeasibility
from certify.synthesis.lp import (
    REGULARISERS,
    flow_constraints,
    positivity_constraints,
    solve_margin_lp,
    solve_rate_lp,
)
from certify.synthesis.options import SynthesisOptions
from certify.theorems.hypotheses import h1_ratio
from controllers import components
from controllers.synthesised import Synthesised, family

__all__ = [
    "SynthesisOptions",
    "Synthesis",
    "SynthesisStatus",
    "given_status",
    "synthesise",
]


class SynthesisStatus(enum.StrEnum):
    """``found``: margin > 0 and no violation on the fresh points; ``infeasible``: margin <= 0 on the samples,
    with a Farkas certificate that checks; ``not_converged``: neither within the rounds -- with the last ``V`` as a
    candidate when the rounds ran out at a positive margin (its violations are of the stricter
    ``Vdot <= -(rate/2) V``; the proofs decide), without one when the dual of a margin <= 0 did not check."""

    FOUND = "found"
    INFEASIBLE = "infeasible"
    NOT_CONVERGED = "not_converged"


@dataclass(frozen=True)
class Synthesis:
    """The outcome of a synthesis (:class:`SynthesisStatus`), the ``V`` found, and the LP's record."""

    status: SynthesisStatus
    lyapunov: Synthesised | None
    eta: float | None  # the first LP's margin (<= 0: infeasible)
    rounds: int
    constraints: int
    coefficients: int
    validated: int = 0
    violations: int = 0
    seconds: float = 0.0
    lp_seconds: float = 0.0
    infeasibility: Infeasibility | None = None
    certificate_check: float | None = None  # the exact Farkas bound (<= 0: the certificate holds)
    history: tuple = ()  # per round: (constraints, rate kept, violations in the fresh batch)
    message: str = ""
    rate: float | None = None  # the decay rate kept: Vdot <= -rate V at the LP's points
    family: str = "energies"  # the family of controllers.synthesised.FAMILIES searched

    def to_dict(self) -> dict:
        out = {
            k: getattr(self, k)
            for k in (
                "status",
                "family",
                "eta",
                "rate",
                "rounds",
                "constraints",
                "coefficients",
                "validated",
                "violations",
                "seconds",
                "lp_seconds",
                "certificate_check",
                "history",
                "message",
            )
        }
        if self.lyapunov is not None:
            out.update(self.lyapunov.spec())
        if self.infeasibility is not None:
            inf = self.infeasibility
            out["infeasibility"] = {
                "z": [list(p) for p in inf.z],
                "y": list(inf.y),
                "positivity_points": [list(p) for p in inf.positivity_points],
                "mu": list(inf.mu),
                "bound": inf.bound,
                "eps": inf.eps,
            }
        return out


def given_status(record: dict) -> SynthesisStatus:
    """The status of a ``V`` read back from ``record`` (a pinned or ``--lyapunov-from`` ``V1``, proved, not
    synthesised again): a not-converged synthesis's candidate stays ``not_converged``, any other ``V`` is ``found``."""
    if record.get("status") == SynthesisStatus.NOT_CONVERGED:
        return SynthesisStatus.NOT_CONVERGED
    return SynthesisStatus.FOUND


def _off_switching(base, z: np.ndarray) -> np.ndarray:
    """Points to keep: for a switching controller ``Vdot`` is set-valued on ``z_r = v_{r-1}`` (docs/theory.md §7),
    so points within rounding of that surface (where float and 50-digit evaluations may take different
    sides) give no constraint; their neighbours on both sides do, and the rigorous stage covers the surface."""
    return ~base.near_switching(components(z))


def _violations(base, basis, theta, rate, z, y, opts, chunk=100_000):
    """Scores ``> 0`` where a point violates a constraint at half the kept values: ``Vdot + rate V/2`` on ``z``
    and ``eps/2 - F`` on ``y``."""

    def vdot(part):
        D, d0, P, p0 = flow_constraints(base, basis, part)
        return D @ theta + d0 + rate / 2 * (P @ theta + p0)

    def shortfall(part):
        Phi, phi0 = positivity_constraints(base, basis, part)
        return opts.eps / 2 - (Phi @ theta + phi0)

    sz = np.concatenate([vdot(z[i : i + chunk]) for i in range(0, len(z), chunk)]) if len(z) else np.zeros(0)
    sy = np.concatenate([shortfall(y[i : i + chunk]) for i in range(0, len(y), chunk)]) if len(y) else np.zeros(0)
    return np.nan_to_num(sz, nan=np.inf), np.nan_to_num(sy, nan=np.inf)


def _search_violations(base, basis, theta, rate, opts, rng):
    """Fresh samples in batches until one shows a violation, then (if none did) local refinement from
    the ``refine`` worst fresh points by two measures: the LP's (``Vdot + rate V/2``, ``eps/2 - F``) and H1's
    (``V1dot / V1^{1/2}``, which weighs regions where ``V`` is small). Returns ``(checked, z, y, sz, sy)``:
    the points of the violating batch (or the refined points) and their scores."""
    checked, top = 0, {"z": [], "h1": [], "y": []}
    lyapunov = Synthesised(base, basis, theta, opts.family)

    def h1(p):
        return np.nan_to_num(h1_ratio(lyapunov.terms(components(p))), nan=np.inf)

    while checked < opts.fresh:
        n = min(opts.batch, opts.fresh - checked)
        fz = sample_sphere(base, n, rng).z
        fz = fz[_off_switching(base, fz)]
        fy = _positivity_points(base, opts, max(n // 4, 1), rng)
        sz, sy = _violations(base, basis, theta, rate=rate, z=fz, y=fy, opts=opts)
        checked += n
        if (sz > 0).any() or (sy > 0).any():  # cut at the locally worst points of the violated regions too
            rz, ry = _refined(
                base,
                basis,
                theta,
                rate=rate,
                opts=opts,
                starts_z=fz[_worst(sz, opts.refine)],
                starts_y=fy[_worst(sy, opts.refine)],
            )
            rsz, rsy = _violations(base, basis, theta, rate=rate, z=rz, y=ry, opts=opts)
            return (
                checked,
                np.concatenate([fz, rz]),
                _stack(fy, ry),
                np.concatenate([sz, rsz]),
                np.concatenate([sy, rsy]),
            )
        for key, scores, points in (("z", sz, fz), ("h1", h1(fz), fz), ("y", sy, fy)):
            keep = np.argsort(-scores)[: opts.refine]
            top[key].append((scores[keep], points[keep]))

    def best(key):
        scores, points = (np.concatenate(x) for x in zip(*top[key]))
        return points[np.argsort(-scores)[: opts.refine]]

    rz, ry = _refined(base, basis, theta, rate=rate, opts=opts, starts_z=best("z"), starts_y=best("y"))
    hz = refine_minimum(lambda p: -h1(p), best("h1"))
    rz = np.concatenate([rz, hz[_off_switching(base, hz)]])
    sz, sy = _violations(base, basis, theta, rate=rate, z=rz, y=ry, opts=opts)
    sz = np.where(h1(rz) >= 0, np.maximum(sz, 0.0) + np.finfo(float).tiny, sz)  # V1dot >= 0 is a violation
    return checked, rz, ry, sz, sy


def _refined(base, basis, theta, rate, opts, starts_z, starts_y):
    """Local maximisation of the LP's violation scores from the given points of each sphere."""
    r = base.r
    empty_y, empty_z = np.zeros((0, _positivity_dim(base, opts))), np.zeros((0, r))
    rz = (
        refine_minimum(lambda p: -_violations(base, basis, theta, rate=rate, z=p, y=empty_y, opts=opts)[0], starts_z)
        if len(starts_z)
        else empty_z
    )
    rz = rz[_off_switching(base, rz)]
    ry = (
        refine_minimum(lambda p: -_violations(base, basis, theta, rate=rate, z=empty_z, y=p, opts=opts)[1], starts_y)
        if r > 1 and len(starts_y)
        else empty_y
    )
    return rz, ry


def _stack(a, b):
    return np.concatenate([a, b]) if len(b) else a


def _worst(scores, n):
    bad = np.flatnonzero(scores > 0)
    return bad[np.argsort(-scores[bad])[:n]]


def synthesise(
    base, opts: SynthesisOptions = SynthesisOptions(), basis=None, cuts=None, positivity_cuts=None
) -> Synthesis:
    """Find ``theta`` for the base controller (a :class:`controllers.hong.Levels`) by cutting planes.

    ``cuts`` (points of the sphere of ``R^r``) and ``positivity_cuts`` (of that of ``R^{r-1}``) join the
    initial samples: points where an earlier ``V`` failed, e.g. found by the rigorous stage
    (:mod:`certify.synthesis.guided`)."""
    clock = time.perf_counter()
    fam = family(opts.family)
    basis = fam.basis(base) if basis is None else tuple(basis)
    if fam.eps is not None and fam.eps > opts.eps:  # the family's floor of V (controllers.synthesised.FAMILIES)
        opts = replace(opts, eps=fam.eps)
    rng = np.random.default_rng(opts.seed)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        z, y, (D, d0, P, p0), pos = _initial_rows(base, basis, opts, rng, cuts=cuts, positivity_cuts=positivity_cuts)
        history, lp_seconds = [], 0.0
        label = f"synthesising V1, at most {opts.rounds} rounds"
        bar = Progress(label, opts.rounds, enabled=opts.progress, estimate=False)
        for rounds in range(1, opts.rounds + 1):
            theta, eta, dual_y, mu, sec = solve_margin_lp(D, d0, pos, opts)
            lp_seconds += sec
            common = dict(rounds=rounds, constraints=len(D) + len(pos[0]), coefficients=len(basis), family=opts.family)
            if eta <= 0:
                bar.advance(note=f"round {rounds}: LP margin {eta:.3g} <= 0, checking its Farkas certificate")
                bar.close()
                record = (clock, lp_seconds, history)
                return _infeasible(base, basis, (z, y), (D, d0, pos), opts=opts, record=record, common=common)
            theta, rate, sec = solve_rate_lp((D, d0, P, p0), pos, opts, theta)
            lp_clock = time.perf_counter()
            rate = opts.keep * rate
            theta = REGULARISERS[opts.regularise]((D, d0, P, p0), pos, opts=opts, rate=rate)
            lp_seconds += sec + time.perf_counter() - lp_clock
            checked, fz, fy, sz, sy = _search_violations(base, basis, theta, rate=rate, opts=opts, rng=rng)
            bad = int((sz > 0).sum() + (sy > 0).sum())
            bar.advance(note=f"round {rounds}: {common['constraints']} LP rows, {bad} violations in {checked} samples")
            if not bad:
                bar.close()
                history.append((common["constraints"], rate, 0))
                return Synthesis(
                    SynthesisStatus.FOUND,
                    Synthesised(base, basis, theta, opts.family),
                    eta,
                    rate=rate,
                    validated=checked,
                    violations=0,
                    seconds=time.perf_counter() - clock,
                    lp_seconds=lp_seconds,
                    history=tuple(history),
                    **common,
                )
            history.append((common["constraints"], rate, bad))
            iz, iy = _worst(sz, opts.cuts), _worst(sy, opts.cuts)
            rows = flow_constraints(base, basis, fz[iz])
            keep = _finite_rows(*rows)
            D, d0, P, p0 = (np.concatenate([a, b[keep]]) for a, b in zip((D, d0, P, p0), rows))
            z = np.concatenate([z, fz[iz][keep]])
            if len(iy):
                new = positivity_constraints(base, basis, fy[iy])
                pos = tuple(np.concatenate([a, b]) for a, b in zip(pos, new))
                y = np.concatenate([y, fy[iy]])
    bar.close()
    last = dict(theta=theta, eta=eta, rate=rate, checked=checked, scores=(sz, sy))
    return _candidate(base, basis, opts, last=last, record=(clock, lp_seconds, history, common))


def _candidate(base, basis, opts: SynthesisOptions, *, last: dict, record: tuple) -> Synthesis:
    """The rounds ran out at a positive margin: the last ``V`` goes on as a candidate (``not_converged``), its
    violations of the stricter ``Vdot <= -(rate/2) V`` (or of the floor ``eps/2``) counted; the proofs decide
    (docs/theory.md §1.3)."""
    (clock, lp_seconds, history, common), (sz, sy) = record, last["scores"]
    flow_bad, positivity_bad = int((sz > 0).sum()), int((sy > 0).sum())
    floor = "F" if _positivity_dim(base, opts) < base.r else "V"
    return Synthesis(
        SynthesisStatus.NOT_CONVERGED,
        Synthesised(base, basis, last["theta"], opts.family),
        last["eta"],
        rate=last["rate"],
        validated=last["checked"],
        seconds=time.perf_counter() - clock,
        lp_seconds=lp_seconds,
        history=tuple(history),
        violations=flow_bad + positivity_bad,
        message=(
            f"{opts.rounds} rounds left {flow_bad} violations of Vdot <= -(rate/2) V and {positivity_bad} of "
            f"{floor} >= eps/2 in a fresh batch; the last V (rate {last['rate']:.3g} at the LP's points) goes on "
            "as a candidate, sampled"
        ),
        **common,
    )


def _positivity_dim(base, opts: SynthesisOptions) -> int:
    """The dimension of the positivity points: ``r - 1`` (``F > 0`` on the sphere of ``R^{r-1}``) for a separable
    family, ``r`` (``V > 0`` on the sphere of ``R^r``) otherwise (docs/theory.md §1.3)."""
    return base.r - 1 if family(opts.family).separable else base.r


def _positivity_points(base, opts: SynthesisOptions, n: int, rng) -> np.ndarray:
    """``n`` points of the sphere the positivity rows live on (:func:`_positivity_dim`)."""
    r, dim = base.r, _positivity_dim(base, opts)
    if dim == r:
        z = sample_sphere(base, n, rng).z
        return z[_off_switching(base, z)]
    return subsphere_points(base.weights.p[:dim], n, rng) if dim else np.zeros((0, 0))


def _initial_rows(base, basis, opts: SynthesisOptions, rng, *, cuts, positivity_cuts):
    """The LP's first rows: ``(z, y, (D, d0, P, p0), (Phi, phi0))`` at the initial samples and the given cuts
    (finite rows only)."""
    r, dim = base.r, _positivity_dim(base, opts)
    z = sample_sphere(base, opts.samples, rng).z
    if cuts is not None and len(cuts):
        z = np.concatenate([np.asarray(cuts, dtype=float).reshape(-1, r), z])
    z = z[_off_switching(base, z)]
    y = _positivity_points(base, opts, opts.positivity_samples, rng)
    if dim and positivity_cuts is not None and len(positivity_cuts):
        y = np.concatenate([np.asarray(positivity_cuts, dtype=float).reshape(-1, dim), y])
    rows = flow_constraints(base, basis, z)
    Phi, phi0 = positivity_constraints(base, basis, y) if dim else (np.zeros((0, len(basis))), np.zeros(0))
    # Rows that are not finite (the printed modified Hong is singular on {w_{r-1} = 0}) constrain
    # nothing; the fresh samples still count such points as violations, so the loop cannot succeed there.
    finite = _finite_rows(*rows)
    z, rows = z[finite], tuple(a[finite] for a in rows)
    finite = np.all(np.isfinite(Phi), axis=1) & np.isfinite(phi0)
    return z, y[finite], rows, (Phi[finite], phi0[finite])


def _finite_rows(D, d0, P, p0) -> np.ndarray:
    """Rows whose ``Vdot`` and ``V`` are finite."""
    return np.all(np.isfinite(D), axis=1) & np.isfinite(d0) & np.all(np.isfinite(P), axis=1) & np.isfinite(p0)


def _infeasible(base, basis, points, rows, opts, record, common) -> Synthesis:
    """Margin ``<= 0``: for a separable family re-solve with ``eps = 0`` (the strongest statement), and check the
    dual exactly. A family whose terms hold ``z_r`` keeps ``V >= eps``: its terms can cancel ``W_r``, and with
    ``V >= 0`` alone ``V = 0`` would leave the margin at 0 (docs/theory.md §1.4)."""
    (z, y), (D, d0, positivity), (clock, lp_seconds, history) = points, rows, record
    eps = 0.0 if family(opts.family).separable else opts.eps
    _, eta0, dual_y, mu, sec = solve_margin_lp(D, d0, positivity, opts, eps=eps)
    history.append((common["constraints"], eta0, None))
    iy, imu = np.flatnonzero(dual_y > 0), np.flatnonzero(mu > 0)
    cert = Infeasibility(
        z=tuple(map(tuple, z[iy])),
        y=tuple(dual_y[iy]),
        positivity_points=tuple(map(tuple, y[imu])),
        mu=tuple(mu[imu]),
        bound=opts.bound,
        eps=eps,
    )
    value = check_infeasibility(base, basis, cert)
    ok = value <= 0
    return Synthesis(
        SynthesisStatus.INFEASIBLE if ok else SynthesisStatus.NOT_CONVERGED,
        None,
        eta0,
        seconds=time.perf_counter() - clock,
        lp_seconds=lp_seconds + sec,
        infeasibility=cert,
        certificate_check=float(value),
        history=tuple(history),
        message=(
            f"no theta with |theta_k| <= {opts.bound:g} and {'F' if y.shape[1] < base.r else 'V'} >= {eps:g} at the "
            f"certificate's {len(imu)} points of the sphere of R^{y.shape[1]} makes Vdot < 0 at all its "
            f"{len(iy)} points of the sphere of R^{base.r} (exact Farkas bound {float(value):.3g})"
            if ok
            else f"the LP margin is {eta0:.3g} but its dual does not check (exact bound {float(value):.3g} > 0)"
        ),
        **common,
    )
