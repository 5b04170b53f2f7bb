"""Shared plumbing of the dynamics benchmarks (bench_scene, bench_ties, bench_fin): one-core
re-execution, the machine line, interleaved timing and plain-text tables.

Timing on a shared machine: the variants of one comparison run interleaved (A, B, C, A, B, C,
...) from the same start, and each keeps its minimum over the rounds, so a burst of foreign load
hits every variant alike and the ratios stay meaningful.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
THREAD_VARS = {"NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def reexec_single_core(script: str, argv: list[str]) -> int | None:
    """Re-run `script` with THREAD_VARS set if they are not (returns its exit code), else None."""
    if all(os.environ.get(k) == v for k, v in THREAD_VARS.items()):
        if str(REPO_ROOT) not in sys.path:
            sys.path.insert(0, str(REPO_ROOT))
        return None
    env = dict(os.environ, **THREAD_VARS)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, str(Path(script).resolve())] + argv, env=env, cwd=os.getcwd()).returncode


def machine_line() -> str:
    import numba
    import numpy
    import scipy

    from fufgym.machine import cpu_model

    cpu = cpu_model()
    load = ""
    try:
        load = f"; load average {Path('/proc/loadavg').read_text().split()[0]} at start"
    except OSError:
        pass
    return (
        f"machine: {cpu}, {os.cpu_count()} logical cores (shared), {platform.system()} {platform.release()}; "
        f"python {platform.python_version()}, numpy {numpy.__version__}, scipy {scipy.__version__}, numba {numba.__version__}; "
        + ", ".join(f"{k}={os.environ.get(k)}" for k in THREAD_VARS)
        + load
    )


def stage_line(name: str) -> str:
    """'[name] HH:MM:SS, load average L': printed with each stage's table (read as the stage ends,
    the 1-minute load average covers the stage), so its figures can be read against the load they
    were measured under."""
    try:
        load = f"{os.getloadavg()[0]:.2f}"
    except (AttributeError, OSError):
        load = "unknown"
    return f"[{name}] {time.strftime('%H:%M:%S')}, load average (last minute) {load}"


def interleaved_min(variants: dict, rounds: int) -> dict:
    """{name: min over `rounds` of fn()} for {name: fn}, where fn() returns seconds (or a tuple whose
    first item is seconds: then the whole tuple of the fastest round is kept)."""
    best: dict = {}
    for _ in range(rounds):
        for name, fn in variants.items():
            out = fn()
            sec = out[0] if isinstance(out, tuple) else out
            if name not in best or sec < (best[name][0] if isinstance(best[name], tuple) else best[name]):
                best[name] = out
    return best


def timed(fn):
    """(wall seconds, fn())."""
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def table(head: list[str], rows: list[list], align: str | None = None) -> list[str]:
    """Fixed-width text table; `align` a string of 'l'/'r' per column (default: first left)."""
    cells = [[str(c) for c in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(head)]
    align = align or "l" + "r" * (len(head) - 1)

    def fmt(row):
        return "  ".join(c.ljust(w) if a == "l" else c.rjust(w) for c, w, a in zip(row, widths, align)).rstrip()

    return [fmt(head), "  ".join("-" * w for w in widths)] + [fmt(r) for r in cells]


def publish(lines: list[str], markdown: str | None = None) -> int:
    """Print the benchmark's tables and, if `markdown` names a file, write them there as one code
    block (what docs/performance.md quotes). Returns the exit code 0."""
    text = "\n".join(lines)
    print(text)
    if markdown:
        Path(markdown).write_text("```\n" + text + "\n```\n")
    return 0
