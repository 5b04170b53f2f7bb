"""Rigid bodies as ANCF reference nodes, and point masses.

Reference node (Shabana's ANCF-RN; docs/formulation.md, eqs. (5.1)-(5.4)), coordinates
    gradient-deficient: e = [r, r1, r2] (9),  r3 := r1 x r2
    full:               e = [r, r1, r2, r3] (12)
A point with body coordinates u = (u1, u2, u3) sits at r + u1 r1 + u2 r2 (+ u3 r3): linear in e, so
the mass matrix is constant: M = m_s (x) I3 with the scalar matrix of moments
    m_s = [[m, m c^T], [m c, J]],  J = Int rho u u^T dV = 1/2 tr(I_O) 1 - I_O,
I_O the inertia tensor about the node (from the one about the centre of mass by the parallel-axis
theorem). A gradient-deficient node carries only the in-plane part (a planar body, u3 = 0).

A free node keeps its rigidity constraints |r_a| = 1, r_a . r_b = 0 (3 for gradient-deficient,
6 for full) as holonomic constraints with multipliers. A driven node follows a prescribed pose.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from physics.constraints import RigidityConstraint


def _finite(name, value, positive=False, nonnegative=False) -> float:
    value = float(value)
    if not math.isfinite(value) or (positive and value <= 0.0) or (nonnegative and value < 0.0):
        need = "positive" if positive else ("non-negative" if nonnegative else "finite")
        raise ValueError(f"{name} must be a finite {need} number, got {value!r}")
    return value


class PointMass:
    """A particle: 3 coordinates (position [m]), mass m [kg]."""

    has_internal_forces = False

    def __init__(self, mass: float, position=(0.0, 0.0, 0.0), name: str = "point-mass"):
        self.mass = _finite("mass", mass, positive=True)
        self.position = np.asarray(position, dtype=float)
        if self.position.shape != (3,) or not np.all(np.isfinite(self.position)):
            raise ValueError(f"position must be a finite 3-vector, got {position!r}")
        self.name = name
        self.n_coordinates = 3

    def reference_coordinates(self) -> np.ndarray:
        return self.position.copy()

    def coupling_blocks(self) -> np.ndarray:
        return np.arange(3)[None, :]

    def mass_blocks(self) -> tuple[np.ndarray, np.ndarray]:
        return np.arange(3)[None, :], self.mass * np.eye(3)[None]

    def gravity_force(self, acceleration: np.ndarray) -> np.ndarray:
        return self.mass * np.asarray(acceleration, dtype=float)

    def point_matrix(self, body_point=None) -> np.ndarray:
        """(3, 3) matrix S with x = S q for the particle's position (body_point ignored)."""
        return np.eye(3)

    def constraints(self, offset: int) -> list:
        return []


class PoseGroup:
    """Prescribed poses of several driven nodes, evaluated together.

    Args:
        poses: callable poses(t, extras) -> (size, 3, n) array: e, e_dot, e_ddot (rows 0, 1, 2)
            of each member node (n its coordinates); the scene only reads it.
        size: number of member nodes.
    A Scene asks a group once per time for all its members (the fin's rays share one kinematics
    evaluation); each member's pose callable, `member(i)`, also works on its own.
    """

    def __init__(self, poses: Callable, size: int):
        if not callable(poses):
            raise TypeError("poses must be a callable poses(t, extras) -> (size, 3, n) array")
        self.poses = poses
        self.size = int(size)

    def member(self, index: int) -> "GroupPose":
        if not 0 <= index < self.size:
            raise IndexError(f"member {index} of a pose group of {self.size}")
        return GroupPose(self, index)


class GroupPose:
    """The pose(t, extras) -> (e, e_dot, e_ddot) callable of member `index` of a PoseGroup."""

    def __init__(self, group: PoseGroup, index: int):
        self.group = group
        self.index = index

    def __call__(self, t, extras):
        P = self.group.poses(t, extras)[self.index]
        return P[0].copy(), P[1].copy(), P[2].copy()


