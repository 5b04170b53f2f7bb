"""One BLAS thread and one numba thread for the physics of an env, unless the user chose otherwise.

The physics factorises small banded matrices (a few hundred unknowns) and loops over tens to
hundreds of elements: there, extra threads mostly wait for each other. Measured on the 2-core
machine (docs/performance.md, "Threads of an env process"): the fast env made 3 env steps per
second with the libraries' default threads (two OpenBLAS threads and two numba/OpenMP threads
competing for two cores), 18 with one numba thread, and 29 with one thread each.

The CLI and the vector-env workers set NUMBA_NUM_THREADS / OPENBLAS_NUM_THREADS before numpy is
imported; an env made in a user's own process (``gymnasium.make("fufgym/FinCrawl-v0")``) comes
after numpy, so `limit_physics_threads` caps the running libraries instead (threadpoolctl for
BLAS, numba.set_num_threads). It respects a choice: a variable the user set is left alone.
"""

from __future__ import annotations

import os

_BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_done = False


def limit_physics_threads() -> None:
    """Cap BLAS at one thread (unless a BLAS thread variable is set) and numba at one thread
    (unless NUMBA_NUM_THREADS is set), once per process."""
    global _done
    if _done:
        return
    _done = True
    if not any(os.environ.get(var) for var in _BLAS_VARS):
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")
    if not os.environ.get("NUMBA_NUM_THREADS"):
        import numba

        numba.set_num_threads(1)
