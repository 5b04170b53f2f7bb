"""Boundary conditions: coordinates of plate nodes held at prescribed values.

Each support names a body, a set of its nodes and which of the 9 nodal coordinates it holds
(`POSITION`, `SLOPE_X`, `SLOPE_Y` or any subset of 0..8: index 3 s + d for slot s, component d).
Held coordinates are eliminated from the unknowns. In a static solve with load stepping, a
prescribed value moves linearly from the reference value to its target with the load factor.
"""

from __future__ import annotations

import numpy as np

POSITION = (0, 1, 2)  # r
SLOPE_X = (3, 4, 5)  # r_x
SLOPE_Y = (6, 7, 8)  # r_y
ALL_COORDINATES = POSITION + SLOPE_X + SLOPE_Y
COORDINATE_NAMES = ("x", "y", "z", "x_x", "y_x", "z_x", "x_y", "y_y", "z_y")


def _components(components) -> np.ndarray:
    comps = []
    for c in np.atleast_1d(np.asarray(components, dtype=object)).ravel():
        if isinstance(c, str):
            if c not in COORDINATE_NAMES:
                raise ValueError(f"unknown coordinate name {c!r}; known names: {', '.join(COORDINATE_NAMES)}")
            comps.append(COORDINATE_NAMES.index(c))
        else:
            if int(c) != c or not 0 <= int(c) <= 8:
                raise ValueError(f"nodal coordinate index must be an integer in 0..8, got {c!r}")
            comps.append(int(c))
    if not comps:
        raise ValueError("a support must hold at least one coordinate")
    if len(set(comps)) != len(comps):
        raise ValueError(f"repeated coordinate in {list(components)!r}")
    return np.array(comps, dtype=np.int64)


class Support:
    """Hold `components` of `nodes` of `body` at `values` (None: the reference values).

    Args:
        body: a Plate.
        nodes: node indices (IndexError naming a node that does not exist).
        components: nodal coordinate indices 0..8 or names (COORDINATE_NAMES).
        values: None, or an array broadcastable to (len(nodes), len(components)).
    """

    kind = "fix"

    def __init__(self, body, nodes, components, values=None):
        self.body = body
        self.nodes = body.check_nodes(nodes)
        if self.nodes.size == 0:
            raise ValueError(f"{type(self).__name__} on {body.name!r} got an empty node set")
        self.components = _components(components)
        self.local_coordinates = (9 * self.nodes[:, None] + self.components[None, :]).ravel()
        if values is None:
            self.values = None
        else:
            vals = np.asarray(values, dtype=float)
            try:
                vals = np.broadcast_to(vals, (self.nodes.size, self.components.size))
            except ValueError:
                raise ValueError(
                    f"values of shape {np.shape(values)} do not broadcast to (nodes, components) = "
                    f"({self.nodes.size}, {self.components.size})"
                ) from None
            if not np.all(np.isfinite(vals)):
                raise ValueError("prescribed values must be finite")
            self.values = vals.ravel().copy()

    def target(self, reference_local: np.ndarray) -> np.ndarray:
        """Target values of `local_coordinates` given the body's reference coordinates."""
        return reference_local[self.local_coordinates] if self.values is None else self.values


class Clamp(Support):
    """Position and both slopes held (a clamped edge or a chuck)."""

    kind = "clamp"

    def __init__(self, body, nodes):
        super().__init__(body, nodes, ALL_COORDINATES)


class Pin(Support):
    """Position held, slopes free (a spherical joint)."""

    kind = "pin"

    def __init__(self, body, nodes):
        super().__init__(body, nodes, POSITION)


class Fix(Support):
    """Any subset of the 9 nodal coordinates held at their reference values."""

    def __init__(self, body, nodes, components):
        super().__init__(body, nodes, components)


class Prescribe(Support):
    """Any subset of the 9 nodal coordinates driven to given values."""

    kind = "prescribe"

    def __init__(self, body, nodes, components, values):
        super().__init__(body, nodes, components, values)
