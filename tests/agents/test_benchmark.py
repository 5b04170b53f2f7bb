"""The benchmark end to end at a tiny budget, serially and on a local 2-worker Ray: the same
tables (every task is seeded and deterministic), and the cache on a rerun."""

import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)
pytest.importorskip("cma")

from agents.benchmark import agent_config, evaluation_env, run_benchmark, targets, training_env
from agents.config import load_benchmark_config
from agents.parallel import LocalBackend

TINY = {
    "name": "tiny",
    "agent_overrides": {
        "total_timesteps": 32,
        "n_envs": 1,
        "max_episode_steps": 4,
        "progress_bar": False,
        "zero_init_action_mean": False,
        "env": {"fidelity": "fast", "action": {"mode": "residual"}},
        "ppo": {"n_steps": 16, "batch_size": 16, "n_epochs": 1, "policy_kwargs": {"net_arch": [8]}},
        "eval": {"friction": [0.6], "eval_freq": 0},
        "checkpoint": {"save_freq": 0, "save_seconds": 0},
    },
    "seeds": [0, 1],
    "cma_es": {"seeds": [0], "generations": 1, "popsize": 3, "robust_friction": [0.3, 0.9]},
    "evaluation": {"friction": [0.6], "episodes": 2, "env": {"fidelity": "fast"}, "grid": "coarse"},
    "statistics": {"resamples": 200},
}


def _rows(out):
    return json.loads((out / "tiny" / "results.json").read_text())["rows"]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    config = load_benchmark_config(dict(TINY, out=str(out)))
    return config, out, run_benchmark(config, backend=LocalBackend(1))


@pytest.mark.slow  # the tiny benchmarks: about a minute each on a loaded 2-core machine
def test_every_policy_has_a_row_and_the_report_its_tables(serial):
    config, out, tables = serial
    rows = _rows(out)
    assert [r["policy"] for r in rows] == ["traveling-wave", "random", "grid-search", "cma-es-robust", "cma-es-oracle", "ppo"]
    runs = {r["policy"]: r["runs"] for r in rows}
    assert runs == {"traveling-wave": 1, "random": 1, "grid-search": 1, "cma-es-robust": 1, "cma-es-oracle": 1, "ppo": 2}
    for r in rows:
        assert r["episodes"] == 2 * r["runs"]
        assert r["reward_ci_low"] <= r["reward_iqm"] <= r["reward_ci_high"]
    report = (out / "tiny" / "results.md").read_text()
    for heading in ("## Reward per friction coefficient", "## Targets", "## CMA-ES optimisations", "## PPO runs"):
        assert heading in report
    for name in ("results.csv", "reward_vs_mu.png", "learning_curves.png", "cma-es/summary.md", "ppo/seed_1/model.zip", "evaluation/episodes.jsonl"):
        assert (out / "tiny" / name).is_file(), name
    assert len(tables["learning"]) == 2 and tables["targets"][0]["friction"] == 0.6


@pytest.mark.slow  # the tiny benchmarks: about a minute each on a loaded 2-core machine
def test_a_rerun_reads_every_stage_from_the_cache(serial):
    config, out, _ = serial
    before = (out / "tiny" / "evaluation" / "episodes.jsonl").read_text()
    rows = _rows(out)

    class NoTasks(LocalBackend):
        def map(self, fn, items, **kwargs):
            items = list(items)
            assert not items, f"{len(items)} task(s) ran again"
            return []

    run_benchmark(config, backend=NoTasks(1))
    assert (out / "tiny" / "evaluation" / "episodes.jsonl").read_text() == before
    assert _rows(out) == rows  # the tables rewritten from the cached episodes


@pytest.mark.slow  # the tiny benchmarks: about a minute each on a loaded 2-core machine
def test_ray_gives_the_same_tables(serial, tmp_path):
    """Reference: the serial run above. The same benchmark as Ray tasks on a local 2-CPU instance
    (training runs, CMA-ES candidates and evaluation episodes all scheduled by Ray) gives every
    number of every row exactly (the tasks are deterministic)."""
    pytest.importorskip("ray")
    from agents.parallel import RayBackend

    config = load_benchmark_config(dict(TINY, out=str(tmp_path)))
    with RayBackend(num_cpus=2) as backend:
        run_benchmark(config, backend=backend)
    _, out, _ = serial
    assert _rows(tmp_path) == _rows(out)


