"""The paper's figures (Section III) from saved simulation data, as :class:`~reports.model.FigureData`.

Plotting only: the data are the ``<controller>_<run>.npz`` files written by
:func:`certify.simulation.loops.write_paper_data` (``run`` in ``pure``, ``host``,
``perturbed``). One figure per file, one quantity per panel, time in seconds: (a) the
states ``z_1..z_4``, (b) the control ``u`` (with ``-phi/gamma`` for the perturbed run,
which ``u`` must approach), (c) the integral action ``eta`` where there is one, and
(d) ``max_i |z_i|`` on a log scale, which shows convergence down to the discretisation
floor (or its absence). The main job's report and ``certify simulate --out`` draw the same figures.

Usage::

    python -c "from certify.simulation.runs import write_paper_data; write_paper_data('build/paper')"
    python -m reports.paper_figures build/paper [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .figures import draw
from .model import FigureData
from .text import gains as fmt_gains
from .text import number, point

__all__ = ["CAPTIONS", "PAPER_FIGURES", "run_figure", "plot_run", "plot_directory", "main"]

CAPTIONS = {
    "pure": "pure chain of integrators, u = u0 (no integral action)",
    "host": "pure chain with the HOST integral action",
    "perturbed": "perturbed chain (phi = sin t, gamma = 3 + sin(t/2)/2) with the HOST integral action",
}

# The paper's Figures 1-6 (Section III) show Hong's and the modified Hong's controller in these runs.
PAPER_FIGURES = {
    ("hong", "pure"): 1,
    ("modified-hong", "pure"): 2,
    ("hong", "host"): 3,
    ("modified-hong", "host"): 4,
    ("hong", "perturbed"): 5,
    ("modified-hong", "perturbed"): 6,
}

NAMES = {"hong": "Hong", "modified-hong": "modified Hong as printed", "modified-hong-v": "modified Hong, v-reading"}
CLIP = 1e6


def paper_figure(controller: str, run: str) -> int:
    """The number of the paper's figure that shows this run (both readings of modified Hong share one)."""
    return PAPER_FIGURES[(controller.removesuffix("-v"), run)]


def _thin(values: np.ndarray, step: int) -> list:
    v = np.clip(np.asarray(values, dtype=float)[::step], -CLIP, CLIP)
    return np.where(np.isfinite(v), v, np.nan).tolist()


def run_figure(data_file, outcome: str = "") -> FigureData:
    """The figure of one saved run; ``outcome`` (e.g. ``converged at t = 13.4 s``) ends its caption."""
    d = np.load(data_file)
    controller, run = str(d["controller"]), str(d["run"])
    t, z, u, eta, u_ref = d["t"], d["z"], d["u"], d["eta"], d["u_ref"]
    step = max(1, len(t) // 2000)
    time = t[::step].tolist()
    states = [dict(x=time, y=_thin(z[:, i], step), label=f"z{i + 1}") for i in range(z.shape[1])]
    control = [dict(x=time, y=_thin(u, step), label="u", lw=0.8)]
    if np.isfinite(u_ref).any():
        control.append(dict(x=time, y=_thin(u_ref, step), label="-phi/gamma", style="k--", lw=0.8))
    panels = [
        dict(series=states, y_label="states z_i", title="(a) states", legend="upper right", legend_columns=4),
        dict(series=control, y_label="control u", title="(b) control", legend="upper right"),
    ]
    if np.isfinite(eta).any():
        integral = [dict(x=time, y=_thin(eta, step), label="eta")]
        panels.append(dict(series=integral, y_label="eta", title="(c) integral action"))
    size = np.max(np.abs(z), axis=1)
    size = np.where(size > 0, size, np.nan)
    panels.append(
        dict(
            series=[dict(x=time, y=_thin(size, step), label="max_i |z_i|")],
            y_label="max_i |z_i|",
            title=f"({'abcd'[len(panels)]}) max_i |z_i|, log scale",
            log_y=True,
        )
    )
    figure = paper_figure(controller, run)
    caption = (
        f"{NAMES.get(controller, controller)}, {CAPTIONS[run]} (the paper's Figure {figure}): r = 4, "
        f"l = {fmt_gains(d['gains'])}, kP = kI = 1, z(0) = {point(d['z0'])}, "
        f"lambda = {number(float(d['time_scale']))}, "
        f"{str(d['method'])} h = {number(float(d['h']))}, {number(float(t[-1]))} s; values clipped at 1e6."
        + (f" Outcome: {outcome}." if outcome else "")
    )
    return FigureData(
        f"paper_{controller}_{run}",
        "panels",
        f"Paper run: {NAMES.get(controller, controller)}, {run} (Figure {figure})",
        caption=caption,
        data=dict(panels=panels, x_label="time t (s)"),
    )


def plot_run(data_file, out_file) -> Path:
    """Plot one saved run to ``out_file`` (PNG)."""
    out_file = Path(out_file)
    figure = run_figure(data_file)
    path = draw(figure, out_file.parent)
    return path.replace(out_file) if path != out_file else path


def plot_directory(data_dir, out_dir=None) -> list[Path]:
    """Plot every ``*.npz`` run of ``data_dir`` into ``out_dir`` (default: ``data_dir``)."""
    data_dir = Path(data_dir)
    out_dir = data_dir if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [plot_run(f, out_dir / f"{f.stem}.png") for f in sorted(data_dir.glob("*.npz"))]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) not in (1, 2):
        print("usage: python -m reports.paper_figures DATA_DIR [OUT_DIR]", file=sys.stderr)
        return 1
    for path in plot_directory(*argv):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
