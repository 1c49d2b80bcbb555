"""An admissible tuning for a given plant: the strongest theorem that can hold, with usable gains
(:func:`admissible_tuning`); the level-by-level start of its search (:mod:`.levels`)."""

from .admissible import Tuning, TuningOptions, admissible_tuning
from .levels import level_gains, truncated_margin, truncated_ratio
from .record import TuningRecord, tuning_record, tuning_to_dict

__all__ = [
    "Tuning",
    "TuningOptions",
    "admissible_tuning",
    "level_gains",
    "truncated_margin",
    "truncated_ratio",
    "TuningRecord",
    "tuning_record",
    "tuning_to_dict",
]
