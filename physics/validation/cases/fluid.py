"""Water on a plate: the resistive-force drag effect (physics.effects.fluid) against its closed
forms, its tangent against finite differences, and the tethered fin swimming (docs/validation.md,
"Water").
"""

from __future__ import annotations

import math

import numpy as np

from physics.bodies.plate import Plate
from physics.effects.base import EvaluationContext
from physics.effects.fluid import ResistiveDrag, Water
from physics.materials import NeoHookean
from physics.mesh import rectangle_mesh
from physics.scene import Scene
from physics.validation.registry import Metric, register

RHO = 1000.0
CN, CT = 2.0, 0.05
LENGTH, WIDTH = 0.2, 0.1  # [m]


def _plate(nx: int = 4, ny: int = 2):
    plate = Plate(rectangle_mesh(LENGTH, WIDTH, nx, ny, pattern="crossed"), NeoHookean(5e5), 0.002, 1200.0)
    return plate


def _rigid_state(plate, velocity_of):
    """(q, v) of the flat plate at rest position with nodal velocities velocity_of(xy) (N, 3) and
    slope rates consistent with a rigid motion given by the same field's gradient."""
    nodes = plate.mesh.nodes
    q = np.zeros((nodes.shape[0], 9))
    q[:, 0:2] = nodes
    q[:, 3] = 1.0  # r_x = e_x
    q[:, 7] = 1.0  # r_y = e_y
    v = np.zeros_like(q)
    vel, grad_x, grad_y = velocity_of(nodes)
    v[:, 0:3], v[:, 3:6], v[:, 6:9] = vel, grad_x, grad_y
    return q.ravel(), v.ravel()


def _evaluate(effect, scene, q, v):
    f = np.zeros(scene.n_coordinates)
    effect.evaluate(EvaluationContext(scene, q, v), f, False)
    return f


@register(
    "drag-plate-translation",
    f"a {LENGTH:g} x {WIDTH:g} m plate translating normal to itself at U = 0.5 m/s, then along itself, in water (rho {RHO:g}, C_n {CN:g}, C_t {CT:g})",
    "resistive drag: normal 1/2 rho C_n U^2 A = 5 N, tangential 1/2 rho C_t U^2 A = 0.125 N, exact; tolerance 1e-12 relative (round-off)",
)
def drag_plate_translation() -> list[Metric]:
    plate = _plate()
    scene = Scene([plate])
    drag = ResistiveDrag(plate, Water(RHO), CN, CT)
    area = LENGTH * WIDTH
    out = []
    U = 0.5
    for label, direction, coefficient in (("normal", np.array([0.0, 0.0, 1.0]), CN), ("tangential", np.array([1.0, 0.0, 0.0]), CT)):
        q, v = _rigid_state(plate, lambda xy: (np.tile(U * direction, (xy.shape[0], 1)), np.zeros((xy.shape[0], 3)), np.zeros((xy.shape[0], 3))))
        f = _evaluate(drag, scene, q, v).reshape(-1, 9)
        total = f[:, 0:3].sum(axis=0)  # the position coordinates carry the resultant (partition of unity)
        ref = 0.5 * RHO * coefficient * U * U * area
        out.append(Metric.relative(f"{label} translation: drag against the motion [N]", float(-total @ direction), ref, 1e-12))
        out.append(Metric.bound(f"{label} translation: resultant off the motion's axis [N]", float(np.linalg.norm(total + ref * direction)), 1e-12 * ref))
    return out


@register(
    "drag-plate-rotation",
    f"a {LENGTH:g} x {WIDTH:g} m plate rotating about its edge x = 0 (the Y axis) at omega = 3 rad/s in water (rho {RHO:g}, C_n {CN:g})",
    "resistive drag of a rotating plate: moment about the edge Int 1/2 rho C_n (omega x)^2 x b dx = rho C_n omega^2 b L^4 / 8, opposing the rotation; tolerance 1 %",
)
def drag_plate_rotation() -> list[Metric]:
    plate = _plate(8, 2)
    scene = Scene([plate])
    drag = ResistiveDrag(plate, Water(RHO), CN, 0.0)
    omega = 3.0
    e = np.array([0.0, 1.0, 0.0])  # rotation axis through the origin
    # v = omega e x r at z = 0: (0, 0, -omega x); the slope rates omega e x r_x, omega e x r_y.
    q, v = _rigid_state(plate, lambda xy: (
        omega * np.cross(e, np.column_stack([xy, np.zeros(len(xy))])),
        np.tile(omega * np.cross(e, [1.0, 0.0, 0.0]), (len(xy), 1)),
        np.tile(omega * np.cross(e, [0.0, 1.0, 0.0]), (len(xy), 1)),
    ))
    f = _evaluate(drag, scene, q, v)
    # The moment is the generalised force's work per unit rotation: Q . dq/dtheta, with dq/dtheta
    # = e x r for positions and e x r_s for slopes (the rigid rotation's coordinate rates / omega).
    moment = float(f @ (v / omega))
    ref = RHO * CN * omega**2 * WIDTH * LENGTH**4 / 8.0
    return [Metric.relative("moment about the edge, opposing the rotation [N m]", -moment, ref, 0.01)]


