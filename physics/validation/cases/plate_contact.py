"""Plate-plate frictional contact against the analytic stick-slip of a block (case
`two-plate-friction`, docs/validation.md).

An upper plate lies on a held lower plate, pressed by a normal load N (twice its weight; no
gravity) and pulled along X by a tangential load whose total F(t) = rate t ramps slowly; both loads
are spread over the nodes like the penalty springs (by tributary area). Rigid-body
reference: it sticks while F < mu_s N, i.e. until t_s = mu_s N / rate, then slides with
a(t) = (F(t) - mu_k N) / m, so that for t > t_s
    v(t) = [rate (t^2 - t_s^2)/2 - mu_k N (t - t_s)] / m,
    x(t) = [rate (t^3 - t_s^3)/6 - rate t_s^2 (t - t_s)/2 - mu_k N (t - t_s)^2 / 2] / m.
The plate's measured displacement, velocity and acceleration are those of its centre of mass,
(rho h / m) sum_a w_a q_a with the consistent load weights w_a = Int N_a dA (exact for ANCF plates).

Both plates are flexible ANCF meshes (coarse: the load is uniform, the motion a translation); the
lower plate's coordinates are all held. Penalties 1e7 N/m^3 per unit area (the paper-like fin's): the
penetration is about 30 um against 2 mm thick plates. Normal and tangential damping are critical
for the plate's mass on its penalty springs, so neither the placement nor the stick spring rings.
"""

from __future__ import annotations

import math

import numpy as np

import physics as ph
from physics.effects.contact import nodal_areas
from physics.effects.plate_contact import PlateContact
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.validation.registry import Metric, register

G = 9.81
MU_S, MU_K = 0.5, 0.3
THICKNESS = 0.002  # both plates [m]
DENSITY = 7800.0  # [kg/m^3]
YOUNG, POISSON = 2e9, 0.3  # stiff enough that the plates translate almost rigidly [Pa]
UPPER = (0.1, 0.1, 3, 3)  # length, width [m], cells
LOWER = (0.3, 0.16, 6, 4)
PENALTY = 1e7  # per unit area [N/m^3]
ONSET = 0.4  # analytic stick-to-slip time [s]
END = 0.55  # [s]: 0.15 s of sliding, about 6 cm
STEP = 1e-3  # [s]
RHO_INF = 0.8


def two_plate_setup(mu_s: float = MU_S, mu_k: float = MU_K, onset: float = ONSET, upper_cells=UPPER[2:], lower_cells=LOWER[2:]):
    """The scene: upper (slave) plate on a held lower (master) plate, weight + normal load, ramp.

    Returns a dict with scene, upper, lower, contact, mass m [kg], normal force N [N], the ramp
    rate [N/s] and the initial coordinates q0 (upper plate at its equilibrium penetration).
    """
    Lu, Wu = UPPER[:2]
    Ll, Wl = LOWER[:2]
    mat = ph.SaintVenantKirchhoff(YOUNG, POISSON)
    upper = ph.Plate(ph.rectangle_mesh(Lu, Wu, *upper_cells, origin=(-0.5 * Lu - 0.05, -0.5 * Wu)), mat, THICKNESS, DENSITY, quadrature="gauss3", name="upper")
    lower = ph.Plate(ph.rectangle_mesh(Ll, Wl, *lower_cells, origin=(-0.5 * Ll, -0.5 * Wl)), mat, THICKNESS, DENSITY, quadrature="gauss3", name="lower")
    m = upper.mass
    area = upper.mesh.total_area
    N = 2.0 * m * G  # the normal load [N]
    rate = mu_s * N / onset
    c_crit = 2.0 * math.sqrt(PENALTY * area * m) / area  # per unit area [N s/m^3]
    contact = PlateContact(lower, upper, normal_stiffness=PENALTY, mu_s=mu_s, mu_k=mu_k, normal_damping=c_crit, tangential_damping=c_crit, name="plates")
    # Both loads on the nodes in proportion to their tributary areas, the share of the penalty
    # springs: every point then carries the same pressure and traction ratio and reaches the
    # friction limit at the same time, as the rigid block of the reference does. (A consistent
    # surface load, or gravity, puts different shares on corner and edge nodes than their
    # tributary areas; the plate bends over its penalty foundation, the least pressed points slip
    # first and macro-slip starts ~14 % early on this coarse mesh.)
    share = (nodal_areas(upper.mesh) / area)[:, None]
    nodes = np.arange(upper.mesh.n_nodes)
    effects = [
        ph.NodalForce(upper, nodes, share * np.array([0.0, 0.0, -N])),
        ph.NodalForce(upper, nodes, share * np.array([rate, 0.0, 0.0]), time_function=lambda t: t),
        contact,
    ]
    scene = ph.Scene([lower, upper], effects, [ph.Clamp(lower, np.arange(lower.mesh.n_nodes))])
    q0 = scene.reference.copy()
    off = scene.offset(upper)
    penetration = N / (PENALTY * area)
    q0[off + 2 : off + upper.n_coordinates : 9] = THICKNESS - penetration  # faces 2 mm apart at mid-surfaces
    return {"scene": scene, "upper": upper, "lower": lower, "contact": contact, "m": m, "N": N, "rate": rate, "onset": onset, "mu_s": mu_s, "mu_k": mu_k, "q0": q0}


