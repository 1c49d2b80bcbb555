"""The options of ``certify check`` that choose its Lyapunov function ``V1``: Hong's, or one synthesised in a
family (docs/theory.md §1.3, §1.4), or one read back from a file."""

from __future__ import annotations

import argparse
from pathlib import Path

from certify.synthesis.options import REGULARISE, SynthesisOptions
from controllers.synthesised import FAMILIES

from .cli_arguments import COUNT, NONNEGATIVE_COUNT, POSITIVE
from .cli_options import number_option

__all__ = ["add_lyapunov", "add_synthesis_budget"]


def add_lyapunov(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("Lyapunov function V1 (Theorem 1 needs one with H1-H3)")
    g.add_argument(
        "--lyapunov",
        choices=["hong", "synthesised"],
        default="hong",
        help="Hong's V1, or V synthesised by linear programming (default hong)",
    )
    g.add_argument(
        "--family",
        choices=list(FAMILIES),
        default=None,
        help="the family of a synthesised V (docs/theory.md §1.3, §1.4; default: each in turn, "
        f"{', '.join(FAMILIES)}, until one's H1 is proved)",
    )
    add_synthesis_budget(g)
    g.add_argument(
        "--lyapunov-from",
        type=Path,
        metavar="FILE",
        help="with --lyapunov synthesised: check the V1 of FILE instead of synthesising one (a `check --json`, or "
        "a JSON object with `basis` and `theta`; each term checked homogeneous of Hong's degree and C^1)",
    )


def add_synthesis_budget(g) -> None:
    """The cutting-plane loop's rounds, validation and coefficient bound, and the counterexample-guided rounds
    (docs/theory.md §1.3), for ``check`` and ``tune``."""
    number_option(
        g,
        "--synthesis-rounds",
        COUNT,
        default=None,
        text="cutting-plane rounds of a synthesis before its last V goes on as a candidate",
        shown=f"default {SynthesisOptions.rounds}",
        metavar="N",
    )
    number_option(
        g,
        "--guided-rounds",
        NONNEGATIVE_COUNT,
        default=None,
        text="re-syntheses with the rigorous stage's failed or closest points as cuts (0: none)",
        shown=f"default {SynthesisOptions.guided_rounds}",
        metavar="N",
    )
    number_option(
        g,
        "--synthesis-fresh",
        COUNT,
        default=1_000_000,
        text="fresh samples that must show no violation of a synthesised V",
        metavar="N",
    )
    number_option(g, "--synthesis-bound", POSITIVE, default=1e3, text="bound on |theta_k|")
    g.add_argument(
        "--regularise",
        choices=REGULARISE,
        default=None,
        help="the V kept at 0.75 of the best decay rate: least |theta|_1 (sparse) or the widest least value per "
        "unit of 1 + |theta|_1 (margin, a better-conditioned V; docs/theory.md §1.3); "
        f"default {SynthesisOptions.regularise}",
    )
