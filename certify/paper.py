"""The main job: the paper's example end to end (``certify`` / ``certify paper``).

1. The certificate check of the paper's tuning (r = 4, ``l = (1, 1, 4, 8)``,
   ``kP = kI = 1``, the paper's plant) for Hong's controller and both readings
   of the modified one; and, as a certified reference, r = 2 Hong ``l = (1, 2)``.
2. The paper's simulations (section ``Simulations``), and a simulation of the
   certified reference that confirms its decay envelope, settling bound and ``lambda0``.
3. An admissible tuning near the paper's (``certify.tuning``).
4. The report: JSON, Markdown, self-contained HTML, figures, and the paper's
   statements with the verdict of this run.
"""

from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from certify.core.conditions import W23, decay_ratio, h1_ratio, xi_gain_ratio
from certify.core.results import CheckResult, Status
from certify.core.sphere import sample_extended, sample_sphere
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from certify.simulation.confirmation import certificate_root
from certify.simulation.loops import PAPER_GAINS, scenario_loops, simulate, simulate_to_json, write_paper_data
from controllers import components, make_controller
from controllers.host import HostGains, host_terms
from controllers.plants import PAPER_PLANT
from controllers.validation import InvalidParameterError, check_positive
from reports.model import FigureData, Report, Statement
from reports.render import write_report

from .api import certify_tuning
from .tuning import TuningOptions, admissible_tuning

__all__ = ["PaperOptions", "run_paper"]

CONTROLLERS = ("hong", "modified-hong", "modified-hong-v")
REFERENCE = (2, "hong", (1.0, 2.0))


