"""Shared plumbing of the dynamics benchmarks (bench_scene, bench_ties, bench_fin, bench_env,
bench_contact, bench_fidelity): one-core re-execution, the machine line, interleaved timing,
plain-text tables and their rows as JSON (`--json`).

Timing on a shared machine: the variants of one comparison run interleaved (A, B, C, A, B, C,
...) from the same start, and each keeps its minimum over the rounds, so a burst of foreign load
hits every variant alike and the ratios stay meaningful.
"""

from __future__ import annotations

import json
import math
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


# Every table() of this process in order, for --json: {"table", "columns", "rows", "stage",
# "load"}; stage_line() stamps the tables made since the previous stamp with its stage and load.
_TABLES: list[dict] = []


def _load_average() -> float | None:
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def stage_line(name: str) -> str:
    """'[name] HH:MM:SS, load average L': printed after each stage's tables (read as the stage
    ends, the 1-minute load average covers the stage), so its figures can be read against the load
    they were measured under. The tables made since the previous stage_line belong to this stage."""
    load = _load_average()
    for t in _TABLES:
        if t["stage"] is None:
            t["stage"], t["load"] = name, load
    return f"[{name}] {time.strftime('%H:%M:%S')}, load average (last minute) {'unknown' if load is None else f'{load:.2f}'}"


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


def fastest_call(fn, calls: int, rounds: int = 5) -> float:
    """Seconds per call of fn(): the fastest of `rounds` rounds of `calls` calls each."""
    best = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def timed(fn):
    """(wall seconds, fn())."""
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def table(head: list[str], rows: list[list], align: str | None = None, title: str | None = None) -> list[str]:
    """Fixed-width text table (its lines, the title first if given); `align` a string of 'l'/'r'
    per column (default: first left). The table is also kept for json_rows()."""
    cells = [[str(c) for c in r] for r in rows]
    _TABLES.append({"table": title, "columns": list(head), "rows": cells, "stage": None, "load": None})
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(head)]
    align = align or "l" + "r" * (len(head) - 1)

    def fmt(row):
        return "  ".join(c.ljust(w) if a == "l" else c.rjust(w) for c, w, a in zip(row, widths, align)).rstrip()

    return ([title] if title else []) + [fmt(head), "  ".join("-" * w for w in widths)] + [fmt(r) for r in cells]


def cell_value(text: str):
    """A table cell as JSON: an int or a finite float where the cell is one number, None where it
    is empty or not a number ("nan"), else the text."""
    text = text.strip()
    if not text:
        return None
    for kind in (int, float):
        try:
            value = kind(text)
        except ValueError:
            continue
        return value if kind is int or math.isfinite(value) else None
    return text


def json_rows(benchmark: str) -> list[dict]:
    """One dict per row of every table made in this process: the keys benchmark, table (its
    title), stage, cpu, load (the 1-minute load average as the stage ended) and one per column."""
    from fufgym.machine import cpu_model

    cpu = cpu_model()
    out = []
    for t in _TABLES:
        for row in t["rows"]:
            entry = {"benchmark": benchmark, "table": t["table"], "stage": t["stage"], "cpu": cpu, "load": t["load"]}
            entry.update((column, cell_value(c)) for column, c in zip(t["columns"], row))
            out.append(entry)
    return out


def publish(lines: list[str], markdown: str | None = None, json_out: bool = False, benchmark: str = "") -> int:
    """Print the benchmark's tables (with json_out: the rows of every table as a JSON list on
    stdout, the text on stderr) and, if `markdown` names a file, write the text there as one code
    block (what docs/performance.md quotes). Returns the exit code 0."""
    text = "\n".join(lines)
    if json_out:
        print(text, file=sys.stderr)
        print(json.dumps(json_rows(benchmark), indent=1, allow_nan=False))
    else:
        print(text)
    if markdown:
        Path(markdown).write_text("```\n" + text + "\n```\n")
    return 0
