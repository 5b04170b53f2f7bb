"""Configs: frozen dataclasses, YAML overrides, named errors, presets, registration."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import pytest

import fufgym
from fufgym.envs.config import FIDELITY_PRESETS, SCENE_PRESETS, ConfigError, EnvConfig, Fidelity, SceneConfig, load_config, read_yaml

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "env"
SCENES = CONFIGS.parent / "scenes"


def test_defaults_are_frozen():
    cfg = EnvConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.control_frequency = 5.0
    assert cfg.fidelity == FIDELITY_PRESETS["fast"]


def test_unknown_top_level_key_names_key_and_allowed():
    with pytest.raises(ConfigError) as err:
        load_config({"control_frequncy": 5.0})
    msg = str(err.value)
    assert "control_frequncy" in msg and "control_frequency" in msg and "fidelity" in msg


def test_unknown_section_key_names_key_and_allowed():
    with pytest.raises(ConfigError) as err:
        load_config(reward={"energy_wieght": 1.0})
    msg = str(err.value)
    assert "reward.energy_wieght" in msg and "energy_weight" in msg and "smoothness_weight" in msg


@pytest.mark.parametrize(
    "overrides, names",
    [
        ({"on_physics_error": "ignore"}, ("on_physics_error", "'truncate'", "'terminate'", "'raise'")),
        ({"fidelity": "ultra"}, ("fidelity", "'fast'", "'balanced'", "'accurate'")),
        ({"fidelity": {"newton": "quasi"}}, ("fidelity.newton", "'modified'", "'full'")),
        ({"fidelity": {"n_per_bay": 3}}, ("fidelity.n_per_bay", "even")),
        ({"action": {"mode": "delta"}}, ("action.mode", "'absolute'", "'residual'")),
        ({"randomization": {"friction": [0.8, 0.2]}}, ("randomization.friction", "low <= high")),
        ({"scene": {"base_height": -1.0}}, ("scene.base_height", "> 0")),
        ({"control_frequency": 0}, ("control_frequency", "> 0")),
    ],
)
def test_invalid_values_name_field_and_allowed_values(overrides, names):
    with pytest.raises(ConfigError) as err:
        load_config(**overrides)
    for n in names:
        assert n in str(err.value)


def test_overrides_merge_into_sections():
    cfg = load_config(reward={"energy_weight": 0.25}, randomization={"friction": [0.6, 0.6]}, fidelity="balanced")
    assert cfg.reward.energy_weight == 0.25 and cfg.reward.thrust_weight == 1.0
    assert cfg.randomization.friction == (0.6, 0.6)
    assert cfg.fidelity == FIDELITY_PRESETS["balanced"]


def test_fidelity_mapping_over_a_preset_is_custom():
    f = load_config(fidelity={"preset": "balanced", "h_max": 0.004}).fidelity
    assert f.name == "custom" and f.h_max == 0.004 and f.n_per_bay == FIDELITY_PRESETS["balanced"].n_per_bay
    assert load_config(fidelity={"preset": "accurate"}).fidelity == FIDELITY_PRESETS["accurate"]


def test_yaml_configs_load():
    tethered = load_config(CONFIGS / "fin_crawl.yaml")
    assert tethered.rail is None and tethered.gait.frequency_hz == 1.0
    rail = load_config(CONFIGS / "fin_crawl_rail.yaml")
    assert rail.rail is not None and rail.rail.carriage_mass == 1.0


@pytest.mark.parametrize("name", list(FIDELITY_PRESETS))
def test_fidelity_yaml_files_spell_out_the_presets(name):
    """configs/env/fidelity_NAME.yaml writes the preset out in full; it must equal the Python preset."""
    path = CONFIGS / f"fidelity_{name}.yaml"
    data = read_yaml(path)
    assert set(data["fidelity"]) == {f.name for f in dataclasses.fields(Fidelity)} | {"preset"}
    assert load_config(path).fidelity == FIDELITY_PRESETS[name]


@pytest.mark.parametrize("name", list(SCENE_PRESETS))
def test_scene_yaml_files_spell_out_the_scenes(name):
    """configs/scenes/NAME.yaml writes the scene out in full (with the provenance of its values);
    it must equal the Python scene, and the paper-rig scene is the default."""
    path = SCENES / f"{name}.yaml"
    data = read_yaml(path)
    assert set(data["scene"]) == {f.name for f in dataclasses.fields(SceneConfig)} | {"preset"}
    assert load_config(path).scene == SCENE_PRESETS[name]
    assert load_config(scene=name).scene == SCENE_PRESETS[name]
    assert EnvConfig().scene == SCENE_PRESETS["paper-rig"]


def test_scene_overrides_are_named_custom():
    scene = load_config(scene={"preset": "light-touch", "base_height": 0.04}).scene
    assert scene.name == "custom" and scene.base_height == 0.04 and scene.thickness == SCENE_PRESETS["light-touch"].thickness
    with pytest.raises(ConfigError, match=r"scene = 'heavy-touch' is invalid; allowed values: 'paper-rig', 'light-touch'"):
        load_config(scene="heavy-touch")
    with pytest.raises(ConfigError, match="scene.rest_buckles"):
        load_config(scene={"rest_buckles": [1, 1, 1]})


def test_unknown_key_in_yaml_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("gait:\n  amplitude: 30\n")
    with pytest.raises(ConfigError, match="gait.amplitude.*amplitude_deg"):
        load_config(p)


def test_yaml_syntax_error_names_file_line_and_column(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("gait:\n  amplitude_deg: 30\n frequency_hz: 1\n")  # line 3 is indented by one space
    with pytest.raises(ConfigError, match=r"broken\.yaml' is not valid YAML: line 3, column 2"):
        load_config(p)


def test_registered_ids_have_max_episode_steps():
    ids = [env_id for env_id, _, _ in fufgym.ENV_SPECS]
    assert ids == ["fufgym/FinCrawl-v0", "fufgym/FinCrawlRail-v0", "fufgym/FinTerrain-v0", "fufgym/FinSwim-v0", "fufgym/FinAmphibious-v0"]
    for env_id in ids:
        assert gym.registry[env_id].max_episode_steps == 50


def test_make_passes_overrides():
    env = gym.make("fufgym/FinCrawl-v0", fidelity="balanced", reward={"energy_weight": 0.5})
    cfg = env.unwrapped.config
    assert cfg.fidelity.name == "balanced" and cfg.reward.energy_weight == 0.5
    with pytest.raises(ConfigError, match="allowed keys"):
        gym.make("fufgym/FinCrawl-v0", not_a_key=1)
    env.close()


def test_import_fufgym_does_not_import_gymnasium():
    import subprocess
    import sys

    code = "import sys, fufgym; assert 'gymnasium' not in sys.modules; import gymnasium; print(sorted(k for k in gymnasium.registry if k.startswith('fufgym/')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=Path(__file__).resolve().parents[2])
    assert out.returncode == 0, out.stderr
    assert "['fufgym/FinAmphibious-v0', 'fufgym/FinCrawl-v0', 'fufgym/FinCrawlRail-v0', 'fufgym/FinSwim-v0', 'fufgym/FinTerrain-v0']" in out.stdout


def test_radial_mesh_must_resolve_the_ray_chuck():
    """The chuck (0.06 m of the 0.1 m width) is tied node by node at a node line the mesh puts at
    its end; one radial division has no such line: the env refuses it and names the field."""
    with pytest.raises(ConfigError, match=r"n_radial = 1 .*allowed values: an integer >= 2"):
        gym.make("fufgym/FinCrawl-v0", fidelity={"n_radial": 1, "chuck_cells": None})


def test_chuck_cells_must_leave_a_cell_outside_the_chuck():
    # The fast preset puts 2 radial cells in the chuck; 2 radial cells in all leave none outside.
    with pytest.raises(ConfigError, match=r"chuck_cells.*n_radial - 1 = 1"):
        gym.make("fufgym/FinCrawl-v0", fidelity={"n_radial": 2})


def test_newton_modes_match_the_integrator():
    from fufgym.envs import config
    from physics.integrators import generalized_alpha

    assert config.NEWTON_MODES == generalized_alpha.NEWTON_MODES
