"""Hard terrain cases never produce NaN.

Each case either completes with every state finite or raises a typed physics error
(physics.errors.PhysicsError) whose message says what failed; each test asserts which of the two
happened (measured on the current code: all complete) and checks what completed: at every
accepted step the coordinates, the velocities and the forces of the terrain effects are finite,
and the fin's kinetic energy stays below 10 x 1/2 m (A omega w)^2, ten times that of the whole
fin moving at the rays' outer-edge speed (the bound of test_contact_hard_cases; a fin flung by
the terrain would exceed it). The fin is the fast fidelity preset's mesh as the env builds it
(fufgym.envs.simulation), driven at 45 degrees and 3 Hz: its half-period amplitude ramp and one
cycle, 0.5 s. Each case takes 4-12 s on a loaded 2-core machine (all marked slow; the file 20-35 s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fufgym.envs.config import load_config
from fufgym.envs.simulation import FinModel, build_fin, fin_spec, integrator_settings
from physics.bodies.plate import Plate
from physics.effects.base import EvaluationContext
from physics.effects.contact import plate_nodes
from physics.effects.friction import FREE
from physics.effects.loads import Gravity
from physics.effects.soil import BekkerSoil, SoftGroundContact
from physics.effects.terrain import FrictionField, FrictionPatch
from physics.errors import ConvergenceError, PhysicsError
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.materials import NeoHookean
from physics.mesh import rectangle_mesh
from physics.scene import Scene

AMPLITUDE, FREQUENCY = 45.0, 3.0  # [deg], [Hz]
T_END = 0.5  # [s]: the ramp (half a period) and one cycle
G = 9.81


def _fast_config(**overrides):
    """The env config of the fast preset driven at AMPLITUDE and FREQUENCY (the action's
    frequency range widened to admit 3 Hz)."""
    return load_config(None, fidelity="fast", gait={"amplitude_deg": AMPLITUDE, "frequency_hz": FREQUENCY}, action={"frequency_range_hz": [0.1, 4.0]}, **overrides)


def _outcome(run):
    """("completed", run's result) or ("raised", the PhysicsError) after checking that the
    error's message says what failed. Any other exception (a non-finite state caught by the
    step checks, a plain ValueError) propagates and fails the test."""
    try:
        return "completed", run()
    except PhysicsError as err:
        message = str(err)
        assert message.strip(), f"{type(err).__name__} without a message"
        if isinstance(err, ConvergenceError):
            assert err.time is not None and err.step_size is not None, message
        return "raised", err


def _drive(scene, integ, state, t_end, terrain_forces):
    """Advance to t_end checking every accepted step: q, v and terrain_forces(state) (an array of
    the terrain effect's forces [N]) finite; returns (final state, peak kinetic energy [J])."""
    peak = [0.0]

    def check(s):
        assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.v)), f"non-finite state at t = {s.t}"
        assert np.all(np.isfinite(terrain_forces(s))), f"non-finite terrain force at t = {s.t}"
        peak[0] = max(peak[0], scene.kinetic_energy(s.v))

    return integ.advance(state, t_end, on_step=check), peak[0]


def _energy_bound(plate, width: float) -> float:
    """10 x 1/2 m (A omega w)^2 [J] of the module docstring."""
    return 10 * 0.5 * plate.mass * (math.radians(AMPLITUDE) * 2 * math.pi * FREQUENCY * width) ** 2


def _run_fin(model: FinModel, terrain_forces):
    fin = model.fin
    integ = GeneralizedAlpha(fin.scene, integrator_settings(model.config.fidelity))
    state = integ.initial_state(q=model.q0, extras=fin.initial_extras(), h=model.config.fidelity.h_max)
    return _drive(fin.scene, integ, state, T_END, terrain_forces)