@register(
    "drag-tangent",
    "the drag effect's tangent (-dQ/dq, -dQ/dv by complex steps) on a bent, stretched plate moving obliquely in a current, half submerged",
    "central finite differences of the generalised force (step 1e-6 relative); tolerance 1e-6 of the largest entry",
)
def drag_tangent() -> list[Metric]:
    plate = _plate(3, 2)
    scene = Scene([plate])
    drag = ResistiveDrag(plate, Water(RHO, level=0.004, current=(0.1, -0.05, 0.0)), CN, CT, buoyancy=True)
    rng = np.random.default_rng(3)
    nodes = plate.mesh.nodes
    q = np.zeros((nodes.shape[0], 9))
    q[:, 0] = 1.05 * nodes[:, 0]
    q[:, 1] = nodes[:, 1]
    q[:, 2] = 0.04 * nodes[:, 0] ** 2 / LENGTH  # bent: the points cross the level at z = 0.004 m
    q[:, 3:6] = [1.05, 0.0, 0.0]
    q[:, 5] = 0.08 * nodes[:, 0] / LENGTH
    q[:, 7] = 1.0
    q = q.ravel() + 1e-4 * rng.standard_normal(q.size)
    v = rng.uniform(-0.5, 0.5, q.size)
    [(K, D)] = drag.evaluate(EvaluationContext(scene, q, v), np.zeros(scene.n_coordinates), True)
    dofs = drag.coupling(scene)[0]
    E = dofs.shape[0]
    e, ed = q[dofs].reshape(E, 9, 3), v[dofs].reshape(E, 9, 3)
    out = []
    for label, block, vary_q in (("-dQ/dq", K, True), ("-dQ/dv", D, False)):
        fd = np.empty_like(block)
        for k in range(27):
            a, c = divmod(k, 3)
            base = e if vary_q else ed
            h = 1e-6 * np.maximum(1.0, np.abs(base[:, a, c]))  # per element
            plus, minus = base.copy(), base.copy()
            plus[:, a, c] += h
            minus[:, a, c] -= h
            Qp = drag.element_forces(plus, ed) if vary_q else drag.element_forces(e, plus)
            Qm = drag.element_forces(minus, ed) if vary_q else drag.element_forces(e, minus)
            fd[:, :, k] = -(Qp - Qm) / (2.0 * h[:, None])
        out.append(Metric.bound(f"{label}: largest difference to central finite differences / largest entry", float(np.abs(fd - block).max() / np.abs(block).max()), 1e-6))
    wet = drag.measurements(EvaluationContext(scene, q, v))["wetted_fraction"]
    out.append(Metric.at_least("share of the plate below the level (the case crosses it; at least 0.2)", wet, 0.2))
    out.append(Metric.bound("share of the plate below the level (at most 0.8)", wet, 0.8))
    return out


AM_LENGTH, AM_WIDTH, AM_THICKNESS, AM_DENSITY = 0.1, 0.05, 0.002, 1200.0  # the added-mass plate [m, kg/m^3]
AM_PER_AREA = math.pi * RHO * AM_WIDTH / 4.0  # strip theory: pi/4 rho b^2 per length, over the width [kg/m^2]


def _added_mass_plate(nx: int, shear_modulus: float = 5e7):
    return Plate(rectangle_mesh(AM_LENGTH, AM_WIDTH, nx, 1, pattern="crossed"), NeoHookean(shear_modulus), AM_THICKNESS, AM_DENSITY)


def cantilever_frequency(added_mass: float, t_end: float, step: float = 5e-4) -> float:
    """The first bending frequency [Hz] of a clamped 0.1 x 0.05 m plate (4 x 1 cells, G 5e7 Pa) in
    free vibration from a small first-mode-like velocity, in water that adds `added_mass`
    [kg/m^2] (no drag) or none: the mean period of the tip's downward zero crossings over t_end."""
    from physics.boundary import Fix
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    plate = _added_mass_plate(4)
    held = Fix(plate, plate.mesh.node_set("left"), ["x", "y", "z", "x_x", "y_x", "z_x", "x_y", "y_y", "z_y"])
    effects = [ResistiveDrag(plate, Water(RHO), 0.0, 0.0, added_mass=added_mass)] if added_mass > 0.0 else []
    scene = Scene([plate], effects, [held])
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=1.0, h_max=step, h_min=step * 1e-4))
    x = plate.mesh.nodes[:, 0] / AM_LENGTH
    v = np.zeros((plate.mesh.n_nodes, 9))
    v[:, 2], v[:, 5] = 1e-3 * x**2, 2e-3 * x / AM_LENGTH  # w_dot and its slope z_x
    tip = int(scene.body_slice(plate).start + 9 * int(np.atleast_1d(plate.mesh.nodes_near((AM_LENGTH, 0.0)))[0]) + 2)
    rows = []
    ga.advance(ga.initial_state(v=v.ravel(), h=step), t_end, on_step=lambda st: rows.append((st.t, st.q[tip])))
    t, w = np.array(rows).T
    down = [t[i] - w[i] * (t[i + 1] - t[i]) / (w[i + 1] - w[i]) for i in range(len(w) - 1) if w[i] > 0.0 >= w[i + 1]]
    if len(down) < 2:
        raise RuntimeError(f"the cantilever crossed its rest position {len(down)} time(s) downward in {t_end} s: too short to measure a period")
    return 1.0 / float(np.mean(np.diff(down)))


