"""`fufgym simulate`: a scripted gait through the env, headless, with a recording."""

from __future__ import annotations

from pathlib import Path

import pytest

from fufgym import cli

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "env"


def test_simulate_prints_thrust_and_energy(tmp_path, capsys):
    rrd = tmp_path / "out.rrd"
    code = cli.main(["simulate", "--config", str(CONFIGS / "fin_crawl.yaml"), "--gait", "traveling-wave", "--seconds", "0.3", "--friction", "0.6", "--rrd", str(rrd)])
    out = capsys.readouterr().out
    assert code == 0
    assert "mean thrust:" in out and "positive actuator work" in out and "mu = 0.600" in out
    assert rrd.stat().st_size > 0


def test_simulate_rail_prints_distance(capsys):
    code = cli.main(["simulate", "--config", str(CONFIGS / "fin_crawl_rail.yaml"), "--seconds", "0.2", "--gait", "random"])
    out = capsys.readouterr().out
    assert code == 0 and "carriage: distance" in out


def test_simulate_rejects_bad_config(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("fidelity: ultra\n")
    assert cli.main(["simulate", "--config", str(bad), "--seconds", "0.1"]) == cli.EXIT_USAGE
    assert "fidelity" in capsys.readouterr().err


def test_simulate_reports_a_yaml_syntax_error_with_its_place(tmp_path, capsys):
    bad = tmp_path / "broken.yaml"
    bad.write_text("fidelity: fast\ngait: [30, 1\n")
    assert cli.main(["simulate", "--config", str(bad), "--seconds", "0.1"]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "broken.yaml" in err and "line 3, column 1" in err and "Traceback" not in err


def test_the_config_sections_select_the_env():
    from fufgym.envs import FinAmphibiousEnv, FinCrawlEnv, FinCrawlRailEnv, FinSwimEnv, FinTerrainEnv, env_class_for, load_config

    expected = {"fin_crawl": FinCrawlEnv, "fin_crawl_rail": FinCrawlRailEnv, "fin_terrain": FinTerrainEnv, "fin_swim": FinSwimEnv, "fin_amphibious": FinAmphibiousEnv}
    for name, cls in expected.items():
        assert env_class_for(load_config(CONFIGS / f"{name}.yaml")) is cls, name


@pytest.mark.slow  # seconds on a loaded machine (the water fin forms in its first reset)
def test_simulate_runs_the_water_env_with_its_recorder(tmp_path, capsys):
    rrd = tmp_path / "swim.rrd"
    code = cli.main(["simulate", "--config", str(CONFIGS / "fin_swim.yaml"), "--seconds", "0.2", "--rrd", str(rrd)])
    out = capsys.readouterr().out
    assert code == 0 and out.startswith("FinSwim, fidelity") and "mu =" not in out and "carriage: distance" in out
    assert rrd.stat().st_size > 0
