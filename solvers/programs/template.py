"""Sparse matrices with a fixed pattern, filled block by block and re-filled in place.

A subproblem declares its dense blocks once (structural zeros included, as Clarabel's and
OSQP's in-place updates need an unchanged pattern); each solve writes new values into the
blocks and reads the CSC data vector through a permutation computed once.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from robot_models.arrays import Array


class SparseTemplate:
    """An (m, n) matrix assembled from non-overlapping dense blocks."""

    def __init__(self, shape: tuple[int, int], upper_triangular: bool = False) -> None:
        self.shape = shape
        self.upper = upper_triangular
        self._rows: list[NDArray[np.int64]] = []
        self._cols: list[NDArray[np.int64]] = []
        self._slices: list[tuple[slice, tuple[int, int], NDArray[np.bool_] | None]] = []
        self._size = 0
        self._values = np.zeros(0)
        self._perm: NDArray[np.int64] | None = None
        self._csc: sp.csc_matrix | None = None

    @classmethod
    def from_blocks(
        cls,
        shape: tuple[int, int],
        blocks: list[tuple[int, int, tuple[int, int]]],
        upper_triangular: bool = False,
    ) -> SparseTemplate:
        """A finalized template of the blocks (row, col, shape), in that order of ids."""
        t = cls(shape, upper_triangular)
        for r, c, sh in blocks:
            t.block(r, c, sh)
        t.finalize()
        return t

    def block(self, row: int, col: int, shape: tuple[int, int]) -> int:
        """Declare a dense block at (row, col); returns its id."""
        if self._perm is not None:
            raise RuntimeError("the template is finalized")
        r, c = np.meshgrid(
            np.arange(row, row + shape[0]), np.arange(col, col + shape[1]), indexing="ij"
        )
        keep = None
        if self.upper:  # P: only the upper triangle is stored
            keep = (r <= c).ravel()
            r, c = r.ravel()[keep], c.ravel()[keep]
        self._rows.append(np.asarray(r).ravel())
        self._cols.append(np.asarray(c).ravel())
        n = self._rows[-1].size
        self._slices.append((slice(self._size, self._size + n), shape, keep))
        self._size += n
        return len(self._slices) - 1

    def finalize(self) -> None:
        rows = np.concatenate(self._rows) if self._rows else np.zeros(0, np.int64)
        cols = np.concatenate(self._cols) if self._cols else np.zeros(0, np.int64)
        if rows.size and (rows.max() >= self.shape[0] or cols.max() >= self.shape[1]):
            raise ValueError("a block lies outside the matrix")
        order = np.lexsort((rows, cols))  # CSC order: by column, then row
        if rows.size and np.any((np.diff(cols[order]) == 0) & (np.diff(rows[order]) == 0)):
            raise ValueError("blocks overlap")
        self._perm = order
        self._values = np.zeros(self._size)
        indptr = np.zeros(self.shape[1] + 1, dtype=np.int64)
        np.add.at(indptr, cols + 1, 1)
        self._csc = sp.csc_matrix(
            (np.zeros(self._size), rows[order], np.cumsum(indptr)), shape=self.shape
        )

    def set(self, block_id: int, values: ArrayLike) -> None:
        """Write a block's dense values (shape as declared)."""
        s, shape, keep = self._slices[block_id]
        v = np.asarray(values, dtype=float).reshape(shape).ravel()
        self._values[s] = v if keep is None else v[keep]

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
        assert self._perm is not None, "finalize() first"
        return np.asarray(self._values[self._perm])

    def matrix(self) -> sp.csc_matrix:
        """A CSC matrix with the current values (pattern shared, data copied)."""
        assert self._csc is not None, "finalize() first"
        M = self._csc.copy()
        M.data = self.data()
        return M


class BlockProgram:
    """What a program with fixed-pattern A and P shares: blocks are declared, the templates
    built once (``_build_templates``), then block values written on every solve."""

    def __init__(self, n_vars: int) -> None:
        self.n = n_vars
        self.m = 0
        self._A_blocks: list[tuple[int, int, tuple[int, int]]] = []
        self._P_blocks: list[tuple[int, int, tuple[int, int]]] = []
        self.A: SparseTemplate | None = None
        self.P: SparseTemplate | None = None

    def a_block(self, row: int, col: int, shape: tuple[int, int]) -> int:
        """Declare a dense block of A at (row, col); returns its id."""
        self._A_blocks.append((row, col, shape))
        return len(self._A_blocks) - 1

    def p_block(self, row: int, col: int, shape: tuple[int, int]) -> int:
        """Declare a dense block of P (its upper triangle is kept); returns its id."""
        self._P_blocks.append((row, col, shape))
        return len(self._P_blocks) - 1

    def _build_templates(self) -> None:
        self.A = SparseTemplate.from_blocks((self.m, self.n), self._A_blocks)
        self.P = SparseTemplate.from_blocks((self.n, self.n), self._P_blocks, True)

    def set_a(self, block: int, values: ArrayLike) -> None:
        assert self.A is not None, "finalize() first"
        self.A.set(block, values)

    def set_p(self, block: int, values: ArrayLike) -> None:
        assert self.P is not None, "finalize() first"
        self.P.set(block, values)
