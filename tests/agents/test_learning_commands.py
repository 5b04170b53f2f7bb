"""The command lines of optimize, sweep, tune and the Ray options: usage errors before anything
runs, and a tiny tuning study."""

import builtins

import pytest

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)

from agents.cli import main


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sweep", "--vary", "ppo.no_such_key", "1"], "--vary ppo.no_such_key: not an AgentConfig option"),
        (["sweep", "--vary", "ppo.learning_rate", "-1"], "ppo.learning_rate"),
        (["sweep", "--n-workers", "0"], "--n-workers must be >= 1, got 0"),
        (["optimize", "--generations", "0"], "generations = 0 is invalid"),
        (["optimize", "--targets", "nope"], "targets"),
        (["tune", "--trials", "0"], "--trials must be >= 1, got 0"),
        (["benchmark", "--evaluation.episodes", "0"], "evaluation.episodes = 0 is invalid"),
    ],
)
def test_usage_errors(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_cma_es_policies_need_their_results(tmp_path, capsys):
    assert main(["evaluate", "--policy", "cma-es-robust", "--cma-es", str(tmp_path / "none")]) == 2
    assert "fufgym optimize --targets robust" in capsys.readouterr().err


def test_ray_options_without_ray_say_how_to_install_it(monkeypatch, capsys):
    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    assert main(["evaluate", "--policy", "random", "--ray"]) == 2
    assert 'pip install -e ".[ray]"' in capsys.readouterr().err


@pytest.mark.slow  # a tiny training (32 steps): about 20 s on a loaded 2-core machine
def test_train_announces_its_start_up_and_measures_steps_per_second_after_it(tiny_config, tmp_path, monkeypatch, capsys):
    """`fufgym train` says, in order, that it compiles the numba kernels (forced here: the cache
    is warm in a test session), starts its workers and evaluates the initial policy, and its
    result. Its steps/s is the steps over the time from the first training step: by definition,
    steps_per_second x (seconds - warmup_seconds) = the steps trained (relative 1e-9; the
    summary's floats are stored in full)."""
    import json

    import yaml

    from fufgym import compilation

    monkeypatch.setattr(compilation, "plate_kernels_cached", lambda: False)
    tiny_config.update(total_timesteps=32, n_envs=1, max_episode_steps=4, progress_bar=True, eval={"friction": [0.6], "eval_freq": 0}, checkpoint={"save_freq": 0, "save_seconds": 0})
    tiny_config["ppo"].update(n_steps=16, batch_size=16, n_epochs=1)
    config_file = tmp_path / "tiny.yaml"
    config_file.write_text(yaml.safe_dump(tiny_config))
    run = tmp_path / "run"
    assert main(["train", "--config", str(config_file), "--run-dir", str(run)]) == 0
    out, err = capsys.readouterr()
    lines = err.splitlines()

    def first(prefix):
        found = [k for k, line in enumerate(lines) if line.startswith(prefix)]
        assert found, f"no line starts with {prefix!r} in:\n{err}"
        return found[0]

    order = [
        first("train: compiling the physics' numba kernels first"),
        first("train: starting 1 env worker(s) and 1 evaluation worker(s) (fast fidelity)"),
        first("train: evaluating the initial policy on the held-out friction coefficients 0.6 (1 episode(s) each)"),
        first("train: initial held-out reward "),
    ]
    assert order == sorted(order)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["timesteps"] == 32 and 0 < summary["warmup_seconds"] < summary["seconds"]
    assert summary["steps_per_second"] * (summary["seconds"] - summary["warmup_seconds"]) == pytest.approx(32, rel=1e-9)
    assert f"trained 32 steps in {summary['seconds']:.0f} s ({summary['steps_per_second']:.1f} steps/s after {summary['warmup_seconds']:.0f} s of start-up and first evaluation)" in out


@pytest.mark.slow  # two tiny trainings: about 40 s on a loaded 2-core machine
def test_a_tiny_tuning_study(tiny_config, tmp_path):
    pytest.importorskip("optuna")
    import csv

    from agents.config import load_agent_config
    from agents.tuning import tune

    tiny_config["eval"] = {"friction": [0.6], "eval_freq": 16}
    study = tune(load_agent_config(tiny_config), trials=2, out_dir=tmp_path, space={"ppo.learning_rate": ("log", 1e-4, 1e-3), "ppo.n_epochs": ("choice", [1, 2])}, startup_trials=1)
    assert len(study.trials) == 2 and {t.state.name for t in study.trials} <= {"COMPLETE", "PRUNED"}
    with (tmp_path / "trials.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["trial"] for r in rows] == ["0", "1"] and {"ppo.learning_rate", "ppo.n_epochs"} <= set(rows[0])
    assert study.trials[0].state.name == "COMPLETE"  # the first trial is never pruned (nothing to compare with)
    assert (tmp_path / "best.yaml").read_text().count("learning_rate") == 1
    again = tune(load_agent_config(tiny_config), trials=1, out_dir=tmp_path, space={"ppo.learning_rate": ("log", 1e-4, 1e-3), "ppo.n_epochs": ("choice", [1, 2])}, startup_trials=1)
    assert len(again.trials) == 3  # the study in study.db continues
