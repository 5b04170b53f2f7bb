"""The env contract: checkers over the registry, rewards as summed terms, info, randomisation,
determinism, physics-error policy. Fast preset, episodes of a few 0.1 s steps."""

from __future__ import annotations

import gc
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

import fufgym  # noqa: F401  (registration)
from physics.errors import ConvergenceError

FUFGYM_IDS = sorted(k for k in gym.registry if k.startswith("fufgym/"))
# Gymnasium's checker warns about any unbounded Box; the observation has no physical bound
# (thrust, rates), so Box(-inf, inf) is deliberate. Nothing else may warn.
EXPECTED_WARNINGS = ("observation space minimum value is -infinity", "observation space maximum value is infinity")


def test_registry_holds_the_five_envs():
    assert FUFGYM_IDS == ["fufgym/FinAmphibious-v0", "fufgym/FinCrawl-v0", "fufgym/FinCrawlRail-v0", "fufgym/FinSwim-v0", "fufgym/FinTerrain-v0"]


def _gymnasium_checker(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    check_env(env.unwrapped)
    env.close()


def _sb3_checker(env_id):
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make(env_id), warn=True)


@pytest.mark.parametrize("checker", ["gymnasium", "stable-baselines3"])
@pytest.mark.parametrize("env_id", FUFGYM_IDS)
def test_checkers_pass(env_id, checker, tmp_path, monkeypatch):
    if checker == "stable-baselines3":
        pytest.importorskip("stable_baselines3", exc_type=ImportError)  # the rl extra
    monkeypatch.chdir(tmp_path)  # the render-mode check records an episode to ./recordings
    # Collect earlier tests' garbage first: a ResourceWarning of a file another test left open
    # (e.g. the SB3 logger of a run killed on purpose) would otherwise land in this check.
    gc.collect()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        (_gymnasium_checker if checker == "gymnasium" else _sb3_checker)(env_id)
    unexpected = [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_WARNINGS) and w.category is not RuntimeWarning]
    assert not unexpected, unexpected


def nominal_steps(env, n, seed=0, friction=0.6):
    """n steps of the nominal action from a reset (at mu = friction where the env has ground)."""
    obs, info = env.reset(seed=seed, options={"friction": friction} if env.unwrapped.ground else {})
    a = env.unwrapped.action_mapping.nominal_action()
    out = [(obs, None, info)]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(a)
        assert not term and not trunc
        out.append((obs, r, info))
    return out


@pytest.mark.parametrize("env_id", FUFGYM_IDS)
def test_reward_is_sum_of_terms_and_info_is_complete(env_id):
    env = gym.make(env_id)
    rail = env.unwrapped.rail
    steps = nominal_steps(env, 3)
    for k, (obs, r, info) in enumerate(steps[1:], start=1):
        terms = info["reward_terms"]
        assert set(terms) == ({"speed", "energy", "smoothness"} if rail else {"thrust", "energy", "smoothness"})
        # Exact: the reward is the terms summed in order (same float operations).
        total = 0.0
        for v in terms.values():
            total += v
        assert r == total
        assert abs(info["time"] - 0.1 * k) < 1e-12  # physics time lands exactly on the control grid
        for key in ("positive_work", "thrust", "physics_steps"):
            assert key in info
        if env.unwrapped.ground:
            assert info["friction"] == 0.6
            for key in ("contact_fraction", "n_contact", "contact_area", "normal_force"):
                assert key in info
        if env.unwrapped.water:
            assert info["water_force"].shape == (3,) and 0.0 <= info["wetted_fraction"] <= 1.0
        assert info["positive_work"] >= 0.0
        assert terms["energy"] == -env.unwrapped.config.reward.energy_weight * info["positive_work"]
        if rail:
            assert math.isclose(info["speed"], info["distance"] / 0.1, rel_tol=1e-12)
            assert terms["speed"] == env.unwrapped.config.reward.speed_weight * info["speed"]
        else:
            assert terms["thrust"] == env.unwrapped.config.reward.thrust_weight * info["thrust"]
        lay = env.unwrapped.observation_layout
        # The observed thrust is the step's mean thrust (float32 rounding, 1e-6 relative).
        assert math.isclose(float(obs[lay["thrust"]][0]), info["thrust"], rel_tol=1e-6, abs_tol=1e-9)
        assert np.all(np.isfinite(obs))
    env.close()


