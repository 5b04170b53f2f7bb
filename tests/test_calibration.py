"""The calibration's machinery without the physics: the paper's measures on synthetic paths, the
parameters' ranges, the trial cache, the fit's search on an analytic thrust model, and the CLI's
argument errors. (The calibration's numbers themselves come from `fufgym calibrate` and are
checked by the paper-* validation cases of `fufgym validate`.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fufgym.calibration import calibrate as calibrate_module
from fufgym.calibration import evaluate
from fufgym.calibration.calibrate import Calibration, CalibrationSettings
from fufgym.calibration.evaluate import Trial, TrialCache, evaluate_trials
from fufgym.calibration.paper import PAPER_THRUST_MODEL, crawl_shape, friction_trend, harmonic_amplitudes
from fufgym.calibration.parameters import PARAMETERS, Parameter, chuck_clearance, gent_shear_modulus


@pytest.fixture(autouse=True)
def no_physics_fingerprint(monkeypatch):
    """Trial keys include a fingerprint of the physics (a short simulation); these tests check the
    bookkeeping, so a fixed fingerprint stands in for it."""
    monkeypatch.setattr(evaluate, "_PHYSICS_HASH", "test-fingerprint")


# ---- what the paper reports, measured on synthetic paths ----------------------------------------

F = 0.125  # Hz, the paper's gait
T = 1.0 / F


def _cycle(n=2000, periods=2.0):
    return np.linspace(0.0, periods * T, n)


def test_harmonic_amplitudes_recover_a_known_signal():
    """x = 3 mm sin(2 w t) + 1 mm cos(w t): amplitudes 1, 3, 0, 0 mm (tolerance 1e-6 m: trapezoidal
    projection over one period of 2000 samples, error O(h^2))."""
    t = np.linspace(0.0, T, 2000)
    w = 2 * np.pi * F
    x = 3e-3 * np.sin(2 * w * t) + 1e-3 * np.cos(w * t)
    np.testing.assert_allclose(harmonic_amplitudes(t, x, F), [1e-3, 3e-3, 0.0, 0.0], atol=1e-6)


def test_a_figure_eight_with_a_wider_lower_lobe_is_recognised():
    """A Lissajous figure 8 (X at 2 f, Z at f) whose lower half is stretched 1.5x in X: one
    crossing, X dominated by 2 f, the lower lobe 1.5x wider (tolerance 2 % from the 720-sample
    resampling of the path)."""
    t = _cycle()
    w = 2 * np.pi * F
    z = 5e-3 * np.sin(w * t)
    x = 4e-3 * np.sin(2 * w * t) * np.where(z < 0, 1.5, 1.0)
    marker = np.column_stack([x, np.zeros_like(x), z])
    contact = z < -2.5e-3
    shape = crawl_shape(t, marker, contact, np.full_like(t, 0.7), F)
    assert shape.dominant_harmonic == 2
    assert shape.crossings == 1
    assert shape.lower_lobe_width / shape.upper_lobe_width == pytest.approx(1.5, rel=0.02)
    assert shape.is_figure_eight
    assert shape.friction_along_wave == pytest.approx(0.7, rel=1e-9)
    assert 0.0 < shape.contact_fraction < 0.5


def test_a_loop_at_f_is_not_a_figure_eight():
    t = _cycle()
    w = 2 * np.pi * F
    marker = np.column_stack([4e-3 * np.cos(w * t), np.zeros_like(t), 5e-3 * np.sin(w * t)])
    shape = crawl_shape(t, marker, np.zeros_like(t, dtype=bool), np.zeros_like(t), F)
    assert shape.dominant_harmonic == 1
    assert shape.crossings == 0
    assert not shape.is_figure_eight
    assert shape.contact_fraction == 0.0


def test_contact_sliding_back_counts_motion_against_the_wave():
    """M in contact only while its X decreases (a wave towards +X): the whole contact time slides
    back (1.0); with the wave towards -X none of it does (0.0)."""
    t = _cycle()
    w = 2 * np.pi * F
    x = 4e-3 * np.sin(w * t)
    marker = np.column_stack([x, np.zeros_like(t), np.zeros_like(t)])
    moving_back = np.cos(w * t) < -0.2  # dx/dt < 0
    assert crawl_shape(t, marker, moving_back, np.zeros_like(t), F, wave_direction=1.0).contact_sliding_back == pytest.approx(1.0)
    assert crawl_shape(t, marker, moving_back, np.zeros_like(t), F, wave_direction=-1.0).contact_sliding_back == pytest.approx(0.0)


def test_friction_trend():
    mu = np.array([0.2, 0.6, 1.0, 0.4])
    rising = friction_trend(mu, np.array([0.5, 1.5, 2.5, 1.0]), np.array([10.0, 11.0, 12.0, 10.5]))
    assert rising["thrust_rises"]
    assert rising["thrust_span"] == pytest.approx(2.0 / 1.375)
    assert rising["area_span"] == pytest.approx(2.0 / 10.875)
    assert not friction_trend(mu, np.array([0.5, 1.5, 1.4, 1.0]), np.ones(4))["thrust_rises"]


# ---- the parameters ----------------------------------------------------------------------------


def test_gent_relation():
    """Gent (1958): E = 0.0981 (56 + 7.66 s) / (0.137505 (254 - 2.54 s)) MPa; at Shore 50A,
    E = 2.4661 MPa, G = E / 3 = 0.8220 MPa (hand computation, tolerance 1e-4 relative)."""
    assert gent_shear_modulus(50.0) == pytest.approx(0.82204e6, rel=1e-4)
    assert gent_shear_modulus(30.0) < gent_shear_modulus(50.0) < gent_shear_modulus(70.0)


@pytest.mark.parametrize("name", list(PARAMETERS))
def test_unit_coordinates_round_trip(name):
    p = PARAMETERS[name]
    assert p.low <= p.assumed <= p.high
    assert p.to_unit(p.low) == pytest.approx(0.0, abs=1e-12)
    assert p.to_unit(p.high) == pytest.approx(1.0, abs=1e-12)
    for u in (0.0, 0.3, 1.0):
        assert p.to_unit(p.from_unit(u)) == pytest.approx(u, abs=1e-12)


def test_a_parameter_assumed_outside_its_range_is_refused():
    with pytest.raises(ValueError, match="outside its range"):
        Parameter("thickness", 0.005, 0.001, 0.004, "mm", 1e3, "test")


def test_chuck_clearance():
    """base 32 mm, chuck 60 mm at 30 deg (30 mm down), half of a 4 mm sheet: the face just touches (0)."""
    assert chuck_clearance(0.032, 0.06, 0.004, 30.0) == pytest.approx(0.0, abs=1e-15)
    assert chuck_clearance(0.040, 0.06, 0.004, 30.0) == pytest.approx(0.008)


# ---- the trial cache ---------------------------------------------------------------------------


def test_trial_keys_follow_the_trial():
    a = Trial.of({"thickness": 0.003}, mesh=(5, 8))
    assert a.key() == Trial.of({"thickness": 0.003}, mesh=(5, 8)).key()
    assert a.key() != Trial.of({"thickness": 0.003}, mesh=(10, 8)).key()
    assert a.key() != Trial.of({"thickness": 0.003}, mesh=(5, 8), friction=0.4).key()
    assert "mesh 5x8" in a.label()


def test_the_cache_round_trips_and_leaves_no_partial_files(tmp_path):
    cache = TrialCache(tmp_path)
    trial = Trial.of({"thickness": 0.003})
    assert cache.get(trial) is None
    cache.put(trial, {"summary": {"mean_thrust_N": 1.25}})
    assert cache.get(trial) == {"summary": {"mean_thrust_N": 1.25}}
    assert cache.hits == 1
    assert not list(tmp_path.glob("*.tmp"))


def test_evaluate_trials_runs_each_new_trial_once(tmp_path, monkeypatch):
    calls = []

    def fake_run(trial):
        calls.append(trial)
        return {"summary": {"mean_thrust_N": dict(trial.scene)["thickness"] * 100.0}, "wall_s": 0.0}

    monkeypatch.setattr(evaluate, "run_trial", fake_run)
    cache = TrialCache(tmp_path)
    a, b = Trial.of({"thickness": 0.002}), Trial.of({"thickness": 0.003})
    cache.put(a, {"summary": {"mean_thrust_N": 0.2}, "wall_s": 0.0})
    out = evaluate_trials([a, b, b], cache, workers=1, log=lambda line: None)
    assert calls == [b]
    assert [r["summary"]["mean_thrust_N"] for r in out] == [0.2, pytest.approx(0.3), pytest.approx(0.3)]


# ---- the fit, on an analytic thrust model ------------------------------------------------------


def _analytic_thrust(values: dict) -> float:
    """A smooth stand-in for the crawl's thrust [N]: rising with thickness, width and stiffness
    like the measured sensitivity (thickness first), falling with density."""
    return (1.2 * (values["thickness"] / 0.003) ** 2 * (values["width"] / 0.1) ** 1.5 * (values["shear_modulus"] / 0.82e6) ** 0.25
            * (1200.0 / values["density"]) ** 0.2)


class AnalyticCalibration(Calibration):
    """The calibration's stages with the crawl replaced by `scale` x _analytic_thrust."""

    scale = 1.0

    def run(self, trials, what):
        out = []
        for trial in trials:
            values = {**self.settings.start_values(), **dict(trial.scene)}
            out.append({"summary": {"mean_thrust_N": self.scale * _analytic_thrust(values), "mean_contact_area_m2": 1e-3, "mean_normal_N": 1.0},
                        "shape": {"is_figure_eight": False, "contact_fraction": 0.0}, "clearance_m": 0.0})
        return out


