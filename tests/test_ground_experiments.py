"""Behaviour of the ground experiments (docs/calibration.md), on the paper-rig scene and the
coarse mesh of quick_config (5 x 2 cells), the paper's gait at 0.125 Hz, one steady period after
the ramp.

The checks are physical statements, not pixels:
- friction pushes the fin along the travelling wave (the paper: along the wave), and reversing the
  wave reverses the thrust;
- the thrust grows with mu (the paper's friction sweep);
- marker M's X motion is periodic with the gait: its dominant frequency is a whole multiple of the
  ray frequency, and not the ray frequency itself (the paper's figure 8 puts it at 2 f; on the
  reference mesh the calibrated rig's f and 2 f are about equal, docs/calibration.md);
- the config's solver settings (rtol 1e-3, steps up to 10 ms) stay within 1 % of the thrust of a
  tight solve on the same mesh.
"""

import dataclasses

import numpy as np
import pytest

from fufgym.experiments.contact import crawl_summary, friction_sweep_runs, load_config, quick_config, simulate_crawl

pytestmark = pytest.mark.slow  # minutes on a loaded 2-core machine: not in the fast subset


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
    reverse = dataclasses.replace(config, fin=dataclasses.replace(config.fin, phase_lag=-90.0))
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


def test_the_configs_solver_settings_cost_little_accuracy(config, nominal):
    # The crawl config's Newton tolerance and largest step (rtol 1e-3, 10 ms; docs/performance.md,
    # "The crawl over a whole gait period") against full Newton at rtol 1e-8 with 2.5 ms steps on the same coarse mesh, same
    # run. Tolerance 1 % of the thrust: the settings' error measured over the whole crawl was
    # 0.13 % at mu 0.6 and at most 0.8 % over mu 0.2..1.0 on the earlier light-touch scene.
    tight = dataclasses.replace(config, dynamics=dataclasses.replace(config.dynamics, newton="full", rtol=1e-8, step=2.5e-3))
    reference = crawl_summary(simulate_crawl(tight, progress=False))
    assert config.dynamics.rtol >= 1e-3 and config.dynamics.step >= 1e-2  # the settings under test
    assert abs(nominal["mean_thrust_N"] - reference["mean_thrust_N"]) <= 0.01 * abs(reference["mean_thrust_N"]), (nominal["mean_thrust_N"], reference["mean_thrust_N"])
