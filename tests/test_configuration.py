"""The configuration system (fufgym/configuration.py) across its three families (env, agent,
experiment configs): one loader, one error format, and the rig's FinSpec built with every field
given (no physics.fin.FinSpec default reaches an env or an experiment)."""

from __future__ import annotations

import ast
import dataclasses
import pickle
from pathlib import Path

import pytest

from fufgym.configuration import ConfigError, leaves
from fufgym.envs.config import FIDELITY_PRESETS, SCENE_PRESETS, EnvConfig, Fidelity, SceneConfig, load_config
from fufgym.experiments import contact
from fufgym.experiments.contact import CrawlConfig, load_config as load_experiment

REPO = Path(__file__).resolve().parents[1]
EXPERIMENT_CONFIGS = sorted(p.stem for p in (REPO / "configs" / "experiments").glob("*.yaml"))


# ---- one error format ---------------------------------------------------------------------------
def test_experiment_config_errors_name_the_file_the_key_and_the_allowed_keys(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("contact:\n  normal_stifness: 1.0e+7\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: unknown key contact\.normal_stifness; allowed keys of contact: normal_stiffness, .*did you mean normal_stiffness\?"):
        load_experiment(bad)
    bad.write_text("dynamics:\n  newton: quasi\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: dynamics\.newton = 'quasi' is invalid; allowed values: 'full', 'modified', 'per-step'"):
        load_experiment(bad)
    bad.write_text("fin:\n  frequency: -0.5\n")
    with pytest.raises(ConfigError, match=r"fin\.frequency = -0\.5 is invalid; allowed values: a finite number > 0"):
        load_experiment(bad)
    bad.write_text("scene: heavy-touch\n")
    with pytest.raises(ConfigError, match=r"scene = 'heavy-touch' is invalid; allowed values: 'paper-rig', 'light-touch' or a mapping of scene values"):
        load_experiment(bad)
    bad.write_text("periods: 3\nbase_heights: [0.04, -0.01]\n")
    with pytest.raises(ConfigError, match=r"base_heights = \[0\.04, -0\.01\] is invalid; allowed values: a list of finite numbers > 0"):
        load_experiment(bad)


def test_a_rig_key_in_the_fin_section_points_to_the_scene(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("fin:\n  design_amplitude: 25.0\n")
    with pytest.raises(ConfigError, match=r"fin\.design_amplitude belongs to the rig: set it in the scene section \(scene: \{preset: NAME, design_amplitude_deg: \.\.\.\}\)"):
        load_experiment(bad)


def test_experiment_yaml_syntax_error_names_line_and_column(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("fin:\n  amplitude: 30\n frequency: 0.1\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml' is not valid YAML: line 3, column 2"):
        load_experiment(bad)


def test_the_three_families_share_the_message_format():
    from agents.config import AgentConfigError, load_agent_config

    messages = []
    for load, data in ((load_config, {"reward": {"energy_wieght": 1}}), (load_agent_config, {"ppo": {"n_stpes": 1}})):
        with pytest.raises(ConfigError) as err:
            load(data) if load is load_agent_config else load(**data)
        messages.append(str(err.value))
    assert messages[0].startswith("unknown key reward.energy_wieght; allowed keys of reward: ")
    assert messages[1].startswith("unknown key ppo.n_stpes; allowed keys of ppo: ")
    assert issubclass(AgentConfigError, ConfigError)


def test_direct_construction_and_replace_are_validated():
    with pytest.raises(ConfigError, match=r"fidelity\.n_per_bay = 3 is invalid; allowed values: an even integer >= 2"):
        Fidelity(n_per_bay=3)
    with pytest.raises(ConfigError, match=r"scene\.chuck_length = 0\.2 is invalid; allowed values: a length below width = 0\.1"):
        dataclasses.replace(SceneConfig(), chuck_length=0.2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        SceneConfig().width = 0.2
    with pytest.raises(TypeError, match="positional"):
        contact.DynamicsSettings(0.8, 1e-3, 1e-6, 1e-6, 1e-8, "full", "extra")


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"control_frequency": True}, r"control_frequency = True is invalid; allowed values: a finite number > 0"),  # a bool is not a number
        ({"control_frequency": float("nan")}, r"control_frequency = nan is invalid"),
        ({"gait": {"amplitude_deg": "thirty"}}, r"gait\.amplitude_deg = 'thirty' is invalid; allowed values: a finite number >= 0 and <= 90"),
        ({"randomization": {"base_height": [0.05]}}, r"randomization\.base_height = \[0\.05\] is invalid; allowed values: null or a pair \[low, high\]"),
        ({"scene": {"rest_buckles": [1, True, 1, -1]}}, r"scene\.rest_buckles = \[1, True, 1, -1\] is invalid"),
        ({"rail": 5}, r"rail = 5 is invalid; allowed values: null or a mapping of rail keys"),
        ({"fidelity": {"preset": "ultra"}}, r"fidelity\.preset = 'ultra' is invalid; allowed values: 'fast', 'balanced', 'accurate'"),
    ],
)
def test_invalid_values_are_named_with_their_allowed_values(overrides, message):
    with pytest.raises(ConfigError, match=message):
        load_config(**overrides)


