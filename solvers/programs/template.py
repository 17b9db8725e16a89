"""Sparse matrices with a fixed pattern, filled block by block and re-filled in place.

A subproblem declares its dense blocks once (structural zeros included, as Clarabel's and
OSQP's in-place updates need an unchanged pattern); each solve writes new values into the
blocks and reads the CSC data vector through a permutation computed once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from robot_models.arrays import Array

Block = tuple[int, int, tuple[int, int]]
BlockSlice = tuple[slice, tuple[int, int], NDArray[np.bool_] | None]


@dataclass(frozen=True)
class Pattern:
    """A template's fixed sparsity pattern: where each block's values lie in the value
    vector, the permutation into CSC order, and the zero CSC matrix of that pattern."""

    slices: tuple[BlockSlice, ...]
    perm: NDArray[np.int64]
    size: int
    csc: sp.csc_matrix


@lru_cache(maxsize=512)
def pattern(shape: tuple[int, int], blocks: tuple[Block, ...], upper: bool) -> Pattern:
    """The pattern of ``blocks`` in a ``shape`` matrix (only the upper triangle of each
    block with ``upper``), computed once per structure: every plan builds the same
    subproblems, and its programs share these read-only arrays (each keeps its own values
    and its own solver)."""
    rows_of: list[NDArray[np.int64]] = []
    cols_of: list[NDArray[np.int64]] = []
    slices: list[BlockSlice] = []
    size = 0
    for row, col, bshape in blocks:
        r, c = np.meshgrid(
            np.arange(row, row + bshape[0]), np.arange(col, col + bshape[1]), indexing="ij"
        )
        keep = None
        if upper:  # P: only the upper triangle is stored
            keep = (r <= c).ravel()
            keep.flags.writeable = False
            r, c = r.ravel()[keep], c.ravel()[keep]
        rows_of.append(np.asarray(r).ravel())
        cols_of.append(np.asarray(c).ravel())
        n = rows_of[-1].size
        slices.append((slice(size, size + n), bshape, keep))
        size += n
    rows = np.concatenate(rows_of) if rows_of else np.zeros(0, np.int64)
    cols = np.concatenate(cols_of) if cols_of else np.zeros(0, np.int64)
    if rows.size and (rows.max() >= shape[0] or cols.max() >= shape[1]):
        raise ValueError("a block lies outside the matrix")
    order = np.lexsort((rows, cols))  # CSC order: by column, then row
    if rows.size and np.any((np.diff(cols[order]) == 0) & (np.diff(rows[order]) == 0)):
        raise ValueError("blocks overlap")
    order.flags.writeable = False
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.add.at(indptr, cols + 1, 1)
    csc = sp.csc_matrix((np.zeros(size), rows[order], np.cumsum(indptr)), shape=shape)
    return Pattern(tuple(slices), order, size, csc)


class SparseTemplate:
    """An (m, n) matrix assembled from non-overlapping dense blocks, declared once.

    ``blocks`` are (row, col, shape); a block's id is its index there. The pattern is fixed
    at construction; ``set`` writes a block's values, ``data``/``matrix`` read them back.
    """

    def __init__(
        self,
        shape: tuple[int, int],
        blocks: list[Block],
        upper_triangular: bool = False,
    ) -> None:
        self.shape = shape
        self.upper = upper_triangular
        pat = pattern(
            (int(shape[0]), int(shape[1])),
            tuple((int(r), int(c), (int(b[0]), int(b[1]))) for r, c, b in blocks),
            bool(upper_triangular),
        )
        self._slices = pat.slices
        self._perm: NDArray[np.int64] = pat.perm
        self._values = np.zeros(pat.size)
        self._csc = pat.csc

    def set(self, block_id: int, values: ArrayLike) -> None:
        """Write a block's dense values (shape as declared)."""
        s, shape, keep = self._slices[block_id]
        v = np.asarray(values, dtype=float).reshape(shape).ravel()
        self._values[s] = v if keep is None else v[keep]

    def positions(self, block_ids: list[int]) -> NDArray[np.int64]:
        """Where the blocks' values lie in the value vector, block after block (each row-major,
        untriangular blocks only): ``set_many`` writes them all in one scatter."""
        out = []
        for b in block_ids:
            s, _, keep = self._slices[b]
            if keep is not None:
                raise ValueError("positions of a triangular block")
            out.append(np.arange(s.start, s.stop))
        return np.concatenate(out) if out else np.zeros(0, np.int64)

    def set_many(self, positions: NDArray[np.int64], values: Array) -> None:
        """Write many blocks' values at once, at ``positions`` from ``positions``."""
        self._values[positions] = values

    def get(self, block_id: int) -> Array:
        """A block's current dense values (zeros outside a triangular block's kept part)."""
        s, shape, keep = self._slices[block_id]
        if keep is None:
            return np.asarray(self._values[s].reshape(shape))
        out = np.zeros(shape[0] * shape[1])
        out[keep] = self._values[s]
        return out.reshape(shape)

    def data(self) -> Array:
        """The CSC data vector (a new array) in the template's fixed pattern."""
        return np.asarray(self._values[self._perm])

    def matrix(self) -> sp.csc_matrix:
        """A CSC matrix with the current values (pattern shared, data copied)."""
        M = self._csc.copy()
        M.data = self.data()
        return M


class BlockProgram:
    """What a program with fixed-pattern A and P shares: blocks are declared, the templates
    built once (``_build_templates``), then block values written on every solve.

    Until then A and P are empty templates (no blocks), never None.
    """

    def __init__(self, n_vars: int) -> None:
        self.n = n_vars
        self.m = 0
        self._A_blocks: list[Block] = []
        self._P_blocks: list[Block] = []
        self.A = SparseTemplate((0, n_vars), [])
        self.P = SparseTemplate((n_vars, n_vars), [], True)

    def a_block(self, row: int, col: int, shape: tuple[int, int]) -> int:
        """Declare a dense block of A at (row, col); returns its id."""
        self._A_blocks.append((row, col, shape))
        return len(self._A_blocks) - 1

    def p_block(self, row: int, col: int, shape: tuple[int, int]) -> int:
        """Declare a dense block of P (its upper triangle is kept); returns its id."""
        self._P_blocks.append((row, col, shape))
        return len(self._P_blocks) - 1

    def _build_templates(self) -> None:
        self.A = SparseTemplate((self.m, self.n), self._A_blocks)
        self.P = SparseTemplate((self.n, self.n), self._P_blocks, True)

    def set_a(self, block: int, values: ArrayLike) -> None:
        self.A.set(block, values)

    def set_p(self, block: int, values: ArrayLike) -> None:
        self.P.set(block, values)