def test_observation_at_reset():
    """At t = 0 the ramp is zero: the rays are flat (angle 0, rate 0), the gait phase is 0 and
    the commands are the nominal wave (exact up to float32 rounding)."""
    env = gym.make("fufgym/FinCrawl-v0")
    obs, _ = env.reset(seed=0)
    lay = env.unwrapped.observation_layout
    assert np.all(obs[lay["ray_angle"]] == 0.0) and np.all(obs[lay["ray_rate"]] == 0.0)
    assert np.array_equal(obs[lay["gait_phase"]], np.array([0.0, 1.0], np.float32))
    nom = env.unwrapped.action_mapping.nominal
    assert np.allclose(obs[lay["amplitude_command"]], nom.amplitude, rtol=1e-6)
    assert np.isclose(obs[lay["frequency_command"]][0], nom.frequency, rtol=1e-6)
    assert obs[lay["thrust"]][0] == 0.0
    env.close()


@pytest.mark.parametrize("env_id", FUFGYM_IDS)
def test_same_seed_same_actions_bitwise_identical(env_id):
    def run():
        env = gym.make(env_id)
        obs, info = env.reset(seed=123)
        env.action_space.seed(7)
        out = [obs]
        rewards = []
        for _ in range(3):
            obs, r, *_ = env.step(env.action_space.sample())
            out.append(obs)
            rewards.append(r)
        env.close()
        return out, rewards, info.get("friction")  # None without ground

    a, ra, mu_a = run()
    b, rb, mu_b = run()
    assert mu_a == mu_b
    assert all(x.tobytes() == y.tobytes() for x, y in zip(a, b))
    assert ra == rb


_EPISODE = """
import sys, gymnasium as gym, numpy as np, fufgym
env = gym.make("fufgym/FinCrawl-v0")
obs, info = env.reset(seed=123)
env.action_space.seed(7)
out = [obs]
for _ in range(6):
    obs, r, *_ = env.step(env.action_space.sample())
    out.append(obs)
    out.append(np.array([r, info["friction"]]))
sys.stdout.write(np.concatenate([np.asarray(x, dtype=np.float64).ravel() for x in out]).tobytes().hex())
"""


@pytest.mark.slow
def test_same_seed_same_actions_bitwise_identical_across_processes():
    """Two fresh processes (as two SubprocVecEnv workers are) give bitwise the same observations
    and rewards. Each process lays its arrays out anew in memory, so a sum whose order depends on
    alignment (a reassociated, vectorised reduction) can differ here, never within one process:
    a vectorised band sweep once gave a different episode (by 3e-15) in one of two processes."""
    import subprocess
    import sys

    runs = [subprocess.run([sys.executable, "-c", _EPISODE], capture_output=True, text=True, timeout=600, check=True).stdout for _ in range(2)]
    assert runs[0] and runs[0] == runs[1]


def test_friction_drawn_from_np_random_or_fixed_by_option():
    env = gym.make("fufgym/FinCrawl-v0", randomization={"friction": [0.2, 0.9]})
    for seed in (0, 1, 2):
        _, info = env.reset(seed=seed)
        expected = seeding.np_random(seed)[0].uniform(0.2, 0.9)  # the env's first draw
        assert info["friction"] == expected
        assert env.unwrapped.sim.model.contact.mu_s == expected
    _, info = env.reset(seed=0, options={"friction": 0.35})
    assert info["friction"] == 0.35 and env.unwrapped.sim.model.contact.mu_s == 0.35
    with pytest.raises(ValueError, match="allowed options"):
        env.reset(options={"mu": 0.3})
    for bad in (True, "0.5", 0.5 + 0j, None):  # float() would accept the first two
        with pytest.raises(ValueError, match="friction .* must be a number"):
            env.reset(options={"friction": bad})
    _, info = env.reset(seed=0, options={"friction": np.float32(0.25)})
    assert info["friction"] == 0.25
    env.close()


