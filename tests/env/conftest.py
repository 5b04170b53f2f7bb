"""Env tests: one numba thread (the fast preset's small kernels run slower with more threads on a
loaded 2-core machine), the fast preset, short episodes."""

import numba
import pytest


@pytest.fixture(autouse=True, scope="module")
def _one_numba_thread():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)