def analytic(t, m, N, rate, mu_s, mu_k):
    """Rigid-block stick-slip reference: (x - x0, v, a) at times t (arrays) [m, m/s, m/s^2]."""
    t = np.asarray(t, dtype=float)
    ts = mu_s * N / rate
    tau = np.maximum(t - ts, 0.0)
    slide = t > ts
    a = np.where(slide, (rate * t - mu_k * N) / m, 0.0)
    v = np.where(slide, (0.5 * rate * (t**2 - ts**2) - mu_k * N * tau) / m, 0.0)
    x = np.where(slide, (rate * (t**3 - ts**3) / 6.0 - 0.5 * rate * ts**2 * tau - 0.5 * mu_k * N * tau**2) / m, 0.0)
    return x, v, a


def two_plate_run(end: float = END, step: float = STEP, **setup_kw) -> dict:
    """Integrate the set-up; returns the setup dict plus histories (arrays over accepted steps):
    t, F, x, v, a (centre of mass along X, x relative to the start), z, n_slip, n_contact,
    total friction along X, total normal force, and the Newton iteration count."""
    s = two_plate_setup(**setup_kw)
    scene, upper, contact = s["scene"], s["upper"], s["contact"]
    off = scene.offset(upper)
    w = upper.uniform_load_weights() * (upper.density * upper.thickness) / s["m"]  # per scalar slot
    sl = slice(off, off + upper.n_coordinates)

    def com(vec):
        return (w[:, None] * vec[sl].reshape(-1, 3)).sum(axis=0)

    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=RHO_INF, h_max=step, h_min=1e-3 * step, rtol=1e-9, atol=1e-9))
    state = ga.initial_state(q=s["q0"], h=step)
    x0 = com(state.q)[0]
    rows = []

    def record(st):
        meas = contact.measurements(ph.EvaluationContext(scene, st.q, st.v, st.t, 1.0, st.extras))
        rows.append((st.t, s["rate"] * st.t, com(st.q)[0] - x0, com(st.v)[0], com(st.qdd)[0], com(st.q)[2], meas["n_slip"], meas["n_contact"], meas["total_friction"][0], meas["total_normal"], ga.stats.iterations))

    record(state)
    ga.advance(state, end, on_step=record)
    h = np.array(rows)
    names = ("t", "F", "x", "v", "a", "z", "n_slip", "n_contact", "friction_x", "normal", "iterations")
    s.update({k: h[:, i] for i, k in enumerate(names)})
    s["rejected"] = ga.stats.rejected
    return s


@register(
    "two-plate-friction",
    f"upper plate {UPPER[0]:g} x {UPPER[1]:g} m ({UPPER[2]}x{UPPER[3]} cells) on a held lower plate, normal load N = 2 m g, "
    f"mu_s={MU_S:g}, mu_k={MU_K:g}, F = rate t with mu_s N / rate = {ONSET:g} s, h = {STEP:g} s to {END:g} s",
    "rigid-block Coulomb stick-slip: onset t_s = mu_s N / rate, sliding acceleration (F - mu_k N)/m "
    "(a rigid block under Coulomb friction; both within 2 %, docs/validation.md)",
)
def two_plate_friction() -> list[Metric]:
    r = two_plate_run()
    t, a = r["t"], r["a"]
    ts = r["mu_s"] * r["N"] / r["rate"]
    macro = np.flatnonzero((r["n_slip"] == r["n_contact"]) & (r["n_contact"] > 0))
    onset = float(t[macro[0]]) if macro.size else float("inf")
    _, _, a_ref = analytic(t, r["m"], r["N"], r["rate"], r["mu_s"], r["mu_k"])
    window = t > ts
    rel = np.abs(a[window] - a_ref[window]) / np.abs(a_ref[window]) if window.any() else np.array([np.inf])
    x_ref, v_ref, _ = analytic(t[-1], r["m"], r["N"], r["rate"], r["mu_s"], r["mu_k"])
    stick = t < 0.95 * ts
    limit = r["mu_s"] * r["N"] / (r["contact"].tangential_stiffness * r["upper"].mesh.total_area)
    return [
        # Onset: the first step with every contact point slipping; analytic mu_s N / rate;
        # tolerance 2 % (docs/validation.md). The step size resolves it to h / t_s = 0.25 %.
        Metric.relative("stick-to-slip onset time [s] (all points slipping)", onset, ts, 0.02),
        # Sliding acceleration of the centre of mass against (F(t) - mu_k N)/m at every step after
        # the analytic onset: the largest and the mean relative error; tolerance 2 % (docs/validation.md).
        Metric.bound("max |a - (F - mu_k N)/m| / ((F - mu_k N)/m) over the sliding steps", float(rel.max()), 0.02),
        Metric.bound("mean relative sliding acceleration error", float(rel.mean()), 0.02),
        # Velocity and displacement after 0.15 s of sliding against the rigid block's v(t), x(t):
        # they integrate the acceleration and the onset, so the same 2 %.
        Metric.relative("velocity at the end [m/s]", float(r["v"][-1]), float(v_ref), 0.02),
        Metric.relative("displacement at the end [m]", float(r["x"][-1]), float(x_ref), 0.02),
        # While sticking the plate only deflects its tangential penalty springs, by F / (k_T A),
        # at most mu_s N / (k_T A) = 14 um at the onset: bound 1.1 times that (sliding would
        # exceed it within a step).
        Metric.bound("max |x| during the stick phase (t < 0.95 t_s) [m]", float(np.abs(r["x"][stick]).max()), 1.1 * limit),
        # No slipping point before 0.95 t_s (the stick phase does not ring against the limit).
        Metric.bound("slipping points before 0.95 t_s", float(r["n_slip"][stick].max()), 0.0),
    ]
