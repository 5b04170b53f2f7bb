"""Ground contact with Coulomb friction against analytic rigid-body results (docs/validation.md,
"Frictional contact").

The slider is a point mass (the analytic case is a particle); the treadmill block is a free full
reference node resting on four corner points, so the rigid-body slave points are exercised too.
Penalties are the paper-like fin's (1e7 N/m^3 per unit area); the slider's contact area makes the
penetration 0.1 mm. Normal and tangential damping are set to critical for the point's mass so the
stick spring settles instead of ringing against the friction limit.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from physics.bodies.reference_node import PointMass, ReferenceNode
from physics.effects.base import EvaluationContext
from physics.effects.contact import GroundContact, Plane, body_points
from physics.effects.friction import STICK
from physics.effects.loads import Gravity
from physics.effects.terrain import FrictionField, FrictionPatch
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.scene import Scene
from physics.validation.registry import Metric, register

G = 9.81
MU = 0.6
SLOPE = 15.0
SPEED = 2.5
MASS = 1.0
AREA = 0.01  # slider footprint [m^2]
PENALTY = 1e7  # per unit area [N/m^3]
STEP = 1e-3  # [s]


def _critical(mass: float, area: float) -> float:
    """Critical damping per unit area of a point of `mass` on the penalty spring [N s/m^3]."""
    return 2.0 * math.sqrt(PENALTY * area * mass) / area


def slider_scene(slope_deg: float, mu_s: float = MU, mu_k: float | None = None):
    """A point mass resting on an incline at its equilibrium penetration.

    Returns (scene, body, tangent (3,) up-slope unit vector, start position (3,)).
    """
    plane = Plane.incline(slope_deg)
    n = np.asarray(plane.normal)
    a = math.radians(slope_deg)
    tangent = np.array([math.cos(a), 0.0, math.sin(a)])
    penetration = MASS * G * math.cos(a) / (PENALTY * AREA)
    start = -penetration * n
    body = PointMass(MASS, position=tuple(start), name="slider")
    c = _critical(MASS, AREA)
    contact = GroundContact(plane, body_points(body, None, AREA), PENALTY, mu_s=mu_s, mu_k=mu_k, normal_damping=c, tangential_damping=c, name="ground")
    scene = Scene([body], [Gravity([body], (0.0, 0.0, -G)), contact])
    return scene, body, tangent, start


def run_slider(slope_deg: float, speed: float, t_end: float, step: float = STEP, mu_s: float = MU):
    """Integrate the slider launched along the slope at `speed` (up if > 0) [m/s].

    At rest (speed 0) the slider starts in equilibrium: its stick spring already carries the
    down-slope weight (up to mu N), as for a body that has been lying there; without that preload
    the weight would hit an unloaded spring at once and the transient alone could break it loose.
    Returns arrays t, s (position along the slope from the start) [m], s_dot [m/s], and the
    contact state per step.
    """
    scene, _, tangent, start = slider_scene(slope_deg, mu_s)
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=step, h_min=step * 1e-4))
    extras = None
    if speed == 0.0:
        contact = scene.effects[1]
        a = math.radians(slope_deg)
        preload = MASS * G * min(math.sin(a), mu_s * math.cos(a))  # [N]
        extras = scene.with_history(EvaluationContext(scene, start.copy()))
        history = extras[contact.history_key]
        shift = preload / (PENALTY * AREA) * tangent  # the anchor sits up-slope of the point
        extras[contact.history_key] = replace(history, anchor=history.anchor + shift)
    state = ga.initial_state(v=speed * tangent, h=step, extras=extras)
    rows = [(0.0, 0.0, speed, 0)]

    def record(s):
        rows.append((s.t, float((s.q - start) @ tangent), float(s.v @ tangent), int(s.extras["contact/ground"].state[0])))

    ga.advance(state, t_end, on_step=record)
    r = np.array(rows)
    return r[:, 0], r[:, 1], r[:, 2], r[:, 3].astype(int)


def stop_accuracy(tangential_scale: float = 1.0, step: float = STEP, t_end: float = 1.3, stick_recovery: float | None = None, mass: float = MASS, damping_ratio: float = 1.0) -> dict:
    """The incline slider of `mass` [kg] launched up (SLOPE, MU, SPEED) with k_T =
    tangential_scale k_N, dampers at damping_ratio of critical for the mass (scaled with k_T),
    time step `step` [s] and the ground contact's stick recovery (None: its default):
    {interpolated_stop_error, final_error, max_error_after_stop [m] against the exact Coulomb
    stop, steps, cpu_s}."""
    import time

    from physics.effects.contact import STICK_RECOVERY

    plane = Plane.incline(SLOPE)
    a = math.radians(SLOPE)
    tangent = np.array([math.cos(a), 0.0, math.sin(a)])
    start = -mass * G * math.cos(a) / (PENALTY * AREA) * np.asarray(plane.normal)
    body = PointMass(mass, position=tuple(start), name="slider")
    c = damping_ratio * _critical(mass, AREA)
    recovery = STICK_RECOVERY if stick_recovery is None else stick_recovery
    contact = GroundContact(plane, body_points(body, None, AREA), PENALTY, PENALTY * tangential_scale, mu_s=MU, normal_damping=c, tangential_damping=c * math.sqrt(tangential_scale), name="ground", stick_recovery=recovery)
    scene = Scene([body], [Gravity([body], (0.0, 0.0, -G)), contact])
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=step, h_min=step * 1e-4))
    rows = []
    began = time.process_time()
    ga.advance(ga.initial_state(v=SPEED * tangent, h=step), t_end, on_step=lambda st: rows.append((st.t, float((st.q - start) @ tangent), float(st.v @ tangent))))
    cpu = time.process_time() - began
    t, s, sd = np.array(rows).T
    t_stop, s_stop = stop_event(t, s, sd)
    exact = analytic_stop(SLOPE, SPEED)[1]
    after = t >= t_stop
    return {"interpolated_stop_error": s_stop - exact, "final_error": s[-1] - exact, "max_error_after_stop": float(np.max(np.abs(s[after] - exact))), "steps": len(rows), "cpu_s": cpu}


def stop_event(t, s, sd):
    """(time, position) where the slope velocity first changes sign, linearly interpolated."""
    k = int(np.flatnonzero(np.sign(sd[1:]) != np.sign(sd[0]))[0]) + 1
    w = sd[k - 1] / (sd[k - 1] - sd[k])
    return t[k - 1] + w * (t[k] - t[k - 1]), s[k - 1] + w * (s[k] - s[k - 1])


def analytic_stop(slope_deg: float, speed: float, mu: float = MU):
    """(stop time, distance) of a particle launched along a slope (up if speed > 0)."""
    a = math.radians(slope_deg)
    decel = G * (math.sin(a) + mu * math.cos(a)) if speed > 0 else G * (mu * math.cos(a) - math.sin(a))
    return abs(speed) / decel, speed * abs(speed) / (2.0 * decel)


@register(
    "incline-slider",
    f"particle on a {SLOPE:g} deg slope, mu = {MU:g}, launched up and down at {SPEED:g} m/s; penalty {PENALTY:g} N/m^3, h = {STEP:g} s",
    "analytic Coulomb sliding of a particle (up: stops at 0.3040 s after 0.3800 m, down: at 0.7946 s after 0.9932 m); tolerances 1 %, drift 0.1 mm, rest at the stop 1 um",
)
def incline_slider() -> list[Metric]:
    out = []
    for label, speed, t_end in (("up", SPEED, 0.3040 + 1.05), ("down", -SPEED, 0.7946 + 0.3)):
        t, s, sd, state = run_slider(SLOPE, speed, t_end)
        t_stop, s_stop = stop_event(t, s, sd)
        ref_t, ref_s = analytic_stop(SLOPE, speed)
        out.append(Metric.relative(f"{label}: stop time [s]", t_stop, ref_t, 0.01))
        out.append(Metric.relative(f"{label}: distance to the stop [m]", abs(s_stop), abs(ref_s), 0.01))
        if label == "up":
            after = t >= t_stop
            drift = float(np.max(np.abs(s[after] - s_stop)))
            out.append(Metric.bound("up: max drift over the second after the stop [m]", drift, 1e-4))
            out.append(Metric.bound("up: rest 1 s after the stop - exact stop [m]", abs(s[-1] - ref_s), 1e-6))
            out.append(Metric.at_least("up: fraction of steps sticking after the stop", float(np.mean(state[t >= t_stop + 0.05] == STICK)), 1.0))
    return out


THRESHOLD_MARGIN = 1.0  # degrees below/above atan(mu)


@register(
    "stick-threshold",
    f"particle at rest on slopes atan(mu) -+ {THRESHOLD_MARGIN:g} deg (mu = {MU:g}) for 1 s",
    "Coulomb: sticks iff tan(slope) <= mu; sliding acceleration g (sin - mu cos); tolerance 2 %, stick drift 0.1 mm",
)
def stick_threshold() -> list[Metric]:
    critical = math.degrees(math.atan(MU))
    t, s, _, state = run_slider(critical - THRESHOLD_MARGIN, 0.0, 1.0)
    out = [
        Metric.bound(f"{critical - THRESHOLD_MARGIN:.2f} deg: max displacement over 1 s [m]", float(np.max(np.abs(s))), 1e-4),
        Metric.at_least(f"{critical - THRESHOLD_MARGIN:.2f} deg: fraction of steps sticking", float(np.mean(state[1:] == STICK)), 1.0),
    ]
    slope = critical + THRESHOLD_MARGIN
    t, s, _, _ = run_slider(slope, 0.0, 1.0)
    # Fit s = s0 + v0 t + a t^2 / 2 after the first 0.1 s (the stick spring's release transient).
    m = t >= 0.1
    coeffs = np.polyfit(t[m], s[m], 2)
    a_ref = G * (math.sin(math.radians(slope)) - MU * math.cos(math.radians(slope)))
    out.append(Metric.relative(f"{slope:.2f} deg: sliding acceleration (down-slope) [m/s^2]", -2.0 * coeffs[0], a_ref, 0.02))
    return out


PATCH_MU = (0.2, 0.6)  # before and beyond the patch edge
PATCH_EDGE = 0.5  # [m] along +X from the start
PATCH_SPEED = 2.0  # [m/s]


def patch_slider_exact(v0: float = PATCH_SPEED, edge: float = PATCH_EDGE, mu=PATCH_MU):
    """(time at the edge, speed there, stop time, stop distance) of a particle launched at v0 on a
    flat floor with mu[0] up to x = edge and mu[1] beyond (Coulomb: deceleration mu g)."""
    a1, a2 = mu[0] * G, mu[1] * G
    v_edge = math.sqrt(v0 * v0 - 2.0 * a1 * edge)
    t_edge = (v0 - v_edge) / a1
    return t_edge, v_edge, t_edge + v_edge / a2, edge + v_edge * v_edge / (2.0 * a2)


def run_patch_slider(step: float = STEP):
    """The particle of patch_slider_exact on a GroundContact with a FrictionField (a strip of
    mu[1] from x = edge on); returns arrays t, x [m], x_dot [m/s] per step."""
    penetration = MASS * G / (PENALTY * AREA)
    body = PointMass(MASS, position=(0.0, 0.0, -penetration), name="slider")
    c = _critical(MASS, AREA)
    field = FrictionField(PATCH_MU[0], (FrictionPatch.strip_x(PATCH_EDGE, math.inf, PATCH_MU[1]),))
    contact = GroundContact(Plane(), body_points(body, None, AREA), PENALTY, normal_damping=c, tangential_damping=c, name="ground", friction_field=field)
    scene = Scene([body], [Gravity([body], (0.0, 0.0, -G)), contact])
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=step, h_min=step * 1e-4))
    rows = [(0.0, 0.0, PATCH_SPEED)]
    ga.advance(ga.initial_state(v=(PATCH_SPEED, 0.0, 0.0), h=step), 0.8, on_step=lambda s: rows.append((s.t, float(s.q[0]), float(s.v[0]))))
    r = np.array(rows)
    return r[:, 0], r[:, 1], r[:, 2]


@register(
    "friction-patch-slider",
    f"particle launched at {PATCH_SPEED:g} m/s on a flat floor whose friction field is mu = {PATCH_MU[0]:g} up to x = {PATCH_EDGE:g} m and {PATCH_MU[1]:g} beyond (a FrictionField strip); penalty {PENALTY:g} N/m^3, h = {STEP:g} s",
    "piecewise-exact Coulomb sliding: deceleration mu g in each region, the speed at the edge from v^2 = v0^2 - 2 mu g x, stop at 0.5343 s after 0.6731 m; tolerances 1 %",
)
def friction_patch_slider() -> list[Metric]:
    t, x, xd = run_patch_slider()
    t_edge, _, t_stop_ref, x_stop_ref = patch_slider_exact()
    t_stop, x_stop = stop_event(t, x, xd)
    # Decelerations: slopes of x_dot(t) inside each region, clear of the edge and of the stop by 30 ms.
    before = (t > 0.03) & (t < t_edge - 0.03)
    beyond = (t > t_edge + 0.03) & (t < t_stop - 0.03)
    return [
        Metric.relative(f"deceleration before the edge (mu {PATCH_MU[0]:g}) [m/s^2]", -float(np.polyfit(t[before], xd[before], 1)[0]), PATCH_MU[0] * G, 0.01),
        Metric.relative(f"deceleration beyond the edge (mu {PATCH_MU[1]:g}) [m/s^2]", -float(np.polyfit(t[beyond], xd[beyond], 1)[0]), PATCH_MU[1] * G, 0.01),
        Metric.relative("stop time [s]", t_stop, t_stop_ref, 0.01),
        Metric.relative("distance to the stop [m]", x_stop, x_stop_ref, 0.01),
    ]


BELT_SPEED = 0.5  # [m/s]
BLOCK = (0.1, 0.1, 0.05)  # block edge lengths [m]


def treadmill_scene(mu: float = MU):
    """A 1 kg box (full reference node at its centre) resting on four corner points on a belt
    moving along +X. Returns (scene, block)."""
    lx, ly, lz = BLOCK
    inertia = MASS / 12.0 * np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])
    area = lx * ly / 4.0
    penetration = MASS * G / (PENALTY * lx * ly)
    block = ReferenceNode("full", mass=MASS, inertia=inertia, position=(0.0, 0.0, 0.5 * lz - penetration), name="block")
    corners = np.array([[sx * lx / 2, sy * ly / 2, -lz / 2] for sx in (-1, 1) for sy in (-1, 1)])
    c = _critical(MASS / 4.0, area)
    belt = Plane(velocity=(BELT_SPEED, 0.0, 0.0))
    contact = GroundContact(belt, body_points(block, corners, area), PENALTY, mu_s=mu, normal_damping=c, tangential_damping=c, name="belt")
    return Scene([block], [Gravity([block], (0.0, 0.0, -G)), contact]), block


@register(
    "treadmill-carry",
    f"a box at rest on a belt starting at {BELT_SPEED:g} m/s (mu = {MU:g}): slips, then sticks and is carried",
    "Coulomb: slips with acceleration mu g until it reaches the belt speed at t = v / (mu g), then moves with the belt; tolerances 2 % (time), 0.1 % (speed)",
)
def treadmill_carry() -> list[Metric]:
    scene, block = treadmill_scene()
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=STEP, h_min=STEP * 1e-4))
    state = ga.initial_state(h=STEP)
    rows = []

    def record(s):
        h = s.extras["contact/belt"]
        rows.append((s.t, s.q[0], s.v[0], np.all(h.state == STICK), s.q[2]))

    ga.advance(state, 0.6, on_step=record)
    r = np.array(rows)
    t, x, vx, stick = r[:, 0], r[:, 1], r[:, 2], r[:, 3].astype(bool)
    t_ref = BELT_SPEED / (MU * G)
    # Time the block reaches the belt speed: the first step where it is within 0.1 % of it.
    k = int(np.flatnonzero(vx >= BELT_SPEED * (1.0 - 1e-3))[0])
    late = t >= 0.3
    return [
        Metric.relative("time to reach the belt speed [s]", float(t[k]), t_ref, 0.02),
        Metric.relative("mean block speed while carried (0.3-0.6 s) [m/s]", float(np.mean(vx[late])), BELT_SPEED, 1e-3),
        Metric.at_least("fraction of steps with every corner sticking (0.3-0.6 s)", float(np.mean(stick[late])), 1.0),
        Metric.bound("box height change while carried: max |z - z0| [m]", float(np.max(np.abs(r[late, 4] - block.position[2]))), 1e-4),
    ]


SOIL = dict(modulus=2.0e6, exponent=1.5, unloading_stiffness=4.0e6, damping=6.0e3)  # about critical for the plate on the loaded soil  # k [Pa/m^1.5], n, k_u [Pa/m], c_s [Pa s/m]
SOIL_LOAD = 800.0  # [Pa] surface load on top of the plate's weight
SOIL_SIDE = 0.1  # [m] square plate


def run_soil_plate(step: float = 5e-3):
    """A stiff square plate (0.1 m, 5 mm, 7800 kg/m^3, SVK 1 GPa) laid on soft soil, loaded by
    SOIL_LOAD over 0.2 s, held to 0.6 s, unloaded over 0.2 s, held to 1.2 s. Returns (t (S,),
    mean sinkage (S,) [m], the mean deepest sinkage in the final state's history [m], the plate's
    weight per area [Pa], the soil)."""
    from physics.bodies.plate import Plate
    from physics.effects.contact import plate_nodes
    from physics.effects.loads import SurfaceLoad
    from physics.effects.soil import BekkerSoil, SoftGroundContact
    from physics.materials import SaintVenantKirchhoff
    from physics.mesh import rectangle_mesh

    thickness, density = 0.005, 7800.0
    plate = Plate(rectangle_mesh(SOIL_SIDE, SOIL_SIDE, 2, 2, "crossed"), SaintVenantKirchhoff(1e9, 0.3), thickness, density, "gauss6")
    soil = BekkerSoil(**SOIL)
    ground = SoftGroundContact(plate_nodes(plate), soil)

    def load_factor(t):
        return min(t / 0.2, 1.0) if t < 0.6 else max(1.0 - (t - 0.6) / 0.2, 0.0)

    scene = Scene([plate], [Gravity([plate], (0.0, 0.0, -G)), SurfaceLoad(plate, (0.0, 0.0, -SOIL_LOAD), time_function=load_factor), ground])
    q0 = np.zeros((plate.mesh.n_nodes, 9))
    q0[:, 0:2] = plate.mesh.nodes
    q0[:, 2] = 0.5 * thickness  # the lower face on the surface, the soil untouched
    q0[:, 3] = q0[:, 7] = 1.0
    # Newton to 1e-6 of the forces: the stiff plate's elastic forces have a round-off floor near
    # 1e-8 N that the default 1e-8 relative tolerance would chase (the sinkage needs 1 %).
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=step, h_min=step * 1e-4, rtol=1e-6, atol=1e-8))
    rows = []

    def record(s):
        m = ground.measurements(EvaluationContext(scene, s.q, s.v, s.t, 1.0, s.extras))
        rows.append((s.t, float(np.mean(m["sinkage"]))))

    final = ga.advance(ga.initial_state(q=q0.ravel(), h=step), 1.2, on_step=record)
    r = np.array(rows)
    deepest = float(np.mean(final.extras[ground.history_key].max_sinkage))
    return r[:, 0], r[:, 1], deepest, density * thickness * G, soil


@register(
    "soft-soil-sinkage",
    f"a stiff 0.1 m square plate on Bekker soil (k {SOIL['modulus']:g} Pa/m^1.5, n {SOIL['exponent']:g}, unloading k_u {SOIL['unloading_stiffness']:g} Pa/m), loaded by {SOIL_LOAD:g} Pa over its weight, then unloaded",
    "the pressure-sinkage law: loaded, p = k z^n gives z = (p / k)^(1/n) = 7.045 mm; unloaded to its weight, the elastic branch k z_max^n - k_u (z_max - z) = p_w gives the sinkage it keeps, 6.845 mm; tolerance 1 %",
)
def soft_soil_sinkage() -> list[Metric]:
    t, z, deepest, weight, soil = run_soil_plate()
    loaded = (soil_pressure := weight + SOIL_LOAD)
    z_loaded = (loaded / soil.modulus) ** (1.0 / soil.exponent)
    z_kept = z_loaded - (loaded - weight) / soil.unloading_stiffness
    at_load = (t > 0.5) & (t <= 0.6)
    after = t > 1.1
    return [
        Metric.relative(f"sinkage under {soil_pressure:.0f} Pa (mean over 0.5-0.6 s) [m]", float(np.mean(z[at_load])), z_loaded, 0.01),
        Metric.relative("sinkage kept after unloading to the weight (mean over 1.1-1.2 s) [m]", float(np.mean(z[after])), z_kept, 0.01),
        Metric.relative("deepest sinkage kept in the soil's history at the end [m]", deepest, z_loaded, 0.01),
    ]
