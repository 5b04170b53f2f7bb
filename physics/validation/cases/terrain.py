"""Rough ground (physics.effects.heightfield) against statics and finite differences
(docs/validation.md, "Frictional contact").

The plate is a rubber sheet (neo-Hookean, G = 0.5 MPa, 4 mm, 1200 kg/m^3) as thin and soft as
the fin, so it drapes over the bumps; every plate node is a slave on the plate's lower face.
"""

from __future__ import annotations

import math

import numpy as np

from physics.effects.base import EvaluationContext
from physics.validation.registry import Metric, register

G = 9.81
SHEET = dict(side=0.2, thickness=0.004, density=1200.0, shear_modulus=5e5)
PENALTY = 1e6  # per unit area [N/m^3]: 0.02 mm under the sheet's own weight
MU = 0.6
# Bumps along X, along Y and oblique: 2-9 mm high, 0.09-0.16 m long, slopes up to ~15 degrees.
BUMPS = ((0.004, 0.16, math.inf, 0.4), (0.003, math.inf, 0.13, 1.1), (0.002, 0.09, 0.11, 0.0))


def _sheet(n: int = 4):
    from physics.bodies.plate import Plate
    from physics.materials import NeoHookean
    from physics.mesh import rectangle_mesh

    s = SHEET
    return Plate(rectangle_mesh(s["side"], s["side"], n, n, "crossed"), NeoHookean(s["shear_modulus"]), s["thickness"], s["density"], "gauss6")


def _bumps():
    from physics.effects.heightfield import HeightField, HeightMode

    return HeightField(0.0, tuple(HeightMode(*m) for m in BUMPS))


def run_sheet_on_bumps(duration: float = 2.0, step: float = 2e-3):
    """The sheet dropped flat from 1 mm above the highest bump, with contact damping critical for
    its areal mass on the penalty and Kelvin-Voigt damping (10 ms), to `duration`. Returns (t (S,),
    total contact force (S, 3) [N], sheet centroid (S, 3) [m], sheet weight [N], the final
    contact measurements)."""
    from physics.effects.contact import plate_nodes
    from physics.effects.heightfield import HeightFieldContact
    from physics.effects.loads import Gravity
    from physics.effects.material_damping import KelvinVoigtDamping
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
    from physics.scene import Scene

    sheet, field = _sheet(), _bumps()
    c = 2.0 * math.sqrt(PENALTY * SHEET["density"] * SHEET["thickness"])
    ground = HeightFieldContact(field, plate_nodes(sheet), PENALTY, mu_s=MU, normal_damping=c, tangential_damping=c)
    scene = Scene([sheet], [Gravity([sheet], (0.0, 0.0, -G)), KelvinVoigtDamping(sheet, 0.01), ground])
    q0 = np.zeros((sheet.mesh.n_nodes, 9))
    q0[:, 0:2] = sheet.mesh.nodes - 0.5 * SHEET["side"]
    q0[:, 2] = float(field.height(q0[:, 0], q0[:, 1]).max()) + 0.5 * SHEET["thickness"] + 0.001
    q0[:, 3] = q0[:, 7] = 1.0
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=step, h_min=step * 1e-4, rtol=1e-6, atol=1e-8))
    rows = []

    def record(s):
        m = ground.measurements(EvaluationContext(scene, s.q, s.v, s.t, 1.0, s.extras))
        nodes = s.q.reshape(-1, 9)[:, 0:3]
        rows.append((s.t, *m["total_force"], *nodes.mean(axis=0)))

    final = ga.advance(ga.initial_state(q=q0.ravel(), h=step), duration, on_step=record)
    r = np.array(rows)
    return r[:, 0], r[:, 1:4], r[:, 4:7], float(sheet.mass) * G, ground.measurements(EvaluationContext(scene, final.q, final.v, final.t, 1.0, final.extras))


@register(
    "heightfield-rest",
    f"a {SHEET['side']} m rubber sheet ({SHEET['thickness'] * 1e3:g} mm, G {SHEET['shear_modulus']:g} Pa) dropped onto a ground of three cosine bumps (2-4 mm, 0.09-0.16 m), mu {MU}",
    "statics: at rest the contact forces carry the weight (vertical resultant = m g, horizontal resultant 0; tolerance 0.5 % of m g) and sticking friction holds the sheet on the bumps' slopes (no creep: the centroid moves less than 1 um from 1 s to 2 s)",
)
def heightfield_rest() -> list[Metric]:
    t, force, centroid, weight, final = run_sheet_on_bumps()
    late = t >= 1.0
    start = int(np.argmax(late))
    normals = final["normal_force"][final["state"] != 0]
    tilt = float(np.degrees(np.arccos(np.min(normals[:, 2] / np.linalg.norm(normals, axis=1)))))
    friction = float(np.linalg.norm(final["friction_force"], axis=1).sum())
    return [
        Metric.relative("vertical contact resultant over 1-2 s (mean) [N]", float(np.mean(force[late, 2])), weight, 0.005),
        Metric.bound("largest horizontal contact resultant over 1-2 s / weight", float(np.abs(force[late, 0:2]).max()) / weight, 0.005),
        Metric.bound("centroid's horizontal creep from 1 s to 2 s [m]", float(np.linalg.norm(centroid[-1, 0:2] - centroid[start, 0:2])), 1e-6),
        Metric.at_least("largest tilt of a contact normal at rest [deg] (the sheet rests on slopes, at least 5)", tilt, 5.0),
        Metric.at_least("friction forces holding the sheet at rest / weight (at least 1 %)", friction / weight, 0.01),
    ]