@pytest.mark.slow
def test_fin_driven_onto_a_friction_patch_of_mu_2():
    """The fin on mu 0.6 with a strip of mu 2 (static and kinetic) over the half of its length
    beyond x = 0.2 m: points touch down on both sides of the patch's edge."""
    config = _fast_config()
    model = FinModel(config, config.scene.base_height, config.scene.shear_modulus)
    contact = model.contact
    contact.with_friction(0.6)
    contact.friction_field = FrictionField((0.6, 0.6), (FrictionPatch.strip_x(0.2, math.inf, 2.0),))
    seen = set()

    def forces(s):
        history = s.extras[contact.history_key]
        mu = contact.point_friction(history)[0]
        seen.update(mu[history.state != FREE].tolist())
        return np.concatenate([history.normal_force, history.friction_force])

    kind, result = _outcome(lambda: _run_fin(model, forces))
    assert kind == "completed", result
    end, peak = result
    assert end.t == pytest.approx(T_END)
    assert {0.6, 2.0} <= seen, seen  # points in contact on the plain ground and on the patch
    assert peak <= _energy_bound(model.fin.plate, model.spec.width), peak


@pytest.mark.slow
def test_fin_half_in_water():
    """The fin on the ground with the water's surface through its middle (halfway between its
    lowest and highest node of the formed shape): half of it wetted, drag and buoyancy switching
    on and off as the rays sweep it through the surface."""
    dry = _fast_config()
    probe = FinModel(dry, dry.scene.base_height, dry.scene.shear_modulus)
    plate = probe.fin.plate
    z = probe.q0[probe.fin.scene.body_slice(plate)][2::9]
    level = 0.5 * (z.min() + z.max())
    config = _fast_config(water={"level": level})
    model = FinModel(config, config.scene.base_height, config.scene.shear_modulus)
    water, contact = model.water, model.contact
    contact.with_friction(config.scene.friction)
    assert 0.3 < water.measurements(EvaluationContext(model.fin.scene, model.q0))["wetted_fraction"] < 0.7  # the case is half wet
    wetted = []

    def forces(s):
        m = water.measurements(EvaluationContext(model.fin.scene, s.q, s.v, s.t, 1.0, s.extras))
        wetted.append(m["wetted_fraction"])
        return np.concatenate([m["force"], s.extras[contact.history_key].normal_force.ravel()])

    kind, result = _outcome(lambda: _run_fin(model, forces))
    assert kind == "completed", result
    end, peak = result
    assert end.t == pytest.approx(T_END)
    assert 0.0 < min(wetted) and max(wetted) < 1.0  # never all dry, never all wet
    assert peak <= _energy_bound(model.fin.plate, model.spec.width), peak


SOFT = BekkerSoil(modulus=1e3, exponent=1.0)  # [Pa/m]: 23.5 mm under the 23.5 Pa of a 2 mm rubber plate


@pytest.mark.slow
def test_fin_driven_on_very_soft_soil():
    """The fin on soil of modulus 1e3 Pa/m (n = 1) with friction mu 0.6 in place of the rigid
    ground: the rays drive its outer edge more than a centimetre into the soil."""
    config = _fast_config()
    spec = fin_spec(config, config.scene.base_height, config.scene.shear_modulus)
    made = {}

    def soil(fin):
        made["soil"] = SoftGroundContact(plate_nodes(fin.plate), SOFT, mu_s=0.6)
        return made["soil"]

    fin, _ = build_fin(spec, config.fidelity.contact_stiffness, ground=False, damping_time=config.scene.damping_time, extra_effects=[soil])
    ground = made["soil"]
    integ = GeneralizedAlpha(fin.scene, integrator_settings(config.fidelity))
    state = integ.initial_state(q=fin.form(0.0), extras=fin.initial_extras(), h=config.fidelity.h_max)

    def forces(s):
        history = s.extras[ground.history_key]
        return np.concatenate([history.max_sinkage, history.normal_force.ravel(), history.friction_force.ravel()])

    kind, result = _outcome(lambda: _drive(fin.scene, integ, state, T_END, forces))
    assert kind == "completed", result
    end, peak = result
    assert end.t == pytest.approx(T_END)
    assert end.extras[ground.history_key].max_sinkage.max() > 0.01  # it sank far
    assert peak <= _energy_bound(fin.plate, spec.width), peak


