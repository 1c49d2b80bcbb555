"""The domain of every numeric command-line option, and the argparse types that enforce it.

Each value is checked where the line (or a ``--config`` file) is parsed, so a bad one is
reported in one line naming its option before any computation starts; the library's own
checks, which name its Python parameters (``gamma_m``, ``gains[0]``), stay behind them.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable
from dataclasses import dataclass

from certify.core.dask_engine import check_address
from certify.rigorous.stage import CLAIMABLE, NONNEGATIVE_CLAIMS

__all__ = [
    "Domain",
    "REAL",
    "POSITIVE",
    "NONNEGATIVE",
    "OPEN_UNIT",
    "PROPORTIONAL_GAIN",
    "ORDER",
    "SAMPLES",
    "COUNT",
    "NONNEGATIVE_COUNT",
    "POPULATION",
    "ABOVE_ONE",
    "SEARCH_SEED",
    "SEED",
    "BATCH",
    "number",
    "number_list",
    "claim",
    "dask_address",
    "join_negative_values",
]


def _g(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Domain:
    """Finite reals (or integers) between ``low`` and ``high`` (``None``: unbounded), each end open or closed."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def __str__(self) -> str:
        kind = "an integer" if self.integer else "a number"
        g = (lambda v: str(int(v))) if self.integer else _g  # 4294967295, not 4.29497e+09
        if self.low is not None and self.high is not None:
            left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
            return f"{kind} in {left}{g(self.low)}, {g(self.high)}{right}"
        if self.low is not None:
            return f"{kind} {'>' if self.low_open else '>='} {g(self.low)}"
        if self.high is not None:
            return f"{kind} {'<' if self.high_open else '<='} {g(self.high)}"
        return kind if self.integer else "a finite number"

    def contains(self, x: float) -> bool:
        if not math.isfinite(x) or (self.integer and x != int(x)):
            return False
        above = self.low is None or (x > self.low if self.low_open else x >= self.low)
        below = self.high is None or (x < self.high if self.high_open else x <= self.high)
        return above and below

    def parse(self, text: str) -> float | int | None:
        """The value ``text`` spells, or ``None`` when it is no number of this domain.
        Integers may be written as integral floats (``2e5``)."""
        try:
            x = float(text)
        except (TypeError, ValueError):
            return None
        if not self.contains(x):
            return None
        return int(text) if self.integer and re.fullmatch(r"\s*[+-]?\d+\s*", text) else (int(x) if self.integer else x)


REAL = Domain()
POSITIVE = Domain(0.0, low_open=True)
NONNEGATIVE = Domain(0.0)
OPEN_UNIT = Domain(0.0, 1.0, low_open=True, high_open=True)
PROPORTIONAL_GAIN = Domain(1.0)  # kP >= 1 (ST-feedback, equation (1))
ORDER = Domain(1, integer=True)
SAMPLES = Domain(100, integer=True)
COUNT = Domain(1, integer=True)
NONNEGATIVE_COUNT = Domain(0, integer=True)
POPULATION = Domain(2, integer=True)
ABOVE_ONE = Domain(1, low_open=True)
SEED = Domain(0, integer=True)
SEARCH_SEED = Domain(0, 2**32 - 1, integer=True)  # the tuning search seeds a numpy RandomState
BATCH = Domain(0, integer=True)


def number(option: str, domain: Domain) -> Callable[[str], float | int]:
    """The argparse type of ``option``: a value of ``domain``, else an error naming ``option``."""

    def parse(text: str):
        value = domain.parse(text)
        if value is None:
            raise argparse.ArgumentTypeError(f"`{option}` must be {domain}, got {text!r}")
        return value

    parse.domain = domain  # what `--help` prints and the tests draw from
    return parse


def number_list(option: str, symbol: str, domain: Domain) -> Callable[[str], list[float]]:
    """The argparse type of ``option``: comma-separated ``symbol_1,...,symbol_n``, each in ``domain``."""

    def parse(text: str) -> list[float]:
        entries = text.split(",")
        if not text.strip():
            raise argparse.ArgumentTypeError(f"`{option}` takes comma-separated numbers {symbol}_1,..., got {text!r}")
        values = []
        for i, entry in enumerate(entries, start=1):
            value = domain.parse(entry)
            if value is None:
                raise argparse.ArgumentTypeError(f"`{symbol}_{i}` of `{option}` must be {domain}, got {entry!r}")
            values.append(float(value))
        return values

    parse.domain, parse.entries = domain, True  # the domain of each entry
    return parse


def claim(text: str) -> tuple[str, float]:
    """``--claim NAME=VALUE``: ``c``, ``A``, ``d``, ``phi_star`` > 0 and ``v1`` >= 0, where the theorems
    mean something (Theorem 1 needs ``c``, ``d`` > 0, Theorem 2 ``phi*`` > 0; ``v1`` bounds an absolute value)."""
    name, sep, value = text.partition("=")
    if not sep or name not in CLAIMABLE:
        names = ", ".join(CLAIMABLE)
        raise argparse.ArgumentTypeError(f"`--claim` takes NAME=VALUE with NAME in {names}, got {text!r}")
    domain = NONNEGATIVE if name in NONNEGATIVE_CLAIMS else POSITIVE
    x = domain.parse(value)
    if x is None:
        raise argparse.ArgumentTypeError(f"`--claim {name}` must be {domain}, got {value!r}")
    return name, x


def dask_address(text: str) -> str:
    """``--dask ADDRESS``: ``local``, ``local:N`` or ``tcp://HOST:PORT`` (:mod:`certify.core.dask_engine`)."""
    try:
        return check_address(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"`--dask` {exc}") from None


_NEGATIVE = re.compile(r"-(\d|\.\d|inf|nan)", re.IGNORECASE)


def join_negative_values(argv: list[str], options: set[str]) -> list[str]:
    """``--gains -1,2`` as ``--gains=-1,2``: argparse takes a negative-looking value for an option;
    only for ``options`` that take a value, and only for values that start like a negative number."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] == "--":
            return out + argv[i:]
        if argv[i] in options and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out