def test_the_fit_lands_on_the_papers_thrust(tmp_path):
    """Sensitivity ranks thickness and width first, the map spans them, and the root find on the
    'reference mesh' meets the paper's thrust within brentq's xtol (2e-3 in the unit coordinate,
    or a crawl within ACCEPT = 0.3 % of it; tolerance 0.5 %)."""
    cal = AnalyticCalibration(CalibrationSettings(out=tmp_path, map_points=4), log=lambda line: None)
    fit = cal.fit()
    assert set(fit["axes"]) == {"thickness", "width"}
    assert fit["thrust_N"] == pytest.approx(PAPER_THRUST_MODEL, rel=5e-3)
    assert _analytic_thrust(fit["rig"]) == pytest.approx(PAPER_THRUST_MODEL, rel=5e-3)
    for name, p in PARAMETERS.items():
        assert p.low <= fit["rig"][name] <= p.high, name
    assert (tmp_path / "map.png").is_file() and (tmp_path / "fit.json").is_file()


def test_the_fit_walks_on_when_a_parameter_reaches_its_range_end(tmp_path):
    """A model 0.6x as strong: thickness and width at their range ends do not reach the paper;
    the fit moves the next parameter of the ranking and still meets it (tolerance 0.5 %)."""
    cal = AnalyticCalibration(CalibrationSettings(out=tmp_path, map_points=3), log=lambda line: None)
    cal.scale = 0.6
    fit = cal.fit()
    assert fit["moved"][:3] == ["thickness", "width", "shear_modulus"]
    assert fit["rig"]["thickness"] == pytest.approx(PARAMETERS["thickness"].high)
    assert fit["rig"]["width"] == pytest.approx(PARAMETERS["width"].high)
    assert fit["thrust_N"] == pytest.approx(PAPER_THRUST_MODEL, rel=5e-3)


