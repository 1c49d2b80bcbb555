"""Samples of the homogeneous unit spheres of ``R^r`` and ``R^{r+1}`` (docs/theory.md §0, §6).

The sphere of ``R^r`` is the surface of the cube ``[-1, 1]^r``. Besides
uniform points on its faces, points sit on the coordinate strata ``{z_i = 0}``
and their intersections (sets of their own, sampled densely), and structured
points near the sets where the error variables vanish (``z_i = v_{i-1}``,
log-uniform offsets), near and on ``z_i = 0`` and near the faces' edges:
violations of the hypotheses live in such thin regions.

The sphere of ``R^{r+1}`` is covered as the branch-and-bound covers it: the
``z`` faces (``zhat`` on the sphere of ``R^r``, ``|xi| <= 1``) and the ``xi``
faces in homogeneous polar coordinates, ``z = delta_eps(zhat)`` with
``e = eps^{p_{r+1}}`` in ``[0, 1]`` and ``xi = +-1``. The controller is
evaluated once at the ``zhat`` and carried to ``(e, xi)`` by homogeneity, so
``z = 0`` (``e = 0``), where ``d_r V1`` is discontinuous, is sampled exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers import ChainData, Weights, components

__all__ = [
    "SphereSample",
    "ExtendedSample",
    "face_points",
    "polar_to_points",
    "sample_extended",
    "sample_sphere",
    "subsphere_points",
]


@dataclass(frozen=True)
class SphereSample:
    """Points ``z`` of the sphere of ``R^r``, shape ``(N, r)``, in random order (prefixes are representative)."""

    z: np.ndarray

    def __len__(self):
        return len(self.z)


@dataclass(frozen=True)
class ExtendedSample:
    """Points of the sphere of ``R^{r+1}`` as ``(zhat index, e, xi)``; see the module docstring."""

    index: np.ndarray
    e: np.ndarray
    xi: np.ndarray

    def __len__(self):
        return len(self.index)

    def chain(self, base: ChainData) -> ChainData:
        """The controller data at these points from the data ``base`` at the ``zhat``."""
        pick = ChainData(*(np.asarray(f)[self.index] for f in (base.V1, base.V1dot, base.u0, base.drV1, base.zr)))
        return pick.scaled(self.e)

    def head(self, n: int) -> ExtendedSample:
        return ExtendedSample(self.index[:n], self.e[:n], self.xi[:n])


def polar_to_points(weights: Weights, zhat: np.ndarray, e, xi) -> np.ndarray:
    """``(delta_eps zhat, xi)`` with ``eps = e^{1/p_{r+1}}``: ``z_j = e^{r+2-j} zhat_j``."""
    r = weights.r
    e = np.asarray(e, dtype=float)[..., None]
    z = zhat * e ** np.arange(r + 1, 1, -1, dtype=float)
    return np.concatenate([z, np.asarray(xi, dtype=float)[..., None]], axis=-1)


def _on_faces(x: np.ndarray, rng) -> np.ndarray:
    """Put each row of ``x`` (entries in ``[-1, 1]``) on a random face of the cube."""
    n, r = x.shape
    x = x.copy()
    x[np.arange(n), rng.integers(0, r, size=n)] = rng.choice([-1.0, 1.0], size=n)
    return x


def face_points(dim: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points of the surface of the cube ``[-1, 1]^dim``: a face drawn uniformly, then a uniform point on it
    (the max-norm sphere of any weights, docs/theory.md §0)."""
    return _on_faces(rng.uniform(-1, 1, size=(n, dim)), rng)


