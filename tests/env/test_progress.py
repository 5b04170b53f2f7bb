"""Progress on stderr when it is not a terminal (a log file): plain lines, never silence; and the
announcement of the first numba compilation."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
from pathlib import Path

from fufgym import compilation
from fufgym.progress import Progress

REPO = Path(__file__).resolve().parents[2]


def test_lines_when_not_a_terminal():
    log = io.StringIO()  # isatty() is False, as for a file or a pipe
    progress = Progress(4, "evaluate", "episode", every=0, stream=log)
    progress.update()
    progress.set_postfix("last: ppo")
    progress.update()
    progress.close()
    lines = log.getvalue().splitlines()
    assert lines[0] == "evaluate: started, 0/4 episodes (0 %)"
    assert lines[1].startswith("evaluate: 1/4 episodes (25 %), 0 s elapsed, about 0 s left")
    assert lines[2].endswith("last: ppo") and "2/4 episodes (50 %)" in lines[2]
    assert lines[3].startswith("evaluate: finished, 2/4 episodes (50 %) in ")


def test_lines_are_spaced_by_the_interval_but_poll_can_force_one():
    log = io.StringIO()
    progress = Progress(100, "train", "step", every=3600.0, stream=log)
    for _ in range(50):
        progress.update()
    assert log.getvalue().count("\n") == 1  # only the start line within the interval
    progress.poll(force=True)
    assert "train: 50/100 steps (50 %)" in log.getvalue().splitlines()[-1]


def test_disabled_progress_prints_nothing_but_messages():
    log = io.StringIO()
    progress = Progress(3, "validate", "case", every=0, enabled=False, stream=log)
    progress.update()
    progress.write("case 'x' raised RuntimeError")
    progress.close()
    assert log.getvalue() == "case 'x' raised RuntimeError\n"


def test_the_first_compilation_is_announced(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(compilation, "plate_kernels_cached", lambda: False)
    compilation.announce_compilation("train", stream=log)
    assert log.getvalue().startswith("train: compiling the physics' numba kernels first")
    log = io.StringIO()
    monkeypatch.setattr(compilation, "plate_kernels_cached", lambda: True)
    compilation.announce_compilation("train", stream=log)
    assert log.getvalue() == ""


def test_a_fresh_copy_of_the_physics_has_no_kernel_cache(tmp_path):
    """Reference: numba's own cache index (a copy without __pycache__ has none for its kernels)."""
    shutil.copytree(REPO / "physics", tmp_path / "physics", ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(REPO)]))
    code = "import physics, fufgym.compilation as c; assert physics.__file__.startswith(%r); print(c.plate_kernels_cached())" % str(tmp_path)
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
