"""A fin driven hard onto a step of rough ground stays numerically stable: 45 degrees at 3 Hz onto
a kerb under the middle of the fin, a gentle one and a near-vertical one. Each run completes with
finite states, or raises a ConvergenceError that says what failed; the coarse paper-rig fin (the
case probes robustness, not accuracy)."""

import math

import numpy as np
import pytest

from physics.effects.contact import plate_nodes
from physics.effects.heightfield import HeightField, HeightFieldContact, HeightStep
from physics.effects.material_damping import KelvinVoigtDamping
from physics.errors import ConvergenceError
from physics.fin import Fin, FinSpec
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

pytestmark = pytest.mark.slow  # seconds each on a loaded 2-core machine: not in the fast subset

# The paper-rig's fin (configs/scenes/paper-rig.yaml) on the coarse 2-per-bay, 5-radial mesh.
RIG = dict(width=0.12, base_height=0.032, shear_modulus=1137470.0, thickness=0.004, rest_buckles=(1, -1, 1, -1), n_per_bay=2, n_radial=5)


@pytest.mark.parametrize("height, width", [(0.005, 0.003), (0.010, 0.001)], ids=["5 mm kerb, 40 deg flank", "10 mm kerb, 79 deg flank"])
def test_fin_driven_onto_a_step(height, width):
    spec = FinSpec(**RIG, amplitude=45.0, frequency=3.0, ramp_periods=0.5)
    made = {}

    def ground(fin):
        made["ground"] = HeightFieldContact(HeightField(0.0, steps=(HeightStep(height, 0.2, width),)), plate_nodes(fin.plate), 1e7, mu_s=0.6)
        return made["ground"]

    fin = Fin(spec, extra_effects=[ground, lambda fin: KelvinVoigtDamping(fin.plate, 0.01)])
    contact = made["ground"]
    h = 2e-3
    integ = GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=0.8, h_max=h, h_min=1e-7, rtol=1e-6, atol=1e-8, newton="modified"))
    state = integ.initial_state(q=fin.form(0.0), extras=fin.initial_extras(), h=h)
    steepest = [0.0]

    def on_step(s):
        history = s.extras[contact.history_key]
        assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.v))
        assert np.all(np.isfinite(history.normal_force)) and np.all(np.isfinite(history.friction_force))
        touching = history.state != 0
        if touching.any():
            fn = history.normal_force[touching]
            steepest[0] = max(steepest[0], float(np.max(np.abs(fn[:, 0]) / np.linalg.norm(fn, axis=1))))

    try:
        final = integ.advance(state, 0.5, on_step=on_step)  # the half-period ramp and 1.25 cycles
    except ConvergenceError as error:
        # Allowed outcome: a typed failure that names the step (time, step size) and the cause.
        assert "time" in str(error) and ("height field" in str(error) or "Newton" in str(error) or "h_min" in str(error)), str(error)
        return
    assert final.t == pytest.approx(0.5)
    # The fin reached the kerb's flank: some contact normal leans along X by more than half the
    # flank's steepest angle (atan(height / (2 width)): 40 and 79 degrees).
    flank = math.atan(height / (2.0 * width))
    assert steepest[0] > math.sin(0.5 * flank), (steepest[0], math.degrees(flank))
    # Energy stays bounded as in the flat-ground hard cases: 10 x 1/2 m (A omega w)^2.
    bound = 10 * 0.5 * fin.plate.mass * (math.radians(45.0) * 2 * math.pi * 3.0 * spec.width) ** 2
    assert fin.scene.kinetic_energy(final.v) <= bound
