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
