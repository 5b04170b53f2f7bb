"""FinTerrain-v0: the rail over a course of friction strips drawn per episode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fufgym  # noqa: F401


# The Gymnasium and SB3 checkers run on every registered env in tests/env/test_env.py.


def test_the_course_tiles_its_length_and_follows_the_seed():
    env = gym.make("fufgym/FinTerrain-v0", terrain={"course_start": -0.1, "course_length": 1.0, "section_length": [0.05, 0.2], "friction": [0.2, 1.0]})
    courses = [env.reset(seed=s)[1]["course"] for s in (1, 1, 2)]
    env.close()
    a, b, c = courses
    assert a == b and a != c  # the same seed draws the same course
    for course in courses:
        starts, ends, mus = (np.array(x) for x in zip(*course))
        assert starts[0] == -0.1 and ends[-1] == pytest.approx(0.9, abs=1e-12)
        np.testing.assert_array_equal(starts[1:], ends[:-1])  # no gaps, no overlaps
        assert np.all(ends[:-1] - starts[:-1] >= 0.05) and np.all(ends - starts <= 0.2 + 1e-12)
        assert np.all((mus >= 0.2) & (mus <= 1.0))


def test_the_ground_under_the_fin_is_observed_or_hidden():
    # One strip of mu 0.9 under the whole fin (the base runs from 0 to 0.4 m): every contact
    # point reads 0.9 (exact: no modulation).
    one = {"course_start": -1.0, "course_length": 2.0, "section_length": [2.0, 2.0], "friction": [0.9, 0.9]}
    env = gym.make("fufgym/FinTerrain-v0", terrain=one)
    obs, info = env.reset(seed=0, options={"friction": 0.3})
    layout = env.unwrapped.observation_layout
    assert obs[layout["ground_friction"]][0] == pytest.approx(0.9, rel=1e-7)  # float32 observation
    assert info["ground_friction"] == pytest.approx(0.9, rel=1e-12) and info["friction"] == 0.3  # a mean of equal values: round-off
    env.close()
    hidden = gym.make("fufgym/FinTerrain-v0", terrain=dict(one, observe_ground=False))
    obs_hidden, info_hidden = hidden.reset(seed=0, options={"friction": 0.3})
    assert "ground_friction" not in hidden.unwrapped.observation_layout and obs_hidden.size == obs.size - 1
    assert info_hidden["ground_friction"] == pytest.approx(0.9, rel=1e-12)  # still reported in info
    hidden.close()


def test_only_the_terrain_env_takes_a_terrain_config():
    with pytest.raises(ValueError, match="FinTerrain-v0"):
        gym.make("fufgym/FinCrawl-v0", terrain={})
