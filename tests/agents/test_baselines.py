"""Baselines in the tethered env at mu = 0.6: the travelling wave and grid-search push forward
(positive mean thrust), and uniform random actions do worse than both.

The physical reference: the paper's fin crawls forward with a travelling wave at 90 deg lag (the
ground's friction gives positive thrust along +X for a wave towards +X); a random gait has no
coherent wave. Episodes are 20 control steps (2 s: the half-period ramp and 1.5 periods of the
1 Hz gait) on the fast preset, to keep the test short; the grid is two waves (the nominal one
and 1.5 Hz). Tolerances: signs and orderings only (thrust > 0 N; random below both in thrust and
in reward), no margins.
"""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)

from agents.baselines import RandomPolicy, TravelingWave, Wave, nominal_wave, wave_action
from agents.config import Grid
from agents.evaluation import evaluate

pytestmark = pytest.mark.slow  # minutes on a loaded 2-core machine: not in the fast subset

STEPS = 20


@pytest.fixture(scope="module")
def rows():
    grid = Grid(amplitude_deg=(30.0,), phase_lag_deg=(90.0,), frequency_hz=(1.0, 1.5))
    result = evaluate(["traveling-wave", "random", "grid-search"], friction=[0.6], episodes=1, env_id="fufgym/FinCrawl-v0", env_config={"fidelity": "fast"}, grid=grid, max_episode_steps=STEPS, progress=False)
    return {r["policy"]: r for r in result.rows}, result


def test_traveling_wave_and_grid_search_push_forward(rows):
    by, _ = rows
    assert by["traveling-wave"]["thrust"] > 0.0
    assert by["grid-search"]["thrust"] > 0.0
    assert by["traveling-wave"]["episodes"] == by["grid-search"]["episodes"] == 1


def test_random_does_worse_than_both(rows):
    by, _ = rows
    for name in ("traveling-wave", "grid-search"):
        assert by["random"]["thrust"] < by[name]["thrust"], name
        assert by["random"]["reward"] < by[name]["reward"], name


def test_grid_search_picks_the_best_wave_of_its_grid(rows):
    by, result = rows
    grid_rewards = {r["gait"]: r["reward"] for r in result.grid_rows}
    assert len(grid_rewards) == 2
    best = max(grid_rewards, key=grid_rewards.get)
    assert by["grid-search"]["gait"] == best
    assert by["grid-search"]["reward"] == max(grid_rewards.values())
    # The nominal wave is in the grid and its episode is the traveling-wave baseline's (run once).
    assert grid_rewards[Wave(30.0, 90.0, 1.0).label()] == by["traveling-wave"]["reward"]


def test_wave_action_helper_matches_the_env_mapping():
    """wave_action(env, nominal) is the env's own nominal action in both action modes (reference:
    ActionMapping.nominal_action, tolerance 1e-6 in action units), and an absolute-mode action
    maps back to the wave's commands (phases modulo 2 pi; tolerance 1e-9 rad / Hz)."""
    from fufgym.envs.fin_crawl import FinCrawlEnv

    for mode in ("absolute", "residual"):
        env = FinCrawlEnv(config={"action": {"mode": mode}})
        wave = nominal_wave(env.config)
        np.testing.assert_allclose(wave_action(env, wave), env.action_mapping.nominal_action(), atol=1e-6)
    wave = Wave(40.0, 60.0, 1.5)
    cmd = env_cmd = FinCrawlEnv(config={"action": {"mode": "absolute"}})
    commands = cmd.action_mapping.commands(wave_action(env_cmd, wave))
    np.testing.assert_allclose(commands.amplitude, np.deg2rad(40.0), atol=1e-6)
    dphase = np.angle(np.exp(1j * (commands.phase + np.arange(5) * np.deg2rad(60.0))))
    np.testing.assert_allclose(dphase, 0.0, atol=1e-6)
    assert commands.frequency == pytest.approx(1.5, abs=1e-6)


def test_policies_are_seeded_and_shaped():
    import gymnasium as gym

    space = gym.spaces.Box(-1.0, 1.0, shape=(11,), dtype=np.float32)
    a, b = RandomPolicy(), RandomPolicy()
    a.reset(seed=3, action_space=space)
    b.reset(seed=3, action_space=space)
    x, y = a.act(None), b.act(None)
    assert x.shape == (11,) and np.array_equal(x, y) and np.all(np.abs(x) <= 1.0)
    tw = TravelingWave()
    tw.reset(action_space=space)
    assert np.array_equal(tw.act(None), np.zeros(11, np.float32))
