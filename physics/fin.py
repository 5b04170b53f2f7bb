"""The flexible undulatory fin (docs/formulation.md, section 6): an annular-sector rubber plate mounted on
N rigid fin-rays (driven gradient-deficient reference nodes) on a base line along X.

Defaults are the paper-like fin of docs/formulation.md, section 6 (assumed values: the paper's
table of parameters was not available). Every value is a FinSpec field.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.integrate import quad
from scipy.optimize import brentq

from physics.bodies.plate import Plate
from physics.bodies.reference_node import PoseGroup, ReferenceNode
from physics.effects.base import EvaluationContext
from physics.effects.loads import Gravity
from physics.integrators.newton import dynamic_residual
from physics.materials import MooneyRivlin, NeoHookean, SaintVenantKirchhoff
from physics.mesh import annular_sector_mesh
from physics.rays import RayCommands, RayKinematics, _smootherstep
from physics.scene import Scene
from physics.errors import ConvergenceError, FormationError, SingularSystemError
from physics.solvers.static import NewtonSettings, solve_static
from physics.ties import Tie, tied_reactions


@dataclass(frozen=True)
class FinSpec:
    """Geometry, material, mesh, mounting and nominal gait of the fin (SI units, angles in degrees).

    The sector angle follows from the design wave (design_amplitude, waves) unless given:
    L_out = Int_0^L0 sqrt(1 + (w theta_max 2 pi / lambda cos(2 pi x / lambda))^2) dx,
    Phi = (L_out - L0) / w, r_in = L0 / Phi.
    """

    n_rays: int = 5
    base_length: float = 0.4
    width: float = 0.1
    design_amplitude: float = 30.0
    waves: float = 1.0
    sector_angle: float | None = None
    thickness: float = 0.002
    material: str = "neo-hookean"
    shear_modulus: float = 5e5
    youngs_modulus: float = 1.5e6
    poisson_ratio: float = 0.45
    mooney_c1: float = 2.0e5
    mooney_c2: float = 0.5e5
    density: float = 1200.0
    chuck_length: float = 0.06
    base_height: float = 0.045
    n_radial: int = 5
    n_per_bay: int = 4
    radial_grading: float = 1.0  # width ratio of successive radial cells outside the chuck (< 1: finer at the outer edge)
    chuck_cells: int | None = None  # radial cells within the chuck; None: the share of its length (n_radial * chuck_length / width)
    quadrature: str = "gauss6"
    gravity: float = 9.81
    slope: float = 0.0  # ground slope along X [deg]: > 0 rises toward +X; the rig rides parallel to the ground, gravity tilts
    amplitude: float = 30.0
    frequency: float = 0.25
    phase_lag: float = 90.0
    offset: float = 0.0
    ramp_periods: float = 1.0
    marker_positions: tuple = (("M", 1.5),)  # name, position along the base in ray spacings (outer edge)
    rest_buckles: tuple = ()  # sign of each bay's buckle in the formed fin at rest; () = alternating, bay 1 up

    @property
    def rest_pattern(self) -> tuple:
        """(N - 1,) sign of each bay's outer-edge buckle in the formed fin at rest (all rays at the
        offset angle): +1 to the side of the rays' plane normal n = e_X x d (up for flat rays),
        -1 to the other. Default: alternating, the first bay up (see Fin.form_rest)."""
        if self.rest_buckles:
            return tuple(int(b) for b in self.rest_buckles)
        return tuple(1 if b % 2 == 0 else -1 for b in range(self.n_rays - 1))

    def __post_init__(self) -> None:
        for name in ("base_length", "width", "thickness", "density", "chuck_length", "base_height", "design_amplitude", "waves"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a finite positive number, got {value!r}")
        if self.n_rays < 2:
            raise ValueError(f"n_rays must be >= 2, got {self.n_rays!r}")
        if not (np.isfinite(self.slope) and abs(self.slope) < 90.0):
            raise ValueError(f"slope must be an angle in (-90, 90) degrees, got {self.slope!r}")
        if not 0 < self.chuck_length < self.width:
            raise ValueError(f"chuck_length must lie in (0, width = {self.width}), got {self.chuck_length!r}")
        if self.material not in ("neo-hookean", "mooney-rivlin", "svk"):
            raise ValueError(f"material must be 'neo-hookean', 'mooney-rivlin' or 'svk', got {self.material!r}")
        if self.n_radial < 1 or self.n_per_bay < 1:
            raise ValueError("n_radial and n_per_bay must be >= 1")
        if self.rest_buckles and (len(self.rest_buckles) != self.n_rays - 1 or any(b not in (1, -1) for b in self.rest_buckles)):
            raise ValueError(f"rest_buckles must hold one sign (+1 or -1) per bay ({self.n_rays - 1} bays), got {self.rest_buckles!r}")

    @property
    def angle(self) -> float:
        """Sector angle Phi [rad]."""
        if self.sector_angle is not None:
            return np.deg2rad(self.sector_angle)
        lam = self.base_length / self.waves
        k = self.width * np.deg2rad(self.design_amplitude) * 2 * np.pi / lam
        L_out, _ = quad(lambda x: np.sqrt(1 + (k * np.cos(2 * np.pi * x / lam)) ** 2), 0.0, self.base_length, limit=200)
        return (L_out - self.base_length) / self.width

    @property
    def inner_radius(self) -> float:
        return self.base_length / self.angle

    def material_law(self):
        if self.material == "neo-hookean":
            return NeoHookean(self.shear_modulus)
        if self.material == "mooney-rivlin":
            return MooneyRivlin(self.mooney_c1, self.mooney_c2)
        return SaintVenantKirchhoff(self.youngs_modulus, self.poisson_ratio)

    @property
    def gravity_vector(self) -> tuple[float, float, float]:
        """Gravity in the rig's frame [m/s^2]: g (-sin slope, 0, -cos slope); the ground is z = 0
        and X runs up a positive slope."""
        if self.slope == 0.0:
            return (0.0, 0.0, -self.gravity)
        a = np.deg2rad(self.slope)
        return (-self.gravity * float(np.sin(a)), 0.0, -self.gravity * float(np.cos(a)))

    def nominal_commands(self) -> RayCommands:
        return RayCommands.traveling_wave(self.n_rays, np.deg2rad(self.amplitude), self.frequency, np.deg2rad(self.phase_lag), np.deg2rad(self.offset))


# Overdamped settling of the rest formation (Fin.form_rest): mass damping [1/s] far above the fin's
# lowest bending frequencies (tens of rad/s), so the slow modes creep into their well instead of
# swinging across to another; the rays hold still (a 0.01 s "move" between equal poses), then the
# plate settles for REST_RELAX_SETTLE seconds before Newton polishes the equilibrium.
REST_RELAX_DAMPING = 200.0
REST_RELAX_MOVE = 0.01
REST_RELAX_SETTLE = 0.5
REST_RELAX_STEP = 0.02  # largest step [s]: the settling is overdamped, only its end state counts


@njit(cache=True)
def _ray_poses(x: np.ndarray, height: float, theta: np.ndarray, dtheta: np.ndarray, ddtheta: np.ndarray) -> np.ndarray:
    """(N, 3, 9): e, e_dot, e_ddot of gradient-deficient ray nodes [r, r1 = d(theta), r2 = e_X]
    at x (N,) [m] along the base, height [m], angles theta with rates dtheta, ddtheta (N,) [rad,
    rad/s, rad/s^2]."""
    n = theta.size
    P = np.zeros((n, 3, 9))
    for i in range(n):
        c, s = np.cos(theta[i]), np.sin(theta[i])
        d, d2 = dtheta[i], dtheta[i] * dtheta[i]
        P[i, 0, 0] = x[i]
        P[i, 0, 2] = height
        P[i, 0, 4] = c
        P[i, 0, 5] = s
        P[i, 0, 6] = 1.0
        P[i, 1, 4] = d * -s
        P[i, 1, 5] = d * c
        P[i, 2, 4] = ddtheta[i] * -s - d2 * c
        P[i, 2, 5] = ddtheta[i] * c - d2 * s
    return P


def carriage_motion(carriage, t: float) -> tuple[float, float, float]:
    """(x, v, a) along X at time t of a carriage moving with constant acceleration from
    carriage = (t0, x0, v0, a0) [s, m, m/s, m/s^2] (one coupling interval of a rail)."""
    t0, x0, v0, a0 = carriage
    dt = t - t0
    return x0 + v0 * dt + 0.5 * a0 * dt * dt, v0 + a0 * dt, a0


class Fin:
    """The fin scene: plate, rays, ties, gravity, ray kinematics, markers and measurements.

    Args:
        spec: FinSpec.
        extra_effects: further effects (damping, contact) appended to the scene's list; an item
            may also be a callable fin -> Effect, for effects that need the fin's plate or rays.
    The ray nodes read their angles from the state's extras: key "rays" (the RayKinematics filter)
    or, for static poses, key "ray_angles" ((N,) [rad], rates zero). An optional key "carriage"
    = (t0, x0, v0, a0) moves the whole base along X (a rail carriage; see carriage_motion).
    """

    def __init__(self, spec: FinSpec | None = None, extra_effects=()):
        self.spec = spec = spec or FinSpec()
        N = spec.n_rays
        self.phi = spec.angle
        r_in = spec.inner_radius
        # A node line at the chuck's end, so any chuck length and width are held exactly: where
        # the even radial spacing has none there, the divisions are shared between the chuck
        # and the free part by their widths.
        k = spec.chuck_length / spec.width * spec.n_radial
        graded = spec.n_radial >= 2 and (abs(k - round(k)) > 1e-9 or spec.chuck_cells is not None or spec.radial_grading != 1.0)
        self.mesh = annular_sector_mesh(
            r_in, r_in + spec.width, self.phi, spec.n_radial, (N - 1) * spec.n_per_bay,
            radial_break=r_in + spec.chuck_length if graded else None, radial_grading=spec.radial_grading,
            break_cells=spec.chuck_cells,
        )
        self.plate = Plate(self.mesh, spec.material_law(), spec.thickness, spec.density, spec.quadrature, name="fin")
        self.kinematics = RayKinematics(N, spec.nominal_commands(), ramp_time=spec.ramp_periods / max(spec.frequency, 1e-9))
        # The last (kinematics, filter state, t, poses of all rays) is kept: a ray node asked for
        # its pose alone (PoseGroup.member) and repeated calls at one time reuse it (extras are
        # immutable values).
        self._angle_memo = (None, None, None, None)
        self._kinematics_memo = (None, None, None, None)
        self.ray_x = np.linspace(0.0, spec.base_length, N)
        self._ray_poses_group = PoseGroup(self._ray_pose_batch, N)
        self.rays = []
        ties = []
        radius = np.linalg.norm(self.mesh.nodes, axis=1)
        for i in range(N):
            node = ReferenceNode("gradient-deficient", mass=0.0, position=(self.ray_x[i], 0.0, spec.base_height), pose=self._ray_poses_group.member(i), name=f"ray{i + 1}")
            self.rays.append(node)
            line = self.mesh.node_set(f"radial_line_{i * spec.n_per_bay}")
            chuck = line[radius[line] <= r_in + spec.chuck_length + 1e-9 * spec.width]
            held = float(radius[chuck].max() - r_in)
            if abs(held - spec.chuck_length) > 1e-9 * spec.width:
                # A chuck ending between radial nodes would silently clamp a shorter length
                # (measured: 0.033 m instead of 0.06 m with three even divisions halves the
                # thrust); the mesh has a node line at the chuck end from two divisions on.
                raise ValueError(
                    f"chuck_length = {spec.chuck_length} m does not end on a radial node of the mesh (n_radial = {spec.n_radial}; "
                    f"the chuck would hold {held:.4g} m): use n_radial >= 2, which puts a node line at the chuck's end"
                )
            ang = i * self.phi / (N - 1)
            u = np.zeros((chuck.size, 3))
            u[:, 0] = radius[chuck] - r_in
            sx = np.tile([np.cos(ang), -np.sin(ang), 0.0], (chuck.size, 1))
            sy = np.tile([np.sin(ang), np.cos(ang), 0.0], (chuck.size, 1))
            ties.append(Tie(self.plate, chuck, node, "clamped", body_points=u, slope_x=sx, slope_y=sy))
        self.ties = ties
        self.markers = {}
        outer = self.mesh.node_set("outer_arc")
        outer_angle = np.arctan2(self.mesh.nodes[outer, 1], self.mesh.nodes[outer, 0])
        for name, pos in spec.marker_positions:
            target = pos * self.phi / (N - 1)
            k = int(np.argmin(np.abs(outer_angle - target)))
            if abs(outer_angle[k] - target) > 1e-9:
                raise ValueError(f"marker {name!r} at {pos} ray spacings has no outer-edge node (n_per_bay = {spec.n_per_bay})")
            self.markers[name] = int(outer[k])
        self.gravity = Gravity([self.plate], spec.gravity_vector)
        effects = ([self.gravity] if spec.gravity > 0 else []) + [e(self) if callable(e) else e for e in extra_effects]
        self.scene = Scene([self.plate] + self.rays, effects, ties=ties)
        self._design_forms: dict[float, np.ndarray] = {}  # formed fin at the design pose, per gait phase
        self._rest_form: np.ndarray | None = None  # formed fin at rest (form_rest)
        # Reaction bookkeeping: prescribed positions of each ray's tied coordinates.
        order = {int(g): k for k, g in enumerate(self.scene.prescribed)}
        off = self.scene.offset(self.plate)
        tie_rows = np.concatenate([[order[int(off + c)] for c in t.local_plate_coordinates.ravel()] for t in ties]).astype(np.int64)
        self._tie_T = np.ascontiguousarray(np.concatenate([t.T for t in ties]))  # (K, 9, 9) of every tied node
        self._tie_ray = np.concatenate([np.full(t.nodes.size, k) for k, t in enumerate(ties)]).astype(np.int64)
        # The mass rows of the tied coordinates (in tie order): their residual needs only these.
        prescribed_mass = self.scene.mass_matrix[self.scene.prescribed[tie_rows]].tocsr()
        self._tie_mass = (prescribed_mass.indptr, prescribed_mass.indices, prescribed_mass.data, self.scene.prescribed[tie_rows])

    def _ray_pose_batch(self, t: float, extras: dict) -> np.ndarray:
        """(N, 3, 9) e, e_dot, e_ddot of every ray node at time t, from the extras keys of the
        class docstring ("ray_path": a smooth move between two angle sets, used by the formation).
        The rays' PoseGroup: the scene asks for all rays in one call. Read-only."""
        spec = self.spec
        if "ray_path" in extras:
            t0, duration, start, end = extras["ray_path"]
            R, dR, ddR = _smootherstep((t - t0) / duration)
            d = end - start
            P = _ray_poses(self.ray_x, spec.base_height, start + R * d, dR * d / duration, ddR * d / duration**2)
        elif "ray_angles" in extras:
            theta = np.asarray(extras["ray_angles"], dtype=float)
            rest = np.zeros(theta.size)
            P = _ray_poses(self.ray_x, spec.base_height, theta, rest, rest)
        else:
            rays = extras["rays"]
            kin, memo = self.kinematics, self._angle_memo
            if memo[0] is kin and memo[1] is rays and memo[2] == t:
                P = memo[3]
            else:
                th, dth, ddth, _ = self.ray_angles(rays, t)
                P = _ray_poses(self.ray_x, spec.base_height, th, dth, ddth)
                self._angle_memo = (kin, rays, t, P)
        if "carriage" in extras:
            x, v, a = carriage_motion(extras["carriage"], t)
            P = P.copy()
            P[:, 0, 0] += x
            P[:, 1, 0] += v
            P[:, 2, 0] += a
        return P

    def ray_angles(self, rays: dict, t: float):
        """self.kinematics.angles(rays, t): (theta, theta_dot, theta_ddot), each (N,) [rad, rad/s,
        rad/s^2], and psi [rad], memoised for the last (kinematics, filter state, t): a physics
        step's prescribed motion and its measurements ask for the same time. Read-only arrays."""
        kin, memo = self.kinematics, self._kinematics_memo
        if memo[0] is kin and memo[1] is rays and memo[2] == t:
            return memo[3]
        out = kin.angles(rays, t)
        self._kinematics_memo = (kin, rays, t, out)
        return out

    # ---- formation --------------------------------------------------------------------------
    def wave_angles(self, amplitude_deg: float, psi: float = 0.0) -> np.ndarray:
        """(N,) ray angles [rad] of the nominal wave at gait phase psi with amplitude A [deg]."""
        cmd = self.spec.nominal_commands()
        return np.deg2rad(amplitude_deg) * np.sin(psi + cmd.phase) + cmd.offset

    def ruled_surface_guess(self, angles: np.ndarray, bulge=None) -> np.ndarray:
        """Plate coordinates of the ruled surface P(x, s) = (x, s cos theta(x), H + s sin theta(x)).

        The sector's polar point (rho, alpha) maps to x = r_in alpha, s = rho - r_in; theta(x)
        interpolates the ray angles (N,) [rad] linearly and adds bulge(x) [rad] between them
        (default: the design wave's deviation from its chords, `_bay_bulge`), so the guess is exact
        at the rays and buckled between them.
        """
        spec = self.spec
        r_in = spec.inner_radius
        xs = self.ray_x
        bulge = self._bay_bulge if bulge is None else bulge

        def theta(x):
            return np.interp(x, xs, angles) + bulge(x)

        def P(X, Y):
            rho = np.hypot(X, Y)
            x = r_in * np.arctan2(Y, X)
            s = rho - r_in
            th = theta(x)
            return np.stack([x, s * np.cos(th), spec.base_height + s * np.sin(th)], axis=-1)

        nodes = self.mesh.nodes
        eps = 1e-7
        r = P(nodes[:, 0], nodes[:, 1])
        rx = (P(nodes[:, 0] + eps, nodes[:, 1]) - P(nodes[:, 0] - eps, nodes[:, 1])) / (2 * eps)
        ry = (P(nodes[:, 0], nodes[:, 1] + eps) - P(nodes[:, 0], nodes[:, 1] - eps)) / (2 * eps)
        return np.stack([r, rx, ry], axis=1).ravel()

    def _bay_bulge(self, x):
        """Between rays, the design wave's deviation from the chord: an imperfection that buckles
        the excess outer-edge length out of plane (the flat state is a bifurcation point)."""
        spec = self.spec
        lam = spec.base_length / spec.waves
        design = np.deg2rad(spec.design_amplitude) * np.sin(-2 * np.pi * np.asarray(x) / lam)
        chord = np.interp(x, self.ray_x, np.deg2rad(spec.design_amplitude) * np.sin(-2 * np.pi * self.ray_x / lam))
        return design - chord

    # ---- the formed fin at rest: one deliberate branch ----------------------------------------
    def rest_angles(self) -> np.ndarray:
        """(N,) ray angles at rest [rad]: every ray at the gait's offset (amplitude zero)."""
        return np.full(self.spec.n_rays, np.deg2rad(self.spec.offset))

    def rest_bulge_angle(self) -> float:
        """Angle beta [rad] of the half-sine bulge theta = beta sin(pi (x - x_b) / l) per bay whose
        ruled surface makes the outer edge exactly as long as the sector's outer arc.

        With flat rays the inner arc r_in Phi is the straight base line L0 while the outer arc
        (r_in + w) Phi is longer: the excess w Phi, shared equally by the N - 1 bays of length
        l = L0 / (N - 1), must buckle out of the rays' plane. Solves
        Int_0^l sqrt(1 + (w beta pi / l cos(pi x / l))^2) dx = l + w Phi / (N - 1).
        """
        spec = self.spec
        l = spec.base_length / (spec.n_rays - 1)
        excess = spec.width * self.phi / (spec.n_rays - 1)

        def length_error(beta):
            k = spec.width * beta * np.pi / l
            return quad(lambda x: np.sqrt(1.0 + (k * np.cos(np.pi * x / l)) ** 2), 0.0, l, limit=200)[0] - l - excess

        return float(brentq(length_error, 0.0, 0.5 * np.pi, xtol=1e-12))

    def rest_guess(self) -> np.ndarray:
        """(n_global,) start guess of the formed fin at rest on the branch spec.rest_pattern: the
        ruled surface through the rays at rest with each bay bulged by +-rest_bulge_angle() towards
        its sign (a designed imperfection far larger than any round-off: the buckled branch is
        selected by the guess, not by the rounding of the solve)."""
        spec = self.spec
        l = spec.base_length / (spec.n_rays - 1)
        signs = np.asarray(spec.rest_pattern, dtype=float)
        beta = self.rest_bulge_angle()

        def bulge(x):
            x = np.asarray(x, dtype=float)
            bay = np.clip(np.floor(x / l).astype(np.int64), 0, spec.n_rays - 2)
            return signs[bay] * beta * np.sin(np.pi * (x - bay * l) / l)

        angles = self.rest_angles()
        q = self.scene.reference.copy()
        q[self.scene.body_slice(self.plate)] = self.ruled_surface_guess(angles, bulge)
        q[self.scene.prescribed] = self.scene.static_targets(0.0, {"ray_angles": angles})
        return q

    def buckle_offsets(self, q) -> np.ndarray:
        """(N - 1,) offset [m] of each bay's outer edge at mid-bay from the plane of the rays at
        rest (through the base line, spanned by e_X and the ray direction d(b)), along that plane's
        normal n = e_X x d = (0, -sin b, cos b): positive up for flat rays. The outer edge is
        interpolated linearly along the arc where mid-bay is not a node (odd n_per_bay)."""
        spec = self.spec
        b = np.deg2rad(spec.offset)
        normal = np.array([0.0, -np.sin(b), np.cos(b)])
        nodes = self.mesh.node_set("outer_arc")
        angle = np.arctan2(self.mesh.nodes[nodes, 1], self.mesh.nodes[nodes, 0])
        order = np.argsort(angle)
        edge = self.plate.positions(q[self.scene.body_slice(self.plate)], nodes[order])
        offset = (edge - np.array([0.0, 0.0, spec.base_height])) @ normal
        mid = (np.arange(spec.n_rays - 1) + 0.5) * self.phi / (spec.n_rays - 1)
        return np.interp(mid, angle[order], offset)

    def form_rest(self, guess: np.ndarray | None = None, settings: NewtonSettings | None = None) -> np.ndarray:
        """The formed fin at rest (all rays at the offset angle, the start of every gait's amplitude
        ramp) on the branch spec.rest_pattern. Returns (n_global,) coordinates of the scene.

        At rest the sector's excess outer length buckles each bay out of the rays' plane, up or
        down: 2^(N-1) branches, all stable for the paper-like fin and within a few per cent of
        each other in energy (docs/calibration.md). Continuing the rays from a wave pose down to
        rest crosses snap-throughs whose outcome rounding decides (seen: another branch under
        another OpenBLAS kernel set). So the branch is chosen, not found: Newton starts from
        `rest_guess()` (or `guess`), a state deep inside the requested branch's basin, and the
        converged state's buckle signs (`buckle_offsets`) are checked.

        Raises:
            FormationError: the solve converged on another branch (a bay flipped): the mesh or
                the rig cannot hold the requested pattern.
            ConvergenceError: the static solve failed.
        """
        pattern = self.spec.rest_pattern
        if guess is None and self._rest_form is not None:
            return self._rest_form.copy()
        settings = settings or NewtonSettings(rtol=1e-8, max_iterations=60, line_search="energy")
        q = self.rest_guess() if guess is None else np.array(guess, dtype=float)
        angles = self.rest_angles()
        # Overdamped pseudo-dynamics first: a descent of the energy from the guess, which stays in
        # the guess's well. Newton alone from the guess can jump wells: measured, all-down guesses
        # landed with one bay flipped on 1 of 8 (mesh, rig) pairs, and the alternating one on 1 of 8.
        q = self._relax(q, angles, angles, move_time=REST_RELAX_MOVE, settle_time=REST_RELAX_SETTLE, alpha=REST_RELAX_DAMPING, h_max=REST_RELAX_STEP)
        q = solve_static(self.scene, load_steps=1, settings=settings, q_start=q, extras={"ray_angles": angles}).final.q
        offsets = self.buckle_offsets(q)
        found = tuple(int(np.sign(o)) for o in offsets)
        if found != tuple(pattern):
            flipped = [k + 1 for k, (a, b) in enumerate(zip(found, pattern)) if a != b]
            raise FormationError(
                f"the formed fin at rest is not on the requested branch: bay(s) {flipped} buckled to the other side "
                f"(requested signs {list(pattern)}, found {list(found)}, mid-bay offsets {np.round(1e3 * offsets, 2).tolist()} mm); "
                f"the mesh ({self.spec.n_radial} x {self.spec.n_per_bay} per bay) or the rig cannot hold this pattern",
                requested=pattern, found=found, offsets=offsets,
            )
        if guess is None:
            self._rest_form = q.copy()
        return q

    def form(self, amplitude_deg: float | None = None, psi: float = 0.0, load_steps: int = 4, settings: NewtonSettings | None = None) -> np.ndarray:
        """The formed fin: static equilibrium of the sector mounted on the rays at a wave pose.

        Amplitude zero is the rest pose (`form_rest`: one chosen branch, checked). Other
        amplitudes, 0..45 deg: the design-amplitude pose is solved from the ruled-surface guess
        (which is close to the sector's own developed shape there), then the ray angles are
        continued to the requested pose (the static solver cuts the continuation steps as needed).
        Returns (n_global,) coordinates of the scene.
        """
        spec = self.spec
        A = spec.amplitude if amplitude_deg is None else float(amplitude_deg)
        if A == 0.0:
            return self.form_rest(settings=settings)
        # The energy line search: from the ruled-surface guess the full Newton steps overshoot the
        # buckled wave (measured: diverges without it, 67 iterations with it at 30 deg).
        settings = settings or NewtonSettings(rtol=1e-8, max_iterations=60, line_search="energy")
        design_angles = self.wave_angles(spec.design_amplitude, psi)
        key = float(psi)
        if key not in self._design_forms:
            q = self.scene.reference.copy()
            q[self.scene.body_slice(self.plate)] = self.ruled_surface_guess(design_angles)
            extras = {"ray_angles": design_angles}
            q[self.scene.prescribed] = self.scene.static_targets(0.0, extras)
            try:
                sol = solve_static(self.scene, load_steps=1, settings=settings, q_start=q, extras=extras)
            except (ConvergenceError, SingularSystemError):
                # Newton from the guess met a singular or diverging iterate (seen for some base
                # heights: the guess differs by round-off): let the plate settle first.
                q = self._relax(q, design_angles, design_angles, move_time=0.1, settle_time=1.0)
                sol = solve_static(self.scene, load_steps=1, settings=settings, q_start=q, extras=extras)
            self._design_forms[key] = sol.final.q
        q = self._design_forms[key].copy()
        target = self.wave_angles(A, psi)
        if np.allclose(target, design_angles):
            return q
        try:
            sol = solve_static(self.scene, load_steps=load_steps, settings=settings, q_start=q, extras={"ray_angles": target})
            return sol.final.q
        except (ConvergenceError, SingularSystemError):
            # A limit point on the static path (the buckled pattern snaps): pass it dynamically.
            q = self._relax(q, design_angles, target)
            sol = solve_static(self.scene, load_steps=1, settings=settings, q_start=q, extras={"ray_angles": target})
            return sol.final.q

    def _relax(self, q, start_angles, target_angles, move_time: float = 0.5, settle_time: float = 1.0, alpha: float = 30.0, h_max: float = 5e-3):
        """Heavily damped pseudo-dynamics: move the rays smoothly from start to target angles,
        then let the plate settle (mass damping alpha [1/s], steps up to h_max [s]); returns the
        relaxed coordinates."""
        from physics.effects.springs import MassDamping
        from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

        relax_scene = Scene(self.scene.bodies, self.scene.effects + [MassDamping([self.plate], alpha)], ties=self.ties)
        extras = {"ray_path": (0.0, move_time, np.asarray(start_angles, float), np.asarray(target_angles, float))}
        integ = GeneralizedAlpha(relax_scene, IntegratorSettings(rho_inf=0.5, h_max=h_max, h_min=1e-6, rtol=1e-6, atol=1e-9))
        state = integ.initial_state(q=q, extras=extras, h=min(2e-3, h_max))
        state = integ.advance(state, move_time + settle_time)
        return state.q

    # ---- measurements -----------------------------------------------------------------------
    def initial_extras(self, t: float = 0.0) -> dict:
        return {"rays": self.kinematics.initial_extras(t)}

    def ray_reactions(self, q, v, qdd, t, extras, forces=None):
        """(N, 9) generalised forces the plate exerts back on each ray's coordinates (T^T R) [N, N m],
        and the force evaluation (None if `forces` was given).

        forces: optional (n_global,) Scene.evaluate residual at (q, v, t) already at hand (the
        integrator's last_residual of a state it just returned), which saves the evaluation.
        """
        sc = self.scene
        ev = None
        if forces is None:
            ev = sc.evaluate(EvaluationContext(sc, q, v, t, 1.0, extras), want_tangent=False)
            forces = ev.residual
        indptr, indices, data, coordinates = self._tie_mass
        inertia, residual = np.empty(coordinates.size), np.empty(coordinates.size)
        dynamic_residual(indptr, indices, data, qdd, forces, coordinates, inertia, residual)  # f + M qdd at the tied rows
        out = np.empty((len(self.ties), 9))
        tied_reactions(self._tie_T, residual, self._tie_ray, out)
        return out, ev

    def measure(self, state) -> dict:
        """Named measurements at a dynamic state (docs/formulation.md, eqs. (6.7)-(6.8))."""
        sc = self.scene
        reactions, ev = self.ray_reactions(state.q, state.v, state.qdd, state.t, state.extras)
        if "ray_angles" in state.extras:
            theta = np.asarray(state.extras["ray_angles"], float)
            dtheta = np.zeros_like(theta)
        else:
            theta, dtheta, _, psi = self.ray_angles(state.extras["rays"], state.t)
        ddir = np.stack([np.zeros_like(theta), -np.sin(theta), np.cos(theta)], axis=1)
        torque = np.einsum("ij,ij->i", reactions[:, 3:6], ddir)
        ctx = EvaluationContext(sc, state.q, state.v, state.t, 1.0, state.extras)
        qp = state.q[sc.body_slice(self.plate)]
        out = {
            "ray_angle": theta,
            "ray_rate": dtheta,
            "ray_torque": torque,
            "ray_power": torque * dtheta,
            "base_force": reactions[:, 0:3].sum(axis=0),
            "kinetic_energy": sc.kinetic_energy(state.v),
            "strain_energy": ev.strain_energy,
            "gravity_energy": self.gravity.potential_energy(ctx) if self.spec.gravity > 0 else 0.0,
        }
        for name, node in self.markers.items():
            out[f"marker/{name}"] = qp[9 * node : 9 * node + 3].copy()
        out.update(sc.measurements(ctx))
        return out

    def outer_edge(self, q) -> np.ndarray:
        """(n, 3) outer-edge node positions ordered along the base [m]."""
        nodes = self.mesh.node_set("outer_arc")
        ang = np.arctan2(self.mesh.nodes[nodes, 1], self.mesh.nodes[nodes, 0])
        return self.plate.positions(q[self.scene.body_slice(self.plate)], nodes[np.argsort(ang)])