@register(
    "added-mass",
    f"added mass m_a = pi rho b / 4 = {AM_PER_AREA:.2f} kg/m^2 on a {AM_LENGTH:g} x {AM_WIDTH:g} m rubber plate ({AM_DENSITY * AM_THICKNESS:g} kg/m^2): falling flat in water, and a clamped one vibrating in water and in air",
    "rigid translation: a = F / (m + m_a A), exact (tolerance 1e-9 relative); small transverse vibration of a flat plate: "
    "f_wet / f_dry = sqrt(rho_s t / (rho_s t + m_a)) (the added mass is the plate's own transverse mass times m_a / (rho_s t)); tolerance 1 %",
)
def added_mass_case() -> list[Metric]:
    from physics.effects.loads import Gravity
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    plate = _added_mass_plate(4, 5e5)
    scene = Scene([plate], [Gravity([plate]), ResistiveDrag(plate, Water(RHO), 0.0, 0.0, added_mass=AM_PER_AREA)])
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=1e-3, h_min=1e-7))
    start = ga.initial_state(h=1e-3)
    mass = AM_DENSITY * AM_THICKNESS
    a_ref = -9.81 * mass / (mass + AM_PER_AREA)
    z = scene.body_slice(plate)
    fall = ga.advance(start, 0.2)
    ratio_ref = math.sqrt(mass / (mass + AM_PER_AREA))
    ratio = cantilever_frequency(AM_PER_AREA, 1.0) / cantilever_frequency(0.0, 0.25)
    return [
        Metric.relative("falling flat: initial acceleration [m/s^2]", float(start.qdd[z][2::9].mean()), a_ref, 1e-9),
        Metric.relative("falling flat: drop after 0.2 s [m]", float(fall.q[z][2::9].mean()), 0.5 * a_ref * 0.2**2, 1e-9),
        Metric.relative("clamped plate: first bending frequency in water / in air", ratio, ratio_ref, 0.01),
    ]


def swimming_thrust(frequency: float, periods: float = 2.0, n_radial: int = 4, n_per_bay: int = 2) -> float:
    """Mean X force [N] of the water on the tethered fin (no ground, fully submerged) over the last
    period of `periods` periods of the nominal travelling wave (30 deg, 90 deg lag) at `frequency`."""
    from physics.fin import Fin, FinSpec
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    spec = FinSpec(n_radial=n_radial, n_per_bay=n_per_bay, frequency=frequency, amplitude=30.0, ramp_periods=0.5, base_height=0.5, quadrature="gauss3", marker_positions=(("M", 1.0),))
    made = {}

    def water(fin):
        made["drag"] = ResistiveDrag(fin.plate, Water(RHO), CN, CT, quadrature="gauss3")
        return made["drag"]

    fin = Fin(spec, extra_effects=[water])
    formed = Fin(spec).form(0.0)  # formed at rest in air (the same coordinates; drag needs motion)
    integ = GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=0.8, h_max=0.01 / frequency, h_min=1e-6, newton="per-step", rtol=1e-4))
    state = integ.initial_state(q=formed, extras=fin.initial_extras(), h=0.01 / frequency)
    period = 1.0 / frequency
    samples = []

    def record(s):
        if s.t > (periods - 1.0) * period:
            samples.append((s.t, made["drag"].measurements(EvaluationContext(fin.scene, s.q, s.v, s.t, 1.0, s.extras))["force"][0]))

    integ.advance(state, periods * period, on_step=record)
    t, fx = np.array(samples).T
    return float(np.trapezoid(fx, t) / (t[-1] - t[0]))


@register(
    "swimming-sanity",
    "the tethered fin (4 x 2 mesh) under water, off the ground, nominal travelling wave at 0.5 and 1 Hz: the mean X force of the water over the second period",
    "resistive theory: the thrust points against the wave's travel (the wave runs toward +X, from ray 1 to ray 5: thrust along -X) and, the drag being quadratic in speed, grows about as f^2 (a ratio of 4 for the same kinematics; the rubber's deformation changes with frequency, so a range 2-6 is accepted)",
)
def swimming_sanity() -> list[Metric]:
    slow, fast = swimming_thrust(0.5), swimming_thrust(1.0)
    return [
        Metric.at_least("thrust at 1 Hz along -X [N]", -fast, 1e-6),
        Metric.at_least("thrust at 0.5 Hz along -X [N]", -slow, 1e-6),
        Metric.at_least("thrust ratio 1 Hz / 0.5 Hz (at least 2)", fast / slow, 2.0),
        Metric.bound("thrust ratio 1 Hz / 0.5 Hz (at most 6)", fast / slow, 6.0),
    ]