def test_numbers_written_without_a_dot_are_numbers():
    # YAML 1.1 reads 1e-3 (no dot) as a string; a number field takes it as the number.
    assert load_config(fidelity={"rtol": "1e-3"}).fidelity.rtol == 1e-3
    assert load_config(fidelity={"max_iterations": 20.0}).fidelity.max_iterations == 20


def test_a_section_mapping_applies_over_the_base_section():
    base = load_config(fidelity="balanced")
    f = load_config(base, fidelity={"h_max": 0.004}).fidelity
    assert f.name == "custom" and f.h_max == 0.004 and f.n_per_bay == FIDELITY_PRESETS["balanced"].n_per_bay
    assert load_config(base, fidelity={"h_max": 0.005}).fidelity == FIDELITY_PRESETS["balanced"]  # no change: still the preset
    rail = load_config(rail={"carriage_mass": 2.0})
    assert rail.rail.carriage_mass == 2.0 and load_config(rail, rail=None).rail is None


def test_round_trip_through_plain_data_and_pickle():
    cfg = load_config(scene="light-touch", fidelity={"preset": "accurate", "rtol": 1e-7}, rail={}, randomization={"base_height": [0.04, 0.05]})
    assert load_config(cfg.to_dict()) == cfg
    assert pickle.loads(pickle.dumps(cfg)) == cfg  # configs travel to worker processes


def test_every_config_field_has_a_help_sentence():
    from agents.config import AgentConfig

    for root in (EnvConfig, CrawlConfig, AgentConfig):
        for leaf in leaves(root):
            assert leaf.help[:1].isupper() and leaf.help.endswith("."), (root.__name__, leaf.name, leaf.help)
            assert leaf.help.count("(") == leaf.help.count(")"), (leaf.name, leaf.help)


# ---- the rig's FinSpec --------------------------------------------------------------------------
LAW_CONSTANTS = ("youngs_modulus", "poisson_ratio", "mooney_c1", "mooney_c2")  # read only by FinSpec.material_law for other laws


def _poisoned(value):
    """A valid FinSpec default that differs from `value`."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value * 1.37 + 0.011
    if value is None:
        return 40.0  # sector_angle given instead of derived
    if value == "neo-hookean":
        return "svk"
    if isinstance(value, str):
        return "gauss3" if value != "gauss3" else "gauss6"
    if value == ():
        return (-1, 1, -1, 1)
    if isinstance(value, tuple):
        return (("M", 0.5),)
    raise AssertionError(f"no poisoned value for {value!r}")


def _fin_built(spec) -> dict:
    """What the fin is made of: every field but the constants of unused material laws, and the
    material law's own parameters."""
    out = {k: v for k, v in dataclasses.asdict(spec).items() if k not in LAW_CONSTANTS}
    out["law"] = (type(spec.material_law()).__name__, sorted(vars(spec.material_law()).items()))
    return out


