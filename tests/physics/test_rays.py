"""Ray kinematics: exact derivatives, smooth rate-limited command changes, exact phase."""

import numpy as np
import pytest

from physics.rays import RayCommands, RayKinematics

DEG = np.pi / 180.0


def kinematics(ramp=4.0):
    return RayKinematics(5, RayCommands.traveling_wave(5, 30 * DEG, 0.25, 90 * DEG), ramp_time=ramp)


def fd(k, x, t, h=1e-6):
    a = k.angles(x, t + h)
    b = k.angles(x, t - h)
    return (a[0] - b[0]) / (2 * h), (a[1] - b[1]) / (2 * h)


@pytest.mark.parametrize("t", [0.5, 2.0, 3.99, 6.0])
def test_rates_and_accelerations_match_finite_differences(t):
    k = kinematics()
    x = k.initial_extras()
    _, dth, ddth, _ = k.angles(x, t)
    d1, d2 = fd(k, x, t)
    # Central differences with h = 1e-6 s: truncation ~h^2 |theta'''| << 1e-6.
    np.testing.assert_allclose(dth, d1, atol=1e-6)
    np.testing.assert_allclose(ddth, d2, atol=1e-4)


def test_abrupt_command_change_is_smooth_and_bounded():
    # Amplitude 0 -> 45 deg in one control step (0.1 s) at 2 Hz: the filter turns it into a C1
    # motion whose acceleration stays bounded by the transition's cubic (6 |dA| / T^2 plus the
    # oscillation's own A (2 pi f)^2 terms).
    k = RayKinematics(5, RayCommands.traveling_wave(5, 0.0, 2.0, 90 * DEG), ramp_time=0.0)
    x = k.initial_extras()
    x = k.with_commands(x, 1.0, RayCommands.traveling_wave(5, 45 * DEG, 2.0, 90 * DEG))
    ts = np.linspace(0.5, 3.0, 25001)
    th = np.array([k.angles(x, t)[0] for t in ts])
    dth = np.array([k.angles(x, t)[1] for t in ts])
    ddth = np.array([k.angles(x, t)[2] for t in ts])
    dt = ts[1] - ts[0]
    # C1: no jumps of theta or theta_dot between samples beyond what the bounded derivative allows.
    assert np.max(np.abs(np.diff(th, axis=0))) <= np.max(np.abs(dth)) * dt * 1.01
    assert np.max(np.abs(np.diff(dth, axis=0))) <= np.max(np.abs(ddth)) * dt * 1.01
    T = max(k.min_transition, 1.5 * 45 * DEG / k.rates[0])
    w = 2 * np.pi * 2.0
    bound = 6 * 45 * DEG / T**2 + 2 * (1.5 * 45 * DEG / T) * w + 45 * DEG * w**2
    assert np.max(np.abs(ddth)) <= bound
    # After the transition the amplitude is the commanded one.
    assert np.max(np.abs(th[ts > 1.0 + T + 0.5])) == pytest.approx(45 * DEG, rel=1e-3)


def test_frequency_change_keeps_phase_continuous():
    k = RayKinematics(5, RayCommands.traveling_wave(5, 30 * DEG, 0.5, 90 * DEG), ramp_time=0.0)
    x0 = k.initial_extras()
    psi_before = k.angles(x0, 2.0)[3]
    x1 = k.with_commands(x0, 2.0, RayCommands.traveling_wave(5, 30 * DEG, 1.5, 90 * DEG))
    assert k.angles(x1, 2.0)[3] == pytest.approx(psi_before, abs=1e-12)
    # Long after the change the phase advances at the new frequency.
    p1, p2 = k.angles(x1, 10.0)[3], k.angles(x1, 11.0)[3]
    assert (p2 - p1) / (2 * np.pi) == pytest.approx(1.5, rel=1e-12)


def test_commands_are_validated():
    k = kinematics()
    x = k.initial_extras()
    with pytest.raises(ValueError, match="finite"):
        k.with_commands(x, 0.0, RayCommands(np.full(5, np.nan), np.zeros(5), np.zeros(5), 1.0))
    with pytest.raises(ValueError, match="5 amplitudes"):
        k.with_commands(x, 0.0, RayCommands(np.zeros(4), np.zeros(4), np.zeros(4), 1.0))
    with pytest.raises(ValueError, match="frequency"):
        k.with_commands(x, 0.0, RayCommands(np.zeros(5), np.zeros(5), np.zeros(5), -1.0))


def test_with_commands_does_not_mutate():
    k = kinematics()
    x = k.initial_extras()
    copy = {key: np.copy(v) for key, v in x.items()}
    k.with_commands(x, 1.0, RayCommands.traveling_wave(5, 10 * DEG, 1.0, 45 * DEG))
    for key in x:
        np.testing.assert_array_equal(x[key], copy[key])


@pytest.mark.parametrize("n_radial, chuck_length, width", [(3, 0.06, 0.1), (5, 0.05, 0.08), (4, 0.07, 0.1)])
def test_the_mesh_puts_a_node_line_at_the_chuck_end(n_radial, chuck_length, width):
    """Even radial spacing of n_radial = 3 would put nodes at 0, 0.033, 0.067 m and tie only
    0.033 m of a 0.06 m chuck (measured: half the thrust); the fin's mesh grades its radial
    divisions so that a node line lies at the chuck's end, and the tie holds the whole chuck."""
    from physics.fin import Fin, FinSpec

    fin = Fin(FinSpec(n_radial=n_radial, n_per_bay=2, chuck_length=chuck_length, width=width))
    radius = np.linalg.norm(fin.mesh.nodes, axis=1) - fin.spec.inner_radius
    held = [radius[t.nodes].max() for t in fin.ties]
    np.testing.assert_allclose(held, chuck_length, rtol=0, atol=1e-12 * width)
    assert np.unique(np.round(radius, 12)).size == n_radial + 1


def test_a_single_radial_division_cannot_hold_a_chuck():
    from physics.fin import Fin, FinSpec

    with pytest.raises(ValueError, match="n_radial"):
        Fin(FinSpec(n_radial=1, n_per_bay=2))
