"""Saying so before the physics' numba kernels are compiled.

The kernels are compiled with cache=True: the first run after installing (or changing) the code
compiles them, which takes minutes on a small machine and looks like a hang; later runs load
them from the on-disk cache in seconds. `announce_compilation` prints one line when that first
compilation is about to happen.
"""

from __future__ import annotations

import sys


def plate_kernels_cached() -> bool:
    """Whether the plate's force and tangent kernels, which every fin scene runs, have an
    up-to-date on-disk cache (numba's cache index exists and matches the source file: the check
    numba makes before loading). Their cache is written with the others' on first use, so a
    missing one means this run compiles. True when the cache cannot be inspected (nothing is
    announced by mistake)."""
    from physics.elements import kernels

    for kernel in (kernels.plate_internal_forces, kernels.plate_iteration_tangents):
        try:
            if not kernel._cache._cache_file._load_index():  # {} when absent or out of date
                return False
        except Exception:  # noqa: BLE001 - numba's cache layout changed: say nothing
            return True
    return True


def announce_compilation(label: str, stream=None) -> None:
    """Print a line to stderr if the physics' kernels are compiled in this run."""
    if not plate_kernels_cached():
        print(
            f"{label}: compiling the physics' numba kernels first (the first run after installing or changing the "
            "code; later runs load them from the cache)",
            file=stream if stream is not None else sys.stderr,
            flush=True,
        )
