"""Validation cases of the generalised-alpha time integration (docs/validation.md).

Each case builds its scenes with the physics layer, integrates them with
physics.integrators.generalized_alpha.GeneralizedAlpha and compares what it measures with an
analytic reference (linear oscillator, Euler's free rigid body, the compound pendulum) or with a
conservation law (energy, angular momentum, rigidity). Tolerances and their sources are stated
next to each metric.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

import physics as ph
from physics.bodies.reference_node import PointMass, ReferenceNode
from physics.effects.base import Effect, EvaluationContext
from physics.effects.springs import SpringDamper
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings, State
from physics.validation.registry import Metric, register

# ---------------------------------------------------------------------------------------------
# Linear oscillator: a point mass on a zero-rest-length spring to a fixed anchor.
# ---------------------------------------------------------------------------------------------
OSC_MASS, OSC_STIFFNESS = 2.0, 50.0  # [kg], [N/m]: omega = 5 rad/s
OSC_OMEGA = math.sqrt(OSC_STIFFNESS / OSC_MASS)
OSC_END = 2.0  # [s]: omega T = 10 rad, |sin(omega T)| = 0.54, so the phase error shows in x(T)
OSC_STEPS = (0.02, 0.01, 0.005, 0.0025)  # [s]: omega h = 0.1 ... 0.0125 (asymptotic range)
ORDER_RHOS = (1.0, 0.8, 0.5)


def oscillator_scene(x0: float = 1.0):
    """Scene of the linear oscillator x'' = -omega^2 x along X (exact: x = x0 cos(omega t))."""
    mass = PointMass(OSC_MASS, (x0, 0.0, 0.0), name="oscillator")
    scene = ph.Scene([mass], [SpringDamper(mass, None, OSC_STIFFNESS, anchor=(0.0, 0.0, 0.0), rest_length=0.0)])
    return scene, mass


def _fixed_step_settings(rho_inf: float, h: float, **kw) -> IntegratorSettings:
    """Fixed steps of size h (h_max = h, h_min far below) and a tight Newton tolerance."""
    opts = dict(rho_inf=rho_inf, rtol=1e-12, atol=1e-14, constraint_tol=1e-12, h_min=1e-6 * h, h_max=h)
    opts.update(kw)
    return IntegratorSettings(**opts)


@register(
    "oscillator-order",
    f"linear oscillator m={OSC_MASS:g} kg, k={OSC_STIFFNESS:g} N/m: error of x({OSC_END:g} s) for "
    f"h = {', '.join(f'{h:g}' for h in OSC_STEPS)} s; observed order for rho_inf in {{1, 0.8, 0.5}}",
    "exact x = cos(omega t); Chung & Hulbert, J. Appl. Mech. 60 (1993) 371 (second order)",
)
def oscillator_order() -> list[Metric]:
    scene, _ = oscillator_scene()
    out = []
    hs = np.array(OSC_STEPS)
    for rho in ORDER_RHOS:
        errors = []
        energy_drift = 0.0
        for h in OSC_STEPS:
            ga = GeneralizedAlpha(scene, _fixed_step_settings(rho, h))
            state = ga.initial_state(h=h)
            e0 = scene.kinetic_energy(state.v) + 0.5 * OSC_STIFFNESS * float(state.q @ state.q)
            drift = [0.0]

            def record(s, e0=e0, drift=drift):
                e = scene.kinetic_energy(s.v) + 0.5 * OSC_STIFFNESS * float(s.q @ s.q)
                drift[0] = max(drift[0], abs(e - e0) / e0)

            state = ga.advance(state, OSC_END, on_step=record)
            # Compare at the time actually reached (advance may stop a round-off short of T).
            errors.append(abs(state.q[0] - math.cos(OSC_OMEGA * state.t)))
            energy_drift = max(energy_drift, drift[0])
        slope = float(np.polyfit(np.log(hs), np.log(errors), 1)[0])
        # Reference 2 (second-order accuracy, Chung & Hulbert 1993); tolerance 0.1 on the slope.
        out.append(Metric.absolute(f"rho_inf={rho:g}: observed order (LSQ slope of log|x(T) error| vs log h)", slope, 2.0, 0.1))
        if rho == 1.0:
            # rho_inf = 1 is the trapezoidal rule: it conserves the energy of a linear undamped
            # oscillator exactly; what remains is the Newton tolerance (rtol 1e-12)
            # and round-off over 800 steps, hence the bound 1e-9 relative.
            out.append(Metric.bound("rho_inf=1: max relative energy drift, all h", energy_drift, 1e-9))
    return out


# ---------------------------------------------------------------------------------------------
# Spectral radius at infinite frequency.
# ---------------------------------------------------------------------------------------------
SPECTRAL_RHOS = (0.0, 0.3, 0.6, 0.9, 1.0)
SPECTRAL_OMEGA_H = 1.0e6


def amplification_matrix(ga: GeneralizedAlpha, omega: float, h: float) -> np.ndarray:
    """3x3 one-step map of the scaled oscillator state (x, h v, h^2 a) along X.

    Each column is one step from a basis state, built directly as a State: q = x, v, a and the
    acceleration qdd = -omega^2 x consistent with equilibrium at step n, no multipliers. The
    scaling by h and h^2 is a similarity transformation: it leaves the eigenvalues unchanged and
    keeps the matrix well conditioned at omega h = 1e6.
    """
    A = np.zeros((3, 3))
    scale = np.array([1.0, h, h * h])
    for j in range(3):
        x = np.zeros(3)
        x[j] = 1.0
        q0, v0, a0 = x / scale

        def vec(value):
            out = np.zeros(3)
            out[0] = value
            return out

        start = State(t=0.0, q=vec(q0), v=vec(v0), a=vec(a0), qdd=vec(-omega * omega * q0), lam=np.zeros(0), h=h)
        new = ga.step(start, h)
        A[:, j] = np.array([new.q[0], new.v[0], new.a[0]]) * scale
    return A


@register(
    "spectral-radius",
    f"one-step amplification matrix of the linear oscillator at omega h = {SPECTRAL_OMEGA_H:g}: spectral radius vs rho_inf",
    "Chung & Hulbert 1993: rho(A) -> rho_inf as omega h -> infinity (docs/formulation.md, eq. (8.1)); tolerance 1 % (0.01 absolute at 0)",
)
def spectral_radius() -> list[Metric]:
    scene, _ = oscillator_scene(0.0)
    h = SPECTRAL_OMEGA_H / OSC_OMEGA
    out = []
    for rho in SPECTRAL_RHOS:
        ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=rho, h_min=h, h_max=h))
        radius = float(np.max(np.abs(np.linalg.eigvals(amplification_matrix(ga, OSC_OMEGA, h)))))
        name = f"rho_inf={rho:g}: spectral radius at omega h = 1e6"
        if rho == 0.0:
            # Triple eigenvalue 0 (defective): its computed modulus is O(eps^(1/3)); 0.01 absolute.
            out.append(Metric.absolute(name, radius, 0.0, 0.01))
        else:
            out.append(Metric.relative(name, radius, rho, 0.01))
    return out


# ---------------------------------------------------------------------------------------------
# Free rigid body (torque-free, spinning about a non-principal axis).
# ---------------------------------------------------------------------------------------------
RB_MASS = 1.5  # [kg]
# Principal inertia about the centre [kg m^2]. It must satisfy the triangle inequality I1 + I2 >= I3
# (diag(0.02, 0.05, 0.08) would not: no mass distribution has it, J33 = (I1 + I2 - I3)/2 < 0 gives
# an indefinite mass matrix), hence I3 = 0.06.
RB_INERTIA = np.diag([0.02, 0.05, 0.06])
RB_OMEGA = np.array([2.0, 0.5, 6.0])  # [rad/s], body = global axes at t = 0
RB_END = 10.0 * 2.0 * math.pi / 6.0  # 10 periods of the fastest spin component [s]
RB_STEP = 0.01  # [s]: |omega| h = 0.064
# Observed: rho_inf = 1 and 0.95 diverge here (energy error grows from 1e-5 to O(1) within 2-4 s,
# for h = 0.01 and 0.0025 alike); an independent dense implementation of the same Arnold-Bruls
# equations diverges identically (state differences 1e-14), so it is the scheme, not the code: the
# undamped (-1)^n multiplier mode of the index-3 constrained trapezoidal rule (cf. Cardona &
# Geradin 1989). 0.9 stays bounded (checked over 60 s); 0.85 gives a larger energy error.
RB_RHO = 0.9


def _rigid_body_run(h: float):
    """Integrate the free body with step h; return the histories of energy, |L - L0|, max |C|."""
    node = ReferenceNode("full", mass=RB_MASS, inertia=RB_INERTIA, name="rigid-body")
    scene = ph.Scene([node])
    ms = scene.mass_matrix.toarray()[::3, ::3]  # M = m_s (x) I3: the scalar matrix of moments
    q0 = scene.reference.copy()
    e = q0.reshape(4, 3)
    v0 = np.concatenate([np.zeros(3)] + [np.cross(RB_OMEGA, e[i]) for i in (1, 2, 3)])

    def momentum(q, v):
        # L = Int rho x cross x_dot dV with x = sum_i w_i e_i, w = (1, u): sum_ij m_s[i,j] e_i x e_j_dot.
        ei, ed = q.reshape(4, 3), v.reshape(4, 3)
        return sum(ms[i, j] * np.cross(ei[i], ed[j]) for i in range(4) for j in range(4))

    ga = GeneralizedAlpha(scene, _fixed_step_settings(RB_RHO, h))
    state = ga.initial_state(q=q0, v=v0, h=h)
    energy0 = scene.kinetic_energy(state.v)
    L0 = momentum(state.q, state.v)
    hist = []

    def record(s):
        viol = max(float(np.max(np.abs(c.evaluate(s.q, s.t)))) for c in scene.constraints)
        dE = abs(scene.kinetic_energy(s.v) - energy0) / energy0
        dL = float(np.linalg.norm(momentum(s.q, s.v) - L0) / np.linalg.norm(L0))
        hist.append((dE, dL, viol))

    ga.advance(state, RB_END, on_step=record)
    hist = np.array(hist)
    return hist, energy0, L0


@register(
    "free-rigid-body",
    f"free full reference node, m={RB_MASS:g} kg, I=diag(0.02, 0.05, 0.06) kg m^2, omega0=(2, 0.5, 6) rad/s, "
    f"10 periods of the 6 rad/s spin, h={RB_STEP:g} s and h/2, rho_inf={RB_RHO:g} (rho_inf=1 diverges: index-3 multiplier mode)",
    "conservation of energy and angular momentum (Euler's torque-free body); rigidity constraints docs/formulation.md, eq. (5.4)",
)
def free_rigid_body() -> list[Metric]:
    coarse, e0, L0 = _rigid_body_run(RB_STEP)
    # Analytic at t = 0 (body axes = global axes, centre at the node, r_dot = 0):
    # E = 1/2 omega.I.omega and L = I omega.
    e_exact = 0.5 * RB_OMEGA @ RB_INERTIA @ RB_OMEGA
    L_exact = RB_INERTIA @ RB_OMEGA
    fine, _, _ = _rigid_body_run(0.5 * RB_STEP)
    # Error estimator: the largest error over the whole run [0, T] (robust against zero crossings
    # of an error that oscillates in time); observed order p = log2(err(h) / err(h/2)).
    p_energy = math.log2(coarse[:, 0].max() / fine[:, 0].max())
    p_momentum = math.log2(coarse[:, 1].max() / fine[:, 1].max())
    return [
        # Initial kinetic energy 1/2 v^T M v against 1/2 omega^T I omega: the mass matrix of the
        # node is exact, so round-off only (1e-12).
        Metric.relative("initial kinetic energy [J] vs 1/2 omega.I.omega", e0, e_exact, 1e-12),
        # The same for the momentum formula sum_ij m_s[i,j] e_i x e_j_dot (round-off, 1e-12).
        Metric.bound("initial |L - I omega| / |I omega|", np.linalg.norm(L0 - L_exact) / np.linalg.norm(L_exact), 1e-12),
        # Conservation laws, tolerance 1e-4 relative, over 10 periods at h.
        Metric.bound(f"h={RB_STEP:g}: max |E(t) - E0| / E0", coarse[:, 0].max(), 1e-4),
        Metric.bound(f"h={RB_STEP:g}: max |L(t) - L0| / |L0|", coarse[:, 1].max(), 1e-4),
        # Rigidity constraints are solved to constraint_tol = 1e-12; bound 1e-9.
        Metric.bound(f"h={RB_STEP:g}: max |C| of the rigidity constraints", coarse[:, 2].max(), 1e-9),
        Metric.bound(f"h={RB_STEP / 2:g}: max |C| of the rigidity constraints", fine[:, 2].max(), 1e-9),
        # Second-order accuracy (Arnold & Bruls 2007): order 2 +- 0.3.
        Metric.absolute("observed order of the max energy error, h vs h/2", p_energy, 2.0, 0.3),
        Metric.absolute("observed order of the max momentum error, h vs h/2", p_momentum, 2.0, 0.3),
    ]


# ---------------------------------------------------------------------------------------------
# Thin-plate pendulum (Dufva & Shabana 2005) and its rigid limit.
# ---------------------------------------------------------------------------------------------
PEND_SIDE, PEND_THICKNESS, PEND_DENSITY, PEND_NU = 0.3, 0.01, 7810.0, 0.3
PEND_END, PEND_STEP = 0.3, 5.0e-4  # [s]
PEND_MESH = 6  # 6 x 6 cells ("right" diagonals, symmetric about the plate's diagonal x = y)
RIGID_MESH = 3
RIGID_E = 1.0e10  # [Pa]: the corner's elastic deflection is ~1e-5 m, far below the tolerance
RIGID_RHO = 0.8
G = 9.81


def _pendulum(E: float, cells: int):
    mesh = ph.rectangle_mesh(PEND_SIDE, PEND_SIDE, cells, cells, pattern="right")
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(E, PEND_NU), PEND_THICKNESS, PEND_DENSITY, name="pendulum")
    gravity = ph.Gravity(plate, (0.0, 0.0, -G))
    scene = ph.Scene([plate], [gravity], [ph.Pin(plate, mesh.node_set("corner_lower_left"))])
    tip = int(mesh.node_set("corner_upper_right")[0])
    return scene, plate, gravity, tip


def _run_pendulum(E: float, cells: int, rho_inf: float):
    """Release from rest; return (times, total energy, gravity potential, tip positions)."""
    scene, plate, gravity, tip = _pendulum(E, cells)
    settings = IntegratorSettings(rho_inf=rho_inf, h_min=1e-7, h_max=PEND_STEP)  # adaptive, h <= 5e-4 s
    ga = GeneralizedAlpha(scene, settings)
    state = ga.initial_state(h=PEND_STEP)
    rows = []

    def record(s):
        ctx = EvaluationContext(scene, s.q, s.v, s.t)
        strain = scene.evaluate(ctx, want_tangent=False).strain_energy
        potential = gravity.potential_energy(ctx)
        total = scene.kinetic_energy(s.v) + strain + potential
        rows.append((s.t, total, potential, *plate.positions(s.q[scene.body_slice(plate)], [tip])[0]))

    record(state)
    ga.advance(state, PEND_END, on_step=record)
    r = np.array(rows)
    return r[:, 0], r[:, 1], r[:, 2], r[:, 3:]


@register(
    "plate-pendulum",
    f"Dufva-Shabana soft plate pendulum (0.3 m square, 10 mm, E=1e5 Pa, pinned corner), {PEND_MESH}x{PEND_MESH} cells, "
    f"0.3 s, rho_inf=1, h<={PEND_STEP:g} s: total energy conservation",
    "Dufva & Shabana, Proc. IMechE K 219 (2005) 345; rho_inf = 1 conserves energy",
)
def plate_pendulum() -> list[Metric]:
    t, total, potential, tip = _run_pendulum(1.0e5, PEND_MESH, 1.0)
    released = potential[0] - potential[-1]
    drift = float(np.max(np.abs(total - total[0])) / released)
    return [
        # Energy error relative to the gravity energy released by 0.3 s; bound 0.5 %.
        Metric.bound("max |E_total(t) - E_total(0)| / released potential energy", drift, 0.005),
        # The plate falls: the free corner ends below its start plane (value <= 0; finite).
        Metric.bound("tip (opposite corner) z at 0.3 s [m]", tip[-1, 2], 0.0),
        # Sanity of the denominator: the released energy is positive (it must have fallen).
        Metric.at_least("potential energy released by 0.3 s [J]", released, 1.0),
    ]


def compound_pendulum_angle(t_end: float) -> float:
    """theta(t_end) of theta'' = (6 sqrt 2 / 7)(g / a) cos(theta), theta(0) = theta'(0) = 0."""
    c = 6.0 * math.sqrt(2.0) / 7.0 * G / PEND_SIDE
    sol = solve_ivp(lambda _t, y: [y[1], c * math.cos(y[0])], (0.0, t_end), [0.0, 0.0], rtol=1e-10, atol=1e-12)
    return float(sol.y[0, -1])