@pytest.mark.slow  # one tiny CMA-ES and one 32-step PPO run: about 30 s on a loaded 2-core machine
def test_ppo_around_the_cma_es_gait_trains_on_that_gait(tmp_path):
    """ppo-cma-es: its runs train with action.residual_center = the robust CMA-ES gait (the
    absolute action's commands, agents.baselines.absolute_gait), are evaluated in that action
    space, and get their own rows, targets and learning diagnostics."""
    import yaml

    from agents.baselines import absolute_gait

    config = load_benchmark_config(dict(TINY, out=str(tmp_path), seeds=[0], cma_es=dict(TINY["cma_es"], robust_friction=[0.6]),
                                        evaluation=dict(TINY["evaluation"], policies=["cma-es-robust", "ppo-cma-es"])))
    tables = run_benchmark(config, backend=LocalBackend(1))
    assert [r["policy"] for r in tables["rows"]] == ["cma-es-robust", "ppo-cma-es"]
    best = json.loads((tmp_path / "tiny" / "cma-es" / "runs" / "robust_seed0.json").read_text())["best"]["action"]
    gait = absolute_gait(best, training_env(config))
    action = yaml.safe_load((tmp_path / "tiny" / "ppo-cma-es" / "seed_0" / "config.yaml").read_text())["env"]["action"]
    assert action["mode"] == "residual" and action["residual_phase_deg"] == 45.0
    assert action["residual_center"]["amplitude_deg"] == pytest.approx(list(gait["amplitude_deg"]), abs=1e-12)
    assert action["residual_center"]["phase_deg"] == pytest.approx(list(gait["phase_deg"]), abs=1e-12)
    assert [(t["policy"], t["friction"]) for t in tables["targets"]] == [("ppo-cma-es", 0.6)]
    assert [r["policy"] for r in tables["learning"]] == ["ppo-cma-es"]


def test_targets_compare_ppo_with_both_cma_es_gaits():
    rows = [
        {"policy": "ppo", "friction": 0.5, "reward_iqm": 9.6, "reward_ci_low": 9.0, "reward_ci_high": 10.0},
        {"policy": "cma-es-robust", "friction": 0.5, "reward_iqm": 8.0, "reward_ci_low": 7.0, "reward_ci_high": 9.5},
        {"policy": "cma-es-oracle", "friction": 0.5, "reward_iqm": 10.0, "reward_ci_low": 9.0, "reward_ci_high": 11.0},
    ]
    (t,) = targets(rows, [0.5])
    assert t["above_robust"] and not t["above_robust_ci"] and t["oracle_target"] and t["met"]
    assert t["share_of_oracle"] == pytest.approx(0.96, rel=1e-12)
    rows[0]["reward_iqm"] = 9.4  # below 95 % of the oracle's 10
    assert not targets(rows, [0.5])[0]["met"]


CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "benchmarks"


@pytest.mark.parametrize("name", ["gait-discovery", "smoke"])
def test_the_shipped_benchmark_configs_resolve(name):
    config = load_benchmark_config(CONFIGS / f"{name}.yaml")
    assert config.name == name
    evaluation_env(config)  # the agent file, the training env and the evaluation env are valid
    defaults = ["traveling-wave", "random", "grid-search", "cma-es-robust", "cma-es-oracle", "ppo"]
    assert list(config.evaluation.policies) == defaults + (["ppo-cma-es"] if name == "gait-discovery" else [])


def test_the_gait_discovery_benchmark_is_the_documented_one():
    """docs/agents.md, "The benchmark": five PPO seeds of the long config, one policy for every mu
    drawn from the training range, the robust CMA-ES gait over points of that range that are not
    evaluated, three optimiser seeds, the accurate preset for the evaluation."""
    config = load_benchmark_config(CONFIGS / "gait-discovery.yaml")
    agent = agent_config(config)
    train_env = training_env(config)
    assert list(config.seeds) == [0, 1, 2, 3, 4] and agent.total_timesteps == 40_000
    assert train_env.action.mode == "residual" and train_env.fidelity.name == "fast"
    low, high = train_env.randomization.friction
    assert (low, high) == (0.1, 1.0)
    assert all(low <= m <= high for m in config.cma_es.robust_friction)
    assert not set(config.cma_es.robust_friction) & set(config.evaluation.friction)
    assert list(config.cma_es.seeds) == [0, 1, 2] and config.cma_es.generations == 30
    assert evaluation_env(config).fidelity.name == "accurate" and config.evaluation.episodes == 5
    assert list(config.evaluation.friction) == [0.1, 0.3, 0.5, 0.7, 1.0]


def test_the_soft_terrain_benchmark_is_the_terrain_one_on_the_default_course():
    """configs/benchmarks/terrain-soft.yaml: the terrain benchmark's budgets and policies, on the
    env's default course kinds (soft sections included) where terrain.yaml has no soft ones."""
    from fufgym.envs.config import TerrainConfig

    soft, plain = (load_benchmark_config(CONFIGS / f"{name}.yaml") for name in ("terrain-soft", "terrain"))
    assert evaluation_env(soft).terrain.kinds == TerrainConfig().kinds and "soft" in TerrainConfig().kinds
    assert training_env(soft).terrain.kinds == TerrainConfig().kinds and "soft" not in evaluation_env(plain).terrain.kinds
    for part in ("seeds", "cma_es", "evaluation", "ppo_cma_es"):
        assert getattr(soft, part) == getattr(plain, part), part
