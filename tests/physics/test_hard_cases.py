"""Hard cases stay numerically stable (issue 3, section 6): they complete without NaN and with
physically bounded energy (adaptive steps allowed); what cannot be completed raises
ConvergenceError saying why. (The driven-fin hard cases are not here yet: see issue 3.)"""

import numpy as np
import pytest

import physics as ph
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

def test_half_millimetre_pendulum_completes_with_bounded_energy():
    # Dufva-Shabana pendulum at h = 0.5 mm: membrane/bending stiffness ratio 12 (L/h)^2 ~ 4e6.
    mesh = ph.rectangle_mesh(0.3, 0.3, 6, 6)
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e5, 0.3), 0.0005, 7810.0)
    gravity = ph.Gravity(plate)
    scene = ph.Scene([plate], [gravity], [ph.Pin(plate, mesh.node_set("corner_lower_left"))])
    integ = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=5e-4, h_min=1e-8, rtol=1e-7, atol=1e-10))
    state = integ.initial_state(h=5e-4)
    energies = []

    def total(st):
        ctx = ph.EvaluationContext(scene, st.q, st.v, st.t)
        return scene.kinetic_energy(st.v) + scene.evaluate(ctx, False).strain_energy + gravity.potential_energy(ctx)

    e0 = total(state)
    state = integ.advance(state, 0.3, on_step=lambda st: energies.append(total(st)))
    assert state.t == 0.3 and np.all(np.isfinite(state.q))
    released = e0 - gravity.potential_energy(ph.EvaluationContext(scene, state.q, state.v, state.t))
    # With rho_inf < 1 the scheme only dissipates: the total energy never rises above its start
    # by more than the Newton tolerance allows (1e-3 of the energy released).
    assert max(energies) <= e0 + 1e-3 * abs(released)


def test_an_impossible_step_raises_convergence_error_with_its_time_and_step():
    mesh = ph.rectangle_mesh(0.3, 0.3, 2, 2)
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e5, 0.3), 0.01, 7810.0)
    scene = ph.Scene([plate], [ph.Gravity(plate)], [ph.Pin(plate, mesh.node_set("corner_lower_left"))])
    integ = GeneralizedAlpha(scene, IntegratorSettings(max_iterations=1, h_max=0.05, h_min=0.02, rtol=1e-14, atol=0.0))
    state = integ.initial_state(h=0.05)
    with pytest.raises(ph.ConvergenceError) as info:
        integ.advance(state, 0.3)
    err = info.value
    assert err.time is not None and err.step_size is not None and err.step_size >= 0.02
    assert "h_min" in str(err) and err.residual_history
