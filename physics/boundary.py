"""Boundary conditions: coordinates of plate nodes held at prescribed values.

Each support names a body, a set of its nodes and which of the 9 nodal coordinates it holds
(`POSITION`, `SLOPE_X`, `SLOPE_Y` or any subset of 0..8: index 3 s + d for slot s, component d).
Held coordinates are eliminated from the unknowns. In a static solve with load stepping, a
prescribed value moves from its start value to its target with the load factor: positions and
partly held slopes linearly, a slope held whole (all three components of r_x or r_y) along the
great circle of its direction with its length linear, so that a turning slope never passes
through a short or zero vector. A turn of half a revolution or more cannot be told by values
(the target of a full turn is the start): `PrescribeRotation` prescribes it as a rotation.
"""

from __future__ import annotations

import math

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

    def _whole_slopes(self) -> list[np.ndarray]:
        """Positions in `local_coordinates` of each node's slope held whole: (3,) index arrays."""
        n_comp = self.components.size
        out = []
        for slot in (SLOPE_X, SLOPE_Y):
            cols = [int(np.flatnonzero(self.components == c)[0]) for c in slot if c in self.components]
            if len(cols) == 3:
                out += [k * n_comp + np.array(cols) for k in range(self.nodes.size)]
        return out

    def static_values(self, load_factor: float, start: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Values of `local_coordinates` at a static load factor in [0, 1], from `start` (the
        solve's initial values) to `target`: linear, except whole slopes (great circle)."""
        values = start + load_factor * (target - start)
        for cols in self._whole_slopes():
            values[cols] = _great_circle(start[cols], target[cols], load_factor)
        return values

    def max_static_step(self, start: np.ndarray, target: np.ndarray) -> float:
        """The largest load-factor step over which no held slope turns by more than MAX_STEP_ANGLE."""
        angle = max((_angle(start[cols], target[cols]) for cols in self._whole_slopes()), default=0.0)
        return MAX_STEP_ANGLE / angle if angle > 0.0 else math.inf


MAX_STEP_ANGLE = math.pi / 8  # [rad] largest turn of a prescribed slope in one static load step


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [rad] between two 3-vectors (0 if either vanishes)."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0.0 or nb == 0.0:
        return 0.0
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))


def _great_circle(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """The vector a fraction t of the way from a to b: direction along the great circle, length linear.

    Raises ValueError for (nearly) opposite vectors, whose great circle is not unique.
    """
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    angle = _angle(a, b)
    if angle < 1e-12 or na == 0.0 or nb == 0.0:
        return a + t * (b - a)
    if angle > math.pi - 1e-6:
        raise ValueError(
            f"a prescribed slope turns from {a.tolist()} to the opposite direction {b.tolist()}: the way is ambiguous; "
            "prescribe the turn with PrescribeRotation"
        )
    ua, ub = a / na, b / nb
    direction = (math.sin((1.0 - t) * angle) * ua + math.sin(t * angle) * ub) / math.sin(angle)
    return ((1.0 - t) * na + t * nb) * direction


def rotation_matrix(rotation_vector) -> np.ndarray:
    """(3, 3) rotation by |w| [rad] about w / |w| (Rodrigues), w = rotation_vector (3,)."""
    w = np.asarray(rotation_vector, dtype=float)
    angle = float(np.linalg.norm(w))
    if angle == 0.0:
        return np.eye(3)
    k = w / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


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


class PrescribeRotation(Support):
    """Turn the slopes of nodes by a rotation, any angle (a full turn included).

    Args:
        body: a Plate.
        nodes: node indices.
        rotation: (3,) rotation vector w [rad]: a turn by |w| about w / |w| in global axes,
            applied to the reference slopes r_x, r_y of every node.
        centre: None (the positions stay free), or (3,) a point [m]: the positions are held too,
            turned about it (a rigidly rotated clamp).

    In a static solve the rotation grows with the load factor, R(lambda w), in steps of at most
    MAX_STEP_ANGLE (the solver shortens its load steps to that), so the path is the rotation's.
    If the solve starts from slopes other than the reference ones, the difference to the target
    is removed linearly on top of the rotation.
    """

    kind = "prescribe-rotation"

    def __init__(self, body, nodes, rotation, centre=None):
        w = np.asarray(rotation, dtype=float)
        if w.shape != (3,) or not np.all(np.isfinite(w)):
            raise ValueError(f"rotation must be a finite 3-vector [rad], got {rotation!r}")
        self.rotation = w
        self.centre = None if centre is None else np.asarray(centre, dtype=float)
        if self.centre is not None and (self.centre.shape != (3,) or not np.all(np.isfinite(self.centre))):
            raise ValueError(f"centre must be None or a finite 3-vector [m], got {centre!r}")
        super().__init__(body, nodes, (SLOPE_X + SLOPE_Y) if centre is None else ALL_COORDINATES)

    def _turned(self, values: np.ndarray, angle_fraction: float) -> np.ndarray:
        """`values` (of local_coordinates) turned by R(angle_fraction w) (positions about the centre)."""
        R = rotation_matrix(angle_fraction * self.rotation)
        v = values.reshape(self.nodes.size, -1, 3).copy()
        if self.centre is None:
            v = v @ R.T
        else:
            v[:, 0] = self.centre + (v[:, 0] - self.centre) @ R.T
            v[:, 1:] = v[:, 1:] @ R.T
        return v.ravel()

    def target(self, reference_local: np.ndarray) -> np.ndarray:
        return self._turned(reference_local[self.local_coordinates], 1.0)

    def static_values(self, load_factor: float, start: np.ndarray, target: np.ndarray) -> np.ndarray:
        return self._turned(start, load_factor) + load_factor * (target - self._turned(start, 1.0))

    def max_static_step(self, start: np.ndarray, target: np.ndarray) -> float:
        angle = float(np.linalg.norm(self.rotation))
        return MAX_STEP_ANGLE / angle if angle > 0.0 else math.inf