@register(
    "rigid-pendulum",
    f"the plate pendulum made stiff (E={RIGID_E:g} Pa), {RIGID_MESH}x{RIGID_MESH} cells, rho_inf={RIGID_RHO:g}, "
    f"h<={PEND_STEP:g} s: opposite corner at 0.3 s vs the compound pendulum",
    "compound pendulum (the rigid limit): I = 7 m a^2 / 12, theta'' = (6 sqrt 2 / 7)(g/a) cos theta (solve_ivp, rtol 1e-10)",
)
def rigid_pendulum() -> list[Metric]:
    t, _, _, tip = _run_pendulum(RIGID_E, RIGID_MESH, RIGID_RHO)
    theta = compound_pendulum_angle(t[-1])
    a = PEND_SIDE
    # The corner swings in the vertical plane through the diagonal: distance a sqrt 2 from the pin.
    exact = np.array([a * math.cos(theta), a * math.cos(theta), -a * math.sqrt(2.0) * math.sin(theta)])
    dist = float(np.linalg.norm(tip[-1] - exact))
    return [
        # 1 % of the side length: 0.003 m on the distance.
        Metric.bound("|r_tip(0.3 s) - r_analytic| [m]", dist, 0.01 * a),
    ]


# ---------------------------------------------------------------------------------------------
# A scene evaluates exactly the effects it lists.
# ---------------------------------------------------------------------------------------------
WRAPPED_METHODS = ("evaluate", "compiled_term", "coupling", "measurements")