@register(
    "heightfield-tangent",
    "the height-field contact's tangent (-df/dq, -df/dv) on a bent, tilted sheet pressed 0-6 mm into cosine bumps, a round bump and a 3 mm step, points free, sticking and slipping, with normal and tangential damping",
    "central finite differences of the generalised force (step 1e-7 m or m/s) over every coupled coordinate; tolerance 1e-6 of the largest entry",
)
def heightfield_tangent() -> list[Metric]:
    from physics.effects.contact import ContactHistory, plate_edge_midpoints, plate_nodes
    from physics.effects.friction import FREE, SLIP, STICK
    from physics.effects.heightfield import HeightBump, HeightField, HeightFieldContact, HeightMode, HeightStep
    from physics.scene import Scene

    sheet = _sheet(2)
    field = HeightField(0.0, (HeightMode(0.004, 0.12, 0.2, 0.3), HeightMode(0.002, 0.07, -0.09, 1.0)), (HeightStep(0.003, 0.05, 0.01),), (HeightBump(0.003, 0.01, 0.02, 0.015),))
    ground = HeightFieldContact(field, [plate_nodes(sheet), plate_edge_midpoints(sheet)], PENALTY, 0.5 * PENALTY, mu_s=MU, mu_k=0.4, normal_damping=300.0, tangential_damping=200.0)
    scene = Scene([sheet], [ground])
    rng = np.random.default_rng(2)
    q = np.zeros((sheet.mesh.n_nodes, 9))
    q[:, 0:2] = 0.5 * sheet.mesh.nodes
    q[:, 3] = q[:, 7] = 1.0
    q[:, 4], q[:, 6] = 0.1, -0.05  # sheared and tilted slopes
    q[:, 2] = field.height(q[:, 0], q[:, 1]) + 0.5 * SHEET["thickness"] - rng.uniform(-0.001, 0.006, sheet.mesh.n_nodes)
    q = q.ravel() + 1e-4 * rng.standard_normal(q.size)
    v = rng.uniform(-0.05, 0.05, q.size)
    extras = scene.with_history(EvaluationContext(scene, q))
    h = extras[ground.history_key]
    P = h.state.size
    # Anchors 10 um (sticking) or 3 mm (slipping) from the points, the previous states mixed.
    shift = rng.uniform(-1.0, 1.0, (P, 3)) * np.where(np.arange(P) % 2 == 0, 1e-5, 3e-3)[:, None]
    previous = np.where(np.arange(P) % 3 == 0, SLIP, STICK)
    extras[ground.history_key] = ContactHistory(h.anchor + shift, previous, h.normal_force, h.friction_force, 0.0)
    ctx = EvaluationContext(scene, q, v, 0.0, 1.0, extras)
    blocks = ground.evaluate(ctx, np.zeros(scene.n_coordinates), True)
    states = ground._run(ctx, extras[ground.history_key], False, None)[0]
    n = scene.n_coordinates
    assembled = {"-df/dq": np.zeros((n, n)), "-df/dv": np.zeros((n, n))}
    for (K, D), dofs in zip(blocks, ground.coupling(scene)):
        for p in range(dofs.shape[0]):
            rows = np.ix_(dofs[p], dofs[p])
            assembled["-df/dq"][rows] += K[p]
            assembled["-df/dv"][rows] += D[p]

    def force(qq, vv):
        out = np.zeros(n)
        ground.evaluate(EvaluationContext(scene, qq, vv, 0.0, 1.0, extras), out, False)
        return out

    coupled = np.unique(np.concatenate([d.ravel() for d in ground.coupling(scene)]))
    out = []
    for label, vary_q in (("-df/dq", True), ("-df/dv", False)):
        tangent = assembled[label]
        fd = np.zeros_like(tangent)
        for j in coupled:
            step = 1e-7
            plus, minus = (q.copy(), q.copy()) if vary_q else (v.copy(), v.copy())
            plus[j] += step
            minus[j] -= step
            fd[:, j] = -((force(plus, v) - force(minus, v)) if vary_q else (force(q, plus) - force(q, minus))) / (2.0 * step)
        out.append(Metric.bound(f"{label}: largest difference to central finite differences / largest entry", float(np.abs(fd - tangent).max() / np.abs(tangent).max()), 1e-6))
    for name, state in (("free", FREE), ("sticking", STICK), ("slipping", SLIP)):
        out.append(Metric.at_least(f"{name} points in the case (at least 1)", float(np.sum(states == state)), 1.0))
    return out
