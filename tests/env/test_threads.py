"""An env made in a plain process runs its physics on one BLAS and one numba thread unless the
user set the thread variables (fufgym/envs/threads.py)."""

import json
import os
import subprocess
import sys

PROBE = """
import json, numba, gymnasium as gym, fufgym
from threadpoolctl import threadpool_info
env = gym.make("fufgym/FinCrawl-v0")
blas = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
print(json.dumps({"numba": numba.get_num_threads(), "blas": blas}))
"""


def _probe(**variables):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env.update(variables)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=300, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_env_caps_unset_thread_counts_at_one():
    info = _probe()
    assert info["numba"] == 1
    assert info["blas"] and all(n == 1 for n in info["blas"])


def test_env_keeps_thread_counts_the_user_chose():
    info = _probe(NUMBA_NUM_THREADS="2", OPENBLAS_NUM_THREADS="2")
    assert info["numba"] == 2
    assert info["blas"] and all(n == 2 for n in info["blas"])
