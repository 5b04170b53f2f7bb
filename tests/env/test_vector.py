"""Vector envs: gymnasium AsyncVectorEnv and stable-baselines3 SubprocVecEnv, one thread per worker."""

from __future__ import annotations

import numpy as np
import pytest

from fufgym.envs.vector import make_vec_env


@pytest.mark.slow
def test_sb3_subproc_vec_env_one_thread_per_worker():
    pytest.importorskip("stable_baselines3", exc_type=ImportError)  # the rl extra
    venv = make_vec_env("fufgym/FinCrawl-v0", n_envs=2, kind="sb3", seed=0)
    try:
        obs = venv.reset()
        assert obs.shape == (2, 25)
        obs, rewards, dones, infos = venv.step(np.zeros((2, 11), np.float32))
        assert np.all(np.isfinite(obs)) and rewards.shape == (2,)
        assert infos[0]["friction"] != infos[1]["friction"]  # seeds 0 and 1 draw different mu
        for threads in venv.env_method("runtime_info"):
            assert threads["numba"] == 1 and threads["OPENBLAS_NUM_THREADS"] == "1"
    finally:
        venv.close()


@pytest.mark.slow
def test_gymnasium_async_vector_env():
    venv = make_vec_env("fufgym/FinCrawlRail-v0", n_envs=2, kind="async", warm=False)
    try:
        obs, info = venv.reset(seed=3)
        assert obs.shape == (2, 26)
        obs, rewards, term, trunc, info = venv.step(np.zeros((2, 11), np.float32))
        assert np.all(np.isfinite(obs)) and not term.any() and not trunc.any()
        assert list(venv.call("runtime_info"))[0]["numba"] == 1
    finally:
        venv.close()
