"""The data of the main job's figures, computed from its checks and simulations
(:class:`reports.model.FigureData`; :mod:`reports.figures` only draws them).

- where H1 fails for the paper's tuning (a slice of the sphere through the counterexample,
  the colour scale centred at 0, the sign H1 needs);
- where the reference's decay inequality ``Wdot <= -d W^(2/3)`` is tight;
- the trade-off ``phi*(d')`` of Theorem 2 and the admissible set of Theorem 3;
- the reference's certified decay envelope against a simulated trajectory, and the
  fraction of converging trajectories against ``lambda``.
"""

from __future__ import annotations

import numpy as np

from certify.core.results import CheckResult
from certify.core.sphere import sample_extended, sample_sphere
from certify.simulation.confirmation import certificate_root
from certify.theorems.flow import Perturbation, Theorem, per_W23
from certify.theorems.hypotheses import h1_ratio
from certify.theorems.theorem1 import W23, decay_ratio
from certify.theorems.theorem2 import xi_gain_ratio
from controllers import components, make_controller
from controllers.host import HostGains, host_terms
from controllers.plants import PAPER_EXAMPLE, PAPER_PLANT
from reports.model import FigureData
from reports.text import gains as fmt_gains
from reports.text import number

__all__ = ["check_figures", "confirmation_figures", "pareto_figure"]

REFERENCE = (2, "hong", (1.0, 2.0))
NAMES = ("z1", "z2", "z3", "z4", "xi")


def _face_map(values_of, point, axes, n=121):
    """Values on the 2-D slice of the face through ``point`` spanned by the coordinates ``axes``."""
    x = np.linspace(-1, 1, n)
    X, Y = np.meshgrid(x, x)
    pts = np.repeat(np.asarray(point, dtype=float)[None, :], X.size, axis=0)
    pts[:, axes[0]], pts[:, axes[1]] = X.ravel(), Y.ravel()
    return x, values_of(pts).reshape(X.shape)


def _free_axes(point, k=2):
    """The ``k`` coordinates of ``point`` farthest from the face constraint ``|x_i| = 1``."""
    order = np.argsort(np.abs(np.asarray(point)))
    return sorted(int(i) for i in order[:k])


def _fixed(point, axes, names) -> str:
    """``z3 = 0.8784, z4 = 1`` for the coordinates of ``point`` not in ``axes``."""
    return ", ".join(f"{names[i]} = {number(c, 4)}" for i, c in enumerate(point) if i not in axes)


def _h1_map(hong: CheckResult) -> FigureData | None:
    ce = hong.hypotheses.H1.counterexample
    if ce is None:
        return None
    ctrl = make_controller("hong", PAPER_EXAMPLE.order, PAPER_EXAMPLE.gains)

    def h1(pts):
        return h1_ratio(ctrl.terms(components(pts)))

    axes = _free_axes(ce.point)
    x, values = _face_map(h1, ce.point, axes)
    return FigureData(
        "h1_refutation",
        "map",
        f"Where H1 fails: the paper's tuning l = {fmt_gains(PAPER_EXAMPLE.gains)}, Hong's V1",
        caption=f"V1dot / V1^(1/2) on the slice of the sphere of R^4 through the counterexample (black cross): "
        f"{NAMES[axes[0]]} and {NAMES[axes[1]]} vary, {_fixed(ce.point, axes, NAMES)} are fixed. H1 needs "
        "V1dot / V1^(1/2) <= -c < 0 everywhere: blue is where it holds, white is 0, red violates it.",
        data=dict(
            x=x.tolist(),
            y=x.tolist(),
            values=np.where(np.isfinite(values), values, np.nan).tolist(),
            value_label="V1dot / V1^(1/2)",
            x_label=NAMES[axes[0]],
            y_label=NAMES[axes[1]],
            mark=[ce.point[axes[0]], ce.point[axes[1]]],
            mark_label="counterexample",
            cmap="coolwarm",
            center=0.0,
        ),
    )