class ReferenceNode:
    """A rigid body described by an ANCF reference node.

    Args:
        kind: "full" (12 coordinates) or "gradient-deficient" (9).
        mass: m [kg] (> 0 for a free node; a driven node may have 0: its motion is prescribed).
        centre: (3,) centre of mass in body coordinates u [m].
        inertia: (3, 3) inertia tensor about the centre of mass in body axes [kg m^2].
        position, axes: initial position r [m] and (3, 3) rotation whose columns are r1, r2, r3.
        pose: None for a free body (rigidity constraints kept), or a callable
            pose(t, extras) -> (e, e_dot, e_ddot), arrays (n_coordinates,), for a driven node
            (a PoseGroup member's lets the scene evaluate the group's poses in one call).
        name: label.
    """

    has_internal_forces = False

    def __init__(self, kind: str = "full", mass: float = 0.0, centre=(0.0, 0.0, 0.0), inertia=None, position=(0.0, 0.0, 0.0), axes=None, pose: Callable | None = None, name: str = "node"):
        if kind not in ("full", "gradient-deficient"):
            raise ValueError(f"kind must be 'full' or 'gradient-deficient', got {kind!r}")
        self.kind = kind
        self.name = name
        self.n_axes = 3 if kind == "full" else 2
        self.n_coordinates = 3 + 3 * self.n_axes
        self.mass = _finite("mass", mass, nonnegative=True)
        self.centre = np.asarray(centre, dtype=float)
        inertia = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, dtype=float)
        if self.centre.shape != (3,) or not np.all(np.isfinite(self.centre)):
            raise ValueError(f"centre must be a finite 3-vector, got {centre!r}")
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)) or not np.allclose(inertia, inertia.T):
            raise ValueError("inertia must be a finite symmetric 3x3 matrix")
        principal = np.linalg.eigvalsh(inertia)
        if np.any(principal < -1e-12 * max(1.0, abs(principal).max())) or principal.sum() - 2 * principal.max() < -1e-12 * max(1e-30, principal.sum()):
            raise ValueError(
                f"inertia {np.round(principal, 12).tolist()} (principal moments) is not that of a body: "
                "moments must be >= 0 and satisfy I1 + I2 >= I3"
            )
        self.inertia = inertia
        self.position = np.asarray(position, dtype=float)
        self.axes = np.eye(3) if axes is None else np.asarray(axes, dtype=float)
        if self.axes.shape != (3, 3) or not np.allclose(self.axes.T @ self.axes, np.eye(3), atol=1e-10) or np.linalg.det(self.axes) < 0:
            raise ValueError("axes must be a proper rotation matrix (orthonormal columns r1, r2, r3)")
        if pose is not None and not callable(pose):
            raise TypeError("pose must be a callable pose(t, extras) -> (e, e_dot, e_ddot) or None")
        self.pose = pose
        if pose is None and self.mass <= 0.0:
            raise ValueError(f"a free reference node needs a positive mass, got {self.mass!r}")
        self._mass_scalar = self._moments()

    @property
    def driven(self) -> bool:
        return self.pose is not None

    def _moments(self) -> np.ndarray:
        m, c = self.mass, self.centre
        I_node = self.inertia + m * (c @ c * np.eye(3) - np.outer(c, c))
        J = 0.5 * np.trace(I_node) * np.eye(3) - I_node
        k = self.n_axes
        ms = np.zeros((k + 1, k + 1))
        ms[0, 0] = m
        ms[0, 1:] = ms[1:, 0] = m * c[:k]
        ms[1:, 1:] = J[:k, :k]
        return ms

    def reference_coordinates(self) -> np.ndarray:
        return np.concatenate([self.position, self.axes[:, : self.n_axes].T.ravel()])

    def coupling_blocks(self) -> np.ndarray:
        return np.arange(self.n_coordinates)[None, :]

    def mass_blocks(self) -> tuple[np.ndarray, np.ndarray]:
        return np.arange(self.n_coordinates)[None, :], np.kron(self._mass_scalar, np.eye(3))[None]

    def gravity_force(self, acceleration: np.ndarray) -> np.ndarray:
        g = np.asarray(acceleration, dtype=float)
        return np.kron(self._mass_scalar[:, 0], g)

    def point_matrix(self, body_point) -> np.ndarray:
        """(3, n_coordinates) matrix S with x = S e for the body point u [m]."""
        u = np.asarray(body_point, dtype=float)
        if u.shape != (3,) or not np.all(np.isfinite(u)):
            raise ValueError(f"body point must be a finite 3-vector, got {body_point!r}")
        if self.kind == "gradient-deficient" and u[2] != 0.0:
            raise ValueError("a gradient-deficient node has no r3 coordinate: body points need u3 = 0")
        w = np.concatenate([[1.0], u[: self.n_axes]])
        return np.kron(w[None, :], np.eye(3))

    def constraints(self, offset: int) -> list:
        return [] if self.driven else [RigidityConstraint(self, offset)]
