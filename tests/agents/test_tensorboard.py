"""TensorBoard logs: an extra with a clear error when it is missing, written where asked."""

import builtins

import pytest

pytest.importorskip("stable_baselines3", reason="the agents layer needs the rl extra (pip install -e '.[rl]')", exc_type=ImportError)

from agents.config import load_agent_config
from agents.training import TensorBoardUnavailable, check_tensorboard, make_logger, tensorboard_dir


@pytest.fixture
def without_tensorboard(monkeypatch):
    """torch.utils.tensorboard cannot be imported, as without the tensorboard package."""
    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name.startswith("torch.utils.tensorboard") or name == "tensorboard":
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)


def test_a_missing_tensorboard_is_a_clear_error(without_tensorboard, tmp_path, capsys):
    with pytest.raises(TensorBoardUnavailable, match=r'pip install -e "\.\[tensorboard\]"'):
        check_tensorboard(load_agent_config(None, {"ppo.tensorboard_log": str(tmp_path)}))
    check_tensorboard(load_agent_config())  # no TensorBoard asked for: nothing to check
    from agents.cli import main

    assert main(["train", "--ppo.tensorboard_log", str(tmp_path / "tb"), "--total_timesteps", "8"]) == 2
    err = capsys.readouterr().err
    assert "needs TensorBoard" in err and "Traceback" not in err
    assert not (tmp_path / "tb").exists()  # refused before anything started


def test_events_go_to_the_given_folder(tmp_path):
    pytest.importorskip("tensorboard")
    config = load_agent_config(None, {"ppo.tensorboard_log": str(tmp_path / "tb")})
    run = tmp_path / "runs" / "quick"
    run.mkdir(parents=True)
    logger = make_logger(config, run)
    logger.record("train/value_loss", 0.5)
    logger.dump(step=1)
    logger.close()
    assert tensorboard_dir(config, run) == tmp_path / "tb" / "quick"
    assert len(list((tmp_path / "tb" / "quick").glob("events.out.tfevents.*"))) == 1
    assert (run / "sb3" / "progress.csv").read_text().startswith("train/value_loss")
