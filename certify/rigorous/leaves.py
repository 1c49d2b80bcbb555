"""The state of a minimisation between two rounds (:func:`certify.rigorous.optimise.minimise`): the open and
closed leaves of every chart, the best point, the counts; what a checkpoint saves and a resumed run continues."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .charts import Chart

__all__ = ["Leaves", "Search"]


@dataclass
class Leaves:
    """Open (to refine) and closed (final) leaves of one chart."""

    chart: Chart
    lo: np.ndarray
    hi: np.ndarray
    lower: np.ndarray
    axis: np.ndarray  # the side each open leaf halves when it is split
    closed_lo: list = field(default_factory=list)
    closed_hi: list = field(default_factory=list)

    def close(self, mask: np.ndarray, keep: bool) -> tuple[float, tuple]:
        """Move the leaves ``mask`` selects to the closed set; return their smallest lower bound and its box."""
        if not mask.any():
            return np.inf, ()
        if keep:
            self.closed_lo.append(self.lo[mask])
            self.closed_hi.append(self.hi[mask])
        idx = np.flatnonzero(mask)
        i = idx[int(np.argmin(self.lower[idx]))]
        low, box = float(self.lower[i]), (self.lo[i], self.hi[i])
        self.keep_only(~mask)
        return low, box

    def keep_only(self, mask: np.ndarray) -> None:
        """Keep the open leaves ``mask`` selects."""
        self.lo, self.hi, self.lower, self.axis = self.lo[mask], self.hi[mask], self.lower[mask], self.axis[mask]


@dataclass
class Search:
    """The state of a minimisation between two rounds: what a checkpoint holds and a resumed run continues."""

    leaves: list[Leaves]
    closed_min: float = np.inf
    best: tuple = (np.inf, (), "")
    boxes: int = 0
    elapsed: float = 0.0
    closed_worst: tuple = ()  # (chart label, lo, hi) of the closed leaf with the smallest lower bound

    @property
    def open_count(self) -> int:
        return sum(len(x.lower) for x in self.leaves)

    @property
    def lower(self) -> float:
        return min([self.closed_min] + [float(x.lower.min()) for x in self.leaves if len(x.lower)])

    def to_arrays(self) -> tuple[dict, dict]:
        """``(arrays, meta)``: numpy arrays per chart and the scalars, for an ``.npz`` file."""
        arrays = {}
        for k, x in enumerate(self.leaves):
            dim = x.lo.shape[1]
            arrays.update(
                {
                    f"open_lo_{k}": x.lo,
                    f"open_hi_{k}": x.hi,
                    f"open_lower_{k}": x.lower,
                    f"open_axis_{k}": x.axis,
                    f"closed_lo_{k}": np.concatenate(x.closed_lo) if x.closed_lo else np.empty((0, dim)),
                    f"closed_hi_{k}": np.concatenate(x.closed_hi) if x.closed_hi else np.empty((0, dim)),
                }
            )
        meta = dict(
            charts=[x.chart.label for x in self.leaves],
            closed_min=self.closed_min,
            best=[self.best[0], list(self.best[1]), self.best[2]],
            boxes=self.boxes,
            elapsed=self.elapsed,
            closed_worst=[self.closed_worst[0], list(self.closed_worst[1]), list(self.closed_worst[2])]
            if self.closed_worst
            else [],
        )
        return arrays, meta

    @classmethod
    def from_arrays(cls, charts: list[Chart], arrays, meta: dict) -> Search:
        if meta["charts"] != [c.label for c in charts]:
            raise ValueError("the saved search covers other charts.")
        leaves = []
        for k, chart in enumerate(charts):
            lo, hi = arrays[f"open_lo_{k}"], arrays[f"open_hi_{k}"]
            axis = arrays[f"open_axis_{k}"] if f"open_axis_{k}" in arrays else np.full(len(lo), -1)
            x = Leaves(chart, lo, hi, lower=arrays[f"open_lower_{k}"], axis=axis)
            if len(arrays[f"closed_lo_{k}"]):
                x.closed_lo, x.closed_hi = [arrays[f"closed_lo_{k}"]], [arrays[f"closed_hi_{k}"]]
            leaves.append(x)
        best = (float(meta["best"][0]), tuple(meta["best"][1]), meta["best"][2])
        worst = meta.get("closed_worst") or ()
        worst = (worst[0], np.array(worst[1]), np.array(worst[2])) if worst else ()
        return cls(
            leaves,
            closed_min=float(meta["closed_min"]),
            best=best,
            boxes=int(meta["boxes"]),
            elapsed=float(meta["elapsed"]),
            closed_worst=worst,
        )

    def close(self, level: float, keep: bool) -> None:
        """Close every open leaf whose lower bound reaches ``level``."""
        for x in self.leaves:
            low, box = x.close(x.lower >= level, keep)
            self.closed(low, x.chart.label, box)

    def closed(self, low: float, label: str, box) -> None:
        """Count a closed leaf of lower bound ``low`` (of box ``(lo, hi)`` on chart ``label``)."""
        if low < self.closed_min:
            self.closed_min, self.closed_worst = low, (label, box[0], box[1])

    def worst(self) -> tuple:
        """``(chart label, lo, hi, lower bound)`` of the leaf with the smallest lower bound (open or closed)."""
        best = (self.closed_worst + (self.closed_min,)) if self.closed_worst else ()
        for x in self.leaves:
            if len(x.lower) and (not best or x.lower.min() < best[3]):
                i = int(np.argmin(x.lower))
                best = (x.chart.label, x.lo[i], x.hi[i], float(x.lower[i]))
        return best
