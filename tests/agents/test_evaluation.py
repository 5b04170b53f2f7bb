"""The evaluation's outputs: table columns, Markdown, CSV and JSON schema, the plot, recordings,
and the `fufgym evaluate` / `fufgym train` command lines."""

import csv
import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)

from agents.cli import main

STEPS = 3  # control steps per episode: the schema does not need long episodes


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    code = main(["evaluate", "--policy", "traveling-wave", "random", "grid-search", "--friction", "0.6", "1.0", "--episodes", "1", "--max-episode-steps", str(STEPS), "--grid-amplitude", "30", "--grid-lag", "90", "--grid-frequency", "1.0", "1.5", "--n-workers", "1", "--out", str(out), "--rrd", "0.6", "--env.fidelity", "fast"])
    return code, out


ROW_KEYS = {"policy", "friction", "episodes", "thrust", "thrust_std", "thrust_ci95", "positive_work", "mean_positive_power", "thrust_per_power", "reward", "reward_std", "reward_ci95", "reward_thrust", "reward_energy", "reward_smoothness", "physics_errors", "gait"}


def test_exit_code_and_files(evaluated):
    code, out = evaluated
    assert code == 0
    for name in ("results.md", "results.csv", "results.json", "grid.csv", "thrust_vs_mu.png"):
        assert (out / name).is_file(), name
    assert (out / "thrust_vs_mu.png").stat().st_size > 1000
    assert (out / "recordings" / "traveling-wave_mu0.6.rrd").stat().st_size > 1000


def test_json_schema(evaluated):
    _, out = evaluated
    data = json.loads((out / "results.json").read_text())
    assert {"env_id", "friction", "episodes", "seed", "grid", "env_config", "columns", "rows", "grid_rows", "seconds"} <= set(data)
    assert data["friction"] == [0.6, 1.0] and data["episodes"] == 1
    assert data["grid"] == {"amplitude_deg": [30.0], "phase_lag_deg": [90.0], "frequency_hz": [1.0, 1.5]}
    assert [(r["policy"], r["friction"]) for r in data["rows"]] == [(p, m) for p in ("traveling-wave", "random", "grid-search") for m in (0.6, 1.0)]
    for row in data["rows"]:
        assert set(row) == ROW_KEYS
        # The terms sum to the reward (reference: the env's reward is the sum of its terms; tolerance 1e-9 relative).
        assert row["reward"] == pytest.approx(row["reward_thrust"] + row["reward_energy"] + row["reward_smoothness"], rel=1e-9, abs=1e-12)
        assert row["positive_work"] >= 0.0
    assert len(data["grid_rows"]) == 4 and all({"amplitude_deg", "phase_lag_deg", "frequency_hz"} <= set(r) for r in data["grid_rows"])


