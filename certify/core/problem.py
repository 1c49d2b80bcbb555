"""A tuning to check: the controller (with its Lyapunov function), the HOST gains and the plant bounds."""

from __future__ import annotations

from dataclasses import dataclass

import mpmath
import numpy as np

from controllers import components
from controllers.arith.floats import mpmath_namespace
from controllers.hong import ControllerTerms
from controllers.host import HostGains, HostTerms, host_terms
from controllers.plants import PlantBounds

__all__ = ["Problem"]


@dataclass(frozen=True)
class Problem:
    """The controller (Hong's, modified Hong's, or one with a synthesised ``V1``), ``kP, kI`` and the plant."""

    controller: object
    gains: HostGains
    plant: PlantBounds
    v_floor: float = 0.0  # a certified lower bound of V on the cube's faces, once proved (rigorous objectives' floor)
    h1_c: float = 0.0  # H1's certified c, once proved (the rigorous objectives' cap of V1dot)

    @property
    def r(self) -> int:
        return self.controller.r

    def terms_at(self, z: np.ndarray) -> ControllerTerms:
        """Controller terms at points ``z`` of shape ``(N, r)``; the printed modified Hong reading is singular
        (``inf``, NaN) on ``{w_{r-1} = 0}``, which the constants treat as data, so numpy is not asked to warn."""
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            return self.controller.terms(components(z))

    def host_at(self, x: np.ndarray) -> HostTerms:
        """Closed-loop pieces at points ``x = (z, xi)`` of shape ``(N, r+1)``."""
        t = self.terms_at(x[..., : self.r])
        return host_terms(t.chain, x[..., self.r], self.gains)

    def mp_terms(self, point) -> ControllerTerms:
        """Controller terms at one point in 50-digit arithmetic (the point's floats taken exactly)."""
        with mpmath.workdps(50):
            z = tuple(mpmath.mpf(float(c)) for c in point[: self.r])
            return self.controller.terms(z, mpmath_namespace)

    def mp_host(self, point) -> HostTerms:
        """Closed-loop pieces at one point ``(z, xi)`` in 50-digit arithmetic."""
        t = self.mp_terms(point)
        with mpmath.workdps(50):
            return host_terms(t.chain, mpmath.mpf(float(point[self.r])), self.gains, mpmath_namespace)
