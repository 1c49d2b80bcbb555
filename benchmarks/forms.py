"""First-order enclosures (certify.rigorous.forms) against the natural interval form, measured in the same run.

1. Overestimation at the hard points of Theorem 1's inequality ``Wdot + d W^(2/3)``: enclosure width minus
   the range of the inequality over the box estimated by dense sampling, against the box width ``w``:
   r = 2 Hong (1, 2) and r = 3 Hong (1, 2, 40) at their sampled minimisers, r = 3 synthesised (1, 2, 8) on
   the polar chart near zhat = (-0.57, 0.89, 1), e = 0.1 (its sampled minimiser is printed too). Also the
   excess of the upper bound alone (what decides ``g <= 0``).
2. Box counts and times of :func:`certify.rigorous.optimise.minimise` for Theorem 1's ``d(A)`` (A from
   ``check_tuning``) with each form, asked to certify ``d >= fraction * d_cert`` (``d_cert``: the value the
   default engine certifies at a 1% gap), ratios against the natural form: r = 2 and r = 3 Hong, r = 3
   synthesised (1, 2, 8).
3. Cost per box of each form relative to the natural one (:func:`certify.rigorous.optimise.bounds` on batches
   of 4096 boxes on every chart, Theorem 1's ``d(A)``).
4. The non-smooth terms: on the leaves of the centred-form minimisations, how many boxes have unbounded
   gradients (derivative mode) or slopes (slope mode), and which singular sets they meet: a coordinate hyperplane
   ``zhat_j = 0`` (what splitting the charts at the hyperplanes could fix) or ``w_k = 0`` for ``k >= 2``
   (a curved surface no chart split removes).

    .venv/bin/python benchmarks/forms.py [--sections 1,2,3,4] [--workers 2] [--r2-fractions 0.95,0.99]
                                         [--r3-fractions 0.95] [--synthesised-fractions 0.95]
                                         [--seconds 600] [--max-boxes 20000000] [--samples 100000] [--smoke]
"""

import argparse
import time

import numpy as np

from certify.core.workers import LocalPool, serial_map
from certify.pipeline import check_tuning
from certify.rigorous.bounding import COMPILED_FORMS
from certify.rigorous.charts import locate
from certify.rigorous.forms import FORMS, enclose
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.optimise import SignClaim, bounds, minimise
from certify.sampled.stage import CheckOptions, lyapunov_controller
from certify.synthesis.options import SynthesisOptions
from controllers.arith.floats import numpy_namespace
from controllers.arith.forward import ForwardNamespace
from controllers.arith.interval import Interval
from controllers.arith.interval import interval_namespace as ixp
from controllers.host import HostGains

WIDTHS = (1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4)
FIRST_ORDER = [f for f in FORMS if f != "natural"]


def theorem1(r, gains, samples, lyapunov="hong", synthesis=None):
    """``(objective d(A), A, d, argmin)`` from the sampled check of Hong's controller with ``gains`` (``synthesis``:
    the options of a synthesised V, default the product's)."""
    options = CheckOptions(samples=samples)
    res = check_tuning(r, "hong", list(gains), options=options, lyapunov=lyapunov, synthesis=synthesis)
    t1 = res.theorem1
    obj = ConstantObjective(Constant.DECAY, lyapunov_controller(res), HostGains(1.0, 1.0), A=t1.A)
    return obj, t1.A, t1.d, np.array(t1.argmin)


def located(objective, point):
    """``(chart, parameters)`` of a sampled minimiser, or of its mirror image ``-point`` where the objective's charts
    keep one of each mirror pair (the loop commutes with ``x -> -x``: the same value there)."""
    found = locate(objective.charts(), point) or locate(objective.charts(), -np.asarray(point))
    if found is None:
        raise SystemExit(f"no chart of {objective.name} holds the point {point} or its mirror image")
    return found


def inequality(objective, chart, d):
    """``f(params, xp) = [-Wdot, Wdot + d W^(2/3)]`` on ``chart``, for the forms."""

    def f(params, xp):
        num, den = objective.ratio(chart, params, xp)
        return [num, den * d - num]

    return f


