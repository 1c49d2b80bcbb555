"""Matplotlib figures drawn from :class:`reports.model.FigureData` alone (no computation here).

Kinds: ``map`` (a ratio over a 2-D slice of a face; with ``center``, a diverging colour scale
whose middle colour sits at that value), ``curve`` (series against one axis), ``region`` (an
admissible polygon), ``panels`` (stacked curves sharing the time axis, one quantity per panel).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from .model import FigureData

__all__ = ["draw", "KINDS"]


def _norm(values: np.ndarray, center):
    """A colour scale with ``center`` at its middle colour (``None``: the plain linear scale)."""
    finite = values[np.isfinite(values)]
    if center is None or not finite.size:
        return None
    low, high = float(finite.min()), float(finite.max())
    span = max(abs(low - center), abs(high - center), 1e-300)
    return TwoSlopeNorm(vcenter=center, vmin=min(low, center - 1e-9 * span), vmax=max(high, center + 1e-9 * span))


def _map(axes, fig, d):
    """A ratio over a 2-D projection of a face, the minimiser (or counterexample) marked."""
    ax = axes[0]
    x, y, values = np.asarray(d["x"]), np.asarray(d["y"]), np.asarray(d["values"], dtype=float)
    norm = _norm(values, d.get("center"))
    mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(values), shading="auto", cmap=d.get("cmap", "viridis"), norm=norm)
    fig.colorbar(mesh, ax=ax, label=d["value_label"])
    if d.get("mark") is not None:
        ax.plot(*d["mark"], marker="x", color="black", markersize=12, mew=3, label=d.get("mark_label", "minimiser"))
        ax.legend(loc="upper right")
    ax.set_xlabel(d["x_label"])
    ax.set_ylabel(d["y_label"])


def _series(ax, d):
    for series in d["series"]:
        ax.plot(series["x"], series["y"], series.get("style", "-"), label=series["label"], lw=series.get("lw", 1.2))
    for v in d.get("vlines", ()):
        ax.axvline(v["x"], color=v.get("color", "gray"), linestyle="--", label=v["label"])
    if d.get("log_y"):
        ax.set_yscale("log")
    if d.get("log_x"):
        ax.set_xscale("log")
    ax.set_ylabel(d["y_label"])
    ax.grid(alpha=0.3)
    ax.legend(loc=d.get("legend", "best"), fontsize="small", ncol=d.get("legend_columns", 1))


def _curve(axes, fig, d):
    _series(axes[0], d)
    axes[0].set_xlabel(d["x_label"])


def _panels(axes, fig, d):
    """One quantity per panel (states, control, integral action, ...), the time axis shared."""
    for ax, panel in zip(axes, d["panels"]):
        _series(ax, panel)
        if panel.get("title"):
            ax.set_title(panel["title"], fontsize="medium", loc="left")
    axes[-1].set_xlabel(d["x_label"])


def _region(axes, fig, d):
    """An admissible polygon in the (rho, phibar_lambda) plane, with the plant marked."""
    ax = axes[0]
    poly = np.asarray(d["polygon"], dtype=float)
    if len(poly):
        ax.fill(poly[:, 0], poly[:, 1], alpha=0.3, label=d.get("region_label", "admissible (sampled)"))
    for p in d.get("points", ()):
        ax.plot(p["x"], p["y"], p.get("marker", "o"), label=p["label"])
    ax.set_xlabel(d["x_label"])
    ax.set_ylabel(d["y_label"])
    ax.legend()


KINDS = {"map": _map, "curve": _curve, "region": _region, "panels": _panels}


def draw(figure: FigureData, directory: Path) -> Path:
    """Draw ``figure`` to ``directory / figure.file``."""
    n = len(figure.data["panels"]) if figure.kind == "panels" else 1
    # A Figure of its own (no pyplot): no global backend or figure registry is touched.
    fig = Figure(figsize=(7.5, 4.5 if n == 1 else 1.0 + 2.1 * n))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    KINDS[figure.kind](list(axes[:, 0]), fig, figure.data)
    if n == 1:
        axes[0, 0].set_title(figure.title)
    else:
        fig.suptitle(figure.title)
    fig.tight_layout()
    path = Path(directory) / figure.file
    fig.savefig(path, dpi=110)
    return path