@pytest.mark.slow
def test_plate_dropped_on_very_soft_soil():
    """A 0.1 m rubber plate (2 mm, 1200 kg/m^3: 23.5 Pa) dropped flat from 5 cm at 0.3 m/s sideways
    onto soil of modulus 1e3 Pa/m (n = 1, undamped), friction mu 0.6: it sinks far. Reference for
    its deepest sinkage (the area-weighted mean over its points; single points sink up to 1.4 %
    deeper as the plate flexes): the vertical energy balance of a rigid plate,
    rho h g (d + z) = k z^2 / 2 (friction takes only horizontal energy), within -3 % (the plate's
    strain energy and the integrator's dissipation make it sink less; measured -0.04 %) and +1 %
    (the tributary areas and the time steps' error)."""
    plate = Plate(rectangle_mesh(0.1, 0.1, 3, 3, "crossed"), NeoHookean(5e5), 0.002, 1200.0, "gauss3")
    ground = SoftGroundContact(plate_nodes(plate), SOFT, mu_s=0.6)
    scene = Scene([plate], [Gravity([plate]), ground])
    drop = 0.05
    q = scene.reference.copy()
    q[2::9] = 0.5 * plate.thickness + drop
    v = np.zeros_like(q)
    v[0::9] = 0.3
    integ = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=2e-3, h_min=1e-8, rtol=1e-6, atol=1e-9))
    state = integ.initial_state(q=q, v=v, h=2e-3)

    def forces(s):
        history = s.extras[ground.history_key]
        return np.concatenate([history.normal_force.ravel(), history.friction_force.ravel()])

    kind, result = _outcome(lambda: _drive(scene, integ, state, 0.3, forces))  # the deepest sinkage comes at 0.2 s
    assert kind == "completed", result
    end, _ = result
    weight = plate.density * plate.thickness * G  # [Pa]
    k = SOFT.modulus
    deepest_rigid = (weight + math.sqrt(weight**2 + 2 * k * weight * drop)) / k
    deepest = float(np.average(end.extras[ground.history_key].max_sinkage, weights=ground.slaves.areas))
    assert 0.97 * deepest_rigid <= deepest <= 1.01 * deepest_rigid, (deepest, deepest_rigid)


@pytest.mark.slow
def test_fin_driven_across_the_edge_of_a_very_soft_section():
    """The course's soft section as FinTerrain-v0 builds it (soil flush with the rigid ground over a
    20 mm pit, ruts kept in the ground) beyond x = 0.2 m, of modulus 1e3 Pa/m and friction mu 0.6:
    the half of the formed fin over it loses the rigid ground at once and sinks towards the bed,
    the other half stays on the rigid ground, and the rays drive points across the section's edge
    and down onto the bed."""
    from fufgym.envs import courses

    config = _fast_config(terrain={"kinds": ["soft"], "soil": {"modulus": [1e3, 1e3], "unloading_stiffness": 1e4, "damping": 0.0, "depth": 0.02}})
    terrain = config.terrain
    model = FinModel(config, config.scene.base_height, config.scene.shear_modulus)
    contact, soil = model.contact, model.soil
    contact.with_friction(0.6)
    section = [courses.Section(0.2, 1.0, "soft", 0.6, soil_modulus=1e3)]
    soil.set_patches(courses.soil_patches(section, terrain, 1.0), courses.rut_grid(section, terrain))
    contact.set_field(courses.height_field(section, terrain.soil.depth))
    sides = set()

    def forces(s):
        history = s.extras[soil.history_key]
        rigid = s.extras[contact.history_key].state != FREE
        sides.update(["rigid ground"] * bool(np.any(rigid & (history.patch < 0))) + ["bed"] * bool(np.any(rigid & (history.patch >= 0))) + ["soil"] * bool(np.any(history.state != FREE)))
        return np.concatenate([history.normal_force.ravel(), history.friction_force.ravel(), s.extras[contact.history_key].normal_force.ravel()])

    kind, result = _outcome(lambda: _run_fin(model, forces))
    assert kind == "completed", result
    end, peak = result
    assert end.t == pytest.approx(T_END)
    history = end.extras[soil.history_key]
    assert sides == {"soil", "bed", "rigid ground"}, sides  # carried by the soil, the bed under it and the ground beside it
    assert history.ruts.max() > 0.02  # through the soil onto the bed (measured 29 mm: the bed's penalty gives under the driven edge)
    assert peak <= _energy_bound(model.fin.plate, model.spec.width), peak