def _sampled_range(f, lo, hi, rng, n=4000):
    """The range of the inequality over the box from ``n`` uniform points and every corner (floats)."""
    k = lo.shape[1]
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * k)).reshape(k, -1).T
    u = np.concatenate([rng.random((n, k)), corners])
    pts = lo[0] + (hi[0] - lo[0]) * u
    with np.errstate(all="ignore"):
        g = f([pts[:, j] for j in range(k)], numpy_namespace)[1]
    return float(np.min(g)), float(np.max(g))


def overestimation(label, objective, d, chart, p, rng):
    """Section 1 at the point ``p`` (chart parameters) of ``chart``."""
    f = inequality(objective, chart, d)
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


def proofs(label, objective, fraction, args, executor_map, keep=False):
    """Section 2: the default engine's ``d_cert``, then ``d >= fraction * d_cert`` with each form (ratios against
    the natural form). Returns the minimisations by form."""
    workers = max(1, args.workers)
    ref = minimise(
        objective, gap=0.01, claim=SignClaim(0.0), seconds=args.seconds, executor_map=executor_map, workers=workers
    )
    target = fraction * ref.lower
    print(
        f"\n{label}: Theorem 1 at d >= {target:.6g} ({fraction:g} of d_cert = {ref.lower:.6g}), A = {objective.A:.6g}"
    )
    out = {}
    for form in FORMS:
        kernel = "compiled" if form in COMPILED_FORMS else "numpy"  # the slope form has no compiled kernel
        start = time.perf_counter()
        m = minimise(
            objective,
            claim=SignClaim(target, strict=False, stop=True),
            form=form,
            split="widest" if form == "natural" else "smear",
            seconds=args.seconds,
            max_boxes=args.max_boxes,
            keep=keep and form == "centred",
            kernel=kernel,
            executor_map=executor_map,
            workers=workers,
        )
        wall = time.perf_counter() - start
        out[form] = (m, wall)
        base = out["natural"]
        done = "certified" if m.lower >= target else f"not certified ({m.outcome.value}, bound {m.lower:.6g})"
        print(
            f"  {form:>9} ({kernel:>8}): {done:<36} {m.boxes:>9} boxes {wall:8.2f} s   boxes natural/form "
            f"{base[0].boxes / m.boxes:7.2f}, time natural/form {base[1] / wall:6.2f}",
            flush=True,
        )
    return out


def cost_per_box(label, objective, rng, n=4096, width=1e-3):
    """Section 3: seconds per box of each form on ``n`` random boxes of every chart, relative to natural."""
    seconds = dict.fromkeys(FORMS, 0.0)
    for chart in objective.charts():
        c = chart.lo + (chart.hi - chart.lo) * rng.random((n, len(chart.lo)))
        lo, hi = np.clip(c - width, chart.lo, chart.hi), np.clip(c + width, chart.lo, chart.hi)
        for form in FORMS:
            start = time.perf_counter()
            bounds(objective, chart, lo, hi, form)
            seconds[form] += time.perf_counter() - start
    boxes = n * len(objective.charts())
    nat = seconds["natural"]
    print(
        f"  {label}: "
        + ", ".join(f"{form} {1e6 * s / boxes:.1f} us/box ({s / nat:.2f}x)" for form, s in seconds.items())
    )


def _meets(x: Interval) -> np.ndarray:
    return (x.lo <= 0) & (x.hi >= 0)


def singular_sets(label, objective, d, minimum, rng, limit=20_000):
    """Section 4 on the leaves (kept boxes) of ``minimum``, for the inequality at ``d``."""
    ctrl = getattr(objective.controller, "base", objective.controller)
    totals = dict(leaves=0, grad=0, slope=0, plane=0, surface=0, plane_only=0, fixed_by_slopes=0)
    for chart_label, (lo, hi) in minimum.leaves.items():
        chart = next(c for c in objective.charts() if c.label == chart_label)
        idx = rng.choice(len(lo), min(limit, len(lo)), replace=False)
        lo, hi = lo[idx], hi[idx]
        f = inequality(objective, chart, d)
        unbounded = {}
        for mode in ("derivative", "slope"):
            xp = ForwardNamespace(mode)
            g = f(xp.variables(lo, hi), xp)[1].grad
            unbounded[mode] = (~np.isfinite(g.lo) | ~np.isfinite(g.hi)).any(axis=0)
        params = [Interval(lo[:, j], hi[:, j]) for j in range(lo.shape[1])]
        zhat = chart.split(params, ixp.sig)[0]  # sig(t)^k of the interval parameters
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


