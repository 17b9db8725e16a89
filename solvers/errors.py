"""Typed errors of the solver layer. Solver failures are statuses, never these."""

from __future__ import annotations


class SolversError(Exception):
    """Base of the errors raised by ``solvers`` for bad input (never for solver outcomes)."""


class SubproblemError(SolversError):
    """A subproblem was given inconsistent or invalid data (shapes, signs, names)."""


class DegenerateTaskError(SubproblemError):
    """The task has no wrench to produce (all magnitudes and loads are zero)."""
