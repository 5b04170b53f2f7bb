"""Where independent tasks run: in this process, in local worker processes, or as Ray tasks.

Evaluation episodes, CMA-ES populations and training runs are lists of independent, seeded
tasks: a task's result depends on its arguments only, never on which worker ran it or when. So a
sweep gives the same results whichever backend runs it (tests/agents/test_benchmark.py checks a
small benchmark, serial against a local 2-worker Ray):

    from agents.parallel import make_backend
    with make_backend(n_workers=2) as backend:            # local processes
        results = backend.map(fn, items, desc="evaluate", unit="episode")
    with make_backend(ray=True, ray_address=None) as backend:   # a local Ray instance
        ...
    with make_backend(ray=True, ray_address="HOST:6379") as backend:  # an existing cluster
        ...

`fn` must be a module-level function (it is pickled to the workers). Progress goes to stderr
(fufgym.progress: a bar on a terminal, periodic lines in a log). Workers run one BLAS and one
numba thread each; a task that starts processes of its own (a training run's SubprocVecEnv
workers) asks for as many CPUs (`cpus_per_task`), which Ray honours in its scheduling and the
local backend in its number of concurrent tasks.

Ray is an optional extra (`pip install -e ".[ray]"`); asking for it without it installed is an
error that says so. On a cluster, every node needs this package installed (the same version),
or a Ray runtime_env that ships it.
"""

from __future__ import annotations

import os
import sys
from typing import Callable, Iterable

from fufgym.envs.vector import THREAD_VARS


class RayUnavailable(RuntimeError):
    """Ray was asked for but is not installed."""


def _init_worker() -> None:
    for var, value in THREAD_VARS.items():
        os.environ.setdefault(var, value)
    import numba

    if numba.get_num_threads() > 1:
        numba.set_num_threads(1)
    try:
        import torch
    except ImportError:  # the envs run without the rl extra
        return
    torch.set_num_threads(1)


def _call(fn: Callable, item):
    """Run one task in a worker with one thread per library."""
    _init_worker()
    return fn(item)


class LocalBackend:
    """Tasks in this process (n_workers 1) or in a pool of local worker processes."""

    name = "local"

    def __init__(self, n_workers: int = 1):
        if not (isinstance(n_workers, int) and not isinstance(n_workers, bool) and n_workers >= 1):
            raise ValueError(f"n_workers must be an integer >= 1, got {n_workers!r}")
        self.n_workers = n_workers

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        pass

    def describe(self) -> str:
        return "this process" if self.n_workers == 1 else f"{self.n_workers} local worker processes"

    def map(self, fn: Callable, items: Iterable, desc: str = "tasks", unit: str = "task", progress: bool = True, cpus_per_task: int = 1, on_result: Callable | None = None, status: Callable | None = None) -> list:
        """fn(item) for every item, in order. `on_result(index, result)` is called as each task
        finishes (e.g. to cache it); `status()`, a short text shown after the progress count,
        every progress interval (e.g. the steps the running trainings have reached)."""
        from fufgym.progress import Progress

        items = list(items)
        bar = Progress(len(items), desc, unit, enabled=progress)
        results: list = [None] * len(items)
        concurrent = max(1, self.n_workers // max(1, cpus_per_task))
        if concurrent <= 1 or len(items) <= 1:
            for k, item in enumerate(items):
                results[k] = fn(item)
                if on_result is not None:
                    on_result(k, results[k])
                bar.update(1)
            bar.close()
            return results
        import multiprocessing as mp
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        from fufgym.envs.vector import one_thread_environment

        method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        with one_thread_environment(), ProcessPoolExecutor(max_workers=min(concurrent, len(items)), mp_context=mp.get_context(method)) as pool:
            futures = {pool.submit(_call, fn, item): k for k, item in enumerate(items)}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=bar.every, return_when=FIRST_COMPLETED)
                for fut in done:
                    k = futures[fut]
                    results[k] = fut.result()
                    if on_result is not None:
                        on_result(k, results[k])
                    bar.update(1)
                if status is not None:
                    bar.set_postfix(status())
                bar.poll()  # a line even while no task finishes
        bar.close()
        return results


class RayBackend:
    """Tasks as Ray tasks: a local Ray instance (address None) or an existing cluster.

    Args:
        address: None starts a local instance with `num_cpus` CPUs (default: this machine's);
            "auto" or "HOST:PORT" connects to a running cluster.
        num_cpus: CPUs of the local instance (ignored for a cluster).
    """

    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None):
        try:
            import ray
        except ImportError:
            raise RayUnavailable('Ray is not installed; it is an optional extra: pip install -e ".[ray]"') from None
        self.ray = ray
        self.address = address
        self._started = False
        if not ray.is_initialized():
            # The workers import this checkout's packages (as the driver does) and run one
            # thread per library: the driver's environment is theirs.
            root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
            env_vars = {**THREAD_VARS, "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)}
            kwargs = dict(include_dashboard=False, log_to_driver=False, runtime_env={"env_vars": env_vars})
            if address is None:
                kwargs["num_cpus"] = num_cpus
                # A local instance sends no usage statistics anywhere unless the user asks for it.
                os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            else:
                kwargs["address"] = address
            ray.init(**kwargs)
            self._started = True

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._started and self.ray.is_initialized():
            self.ray.shutdown()
        self._started = False

    def describe(self) -> str:
        cpus = self.ray.cluster_resources().get("CPU", 0)
        where = "a local Ray instance" if self.address is None else f"the Ray cluster at {self.address}"
        return f"{where} ({cpus:g} CPUs)"

    def map(self, fn: Callable, items: Iterable, desc: str = "tasks", unit: str = "task", progress: bool = True, cpus_per_task: int = 1, on_result: Callable | None = None, status: Callable | None = None) -> list:
        from fufgym.progress import Progress

        ray = self.ray
        items = list(items)
        bar = Progress(len(items), desc, unit, enabled=progress)
        remote = ray.remote(num_cpus=cpus_per_task, max_retries=0)(_call)
        refs = [remote.remote(fn, item) for item in items]
        index = {ref: k for k, ref in enumerate(refs)}
        results: list = [None] * len(items)
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1, timeout=bar.every)
            for ref in done:
                k = index[ref]
                results[k] = ray.get(ref)
                if on_result is not None:
                    on_result(k, results[k])
                bar.update(1)
            if status is not None:
                bar.set_postfix(status())
            bar.poll()
        bar.close()
        return results


def make_backend(n_workers: int | None = None, ray: bool = False, ray_address: str | None = None):
    """LocalBackend(n_workers, default: the CPUs) or, with ray or a ray_address, RayBackend."""
    if ray or ray_address:
        return RayBackend(address=ray_address, num_cpus=n_workers)
    from agents.config import cpu_count

    return LocalBackend(n_workers or cpu_count())


def log(message: str) -> None:
    """A line on stderr (the commands' progress messages)."""
    print(message, file=sys.stderr, flush=True)
