"""First-order enclosures (certify.rigorous.forms) against the natural interval form, measured in the same run.

1. Overestimation at the hard points of Theorem 1's inequality ``Wdot + d W^(2/3)``: enclosure width minus
   the range of the inequality over the box estimated by dense sampling, against the box width ``w``:
   r = 2 Hong (1, 2) and r = 3 Hong (1, 2, 40) at their sampled minimisers, r = 3 synthesised (1, 2, 8) on
   the polar chart near zhat = (-0.57, 0.89, 1), e = 0.1 (its sampled minimiser is printed too). Also the
   excess of the upper bound alone (what decides ``g <= 0``).
2. Box counts and times of ``certify.rigorous.branch_and_bound.prove`` for r = 2 and r = 3 Hong Theorem 1
   and the r = 3 synthesised (1, 2, 8) one (A and d from ``check_tuning``, claims at fractions of d), each
   form, ratios against the natural form; optionally r = 3 at a smaller gap with the first-order forms only.
   Targets for the engine: r = 2 at d_cert / d >= 0.99 in <= 1 s; r = 3 Hong at a 1% gap in <= 10 s.
3. Cost per box of each form relative to the natural one (batches of 4096 boxes on every chart).
4. The non-smooth terms: on the leaves of the centred-form proofs, how many boxes have unbounded gradients
   (derivative mode) or slopes (slope mode), and which singular sets they meet: a coordinate hyperplane
   ``zhat_j = 0`` (what splitting the charts at the hyperplanes could fix) or ``w_k = 0`` for ``k >= 2``
   (a curved surface no chart split removes).

    .venv/bin/python benchmarks/forms.py [--sections 1,2,3,4] [--workers 2] [--r2-fractions 0.95,0.99]
                                         [--r3-fractions 0.95] [--r3-gap-fractions 0.99]
                                         [--synthesised-fractions 0.95] [--seconds 600] [--samples 100000]
"""

import argparse
import functools
import time

import mpmath
import numpy as np
from certify.rigorous.branch_and_bound import Outcome, prove
from certify.rigorous.claims import FlowClaim

from certify.rigorous.forms import FORMS, FormClaim, enclose
from certify.sampled.stage import CheckOptions, Problem, check_tuning, lyapunov_controller
from controllers.arith.floats import numpy_namespace
from controllers.arith.forward import ForwardNamespace
from controllers.arith.interval import Interval
from controllers.arith.interval import interval_namespace as ixp
from controllers.host import HostGains
from controllers.plants import PAPER_PLANT

WIDTHS = (1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4)
FIRST_ORDER = [f for f in FORMS if f != "natural"]


def theorem1(r, gains, samples, lyapunov="hong"):
    """``(claim at d, A, d, argmin)`` from the sampled check of Hong's controller with ``gains``."""
    res = check_tuning(r, "hong", list(gains), options=CheckOptions(samples=samples), lyapunov=lyapunov)
    t1 = res.theorem1
    ctrl = lyapunov_controller(res)
    return FlowClaim(ctrl, HostGains(1.0, 1.0), t1.A, t1.d), t1.A, t1.d, np.array(t1.argmin)


def chart_point(claim, x):
    """The chart of ``claim`` and its parameters at the point ``x`` of the sphere of ``R^{r+1}``."""
    w = claim.controller.weights
    r = w.r
    z, xi = np.asarray(x[:r], dtype=float), float(x[r])
    if abs(xi) == 1.0:  # polar coordinates z = delta_eps(zhat), e = eps^(1/(r+1))
        eps = float(w.norm(z))
        zhat = w.dilate(z, 1.0 / eps) if eps > 0 else np.eye(r)[r - 1]
        axis = int(np.argmax(np.abs(zhat)))
        key, params = ("polar", axis, int(np.sign(zhat[axis])), int(np.sign(xi))), [eps ** float(w.q)]
    else:
        zhat, axis = z, int(np.argmax(np.abs(z)))
        key, params = ("zface", axis, int(np.sign(z[axis])), 0), [xi]
    chart = next(c for c in claim.charts() if (c.kind, c.axis, c.side, c.side_xi) == key)
    return chart, np.array([zhat[j] for j in range(r) if j != axis] + params)


