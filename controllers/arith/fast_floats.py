"""The simulator's float namespace: numpy, bit for bit, without the reference namespace's per-call costs."""

from __future__ import annotations

import numpy as np

from controllers.arith.floats import NumpyNamespace

__all__ = ["SimulationNamespace", "simulation_namespace"]


class SimulationNamespace(NumpyNamespace):
    """:class:`~controllers.arith.floats.NumpyNamespace` for the inner loop of the simulator.

    Bit-identical results (the same numpy calls on the same float exponents),
    without the per-call ``Fraction`` construction and ``errstate`` context of
    the reference namespace, which on a small batch cost more than the
    arithmetic. The caller owns the floating-point error state (:func:`integrate`
    ignores all errors and checks the state for divergence instead).
    """

    @staticmethod
    def pow_abs(x, a):
        e = float(a)
        ax = np.abs(x)
        if e == 0:
            return np.ones_like(ax)
        return ax ** (int(e) if e > 0 and e.is_integer() else e)

    @classmethod
    def sig(cls, x, a):
        return cls.pow_abs(x, a) * np.sign(x)


simulation_namespace = SimulationNamespace()
