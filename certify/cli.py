"""The ``certify`` command line."""

from __future__ import annotations

import argparse
import sys

from . import __version__

EXIT_OK, EXIT_ERROR, EXIT_REFUTED = 0, 1, 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="certify",
        description="Prove or refute finite-time stability of a HOST controller on a perturbed chain of integrators.",
        epilog="Exit codes: 0 every requested claim certified, 2 one refuted or not certified, 1 bad input or internal error.",
    )
    parser.add_argument("--version", action="version", version=f"hostcert {__version__}")
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    parser.parse_args(argv)
    parser.print_help()
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
