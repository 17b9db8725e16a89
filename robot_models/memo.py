"""Bounded memories: the last few results of a deterministic computation, by key.

A model that is asked again for what it has just computed (a finger's kinematics at the
joints its IK reached, a workspace field at the fingertip just scored) answers from memory,
with the same numbers; the oldest entry is forgotten once ``size`` are held.
"""

from __future__ import annotations

from typing import TypeVar

K = TypeVar("K")
V = TypeVar("V")


def remember(memo: dict[K, V], key: K, value: V, size: int) -> V:
    """Store ``value`` under ``key`` in ``memo`` (insertion-ordered), forgetting the oldest
    entry when ``size`` are already held; returns ``value``."""
    if len(memo) >= size:
        del memo[next(iter(memo))]
    memo[key] = value
    return value


__all__ = ["remember"]
