"""The main job: the paper's example end to end (``certify`` / ``certify paper``).

1. The certificate check of the paper's tuning (r = 4, ``l = (1, 1, 4, 8)``,
   ``kP = kI = 1``, the paper's plant) for Hong's controller, both readings of
   the modified one, and the synthesised families with Hong's ``u0`` and with the
   modified one's ``v``-reading (docs/theory.md §1.4); as a certified reference,
   r = 2 Hong ``l = (1, 2)``; and an r = 4 loop proved live: Hong's controller with
   ``l = (1, 1, 4, 80)``, ``kP = kI = 1`` and its synthesised ``V1`` (pinned in
   ``certify/pinned/``), H1-H3 and Theorems 1 and 2 on the whole sphere (docs/theory.md §6.11).
2. The paper's simulations (Section III), and a simulation of the certified
   reference that confirms its decay envelope, settling bound and ``lambda0``.
3. An admissible tuning for the paper's plant at r = 2 (``certify.tuning``): the strongest theorem
   that holds for it, certified, and its simulation on the actual perturbed plant, in a background
   process (one core) while 1 and 2 run.
4. The report: a verdict in words, then JSON, Markdown, self-contained HTML,
   figures, and the paper's statements with the verdict of this run.

Progress goes to stderr (:mod:`certify.core.progress`) unless ``quiet``.
"""

from __future__ import annotations

import multiprocessing
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from certify.core.progress import Progress
from certify.core.results import CheckResult, Status
from certify.core.workers import Engine
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from certify.simulation.runs import run_outcome, simulate_to_json, write_paper_data
from certify.simulation.tuned import confirm_tuning
from controllers.plants import PAPER_EXAMPLE, PAPER_PLANT
from controllers.validation import InvalidParameterError, check_positive
from reports.model import Report
from reports.paper_figures import paper_figure, run_figure
from reports.render import write_report
from reports.text import gains as fmt_gains
from reports.verdict import verdict

from .api import certify_tuning
from .figure_data import check_figures, confirmation_figures, pareto_figure
from .order_four import ORDER_FOUR, order_four_check
from .statements import statements
from .tuning import TuningOptions, admissible_tuning, tuning_to_dict

__all__ = ["PaperOptions", "run_paper", "confirm_reference", "CONTROLLERS", "ORDER_FOUR", "REFERENCE"]

CONTROLLERS = ("hong", "modified-hong", "modified-hong-v")
REFERENCE = (2, "hong", (1.0, 2.0))
# The synthesised families the paper's example is searched in, each refuted there by an exact Farkas certificate
# in seconds. `free` is left out: at (1, 1, 4, 8) its cutting-plane loop does not converge (25 rounds, 25 min),
# and its candidate V is not proved there in an hour of one process (docs/theory.md §1.4).
EXAMPLE_FAMILIES = ("energies", "errors")
# The controllers whose u0 the synthesised families are searched with at the paper's example (issue 29: Hong's, and
# the v-reading of the modified one, whose simulations also converge).
SYNTHESISED_CONTROLLERS = ("hong", "modified-hong-v")
TUNING_INITIAL_STATE = (1.0, -1.0)
TUNING_KI_MAX = 10.0  # the recommended tuning's integral gains stay moderate


