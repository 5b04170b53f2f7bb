"""The water environments of the fin (physics.effects.fluid: resistive drag and buoyancy).

FinSwimEnv (fufgym/FinSwim-v0): the fin in deep water, no ground (the scene computes no contact),
on the rail carriage: reward from the swimming speed along swim.direction_x minus the energy
term; with swim.tethered the base is fixed and the reward counts the water's thrust instead.
FinAmphibiousEnv (fufgym/FinAmphibious-v0): a beach: the ground rises toward +X at
scene.slope_deg and the horizontal free surface meets it at amphibious.shoreline_x; the fin
starts under water and the reward is its progress up the slope (carriage speed along +X).

The same travelling wave swims and crawls in opposite directions: the water's thrust points
against the wave's travel (the nominal wave runs toward +X: it swims toward -X), the ground's
friction along it (the nominal wave crawls toward +X). On the beach a policy has to change its
wave where the fin leaves the water.

Both add wetted_fraction to the observation and water_force (3,) [N] (the water's force on the
fin after the step: drag and buoyancy) and wetted_fraction to info. Added mass is not modelled.
"""

from __future__ import annotations

import math

import numpy as np

from fufgym.configuration import ConfigError
from fufgym.envs.config import EnvConfig, load_config
from fufgym.envs.fin_crawl import FinCrawlEnv, FinCrawlRailEnv
from fufgym.envs.simulation import water_surface


class _WaterEnv:
    """What both water envs add to a crawl env: their config sections filled in and the
    recorder that draws the water (fufgym.envs.water_recording)."""

    water = True

    def _fill_sections(self, cfg: EnvConfig, *names: str) -> EnvConfig:
        """cfg with each named section at its defaults where it is null."""
        for name in names:
            if getattr(cfg, name) is None:
                cfg = load_config(cfg, **{name: {}})
        return cfg

    @classmethod
    def recorder_class(cls):
        from fufgym.envs.water_recording import WaterRecorder

        return WaterRecorder


class FinSwimEnv(_WaterEnv, FinCrawlEnv):
    """The fin under water, off any ground, on the rail carriage (swim.tethered: false, the
    default) or with its base fixed (swim.tethered: true).

    Rail: reward = speed_weight * (carriage speed along swim.direction_x) - energy - smoothness;
    info["speed"] and info["distance"] count along that direction, info["carriage_position"] is
    the carriage's X. Tethered: reward = thrust_weight * (the water's mean force along
    swim.direction_x). There is no ground: no friction option, no contact entries in the
    observation or info. render_mode "rerun" (the water surface drawn when it has one) or
    "rgb_array" (the floor drawn as water).
    """

    metadata = {"render_modes": ["rerun", "rgb_array"], "render_fps": 10}
    rail = True
    ground = False
    wet_sections = ("water", "swim")

    def _settle_config(self, cfg: EnvConfig) -> EnvConfig:
        cfg = self._fill_sections(cfg, "water", "swim")
        self.rail = not cfg.swim.tethered
        if cfg.swim.tethered and cfg.rail is not None:
            raise ValueError("swim.tethered: true holds the base fixed and takes no rail config (rail: null)")
        return super()._settle_config(cfg)

    def _forward(self, x_value: float) -> float:
        return self.config.swim.direction_x * x_value


class FinAmphibiousEnv(_WaterEnv, FinCrawlRailEnv):
    """The fin on the rail carriage on a beach: from under water up the slope onto land.

    The rig's frame tilts with the ground (scene.slope_deg > 0, gravity (-sin, 0, -cos) g, the
    ground z = 0): the horizontal free surface is the tilted plane up . x = shoreline_x sin(slope)
    with up = (sin slope, 0, cos slope), so a point is wetted where it lies below it. At reset the
    fin lies wholly under water (a ConfigError at reset says when the shoreline is too close for
    that). Reward: the rail env's (forward speed along +X up the slope, minus energy and
    smoothness). The registered episode is 50 steps (5 s), a few centimetres of crawling: pass
    max_episode_steps to gymnasium.make for episodes that reach the shore.
    """

    wet_sections = ("water", "amphibious")
    # The default beach, beneath a given config (configs/env/fin_amphibious.yaml states the same
    # values): a 15 deg slope the nominal wave climbs, and a light carriage (its weight along the
    # slope, (m + m_fin) g sin(slope), is what the fin's grip on the ground has to hold).
    env_defaults = {"scene": {"slope_deg": 15.0}, "rail": {"carriage_mass": 0.2}}

    def _settle_config(self, cfg: EnvConfig) -> EnvConfig:
        cfg = self._fill_sections(cfg, "water", "amphibious")
        if cfg.water.level is not None:
            raise ConfigError(f"water.level = {cfg.water.level!r} is invalid in fufgym/FinAmphibious-v0; allowed values: null (amphibious.shoreline_x places the free surface)")
        if not cfg.scene.slope_deg > 0:
            raise ConfigError(f"scene.slope_deg = {cfg.scene.slope_deg!r} is invalid in fufgym/FinAmphibious-v0; allowed values: a slope in (0, 45] deg (the beach rises toward +X)")
        if not cfg.amphibious.shoreline_x > cfg.scene.base_length:
            raise ConfigError(f"amphibious.shoreline_x = {cfg.amphibious.shoreline_x!r} is invalid; allowed values: a position beyond the fin's front end, > scene.base_length = {cfg.scene.base_length!r} m (the fin starts under water)")
        return super()._settle_config(cfg)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        if info["wetted_fraction"] < 1.0:
            level, up = water_surface(self.config)
            highest = float(np.max(self.sim.model.plate_positions(self.sim.state) @ np.asarray(up)))
            raise ConfigError(
                f"amphibious.shoreline_x = {self.config.amphibious.shoreline_x!r} m leaves {1.0 - info['wetted_fraction']:.0%} of the fin out of the water at reset "
                f"(the surface lies {level:.4g} m up, the fin reaches {highest:.4g} m); allowed values: a shoreline beyond "
                f"{highest / math.sin(math.radians(self.config.scene.slope_deg)):.4g} m"
            )
        return obs, info
