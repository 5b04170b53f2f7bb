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
- FixedGait: one absolute action (per-ray amplitude and phase, common frequency) held for the
  whole episode: the open-loop gaits CMA-ES finds (agents.cmaes; OptimizedGait reads them from
  the optimiser's results folder, one gait for all mu or one per mu).
- AgentPolicy: a trained run (model.zip + vecnormalize.pkl), deterministic actions.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BASELINES = ("traveling-wave", "random", "grid-search", "cma-es-robust", "cma-es-oracle")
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
    only reach waves within the residual scales (the clip shows where it cannot); its deviation
    is from the residual centre (the nominal wave unless action.residual_center says otherwise).
    """
    mapping = env.unwrapped.action_mapping
    cfg = mapping.cfg
    n = mapping.n
    i = np.arange(n)
    amp = np.full(n, np.deg2rad(wave.amplitude_deg))
    phase = -i * np.deg2rad(wave.phase_lag_deg)
    freq = wave.frequency_hz
    if cfg.mode == "residual":
        nom = mapping.center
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


class FixedGait:
    """One absolute action held for the whole episode (action.mode = absolute).

    The episode starts on the env's nominal gait like every other policy; the first step's
    command moves the rays to this gait through the env's rate-limited transition.

    Args:
        action: the (2N+1,) absolute action in [-1, 1].
        name: label; source: where it came from (shown in the tables' gait column).
    """

    def __init__(self, action, name: str = "fixed-gait", source: str = ""):
        self.action = tuple(float(x) for x in action)
        self.name = name
        self.source = source

    def env_overrides(self, env_config) -> dict:
        return {"action": {"mode": "absolute"}}

    def describe(self, env_config) -> str:
        return gait_label(self.action, env_config) + (f" ({self.source})" if self.source else "")

    def reset(self, seed: int | None = None, action_space=None) -> None:
        if action_space is not None and action_space.shape[0] != len(self.action):
            raise ValueError(f"{self.name}: the gait has {len(self.action)} values, the env's action {action_space.shape[0]}")

    def act(self, obs) -> np.ndarray:
        return np.asarray(self.action, dtype=np.float32)


def absolute_gait(action, env_config) -> dict:
    """The ray commands of an absolute action: {amplitude_deg: (N,), phase_deg: (N,), frequency_hz}."""
    from fufgym.envs.config import load_config
    from fufgym.envs.task import ActionMapping

    cfg = load_config(env_config, action={"mode": "absolute"})
    commands = ActionMapping(cfg.scene.n_rays, cfg.action, cfg.gait).commands(np.asarray(action, float))
    return {"amplitude_deg": np.rad2deg(commands.amplitude), "phase_deg": np.rad2deg(commands.phase), "frequency_hz": float(commands.frequency)}


def gait_label(action, env_config) -> str:
    """A short description of an absolute action's gait: amplitudes, the mean phase lag between
    neighbouring rays (wrapped to (-180, 180]) and the frequency."""
    g = absolute_gait(action, env_config)
    lags = -np.diff(g["phase_deg"])
    lags = (lags + 180.0) % 360.0 - 180.0
    amp = g["amplitude_deg"]
    return f"A {amp.min():.0f}-{amp.max():.0f}° / lag {lags.mean():.0f}° / {g['frequency_hz']:.2f}Hz"


class OptimizedGait:
    """The CMA-ES gaits of an optimiser's results folder (agents.cmaes): `robust` (one gait for
    every mu) or `oracle` (the gait optimised at the episode's mu; a mu it was not optimised at
    is an error). `seed` picks one optimiser seed; None takes, per target, the seed with the
    best objective (the usual best-of-restarts).

    The evaluation asks `for_friction(mu)` for the policy of each coefficient.
    """

    def __init__(self, folder, target: str, seed: int | None = None, name: str | None = None):
        self.folder = str(folder)
        self.target = target
        self.seed = seed
        self.name = name or f"cma-es-{target}"
        self.results = load_cma_es_results(folder, target, seed)

    def env_overrides(self, env_config) -> dict:
        return {"action": {"mode": "absolute"}}

    def describe(self, env_config) -> str:
        return f"CMA-ES {self.target}"

    def for_friction(self, mu: float) -> FixedGait:
        result = pick_cma_es_result(self.results, self.target, mu)
        return FixedGait(result["best"]["action"], name=self.name, source=f"seed {result['seed']}, {result['evaluations']} evaluations")


def load_cma_es_results(folder, target: str, seed: int | None = None) -> list[dict]:
    """The CMA-ES results of one target ("robust" or "oracle"; every mu) in a results folder
    (agents.cmaes writes them to FOLDER/runs/*.json), optionally of one seed; FileNotFoundError
    says what is missing and how to make it."""
    runs = Path(folder) / "runs"
    found = []
    for path in sorted(runs.glob("*.json")) if runs.is_dir() else []:
        data = json.loads(path.read_text())
        if data.get("target") == target and (seed is None or data.get("seed") == seed):
            found.append(data)
    if not found:
        which = f"target {target!r}" + ("" if seed is None else f", seed {seed}")
        raise FileNotFoundError(f"{folder} holds no CMA-ES result of {which}; make it with: fufgym optimize --targets {target} --out {folder}")
    return found


def pick_cma_es_result(results: list[dict], target: str, mu: float) -> dict:
    """The result to roll out at `mu`: robust, the best objective over the seeds; oracle, the
    best over the seeds of those optimised at mu (ValueError naming the available mu if none)."""
    if target == "oracle":
        at = [r for r in results if len(r["friction"]) == 1 and abs(r["friction"][0] - mu) < 1e-9]
        if not at:
            have = sorted({r["friction"][0] for r in results})
            raise ValueError(f"no CMA-ES oracle gait was optimised at mu = {mu:g}; optimised at: {', '.join(f'{m:g}' for m in have)}")
        results = at
    return max(results, key=lambda r: r["best"]["reward"])


class AgentPolicy:
    """A trained PPO run: deterministic actions of model.zip on observations normalised with the
    run's VecNormalize statistics (vecnormalize.pkl; none if the run trained without it).

    Args:
        model_path: the SB3 model .zip; vecnormalize_path: the pickled VecNormalize or None.
        name: label (default "ppo").
        env: env overrides the run trained with beyond the evaluation env (EnvConfig keys), e.g.
            its action's residual_center; {} when it trained in the evaluation env's action space.
    """

    def __init__(self, model_path: str | Path, vecnormalize_path: str | Path | None, name: str = "ppo", env: dict | None = None):
        self.model_path = str(model_path)
        self.vecnormalize_path = None if vecnormalize_path is None else str(vecnormalize_path)
        self.name = name
        self.env = dict(env or {})
        self._model = None
        self._norm = None

    def __getstate__(self):
        return {"model_path": self.model_path, "vecnormalize_path": self.vecnormalize_path, "name": self.name, "env": self.env}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.__dict__.setdefault("env", {})
        self._model = None
        self._norm = None

    def env_overrides(self, env_config) -> dict:
        return self.env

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