def effect_classes() -> list[type]:
    """Effect and every subclass (recursively) after importing the effect modules."""
    import physics.effects.loads  # noqa: F401
    import physics.effects.springs  # noqa: F401

    seen: list[type] = []
    stack = [Effect]
    while stack:
        cls = stack.pop()
        if cls not in seen:
            seen.append(cls)
            stack.extend(cls.__subclasses__())
    return seen


class CallCounter:
    """Context manager wrapping WRAPPED_METHODS of every Effect class to count calls per type(self).

    Only functions defined in a class's own __dict__ are wrapped (once each), so an inherited
    method counts once per call, attributed to the instance's class. Restored on exit.
    """

    def __init__(self):
        self.counts: dict[tuple[str, str], int] = {}
        self._saved: list[tuple[type, str, object]] = []

    def __enter__(self):
        for cls in effect_classes():
            for name in WRAPPED_METHODS:
                original = cls.__dict__.get(name)
                if original is None or not callable(original):
                    continue
                self._saved.append((cls, name, original))
                setattr(cls, name, self._wrap(original, name))
        return self

    def _wrap(self, fn, name):
        counts = self.counts

        def wrapper(obj, *args, **kwargs):
            key = (type(obj).__name__, name)
            counts[key] = counts.get(key, 0) + 1
            return fn(obj, *args, **kwargs)

        wrapper.__wrapped__ = fn
        return wrapper

    def __exit__(self, *exc):
        for cls, name, original in reversed(self._saved):
            setattr(cls, name, original)
        self._saved.clear()
        return False

    def calls(self, class_name: str | None = None, method: str | None = None, exclude: str | None = None) -> int:
        return sum(
            n
            for (c, m), n in self.counts.items()
            if (class_name is None or c == class_name) and (method is None or m == method) and c != exclude
        )


