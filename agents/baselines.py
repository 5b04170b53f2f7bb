"""Policies that `fufgym evaluate` rolls out: the baselines and the trained agent.

A policy is a small picklable object (it is sent to evaluation worker processes):

    policy.name                      label in the tables
    policy.env_overrides(config)     EnvConfig overrides its episodes run with (a mapping)
    policy.reset(seed)               start of an episode
    policy.act(obs) -> action        the (2N+1,) action for an observation

Baselines (the env's physics, reward, episode length and friction are never overridden, only the
way the rays are commanded):

- TravelingWave: the paper's gait, theta_i = A sin(2 pi f t - i lag), fixed for the whole episode.
  It runs as the env's nominal gait (gait.amplitude_deg, phase_lag_deg, frequency_hz set to the
  wave, action.mode = residual and the action always 0): the rays start on the wave itself, with
  the env's usual amplitude ramp, and no command transition ever runs. The default wave is the env
  config's nominal gait (by default the paper's: 30 deg, 90 deg lag, 1 Hz).
- RandomPolicy: uniform random actions in Box[-1, 1] over the full physical ranges
  (action.mode = absolute: amplitude 0-45 deg, phase -180..180 deg, frequency 0.1-2 Hz by
  default), a new one every control step, seeded per episode.
- GridSearch (agents.evaluation): the best TravelingWave over a grid of amplitude, phase lag and
  frequency, chosen per friction coefficient by the mean episode reward.
- AgentPolicy: a trained run (model.zip + vecnormalize.pkl), deterministic actions.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BASELINES = ("traveling-wave", "random", "grid-search")
_LOADED: dict = {}  # (model path, statistics path) -> (model, VecNormalize): one load per process


@dataclass(frozen=True)
class Wave:
    """A fixed travelling wave: amplitude [deg], lag between neighbouring rays [deg], frequency [Hz]."""

    amplitude_deg: float
    phase_lag_deg: float
    frequency_hz: float

    def label(self) -> str:
        return f"A={self.amplitude_deg:g}deg lag={self.phase_lag_deg:g}deg f={self.frequency_hz:g}Hz"

    def as_dict(self) -> dict:
        return {"amplitude_deg": self.amplitude_deg, "phase_lag_deg": self.phase_lag_deg, "frequency_hz": self.frequency_hz}


def nominal_wave(env_config) -> Wave:
    """The env config's nominal gait as a Wave."""
    g = env_config.gait
    return Wave(float(g.amplitude_deg), float(g.phase_lag_deg), float(g.frequency_hz))


def wave_grid(amplitude_deg, phase_lag_deg, frequency_hz) -> list[Wave]:
    """Every combination of the given values (amplitude slowest, frequency fastest)."""
    return [Wave(float(a), float(p), float(f)) for a, p, f in itertools.product(amplitude_deg, phase_lag_deg, frequency_hz)]


def grid_waves(grid) -> list[Wave]:
    """The waves of an agents.config.Grid (amplitude slowest, frequency fastest)."""
    return wave_grid(grid.amplitude_deg, grid.phase_lag_deg, grid.frequency_hz)


def wave_action(env, wave: Wave) -> np.ndarray:
    """The action that commands `wave` in `env` (absolute or residual mode), clipped to [-1, 1].

    For scripting waves inside one env (the baselines above run waves as the nominal gait
    instead, which needs no command transition). Absolute mode wraps each ray's phase into the
    phase range; residual mode expresses the wave as a deviation from the nominal one and can
    only reach waves within the residual scales (the clip shows where it cannot).
    """
    mapping = env.unwrapped.action_mapping
    cfg = mapping.cfg
    n = mapping.n
    i = np.arange(n)
    amp = np.full(n, np.deg2rad(wave.amplitude_deg))
    phase = -i * np.deg2rad(wave.phase_lag_deg)
    freq = wave.frequency_hz
    if cfg.mode == "residual":
        nom = mapping.nominal
        a = np.concatenate([
            (amp - nom.amplitude) / max(np.deg2rad(cfg.residual_amplitude_deg), 1e-300),
            (phase - nom.phase) / max(np.deg2rad(cfg.residual_phase_deg), 1e-300),
            [(freq - nom.frequency) / max(cfg.residual_frequency_hz, 1e-300)],
        ])
    else:
        A, P, F = (np.deg2rad(cfg.amplitude_range_deg), np.deg2rad(cfg.phase_range_deg), np.asarray(cfg.frequency_range_hz, float))
        phase = P[0] + np.mod(phase - P[0], 2 * np.pi)
        phase = np.where(phase > P[1], phase - 2 * np.pi, phase)
        a = np.concatenate([
            2 * (amp - A[0]) / max(A[1] - A[0], 1e-300) - 1,
            2 * (phase - P[0]) / max(P[1] - P[0], 1e-300) - 1,
            [2 * (freq - F[0]) / max(F[1] - F[0], 1e-300) - 1],
        ])
    return np.clip(a, -1.0, 1.0).astype(np.float32)


