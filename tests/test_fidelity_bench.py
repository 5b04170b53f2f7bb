"""The fidelity benchmark's measures, its stored reference and its command line (no long
simulations: synthetic runs, one short fin build)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchmarks import bench_fidelity, fidelity_runs, fidelity_study
from fufgym import cli


def _run(thrust, work, marker_offset=0.0, n=40):
    """A synthetic run summary shaped as fidelity_runs.run_episode's."""
    marker = np.zeros((n + 1, 3))
    marker[:, 0] = np.linspace(0.0, 0.04, n + 1) + marker_offset
    return {
        "thrust": list(np.full(n, thrust)),
        "work": list(np.full(n, work)),
        "step_cpu": list(np.full(n, 0.01)),
        "marker": marker.tolist(),
        "error": None,
    }


def test_measures_use_the_window_only():
    # Steps whose end time is in (1, 4] s: steps 11..40 (30 steps); thrust set to 1 there, 100 before.
    run = _run(1.0, 0.1)
    run["thrust"][:10] = [100.0] * 10
    m = fidelity_runs.measures(run)
    assert m["thrust"] == pytest.approx(1.0, rel=1e-15)
    assert m["work"] == pytest.approx(30 * 0.1, rel=1e-12)
    assert m["env_steps_per_cpu_s"] == pytest.approx(100.0, rel=1e-9)  # 30 steps in 0.3 CPU s


def test_errors_are_signed_fractions_and_marker_distances_in_mm():
    ref = _run(2.0, 0.1)
    e = fidelity_runs.errors(_run(2.1, 0.095, marker_offset=0.003), ref)
    assert e["thrust_error"] == pytest.approx(0.05, rel=1e-12)
    assert e["work_error"] == pytest.approx(-0.05, rel=1e-12)
    assert e["marker_rms_mm"] == pytest.approx(3.0, rel=1e-9)  # every sample 3 mm off along X
    assert e["marker_max_mm"] == pytest.approx(3.0, rel=1e-9)


def test_a_failed_run_has_nan_errors_not_numbers():
    bad = dict(_run(1.0, 1.0), error="ConvergenceError: ...")
    assert all(math.isnan(v) for v in fidelity_runs.errors(bad, _run(1.0, 1.0)).values())


def test_cache_key_ignores_the_name_and_neutral_knobs():
    f = fidelity_runs.resolve("accurate")  # its mesh has the neutral chuck split (None) and grading 1
    assert fidelity_runs.key_of(f) == fidelity_runs.key_of(dict(f, name="other"))
    assert fidelity_runs.key_of(f) == fidelity_runs.key_of(dict(f, radial_grading=1.0, chuck_cells=None))
    assert fidelity_runs.key_of(f) != fidelity_runs.key_of(dict(f, radial_grading=0.8))
    assert fidelity_runs.key_of(f) != fidelity_runs.key_of(f, mu=0.3)


def test_richardson_recovers_order_and_limit_of_a_power_law():
    # v(h) = 2 + 0.5 h^2 at h = 1, 1/2, 1/4: order 2, limit 2 exactly (round-off tolerance 1e-12).
    p, ext = fidelity_study.richardson([2 + 0.5, 2 + 0.5 / 4, 2 + 0.5 / 16])
    assert p == pytest.approx(2.0, rel=1e-12)
    assert ext == pytest.approx(2.0, rel=1e-12)


def test_richardson_refuses_non_monotone_sequences():
    assert fidelity_study.richardson([3.0, 2.0, 2.5]) is None  # overshoot: changes change sign
    assert fidelity_study.richardson([3.0, 2.9, 2.5]) is None  # changes grow
    assert fidelity_study.richardson([3.0, 2.0]) is None


def test_pareto_front_keeps_only_non_dominated_points():
    points = [(0.10, 1.0), (0.05, 2.0), (0.20, 3.0), (0.01, 5.0), (0.05, 4.0)]  # (error, cost)
    assert fidelity_study.pareto_front(points) == [0, 1, 3]


def test_targets_verdict_names_what_is_missed():
    row = {"thrust_error": 0.04, "work_error": -0.06, "marker_rms_mm": 2.0, "env_steps_per_cpu_s": 60.0}
    assert bench_fidelity.met("fast", row) == "missed: work, speed (floor met)"
    row.update(work_error=0.01, env_steps_per_cpu_s=120.0)
    assert bench_fidelity.met("fast", row) == "met"
    assert bench_fidelity.met("accurate", dict(row, marker_rms_mm=float("nan"))) == "missed: thrust, work, M"