def test_an_unreachable_thrust_raises_instead_of_widening_a_range(tmp_path):
    cal = AnalyticCalibration(CalibrationSettings(out=tmp_path, map_points=3), log=lambda line: None)
    cal.scale = 0.05
    with pytest.raises(RuntimeError, match="no rig inside the plausible ranges"):
        cal.fit()


# ---- the command line --------------------------------------------------------------------------


@pytest.mark.parametrize("argv, message", [
    (["--workers", "0"], "--workers must be >= 1"),
    (["--start", "stiffness=1"], "unknown parameter 'stiffness'"),
    (["--start", "thickness=thick"], "the value must be a number"),
    (["--axes", "width", "width"], "--axes takes two different parameters"),
])
def test_calibrate_refuses_bad_arguments(argv, message, capsys, tmp_path):
    from fufgym.cli import EXIT_USAGE, main

    assert main(["calibrate", "--out", str(tmp_path), *argv]) == EXIT_USAGE
    assert message in capsys.readouterr().err


def test_calibrate_module_names_every_stage():
    from fufgym.calibration import STAGES

    assert STAGES == ("sensitivity", "map", "fit", "branch", "verify", "meshes")
    assert all(hasattr(calibrate_module.Calibration, name) for name in ("sensitivity", "thrust_map", "fit", "branch", "verify", "meshes"))


