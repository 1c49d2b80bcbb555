"""The paper's figures (section ``Simulations``) as PNG files, from saved simulation data.

Plotting only: the data are the ``<controller>_<run>.npz`` files written by
:func:`certify.simulation.loops.write_paper_data` (``run`` in ``pure``, ``host``,
``perturbed``). One figure per file, as in the paper: (a) the control ``u``
(with ``-phi/gamma`` for the perturbed run, Figures ``up``/``up_qq``), (b) the
states ``z_1..z_4``, (c) the integral action, and (d) ``max_i |z_i|`` on a log
scale, which shows convergence down to the discretisation floor (or its absence).

Usage::

    python -c "from certify.simulation.loops import write_paper_data; write_paper_data('build/paper')"
    python -m reports.paper_figures build/paper [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["CAPTIONS", "plot_run", "plot_directory", "main"]

CAPTIONS = {
    "pure": "Pure integrator chain without integration action (paper: Figures s0_u0, s0_qq_u0)",
    "host": "Pure integrator chain with integral action (paper: Figures su0 and its modified-Hong twin)",
    "perturbed": "Perturbed integrator chain with integral action (paper: Figures s_u, s_u_qq)",
}


def plot_run(data_file, out_file) -> Path:
    """Plot one saved run to ``out_file`` (PNG)."""
    d = np.load(data_file)
    t, z, u, eta, u_ref = d["t"], d["z"], d["u"], d["eta"], d["u_ref"]
    run, loop, controller = str(d["run"]), str(d["loop"]), str(d["controller"])
    fig, ax = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True, constrained_layout=True)
    ax[0, 0].plot(t, u, lw=0.8, label="$u$")
    if np.any(np.isfinite(u_ref)):
        ax[0, 0].plot(t, u_ref, "k--", lw=0.8, label=r"$-\varphi/\gamma$")
    ax[0, 0].set_title("(a) control law $u$")
    ax[0, 0].legend(loc="upper right")
    for i in range(z.shape[1]):
        ax[0, 1].plot(t, z[:, i], lw=0.9, label=f"$z_{i + 1}$")
    ax[0, 1].set_title("(b) states")
    ax[0, 1].legend(loc="upper right", ncol=2)
    if np.any(np.isfinite(eta)):
        ax[1, 0].plot(t, eta, lw=0.9)
        ax[1, 0].set_title(r"(c) integral action $\eta = -k_I\lambda\int\partial_4 V_1(D_\lambda z)\,dt$")
    else:
        ax[1, 0].set_title("(c) no integral action ($u = u_0$)")
    ax[1, 1].semilogy(t, np.max(np.abs(z), axis=1), lw=0.9)
    ax[1, 1].set_title(r"(d) $\max_i |z_i|$")
    for a in ax[1]:
        a.set_xlabel("time (s)")
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.suptitle(
        f"{CAPTIONS[run]}\n{controller}, loop {loop}, $\\lambda$ = {float(d['lam']):g}, "
        f"{str(d['method'])} h = {float(d['h']):g}"
    )
    out_file = Path(out_file)
    fig.savefig(out_file, dpi=120)
    plt.close(fig)
    return out_file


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
