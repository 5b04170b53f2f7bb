"""Candidate search for plate-plate contact: a uniform grid over padded bounding boxes of the
master's elements (7 surface samples per element: vertices, edge midpoints, centroid), rebuilt at
every evaluation, so search and projection cost O(E + P) instead of O(E P)
(benchmarks/bench_plate_contact.py)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

# Seven surface samples per element for the bounding boxes: vertices, edge midpoints, centroid.
SAMPLES = np.array(
    [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [1 / 3, 1 / 3, 1 / 3]], dtype=float
)


class SearchGrid(NamedTuple):
    """Element boxes (E, 6) = (lo, hi) and the uniform grid over them: origin lo (3,) [m], cell
    size [m], dims (3,), and per cell the elements whose box overlaps it, CSR-like (start
    (n_cells + 1,), items)."""

    boxes: np.ndarray
    lo: np.ndarray
    cell: float
    dims: np.ndarray
    start: np.ndarray
    items: np.ndarray


@njit(cache=True)
def element_boxes(em, N7, pad, boxes):
    """Axis-aligned boxes (E, 6) = (lo, hi) over 7 surface samples of each element, padded."""
    E = em.shape[0]
    for e in range(E):
        for c in range(3):
            boxes[e, c] = np.inf
            boxes[e, 3 + c] = -np.inf
        for s in range(N7.shape[1]):
            for c in range(3):
                p = 0.0
                for a in range(9):
                    p += N7[e, s, a] * em[e, a, c]
                if p < boxes[e, c]:
                    boxes[e, c] = p
                if p > boxes[e, 3 + c]:
                    boxes[e, 3 + c] = p
        for c in range(3):
            boxes[e, c] -= pad
            boxes[e, 3 + c] += pad



@njit(cache=True)
def build_grid(boxes):
    """The SearchGrid over the boxes (E, 6).

    Cell size: the mean largest box extent (each box then overlaps a few cells), enlarged if the
    grid would hold more than 8 cells per element."""
    E = boxes.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for c in range(3):
        lo[c] = np.inf
        hi[c] = -np.inf
    mean_extent = 0.0
    for e in range(E):
        ext = 0.0
        for c in range(3):
            lo[c] = min(lo[c], boxes[e, c])
            hi[c] = max(hi[c], boxes[e, 3 + c])
            ext = max(ext, boxes[e, 3 + c] - boxes[e, c])
        mean_extent += ext / E
    cell = max(mean_extent, 1e-12)
    dims = np.ones(3, dtype=np.int64)
    for _ in range(100):
        total = 1
        for c in range(3):
            dims[c] = max(1, int(np.ceil((hi[c] - lo[c]) / cell)))
            total *= dims[c]
        if total <= 8 * E + 8:
            break
        cell *= 1.5
    n_cells = dims[0] * dims[1] * dims[2]
    count = np.zeros(n_cells + 1, dtype=np.int64)
    i0 = np.empty(3, dtype=np.int64)
    i1 = np.empty(3, dtype=np.int64)
    for sweep in range(2):
        if sweep == 1:
            for k in range(n_cells):
                count[k + 1] += count[k]
            items = np.empty(count[n_cells], dtype=np.int64)
            fill = count[:n_cells].copy()
        for e in range(E):
            for c in range(3):
                i0[c] = min(dims[c] - 1, max(0, int((boxes[e, c] - lo[c]) / cell)))
                i1[c] = min(dims[c] - 1, max(0, int((boxes[e, 3 + c] - lo[c]) / cell)))
            for a in range(i0[0], i1[0] + 1):
                for b in range(i0[1], i1[1] + 1):
                    for k in range(i0[2], i1[2] + 1):
                        idx = a + dims[0] * (b + dims[1] * k)
                        if sweep == 0:
                            count[idx + 1] += 1
                        else:
                            items[fill[idx]] = e
                            fill[idx] += 1
    return SearchGrid(boxes, lo, cell, dims, count, items)



@njit(cache=True)
def candidates(xs, grid, out):
    """Master elements whose padded box contains xs, written to out; returns their number."""
    boxes, lo, cell, dims, start, items = grid
    idx = 0
    stride = 1
    for c in range(3):
        f = (xs[c] - lo[c]) / cell
        if not (f >= 0.0 and f < dims[c] + 1e-9):
            return 0
        i = min(dims[c] - 1, int(f))
        idx += i * stride
        stride *= dims[c]
    n = 0
    for k in range(start[idx], start[idx + 1]):
        e = items[k]
        inside = True
        for c in range(3):
            if xs[c] < boxes[e, c] or xs[c] > boxes[e, 3 + c]:
                inside = False
                break
        if inside:
            out[n] = e
            n += 1
    return n

