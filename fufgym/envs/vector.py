"""Vector envs of the fin with one thread per worker and numba compiled once.

The physics' numba kernels are compiled with cache=True: the first process to run them writes the
cache, later processes load it (about a second instead of about a minute). `warm_up()` runs one
short episode step in this process so that the cache exists before workers start; the workers
then only load it. Each worker process runs with NUMBA_NUM_THREADS=1 and OPENBLAS_NUM_THREADS=1
(one core per environment): the variables are set in os.environ while the workers are spawned
(start method "forkserver" or "spawn": fresh interpreters that read them at import), and the
env factory also caps numba's threads in the worker.

    from fufgym.envs.vector import make_vec_env
    venv = make_vec_env("fufgym/FinCrawl-v0", n_envs=2, kind="sb3", fidelity="fast")
"""

from __future__ import annotations

import contextlib
import os

THREAD_VARS = {"NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def warm_up(env_id: str = "fufgym/FinCrawl-v0", **overrides) -> None:
    """Compile (or load) every numba kernel an env step uses, in this process."""
    import gymnasium as gym

    import fufgym  # noqa: F401  (registration)

    env = gym.make(env_id, **overrides)
    env.reset(seed=0)
    env.step(env.action_space.sample() * 0.0)
    env.close()


@contextlib.contextmanager
def one_thread_environment():
    """Set THREAD_VARS in os.environ for the duration (children started inside inherit them)."""
    saved = {k: os.environ.get(k) for k in THREAD_VARS}
    os.environ.update(THREAD_VARS)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class EnvFactory:
    """A picklable env constructor for worker processes (caps numba at one thread there)."""

    def __init__(self, env_id: str, wrappers=(), **kwargs):
        self.env_id, self.wrappers, self.kwargs = env_id, tuple(wrappers), kwargs

    def __call__(self):
        for k, v in THREAD_VARS.items():
            os.environ.setdefault(k, v)
        import gymnasium as gym
        import numba

        import fufgym  # noqa: F401  (registration)

        if numba.get_num_threads() > 1:
            numba.set_num_threads(1)
        env = gym.make(self.env_id, **self.kwargs)
        for wrap in self.wrappers:
            env = wrap(env)
        return env


def make_vec_env(env_id: str = "fufgym/FinCrawl-v0", n_envs: int = 2, kind: str = "sb3", seed: int | None = 0, start_method: str | None = None, warm: bool = True, wrappers=(), **kwargs):
    """n_envs copies of env_id in worker processes.

    Args:
        kind: "sb3" (stable_baselines3 SubprocVecEnv), "async" (gymnasium AsyncVectorEnv) or
            "sync" (gymnasium SyncVectorEnv, in this process).
        seed: "sb3": venv.seed(seed) (worker k gets seed + k; None: unseeded); gymnasium
            vector envs take their seed at reset(seed=...).
        start_method: multiprocessing start method (default "forkserver" where available).
        warm: run warm_up() first so the workers load the numba cache instead of compiling.
        wrappers: callables env -> env applied in each worker (after gym.make).
        **kwargs: gym.make overrides (fidelity=..., reward={...}, ...).
    """
    import multiprocessing as mp

    if kind not in ("sb3", "async", "sync"):
        raise ValueError(f"kind must be 'sb3', 'async' or 'sync', got {kind!r}")
    if warm:
        warm_up(env_id, **kwargs)
    fns = [EnvFactory(env_id, wrappers, **kwargs) for _ in range(n_envs)]
    method = start_method or ("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    if kind == "sync":
        import gymnasium as gym

        return gym.vector.SyncVectorEnv(fns)
    with one_thread_environment():
        if kind == "sb3":
            from stable_baselines3.common.vec_env import SubprocVecEnv

            venv = SubprocVecEnv(fns, start_method=method)
            if seed is not None:
                venv.seed(seed)
            return venv
        import gymnasium as gym

        return gym.vector.AsyncVectorEnv(fns, context=method)
