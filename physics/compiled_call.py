"""Repeated calls of one numba function with arguments of one fixed type signature.

numba types every argument of every call before it can pick the compiled specialisation; for a
NamedTuple that typing runs in Python, field by field (~0.5 us per array field, against ~0.1 us
for a plain array argument). The Newton core and the scene's force pass take their inputs grouped
in NamedTuples (~75 arrays and scalars) and run a few times per time step, so that typing would
cost more than the calls' work in small scenes. A CompiledCall types the arguments once, at its
first call (which compiles or loads the specialisation as any call would), and afterwards calls the
specialisation's entry point directly (numba's Dispatcher.get_overload).

The caller's contract: every later call passes arguments of the first call's types: its own
persistent buffers, arrays it allocates itself with the same dtype, dimensions and memory layout,
and Python floats, ints and bools where the first call had them. A different type would be read
as the first one's, so CHECK_TYPES (set by the test suite) types every call and raises TypeError
on a difference.
"""

from __future__ import annotations

import numba

CHECK_TYPES = False


class CompiledCall:
    """A numba dispatcher bound to the argument types of its first call (see the module docstring).

    Args:
        dispatcher: an @njit function.
    """

    def __init__(self, dispatcher):
        self.dispatcher = dispatcher
        self._entry = None
        self._types = None

    def __call__(self, *args):
        if self._entry is None:
            out = self.dispatcher(*args)
            self._types = tuple(numba.typeof(a) for a in args)
            self._entry = self.dispatcher.get_overload(self._types)
            return out
        if CHECK_TYPES:
            types = tuple(numba.typeof(a) for a in args)
            if types != self._types:
                bad = next(i for i, (a, b) in enumerate(zip(types, self._types)) if a != b)
                raise TypeError(f"{self.dispatcher.__name__}: argument {bad} has type {types[bad]}, the bound call {self._types[bad]}")
        return self._entry(*args)