def _sampled_range(f, lo, hi, rng, n=4000):
    """The range of the inequality over the box from ``n`` uniform points and every corner (floats)."""
    k = lo.shape[1]
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * k)).reshape(k, -1).T
    u = np.concatenate([rng.random((n, k)), corners])
    pts = lo[0] + (hi[0] - lo[0]) * u
    with np.errstate(all="ignore"):
        g = f([pts[:, j] for j in range(k)], numpy_namespace)[1]
    return float(np.min(g)), float(np.max(g))


def overestimation(label, claim, chart, p, rng):
    """Section 1 at the point ``p`` (chart parameters) of ``chart``."""
    f = functools.partial(claim.enclose, chart)
    print(f"\n{label}: {chart.label}, parameters {np.round(p, 4).tolist()}")
    print(f"  {'w':>7} {'range':>10}  " + "  ".join(f"{form:>10}" for form in FORMS) + "   (excess; ratio to natural)")
    for w in WIDTHS:
        lo = np.clip(p - w / 2, chart.lo, chart.hi)[None, :]
        hi = np.clip(lo[0] + w, chart.lo, chart.hi)[None, :]
        gmin, gmax = _sampled_range(f, lo, hi, rng)
        excess, upper = {}, {}
        for form in FORMS:
            g = enclose(f, lo, hi, form=form)[1]
            excess[form] = float(g.hi[0] - g.lo[0]) - (gmax - gmin)
            upper[form] = float(g.hi[0]) - gmax
        nat = excess["natural"]
        cells = "  ".join(f"{excess[form]:10.3g}" for form in FORMS)
        ratios = " ".join(f"{excess[form] / nat:6.3f}" for form in FIRST_ORDER)
        tops = " ".join(f"{upper[form]:9.3g}" for form in FORMS)
        print(
            f"  {w:7.0e} {gmax - gmin:10.3g}  {cells}   natural/w {nat / w:8.3g}, centred/w^2 "
            f"{excess['centred'] / w**2:8.3g}; ratios {ratios}; upper-bound excess {tops}"
        )


def decay_at(claim, x) -> float | None:
    """``-Wdot / W^(2/3)`` at the point ``x`` in 50 digits (``None`` where ``W <= 0`` or ``Wdot >= 0``)."""
    with mpmath.workdps(50):
        h = Problem(claim.controller, claim.gains, PAPER_PLANT).mp_host(x)
        W, Wdot = h.W(claim.A), h.Wdot(claim.A)
        return float(-Wdot / mpmath.cbrt(W) ** 2) if W > 0 and Wdot < 0 else None


def certifiable(label, claim, fraction, args, form):
    """The claim at ``fraction`` d and its proof in ``form``, with ``d`` lowered as the rigorous stage does
    while the proof is refuted at a point where ``W > 0`` and ``Wdot < 0`` (the sampled d was optimistic):
    the 50-digit ``-Wdot / W^(2/3)`` there bounds the true ``d(A)``."""
    d = claim.decay
    for _ in range(6):
        c = FlowClaim(claim.controller, claim.gains, claim.A, fraction * d)
        target = c if form == "natural" else FormClaim(c, form)
        p = prove(target, workers=args.workers, seconds=args.seconds, max_boxes=args.max_boxes)
        ratio = decay_at(claim, p.counterexample) if p.outcome is Outcome.REFUTED else None
        if ratio is None:
            return c, p
        print(
            f"  {label}: {fraction:g} d = {fraction * d:.6g} refuted at {np.round(p.counterexample, 5).tolist()}, "
            f"where -Wdot / W^(2/3) = {ratio:.6g}: d lowered to it"
        )
        d = ratio
    return c, p


