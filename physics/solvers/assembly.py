"""Sparse assembly with a pattern computed once.

The pattern is built at scene construction from every block of coupled coordinates (each plate
element's 27 coordinates, each effect's coupling); afterwards Newton iterations only refill the
CSR value array in place through the precomputed positions (scatter_blocks, scatter_vectors).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit


@njit(cache=True)
def scatter_blocks(blocks, positions, data, weight=1.0):
    """data[positions[e, i, j]] += weight * blocks[e, i, j] for positions >= 0 (serial: scatter-adds
    race). weight 1.0 adds the blocks themselves (1.0 * x is x, bitwise)."""
    m, k, _ = blocks.shape
    for e in range(m):
        for i in range(k):
            for j in range(k):
                p = positions[e, i, j]
                if p >= 0:
                    data[p] += weight * blocks[e, i, j]


@njit(cache=True)
def scatter_vectors(vectors, indices, out):
    """out[indices[e, i]] += vectors[e, i] (indices >= 0)."""
    m, k = vectors.shape
    for e in range(m):
        for i in range(k):
            p = indices[e, i]
            if p >= 0:
                out[p] += vectors[e, i]


class SparsePattern:
    """CSR pattern over the unknowns (reduced coordinates) of a scene.

    Args:
        reduced_index: (n_global,) index of each global coordinate among the unknowns, -1 if it is
            prescribed (eliminated).
        blocks: arrays (m, k) of global coordinate indices; every pair in a row is coupled.
    Attributes:
        indptr, indices: the CSR structure (n_unknowns x n_unknowns).
        positions: list of (m, k, k) int64 arrays, one per block array: the CSR value position of
            each block entry, -1 where a row or column is prescribed.
        band_plan: the factorisation's banded layout of the structure, once it was needed.
    """

    def __init__(self, reduced_index: np.ndarray, blocks: list[np.ndarray]):
        self.n = int(reduced_index.max(initial=-1) + 1)
        n = self.n
        keys_all = []
        reduced_blocks = []
        for blk in blocks:
            rb = reduced_index[blk]  # (m, k)
            reduced_blocks.append(rb)
            rows = np.broadcast_to(rb[:, :, None], rb.shape + (rb.shape[1],))
            cols = np.broadcast_to(rb[:, None, :], rows.shape)
            ok = (rows >= 0) & (cols >= 0)
            keys_all.append((rows[ok].astype(np.int64) * n + cols[ok]))
        # The diagonal is always stored, so a coordinate nothing acts on shows up as a zero pivot.
        keys_all.append(np.arange(n, dtype=np.int64) * (n + 1))
        keys = np.unique(np.concatenate(keys_all))
        rows = keys // max(n, 1)
        self.indices = (keys % max(n, 1)).astype(np.int32)
        self.indptr = np.zeros(n + 1, dtype=np.int32)
        np.add.at(self.indptr, rows + 1, 1)
        np.cumsum(self.indptr, out=self.indptr)
        self.nnz = len(keys)
        self.positions = []
        for rb in reduced_blocks:
            rows = np.broadcast_to(rb[:, :, None], rb.shape + (rb.shape[1],))
            cols = np.broadcast_to(rb[:, None, :], rows.shape)
            ok = (rows >= 0) & (cols >= 0)
            pos = np.full(rows.shape, -1, dtype=np.int64)
            pos[ok] = np.searchsorted(keys, rows[ok].astype(np.int64) * n + cols[ok])
            self.positions.append(pos)
        self.diagonal_positions = np.searchsorted(keys, np.arange(n, dtype=np.int64) * (n + 1))
        self.band_plan = None  # the banded layout of this structure (factorization.pattern_band_plan), built at first use

    def new_data(self) -> np.ndarray:
        return np.zeros(self.nnz)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))