@register(
    "effects-only",
    "a clamped plate listing only Gravity: dynamic steps and a static solve call no other effect",
    "scene contract (physics/scene.py): only the listed effects are ever evaluated",
)
def effects_only() -> list[Metric]:
    with CallCounter() as dyn:
        mesh = ph.rectangle_mesh(0.2, 0.1, 2, 1, pattern="right")
        plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e6, 0.3), 0.002, 1000.0)
        scene = ph.Scene([plate], [ph.Gravity(plate)], [ph.Clamp(plate, mesh.node_set("left"))])
        ga = GeneralizedAlpha(scene, IntegratorSettings(h_max=1e-3))
        state = ga.initial_state()
        for _ in range(3):
            state = ga.step(state, 1e-3)
        scene.measurements(EvaluationContext(scene, state.q, state.v, state.t))
    with CallCounter() as stat:
        ph.solve_static(scene, load_steps=2)
    return [
        Metric.bound("calls to effects other than Gravity (scene, dynamics)", dyn.calls(exclude="Gravity"), 0),
        Metric.bound("calls to effects other than Gravity (statics)", stat.calls(exclude="Gravity"), 0),
        # A compiled scene evaluates Gravity through its compiled term, built by compiled_term.
        Metric.at_least("Gravity evaluate or compiled_term calls (dynamics)", dyn.calls("Gravity", "evaluate") + dyn.calls("Gravity", "compiled_term"), 1),
        Metric.at_least("Gravity evaluate calls (statics)", stat.calls("Gravity", "evaluate"), 1),
    ]