def test_the_stored_reference_is_consistent_with_its_own_series():
    ref = bench_fidelity.load_reference()
    assert ref["command"] == "fufgym bench fidelity --stage reference"
    assert len(ref["marker"]) == round(fidelity_runs.SECONDS / fidelity_runs.CONTROL_STEP) + 1
    # Its stored measures are the window measures of its stored series (round-off: 1e-12).
    as_run = dict(ref, step_cpu=[1.0] * len(ref["thrust"]), error=None)
    m = fidelity_runs.measures(as_run)
    assert m["thrust"] == pytest.approx(ref["measures"]["thrust"], rel=1e-12)
    assert m["work"] == pytest.approx(ref["measures"]["work"], rel=1e-12)
    assert fidelity_runs.errors(as_run, ref)["marker_rms_mm"] == 0.0


def test_a_missing_reference_names_the_command_that_makes_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="--stage reference"):
        bench_fidelity.load_reference(tmp_path / "none.json")


@pytest.mark.parametrize("bench_name, flag, message", [
    ("plate", ["--stage", "pareto"], "not a stage of plate"),
    ("contact", ["--stage", "pareto"], "not a stage of contact"),
    ("fidelity", ["--stage", "friction-stop"], "not a stage of fidelity"),
    ("plate", ["--fresh"], "only for fidelity"),
])
def test_stage_flags_are_usage_errors_where_the_benchmark_has_no_such_stage(capsys, bench_name, flag, message):
    code = cli.main(["bench", bench_name, *flag])
    assert code == cli.EXIT_USAGE
    assert message in capsys.readouterr().err


def test_json_is_a_usage_error_on_a_benchmark_without_rows(capsys):
    assert cli.main(["bench", "scene", "--json"]) == cli.EXIT_USAGE
    assert "--json is only for fidelity, env, contact, fin, plate, solvers" in capsys.readouterr().err


def test_fin_with_chuck_cells_and_grading_holds_the_chuck_on_a_node_line():
    from physics.fin import Fin, FinSpec

    spec = FinSpec(width=0.12, chuck_length=0.06, n_radial=5, n_per_bay=2, chuck_cells=2, radial_grading=0.6)
    fin = Fin(spec)
    r = np.unique(np.round(np.linalg.norm(fin.mesh.nodes, axis=1) - spec.inner_radius, 12))
    assert r.size == 6
    assert abs(r[2] - 0.06) < 1e-12  # the chuck's end: two cells inside it
    w = np.diff(r[2:])
    np.testing.assert_allclose(w[1:] / w[:-1], 0.6, rtol=1e-9)


def test_fidelity_knobs_reject_bad_mesh_values():
    from fufgym.configuration import ConfigError
    from fufgym.envs.config import fidelity_preset

    with pytest.raises(ConfigError, match="radial_grading"):
        fidelity_preset({"preset": "fast", "radial_grading": 0})
    with pytest.raises(ConfigError, match="chuck_cells"):
        fidelity_preset({"preset": "fast", "chuck_cells": 0})


def test_json_rows_have_the_documented_keys(monkeypatch, capsys):
    # The presets stage's JSON output, with the episodes replaced by synthetic runs (no physics).
    rows = [{"preset": p, "dof": 1, "thrust": 1.0, "thrust_error": 0.01, "work": 1.0, "work_error": -0.02, "marker_rms_mm": 0.5, "marker_max_mm": 1.0,
             "env_steps_per_cpu_s": 10.0, "cost_vs_fast": 1.0, "physics_steps": 1, "rejected": 0, "cpu": "cpu", "load": 0.1} for p in bench_fidelity.PRESETS]
    monkeypatch.setattr(bench_fidelity, "preset_rows", lambda quick, progress: (rows, ["a", "b"]))
    monkeypatch.setattr(bench_fidelity, "reexec_single_core", lambda script, argv: None)
    monkeypatch.setattr(bench_fidelity, "load_reference", lambda: {})
    monkeypatch.setattr("fufgym.envs.vector.warm_up", lambda: None)
    assert bench_fidelity.run(quick=True, json_out=True) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["preset"] for r in out] == list(bench_fidelity.PRESETS)
    for r in out:
        assert {"preset", "thrust_error", "work_error", "marker_rms_mm", "env_steps_per_cpu_s", "cpu", "load"} <= set(r)
