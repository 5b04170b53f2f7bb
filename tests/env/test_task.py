"""Actions and observation layout (no physics)."""

from __future__ import annotations

import numpy as np
import pytest

from fufgym.envs.config import ActionConfig, GaitConfig
from fufgym.envs.task import ActionMapping, ObservationLayout, reward_terms, total_reward
from fufgym.envs.config import EnvConfig

N = 5


def mapping(**kw):
    return ActionMapping(N, ActionConfig(**kw), GaitConfig())


def test_absolute_mode_maps_range_ends_exactly():
    m = mapping()
    lo = m.commands(-np.ones(2 * N + 1))
    hi = m.commands(np.ones(2 * N + 1))
    # Exact ends of the documented default ranges: 0-45 deg, -pi..pi, 0.1-2 Hz (tolerance 1e-12).
    assert np.allclose(lo.amplitude, 0.0, atol=1e-12) and np.allclose(hi.amplitude, np.deg2rad(45.0), atol=1e-12)
    assert np.allclose(lo.phase, -np.pi, atol=1e-12) and np.allclose(hi.phase, np.pi, atol=1e-12)
    assert abs(lo.frequency - 0.1) < 1e-12 and abs(hi.frequency - 2.0) < 1e-12
    assert np.all(lo.offset == 0.0)


def test_out_of_range_actions_are_clipped():
    m = mapping()
    a = np.full(2 * N + 1, 7.0)
    assert np.array_equal(m.commands(a).vector(), m.commands(np.ones(2 * N + 1)).vector())


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(bad):
    a = np.zeros(2 * N + 1)
    a[3] = bad
    with pytest.raises(ValueError, match="finite"):
        mapping().commands(a)


@pytest.mark.parametrize(
    "bad, kind",
    [
        (np.array(["0.1"] * (2 * N + 1)), "str"),  # numpy would parse the strings
        (["0"] * (2 * N + 1), "str"),
        (np.zeros(2 * N + 1, dtype=complex), "complex"),  # numpy would drop the imaginary part
        (np.zeros(2 * N + 1, dtype=bool), "bool"),  # numpy would read True as 1.0
        ([True] + [0.0] * (2 * N), "bool"),
        ([None] * (2 * N + 1), "NoneType"),
    ],
)
def test_only_real_numbers_are_actions(bad, kind):
    with pytest.raises(ValueError, match=f"real numbers.*got {kind}"):
        mapping().commands(bad)


def test_integer_and_float32_actions_are_numbers():
    m = mapping()
    expected = m.commands(np.zeros(2 * N + 1)).vector()
    for a in (np.zeros(2 * N + 1, dtype=np.float32), np.zeros(2 * N + 1, dtype=np.int64), [0] * (2 * N + 1), [0.0] * (2 * N + 1)):
        assert np.array_equal(m.commands(a).vector(), expected)


def test_wrong_shape_raises():
    with pytest.raises(ValueError, match="shape"):
        mapping().commands(np.zeros(2 * N))


@pytest.mark.parametrize("mode", ["absolute", "residual"])
def test_nominal_action_gives_the_nominal_wave(mode):
    """The nominal action reproduces the travelling wave (phases modulo 2 pi; tolerance: float32
    rounding of the action, 1e-6 relative)."""
    m = mapping(mode=mode)
    cmd = m.commands(m.nominal_action())
    nom = m.nominal
    assert np.allclose(cmd.amplitude, nom.amplitude, rtol=1e-6)
    dphi = np.angle(np.exp(1j * (cmd.phase - nom.phase)))
    assert np.allclose(dphi, 0.0, atol=1e-6)
    assert abs(cmd.frequency - nom.frequency) < 1e-6


def test_residual_mode_scales_and_clips():
    m = mapping(mode="residual", residual_amplitude_deg=10.0, residual_phase_deg=90.0, residual_frequency_hz=0.5)
    a = np.zeros(2 * N + 1)
    a[0] = 1.0  # +10 deg on ray 1
    a[N + 1] = -1.0  # -90 deg on ray 2
    a[2 * N] = 1.0  # +0.5 Hz
    cmd = m.commands(a)
    assert np.isclose(cmd.amplitude[0], np.deg2rad(40.0), atol=1e-12)
    assert np.isclose(cmd.phase[1], m.nominal.phase[1] - np.pi / 2, atol=1e-12)
    assert np.isclose(cmd.frequency, 1.5, atol=1e-12)
    big = mapping(mode="residual", residual_amplitude_deg=40.0)
    assert np.isclose(big.commands(np.r_[np.ones(N), np.zeros(N + 1)]).amplitude[0], np.deg2rad(45.0), atol=1e-12)