def _specs():
    """The FinSpecs fufgym builds: the envs (tethered and rail, both scenes, two fidelities), every
    experiment config (full and quick), the static-deformation experiment and a calibration trial."""
    from fufgym.calibration.evaluate import Trial
    from fufgym.envs.simulation import fin_spec

    out = {}
    for scene in SCENE_PRESETS:
        for fidelity in ("fast", "accurate"):
            cfg = load_config(REPO / "configs" / "env" / "fin_crawl.yaml", scene=scene, fidelity=fidelity)
            out[f"env {scene} {fidelity}"] = fin_spec(cfg, 0.04, 4e5)
    rail = load_config(REPO / "configs" / "env" / "fin_crawl_rail.yaml")
    out["rail"] = fin_spec(rail, rail.scene.base_height, rail.scene.shear_modulus)
    for name in EXPERIMENT_CONFIGS:
        config = load_experiment(name)
        out[name] = contact.fin_spec_of(config)
        out[f"{name} quick"] = contact.fin_spec_of(contact.quick_config(config))
    out["static-deformation"] = contact.fin_spec_of(load_experiment("crawl"))  # as fufgym/experiments/dynamics.py builds it
    out["trial"] = contact.fin_spec_of(Trial.of({"base_height": 0.04}, friction=0.5).crawl_config())
    return out


def test_no_finspec_default_reaches_an_env_or_an_experiment(monkeypatch):
    """Every FinSpec default is replaced by another valid value; the fins fufgym builds must not
    change (the rig, the gait and the mesh come from fufgym's configs only)."""
    from physics.fin import FinSpec

    reference = {k: _fin_built(s) for k, s in _specs().items()}
    defaults = FinSpec.__init__.__defaults__
    assert len(defaults) == len(dataclasses.fields(FinSpec))  # every field has a default: all are poisoned
    poisoned = tuple(_poisoned(v) for v in defaults)
    assert all(p != v for p, v in zip(poisoned, defaults))
    monkeypatch.setattr(FinSpec.__init__, "__defaults__", poisoned)
    names = [f.name for f in dataclasses.fields(FinSpec)]
    assert FinSpec(n_rays=5, rest_buckles=()).width == poisoned[names.index("width")]  # the poison is in effect
    after = {k: _fin_built(s) for k, s in _specs().items()}
    for name in reference:
        assert after[name] == reference[name], name


def test_a_finspec_field_the_rig_does_not_know_is_an_error(monkeypatch):
    from fufgym.envs import simulation
    from physics.fin import FinSpec

    @dataclasses.dataclass(frozen=True)
    class LongerSpec(FinSpec):
        ray_stiffness: float = 1.0

    monkeypatch.setattr(simulation, "FinSpec", LongerSpec)
    with pytest.raises(TypeError, match="ray_stiffness have no value from the rig"):
        contact.fin_spec_of(load_experiment("crawl"))


def test_scene_values_reach_the_fin():
    from fufgym.envs.simulation import fin_spec

    scene = {"preset": "paper-rig", "thickness": 0.003, "design_amplitude_deg": 25.0, "density": 1100.0}
    env = load_config(scene=scene)
    spec = fin_spec(env, env.scene.base_height, env.scene.shear_modulus)
    assert (spec.thickness, spec.design_amplitude, spec.density) == (0.003, 25.0, 1100.0)
    crawl = load_experiment("crawl", {"scene": scene})
    spec = contact.fin_spec_of(crawl)
    assert (spec.thickness, spec.design_amplitude, spec.density) == (0.003, 25.0, 1100.0)
    assert crawl.scene.name == "custom"


def test_experiment_overrides_apply_over_the_file():
    config = load_experiment("crawl", {"fin": {"n_per_bay": 8}, "dynamics": {"rtol": 1e-4}, "contact": {"mu_s": 0.3}})
    base = load_experiment("crawl")
    assert config.fin == dataclasses.replace(base.fin, n_per_bay=8)
    assert config.dynamics.rtol == 1e-4 and config.dynamics.step == base.dynamics.step
    assert contact.friction_of(config) == (0.3, 0.3 * base.scene.kinetic_friction_ratio)


# ---- imports ------------------------------------------------------------------------------------
def _imports(path: Path, package: str) -> set[str]:
    """Modules of `package` a file imports anywhere (module level or inside functions)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == package:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == package)
    return found


def test_the_agents_modules_import_each_other_without_a_cycle():
    modules = {f"agents.{p.stem}": _imports(p, "agents") for p in (REPO / "agents").glob("*.py") if p.stem != "__init__"}
    assert modules["agents.config"] == set()  # the configs import no other agents module

    def visit(name, stack):
        assert name not in stack, " -> ".join(stack + [name])
        for dep in modules.get(name, ()):
            visit(dep, stack + [name])

    for name in modules:
        visit(name, [])