def subsphere_points(p, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points of the homogeneous unit sphere of ``R^k`` with the weights ``p = (p_1..p_k)`` (a prefix of
    the chain's): uniform on the faces, 30% of the coordinates scaled by log-uniform factors down to 1e-9, then
    projected (``x / N(x)^p``). For the lower levels ``z_1..z_k`` of the chain (synthesis, tuning)."""
    p = np.array([float(x) for x in p])
    k = len(p)
    x = rng.uniform(-1, 1, size=(n, k))
    small = rng.random((n, k)) < 0.3
    x[small] *= 10.0 ** rng.uniform(-9, 0, size=int(small.sum()))
    x[np.arange(n), rng.integers(0, k, size=n)] = rng.choice([-1.0, 1.0], size=n)
    return x / np.max(np.abs(x) ** (1 / p), axis=1)[:, None] ** p


def _signed_log_uniform(rng, size, low=-9.0, high=0.0):
    return rng.choice([-1.0, 1.0], size=size) * 10.0 ** rng.uniform(low, high, size=size)


def _near_error_zero_sets(controller, z: np.ndarray, pick: np.ndarray, rng) -> None:
    """Move ``z_{i+1}`` to ``v_i(z_1..z_i) + offset`` (log-uniform, sometimes exactly 0) where ``pick[i]`` says so:
    points near (and on) the zero set of the error ``w_{i+1}``, where the controller's terms are least smooth."""
    m, r = z.shape
    for i in range(1, r):
        padded = z.copy()
        padded[:, i:] = 0.0
        with np.errstate(invalid="ignore", divide="ignore"):  # padded points may be 0: only v is used
            v = controller.terms(components(padded)).v[i - 1]
        offset = _signed_log_uniform(rng, m, -12.0, 0.0) * (1 + np.abs(v))
        offset[rng.random(m) < 0.05] = 0.0
        z[pick[i], i] = (v + offset)[pick[i]]


def _strata(controller, m: int, rng) -> np.ndarray:
    """``m`` points on the strata ``{z_i = 0 for i in S}`` of the faces, for every nonempty set ``S`` of free
    coordinates (``|S|`` uniform in ``1..r-1``), half of them also near the error zero sets inside the stratum.
    The strata are where ``|z_i|^a`` terms are least smooth: a violation can live on one and nowhere else."""
    r = controller.r
    if r == 1 or m == 0:
        return np.empty((0, r))
    rows = np.arange(m)
    z = rng.uniform(-1, 1, size=(m, r))
    axis, side = rng.integers(0, r, size=m), rng.choice([-1.0, 1.0], size=m)
    size = rng.integers(1, r, size=m)
    keys = rng.random((m, r))
    keys[rows, axis] = 2.0  # the face coordinate is never zeroed
    zero = np.argsort(np.argsort(keys, axis=1), axis=1) < size[:, None]
    z[zero] = 0.0
    z[rows, axis] = side
    structured = rng.random(m) < 0.5
    pick = [None] + [structured & ~zero[:, i] & (axis != i) & (rng.random(m) < 0.6) for i in range(1, r)]
    _near_error_zero_sets(controller, z, pick, rng)
    return Weights(r).project(z)  # a dilation keeps the zeros


def sample_sphere(controller, n: int, rng: np.random.Generator) -> SphereSample:
    """``n`` points of the sphere of ``R^r``: three eighths uniform on the faces, one eighth on the coordinate
    strata (:func:`_strata`), half structured (near the error zero sets, near and on ``z_i = 0``, near edges)."""
    r = controller.r
    weights = Weights(r)
    n_uniform = n - n // 2
    n_strata = n // 8 if r > 1 else 0
    parts = [face_points(r, n_uniform - n_strata, rng), _strata(controller, n_strata, rng)]
    m = n - n_uniform
    if m:
        near = rng.uniform(-1, 1, size=(m, r))
        small = rng.random((m, r)) < 0.25
        near[small] = _signed_log_uniform(rng, int(small.sum()))
        # Exactly 0 too: a C^1 term such as |z_i|^{5/4} has a derivative steep near z_i = 0 (|z_i|^{1/4}),
        # so a violation can live in a sliver |z_i| < 1e-9 that log-uniform offsets rarely reach.
        near[rng.random((m, r)) < 0.05] = 0.0
        _near_error_zero_sets(controller, near, [None] + [rng.random(m) < 0.6 for _ in range(1, r)], rng)
        near[np.all(near == 0, axis=1), -1] = 1.0
        structured = weights.project(near)
        edge = rng.random((m, r)) < 0.1
        structured[edge] = np.sign(structured[edge]) * (1 - 10.0 ** rng.uniform(-9, -1, size=int(edge.sum())))
        structured = weights.project(structured)
        parts.append(structured)
    z = np.concatenate(parts)
    return SphereSample(z=z[rng.permutation(len(z))])


def sample_extended(n_base: int, n: int, rng: np.random.Generator) -> ExtendedSample:
    """``n`` points of the sphere of ``R^{r+1}`` over ``n_base`` points ``zhat``: half on the ``xi``
    faces (``e`` uniform, log-uniform, and exactly 0 and 1), half on the ``z`` faces (``xi`` uniform,
    near 0 and near +-1)."""
    index = rng.integers(0, n_base, size=n)
    on_xi = rng.random(n) < 0.5
    e = np.ones(n)
    k = int(on_xi.sum())
    e_xi = np.where(rng.random(k) < 0.5, rng.uniform(0, 1, size=k), 10.0 ** rng.uniform(-6, 0, size=k))
    e_xi[rng.random(k) < 0.02] = 0.0
    e[on_xi] = e_xi
    xi = rng.uniform(-1, 1, size=n)
    xi[on_xi] = rng.choice([-1.0, 1.0], size=k)
    off = ~on_xi
    m = int(off.sum())
    xi_z = xi[off]
    special = rng.random(m)
    xi_z[special < 0.15] = _signed_log_uniform(rng, int((special < 0.15).sum()), -9, 0)
    near_one = special > 0.9
    xi_z[near_one] = np.sign(xi_z[near_one]) * (1 - 10.0 ** rng.uniform(-9, -1, size=int(near_one.sum())))
    xi[off] = xi_z
    return ExtendedSample(index=index, e=e, xi=xi)
