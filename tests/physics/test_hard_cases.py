"""Hard cases stay numerically stable: they complete without NaN and with physically bounded
energy (adaptive steps allowed); what cannot be completed raises ConvergenceError saying why."""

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


DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def fast_fin():
    from physics.fin import Fin, FinSpec

    # 4 Hz, 45 deg, coarse mesh (2 cells per bay), amplitude ramp over one period.
    fin = Fin(FinSpec(n_per_bay=2, frequency=4.0, amplitude=45.0, ramp_periods=1.0))
    return fin, fin.form(0.0)


def _integrator(fin, error_tolerance=None):
    return GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=0.5, h_max=5e-3, h_min=1e-6, rtol=1e-6, atol=1e-9, error_tolerance=error_tolerance))


@pytest.mark.slow
def test_fin_at_4_hz_and_45_degrees_with_rho_half_for_2_seconds(fast_fin):
    fin, q0 = fast_fin
    # This undamped fin is chaotic: a round-off-level change of the kernels once sent it into a
    # whipping node (slopes changing at 2e4 /s) where, with convergence-only step control, a
    # 0.3 ms step pumped the kinetic energy from 0.65 J to 1.9 J and on to 1.9 kJ. Local error
    # control catches such steps. Its tolerance, 1.0 (slope units), lies above the estimates of
    # the regular motion (up to 0.96 over the first 1.25 s, median 0.05-0.18) and below those
    # of the whip (3-20); with it the run peaked at 0.14 J (docs/physics.md, "Local error control").
    integ = _integrator(fin, error_tolerance=1.0)
    state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=5e-3)
    peak = {"kinetic": 0.0}

    def watch(st):
        assert np.all(np.isfinite(st.q)) and np.all(np.isfinite(st.v))
        peak["kinetic"] = max(peak["kinetic"], fin.scene.kinetic_energy(st.v))

    state = integ.advance(state, 2.0, on_step=watch)
    assert state.t == 2.0
    # Physical bound: the whole fin moving rigidly at the rays' peak tip speed
    # v = w A 2 pi f = 0.1 m * 0.785 * 25.1 /s = 2.0 m/s has 1/2 m v^2 (0.04 J for its 21 g);
    # a bounded flexible motion stays within a few times that.
    v_tip = fin.spec.width * 45 * DEG * 2 * np.pi * 4.0
    assert peak["kinetic"] <= 5 * 0.5 * fin.plate.mass * v_tip**2


@pytest.mark.slow
def test_abrupt_command_change_through_the_dynamics(fast_fin):
    from dataclasses import replace

    from physics.rays import RayCommands

    fin, q0 = fast_fin
    n = fin.spec.n_rays
    kin = fin.kinematics
    integ = _integrator(fin)
    state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=5e-3)
    state = integ.advance(state, 0.3)
    # Amplitude 45 -> 0 -> 45 deg, each in one 0.1 s control step, at the nominal 4 Hz.
    for t_cmd, amplitude in ((0.3, 0.0), (0.4, 45 * DEG)):
        rays = kin.with_commands(state.extras["rays"], state.t, RayCommands.traveling_wave(n, amplitude, 4.0, 90 * DEG))
        state = integ.advance(replace(state, extras={**state.extras, "rays": rays}), t_cmd + 0.1)
    rays_final = state.extras["rays"]
    state = integ.advance(state, 1.5)
    assert state.t == 1.5 and np.all(np.isfinite(state.q))
    # The last command's transition, sampled finely: theta_ddot <= |A_dd| + 2 |A_d| w + A w^2 with
    # the cubic transition's bounds |A_dd| <= 6 dA / T^2, |A_d| <= 1.5 dA / T (its duration T from
    # the rate limit; dA <= 45 deg) and w = 2 pi 4 Hz (the phase command does not change).
    ts = np.linspace(0.4, 1.5, 4001)
    acc = np.array([kin.angles(rays_final, t)[2] for t in ts])
    dA = 45 * DEG
    T = max(kin.min_transition, 1.5 * dA / kin.rates[0])
    w = 2 * np.pi * 4.0
    assert np.abs(acc).max() <= 6 * dA / T**2 + 3 * dA / T * w + dA * w**2


@pytest.mark.slow
def test_local_error_control_rejects_and_halves_inaccurate_steps(fast_fin):
    # The same fin over its first 0.1 s: with a tolerance far below the regular motion's error
    # estimates (median ~0.05) the stepper must cut steps that plain convergence control accepts,
    # and every accepted step must meet the tolerance.
    fin, q0 = fast_fin
    plain = _integrator(fin)
    plain.advance(plain.initial_state(q=q0, extras=fin.initial_extras(), h=5e-3), 0.1)
    tight = _integrator(fin, error_tolerance=1e-3)
    tight_state = tight.initial_state(q=q0, extras=fin.initial_extras(), h=5e-3)
    am, af, gamma, beta = tight.settings.coefficients
    u = fin.scene.unknowns
    worst = [0.0]

    def watch(new, old=[tight_state]):
        h = new.t - old[0].t
        worst[0] = max(worst[0], h * h * abs(beta - 1 / 6) * np.abs(new.qdd[u] - old[0].qdd[u]).max())
        old[0] = new

    tight.advance(tight_state, 0.1, on_step=watch)
    assert tight.stats.rejected > plain.stats.rejected
    assert tight.stats.steps > plain.stats.steps
    assert worst[0] <= 1e-3
    with pytest.raises(ValueError, match="error_tolerance"):
        IntegratorSettings(error_tolerance=0.0)
