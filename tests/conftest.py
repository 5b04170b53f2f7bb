"""Test-session set-up: one BLAS thread.

The physics factorises many small dense matrices; multithreaded OpenBLAS makes each of them up to
~50x slower on a loaded 2-core machine (measured: 67 ms vs 1.3 ms for a 200x200 LU). The variables
must be set before numpy is first imported, which is why they live here.
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
