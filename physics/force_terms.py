"""Compiled force terms: how bodies and effects give their forces and tangents to compiled code.

A force term is a NamedTuple of one class, registered with the kernel that evaluates it
(`term_kernel`); bodies and effects build their own terms (Plate.force_term,
Effect.compiled_term), so compiled code never needs to know their types. `scene_pass` evaluates a
tuple of terms in order, the scene's order of the sums:

    residual = sum over body terms of Q_int  -  sum over effect terms of f     (n_global,)
    combined = c M + sum over terms of (a K + b D)                              (pattern.nnz,)

Scene.evaluate calls it through a CompiledCall, the Newton core (physics/integrators/newton.py)
from inside its own compiled loop. Every term kernel has the signature

    kernel(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined) -> status

q, v (n_global,) coordinates and velocities (velocities False: v is zero and not to be read,
statics); t [s]; tangent: also scatter a K + b D into combined (CSR values); a body term adds its
internal force to residual, an effect term its applied force to applied. status 0: evaluated;
anything else: failed (the term's owner explains it, e.g. Plate.check_kernel_outputs), and the
pass stops there.

A term's kernel is found at compile time from the term's class (`evaluate_term` is overloaded on
it), so one compiled pass exists per tuple of term classes, cached like any numba function.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import literal_unroll, njit
from numba.extending import overload

from physics.solvers.assembly import scatter_blocks

_KERNELS: dict = {}


def term_kernel(term_class):
    """Register the compiled kernel (an njit function) that evaluates terms of `term_class`."""

    def register(kernel):
        _KERNELS[term_class] = kernel
        return kernel

    return register


def evaluate_term(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined):
    """The registered kernel of term's class (compiled code only; see the module docstring)."""
    raise TypeError("evaluate_term is called from compiled code only")


@overload(evaluate_term)
def _evaluate_term(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined):
    kernel = _KERNELS.get(getattr(term, "instance_class", None))
    if kernel is None:
        return None

    def impl(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined):
        return kernel(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined)

    return impl


@njit(cache=True)
def scene_pass(terms, q, v, t, load_factor, velocities, tangent, a, b, c, mass_data, residual, applied, combined):
    """The terms' forces (and weighted tangent) at (q, v, t) in their order (module docstring).

    residual, applied (n_global,) and combined (pattern.nnz,) are overwritten (combined only with
    tangent: c mass_data, then each term's a K + b D). Returns -1, or the index of the term that
    failed (residual and combined are then incomplete).
    """
    residual[:] = 0.0
    applied[:] = 0.0
    if tangent:
        if c != 0.0:
            for k in range(combined.size):
                combined[k] = c * mass_data[k]
        else:
            combined[:] = 0.0
    index = 0
    for term in literal_unroll(terms):
        if evaluate_term(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined) != 0:
            return index
        index += 1
    for i in range(residual.size):
        residual[i] -= applied[i]
    return -1


class ConstantForce(NamedTuple):
    """A force constant in q, v and t, scaled by the static load factor: applied[index[i]] +=
    load_factor * values[i], in order (loads, gravity). index (k,) global coordinates, values (k,)
    [N, N m]."""

    index: np.ndarray
    values: np.ndarray


@term_kernel(ConstantForce)
@njit(cache=True)
def constant_force(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined):
    index, values = term.index, term.values
    for i in range(index.size):
        applied[index[i]] += load_factor * values[i]
    return 0


class BlockTangent(NamedTuple):
    """Where a term's tangent blocks go: positions (m, k, k) in the pattern's values (-1: a
    prescribed row or column), K and D (m, k, k) the blocks' buffers, damped: D is scattered."""

    positions: np.ndarray
    K: np.ndarray
    D: np.ndarray
    damped: bool


@njit(cache=True)
def scatter_tangent(blocks, a, b, velocities, combined):
    """combined += a K (+ b D if damped and velocities) at the blocks' positions (a BlockTangent)."""
    scatter_blocks(blocks.K, blocks.positions, combined, a)
    if blocks.damped and velocities:
        scatter_blocks(blocks.D, blocks.positions, combined, b)