def _decay_map(reference: CheckResult, ctrl, hg) -> FigureData:
    t1 = reference.theorem1
    r = ctrl.r

    def decay_at(pts):
        return decay_ratio(host_terms(ctrl.terms(components(pts[:, :r])).chain, pts[:, r], hg), t1.A)

    mark = np.asarray(t1.argmin)
    axes = [i for i in range(r + 1) if abs(abs(mark[i]) - 1) > 1e-12][:2] or [0, 1]
    names = ("z1", "z2", "xi")
    x, values = _face_map(decay_at, mark, axes)
    return FigureData(
        "decay_tightness",
        "map",
        "Where Wdot <= -d W^(2/3) is tight (r = 2, Hong, l = (1, 2))",
        caption=f"-Wdot / W^(2/3) at A = {number(t1.A, 4)} on the slice of the sphere of R^3 through the "
        f"sampled minimiser "
        f"(black cross): {names[axes[0]]} and {names[axes[1]]} vary, {_fixed(mark, axes, names)} fixed. Its minimum "
        f"is d (sampled {number(t1.d_sampled or t1.d, 4)}, status {t1.status.value}).",
        data=dict(
            x=x.tolist(),
            y=x.tolist(),
            values=values.tolist(),
            value_label="-Wdot / W^(2/3)",
            x_label=names[axes[0]],
            y_label=names[axes[1]],
            mark=[mark[axes[0]], mark[axes[1]]],
        ),
    )


def _perturbation_figures(reference: CheckResult, ctrl, hg, seed: int) -> list[FigureData]:
    """Theorem 2's trade-off ``phi*(d')`` and Theorem 3's admissible set, on fresh samples."""
    t1, t2 = reference.theorem1, reference.theorem2
    rng = np.random.default_rng(seed)
    zhat = sample_sphere(ctrl, 20_000, rng).z
    ext = sample_extended(len(zhat), 40_000, rng)
    h = host_terms(ext.chain(ctrl.terms(components(zhat)).chain), ext.xi, hg)
    w23 = W23(h, t1.A)
    nominal = decay_ratio(h, t1.A)
    tau = xi_gain_ratio(h, t1.A)
    decays = np.linspace(0.02, 0.98, 40) * float(nominal.min())
    with np.errstate(divide="ignore"):
        phi = [float(np.min(np.where(tau > 0, (nominal - dp) / tau, np.inf))) for dp in decays]
    terms = per_W23(h.theorem3_terms(t1.A), w23)
    t_xi = terms.drift
    alpha, beta = Perturbation(Theorem.THEOREM3).gain(terms, hg), nominal - t2.decay
    rho_max = float(np.min(np.where(alpha > 0, beta / alpha, np.inf)))
    rhos = np.linspace(0, rho_max, 60)
    s_max = [float(np.min(np.where(t_xi > 0, (beta - rho * alpha) / t_xi, np.inf))) for rho in rhos]
    polygon = [[0.0, 0.0]] + [[float(a), b] for a, b in zip(rhos, s_max)] + [[rho_max, 0.0]]
    rho = PAPER_PLANT.rho
    inside = rho <= rho_max
    return [
        FigureData(
            "phi_star_tradeoff",
            "curve",
            "Trade-off phi*(d') of Theorem 2 (r = 2, Hong, l = (1, 2))",
            caption="Largest admissible bound phi* on |phi'| for a decay d' in (0, d), sampled on 40 000 sphere "
            "points; "
            "lambda0 = phibar / phi*.",
            data=dict(
                series=[dict(x=decays.tolist(), y=phi, label="phi*(d') (sampled)")],
                vlines=[dict(x=t2.decay, label="d' used")],
                x_label="d'",
                y_label="phi*",
            ),
        ),
        FigureData(
            "theorem3_admissible",
            "region",
            "Admissible set of Theorem 3 in (rho, phibar_lambda), g = 0",
            caption=f"Sampled polygon of the flow condition (F) at d' = {number(t2.decay, 4)} with no gamma drift; the "
            f"paper's plant needs rho = {number(rho, 3)} (red cross), "
            + ("inside the set." if inside else "outside the set for this tuning whatever lambda."),
            data=dict(
                polygon=polygon,
                points=[dict(x=rho, y=0.0, label="paper's plant rho", marker="rx")],
                x_label="rho",
                y_label="phibar / lambda",
            ),
        ),
    ]


def check_figures(hong: CheckResult, reference: CheckResult, seed: int) -> list[FigureData]:
    """The H1 map of the paper's tuning (Hong's ``V1``) and the reference tuning's maps and trade-offs."""
    figs = [f for f in (_h1_map(hong),) if f is not None]
    t1, t2 = reference.theorem1, reference.theorem2
    if t1.A is None or t2.decay is None:
        return figs
    r, name, gains = REFERENCE
    ctrl, hg = make_controller(name, r, gains), HostGains(1.0, 1.0)
    return figs + [_decay_map(reference, ctrl, hg), *_perturbation_figures(reference, ctrl, hg, seed)]


