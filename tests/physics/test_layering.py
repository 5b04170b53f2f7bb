"""Layering: the `physics` package stands alone, below the Gymnasium/RL layers.

Importing `physics` and every one of its submodules must not pull in the environment, learning or
visualisation packages, and the physics tests must not depend on them either.
"""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
TESTS_PHYSICS = Path(__file__).resolve().parent

FORBIDDEN_MODULES = ("gymnasium", "stable_baselines3", "torch", "rerun", "fufgym", "agents")
FORBIDDEN_IN_PHYSICS_TESTS = ("fufgym", "gymnasium")

# Runs in a fresh interpreter: import physics and all its submodules, report what got loaded.
_IMPORT_ALL = r"""
import importlib, json, pkgutil, sys, traceback

import physics

imported, errors = ["physics"], {}
for info in pkgutil.walk_packages(physics.__path__, prefix="physics.", onerror=lambda name: None):
    try:
        importlib.import_module(info.name)
        imported.append(info.name)
    except Exception:
        errors[info.name] = traceback.format_exc()

forbidden = set(json.loads(sys.argv[1]))
loaded = sorted(forbidden & {name.split(".")[0] for name in sys.modules})
print(json.dumps({"imported": imported, "errors": errors, "loaded": loaded, "path": list(physics.__path__)}))
"""


def _run_import_all() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
    proc = subprocess.run(
        [sys.executable, "-c", _IMPORT_ALL, json.dumps(FORBIDDEN_MODULES)],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,  # first imports may compile numba kernels
    )
    assert proc.returncode == 0, f"importing physics failed:\n{proc.stderr}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_physics_imports_no_upper_layer():
    report = _run_import_all()
    assert any(Path(p).resolve() == REPO_ROOT / "physics" for p in report["path"]), report["path"]
    assert not report["errors"], "submodules of physics failed to import:\n" + "\n".join(
        f"{name}:\n{tb}" for name, tb in report["errors"].items()
    )
    assert "physics.validation.registry" in report["imported"]
    assert report["loaded"] == [], (
        f"importing physics (all of {len(report['imported'])} modules) loaded {report['loaded']}"
    )


_IMPORT_LINE = re.compile(r"^\s*(?:import|from)\s+([A-Za-z_]\w*)", re.MULTILINE)


def _imported_top_levels(source: str, filename: str) -> set[str]:
    """Top-level packages a module imports (absolute imports, at any depth in the module)."""
    try:
        tree = ast.parse(source, filename=filename)
    except SyntaxError:  # e.g. a file being edited: fall back to scanning the text
        return set(_IMPORT_LINE.findall(source))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_physics_tests_do_not_import_fufgym_or_gymnasium():
    offenders = {}
    for path in sorted(TESTS_PHYSICS.rglob("*.py")):
        bad = _imported_top_levels(path.read_text(encoding="utf-8"), str(path)) & set(FORBIDDEN_IN_PHYSICS_TESTS)
        if bad:
            offenders[str(path.relative_to(REPO_ROOT))] = sorted(bad)
    assert not offenders, f"physics tests import upper layers: {offenders}"


def test_import_scan_detects_forbidden_imports():
    # The scanner itself: plain, dotted, from-imports and imports nested in functions are caught.
    source = "import os, fufgym.env\ndef f():\n    from gymnasium import spaces\n"
    assert _imported_top_levels(source, "<test>") >= {"fufgym", "gymnasium"}
    assert _imported_top_levels("x = 'import fufgym'\n", "<test>") == set()
    assert "gymnasium" in _imported_top_levels("from gymnasium import Env\nthis is not python(\n", "<test>")
