"""Smoke training (tiny budget, fast preset), the run folder, save -> load -> evaluate, resume."""

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)

from agents.training import CURVE_COLUMNS, EVAL_COLUMNS, latest_checkpoint, read_run_config, run_env_config, run_model_paths, train

pytestmark = pytest.mark.slow  # minutes on a loaded 2-core machine: not in the fast subset


def _rows(path):
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_smoke_run_writes_the_run_folder(tiny_run):
    result, config = tiny_run
    run = result.run_dir
    assert result.timesteps == 64
    for name in ("config.yaml", "model.zip", "vecnormalize.pkl", "best/model.zip", "best/vecnormalize.pkl", "curve.csv", "eval.csv", "summary.json", "sb3/progress.csv"):
        assert (run / name).is_file(), name
    assert (run / "training_curve.png").stat().st_size > 1000
    curve = _rows(run / "curve.csv")
    assert list(curve[0]) == list(CURVE_COLUMNS) and len(curve) == 2  # one row per rollout of 2 x 16 steps
    evals = _rows(run / "eval.csv")
    assert list(evals[0]) == list(EVAL_COLUMNS)
    # Evaluated before training, at 32 steps and at the end (one mu and its mean each).
    assert [int(r["timesteps"]) for r in evals if r["friction"] == "0.6"] == [0, 32, 64]
    assert all(np.isfinite(float(r["reward"])) for r in evals)
    steps = sorted(int(p.stem.split("_")[1]) for p in (run / "checkpoints").glob("ppo_*_steps.zip"))
    assert steps == [32, 64]
    stored, env_resolved = read_run_config(run)
    assert stored == config  # the resolved config round-trips through config.yaml
    assert env_resolved["action"]["mode"] == "residual" and env_resolved["fidelity"]["name"] == "fast"


def test_save_load_evaluate_round_trip_with_normalisation(tiny_run):
    """The final model and statistics loaded from disk reproduce the last held-out evaluation.

    Reference: eval.csv's last row, written during training by the in-memory model with the
    training VecNormalize statistics in a SubprocVecEnv worker. The physics is deterministic and
    the episode the same (mu = 0.6, nothing else randomised), so the rewards agree to rounding:
    relative tolerance 1e-9 (the CSV stores repr() of the float).
    """
    from agents.baselines import AgentPolicy
    from agents.evaluation import evaluate

    result, config = tiny_run
    model_path, norm_path = run_model_paths(result.run_dir, "final")
    policy = AgentPolicy(model_path, norm_path)
    policy.load()
    stats = policy._norm.obs_rms
    assert stats.count > 64  # statistics of the 64 training steps were saved, not a fresh VecNormalize
    obs = np.ones(stats.mean.shape, dtype=np.float32)
    assert not np.allclose(policy.normalize(obs), obs)
    out = evaluate([policy], friction=[0.6], episodes=1, env_id=config.env_id, env_config=run_env_config(result.run_dir), seed=config.eval.seed, max_episode_steps=config.max_episode_steps, progress=False)
    row = [r for r in _rows(result.run_dir / "eval.csv") if r["friction"] == "0.6"][-1]
    assert int(row["timesteps"]) == 64
    assert out.rows[0]["reward"] == pytest.approx(float(row["reward"]), rel=1e-9, abs=1e-12)
    assert out.rows[0]["thrust"] == pytest.approx(float(row["thrust"]), rel=1e-9, abs=1e-12)
    # Without the statistics the same model acts differently (so the statistics were used).
    raw = AgentPolicy(model_path, None)
    raw.load()
    assert not np.allclose(raw.act(obs), policy.act(obs))


def test_resume_continues_from_the_last_checkpoint(tiny_run, tmp_path):
    result, config = tiny_run
    run = tmp_path / "resumed"
    shutil.copytree(result.run_dir, run)
    before = len(_rows(run / "curve.csv"))
    from agents.config import load_agent_config

    again = train(load_agent_config(config, {"total_timesteps": 96}), run_dir=run, resume=True)
    assert again.timesteps == 96
    assert latest_checkpoint(run)[0].name == "ppo_96_steps.zip"
    curve = _rows(run / "curve.csv")
    assert len(curve) == before + 1 and int(curve[-1]["timesteps"]) == 96
    assert [int(r["timesteps"]) for r in _rows(run / "eval.csv") if r["friction"] == "0.6"] == [0, 32, 64, 96]


def test_a_run_folder_is_never_silently_overwritten(tiny_run):
    result, config = tiny_run
    with pytest.raises(FileExistsError, match="--resume"):
        train(config, run_dir=result.run_dir)


REPO = Path(__file__).resolve().parents[2]


def test_a_killed_run_resumes_from_its_wall_time_checkpoint(tiny_config, tmp_path):
    """SIGKILL mid-training (no handler runs, nothing is saved at the kill): the wall-time
    checkpoints are on disk and the run resumes from the last one. Step checkpoints are off
    (save_freq 0) and the run is far from its end, so only the wall-time interval wrote them."""
    import yaml

    from agents.config import load_agent_config

    tiny_config.update(total_timesteps=1_000_000, checkpoint={"save_freq": 0, "save_seconds": 0.5, "keep": 0}, eval={"friction": [0.6], "eval_freq": 0})
    config_file = tmp_path / "kill.yaml"
    config_file.write_text(yaml.safe_dump(tiny_config))
    run = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-m", "agents.cli", "train", "--config", str(config_file), "--run-dir", str(run)], cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline and proc.poll() is None:
            found = latest_checkpoint(run)
            if found is not None and int(found[0].name.split("_")[1]) >= 64:  # two rollouts of 2 x 16 steps
                break
            time.sleep(0.5)
        assert proc.poll() is None, proc.stderr.read().decode()
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # the trainer and its env workers
        except ProcessLookupError:  # it had already exited (the assertion above says why)
            pass
        proc.wait()
    model, norm = latest_checkpoint(run)
    steps = int(model.name.split("_")[1])
    assert 64 <= steps < 1_000_000 and norm.is_file()
    assert not (run / "model.zip").exists()  # it never finished
    stored, _ = read_run_config(run)
    again = train(load_agent_config(stored, {"total_timesteps": steps + 32}), run_dir=run, resume=True)
    assert again.timesteps == steps + 32
    curve = [int(r["timesteps"]) for r in _rows(run / "curve.csv")]
    assert curve == sorted(set(curve)) and curve[-1] == steps + 32  # no rows left from after the kill
