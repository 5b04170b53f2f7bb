"""Reference trajectories of the integrator on fixed scenes, for tests/physics/test_golden_trajectories.py.

Each scene is built here from explicit parameters (no config file, no formation solve at test
time: the fin scenes start from the formed state stored with the reference), integrated with the
public API (Scene, GeneralizedAlpha, IntegratorSettings, initial_state, advance) and recorded:
the final state, the coordinates at every 10th accepted step, and the step statistics.

    git worktree add ../reference aad4058
    PYTHONPATH=../reference python benchmarks/golden_trajectories.py --write tests/data/golden_trajectories.npz
    PYTHONPATH=. python benchmarks/golden_trajectories.py --compare tests/data/golden_trajectories.npz

--write records the trajectories of the tree on PYTHONPATH (this script runs there through the
public API only; the committed file was written with the tree of commit aad4058, as above);
--compare prints, per scene, the largest difference of each recorded array relative to the
reference's largest entry, and the step counts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

SAMPLE_EVERY = 10  # accepted steps between recorded coordinates


def _treadmill(slaves="nodes", extra=()):
    """A rubber plate (414 unknowns, banded factorisations) pressed 0.1 mm into a belt moving at
    0.2 m/s: its points free, sticking and slipping; gravity, damped contact, Kelvin-Voigt."""
    from physics.bodies.plate import Plate
    from physics.effects.contact import GroundContact, Plane, plate_edge_midpoints, plate_nodes
    from physics.effects.loads import Gravity
    from physics.effects.material_damping import KelvinVoigtDamping
    from physics.materials import NeoHookean
    from physics.mesh import rectangle_mesh
    from physics.scene import Scene

    plate = Plate(rectangle_mesh(0.2, 0.1, 6, 3, "crossed"), NeoHookean(5e5), 0.002, 1200.0, "gauss3")
    points = plate_nodes(plate) if slaves == "nodes" else [plate_nodes(plate), plate_edge_midpoints(plate)]
    # Stick recovery off: these scenes check the Newton loop against the recorded trajectory of the
    # plain stick spring (the recovery has its own tests, tests/physics/test_contact.py).
    contact = GroundContact(Plane((0.0, 0.0, -0.0009), velocity=(0.2, 0.0, 0.0)), points, 1e6, mu_s=0.6, mu_k=0.4, normal_damping=50.0, tangential_damping=20.0, stick_recovery=0.0)
    return Scene([plate], [Gravity([plate]), contact, KelvinVoigtDamping(plate, 0.005), *(make(plate) for make in extra)])


def _crawling_fin(n_per_bay, stiffness, tau, **changes):
    """The tethered fin on the ground (the crawl experiment's values as of aad4058, spelled out;
    changes: FinSpec fields to change)."""
    from physics.effects.contact import GroundContact, Plane, plate_nodes
    from physics.effects.material_damping import KelvinVoigtDamping
    from physics.fin import Fin, FinSpec

    values = dict(
        n_rays=5, base_length=0.4, width=0.1, design_amplitude=30.0, waves=1.0, thickness=0.002, material="neo-hookean", shear_modulus=5e5,
        density=1200.0, chuck_length=0.06, base_height=0.045, n_radial=5, n_per_bay=n_per_bay, quadrature="gauss6", gravity=9.81,
        amplitude=30.0, frequency=0.25, phase_lag=90.0, offset=0.0, ramp_periods=1.0,
    )
    return Fin(FinSpec(**{**values, **changes}), extra_effects=[
        lambda f: GroundContact(Plane(), plate_nodes(f.plate), stiffness, stiffness, mu_s=0.6, mu_k=0.6, name="ground"),
        lambda f: KelvinVoigtDamping(f.plate, tau),
    ])


def _plate_on_plate():
    """A slave plate resting on a master plate clamped at both ends, under gravity, sliding at
    0.05 m/s (plate-plate contact, stick-slip, a free master: the slave-master tangent blocks);
    dense LU."""
    from physics.bodies.plate import Plate
    from physics.boundary import Clamp
    from physics.effects.loads import Gravity
    from physics.effects.plate_contact import PlateContact
    from physics.materials import SaintVenantKirchhoff
    from physics.mesh import rectangle_mesh
    from physics.scene import Scene

    master = Plate(rectangle_mesh(0.2, 0.1, 4, 2, origin=(-0.1, -0.05)), SaintVenantKirchhoff(1e6, 0.3), 0.002, 1000.0, "gauss3", name="master")
    slave = Plate(rectangle_mesh(0.1, 0.06, 3, 2, origin=(-0.05, -0.03)), SaintVenantKirchhoff(1e6, 0.3), 0.002, 1000.0, "gauss3", name="slave")
    contact = PlateContact(master, slave, normal_stiffness=1e7, mu_s=0.5, mu_k=0.3, normal_damping=20.0, tangential_damping=20.0)
    scene = Scene([master, slave], [Gravity([master, slave]), contact], [Clamp(master, master.mesh.node_set("left")), Clamp(master, master.mesh.node_set("right"))])
    q0 = scene.reference.copy()
    so = scene.offset(slave)
    q0[so : so + slave.n_coordinates].reshape(-1, 3, 3)[:, 0, 2] = 0.002 - 2e-6  # the static penetration rho h g / k_N
    v0 = np.zeros_like(q0)
    v0[so : so + slave.n_coordinates].reshape(-1, 3, 3)[:, 0, 0] = 0.05
    return scene, q0, v0


def _free_body_on_springs():
    """A free reference node (rigidity constraints with multipliers) hung on two spring-dampers
    under gravity: the constrained path (multipliers in the iteration matrix)."""
    import physics as ph
    from physics.effects.springs import SpringDamper

    node = ph.ReferenceNode("full", mass=0.5, inertia=np.diag([1e-3, 2e-3, 2.5e-3]), name="body")
    springs = [
        SpringDamper(node, (0.05, 0.0, 0.0), 200.0, 0.5, anchor=(0.05, 0.0, 0.1), name="a"),
        SpringDamper(node, (-0.05, 0.02, 0.0), 150.0, 0.5, anchor=(-0.06, 0.0, 0.1), name="b"),
    ]
    scene = ph.Scene([node], [ph.Gravity(node), *springs])
    return scene, None, None


def scenes() -> dict:
    """{name: (make, IntegratorSettings keywords, t_end [s], formed)}: make() returns (scene, q0,
    v0, extras, fin), each but the scene None where not given; formed: q0 comes from the fin's
    formation, stored."""
    from physics.effects.springs import MassDamping

    def treadmill(**kw):
        return lambda: (_treadmill(**kw), None, None, None, None)

    def fin(n_per_bay, stiffness, **changes):
        def make():
            f = _crawling_fin(n_per_bay, stiffness, 0.01, **changes)
            return f.scene, None, None, f.initial_extras(), f

        return make

    base = dict(rho_inf=0.8, h_max=2e-3, h_min=1e-6, rtol=1e-6, atol=1e-10)
    return {
        # compiled scenes (one plate, gravity, one ground contact set, folded Kelvin-Voigt)
        "treadmill-per-step": (treadmill(), dict(base, newton="per-step"), 0.12, False),
        "treadmill-modified": (treadmill(), dict(base, newton="modified"), 0.12, False),
        "treadmill-full": (treadmill(), dict(base, newton="full"), 0.06, False),
        "crawl-coarse": (fin(2, 1e7), dict(rho_inf=0.8, h_max=1e-2, h_min=1e-6, rtol=1e-3, atol=1e-8, newton="modified"), 5.0, True),
        # the fast env's fin: 1 Hz gait, amplitude ramped over half a period, gauss3
        "fast-fin": (fin(2, 3e5, frequency=1.0, ramp_periods=0.5, quadrature="gauss3"), dict(rho_inf=0.8, h_max=5e-3, h_min=1e-6, rtol=1e-2, atol=1e-8, newton="per-step"), 1.5, True),
        # scenes with forces evaluated in Python at aad4058
        "treadmill-two-sets": (treadmill(slaves="nodes and edges"), dict(base, newton="per-step"), 0.06, False),
        "treadmill-mass-damping": (treadmill(extra=(lambda plate: MassDamping([plate], 1.0),)), dict(base, newton="modified"), 0.06, False),
        "plate-on-plate": (lambda: (*_plate_on_plate(), None, None), dict(base, h_max=1e-3, newton="full"), 0.05, False),
        "free-body-springs": (lambda: (*_free_body_on_springs(), None, None), dict(rho_inf=0.8, h_max=5e-3, h_min=1e-6, rtol=1e-9, atol=1e-12, newton="full"), 0.5, False),
    }


def run(name: str, q0=None) -> dict:
    """The recorded trajectory of scene `name` ({array name: array}); q0: the fin's formed start
    (from the reference file), else formed here."""
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    make, kw, t_end, formed = scenes()[name]
    scene, q_start, v_start, extras, fin = make()
    if formed:
        q_start = fin.form(0.0) if q0 is None else q0
    settings = IntegratorSettings(**kw)
    integ = GeneralizedAlpha(scene, settings)
    state = integ.initial_state(q=q_start, v=v_start, extras=extras, h=settings.h_max)
    samples, times = [], []
    count = [0]

    def record(s):
        count[0] += 1
        if count[0] % SAMPLE_EVERY == 0:
            samples.append(s.q.copy())
            times.append(s.t)

    final = integ.advance(state, t_end, on_step=record)
    st = integ.stats
    out = {
        "q": final.q, "v": final.v, "qdd": final.qdd, "lam": final.lam, "t": np.array(final.t),
        "samples": np.array(samples), "sample_times": np.array(times),
        "stats": np.array([st.steps, st.rejected, st.iterations, st.factorizations]),
        "last_residual": integ.last_residual,
        # the contact points' states (free, stick, slip) at the end, every contact in key order
        "contact_states": np.concatenate([np.asarray(v.state) for k, v in sorted(final.extras.items()) if k.startswith("contact/")] or [np.zeros(0)]),
    }
    if formed:
        out["q0"] = q_start
    return out


def write(path: Path) -> None:
    data = {}
    for name in scenes():
        print(f"  {name}", flush=True)
        for key, value in run(name).items():
            data[f"{name}/{key}"] = value
    np.savez_compressed(path, **data)
    print(f"wrote {path}")


def reference(path: Path, name: str) -> dict:
    with np.load(path) as f:
        return {k.split("/", 1)[1]: f[k] for k in f.files if k.startswith(name + "/")}


def relative_difference(a, b) -> float:
    """max |a - b| / max |b| (0 for two empty arrays; inf for different shapes)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return float("inf")
    if b.size == 0:
        return 0.0
    scale = np.abs(b).max()
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a).max())


def compare(path: Path) -> None:
    print(f"{'scene':24s} {'q':>9s} {'v':>9s} {'qdd':>9s} {'samples':>9s} {'residual':>9s}  steps/rejected/iterations/factorisations (reference)")
    for name in scenes():
        ref = reference(path, name)
        new = run(name, ref.get("q0"))
        diffs = [relative_difference(new[k], ref[k]) for k in ("q", "v", "qdd", "samples", "last_residual")]
        states = np.bincount(ref["contact_states"].astype(int), minlength=3) if ref.get("contact_states", np.zeros(0)).size else "-"
        print(f"{name:24s} " + " ".join(f"{d:9.2e}" for d in diffs) + f"  {'/'.join(map(str, new['stats']))} ({'/'.join(map(str, ref['stats']))}); final contact states (free, stick, slip) {states}", flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", type=Path, help="record the trajectories of the tree on PYTHONPATH to this .npz")
    g.add_argument("--compare", type=Path, help="compare this tree's trajectories with this .npz")
    a = p.parse_args(argv)
    if a.write:
        write(a.write)
    else:
        compare(a.compare)
    return 0


if __name__ == "__main__":
    sys.exit(main())
