"""Slopes (scene.slope_deg): gravity tilts in the rig's frame, and on the rail the carriage feels
the down-slope weight."""

from __future__ import annotations

import math

import gymnasium as gym
import pytest

import fufgym  # noqa: F401
from physics.fin import FinSpec


def test_gravity_tilts_with_the_slope_and_flat_ground_is_unchanged():
    assert FinSpec(gravity=9.81).gravity_vector == (0.0, 0.0, -9.81)
    gx, gy, gz = FinSpec(gravity=9.81, slope=10.0).gravity_vector
    assert (gx, gy, gz) == pytest.approx((-9.81 * math.sin(math.radians(10.0)), 0.0, -9.81 * math.cos(math.radians(10.0))), rel=1e-15)
    with pytest.raises(ValueError, match="slope"):
        FinSpec(slope=90.0)


@pytest.mark.parametrize("slope", [10.0, -5.0])
def test_a_lifted_fin_rolls_down_the_slope_with_its_carriage(slope):
    # Base 0.3 m above a 0.1 m fin: no contact, no friction, no rail drag, so the carriage (and the
    # fin on it) accelerates at exactly g sin(slope) down the slope: x = -g sin(slope) t^2 / 2.
    # Reference: that kinematics; tolerance 1e-12 relative (the coupling intervals integrate
    # constant accelerations exactly, up to round-off).
    env = gym.make("fufgym/FinCrawlRail-v0", scene={"preset": "light-touch", "slope_deg": slope, "base_height": 0.3},
                   rail={"carriage_mass": 1.0}, randomization={"start_perturbation": 0.0})
    env.reset(seed=0, options={"friction": 0.6})
    a = env.unwrapped.action_mapping.nominal_action()
    info = [env.step(a)[4] for _ in range(2)][-1]
    env.close()
    assert info["n_contact"] == 0
    expected = -0.5 * 9.81 * math.sin(math.radians(slope)) * 0.2**2
    assert info["carriage_position"] == pytest.approx(expected, rel=1e-12)
