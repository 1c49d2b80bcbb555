"""Sampling, constants, convex programs, interval arithmetic, branch-and-bound,
simulation, tuning search and the ``certify`` command line."""

__version__ = "0.1.0"