@dataclass(frozen=True)
class PaperOptions:
    """Sizes of the main job. ``horizon``: the paper's runs settle by t = 14 s; 16 s shows them settled.
    ``lambda_iterations``: bisection steps on lambda for the reference (a bracket of ratio 100^(1/16))."""

    samples: int = 200_000
    rigorous_seconds: float = 20.0
    order_four_seconds: float = 600.0  # the r = 4 loop: seconds per constant, a cap (its box budget rules)
    tuning_seconds: float = 240.0
    horizon: float = 16.0
    h: float = 1e-4
    batch: int = 24
    workers: int = 2
    seed: int = 0
    lambda_iterations: int = 4
    progress: bool | None = None  # the rigorous stage's own lines per chart (None: on a terminal)

    def __post_init__(self):
        CheckOptions(samples=self.samples, seed=self.seed)  # validates `samples` and `seed`
        for name in ("rigorous_seconds", "order_four_seconds", "tuning_seconds", "horizon", "h"):
            check_positive(name, getattr(self, name))
        for name, low in (("batch", 0), ("workers", 1), ("lambda_iterations", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InvalidParameterError(f"`{name}` must be an integer >= {low}, got {value!r}.")


def _tuning_search(options: PaperOptions) -> dict:
    """The plant's strongest theorem at r = 2 (Hong's controller, the paper's plant), searched and proved in
    this one process for the smallest certified settling-time bound from ``TUNING_INITIAL_STATE``, with
    ``kI <= TUNING_KI_MAX`` (the smallest ``lambda0`` gives a loop that takes minutes to settle: ``lambda0``
    falls about as ``1/kI``, docs/theory.md §5.3), then confirmed by simulating the actual perturbed plant
    (``certify.simulation.tuned``)."""
    search = TuningOptions(
        objective="settling",
        kI_max=TUNING_KI_MAX,
        initial_state=TUNING_INITIAL_STATE,
        seconds=options.tuning_seconds,
        samples=4_000,
        final_samples=20_000,
        seed=options.seed,
        generations=8,
        population=4,
        families=("hong",),
        rigorous_seconds=5.0,
        proofs=2,
        workers=1,
    )
    tuning = admissible_tuning(2, "hong", PAPER_PLANT, search)
    data = tuning_to_dict(tuning)
    c = tuning.certified
    if c is not None:
        data["confirmation"] = confirm_tuning(
            c.result,
            c.theorem,
            c.lambda0,
            PAPER_PLANT,
            initial_state=TUNING_INITIAL_STATE,
            per_radius=4,
            phases=4,
            horizon=4.0,
            seed=options.seed,
            workers=1,
        )
    return data


def _checks(options: PaperOptions, show: bool, engine: Engine | None):
    """The paper's tuning for each controller and for the synthesised families with each of
    :data:`SYNTHESISED_CONTROLLERS` (by controller), the reference, and the r = 4 loop of :mod:`certify.order_four`
    (its own seconds per constant, ``order_four_seconds``)."""
    check = CheckOptions(samples=options.samples, seed=options.seed)
    rigor = RigorOptions(
        seconds=options.rigorous_seconds, workers=options.workers, progress=bool(options.progress), engine=engine
    )
    jobs = [(PAPER_EXAMPLE.order, name, PAPER_EXAMPLE.gains, "hong") for name in CONTROLLERS] + [
        *((PAPER_EXAMPLE.order, name, PAPER_EXAMPLE.gains, "synthesised") for name in SYNTHESISED_CONTROLLERS),
        (*REFERENCE, "hong"),
        (*ORDER_FOUR, "synthesised"),
    ]
    results = []
    with Progress("checking the tunings (sampled, then rigorous)", len(jobs), enabled=show) as bar:
        for r, name, gains, lyapunov in jobs:
            clock = time.perf_counter()
            if (r, name, gains) == ORDER_FOUR:
                res = order_four_check(PAPER_PLANT, check, rigor, options.order_four_seconds)
            else:
                families = EXAMPLE_FAMILIES if lyapunov == "synthesised" else None
                res = certify_tuning(
                    r, name, gains, plant=PAPER_PLANT, options=check, rigor=rigor, lyapunov=lyapunov, families=families
                )
            results.append(res)
            family = "pinned synthesised V1" if (r, name, gains) == ORDER_FOUR else "synthesised V1"
            family = family if lyapunov == "synthesised" else "V1 of Hong's form"
            bar.advance(
                note=f"r = {r} {name}, {family}, l = {fmt_gains(gains)}: H1 {res.hypotheses.H1.status.value}, "
                f"Theorem 1 {res.theorem1.status.value}, {time.perf_counter() - clock:.0f} s"
            )
    n, k = len(CONTROLLERS), len(SYNTHESISED_CONTROLLERS)
    synthesised = dict(zip(SYNTHESISED_CONTROLLERS, results[n : n + k]))
    return dict(zip(CONTROLLERS, results[:n])), synthesised, results[n + k], results[n + k + 1]


def confirm_reference(
    reference: CheckResult, options: PaperOptions, show: bool, engine: Engine | None
) -> tuple[list, list]:
    """Theorem 2's loop for the certified reference at its ``lambda0``: envelope, settling, lambda bisection."""
    t1, t2 = reference.theorem1, reference.theorem2
    if t2.status not in (Status.CERTIFIED, Status.SAMPLED):
        return [], []
    r, name, gains = REFERENCE
    time_scale, z0 = t2.lambda0, (1.0, -1.0)
    h, horizon = 1e-3 / time_scale, min(options.horizon, 60.0 / time_scale)  # the same step and horizon in scaled time
    trajectories = []
    with Progress("simulating the reference against its certificate", 1, enabled=show) as bar:
        runs = simulate_to_json(
            "theorem2",
            controller=name,
            r=r,
            gains=gains,
            time_scale=time_scale,
            h=h,
            horizon=horizon,
            z0=z0,
            A=t1.A,
            d_prime=t2.decay,
            batch=options.batch,
            seed=options.seed,
            lam0=time_scale,
            lambda_iterations=options.lambda_iterations,
            workers=options.workers,
            engine=engine,
            progress=show,
            trajectories=trajectories,
        )
        trials = len(runs[0].get("lambda_search", {}).get("trials", ()))
        bar.close(note=f"{options.batch} starts, {trials} trials of the bisection on lambda")
    for run in runs:
        run["certificate_status"] = t2.status.value
    return runs, confirmation_figures(reference, trajectories[0], runs, options.batch)


def _paper_runs(options: PaperOptions, show: bool, directory: Path) -> tuple[list, list]:
    """The paper's nine runs and their figures, in the order of the paper's Figures 1-6."""
    runs = write_paper_data(directory, horizon=options.horizon, h=options.h, workers=options.workers, progress=show)
    outcomes = {}
    for run in runs:
        key = (run["controller"], _run_name(run["loop"]))
        run["paper_figure"] = f"Figure {paper_figure(*key)}"
        outcomes[key] = run_outcome(run)
    order = sorted(outcomes, key=lambda key: (paper_figure(*key), key[0]))
    return runs, [run_figure(directory / f"{name}_{run}.npz", outcomes[name, run]) for name, run in order]


def _run_name(loop: str) -> str:
    """The name of a paper run (``pure``, ``host``, ``perturbed``) from its loop's kind."""
    return "perturbed" if loop not in ("pure", "host") else loop


def run_paper(
    out: Path, options: PaperOptions = PaperOptions(), quiet: bool = False, engine: Engine | None = None
) -> Report:
    """Run the main job and write its report folder to ``out``. ``engine``: an open
    :class:`~certify.core.workers.Engine` (a Dask cluster) for the checks' rigorous stage and the confirmation's
    Monte-Carlo batch; the paper's runs and the tuning search stay on this machine."""
    start, show = time.perf_counter(), not quiet
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(1, mp_context=context) as background:
        search = background.submit(_tuning_search, options)
        checks, synthesised, reference, order_four = _checks(options, show, engine)
        with tempfile.TemporaryDirectory() as tmp:
            paper_runs, run_figures = _paper_runs(options, show, Path(tmp))
        confirmation, confirm_figures = confirm_reference(reference, options, show, engine)
        with Progress("waiting for the tuning search (started in the background)", 1, enabled=show) as bar:
            tuning = search.result()
            bar.close(note=f"{tuning['message']}; the search took {tuning['seconds']:.0f} s")
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # the maps cross singular sets
        figures = [*check_figures(checks["hong"], reference, options.seed), *run_figures, *confirm_figures]
    figures += [f for f in (pareto_figure(tuning),) if f is not None]
    example = [dict(c.to_dict(), role="the paper's example") for c in (*checks.values(), *synthesised.values())]
    reference_dict = dict(reference.to_dict(), role="the reference tuning")
    order_four_dict = dict(order_four.to_dict(), role="an r = 4 loop, proved live")
    tuning_dict = tuning
    report = Report(
        title="hostcert: the paper's example",
        generated=time.strftime("%Y-%m-%d %H:%M:%S"),
        wall_time=time.perf_counter() - start,
        verdict=verdict(
            example,
            reference_dict,
            paper_runs,
            confirmation=confirmation,
            tuning=tuning_dict,
            order_four=order_four_dict,
        ),
        options=dict(
            {k: v for k, v in asdict(options).items() if k != "progress"},
            engine=dict(engine="local", workers=options.workers) if engine is None else engine.describe(),
        ),
        checks=(*example, reference_dict, order_four_dict),
        simulations=tuple(paper_runs) + tuple(confirmation),
        tuning=tuning_dict,
        statements=tuple(
            statements(checks, synthesised, reference, paper_runs=paper_runs, confirmation=confirmation, tuning=tuning)
        ),
        figures=tuple(figures),
        notes=(
            "Sampled values are extrema over finitely many sphere points; only 'certified' values are proved.",
            f"Simulation outcomes hold for the step and horizon stated (explicit Euler, h = {options.h:g}, "
            f"{options.horizon:g} s for the paper's runs).",
        ),
    )
    write_report(report, out)
    return report