def test_a_value_through_its_unit_coordinate_keeps_its_key():
    """0.822 MPa and from_unit(to_unit(0.822 MPa)) differ in the last bits; their trials are one."""
    p = PARAMETERS["shear_modulus"]
    there_and_back = p.from_unit(p.to_unit(p.assumed))
    assert Trial.of({"shear_modulus": p.assumed}).key() == Trial.of({"shear_modulus": there_and_back}).key()


def test_rest_branches_are_cached(tmp_path, monkeypatch):
    """A pattern's formed fin at rest is computed once: a second call reads it back (the formation
    is then not called at all) and gives the same row."""
    from fufgym.calibration.calibrate import rest_branches

    rig = {"base_height": 0.045, "thickness": 0.002}
    first = rest_branches(rig, (5, 2), patterns=[(1, -1, 1, -1)], log=lambda line: None, cache_folder=tmp_path)
    assert first[0]["pattern"] == "+-+-"
    assert first[0]["holds"] and math.isfinite(first[0]["energy_J"])

    def no_formation(*args):
        raise AssertionError("the cached pattern was formed again")

    monkeypatch.setattr(calibrate_module, "rest_branch", no_formation)
    assert rest_branches(rig, (5, 2), patterns=[(1, -1, 1, -1)], log=lambda line: None, cache_folder=tmp_path) == first


def test_the_branch_is_the_lowest_energy_pattern_every_mesh_holds(tmp_path, monkeypatch):
    """Mirror images tie (energies equal to 1e-12 relative, as rounding leaves them): the pattern
    text breaks the tie ('+' first); a pattern that some preset's mesh cannot hold is passed over."""
    table = {
        (1, -1, 1, -1): 0.30795,
        (-1, 1, -1, 1): 0.30795 * (1 + 1e-12),
        (1, 1, 1, 1): 0.29,  # lower, but not held on the coarsest mesh below
        (1, -1, -1, 1): 0.33856,
    }

    def fake_rest_branches(values, mesh, patterns=None, log=None, cache_folder=None, workers=1):
        rows = []
        for signs in patterns or table:
            held = not (signs == (1, 1, 1, 1) and mesh == coarsest)
            rows.append({"pattern": "".join("+" if b > 0 else "-" for b in signs), "holds": held, "energy_J": table[signs], "offsets_mm": "", "note": ""})
        return sorted(rows, key=lambda r: r["energy_J"])

    fast = calibrate_module._fidelity_presets()[0]
    coarsest = (fast.n_radial, fast.n_per_bay, fast.chuck_cells)  # a preset's mesh: cells and chuck split
    monkeypatch.setattr(calibrate_module, "rest_branches", fake_rest_branches)
    cal = Calibration(CalibrationSettings(out=tmp_path), log=lambda line: None)
    cal.fit_result = {"rig": cal.settings.start_values()}
    assert cal.branch()["pattern"] == "+-+-"
    assert cal.fit_result["rig"]["rest_buckles"] == (1, -1, 1, -1)