def _fractions(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sections", default="1,2,3,4")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--r2-fractions", default="0.95,0.99")
    parser.add_argument("--r3-fractions", default="0.95")
    parser.add_argument("--synthesised-fractions", default="0.95", help="r = 3 synthesised (1, 2, 8) proofs")
    parser.add_argument("--seconds", type=float, default=600.0, help="budget per minimisation")
    parser.add_argument("--max-boxes", type=int, default=20_000_000, help="budget per minimisation")
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument(
        "--smoke",
        action="store_true",
        help="a tiny run (CI): 5000 samples, a small synthesis, one r = 2 fraction, 20000 boxes, one worker",
    )
    args = parser.parse_args()
    synthesis = None
    if args.smoke:
        args.samples, args.max_boxes, args.workers = 5_000, 20_000, 1
        args.r2_fractions, args.r3_fractions, args.synthesised_fractions = "0.9", "", ""
        synthesis = SynthesisOptions(samples=5_000, fresh=100_000, batch=50_000)
    sections = {int(s) for s in args.sections.split(",")}
    rng = np.random.default_rng(0)
    r2 = theorem1(2, (1.0, 2.0), args.samples)
    r3 = theorem1(3, (1.0, 2.0, 40.0), args.samples)
    print(f"r = 2 Hong (1, 2): A = {r2[1]:.6g}, d = {r2[2]:.6g}, argmin {np.round(r2[3], 4).tolist()}")
    print(f"r = 3 Hong (1, 2, 40): A = {r3[1]:.6g}, d = {r3[2]:.6g}, argmin {np.round(r3[3], 4).tolist()}")
    syn = None
    if 1 in sections:
        print("\n== 1. overestimation of Wdot + d W^(2/3) at the hard points ==")
        for label, (obj, _, d, x) in (("r = 2 Hong (1, 2)", r2), ("r = 3 Hong (1, 2, 40)", r3)):
            overestimation(label, obj, d, *located(obj, x), rng)
        syn = theorem1(3, (1.0, 2.0, 8.0), args.samples, lyapunov="synthesised", synthesis=synthesis)
        print(
            f"\nr = 3 synthesised (1, 2, 8): A = {syn[1]:.6g}, d = {syn[2]:.6g}, argmin {np.round(syn[3], 4).tolist()}"
        )
        chart = next(c for c in syn[0].charts() if c.kind == "polar" and c.axis == 2 and c.side == 1)
        overestimation("r = 3 synthesised (1, 2, 8)", syn[0], syn[2], chart, np.array([-0.57, 0.89, 0.1]), rng)
    leaves = {}
    pool = LocalPool(args.workers) if args.workers > 1 and 2 in sections else None
    executor_map = pool.map if pool else serial_map
    try:
        if 2 in sections:
            print(
                "\n== 2. interval global optimisation with each form (budget per minimisation: "
                f"{args.seconds:g} s or {args.max_boxes} boxes, {args.workers} workers) =="
            )
            keep = 4 in sections
            for fr in _fractions(args.r2_fractions):
                out = proofs("r = 2 Hong (1, 2)", r2[0], fr, args, executor_map, keep)
                leaves[("r = 2", fr)] = (r2, out)
            for fr in _fractions(args.r3_fractions):
                out = proofs("r = 3 Hong (1, 2, 40)", r3[0], fr, args, executor_map, keep)
                leaves[("r = 3", fr)] = (r3, out)
            for fr in _fractions(args.synthesised_fractions):
                syn = syn or theorem1(3, (1.0, 2.0, 8.0), args.samples, "synthesised", synthesis)
                proofs("r = 3 synthesised (1, 2, 8)", syn[0], fr, args, executor_map)
    finally:
        if pool is not None:
            pool.close()
    if 3 in sections:
        print("\n== 3. cost per box (4096 boxes of width 2e-3 per chart, Theorem 1's d(A), no natural pre-pass) ==")
        cost_per_box("r = 2 Hong", r2[0], rng)
        cost_per_box("r = 3 Hong", r3[0], rng)
    if 4 in sections and leaves:
        print("\n== 4. the non-smooth terms on the leaves of the centred-form minimisations ==")
        for (label, fr), ((obj, _, d, _), by_form) in leaves.items():
            if by_form["centred"][0].leaves:
                singular_sets(f"{label} at {fr:g} d_cert", obj, d, by_form["centred"][0], rng)


if __name__ == "__main__":
    main()
