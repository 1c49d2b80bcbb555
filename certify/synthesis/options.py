"""The sizes and bounds of a synthesis (:class:`SynthesisOptions`), checked on construction."""

from dataclasses import dataclass

from controllers.synthesised import family
from controllers.validation import InvalidParameterError, check_positive

__all__ = ["REGULARISE", "SynthesisOptions"]

REGULARISE = ("sparse", "margin")  # the last LP's objectives (certify.synthesis.lp.REGULARISERS)


@dataclass(frozen=True)
class SynthesisOptions:
    """Sizes and bounds of the cutting-plane loop (default: 10^6 fresh samples must show no violation).
    ``solver``: a cvxpy solver name; ``SCIPY`` is HiGHS inside SciPy, with its output off. ``progress``:
    one line per cutting-plane round on stderr (a bar on a terminal). ``family``: the family searched."""

    samples: int = 20_000  # initial points on the sphere of R^r
    positivity_samples: int = 5_000  # initial points on the sphere of R^{r-1}
    batch: int = 100_000  # fresh points per round
    fresh: int = 1_000_000  # fresh points that must show no violation
    cuts: int = 2_000  # worst violations added per round
    refine: int = 6  # worst fresh points refined locally once a fresh set shows no violation
    rounds: int = 25
    bound: float = 1e3  # |theta_k| <= bound
    eps: float = 1e-3  # F >= eps on the sphere of R^{r-1}
    eta_max: float = 1.0
    keep: float = 0.75  # the decay rate kept when theta is made small: keep * the largest rate
    regularise: str = "sparse"  # at that rate: least |theta|_1 ("sparse") or widest margin per |theta|_1 ("margin")
    seed: int = 0
    guided_rounds: int = 3  # re-syntheses with the rigorous stage's findings as cuts (certify.synthesis.guided)
    solver: str = "SCIPY"
    progress: bool = False
    family: str = "energies"  # the family of controllers.synthesised.FAMILIES (docs/theory.md §1.3, §1.4)

    def __post_init__(self):
        for name in (
            "samples",
            "positivity_samples",
            "batch",
            "fresh",
            "cuts",
            "rounds",
            "refine",
            "seed",
            "guided_rounds",
        ):
            value, low = getattr(self, name), 0 if name in ("seed", "guided_rounds") else 1
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InvalidParameterError(f"`{name}` must be an integer >= {low}, got {value!r}.")
        if not 0 < self.keep <= 1:
            raise InvalidParameterError(f"`keep` must lie in (0, 1], got {self.keep!r}.")
        for name in ("bound", "eps", "eta_max"):
            check_positive(name, getattr(self, name))
        if self.regularise not in REGULARISE:
            choices = ", ".join(REGULARISE)
            raise InvalidParameterError(f"`regularise` must be one of {choices}, got {self.regularise!r}.")
        family(self.family)  # a clear error for an unknown name