def confirmation_figures(reference: CheckResult, sim, runs: list, batch: int) -> list[FigureData]:
    """The certified decay envelope against the simulated ``sim`` (Theorem 2's loop from ``z0`` at
    ``lambda0``), and the bisection on ``lambda`` recorded in ``runs`` (the confirmation's reports)."""
    t1, t2 = reference.theorem1, reference.theorem2
    time_scale, h = sim.loop.time_scale, sim.solution.h
    root = certificate_root(sim, t1.A)[:, 0]
    step = max(1, len(sim.t) // 2000)
    envelope = np.maximum(root[0] - t2.decay * time_scale / 3 * sim.t, 0.0)
    z0 = tuple(float(c) for c in sim.z[0, 0])
    return [
        FigureData(
            "reference_envelope",
            "curve",
            "Certified decay envelope and a simulated trajectory (r = 2 reference)",
            caption=f"W^(1/3) of the scaled extended state along Theorem 2's loop at lambda = lambda0 = "
            f"{number(time_scale, 4)} "
            f"(z0 = {z0}, phi = sin t, gamma = 2.5, explicit Euler h = {number(h, 3)} s) against "
            f"W^(1/3)(0) - d' lambda t / 3 with the {t2.status.value} d' = {number(t2.decay, 4)}; below the "
            "discretisation floor the check stops.",
            data=dict(
                series=[
                    dict(x=sim.t[::step].tolist(), y=root[::step].tolist(), label="W^(1/3) simulated"),
                    dict(
                        x=sim.t[::step].tolist(), y=envelope[::step].tolist(), label="certified envelope", style="r--"
                    ),
                ],
                x_label="time t (s)",
                y_label="W^(1/3)",
            ),
        )
    ] + _lambda_sweep(runs, time_scale, batch)


def _lambda_sweep(runs: list, time_scale: float, batch: int) -> list[FigureData]:
    search = runs[0].get("lambda_search") if runs else None
    if not search or not search.get("trials"):
        return []
    lams, fractions = zip(*sorted(search["trials"]))
    vlines = [dict(x=time_scale, label="lambda0 (certificate)", color="green")]
    if search.get("lam_emp"):
        vlines.append(dict(x=search["lam_emp"], label="lambda_emp (simulation)", color="red"))
    return [
        FigureData(
            "reference_lambda_sweep",
            "curve",
            "Fraction of converging trajectories against lambda",
            caption=f"Bisection on lambda for {batch or 1} initial conditions (seeded, spheres of radii 0.5, 1, 2), "
            f"{len(lams)} trials; lambda0 / lambda_emp = {number(search.get('ratio'), 3)}.",
            data=dict(
                series=[dict(x=list(lams), y=list(fractions), label="fraction converged", style="o-")],
                vlines=vlines,
                x_label="lambda",
                y_label="fraction converged",
                log_x=True,
            ),
        )
    ]


def pareto_figure(tuning: dict) -> FigureData | None:
    """The search's trade-off (a tuning dict of :func:`certify.tuning.tuning_to_dict`): Proposition 1's
    robustness margin ``delta0' - rho`` against ``lambda0`` for every candidate, its Pareto front, the
    tuning returned."""
    pareto = tuning.get("pareto") or {}
    points, front = pareto.get("points") or [], pareto.get("front") or []
    if not points:
        return None
    series = [
        dict(x=[p[0] for p in points], y=[p[1] for p in points], label="candidates (sampled)", style="."),
        dict(x=[p[0] for p in front], y=[p[1] for p in front], label="Pareto front (sampled)", style="o-"),
    ]
    c = tuning.get("constants") or {}
    if tuning.get("theorem") == "prop1" and c.get("delta0_prime_sampled") is not None and c.get("lambda0") is not None:
        margin = c["delta0_prime_sampled"] - tuning["plant"]["rho"]
        series.append(dict(x=[margin], y=[c["lambda0"]], label=f"tuning returned ({tuning['status']})", style="*"))
    r = tuning.get("order")
    rho = number(tuning["plant"]["rho"], 4)
    return FigureData(
        "tuning_pareto",
        "curve",
        f"Trade-off of the tuning search (r = {r}): robustness margin against time scale",
        caption=f"Each dot is a candidate of the search at its smallest decay fraction d'/d (where lambda0 is "
        f"smallest and "
        f"delta0' largest): its margin delta0' - rho of Proposition 1 (the plant's rho = {rho}) "
        "and its lambda0, both sampled; the front keeps the candidates that no other beats on both. The star is "
        "the tuning returned: its delta0' sampled, its lambda0 with the tuning's status.",
        data=dict(series=series, x_label="delta0' - rho (Proposition 1)", y_label="lambda0", log_y=True),
    )
