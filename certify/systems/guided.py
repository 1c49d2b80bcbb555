"""Guided rounds of a system's synthesis: the prover's findings become rows of the cutting-plane LP
(docs/theory.md §10.5; the HOST loop's counterpart is :mod:`certify.synthesis.guided`).

When the proof of ``V > 0`` or of the decay claim is refuted (a point, confirmed in 50 digits or for every
Filippov selection) or not closed (the best point and the worst box's point when the budget ended), those points
are *cuts*: a positivity row ``V(y) >= eps`` at the state ``y`` of a ``V > 0`` finding, and ``Vdot`` rows at the
state and perturbation values ``(x, d)`` of a decay finding. A ``Vdot`` row needs a point off the switching
surfaces (there the one-sided rows already bound every Filippov combination), so a finding within ``1e-9`` of
one is kept where no switching atom is exactly 0 and joined by the nearest admissible points: the state moved
by ``h`` (``1e-30``, ``1e-18``, ``1e-12``, ``2e-9``, ``1e-7``, ``1e-5``; ``1e-3`` if none of these leaves the
surface) along each coordinate of its face, both ways (the rows at ``1e-30`` stand for the one-sided limits).
Each decay point is also taken with the perturbations at every corner of their box, and with ``CLOUD`` points
around it (states within ``1e-7`` to ``1e-2`` of it on its face) that violate ``Vdot <= -(rate/2) V`` for the
``V`` refuted. The cutting-plane loop then goes on from its own rows.

Nothing here is part of a proof: the cuts only steer the sampled LP, and the rigorous stage proves (or not) the
final ``V`` on the whole sphere, as for any other ``V``.
"""

from __future__ import annotations

import itertools

import numpy as np

from .proofs import Statement
from .synthesis import CuttingPlaneLoop
from .system import System

__all__ = ["CLOUD", "cut_points", "findings"]

CLOUD = 1000  # points drawn around each decay finding (the violated ones are kept)
# How far a finding on (or within 1e-9 of) a switching surface is moved off it: so near that the fractional
# powers of the switching state are near their limit 0 (|x|^(1/6) is 0.035 at 2e-9, 1e-5 at 1e-30), and further
# out; 1e-3 only when none of these leaves the surface.
_STEPS = ((1e-30, 1e-18, 1e-12, 2e-9, 1e-7, 1e-5), (1e-3,))


def findings(positivity: Statement | None, decay: Statement | None) -> list[dict]:
    """The prover's points a new synthesis must see (module docstring): each a dict with the statement's
    ``kind``, what the point is (``counterexample``, ``best point``, ``worst box``), its state, perturbations
    and 50-digit value; none for a certified statement."""
    out = []
    for s in (positivity, decay):
        if s is None or s.status == "certified":
            continue
        points = [("counterexample", s.point)] if s.status == "refuted" else [("best point", s.point)]
        if s.status != "refuted" and s.worst is not None:
            points.append(("worst box", s.worst.get("at")))
        for what, at in points:
            if at is not None:
                out.append(
                    dict(
                        kind=s.kind, what=what, state=at["state"], perturbations=at["perturbations"], value=at["value"]
                    )
                )
    return out


def _off_surfaces(loop: CuttingPlaneLoop, z: np.ndarray) -> np.ndarray:
    """``z`` itself when it is farther than the rows' ``1e-9`` from the switching surfaces, else ``z`` (unless a
    switching atom is exactly 0 there) and the points moved off them (module docstring)."""
    if loop.rows.off_switching(z[None, :])[0]:
        return z[None, :]
    n = len(loop.system.states)
    free = [j for j in range(n) if abs(z[j]) < 1]
    for steps in _STEPS:
        moved = [z]
        for j, sign, h in itertools.product(free, (-1.0, 1.0), steps):
            p = z.copy()
            p[j] = np.clip(p[j] + sign * h, -1.0, 1.0)
            moved.append(p)
        moved = np.array(moved).reshape(-1, len(z))
        moved = moved[loop.rows.off_switching(moved, near=0.0)]
        if len(moved):
            return moved
    return np.zeros((0, len(z)))


def _corners(system: System, z: np.ndarray) -> np.ndarray:
    """The point with its perturbations as found and at every corner of their box."""
    n = len(system.states)
    bounds = [(float(p.lo), float(p.hi)) for p in system.perturbations]
    rows = [z] + [np.concatenate([z[:n], corner]) for corner in itertools.product(*bounds)]
    return np.array(rows)


def _cloud(loop: CuttingPlaneLoop, z: np.ndarray, theta: np.ndarray, rate: float) -> np.ndarray:
    """``CLOUD`` points on ``z``'s face within ``1e-7`` to ``1e-2`` of it, perturbations in their box or at its
    bounds, kept where off the switching surfaces and ``Vdot + (rate/2) V > 0`` for ``theta``."""
    system, rng = loop.system, loop.rng
    n = len(system.states)
    free = np.abs(z[:n]) < 1
    step = rng.choice([-1.0, 1.0], (CLOUD, n)) * 10.0 ** rng.uniform(-7, -2, (CLOUD, n))
    x = np.clip(z[:n] + np.where(free, step, 0.0), -1.0, 1.0)
    d = []
    for p in system.perturbations:
        lo, hi = float(p.lo), float(p.hi)
        d.append(np.where(rng.random(CLOUD) < 0.5, rng.choice([lo, hi], CLOUD), rng.uniform(lo, hi, CLOUD)))
    pts = np.column_stack([x, *d]) if d else x
    pts = pts[loop.rows.off_switching(pts)]
    with np.errstate(all="ignore"):
        score = loop.rows.flow(pts) @ theta + rate / 2 * (loop.rows.value(pts[:, :n]) @ theta)
    return pts[np.nan_to_num(score, nan=-np.inf) > 0]


def cut_points(loop: CuttingPlaneLoop, found: list[dict], theta, rate: float | None) -> tuple[np.ndarray, np.ndarray]:
    """``(flow points, positivity points)``: the rows the findings give (module docstring); ``theta`` and ``rate``
    of the ``V`` the findings are about (``rate`` ``None``: no cloud)."""
    system = loop.system
    flow, positivity = [], []
    for f in found:
        x = np.array([f["state"][s] for s in system.states], dtype=float)
        if f["kind"] == "V":
            positivity.append(x)
            continue
        z = np.concatenate([x, [f["perturbations"][p.name] for p in system.perturbations]])
        for p in _corners(system, z):
            flow.extend(_off_surfaces(loop, p))
        if rate is not None and len(theta):
            flow.extend(_cloud(loop, z, np.asarray(theta, dtype=float), rate))
    width = len(system.states) + len(system.perturbations)
    return np.array(flow).reshape(-1, width), np.array(positivity).reshape(-1, len(system.states))
