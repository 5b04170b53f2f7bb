"""FinAmphibious-v0: the fin on the rail carriage from under water up a beach. The Gymnasium and
SB3 checkers, the reward's terms and seeded reproducibility run on every registered env in
tests/env/test_env.py. Fast preset, episodes of a few 0.1 s steps."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import fufgym  # noqa: F401
from fufgym.envs.config import ConfigError, EnvConfig
from fufgym.envs.simulation import water_surface


@pytest.fixture(scope="module")
def beach():
    env = gym.make("fufgym/FinAmphibious-v0")
    yield env
    env.close()


def test_the_default_beach_sits_beneath_the_given_config():
    default = gym.make("fufgym/FinAmphibious-v0").unwrapped.config
    assert (default.scene.slope_deg, default.rail.carriage_mass, default.amphibious.shoreline_x) == (15.0, 0.2, 0.6)
    steeper = gym.make("fufgym/FinAmphibious-v0", scene={"slope_deg": 20.0}).unwrapped.config
    assert (steeper.scene.slope_deg, steeper.rail.carriage_mass) == (20.0, 0.2)
    # The free surface meets the ground z = 0 at the shoreline: up . (0.6, 0, 0) = level (exact:
    # the same product).
    level, up = water_surface(steeper)
    a = math.radians(20.0)
    assert up == (math.sin(a), 0.0, math.cos(a)) and level == 0.6 * math.sin(a)


def test_the_fin_starts_under_water_resting_on_the_slope(beach):
    _, info = beach.reset(seed=0, options={"friction": 0.6})
    assert info["wetted_fraction"] == 1.0 and info["n_contact"] > 0
    # At rest (v = 0: no drag) the water's force is the buoyancy alone, along the world's up
    # (sin 15 deg, 0, cos 15 deg) in the rig's frame: F_x / F_z = tan 15 deg, F_y = 0. Tolerance
    # 1e-12 relative (round-off).
    force = info["water_force"]
    assert force[1] == 0.0 and force[2] > 0.0
    assert force[0] / force[2] == pytest.approx(math.tan(math.radians(15.0)), rel=1e-12)


def test_the_nominal_wave_climbs_and_lifts_the_fin_through_the_surface(beach):
    # Measured (fast preset, mu 0.6): the carriage is 4-7 mm up the slope after 0.5-1 s, the fin's
    # rays lift part of it above the surface (wetted 0.95-0.98 at 1-2 s). The check: it moves up,
    # not down, the 15 deg slope against the carriage's and the fin's weight, and the surface
    # crosses the fin.
    beach.reset(seed=0, options={"friction": 0.6})
    a = beach.unwrapped.action_mapping.nominal_action()
    infos = [beach.step(a)[4] for _ in range(8)]
    assert infos[-1]["carriage_position"] > 0.0
    assert min(i["wetted_fraction"] for i in infos) < 1.0
    assert all(i["reward_terms"]["speed"] == i["speed"] for i in infos)  # speed_weight 1, along +X


@pytest.mark.parametrize(
    "config, message",
    [
        ({"water": {"level": 0.1}}, r"water.level = 0.1 is invalid in fufgym/FinAmphibious-v0"),
        ({"scene": {"slope_deg": 0.0}}, r"scene.slope_deg = 0.0 is invalid in fufgym/FinAmphibious-v0"),
        ({"amphibious": {"shoreline_x": 0.3}}, r"amphibious.shoreline_x = 0.3 is invalid; allowed values: a position beyond the fin's front end"),
        ({"amphibious": {"shoreline_x": -1.0}}, r"amphibious.shoreline_x"),
        ({"swim": {}}, r"only fufgym/FinSwim-v0 takes a swim config"),
    ],
)
def test_bad_config_raises_a_clear_error(config, message):
    with pytest.raises((ConfigError, ValueError), match=message):
        gym.make("fufgym/FinAmphibious-v0", **config)


def test_a_yaml_config_goes_over_the_defaults_and_its_errors_name_the_file(tmp_path):
    good = tmp_path / "beach.yaml"
    good.write_text("scene:\n  slope_deg: 20.0\n")
    cfg = gym.make("fufgym/FinAmphibious-v0", config=good).unwrapped.config
    assert (cfg.scene.slope_deg, cfg.rail.carriage_mass) == (20.0, 0.2)
    bad = tmp_path / "cliff.yaml"
    bad.write_text("scene:\n  slope_deg: 100\n")
    with pytest.raises(ConfigError, match=r"cliff\.yaml: scene.slope_deg = 100 is invalid"):
        gym.make("fufgym/FinAmphibious-v0", config=bad)


def test_an_env_config_instance_is_taken_as_it_is():
    # No defaults beneath an EnvConfig: its flat ground is refused, not silently tilted.
    with pytest.raises(ConfigError, match="scene.slope_deg = 0.0"):
        gym.make("fufgym/FinAmphibious-v0", config=EnvConfig())


@pytest.mark.slow
def test_a_shoreline_too_close_for_a_submerged_start_is_refused_at_reset():
    # 0.45 m: beyond the base's front end (0.4 m), but the formed fin reaches up to 0.134 m along
    # up at 15 deg (measured), above the surface's 0.45 sin 15 deg = 0.116 m.
    env = gym.make("fufgym/FinAmphibious-v0", amphibious={"shoreline_x": 0.45})
    with pytest.raises(ConfigError, match=r"amphibious.shoreline_x = 0.45 m leaves .* of the fin out of the water at reset"):
        env.reset(seed=0)
    env.close()


def test_a_recording_draws_the_tilted_surface_over_the_ground(tmp_path):
    pytest.importorskip("rerun")
    import rerun.chunk as rc

    env = gym.make("fufgym/FinAmphibious-v0", render_mode="rerun", recording={"folder": str(tmp_path)})
    env.reset(seed=0, options={"friction": 0.6})
    env.step(env.unwrapped.action_mapping.nominal_action())
    env.close()
    (path,) = tmp_path.glob("*.rrd")
    entities = {chunk.entity_path for chunk in rc.RrdReader(path).stream()}
    assert {"/world/ground", "/world/water_surface", "/world/water_force", "/world/contact_forces", "/plots/mu", "/plots/wetted_fraction"} <= entities


def test_an_rgb_frame_shows_the_fin():
    frames = gym.make("fufgym/FinAmphibious-v0", render_mode="rgb_array")
    frames.reset(seed=0, options={"friction": 0.6})
    picture = frames.render()
    frames.close()
    assert picture.dtype == np.uint8 and picture.ndim == 3 and picture.shape[2] == 3 and picture.std() > 0
