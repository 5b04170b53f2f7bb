"""The flexible plate body: a triangle mesh of ANCF thin-plate elements with one material.

Coordinates of a plate: per node [r, r_x, r_y] (9 numbers, metres and dimensionless slopes), node
after node: local index 9 k + 3 s + d (node k, slot s: 0 position, 1 x-slope, 2 y-slope; component d).
The reference (stress-free) configuration is the flat mesh in the XY plane: r = (x, y, 0),
r_x = e_X, r_y = e_Y.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from physics.elements import kernels
from physics.elements.ancf_triangle import (
    COORDS_PER_NODE,
    element_load_vectors,
    element_mass_matrices,
    quadrature_data,
)
from physics.elements.quadrature import RULE_NAMES
from physics.errors import NonFiniteStateError, PhysicsError
from physics.force_terms import term_kernel
from physics.materials import MooneyRivlin, NeoHookean, SaintVenantKirchhoff, bending_matrix, membrane_matrix
from physics.mesh import Mesh
from physics.solvers.assembly import scatter_blocks, scatter_vectors

_NO_MODULI = np.zeros((3, 3))  # no weighted damping term in the tangent

SLOT_POSITION, SLOT_SLOPE_X, SLOT_SLOPE_Y = 0, 1, 2


class ElementFailureError(PhysicsError):
    """An element reached a state where its forces are undefined (folded normal, crushed membrane)."""


class PlateTerm(NamedTuple):
    """A plate's elastic force term for compiled scene evaluations (physics.force_terms).

    Attributes:
        dofs: (E, 27) global indices of the element coordinates.
        phi, weights, kind, params, thickness, Dm, Db: Plate.kernel_data().
        viscous: Kelvin-Voigt damping is folded in: its force joins the elastic force pass and its
            velocity tangent (moduli b Dvf, b Dbvf) the weighted tangent pass.
        Dvf, Dbvf: (3, 3) the folded moduli tau D [N s/m], tau_b D_kap [N m s] (zeros: none).
        positions: (E, 27, 27) the element blocks' positions in the pattern's values.
        fe, Ke, energy, status: (E, 27), (E, 27, 27), (E,), (E,) the kernels' outputs.
    """

    dofs: np.ndarray
    phi: np.ndarray
    weights: np.ndarray
    kind: int
    params: np.ndarray
    thickness: float
    Dm: np.ndarray
    Db: np.ndarray
    viscous: bool
    Dvf: np.ndarray
    Dbvf: np.ndarray
    positions: np.ndarray
    fe: np.ndarray
    Ke: np.ndarray
    energy: np.ndarray
    status: np.ndarray


@term_kernel(PlateTerm)
@njit(cache=True)
def plate_term(term, q, v, t, load_factor, velocities, tangent, a, b, residual, applied, combined):
    """The plate's internal force into residual (and its weighted tangent a K, with the folded
    Kelvin-Voigt velocity tangent b D, into combined): what Scene.evaluate's Python loop computes
    through Plate.elastic_forces, with the serial kernels. Returns 1 if an element failed or an
    energy is not finite (Plate.check_kernel_outputs names it), else 0."""
    E = term.dofs.shape[0]
    viscous = term.viscous and velocities
    if tangent:
        Dv = b * term.Dvf if viscous else np.zeros((3, 3))
        Dbv = b * term.Dbvf if viscous else np.zeros((3, 3))
        kernels._tangents_range(
            q, term.dofs, term.phi, term.weights, term.kind, term.params, term.thickness, term.Dm, term.Db, term.fe, term.Ke, term.energy, term.status,
            0, E, a, Dv, Dbv, viscous, v, term.Dvf, term.Dbvf,
        )
    else:
        kernels._forces_range(
            q, term.dofs, term.phi, term.weights, term.kind, term.params, term.thickness, term.Dm, term.Db, term.fe, term.energy, term.status,
            0, E, viscous, v, term.Dvf, term.Dbvf,
        )
    total = 0.0
    for e in range(E):
        if term.status[e] != 0:
            return 1
        total += term.energy[e]
    if not math.isfinite(total):  # as check_kernel_outputs: the sum may overflow while every energy is finite
        for e in range(E):
            if not math.isfinite(term.energy[e]):
                return 1
    if tangent:
        scatter_blocks(term.Ke, term.positions, combined)
    scatter_vectors(term.fe, term.dofs, residual)
    return 0


class Plate:
    """A thin plate: mesh, material, thickness, density and the force quadrature rule.

    Args:
        mesh: the flat reference mesh (material coordinates [m]).
        material: SaintVenantKirchhoff, NeoHookean or MooneyRivlin.
        thickness: h [m] > 0.
        density: rho [kg/m^3] > 0.
        quadrature: force quadrature rule name (physics.elements.quadrature.RULE_NAMES);
            an accuracy/time knob. The mass matrix is always integrated exactly.
        name: label used in messages and measurements.
    """

    def __init__(self, mesh: Mesh, material, thickness: float, density: float, quadrature: str = "radon7", name: str = "plate"):
        if not isinstance(mesh, Mesh):
            raise TypeError(f"mesh must be a physics.mesh.Mesh, got {type(mesh).__name__}")
        if not isinstance(material, (SaintVenantKirchhoff, NeoHookean, MooneyRivlin)):
            raise TypeError(f"material must be SaintVenantKirchhoff, NeoHookean or MooneyRivlin, got {type(material).__name__}")
        for pname, value in (("thickness", thickness), ("density", density)):
            if not isinstance(value, (int, float, np.floating)) or not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{pname} must be a finite positive number, got {value!r}")
        if quadrature not in RULE_NAMES:
            raise ValueError(f"unknown quadrature rule {quadrature!r}; choose one of {', '.join(RULE_NAMES)}")
        self.mesh = mesh
        self.material = material
        self.thickness = float(thickness)
        self.density = float(density)
        self.quadrature = quadrature
        self.name = name

        vertices = mesh.nodes[mesh.triangles]  # (E, 3, 2)
        qd = quadrature_data(vertices, quadrature)
        sh = qd.shape
        # (E, P, 5, 9): the five derivative families the kernels contract with.
        self._phi = np.ascontiguousarray(np.stack([sh.Nx, sh.Ny, sh.Nxx, sh.Nyy, sh.Nxy], axis=2))
        self._weights = qd.weights
        self._kind, self._params = material.kernel_parameters()
        self._Dm = membrane_matrix(material, self.thickness)
        self._Db = bending_matrix(material, self.thickness)
        self.element_mass = element_mass_matrices(vertices, self.density * self.thickness)  # (E, 9, 9)
        self._element_unit_load = element_load_vectors(vertices, 1.0)  # (E, 9)
        # Local coordinate index of each element coordinate: node i, slot s, component d -> 3 (3 i + s) + d.
        nodes = mesh.triangles
        local = (9 * nodes[:, :, None, None] + 3 * np.arange(3)[None, None, :, None] + np.arange(3)[None, None, None, :])
        self.element_coordinates = local.reshape(len(nodes), 27).astype(np.int64)

    # ---- sizes and layout -------------------------------------------------------------------
    @property
    def n_coordinates(self) -> int:
        return COORDS_PER_NODE * self.mesh.n_nodes

    @property
    def n_elements(self) -> int:
        return self.mesh.n_triangles

    @property
    def mass(self) -> float:
        """Total mass rho h A [kg]."""
        return self.density * self.thickness * self.mesh.total_area

    def node_coordinates(self, nodes, slots=(0, 1, 2), components=(0, 1, 2)) -> np.ndarray:
        """Local coordinate indices (len(nodes), len(slots) * len(components)) of the given nodes.

        Raises IndexError naming the first node index that does not exist.
        """
        nodes = self.check_nodes(nodes)
        slots = np.asarray(slots, dtype=np.int64)
        comps = np.asarray(components, dtype=np.int64)
        idx = 9 * nodes[:, None, None] + 3 * slots[None, :, None] + comps[None, None, :]
        return idx.reshape(len(nodes), -1)

    def check_nodes(self, nodes) -> np.ndarray:
        nodes = np.atleast_1d(np.asarray(nodes))
        if nodes.size and not np.issubdtype(nodes.dtype, np.integer):
            raise TypeError(f"node indices of {self.name!r} must be integers, got dtype {nodes.dtype}")
        nodes = nodes.astype(np.int64).ravel()
        bad = np.flatnonzero((nodes < 0) | (nodes >= self.mesh.n_nodes))
        if bad.size:
            raise IndexError(f"node {int(nodes[bad[0]])} does not exist in {self.name!r} ({self.mesh.n_nodes} nodes)")
        return nodes

    def reference_coordinates(self) -> np.ndarray:
        """(n_coordinates,) coordinates of the flat stress-free reference."""
        q = np.zeros((self.mesh.n_nodes, 3, 3))
        q[:, 0, :2] = self.mesh.nodes
        q[:, 1, 0] = 1.0
        q[:, 2, 1] = 1.0
        return q.ravel()

    def positions(self, q_plate: np.ndarray, nodes=None) -> np.ndarray:
        """(n, 3) nodal positions [m] from the plate's own coordinates (n_coordinates,)."""
        r = np.asarray(q_plate).reshape(-1, 3, 3)[:, 0, :]
        return r if nodes is None else r[self.check_nodes(nodes)]

    # ---- constant matrices and loads ----------------------------------------------------------
    def mass_blocks(self) -> tuple[np.ndarray, np.ndarray]:
        """Element mass blocks: local coordinate indices (E, 27) and values (E, 27, 27) [kg, kg m, kg m^2].

        The scalar element mass m (E, 9, 9) expanded to m (x) I3 in the element coordinate order 3a + d.
        """
        m = self.element_mass
        return self.element_coordinates, np.einsum("eab,cd->eacbd", m, np.eye(3)).reshape(m.shape[0], 27, 27)

    def uniform_load_weights(self) -> np.ndarray:
        """(n_nodes * 3,) consistent weights Int N_a dA per scalar slot [m^2, m^3]: times a force per area gives Q."""
        w = np.zeros(self.mesh.n_nodes * 3)
        slots = (3 * self.mesh.triangles[:, :, None] + np.arange(3)[None, None, :]).reshape(-1, 9)
        np.add.at(w, slots, self._element_unit_load)
        return w

    def gravity_force(self, acceleration: np.ndarray) -> np.ndarray:
        """(n_coordinates,) generalised gravity force rho h Int S^T g dA [N, N m]."""
        w = self.uniform_load_weights() * (self.density * self.thickness)
        return (w[:, None] * np.asarray(acceleration, dtype=float)[None, :]).ravel()

    def strains(self, q_plate: np.ndarray):
        """Membrane strain and curvature at the force quadrature points.

        Args:
            q_plate: (n_coordinates,) the plate's own coordinates.
        Returns:
            eps: (E, P, 3) Green-Lagrange membrane strain [E11, E22, 2 E12] [-];
            kappa: (E, P, 3) curvature [k_xx, k_yy, 2 k_xy] [1/m] (unit-normal definition).
        """
        ex = np.asarray(q_plate)[self.element_coordinates].reshape(self.n_elements, 9, 3)
        g = np.einsum("epka,ead->epkd", self._phi, ex)  # r_x, r_y, r_xx, r_yy, r_xy
        rx, ry = g[:, :, 0], g[:, :, 1]
        eps = np.stack([0.5 * (np.sum(rx * rx, -1) - 1.0), 0.5 * (np.sum(ry * ry, -1) - 1.0), np.sum(rx * ry, -1)], -1)
        n = np.cross(rx, ry)
        nh = n / np.linalg.norm(n, axis=-1, keepdims=True)
        kappa = np.stack([np.sum(nh * g[:, :, 2], -1), np.sum(nh * g[:, :, 3], -1), 2.0 * np.sum(nh * g[:, :, 4], -1)], -1)
        return eps, kappa

    # ---- elastic forces -----------------------------------------------------------------------
    def elastic_forces(self, q: np.ndarray, dofs: np.ndarray, want_tangent: bool, stiffness_weight: float = 1.0, damping_moduli=None, viscous=None):
        """Element elastic forces (and tangents) at global coordinates q.

        Args:
            q: (n_global,) global coordinates.
            dofs: (E, 27) global indices of the element coordinates (element_coordinates + offset).
            stiffness_weight, damping_moduli: with want_tangent, Ke is the weighted tangent
                a K + Int B^T diag(Dv, Dbv) B dA for a = stiffness_weight and damping_moduli =
                (Dv, Dbv), two (3, 3) arrays (weighted Kelvin-Voigt moduli; kernels.plate_iteration_tangents);
                the defaults give K.
            viscous: optional (v (n_global,) velocities, Dm, Db (3, 3) Kelvin-Voigt moduli tau D,
                tau_b D_kap): fe then includes the Kelvin-Voigt force, evaluated in the same pass
                (kernels.plate_internal_forces; Ke stays as above).
        Returns:
            fe (E, 27) [N, N m], Ke (E, 27, 27) or None, energy (E,) [J].
        Raises:
            ElementFailureError naming the first failed element, NonFiniteStateError on NaN/Inf.
        """
        E = self.n_elements
        fe = np.empty((E, 27))
        energy = np.empty(E)
        status = np.zeros(E, dtype=np.int64)
        has_viscous = viscous is not None
        v, Dvf, Dbvf = viscous if has_viscous else (q, _NO_MODULI, _NO_MODULI)
        if want_tangent:
            if not stiffness_weight > 0.0:  # the kernel reads a = 0 as "material term alone, no forces"
                raise ValueError(f"stiffness_weight must be > 0, got {stiffness_weight!r}")
            Ke = np.empty((E, 27, 27))
            Dv, Dbv = (_NO_MODULI, _NO_MODULI) if damping_moduli is None else damping_moduli
            kernels.plate_iteration_tangents(
                q, dofs, self._phi, self._weights, self._kind, self._params, self.thickness, self._Dm, self._Db, float(stiffness_weight), Dv, Dbv, fe, Ke, energy, status,
                has_viscous, v, Dvf, Dbvf,
            )
        else:
            Ke = None
            kernels.plate_internal_forces(
                q, dofs, self._phi, self._weights, self._kind, self._params, self.thickness, self._Dm, self._Db, fe, energy, status, has_viscous, v, Dvf, Dbvf
            )
        self.check_kernel_outputs(status, energy)
        return fe, Ke, energy

    def force_term(self, dofs: np.ndarray, positions: np.ndarray, damping_moduli=None) -> PlateTerm:
        """This plate's PlateTerm in a scene: dofs (E, 27) its global element coordinates,
        positions (E, 27, 27) their pattern positions, damping_moduli the folded Kelvin-Voigt
        moduli (Dvf, Dbvf) or None."""
        E = self.n_elements
        viscous = damping_moduli is not None
        Dvf, Dbvf = damping_moduli if viscous else (_NO_MODULI, _NO_MODULI)
        return PlateTerm(
            np.ascontiguousarray(dofs, dtype=np.int64), *self.kernel_data(), viscous, np.ascontiguousarray(Dvf, dtype=float), np.ascontiguousarray(Dbvf, dtype=float),
            np.ascontiguousarray(positions, dtype=np.int64), np.empty((E, 27)), np.empty((E, 27, 27)), np.empty(E), np.zeros(E, dtype=np.int64),
        )

    def term_failure(self, term: PlateTerm) -> None:
        """Raise the error of a PlateTerm whose kernel failed (check_kernel_outputs)."""
        self.check_kernel_outputs(term.status, term.energy)

    def kernel_data(self) -> tuple:
        """(phi, weights, kind, params, thickness, Dm, Db): the force kernels' arguments that
        describe this plate (shape-function derivatives and weights of the force quadrature,
        material kind and parameters, thickness [m], membrane and bending matrices)."""
        return self._phi, self._weights, self._kind, self._params, self.thickness, self._Dm, self._Db

    def check_kernel_outputs(self, status: np.ndarray, energy: np.ndarray) -> None:
        """Raise ElementFailureError naming the first element a force kernel flagged in status
        (E,), or NonFiniteStateError if an element energy (E,) is not finite."""
        if status.any():
            bad = np.flatnonzero(status)
            e = int(bad[0])
            what = "its surface normal vanished (folded)" if status[e] == kernels.STATUS_DEGENERATE_NORMAL else "its membrane was crushed (det C <= 0)"
            raise ElementFailureError(f"element {e} of {self.name!r}: {what}; {bad.size} elements failed")
        # The energies' sum is finite when every energy is (one pass); only if not, look closer.
        if not math.isfinite(energy.sum()) and not np.isfinite(energy).all():
            raise NonFiniteStateError(f"non-finite elastic force in {self.name!r}")