CENTER = {"amplitude_deg": [21.0, 25.0, 30.0, 33.0, 36.0], "phase_deg": [10.0, -30.0, -70.0, -110.0, -150.0], "frequency_hz": 1.02}


def test_residual_center_is_the_zero_action():
    """With a residual_center, a = 0 commands that gait (to 1e-12 rad and Hz, round-off of the
    degree conversion) and a residual of 1 moves it by the scales; the nominal wave's own action is
    its wrapped deviation from the centre, clipped where the scales cannot reach it."""
    m = mapping(mode="residual", residual_center=CENTER, residual_amplitude_deg=10.0, residual_phase_deg=45.0, residual_frequency_hz=0.25)
    zero = m.commands(np.zeros(2 * N + 1))
    assert np.allclose(zero.amplitude, np.deg2rad(CENTER["amplitude_deg"]), atol=1e-12)
    assert np.allclose(zero.phase, np.deg2rad(CENTER["phase_deg"]), atol=1e-12)
    assert abs(zero.frequency - 1.02) < 1e-12
    a = np.zeros(2 * N + 1)
    a[2], a[N + 3], a[2 * N] = 1.0, -1.0, -1.0
    cmd = m.commands(a)
    assert np.isclose(cmd.amplitude[2], np.deg2rad(40.0), atol=1e-12)
    assert np.isclose(cmd.phase[3], np.deg2rad(-155.0), atol=1e-12)
    assert np.isclose(cmd.frequency, 0.77, atol=1e-12)
    # The nominal wave (30 deg, lag 90 deg, 1 Hz) from this centre: amplitude (30 - A_c) / 10,
    # phase wrapped into (-180, 180] over 45, frequency -0.02 / 0.25.
    nominal = m.nominal_action()
    assert np.allclose(nominal[:N], np.clip((30.0 - np.array(CENTER["amplitude_deg"])) / 10.0, -1, 1), atol=1e-6)
    dphi = (np.array([0.0, -90.0, -180.0, -270.0, -360.0]) - CENTER["phase_deg"] + 180.0) % 360.0 - 180.0
    assert np.allclose(nominal[N : 2 * N], np.clip(dphi / 45.0, -1, 1), atol=1e-6)
    assert np.isclose(nominal[2 * N], -0.08, atol=1e-6)
    # Without a centre the nominal wave is a = 0, as before.
    assert not np.any(mapping(mode="residual").nominal_action())


def test_residual_center_needs_one_value_per_ray():
    from fufgym.configuration import ConfigError

    with pytest.raises(ConfigError, match=r"residual_center.amplitude_deg: needs one value per ray \(5\), got 4"):
        mapping(mode="residual", residual_center=dict(CENTER, amplitude_deg=[20.0] * 4))
    with pytest.raises(ConfigError, match="frequency_hz"):
        ActionConfig(mode="residual", residual_center=dict(CENTER, frequency_hz=0.0))


@pytest.mark.parametrize("edge, rail, size", [(False, False, 25), (True, False, 34), (False, True, 26), (True, True, 35)])
def test_observation_layout_is_contiguous(edge, rail, size):
    lay = ObservationLayout(N, edge_heights=edge, rail=rail)
    assert lay.size == size
    stop = 0
    for name, (a, b, units) in lay.as_dict().items():
        assert a == stop and b > a and units
        stop = b
    assert stop == size
    assert ("edge_height" in lay) == edge and ("carriage_velocity" in lay) == rail


def test_observation_pack_rejects_non_finite():
    lay = ObservationLayout(N)
    values = {name: np.zeros(b - a) for name, (a, b, _) in lay.as_dict().items()}
    assert lay.pack(values).dtype == np.float32
    values["thrust"] = np.array([np.nan])
    with pytest.raises(ValueError, match="thrust"):
        lay.pack(values)


def test_reward_is_the_sum_of_its_terms():
    cfg = EnvConfig()
    terms = reward_terms(cfg, thrust=0.2, speed=None, positive_work=0.03, action_change_sq=0.5)
    assert set(terms) == {"thrust", "energy", "smoothness"}
    assert total_reward(terms) == terms["thrust"] + terms["energy"] + terms["smoothness"]
    rail = reward_terms(cfg, thrust=0.2, speed=0.05, positive_work=0.03, action_change_sq=0.5)
    assert set(rail) == {"speed", "energy", "smoothness"}
