"""The benchmarks' shared tables and their --json rows (benchmarks/_common.py): no timing, no
simulation."""

from __future__ import annotations

import json

import pytest

from benchmarks import _common


@pytest.fixture(autouse=True)
def fresh_tables(monkeypatch):
    """Each test records into its own table list."""
    monkeypatch.setattr(_common, "_TABLES", [])


def test_cell_values_are_numbers_where_the_cell_is_one():
    assert _common.cell_value("12") == 12 and isinstance(_common.cell_value("12"), int)
    assert _common.cell_value(" -3.50 ") == -3.5
    assert _common.cell_value("+1.2e-3") == 1.2e-3
    assert _common.cell_value("nan") is None  # JSON has no NaN
    assert _common.cell_value("") is None
    assert _common.cell_value("banded-cholesky") == "banded-cholesky"
    assert _common.cell_value("met (x1.20 of 8)") == "met (x1.20 of 8)"


def test_table_puts_its_title_first_and_stage_line_stamps_the_tables_before_it(monkeypatch):
    monkeypatch.setattr(_common.os, "getloadavg", lambda: (1.234, 0.0, 0.0))
    lines = _common.table(["preset", "rate"], [["fast", "18.4"], ["balanced", "13.3"]], title="speed")
    assert lines[0] == "speed" and lines[1].split() == ["preset", "rate"]
    assert "load average (last minute) 1.23" in _common.stage_line("first")
    _common.table(["mesh", "x full"], [["coarse", "0.61"]])
    monkeypatch.setattr(_common.os, "getloadavg", lambda: (4.0, 0.0, 0.0))
    _common.stage_line("second")
    import fufgym.machine

    monkeypatch.setattr(fufgym.machine, "cpu_model", lambda: "test CPU")
    rows = _common.json_rows("env")
    assert rows == [
        {"benchmark": "env", "table": "speed", "stage": "first", "cpu": "test CPU", "load": 1.23, "preset": "fast", "rate": 18.4},
        {"benchmark": "env", "table": "speed", "stage": "first", "cpu": "test CPU", "load": 1.23, "preset": "balanced", "rate": 13.3},
        {"benchmark": "env", "table": None, "stage": "second", "cpu": "test CPU", "load": 4.0, "mesh": "coarse", "x full": 0.61},
    ]


def test_publish_json_puts_the_rows_on_stdout_and_the_text_on_stderr(capsys, monkeypatch):
    import fufgym.machine

    monkeypatch.setattr(fufgym.machine, "cpu_model", lambda: "test CPU")
    lines = _common.table(["a", "b"], [["x", "1"]], title="t")
    _common.stage_line("s")
    assert _common.publish(lines, json_out=True, benchmark="fin") == 0
    out, err = capsys.readouterr()
    assert json.loads(out) == [{"benchmark": "fin", "table": "t", "stage": "s", "cpu": "test CPU", "load": json.loads(out)[0]["load"], "a": "x", "b": 1}]
    assert "t\n" in err and "x  1" in err