def test_mu_is_not_observed():
    """One policy serves every mu and has to infer it (from the thrust it makes): no observation
    entry is the friction coefficient, and an episode's first observation from one seed is the
    same, bit for bit, at mu = 0.1 and 1.0; only info reports mu."""
    env = gym.make("fufgym/FinCrawl-v0")
    names = set(env.unwrapped.observation_layout.entries)
    assert names == {"ray_angle", "ray_rate", "gait_phase", "amplitude_command", "phase_command", "frequency_command", "contact_fraction", "thrust"}
    low, info_low = env.reset(seed=3, options={"friction": 0.1})
    high, info_high = env.reset(seed=3, options={"friction": 1.0})
    env.close()
    assert (info_low["friction"], info_high["friction"]) == (0.1, 1.0)
    assert np.array_equal(low, high)


def test_base_height_and_stiffness_randomised():
    env = gym.make("fufgym/FinCrawl-v0", randomization={"friction": [0.6, 0.6], "base_height": [0.04, 0.05], "shear_modulus": [4e5, 6e5]})
    _, info = env.reset(seed=5)
    rng = seeding.np_random(5)[0]  # friction range is fixed: nothing drawn for it
    assert info["base_height"] == rng.uniform(0.04, 0.05)
    assert info["shear_modulus"] == rng.uniform(4e5, 6e5)
    spec = env.unwrapped.sim.model.spec
    assert spec.base_height == info["base_height"] and spec.shear_modulus == info["shear_modulus"]
    _, info = env.reset(options={"base_height": 0.045, "shear_modulus": 5e5})
    assert env.unwrapped.sim.model.spec.base_height == 0.045
    env.close()


