"""FinSwim-v0: the fin in deep water on the rail carriage (or tethered), no ground. The Gymnasium
and SB3 checkers, the reward's terms and seeded reproducibility run on every registered env in
tests/env/test_env.py. Fast preset, episodes of a few 0.1 s steps."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fufgym  # noqa: F401
from fufgym.envs.config import ConfigError

RHO, G = 1000.0, 9.81


@pytest.fixture(scope="module")
def swim():
    env = gym.make("fufgym/FinSwim-v0")
    yield env
    env.close()


def steps(env, n, **reset):
    env.reset(seed=0, **reset)
    a = env.unwrapped.action_mapping.nominal_action()
    return [env.step(a) for _ in range(n)]


def test_the_scene_has_water_and_no_ground(swim):
    obs, info = swim.reset(seed=0)
    base = swim.unwrapped
    names = [effect.name for effect in base.sim.model.fin.scene.effects]
    assert "water" in names and "ground" not in names and base.sim.model.contact is None
    assert "contact_fraction" not in base.observation_layout and "wetted_fraction" in base.observation_layout
    assert obs[base.observation_layout["wetted_fraction"]][0] == 1.0 and info["wetted_fraction"] == 1.0  # deep water
    assert not any(key in info for key in ("friction", "n_contact", "normal_force"))
    with pytest.raises(ValueError, match="unknown reset option 'friction'; allowed options: base_height, shear_modulus"):
        swim.reset(options={"friction": 0.5})


def test_at_rest_the_water_gives_the_buoyancy_of_the_fin(swim):
    # At reset the fin is at rest (v = 0: no drag), so the water's force is Archimedes' rho g h A
    # along +Z, A the fin's current area. Reference: rho g h A0 with A0 the rubber's reference
    # area (its mass / (density h)); tolerance 2 %, room for the formed fin's stretch (measured
    # 0.3 %). Its X and Y components are exactly 0 (buoyancy alone, along +Z).
    _, info = swim.reset(seed=0)
    model = swim.unwrapped.sim.model
    spec = model.spec
    area = model.plate_mass / (spec.density * spec.thickness)
    force = info["water_force"]
    assert force[0] == 0.0 and force[1] == 0.0
    assert force[2] == pytest.approx(RHO * G * spec.thickness * area, rel=0.02)


def test_the_nominal_wave_swims_against_its_travel(swim):
    # Resistive theory (the swimming-sanity validation case): the wave runs toward +X, the thrust
    # points to -X, so the carriage swims toward -X and the reward's speed (along
    # swim.direction_x = -1) is positive once the amplitude has ramped in (0.5 s).
    out = steps(swim, 10)
    infos = [info for *_, info in out]
    assert infos[-1]["carriage_position"] < 0.0 and infos[-1]["carriage_velocity"] < 0.0
    assert all(i["speed"] > 0.0 for i in infos[5:])
    assert all(i["reward_terms"]["speed"] == i["speed"] for i in infos)  # speed_weight 1
    assert infos[-1]["distance"] == -(infos[-1]["carriage_position"] - infos[-2]["carriage_position"])


def test_tethered_the_reward_counts_the_thrust_along_the_swimming_direction():
    # The same tethered fin with direction_x = -1 and +1: the physics is the same (bitwise), the
    # thrust changes sign exactly. With -1 the nominal wave's thrust is positive once ramped in.
    runs = {}
    for direction in (-1, 1):
        env = gym.make("fufgym/FinSwim-v0", swim={"tethered": True, "direction_x": direction})
        assert not env.unwrapped.rail and "carriage_velocity" not in env.unwrapped.observation_layout
        runs[direction] = [info for *_, info in steps(env, 6)]
        env.close()
    for back, ahead in zip(runs[-1], runs[1]):
        assert set(back["reward_terms"]) == {"thrust", "energy", "smoothness"}
        assert back["thrust"] == -ahead["thrust"] and back["reward_terms"]["thrust"] == back["thrust"]
        assert np.array_equal(back["water_force"], ahead["water_force"])
    assert all(i["thrust"] > 0.0 for i in runs[-1][3:])


@pytest.mark.slow  # its own water: a formation of its own (about 4 s)
def test_a_current_carries_the_still_fin():
    # Rays still (amplitude 0) in a current of 0.1 m/s along +X: the drag pulls the carriage
    # downstream, never faster than the water (a body carried by drag alone approaches the
    # current's speed from below).
    env = gym.make("fufgym/FinSwim-v0", gait={"amplitude_deg": 0.0}, water={"current": [0.1, 0.0, 0.0]}, randomization={"start_perturbation": 0.0})
    infos = [info for *_, info in steps(env, 3)]
    env.close()
    velocity = [i["carriage_velocity"] for i in infos]
    assert 0.0 < velocity[0] < velocity[1] < velocity[2] < 0.1


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"water": {"density": -1.0}}, "water.density"),
        ({"water": {"normal_coefficient": 0.0}}, "water.normal_coefficient"),
        ({"water": {"tangential_coefficient": -0.1}}, "water.tangential_coefficient"),
        ({"water": {"current": [0.1, 0.0]}}, "water.current"),
        ({"water": {"level": "deep"}}, "water.level"),
        ({"swim": {"direction_x": 0}}, "swim.direction_x"),
        ({"swim": {"tethered": True}, "rail": {"carriage_mass": 1.0}}, "takes no rail config"),
        ({"amphibious": {}}, "only fufgym/FinAmphibious-v0"),
    ],
)
def test_bad_config_raises_a_clear_error(overrides, message):
    with pytest.raises((ConfigError, ValueError), match=message):
        gym.make("fufgym/FinSwim-v0", **overrides)


def test_the_dry_envs_take_no_water():
    with pytest.raises(ValueError, match="only fufgym/FinSwim-v0 and fufgym/FinAmphibious-v0 take a water config"):
        gym.make("fufgym/FinCrawlRail-v0", water={})
    with pytest.raises(ValueError, match="only fufgym/FinSwim-v0 takes a swim config"):
        gym.make("fufgym/FinCrawl-v0", swim={})


@pytest.mark.slow  # its own water: a formation of its own (about 4 s)
def test_a_recording_draws_the_free_surface(tmp_path):
    pytest.importorskip("rerun")
    import rerun.chunk as rc

    env = gym.make("fufgym/FinSwim-v0", render_mode="rerun", water={"level": 0.3}, recording={"folder": str(tmp_path)})
    steps(env, 1)
    env.close()
    (path,) = tmp_path.glob("*.rrd")
    entities = {chunk.entity_path for chunk in rc.RrdReader(path).stream()}
    assert {"/world/water_surface", "/world/water_force", "/world/fin", "/plots/wetted_fraction"} <= entities
    assert "/world/ground" not in entities


def test_the_record_episodes_wrapper_uses_the_water_recorder(swim, tmp_path):
    pytest.importorskip("rerun")
    import rerun.chunk as rc

    from fufgym.recording import RecordEpisodes

    wrapped = RecordEpisodes(swim, folder=tmp_path)
    wrapped.reset(seed=0)
    wrapped.step(swim.unwrapped.action_mapping.nominal_action())
    wrapped.recorder.close()
    (path,) = tmp_path.glob("*.rrd")
    assert "/world/water_force" in {chunk.entity_path for chunk in rc.RrdReader(path).stream()}


@pytest.mark.slow  # its own water: a formation of its own (about 4 s)
def test_added_mass_is_the_strip_theory_value_of_the_fin_width():
    """water.added_mass: m_a = pi rho b / 4 per wetted area (b the fin's width, strip theory's
    pi/4 rho b^2 per length; reference value to 1e-12), the scene refreshes its mass every step,
    and the tethered fin swims with it (finite observations and rewards)."""
    env = gym.make("fufgym/FinSwim-v0", water={"added_mass": True}, swim={"tethered": True})
    try:
        env.reset(seed=0)
        model = env.unwrapped.sim.model
        assert model.water.added_mass == pytest.approx(np.pi * RHO * model.spec.width / 4.0, rel=1e-12)
        assert model.fin.scene.mass_effects == [model.water]
        a = env.unwrapped.action_mapping.nominal_action()
        results = [env.step(a) for _ in range(3)]
        assert all(np.all(np.isfinite(obs)) and np.isfinite(r) for obs, r, *_ in results)
    finally:
        env.close()
