"""Test-session set-up: one BLAS thread and one numba thread, and type checks of bound compiled calls.

The physics factorises many small dense matrices and runs numba kernels over few elements;
multithreading makes them up to ~50-100x slower on a loaded 2-core machine (measured: 67 ms vs
1.3 ms for a 200x200 LU; 7 ms vs ~50 us for the coarse fin's force kernel). The variables must be
set before numpy and numba are first imported, which is why they live here.

physics.compiled_call.CHECK_TYPES makes every CompiledCall (the Newton core, the scene's force
pass) check that its arguments still have the types it was bound to, so a caller that breaks that
contract fails a test instead of computing with misread arrays.
"""

import os

for _var in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import physics.compiled_call  # noqa: E402  (after the thread variables)

physics.compiled_call.CHECK_TYPES = True