@dataclass(frozen=True)
class PaperOptions:
    """Sizes of the main job; the defaults finish within 10 minutes on 2 cores."""

    samples: int = 200_000
    rigorous_seconds: float = 20.0
    tuning_seconds: float = 120.0
    horizon: float = 20.0
    h: float = 1e-4
    batch: int = 24
    workers: int = 2
    seed: int = 0
    progress: bool | None = None

    def __post_init__(self):
        CheckOptions(samples=self.samples, seed=self.seed)  # validates `samples` and `seed`
        for name in ("rigorous_seconds", "tuning_seconds", "horizon", "h"):
            check_positive(name, getattr(self, name))
        for name, low in (("batch", 0), ("workers", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InvalidParameterError(f"`{name}` must be an integer >= {low}, got {value!r}.")


_T0 = time.perf_counter()


def _say(msg: str, quiet: bool) -> None:
    if not quiet:
        print(f"[{time.perf_counter() - _T0:6.1f} s] {msg}", file=sys.stderr, flush=True)


def run_paper(out: Path, options: PaperOptions = PaperOptions(), quiet: bool = False) -> Report:
    """Run the main job and write its report folder to ``out``."""
    start = time.perf_counter()
    check = CheckOptions(samples=options.samples, seed=options.seed)
    rigor = RigorOptions(seconds=options.rigorous_seconds, workers=options.workers, progress=options.progress)
    checks: dict[str, CheckResult] = {}
    for name in CONTROLLERS:
        _say(f"checking the paper's tuning with {name} ...", quiet)
        checks[name] = certify_tuning(4, name, PAPER_GAINS, 1.0, 1.0, PAPER_PLANT, check, rigor)
    _say("checking the paper's tuning with a synthesised V1 (Hong's u0) ...", quiet)
    synthesised = certify_tuning(4, "hong", PAPER_GAINS, 1.0, 1.0, PAPER_PLANT, check, rigor, lyapunov="synthesised")
    r, name, gains = REFERENCE
    _say("certifying the reference tuning r = 2, Hong, l = (1, 2) ...", quiet)
    reference = certify_tuning(r, name, gains, 1.0, 1.0, PAPER_PLANT, check, rigor)

    _say("simulating the paper's runs ...", quiet)
    with tempfile.TemporaryDirectory() as tmp:
        paper_runs = write_paper_data(
            tmp, horizon=options.horizon, h=options.h, workers=options.workers, progress=False
        )
        run_figures = _paper_run_figures(Path(tmp))
    _say("simulating the reference loop against its certificate ...", quiet)
    confirmation = _confirm(reference, options)

    _say("searching an admissible tuning near the paper's ...", quiet)
    tuning = admissible_tuning(
        4,
        "hong",
        PAPER_PLANT,
        TuningOptions(seconds=options.tuning_seconds, start=PAPER_GAINS, samples=20_000, seed=options.seed),
    )

    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # the maps cross singular sets
        check_figures = _check_figures(checks["hong"], reference, options)
    figures = [*check_figures, *run_figures, *confirmation["figures"]]
    report = Report(
        title="hostcert: the paper's example",
        generated=time.strftime("%Y-%m-%d %H:%M:%S"),
        wall_time=time.perf_counter() - start,
        checks=tuple(c.to_dict() for c in (*checks.values(), synthesised, reference)),
        simulations=tuple(paper_runs) + tuple(confirmation["runs"]),
        tuning=_tuning_dict(tuning),
        statements=tuple(_statements(checks, reference, paper_runs, confirmation["runs"], tuning, synthesised)),
        figures=tuple(figures),
        notes=("Sampled values are extrema over finitely many sphere points; only 'certified' values are proved.",),
    )
    write_report(report, out)
    return report


def _confirm(reference: CheckResult, options: PaperOptions) -> dict:
    """Theorem 2's loop for the certified reference at its ``lambda0``: envelope, settling, lambda sweep."""
    t1, t2 = reference.theorem1, reference.theorem2
    if t2.status not in (Status.CERTIFIED, Status.SAMPLED):
        return dict(runs=[], figures=[])
    r, name, gains = REFERENCE
    lam, z0 = t2.lambda0, (1.0, -1.0)
    h, horizon = 1e-3 / lam, min(options.horizon, 60.0 / lam)  # the same step and horizon in scaled time
    runs = simulate_to_json(
        "theorem2",
        controller=name,
        r=r,
        gains=gains,
        lam=lam,
        h=h,
        horizon=horizon,
        z0=z0,
        A=t1.A,
        d_prime=t2.decay,
        batch=options.batch,
        seed=options.seed,
        lam0=lam,
        workers=options.workers,
        progress=False,
    )
    for run in runs:
        run["certificate_status"] = t2.status.value
    loop = scenario_loops("theorem2", make_controller(name, r, gains), lam=lam)[0]
    sim = simulate(loop, z0, horizon=horizon, h=h, progress=False)
    root = certificate_root(sim, t1.A)[:, 0]
    step = max(1, len(sim.t) // 2000)
    envelope = np.maximum(root[0] - t2.decay * lam / 3 * sim.t, 0.0)
    figures = [
        FigureData(
            "reference_envelope",
            "curve",
            "Certified decay envelope and a simulated trajectory (r = 2 reference)",
            f"W^(1/3) of the scaled extended state along Theorem 2's loop at lambda = lambda0 = {lam:.4g} "
            f"(z0 = {z0}, phi = sin t, gamma = 2.5, Euler h = {h:.3g}) against W^(1/3)(0) - d' lambda t / 3 with the "
            f"{t2.status.value} d' = {t2.decay:.4g}; below the discretisation floor the check stops.",
            dict(
                series=[
                    dict(x=sim.t[::step].tolist(), y=root[::step].tolist(), label="W^(1/3) simulated"),
                    dict(
                        x=sim.t[::step].tolist(), y=envelope[::step].tolist(), label="certified envelope", style="r--"
                    ),
                ],
                x_label="t",
                y_label="W^(1/3)",
            ),
        )
    ]
    search = runs[0].get("lambda_search") if runs else None
    if search and search.get("trials"):
        lams, fractions = zip(*sorted(search["trials"]))
        vlines = [dict(x=lam, label="lambda0 (certificate)", color="green")]
        if search.get("lam_emp"):
            vlines.append(dict(x=search["lam_emp"], label="lambda_emp (simulation)", color="red"))
        figures.append(
            FigureData(
                "reference_lambda_sweep",
                "curve",
                "Fraction of converging trajectories against lambda",
                f"Bisection on lambda for {options.batch or 1} initial conditions (seeded, spheres of radii "
                f"0.5, 1, 2); lambda0 / lambda_emp = {search.get('ratio')}.",
                dict(
                    series=[dict(x=list(lams), y=list(fractions), label="fraction converged", style="o-")],
                    vlines=vlines,
                    x_label="lambda",
                    y_label="fraction converged",
                    log_x=True,
                ),
            )
        )
    return dict(runs=runs, figures=figures)


def _tuning_dict(t) -> dict:
    cert = None if t.certificate is None else t.certificate.to_dict()
    return dict(
        found=t.found,
        gains=None if t.gains is None else list(t.gains),
        kP=t.kP,
        kI=t.kI,
        **{"lambda": t.lam},
        levels=[list(level) for level in t.levels],
        seconds=t.seconds,
        message=t.message,
        certificate=cert,
    )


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


def _check_figures(hong: CheckResult, reference: CheckResult, options: PaperOptions) -> list[FigureData]:
    figs = []
    ce = hong.hypotheses.H1.counterexample
    if ce is not None:
        ctrl = make_controller("hong", 4, PAPER_GAINS)

        def h1(pts):
            return h1_ratio(ctrl.terms(components(pts)))

        axes = _free_axes(ce.point)
        x, values = _face_map(h1, ce.point, axes)
        figs.append(
            FigureData(
                "h1_refutation",
                "map",
                "Where H1 fails: paper's tuning, Hong's V1",
                f"V1dot / V1^(1/2) on the slice of the sphere through the counterexample (red), coordinates "
                f"z{axes[0] + 1}, z{axes[1] + 1} free; positive values violate H1.",
                dict(
                    x=x.tolist(),
                    y=x.tolist(),
                    values=np.where(np.isfinite(values), values, np.nan).tolist(),
                    value_label="V1dot / V1^(1/2)",
                    x_label=f"z{axes[0] + 1}",
                    y_label=f"z{axes[1] + 1}",
                    mark=[ce.point[axes[0]], ce.point[axes[1]]],
                    mark_label="counterexample",
                    cmap="coolwarm",
                ),
            )
        )
    t1, t2 = reference.theorem1, reference.theorem2
    if t1.A is None or t2.decay is None:
        return figs
    r, name, gains = REFERENCE
    ctrl, hg = make_controller(name, r, gains), HostGains(1.0, 1.0)

    def decay_at(pts):
        return decay_ratio(host_terms(ctrl.terms(components(pts[:, :r])).chain, pts[:, r], hg), t1.A)

    mark = np.asarray(t1.argmin)
    axes = [i for i in range(r + 1) if abs(abs(mark[i]) - 1) > 1e-12][:2] or [0, 1]
    x, values = _face_map(decay_at, mark, axes)
    figs.append(
        FigureData(
            "decay_tightness",
            "map",
            "Where Wdot <= -d W^(2/3) is tight (r = 2, Hong, l = (1, 2))",
            f"-Wdot / W^(2/3) at A = {t1.A:.4g} on the slice of the sphere of R^3 through the sampled minimiser "
            f"(red); its minimum is d (sampled {t1.d_sampled or t1.d:.4g}, status {t1.status.value}).",
            dict(
                x=x.tolist(),
                y=x.tolist(),
                values=values.tolist(),
                value_label="-Wdot / W^(2/3)",
                x_label=["z1", "z2", "xi"][axes[0]],
                y_label=["z1", "z2", "xi"][axes[1]],
                mark=[mark[axes[0]], mark[axes[1]]],
            ),
        )
    )
    rng = np.random.default_rng(options.seed)
    zhat = sample_sphere(ctrl, 20_000, rng).z
    ext = sample_extended(len(zhat), 40_000, rng)
    h = host_terms(ext.chain(ctrl.terms(components(zhat)).chain), ext.xi, hg)
    w23 = W23(h, t1.A)
    nominal = decay_ratio(h, t1.A)
    tau = xi_gain_ratio(h, t1.A)
    d = float(nominal.min())
    decays = np.linspace(0.02, 0.98, 40) * d
    with np.errstate(divide="ignore"):
        phi = [float(np.min(np.where(tau > 0, (nominal - dp) / tau, np.inf))) for dp in decays]
    figs.append(
        FigureData(
            "phi_star_tradeoff",
            "curve",
            "Trade-off phi*(d') of Theorem 2 (r = 2, Hong, l = (1, 2))",
            "Largest admissible |phi'| bound phi* for a decay d' in (0, d), sampled on 40 000 sphere points; "
            "lambda0 = phibar / phi*.",
            dict(
                series=[dict(x=decays.tolist(), y=phi, label="phi*(d') (sampled)")],
                vlines=[dict(x=t2.decay, label="d' used")],
                x_label="d'",
                y_label="phi*",
            ),
        )
    )
    terms = h.theorem3_terms(t1.A)
    t_xi = terms.drift / w23
    alpha = terms.gain / w23 + terms.integral / w23
    beta = nominal - t2.decay
    rho_max = float(np.min(np.where(alpha > 0, beta / alpha, np.inf)))
    rhos = np.linspace(0, rho_max, 60)
    s_max = [float(np.min(np.where(t_xi > 0, (beta - rho * alpha) / t_xi, np.inf))) for rho in rhos]
    polygon = [[0.0, 0.0]] + [[float(a), b] for a, b in zip(rhos, s_max)] + [[rho_max, 0.0]]
    plant_rho = PAPER_PLANT.rho
    figs.append(
        FigureData(
            "theorem3_admissible",
            "region",
            "Admissible set of Theorem 3 in (rho, phibar_lambda), g = 0",
            "Sampled polygon of the flow condition (F) at d' = d/2 with no gamma drift; the paper's plant needs "
            f"rho = {plant_rho:.3g} (red cross), outside the set for this tuning whatever lambda.",
            dict(
                polygon=polygon,
                points=[dict(x=plant_rho, y=0.0, label="paper's plant rho", marker="rx")],
                x_label="rho",
                y_label="phibar / lambda",
            ),
        )
    )
    return figs


def _paper_run_figures(directory: Path) -> list[FigureData]:
    figs = []
    for f in sorted(directory.glob("*.npz")):
        d = np.load(f)
        step = max(1, len(d["t"]) // 2000)
        t = d["t"][::step]
        z, u, eta = d["z"][::step], d["u"][::step], d["eta"][::step]
        series = [
            dict(x=t.tolist(), y=np.clip(z[:, i], -1e6, 1e6).tolist(), label=f"z{i + 1}") for i in range(z.shape[1])
        ]
        series.append(dict(x=t.tolist(), y=np.clip(u, -1e6, 1e6).tolist(), label="u", style="k-"))
        if np.isfinite(eta).any():
            series.append(dict(x=t.tolist(), y=np.clip(eta, -1e6, 1e6).tolist(), label="integral action", style="m--"))
        ctrl, run = str(d["controller"]), str(d["run"])
        figs.append(
            FigureData(
                f"paper_{ctrl}_{run}",
                "curve",
                f"Paper run: {run}, {ctrl}",
                f"States, control u and integral action; r = 4, l = (1, 1, 4, 8), kP = kI = 1, z(0) = (-5, 2, 4, 4), "
                f"explicit Euler h = {float(d['h']):g}, lambda = {float(d['lam']):g} (values clipped at 1e6).",
                dict(series=series, x_label="t", y_label="value"),
            )
        )
    return figs


def _statements(checks, reference, paper_runs, confirmation, tuning, synthesised) -> list[Statement]:
    hong, mh, mhv = checks["hong"], checks["modified-hong"], checks["modified-hong-v"]

    def h1_verdict(c: CheckResult) -> tuple[str, str]:
        h1 = c.hypotheses.H1
        if h1.status is Status.REFUTED:
            ce = h1.counterexample
            return "refuted", (
                f"H1 fails at z = {tuple(round(x, 5) for x in ce.point)}: V1dot/V1^(1/2) = "
                f"{ce.value_high_precision} (50 digits)"
            )
        return ("confirmed" if h1.status is Status.CERTIFIED else "uncertified"), f"c = {h1.c} ({h1.status.value})"

    def converged(controller, run):
        found = [s for s in paper_runs if s.get("controller") == controller and s.get("loop", run) == run]
        return found[0] if found else None

    out = [
        Statement(
            "Hong0",
            "lambda = 2/(2r-1) in V1 = V0^lambda / lambda",
            "corrected",
            "lambda = 2/(2r+1) = 1/(1+beta_{r-1}) is used: the paper's own identity "
            "1 - lambda = beta_{r-1}/(1+beta_{r-1}) and the degree of V1 require it (THEORY 9.1)",
        ),
        Statement(
            "theo1 (ii)",
            "d_r V1 u0 is non negative",
            "corrected",
            f"the proof needs d_r V1 u0 <= 0; H2 for the reference tuning: "
            f"{reference.hypotheses.H2.status.value} (THEORY 9.2)",
        ),
        Statement(
            "Hong1",
            "the power alpha_r/beta_{r-1} inside w_r",
            "corrected",
            "the power belongs to u0 only; with it W_r and d_r V1 lack the required degrees (THEORY 9.3)",
        ),
        Statement("proof of theo2", "Wdot <= -(d/2) W^(1/2)", "corrected", "the exponent is 2/3 (THEORY 9.4)"),
        Statement(
            "theo3",
            "lambda0 = max(phibar/phi*, 1/(gamma_d gamma~)); reset jump bounded by D0 gamma~",
            "corrected",
            "lambda0 needs gammabar; the reset jump does not shrink with lambda, so the gain "
            f"condition (R) is tested: reference tuning m_R = {reference.theorem3.reset_margin} "
            f"({reference.theorem3.status.value}) (THEORY 9.5)",
        ),
        Statement(
            "extra",
            "u_st = kP u0 + eta / gamma_d (parenthesis)",
            "corrected",
            "the whole bracket is divided by gamma_d (THEORY 9.6)",
        ),
        Statement("notation", "[x] in the resetting integral", "corrected", "[x] is the floor (THEORY 9.7)"),
        Statement(
            "theo1",
            "V1 is C^1 away from 0 for the modified Hong controller",
            "refuted",
            "u0 and d_r V1 jump across z_r = v_{r-1}; the rigorous stage carries a shared Filippov "
            "parameter instead (THEORY 7, 9.8)",
        ),
        Statement("Hong1", "modified Hong (as printed) satisfies the hypotheses of Theorem 1", *h1_verdict(mh)),
        Statement(
            "Simulations",
            "the simulation tuning l = (1, 1, 4, 8) satisfies the hypotheses of Theorem 1 with Hong's V1",
            *h1_verdict(hong),
        ),
        Statement("Simulations", "... with the v-reading of modified Hong", *h1_verdict(mhv)),
        Statement(
            "Simulations",
            "... with some V1 = (F + W_r)^lam / lam of the synthesised family (Hong's u0; issue 6)",
            *_family_verdict(synthesised),
        ),
        Statement(
            "theo1",
            "HOST stabilises the chain (r = 2 reference, Hong, l = (1, 2))",
            "confirmed" if reference.theorem1.status is Status.CERTIFIED else "uncertified",
            f"Theorem 1 {reference.theorem1.status.value}: A = {reference.theorem1.A}, d = {reference.theorem1.d}",
        ),
    ]
    for controller in CONTROLLERS:
        runs = [s for s in paper_runs if s.get("controller") == controller]
        ok = [s for s in runs if s.get("converged")]
        out.append(
            Statement(
                "Simulations",
                f"the paper's runs converge with {controller}",
                "confirmed" if runs and len(ok) == len(runs) else "refuted",
                "; ".join(
                    f"{s.get('loop')}: converged={s.get('converged')}, final max|z|={_max(s.get('final_abs_z'))}"
                    for s in runs
                ),
            )
        )
    if confirmation:
        env = all(s.get("envelope_ok") for s in confirmation)
        out.append(
            Statement(
                "theo2",
                "trajectories respect the certified decay envelope (reference tuning)",
                "confirmed" if env else "refuted",
                "; ".join(
                    f"envelope_ok={s.get('envelope_ok')}, settling {s.get('settling_time')} <= "
                    f"bound {s.get('settling_time_bound')}"
                    for s in confirmation
                ),
            )
        )
    h1 = None if tuning.certificate is None else tuning.certificate.hypotheses.H1
    verdict = (
        "confirmed"
        if h1 is not None and h1.status is Status.CERTIFIED
        else "uncertified"
        if tuning.found
        else "not tested"
    )
    out.append(
        Statement(
            "Hong0",
            "gains exist that make Hong's V1 satisfy H1 for r = 4",
            verdict,
            f"level-by-level search: {tuning.message}, l = {tuning.gains}; H1 "
            f"{'-' if h1 is None else h1.status.value} (c = {None if h1 is None else h1.c})",
        )
    )
    return out


def _family_verdict(c: CheckResult) -> tuple[str, str]:
    """Refuted only by an exactly checked Farkas certificate; confirmed only when H1-H3 are certified."""
    h, syn = c.hypotheses, c.synthesis
    if syn["status"] != "found":
        return ("refuted" if h.H1.status is Status.REFUTED else "uncertified"), f"synthesis {syn['status']}: " + syn[
            "message"
        ]
    if h.H1.status is Status.REFUTED:
        return "refuted", f"the synthesised V fails H1 at z = {h.H1.counterexample.point}"
    proved = all(g.status is Status.CERTIFIED for g in (h.H1, h.H2, h.H3))
    return ("confirmed" if proved else "uncertified"), (
        f"V found with margin eta = {syn['eta']:.3g}; H1 {h.H1.status.value} (c = {h.H1.c})"
    )


def _max(v):
    if isinstance(v, list):
        flat = [x for x in np.ravel(np.asarray(v, dtype=float)) if np.isfinite(x)]
        return f"{max(flat):.3g}" if flat else "-"
    return v