def test_nan_action_raises_and_out_of_range_is_clipped():
    env = gym.make("fufgym/FinCrawl-v0")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    a[0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        env.step(a)
    _, _, _, _, info = env.step(np.full(env.action_space.shape, 5.0, np.float32))
    assert np.array_equal(info["action"], np.ones(env.action_space.shape))
    env.close()


# rtol = atol = 0 and h_min = h_max: no Newton step can converge, the first step must fail.
IMPOSSIBLE = {"rtol": 0.0, "atol": 0.0, "h_min": 0.01, "h_max": 0.01, "max_iterations": 2}


@pytest.mark.parametrize("policy", ["truncate", "terminate"])
def test_physics_error_ends_the_episode(policy):
    env = gym.make("fufgym/FinCrawl-v0", fidelity=IMPOSSIBLE, on_physics_error=policy)
    obs0, _ = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(env.unwrapped.action_mapping.nominal_action())
    assert (term, trunc) == ((True, False) if policy == "terminate" else (False, True))
    assert "ConvergenceError" in info["physics_error"]
    assert r == 0.0 and all(v == 0.0 for v in info["reward_terms"].values())
    assert np.array_equal(obs, obs0) and np.all(np.isfinite(obs))
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(env.action_space.sample())
    env.reset(seed=0)  # a reset starts a fresh episode
    env.close()


def test_physics_error_raise():
    env = gym.make("fufgym/FinCrawl-v0", fidelity=IMPOSSIBLE, on_physics_error="raise")
    env.reset(seed=0)
    with pytest.raises(ConvergenceError):
        env.step(env.action_space.sample())
    env.close()


def test_edge_heights_observation():
    """observation.edge_heights adds the outer edge's height at every ray and mid-bay (2N - 1
    values): at reset they are the formed fin's outer-edge node heights (exact copies, float32)."""
    env = gym.make("fufgym/FinCrawl-v0", observation={"edge_heights": True})
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    lay = base.observation_layout
    assert obs.shape == (34,) and lay["edge_height"] == slice(25, 34)
    edge = base.sim.model.fin.outer_edge(base.sim.state.q)[:, 2]
    assert np.array_equal(obs[lay["edge_height"]], edge[:: base.config.fidelity.n_per_bay // 2].astype(np.float32))
    env.close()


def test_residual_mode_zero_action_keeps_the_nominal_wave():
    """In residual mode a = 0 is the nominal travelling wave: the current commands stay at it
    (float32 observation, 1e-6 relative)."""
    env = gym.make("fufgym/FinCrawl-v0", action={"mode": "residual"})
    env.reset(seed=0, options={"friction": 0.6})
    obs, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
    lay = env.unwrapped.observation_layout
    nom = env.unwrapped.action_mapping.nominal
    assert np.allclose(obs[lay["amplitude_command"]], nom.amplitude, rtol=1e-6)
    wrapped = np.mod(nom.phase + np.pi, 2 * np.pi) - np.pi  # observed phases lie in [-pi, pi)
    assert np.allclose(obs[lay["phase_command"]], wrapped, rtol=1e-6, atol=1e-6)
    assert np.isclose(obs[lay["frequency_command"]][0], nom.frequency, rtol=1e-6)
    env.close()


def test_actions_pass_through_the_rate_limiter():
    """An abrupt amplitude command (30 -> 45 deg on every ray) becomes a smooth transition of
    max(0.2 s, 1.5 x 15 deg / 60 deg/s) = 0.375 s: after one 0.1 s step the current amplitude
    is the cubic Hermite value 30 + 15 (3 s^2 - 2 s^3), s = 0.1 / 0.375 (float32, 1e-5 deg)."""
    env = gym.make("fufgym/FinCrawl-v0")
    env.reset(seed=0, options={"friction": 0.6})
    a = env.unwrapped.action_mapping.nominal_action().copy()
    a[:5] = 1.0  # 45 deg
    obs, *_ = env.step(a)
    s = 0.1 / 0.375
    expected = 30.0 + 15.0 * (3 * s**2 - 2 * s**3)
    amp = np.rad2deg(obs[env.unwrapped.observation_layout["amplitude_command"]].astype(float))
    assert np.allclose(amp, expected, atol=1e-5)
    env.close()


def test_phase_commands_take_the_short_way_round():
    """The nominal action's phases are wrapped into [-pi, pi] (ray 4: +90 deg for the wave's
    -270 deg): applying it must not start a transition on any phase (the same wave, modulo
    2 pi), and +179 deg after -179 deg must be a 2 deg change (filter targets; float32 actions, 1e-6 rad)."""
    env = gym.make("fufgym/FinCrawl-v0")
    env.reset(seed=0, options={"friction": 0.6})
    base = env.unwrapped
    env.step(base.action_mapping.nominal_action())
    kin = base.sim.model.fin.kinematics
    target = kin.target_commands(base.sim.state.extras["rays"])
    assert np.allclose(target.phase, base.action_mapping.nominal.phase, atol=1e-6)
    a = base.action_mapping.nominal_action().copy()
    a[5:10] = -179.0 / 180.0
    env.step(a)
    first = kin.target_commands(base.sim.state.extras["rays"]).phase
    a[5:10] = 179.0 / 180.0
    env.step(a)
    second = kin.target_commands(base.sim.state.extras["rays"]).phase
    assert np.allclose(second - first, np.deg2rad(-2.0), atol=1e-6)  # +358 deg = -2 deg
    env.close()


def test_ray_power_from_the_step_forces_equals_a_fresh_evaluation():
    """The reward's actuator power uses the integrator's converged forces (last_residual) instead of
    evaluating the scene again; both must give the same power. They evaluate the same forces (the
    committed contact anchors reproduce the converged friction forces; measured: bitwise equal); the
    tolerance, 1e-12 of the largest ray power, leaves room for round-off only."""
    env = gym.make("fufgym/FinCrawl-v0")
    nominal_steps(env, 8)
    sim = env.unwrapped.sim
    state = sim.state
    fresh = sim.model.ray_power(state)
    reused = sim.model.ray_power(state, sim.integ.last_residual)
    assert np.max(np.abs(fresh)) > 1e-4  # the rays do work at this state
    assert np.allclose(reused, fresh, rtol=0.0, atol=1e-12 * np.max(np.abs(fresh)))