class TravelingWave:
    """A fixed travelling wave run as the env's nominal gait (see the module docstring).

    Args:
        wave: the Wave; None: the env config's nominal gait (the paper's by default).
        name: label (default "traveling-wave").
    """

    def __init__(self, wave: Wave | None = None, name: str = "traveling-wave"):
        self.wave = wave
        self.name = name
        self._dim = None

    def env_overrides(self, env_config) -> dict:
        out: dict = {"action": {"mode": "residual"}}
        if self.wave is not None:
            w = self.wave
            lo, hi = env_config.action.frequency_range_hz
            out["gait"] = {"amplitude_deg": w.amplitude_deg, "phase_lag_deg": w.phase_lag_deg, "frequency_hz": w.frequency_hz}
            if not lo <= w.frequency_hz <= hi:  # the env requires the nominal gait within the range
                out["action"]["frequency_range_hz"] = [min(lo, w.frequency_hz), max(hi, w.frequency_hz)]
        return out

    def describe(self, env_config) -> str:
        return (self.wave or nominal_wave(env_config)).label()

    def reset(self, seed: int | None = None, action_space=None) -> None:
        self._dim = action_space.shape[0] if action_space is not None else self._dim

    def act(self, obs) -> np.ndarray:
        return np.zeros(self._dim, dtype=np.float32)


class RandomPolicy:
    """Uniform random actions over the full physical ranges (absolute mode), seeded per episode."""

    name = "random"

    def __init__(self):
        self._rng = None
        self._space = None

    def env_overrides(self, env_config) -> dict:
        return {"action": {"mode": "absolute"}}

    def describe(self, env_config) -> str:
        a = env_config.action
        return f"uniform: A {list(a.amplitude_range_deg)} deg, phase {list(a.phase_range_deg)} deg, f {list(a.frequency_range_hz)} Hz"

    def reset(self, seed: int | None = None, action_space=None) -> None:
        self._rng = np.random.default_rng(seed)
        self._space = action_space

    def act(self, obs) -> np.ndarray:
        low, high = self._space.low, self._space.high
        return self._rng.uniform(low, high).astype(np.float32)


class AgentPolicy:
    """A trained PPO run: deterministic actions of model.zip on observations normalised with the
    run's VecNormalize statistics (vecnormalize.pkl; none if the run trained without it).

    Args:
        model_path: the SB3 model .zip; vecnormalize_path: the pickled VecNormalize or None.
        name: label (default "ppo").
    """

    def __init__(self, model_path: str | Path, vecnormalize_path: str | Path | None, name: str = "ppo"):
        self.model_path = str(model_path)
        self.vecnormalize_path = None if vecnormalize_path is None else str(vecnormalize_path)
        self.name = name
        self._model = None
        self._norm = None

    def __getstate__(self):
        return {"model_path": self.model_path, "vecnormalize_path": self.vecnormalize_path, "name": self.name}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._model = None
        self._norm = None

    def env_overrides(self, env_config) -> dict:
        return {}

    def describe(self, env_config) -> str:
        return f"PPO {self.model_path}"

    def load(self) -> None:
        """Load the model and statistics (once per process and path)."""
        if self._model is not None:
            return
        key = (self.model_path, self.vecnormalize_path)
        if key not in _LOADED:
            from agents.models import load_model, load_vecnormalize

            _LOADED[key] = (load_model(self.model_path), load_vecnormalize(self.vecnormalize_path) if self.vecnormalize_path else None)
        self._model, self._norm = _LOADED[key]

    def reset(self, seed: int | None = None, action_space=None) -> None:
        self.load()

    def normalize(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        return obs if self._norm is None else self._norm.normalize_obs(obs)

    def act(self, obs) -> np.ndarray:
        action, _ = self._model.predict(self.normalize(obs), deterministic=True)
        return np.asarray(action, dtype=np.float32)
