"""Plants ``z' = J_r z + (gamma u + phi) e_r`` (``perturbed_int``): bounds and scenarios."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .arith.powers import up_float
from .validation import InvalidParameterError, check_nonnegative, check_positive

__all__ = ["PlantBounds", "Scenario", "Waves", "Example", "PAPER_PLANT", "PAPER_EXAMPLE", "paper_scenario"]


@dataclass(frozen=True)
class PlantBounds:
    """``0 < gamma_m <= gamma <= gamma_M``, ``|gamma'| <= gammabar``, ``|phi'| <= phibar``, ``|phi| <= phi_M``
    (``bound-varphi``; ``phi_M`` only for Proposition 1, ``None`` when unknown)."""

    gamma_m: float
    gamma_M: float
    gammabar: float = 0.0
    phibar: float = 0.0
    phi_M: float | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "gamma_m", check_positive("gamma_m", self.gamma_m))
        set_(self, "gamma_M", check_positive("gamma_M", self.gamma_M))
        if self.gamma_m > self.gamma_M:
            raise InvalidParameterError(f"`gamma_m` must not exceed `gamma_M`, got {self.gamma_m} > {self.gamma_M}.")
        set_(self, "gammabar", check_nonnegative("gammabar", self.gammabar))
        set_(self, "phibar", check_nonnegative("phibar", self.phibar))
        if self.phi_M is not None:
            set_(self, "phi_M", check_nonnegative("phi_M", self.phi_M))

    @property
    def gamma_d(self) -> float:
        """``(gamma_M + gamma_m)/2`` (Theorem 3), to nearest: the sampled stage's and the simulations'; a certified
        number computes it in exact rationals (:mod:`certify.theorems.rounding`)."""
        return (self.gamma_M + self.gamma_m) / 2

    @property
    def delta_gamma(self) -> float:
        """``1 - gamma_m/gamma_M``, to nearest (reported only)."""
        return 1 - self.gamma_m / self.gamma_M

    @property
    def rho(self) -> float:
        """``(gamma_M - gamma_m)/(gamma_M + gamma_m) = delta_gamma/(2 - delta_gamma)``, in exact rationals from the
        float bounds and rounded up (a larger ``rho`` only weakens what is proved: ``1/6`` for the paper's plant is
        the float just above it, docs/theory.md §6.10)."""
        gm, gM = Fraction(self.gamma_m), Fraction(self.gamma_M)
        return up_float((gM - gm) / (gM + gm))


@dataclass(frozen=True)
class Waves:
    """Sinusoidal perturbations ``gamma(t) = gamma_centre + gamma_amplitude sin(gamma_frequency t + gamma_phase)``
    and ``phi(t) = phi_amplitude sin(phi_frequency t + phi_phase)``, in closed form for a compiled simulator; a
    phase may be an array ``(N,)``, one per trajectory of a batch."""

    gamma_centre: float
    gamma_amplitude: float
    gamma_frequency: float
    gamma_phase: object
    phi_amplitude: float
    phi_frequency: float
    phi_phase: object

    def gamma(self, t):
        return self.gamma_centre + self.gamma_amplitude * np.sin(
            self.gamma_frequency * np.asarray(t) + self.gamma_phase
        )

    def phi(self, t):
        return self.phi_amplitude * np.sin(self.phi_frequency * np.asarray(t) + self.phi_phase)


@dataclass(frozen=True)
class Scenario:
    """Perturbations as functions of time (vectorised over ``t``), with their bounds; ``waves``, when they are
    sinusoids, the same in closed form (:class:`Waves`)."""

    name: str
    phi: Callable[[np.ndarray], np.ndarray]
    gamma: Callable[[np.ndarray], np.ndarray]
    bounds: PlantBounds
    waves: Waves | None = None

    @classmethod
    def of_waves(cls, name: str, waves: Waves, bounds: PlantBounds) -> Scenario:
        """The scenario whose ``phi`` and ``gamma`` are those of ``waves``."""
        return cls(name=name, phi=waves.phi, gamma=waves.gamma, bounds=bounds, waves=waves)


PAPER_PLANT = PlantBounds(gamma_m=2.5, gamma_M=3.5, gammabar=0.25, phibar=1.0, phi_M=1.0)


@dataclass(frozen=True)
class Example:
    """A tuning of the chain of order ``order`` (gains ``l``, ``kP``, ``kI``), an initial state and a plant."""

    order: int
    gains: tuple[float, ...]
    kP: float
    kI: float
    z0: tuple[float, ...]
    plant: PlantBounds


# The paper's simulations (Section III): r = 4, l = (1, 1, 4, 8), kP = kI = 1, z(0) = (-5, 2, 4, 4).
PAPER_EXAMPLE = Example(
    order=4, gains=(1.0, 1.0, 4.0, 8.0), kP=1.0, kI=1.0, z0=(-5.0, 2.0, 4.0, 4.0), plant=PAPER_PLANT
)


def paper_scenario() -> Scenario:
    """The paper's simulations (section ``Simulations``): ``phi = sin t``, ``gamma = 3 + sin(t/2)/2``."""
    waves = Waves(
        gamma_centre=3.0, gamma_amplitude=0.5, gamma_frequency=0.5, gamma_phase=0.0,
        phi_amplitude=1.0, phi_frequency=1.0, phi_phase=0.0,
    )  # fmt: skip
    return Scenario.of_waves("paper", waves, PAPER_PLANT)