def test_csv_and_markdown_match_the_json(evaluated):
    _, out = evaluated
    data = json.loads((out / "results.json").read_text())
    with (out / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == data["columns"]
    assert [float(r["reward"]) for r in rows] == pytest.approx([r["reward"] for r in data["rows"]], rel=1e-12)
    md = (out / "results.md").read_text().splitlines()
    header = next(line for line in md if line.startswith("| policy"))
    for column in ("mu", "thrust [N]", "positive work [J]", "thrust/power [N/W]", "reward", "r.thrust", "r.energy", "gait"):
        assert f" {column} |" in header
    assert sum(line.startswith("| ") for line in md) == 1 + 6


def test_evaluate_usage_errors(capsys):
    assert main(["evaluate"]) == 2
    assert "--run" in capsys.readouterr().err
    assert main(["evaluate", "--policy", "no-such-gait"]) == 2
    assert main(["evaluate", "--policy", "random", "--env.reward.energy_wieght", "1"]) == 2
    assert "energy_weight" in capsys.readouterr().err  # fufgym's config names the allowed keys


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--policy", "grid-search", "--grid-amplitude", "-10"], "gait.amplitude_deg = -10.0 is invalid"),
        (["--policy", "grid-search", "--grid-lag", "nan"], "grid.phase_lag_deg = (nan,) is invalid"),
        (["--policy", "random", "--n-workers", "0"], "--n-workers must be >= 1, got 0"),
        (["--policy", "random", "--n-workers", "-1"], "--n-workers must be >= 1, got -1"),
    ],
)
def test_evaluate_rejects_bad_grid_values_and_worker_counts(argv, message, capsys, tmp_path):
    assert main(["evaluate", *argv, "--friction", "0.6", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # rejected before any episode ran


def test_train_usage_errors(capsys, tmp_path):
    assert main(["train", "--ppo.n_steps", "0", "--run-dir", str(tmp_path / "r")]) == 2
    assert "ppo.n_steps" in capsys.readouterr().err
    assert main(["train", "--env.fidelity", "fastest", "--run-dir", str(tmp_path / "r")]) == 2
    assert "'balanced'" in capsys.readouterr().err
    assert main(["train", "--bogus", "1"]) == 2
    assert not (tmp_path / "r").exists()  # nothing is started for a bad command line


def test_yaml_syntax_errors_name_the_file_line_and_column(capsys, tmp_path):
    agent = tmp_path / "agent.yaml"
    agent.write_text("total_timesteps: 64\nppo:\n  n_steps: [16\n  batch_size: 16\n")
    env = tmp_path / "env.yaml"
    env.write_text("fidelity: fast\n reward: {}\n")
    calls = [
        (["train", "--config", str(agent), "--run-dir", str(tmp_path / "r")], "agent.yaml' is not valid YAML: line 4, column 13"),
        (["evaluate", "--policy", "random", "--config", str(agent)], "agent.yaml' is not valid YAML: line 4, column 13"),
        (["evaluate", "--policy", "random", "--env-config", str(env)], "env.yaml' is not valid YAML: line 2, column 8"),
    ]
    for argv, message in calls:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_evaluate_shows_progress_lines_in_a_log(capsys, tmp_path):
    """stderr is not a terminal under capsys: plain progress lines, not a silent bar."""
    assert main(["evaluate", "--policy", "traveling-wave", "random", "--friction", "0.6", "--episodes", "1", "--max-episode-steps", "2", "--n-workers", "1", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "evaluate: started, 0/2 episodes (0 %)" in err and "evaluate: finished, 2/2 episodes (100 %)" in err


def test_evaluate_a_run_without_a_model_says_so(capsys, tmp_path):
    """A run folder whose training died before any checkpoint: the missing model is the error,
    not the env config its config.yaml names (relative, and not found from here)."""
    run = tmp_path / "killed"
    run.mkdir()
    (run / "config.yaml").write_text("env_config: no/such/env.yaml\nname: killed\n")
    assert main(["evaluate", "--run", str(run), "--policy", "random"]) == 2
    err = capsys.readouterr().err
    assert "holds no model" in err and "no/such/env.yaml" not in err


def test_the_console_script_reuses_fufgyms_subcommands():
    from agents import cli as agents_cli
    from fufgym import cli as fufgym_cli

    ours = {s.name: s for s in agents_cli.SUBCOMMANDS}
    for sub in fufgym_cli.SUBCOMMANDS:
        assert ours[sub.name].run is sub.run and ours[sub.name].configure is sub.configure
    assert {"train", "evaluate"} <= set(ours)


def test_fufgym_never_imports_agents():
    from pathlib import Path
    import re

    root = Path(__file__).resolve().parents[2] / "fufgym"
    offenders = [str(p) for p in root.rglob("*.py") if re.search(r"^\s*(import agents|from agents)", p.read_text(), re.M)]
    assert not offenders


@pytest.mark.parametrize("command", ["train", "evaluate"])
def test_help(command, capsys):
    assert main([command, "--help"]) == 0
    assert "usage: fufgym " + command in capsys.readouterr().out


def test_rail_rows_report_speed(tmp_path):
    from agents.evaluation import evaluate, format_markdown

    result = evaluate(["traveling-wave"], friction=[0.6], env_id="fufgym/FinCrawlRail-v0", env_config={"rail": {}}, max_episode_steps=2, out_dir=tmp_path, progress=False)
    row = result.rows[0]
    assert {"speed", "speed_std", "speed_per_power", "reward_speed"} <= set(row) and "reward_thrust" not in row
    assert "speed [m/s]" in format_markdown(result.rows, rail=True)
    assert (tmp_path / "speed_vs_mu.png").is_file()


def test_console_script_help_imports_nothing_heavy():
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "import sys, contextlib, io\n"
        "from agents.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['--help']) == 0 and main(['train', '--help']) == 0 and main(['evaluate', '--help']) == 0\n"
        "heavy = sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'torch', 'gymnasium', 'stable_baselines3', 'physics', 'numba', 'yaml'})\n"
        "print(heavy)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[2], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


@pytest.mark.slow  # the water fin's formation and two episodes: seconds on a loaded machine
def test_the_swim_env_evaluates_without_a_ground_friction(tmp_path):
    from agents.evaluation import Job, evaluate, make_policy, run_episode

    # FinSwim-v0 has no ground: its reset takes no friction, and the episode runs (a recording with the water's recorder).
    result = evaluate(["traveling-wave"], friction=[0.6], env_id="fufgym/FinSwim-v0", max_episode_steps=2, out_dir=tmp_path, progress=False)
    assert result.rows[0]["physics_errors"] == 0 and np.isfinite(result.rows[0]["speed"])
    from fufgym.envs import load_config

    out = run_episode(Job(make_policy("traveling-wave"), "fufgym/FinSwim-v0", load_config(None, swim={}, water={}, rail={}), 0.6, 0, 2, rrd=str(tmp_path / "swim.rrd")))
    assert (tmp_path / "swim.rrd").stat().st_size > 0 and out
