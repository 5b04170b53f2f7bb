"""FinTerrain-v0: the rail over a course of sections (friction strips, rough ground, ramps, soft soil)
drawn per episode. The course generator itself: tests/env/test_courses.py."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fufgym  # noqa: F401


# The Gymnasium and SB3 checkers run on every registered env in tests/env/test_env.py.


@pytest.mark.slow  # three resets, each forming the fin on its course: seconds on a loaded machine
def test_the_course_tiles_its_length_and_follows_the_seed():
    env = gym.make("fufgym/FinTerrain-v0", terrain={"course_start": -0.1, "course_length": 1.0, "section_length": [0.05, 0.2], "friction": [0.2, 1.0]})
    courses = [env.reset(seed=s)[1]["course"] for s in (1, 1, 2)]
    env.close()
    a, b, c = courses
    assert a == b and a != c  # the same seed draws the same course
    for course in courses:
        starts, ends, kinds, mus, rises, bumps, moduli = (np.array(x) for x in zip(*course))
        assert starts[0] == -0.1 and ends[-1] == pytest.approx(0.9, abs=1e-12)
        np.testing.assert_array_equal(starts[1:], ends[:-1])  # no gaps, no overlaps
        assert np.all(ends[:-1] - starts[:-1] >= 0.05) and np.all(ends - starts <= 0.2 + 1e-12)
        assert np.all((mus >= 0.2) & (mus <= 1.0))
        assert set(kinds) <= {"friction", "rough", "ramp", "soft"}
        assert np.all((moduli > 0) == (kinds == "soft"))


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
    assert "ground_slope" in layout and obs[layout["ground_slope"]][0] == 0.0  # flat under the fin at reset
    assert "ground_sinkage" in layout and obs[layout["ground_sinkage"]][0] >= 0.0
    assert "ground_friction" not in hidden.unwrapped.observation_layout and obs_hidden.size == obs.size - 3  # mu, slope, sinkage
    assert info_hidden["ground_friction"] == pytest.approx(0.9, rel=1e-12)  # still reported in info
    hidden.close()


def test_only_the_terrain_env_takes_a_terrain_config():
    with pytest.raises(ValueError, match="FinTerrain-v0"):
        gym.make("fufgym/FinCrawl-v0", terrain={})


def test_the_contact_follows_the_drawn_relief():
    from fufgym.envs import courses
    from physics.effects.contact import GroundContact
    from physics.effects.heightfield import HeightFieldContact

    env = gym.make("fufgym/FinTerrain-v0", fidelity="fast")
    _, info = env.reset(seed=4)
    contact = env.unwrapped.sim.model.contact
    assert isinstance(contact, HeightFieldContact)
    drawn = env.unwrapped._course
    terrain = env.unwrapped.config.terrain
    assert contact.field == courses.height_field(drawn, terrain.soil.depth) and {s.kind for s in drawn} == set(courses.KINDS)
    assert env.unwrapped.sim.model.soil.patches == courses.soil_patches(drawn, terrain, env.unwrapped.config.scene.kinetic_friction_ratio)
    assert [s.summary() for s in drawn] == info["course"]
    # The fin starts formed on its episode's ground (relief under it from the course's start), not on the flat one.
    assert any(s.kind != "friction" and s.x_start < 0.4 for s in drawn)
    assert np.abs(env.unwrapped.sim.state.q - env.unwrapped.sim.model.q0).max() > 1e-4
    for _ in range(2):  # the contact runs through the compiled core on the course
        _, _, terminated, truncated, step_info = env.step(env.action_space.sample() * 0.0)
        assert not (terminated or truncated) and np.isfinite(step_info["ground_slope"])
    env.close()
    flat = gym.make("fufgym/FinTerrain-v0", fidelity="fast", terrain={"kinds": ["friction"]})
    flat.reset(seed=4)
    # Friction strips only: the plane's contact, no slope in the observation.
    assert type(flat.unwrapped.sim.model.contact) is GroundContact and "ground_slope" not in flat.unwrapped.observation_layout
    flat.close()


@pytest.mark.parametrize("terrain, message", [({"kinds": []}, "kinds"), ({"kinds": ["gravel"]}, "kinds"), ({"ramp_slope_deg": [-40, 10]}, "ramp_slope_deg"), ({"bump_height": [0.01, 0.001]}, "bump_height")])
def test_bad_terrain_settings_name_the_field(terrain, message):
    from fufgym.configuration import ConfigError

    with pytest.raises(ConfigError, match=message):
        gym.make("fufgym/FinTerrain-v0", terrain=terrain)


def test_the_recording_draws_the_course():
    from fufgym.envs import courses
    from fufgym.recording import ground_grid

    env = gym.make("fufgym/FinTerrain-v0", fidelity="fast")
    env.reset(seed=4)
    contact, soil = env.unwrapped.sim.model.contact, env.unwrapped.sim.model.soil
    vertices, triangles, colors = ground_grid(contact, (-0.1, 0.6), (-0.05, 0.15), soil=soil)
    env.close()
    # The grid lies on the drawn relief (the height field itself; 1e-12 m), on a soft section at its
    # soil's surface (not the bed), and is shaded by each section's mu.
    course = env.unwrapped._course
    field = courses.height_field(course, env.unwrapped.config.terrain.soil.depth)
    surface = field.height(vertices[:, 0], vertices[:, 1])
    for s in course:
        if s.kind == "soft":
            surface[(vertices[:, 0] >= s.x_start) & (vertices[:, 0] < s.x_end)] = s.level
    assert any(s.kind == "soft" and s.x_start < 0.6 for s in course)
    np.testing.assert_allclose(vertices[:, 2], surface, rtol=0, atol=1e-12)
    assert triangles.max() < len(vertices) and colors.dtype == np.uint8
    assert np.ptp(vertices[:, 2]) > 1e-3 and len(np.unique(colors, axis=0)) > 3  # relief and several frictions in view


@pytest.mark.slow  # a recorded reset and step: seconds on a loaded machine
def test_a_terrain_recording_has_the_ground_grid(tmp_path):
    pytest.importorskip("rerun")
    import rerun.chunk as rc

    env = gym.make("fufgym/FinTerrain-v0", fidelity="fast", render_mode="rerun", recording={"folder": str(tmp_path)})
    env.reset(seed=4)
    env.step(env.unwrapped.action_mapping.nominal_action())
    env.close()
    (path,) = tmp_path.glob("*.rrd")
    assert "/world/ground" in {chunk.entity_path for chunk in rc.RrdReader(path).stream()}


def test_a_soft_section_carries_the_fin_and_keeps_its_ruts():
    """One soft section (k = 1e5 Pa/m) under the whole fin: the soil carries points at a few
    millimetres of sinkage, observed as ground_sinkage (float32 of info's value), the ground keeps
    ruts at least as deep, and the thrust counts the soil's friction with the ground's."""
    soft = {"course_start": -1.0, "course_length": 2.0, "section_length": [2.0, 2.0], "friction": [0.6, 0.6], "kinds": ["soft"], "relief_start": -1.0, "soil": {"modulus": [1e5, 1e5]}}
    env = gym.make("fufgym/FinTerrain-v0", fidelity="fast", terrain=soft)
    obs, info = env.reset(seed=0)
    assert info["course"][0][2] == "soft" and info["course"][0][6] == 1e5
    for _ in range(3):
        obs, _, terminated, truncated, info = env.step(env.unwrapped.action_mapping.nominal_action())
        assert not (terminated or truncated)
    unwrapped = env.unwrapped
    model, state = unwrapped.sim.model, unwrapped.sim.state
    env.close()
    assert info["soil_contact"] > 0 and 1e-4 < info["ground_sinkage"] < 0.01
    assert obs[unwrapped.observation_layout["ground_sinkage"]][0] == pytest.approx(info["ground_sinkage"], rel=1e-6)
    assert info["deepest_rut"] >= info["ground_sinkage"]
    soil_x = float(state.extras[model.soil.history_key].friction_force[:, 0].sum())
    ground_x = float(state.extras[model.contact.history_key].friction_force[:, 0].sum())
    assert soil_x != 0.0 and model.friction_x(state) == ground_x + soil_x
