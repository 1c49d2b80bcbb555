"""Matplotlib figures drawn from :class:`reports.model.FigureData` alone (no computation here)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .model import FigureData  # noqa: E402

__all__ = ["draw", "KINDS"]


def _map(ax, fig, d):
    """A ratio over a 2-D projection of a face, the minimiser (or counterexample) marked."""
    x, y, values = np.asarray(d["x"]), np.asarray(d["y"]), np.asarray(d["values"], dtype=float)
    mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(values), shading="auto", cmap=d.get("cmap", "viridis"))
    fig.colorbar(mesh, ax=ax, label=d["value_label"])
    if d.get("mark") is not None:
        ax.plot(*d["mark"], marker="x", color="red", markersize=12, mew=3, label=d.get("mark_label", "minimiser"))
        ax.legend(loc="upper right")
    ax.set_xlabel(d["x_label"])
    ax.set_ylabel(d["y_label"])


def _curve(ax, fig, d):
    for series in d["series"]:
        ax.plot(series["x"], series["y"], series.get("style", "-"), label=series["label"])
    for v in d.get("vlines", ()):
        ax.axvline(v["x"], color=v.get("color", "gray"), linestyle="--", label=v["label"])
    if d.get("log_y"):
        ax.set_yscale("log")
    if d.get("log_x"):
        ax.set_xscale("log")
    ax.set_xlabel(d["x_label"])
    ax.set_ylabel(d["y_label"])
    ax.legend()


def _region(ax, fig, d):
    """An admissible polygon in the (rho, phibar_lambda) plane, with the plant marked."""
    poly = np.asarray(d["polygon"], dtype=float)
    if len(poly):
        ax.fill(poly[:, 0], poly[:, 1], alpha=0.3, label=d.get("region_label", "admissible (sampled)"))
    for p in d.get("points", ()):
        ax.plot(p["x"], p["y"], p.get("marker", "o"), label=p["label"])
    ax.set_xlabel(d["x_label"])
    ax.set_ylabel(d["y_label"])
    ax.legend()


KINDS = {"map": _map, "curve": _curve, "region": _region}


def draw(figure: FigureData, directory: Path) -> Path:
    """Draw ``figure`` to ``directory / figure.file``."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    try:
        KINDS[figure.kind](ax, fig, figure.data)
        ax.set_title(figure.title)
        fig.tight_layout()
        path = Path(directory) / figure.file
        fig.savefig(path, dpi=110)
        return path
    finally:
        plt.close(fig)
