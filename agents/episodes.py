"""Episode metrics from the env's info dicts, shared by training curves and evaluation.

Per episode (all from named info keys of fufgym's envs, see fufgym/envs/fin_crawl.py):

    steps, time [s]         control steps taken and the physics time reached
    friction                the episode's mu
    thrust [N]              mean over the steps of info["thrust"] (each the time mean of the X
                            friction force over one control step; the steps have equal length,
                            so this is the episode's time mean)
    speed [m/s]             rail env only: carriage distance / time
    positive_work [J]       sum of info["positive_work"] (actuators' positive work)
    mean_positive_power [W] positive_work / time
    thrust_per_power [N/W]  thrust / mean_positive_power (rail: speed_per_power [m/s/W])
    reward                  the episode return (sum of rewards)
    reward_terms            {term: sum over the steps} (they sum to `reward`)
    physics_error           None, or the message of the step that ended the episode early
"""

from __future__ import annotations

import math

import gymnasium as gym

METRIC_KEYS = ("steps", "time", "friction", "thrust", "positive_work", "mean_positive_power", "thrust_per_power", "reward")
RAIL_METRIC_KEYS = ("speed", "speed_per_power")


class EpisodeAccumulator:
    """Sums one episode's per-step info into the metrics above."""

    def __init__(self, rail: bool):
        self.rail = rail
        self.steps = 0
        self.reward = 0.0
        self.thrust_sum = 0.0
        self.work = 0.0
        self.distance = 0.0
        self.terms: dict = {}
        self.time = 0.0
        self.friction = float("nan")
        self.physics_error = None

    def reset(self, info: dict) -> None:
        self.friction = float(info.get("friction", float("nan")))
        self.time = float(info.get("time", 0.0))
        self._t0 = self.time

    def add(self, reward: float, info: dict) -> None:
        self.reward += float(reward)
        for name, value in info.get("reward_terms", {}).items():
            self.terms[name] = self.terms.get(name, 0.0) + float(value)
        if "physics_error" in info:
            self.physics_error = str(info["physics_error"])
            return
        self.steps += 1
        self.thrust_sum += float(info["thrust"])
        self.work += float(info["positive_work"])
        self.distance += float(info.get("distance", 0.0))
        self.time = float(info["time"])
        self.friction = float(info.get("friction", self.friction))

    def result(self) -> dict:
        duration = self.time - getattr(self, "_t0", 0.0)
        power = self.work / duration if duration > 0 else float("nan")
        thrust = self.thrust_sum / self.steps if self.steps else float("nan")
        out = {
            "steps": self.steps,
            "time": self.time,
            "friction": self.friction,
            "thrust": thrust,
            "positive_work": self.work,
            "mean_positive_power": power,
            "thrust_per_power": thrust / power if power and math.isfinite(power) and power > 0 else float("nan"),
            "reward": self.reward,
            "reward_terms": dict(self.terms),
            "physics_error": self.physics_error,
        }
        if self.rail:
            speed = self.distance / duration if duration > 0 else float("nan")
            out["speed"] = speed
            out["speed_per_power"] = speed / power if power and math.isfinite(power) and power > 0 else float("nan")
        return out


class EpisodeMetrics(gym.Wrapper):
    """Adds info["episode_metrics"] (EpisodeAccumulator.result()) on the step that ends an episode.

    Put it outside the TimeLimit (gym.make adds that), so that truncation by the time limit is seen.
    """

    def __init__(self, env):
        super().__init__(env)
        self._acc = EpisodeAccumulator(rail=bool(getattr(env.unwrapped, "rail", False)))

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._acc = EpisodeAccumulator(rail=bool(getattr(self.env.unwrapped, "rail", False)))
        self._acc.reset(info)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._acc.add(reward, info)
        if terminated or truncated:
            info = dict(info, episode_metrics=self._acc.result())
        return obs, reward, terminated, truncated, info


def ci95_half_width(values) -> float:
    """Half-width of the 95 % confidence interval of the mean of `values` (Student's t; NaN for
    fewer than two values)."""
    import numpy as np
    from scipy import stats

    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size))


def mean_metrics(episodes: list[dict]) -> dict:
    """Means over episodes' metrics, with the standard deviation (`_std`) and the 95 % confidence
    interval's half-width of the mean (`_ci95`) of thrust, speed and reward."""
    import numpy as np

    if not episodes:
        return {}
    out: dict = {"episodes": len(episodes)}
    keys = [k for k in episodes[0] if isinstance(episodes[0][k], (int, float)) and not isinstance(episodes[0][k], bool)]
    for k in keys:
        values = np.array([float(e[k]) for e in episodes])
        out[k] = float(np.mean(values))
        if k in ("thrust", "speed", "reward"):
            out[f"{k}_std"] = float(np.std(values))
            out[f"{k}_ci95"] = ci95_half_width(values)
    terms = list(episodes[0].get("reward_terms", {}))
    out["reward_terms"] = {t: float(np.mean([e["reward_terms"].get(t, 0.0) for e in episodes])) for t in terms}
    out["physics_errors"] = sum(1 for e in episodes if e.get("physics_error"))
    return out