def proofs(label, claim, fraction, args, forms=FORMS, keep=False):
    """Section 2: ``prove`` with each of ``forms`` (ratios against the natural form if it is among them)."""
    c, first = certifiable(label, claim, fraction, args, forms[0])
    print(
        f"\n{label}: Theorem 1 at d_cert = {c.decay:.6g} ({fraction:g} of d = {c.decay / fraction:.6g}), A = {c.A:.6g}"
    )
    out = {}
    for form in forms:
        target = c if form == "natural" else FormClaim(c, form)
        if form == forms[0] and not (keep and form == "centred"):
            p = first  # the last proof of certifiable()
        else:
            p = prove(target, workers=args.workers, seconds=args.seconds, max_boxes=args.max_boxes, keep_boxes=keep)
        out[form] = p
        base = out.get("natural")
        ratios = (
            f"   boxes natural/form {base.boxes / p.boxes:7.2f}, time natural/form {base.seconds / p.seconds:6.2f}"
            if base
            else ""
        )
        print(f"  {form:>9}: {p.outcome.value:<11} {p.boxes:>9} boxes {p.seconds:8.2f} s{ratios}", flush=True)
    return out


def cost_per_box(label, claim, rng, n=4096, width=1e-3):
    """Section 3: seconds per box of each form on ``n`` random boxes of every chart, relative to natural."""
    seconds = dict.fromkeys(FORMS, 0.0)
    for chart in claim.charts():
        c = chart.lo + (chart.hi - chart.lo) * rng.random((n, len(chart.lo)))
        lo, hi = np.clip(c - width, chart.lo, chart.hi), np.clip(c + width, chart.lo, chart.hi)
        f = functools.partial(claim.enclose, chart)
        for form in FORMS:
            start = time.perf_counter()
            enclose(f, lo, hi, form=form, sign_only=True)
            seconds[form] += time.perf_counter() - start
    boxes = n * len(claim.charts())
    nat = seconds["natural"]
    print(
        f"  {label}: "
        + ", ".join(f"{form} {1e6 * s / boxes:.1f} us/box ({s / nat:.2f}x)" for form, s in seconds.items())
    )


def _meets(x: Interval) -> np.ndarray:
    return (x.lo <= 0) & (x.hi >= 0)


