"""Tests of the `fufgym` command line, on a fake validation registry."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fufgym import cli
from physics.validation import registry
from physics.validation.registry import Metric

REPO_ROOT = Path(__file__).resolve().parents[1]
JSON_KEYS = ["case", "metric", "value", "reference", "error", "tolerance", "passed", "seconds"]


@pytest.fixture
def fake_cases(monkeypatch):
    """Replace the registry by four small cases; returns the names of the cases that ran."""
    monkeypatch.setattr(registry, "_REGISTRY", {})
    monkeypatch.setattr(registry, "_load_cases", lambda: None)
    ran: list[str] = []

    @registry.register("alpha", "alpha description", "alpha source (textbook)")
    def alpha():
        ran.append("alpha")
        return [
            Metric.relative("tip deflection [m]", 1.001, 1.0, 1e-2),
            Metric.absolute("energy drift [J]", 1e-9, 0.0, 1e-6),
        ]

    @registry.register("beta", "beta description", "beta source (paper)")
    def beta():
        ran.append("beta")
        return [Metric.bound("residual", 1e-12, 1e-8)]

    @registry.register("gamma", "gamma description", "gamma source")
    def gamma():
        ran.append("gamma")
        return [Metric.relative("frequency [Hz]", 2.0, 1.0, 0.05), Metric.relative("nan metric", float("nan"), 1.0, 0.1)]

    @registry.register("boom", "boom description", "boom source")
    def boom():
        ran.append("boom")
        raise RuntimeError("the solver diverged")

    return ran


def run(capsys, *argv):
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# ---------------------------------------------------------------------------------- table


def test_table_has_headers_case_names_and_summary(fake_cases, capsys):
    code, out, err = run(capsys, "validate", "alpha", "beta")
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split() == JSON_KEYS
    assert "alpha" in out and "beta" in out
    assert "tip deflection [m]" in out and "residual" in out
    assert lines[-1].startswith("2 of 2 cases passed in ")
    assert lines[-1].endswith(" s")
    assert fake_cases == ["alpha", "beta"]


def test_table_numbers_are_compact(fake_cases, capsys):
    code, out, _ = run(capsys, "validate", "alpha")
    assert code == 0
    assert "1.001" in out and "0.01" in out
    assert "1.0009999" not in out  # %.4g-ish formatting, not repr


def test_default_runs_all_cases_in_registration_order(fake_cases, capsys):
    code, out, _ = run(capsys, "validate", "--json")
    assert code == 1  # gamma fails and boom raises
    assert fake_cases == ["alpha", "beta", "gamma", "boom"]
    cases = list(dict.fromkeys(row["case"] for row in json.loads(out)))
    assert cases == ["alpha", "beta", "gamma", "boom"]


# ----------------------------------------------------------------------------------- json


def test_json_is_only_a_list_with_exactly_the_keys(fake_cases, capsys):
    code, out, _ = run(capsys, "validate", "alpha", "beta", "--json")
    assert code == 0
    rows = json.loads(out)  # stdout holds nothing but the JSON
    assert isinstance(rows, list) and len(rows) == 3
    for row in rows:
        assert list(row) == JSON_KEYS
        assert row["passed"] is True
        assert isinstance(row["seconds"], float) and row["seconds"] >= 0.0
    assert rows[0]["case"] == "alpha" and rows[0]["metric"] == "tip deflection [m]"
    assert rows[0]["value"] == pytest.approx(1.001)
    assert rows[0]["reference"] == pytest.approx(1.0)
    assert rows[0]["tolerance"] == pytest.approx(1e-2)


def test_json_non_finite_numbers_are_null(fake_cases, capsys):
    code, out, _ = run(capsys, "validate", "gamma", "--json")
    assert code == 1
    rows = json.loads(out)
    nan_row = next(r for r in rows if r["metric"] == "nan metric")
    assert nan_row["value"] is None and nan_row["error"] is None
    assert nan_row["passed"] is False
    assert "NaN" not in out


# ----------------------------------------------------------------------------- exit codes


def test_progress_lines_when_stderr_is_not_a_terminal(fake_cases, capsys):
    """A logged run (stderr a file or pipe, as under capsys) shows one line per case."""
    code, out, err = run(capsys, "validate", "alpha", "gamma")
    assert code == 1
    assert "validate: 1/2 cases (50 %)" in err and "alpha passed" in err
    assert "validate: 2/2 cases (100 %)" in err and "gamma FAILED" in err
    assert "validate: finished" in err and "\r" not in err


def test_exit_0_when_all_pass(fake_cases, capsys):
    assert run(capsys, "validate", "alpha")[0] == 0


def test_exit_1_when_a_case_fails(fake_cases, capsys):
    code, out, _ = run(capsys, "validate", "alpha", "gamma")
    assert code == 1
    assert "FAIL" in out
    assert out.splitlines()[-1].startswith("1 of 2 cases passed")


def test_unknown_name_exits_2_lists_known_names_and_runs_nothing(fake_cases, capsys):
    code, out, err = run(capsys, "validate", "alpha", "no-such-case")
    assert code == 2
    assert out == ""
    assert "no-such-case" in err
    for name in ("alpha", "beta", "gamma", "boom"):
        assert name in err
    assert fake_cases == []  # all names are checked before anything runs


def test_unknown_name_exits_2_with_json(fake_cases, capsys):
    code, out, err = run(capsys, "validate", "--json", "nope")
    assert code == 2 and out == "" and "nope" in err


def test_exception_in_a_case_gives_exit_1_and_a_row(fake_cases, capsys):
    code, out, err = run(capsys, "validate", "alpha", "boom", "beta", "--json")
    assert code == 1
    assert fake_cases == ["alpha", "boom", "beta"]  # later cases still run
    rows = json.loads(out)
    boom = [r for r in rows if r["case"] == "boom"]
    assert len(boom) == 1
    assert list(boom[0]) == JSON_KEYS
    assert boom[0]["metric"] == "exception"
    assert boom[0]["value"] is None
    assert boom[0]["passed"] is False
    assert "the solver diverged" in err
    assert "2 of 3 cases passed" in err


def test_exception_in_table_mode(fake_cases, capsys):
    code, out, err = run(capsys, "validate", "boom")
    assert code == 1
    assert "exception" in out and "nan" in out
    assert "RuntimeError" in err and "the solver diverged" in err


def test_case_without_metrics_fails(fake_cases, capsys):
    registry.register("empty", "returns nothing", "none")(lambda: [])
    code, out, _ = run(capsys, "validate", "empty", "--json")
    assert code == 1
    rows = json.loads(out)
    assert len(rows) == 1 and rows[0]["case"] == "empty" and rows[0]["passed"] is False


def test_no_registered_cases(monkeypatch, capsys):
    monkeypatch.setattr(registry, "_REGISTRY", {})
    monkeypatch.setattr(registry, "_load_cases", lambda: None)
    code, out, _ = run(capsys, "validate", "--json")
    assert code == 0 and json.loads(out) == []
    code, _, err = run(capsys, "validate", "x")
    assert code == 2 and "'x'" in err


# ----------------------------------------------------------------------------------- list


def test_list_shows_names_descriptions_and_sources(fake_cases, capsys):
    code, out, _ = run(capsys, "validate", "--list")
    assert code == 0
    for name in ("alpha", "beta", "gamma", "boom"):
        assert name in out
        assert f"{name} description" in out
        assert f"{name} source" in out
    assert out.index("alpha") < out.index("beta") < out.index("gamma") < out.index("boom")
    assert fake_cases == []  # listing runs nothing


def test_list_json(fake_cases, capsys):
    code, out, _ = run(capsys, "validate", "--list", "--json", "beta")
    assert code == 0
    assert json.loads(out) == [{"name": "beta", "description": "beta description", "source": "beta source (paper)"}]


# ------------------------------------------------------------------------------- parser


@pytest.mark.parametrize("name", [sub.name for sub in cli.SUBCOMMANDS])
def test_every_subcommand_has_help(name, capsys):
    code, out, _ = run(capsys, name, "--help")
    assert code == 0
    assert f"usage: fufgym {name}" in out


def test_no_subcommand_is_a_usage_error(capsys):
    code, _, err = run(capsys)
    assert code == 2 and "usage: fufgym" in err


def test_bench_plot_is_a_usage_error_where_the_benchmark_draws_none(capsys):
    code, _, err = run(capsys, "bench", "plate", "--plot", "x.png")
    assert code == 2 and "--plot is only for contact" in err


def test_the_contact_benchmark_draws_what_accuracy_costs(tmp_path):
    # The plot function on tables shaped as the benchmark's (values made up, no simulation).
    sys.path.insert(0, str(REPO_ROOT))
    from benchmarks import bench_contact

    thrust_rows = {("coarse", 1e-2): (0.126, 1.2), ("coarse", 5e-3): (0.128, 1.6), ("fine", 5e-3): (0.002, 27.0), ("fine", 2.5e-3): (0.0, 28.4)}
    solver = {"coarse": {bench_contact.SOLVER_REFERENCE: (0.0, 14.1), ("modified", 1e-3, 1e-2): (-0.11, 2.0), ("per-step", 1e-3, 1e-2): (0.0, 2.2)}}
    path = bench_contact.plot_accuracy_cost(tmp_path / "cost.png", thrust_rows, ("fine", 2.5e-3), solver)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def _subprocess_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
    return env


def test_python_m_fufgym_help():
    proc = subprocess.run(
        [sys.executable, "-m", "fufgym", "--help"],
        cwd=REPO_ROOT,
        env=_subprocess_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "usage: fufgym" in proc.stdout
    assert "validate" in proc.stdout


def test_help_imports_nothing_heavy():
    code = (
        "import sys\n"
        "from fufgym.cli import main\n"
        "assert main(['--help']) == 0\n"
        "assert main(['validate', '--help']) == 0\n"
        "heavy = {'numpy', 'scipy', 'numba', 'tqdm', 'physics', 'gymnasium', 'torch'}\n"
        "print('LOADED', sorted(heavy & {m.split('.')[0] for m in sys.modules}))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, env=_subprocess_env(), capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    assert "LOADED []" in proc.stdout
