"""Behaviour of the ground experiments (issue 4, section 4), on the coarse mesh (5 x 8 cells),
the paper-like gait at 0.25 Hz, one steady period after the ramp.

The checks are physical statements, not pixels:
- friction pushes the fin along the travelling wave (the paper: along the wave), and reversing the
  wave reverses the thrust;
- the thrust grows with mu (the paper's friction sweep);
- marker M's X motion is periodic with the gait: its dominant frequency is a whole multiple of the
  ray frequency, and not the ray frequency itself (the paper's figure 8 puts it at 2 f; our fin
  gives 3 f, see docs/contact.md).
"""

import dataclasses

import numpy as np
import pytest

from fufgym.experiments.contact import crawl_summary, friction_sweep_runs, load_config, quick_config, simulate_crawl


@pytest.fixture(scope="module")
def config():
    return quick_config(load_config("crawl"))


@pytest.fixture(scope="module")
def nominal(config):
    return crawl_summary(simulate_crawl(config, progress=False))


def test_thrust_points_along_the_wave(nominal):
    assert nominal["wave_direction_x"] == 1.0
    assert nominal["thrust_along_wave"] and nominal["mean_thrust_N"] > 0.0
    # Coulomb bound: |mean thrust| <= mu_k x mean normal force (mean of |f_T| <= mu f_N per point).
    assert abs(nominal["mean_thrust_N"]) <= 0.6 * nominal["mean_normal_N"] * (1 + 1e-9)


def test_reversed_wave_reverses_the_thrust(config, nominal):
    reverse = dataclasses.replace(config, fin={**config.fin, "phase_lag": -90.0})
    summary = crawl_summary(simulate_crawl(reverse, progress=False))
    assert summary["wave_direction_x"] == -1.0
    assert summary["thrust_along_wave"] and summary["mean_thrust_N"] < 0.0


def test_marker_x_motion_is_a_gait_harmonic(nominal):
    ratio = nominal["M_x_dominant_frequency_Hz"] / nominal["ray_frequency_Hz"]
    # FFT resolution over one period (after the ramp) is f itself: a whole multiple within 0.25 f.
    assert abs(ratio - round(ratio)) <= 0.25 and round(ratio) >= 2, ratio


def test_thrust_grows_with_friction(config, nominal):
    low, high = friction_sweep_runs(dataclasses.replace(config, frictions=(0.2, 1.0)), progress=False)
    thrust = np.array([low["mean_thrust_N"], nominal["mean_thrust_N"], high["mean_thrust_N"]])  # mu 0.2, 0.6, 1.0
    assert np.all(np.diff(thrust) > 0), thrust