def singular_sets(label, claim, proof, rng, limit=20_000):
    """Section 4 on the leaves (proved boxes) of ``proof``."""
    ctrl = getattr(claim.controller, "base", claim.controller)
    totals = dict(leaves=0, grad=0, slope=0, plane=0, surface=0, plane_only=0, fixed_by_slopes=0)
    for chart_label, lo, hi in proof.final_boxes:
        chart = next(c for c in claim.charts() if c.label == chart_label)
        idx = rng.choice(len(lo), min(limit, len(lo)), replace=False)
        lo, hi = lo[idx], hi[idx]
        f = functools.partial(claim.enclose, chart)
        unbounded = {}
        for mode in ("derivative", "slope"):
            xp = ForwardNamespace(mode)
            g = f(xp.variables(lo, hi), xp)[1].grad
            unbounded[mode] = (~np.isfinite(g.lo) | ~np.isfinite(g.hi)).any(axis=0)
        params = [Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])]
        zhat = chart.split(params)[0]
        zhat[chart.axis] = ixp.const(chart.side) * ixp.pow_abs(params[0], 0)
        plane = np.zeros(len(lo), dtype=bool)
        for j, zj in enumerate(zhat):
            if j != chart.axis:
                plane |= _meets(zj)
        w = ctrl.terms(zhat, ixp).w
        surface = np.zeros(len(lo), dtype=bool)
        for wk in w[1:]:
            surface |= _meets(wk)
        grad = unbounded["derivative"]
        masks = dict(
            grad=grad,
            slope=unbounded["slope"],
            plane=grad & plane,
            surface=grad & surface,
            plane_only=grad & plane & ~surface,
            fixed_by_slopes=grad & ~unbounded["slope"],
        )
        for key, mask in masks.items():
            totals[key] += int(mask.sum())
        totals["leaves"] += len(idx)
    n, bad = totals["leaves"], max(totals["grad"], 1)
    print(f"\n{label}: {n} leaves sampled from the proof")
    print(
        f"  unbounded gradient (derivative mode): {totals['grad'] / n:.3f} of the leaves;"
        f" unbounded slopes (slope mode): {totals['slope'] / n:.3f}"
    )
    print(
        f"  of the unbounded-gradient leaves: meet a hyperplane zhat_j = 0 {totals['plane'] / bad:.3f},"
        f" meet w_k = 0 (k >= 2) {totals['surface'] / bad:.3f},"
        f" only a hyperplane (what chart splitting can fix) {totals['plane_only'] / bad:.3f},"
        f" bounded with slopes {totals['fixed_by_slopes'] / bad:.3f}"
    )


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sections", default="1,2,3,4")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--r2-fractions", default="0.95,0.99")
    parser.add_argument("--r3-fractions", default="0.95")
    parser.add_argument("--r3-gap-fractions", default="", help="r = 3 proofs with the first-order forms only")
    parser.add_argument("--synthesised-fractions", default="0.95", help="r = 3 synthesised (1, 2, 8) proofs")
    parser.add_argument("--seconds", type=float, default=600.0, help="budget per chart")
    parser.add_argument("--max-boxes", type=int, default=20_000_000, help="budget per chart")
    parser.add_argument("--samples", type=int, default=100_000)
    args = parser.parse_args()
    sections = {int(s) for s in args.sections.split(",")}
    rng = np.random.default_rng(0)
    r2 = theorem1(2, (1.0, 2.0), args.samples)
    r3 = theorem1(3, (1.0, 2.0, 40.0), args.samples)
    print(f"r = 2 Hong (1, 2): A = {r2[1]:.6g}, d = {r2[2]:.6g}, argmin {np.round(r2[3], 4).tolist()}")
    print(f"r = 3 Hong (1, 2, 40): A = {r3[1]:.6g}, d = {r3[2]:.6g}, argmin {np.round(r3[3], 4).tolist()}")
    syn = None
    if 1 in sections:
        print("\n== 1. overestimation of Wdot + d W^(2/3) at the hard points ==")
        for label, (claim, _, _, x) in (("r = 2 Hong (1, 2)", r2), ("r = 3 Hong (1, 2, 40)", r3)):
            overestimation(label, claim, *chart_point(claim, x), rng)
        syn = theorem1(3, (1.0, 2.0, 8.0), args.samples, lyapunov="synthesised")
        print(
            f"\nr = 3 synthesised (1, 2, 8): A = {syn[1]:.6g}, d = {syn[2]:.6g}, argmin {np.round(syn[3], 4).tolist()}"
        )
        chart, _ = chart_point(syn[0], syn[3])
        if chart.kind != "polar" or chart.axis != 2:
            chart = next(c for c in syn[0].charts() if c.kind == "polar" and c.axis == 2 and c.side == 1)
        overestimation("r = 3 synthesised (1, 2, 8)", syn[0], chart, np.array([-0.57, 0.89, 0.1]), rng)
    leaves = {}
    if 2 in sections:
        print(
            "\n== 2. branch-and-bound with each form (budget per chart: "
            f"{args.seconds:g} s or {args.max_boxes} boxes, {args.workers} workers) =="
        )
        for fr in (float(x) for x in args.r2_fractions.split(",") if x):
            leaves[("r = 2", fr)] = (r2[0], proofs("r = 2 Hong (1, 2)", r2[0], fr, args, keep=4 in sections))
        for fr in (float(x) for x in args.r3_fractions.split(",") if x):
            leaves[("r = 3", fr)] = (r3[0], proofs("r = 3 Hong (1, 2, 40)", r3[0], fr, args, keep=4 in sections))
        for fr in (float(x) for x in args.r3_gap_fractions.split(",") if x):
            proofs("r = 3 Hong (1, 2, 40)", r3[0], fr, args, forms=("monotone", "centred"))
        for fr in (float(x) for x in args.synthesised_fractions.split(",") if x):
            syn = syn or theorem1(3, (1.0, 2.0, 8.0), args.samples, lyapunov="synthesised")
            proofs("r = 3 synthesised (1, 2, 8)", syn[0], fr, args)
    if 3 in sections:
        print("\n== 3. cost per box (4096 boxes of width 2e-3 per chart, Theorem 1's claim) ==")
        cost_per_box("r = 2 Hong", r2[0], rng)
        cost_per_box("r = 3 Hong", r3[0], rng)
    if 4 in sections and leaves:
        print("\n== 4. the non-smooth terms on the leaves of the centred-form proofs ==")
        for (label, fr), (claim, by_form) in leaves.items():
            if by_form["centred"].final_boxes:
                singular_sets(f"{label} at {fr:g} d", claim, by_form["centred"], rng)


if __name__ == "__main__":
    main()
