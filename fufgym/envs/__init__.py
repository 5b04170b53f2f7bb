"""The Gymnasium environments of the crawling fin (registered on `import fufgym`):

    fufgym/FinCrawl-v0       FinCrawlEnv: tethered fin, reward from thrust
    fufgym/FinCrawlRail-v0   FinCrawlRailEnv: fin on a free carriage, reward from forward speed
    fufgym/FinTerrain-v0     FinTerrainEnv: the rail over a course of friction strips, rough ground, ramps and soft soil
    fufgym/FinSwim-v0        FinSwimEnv: the fin in deep water on the carriage (or tethered)
    fufgym/FinAmphibious-v0  FinAmphibiousEnv: from water up a beach onto land

Configs: fufgym.envs.config (EnvConfig, load_config, FIDELITY_PRESETS); the task pieces:
fufgym.envs.task; vector envs with one thread per worker: fufgym.envs.vector.
"""

from fufgym.envs.config import FIDELITY_PRESETS, ConfigError, EnvConfig, Fidelity, load_config
from fufgym.envs.fin_crawl import FinCrawlEnv, FinCrawlRailEnv, FinTerrainEnv
from fufgym.envs.fin_swim import FinAmphibiousEnv, FinSwimEnv



def env_class_for(config: EnvConfig) -> type:
    """The env class a config's sections select: swim -> FinSwimEnv, amphibious ->
    FinAmphibiousEnv, terrain -> FinTerrainEnv, rail -> FinCrawlRailEnv, none -> FinCrawlEnv
    (what `fufgym simulate --config` runs)."""
    if config.swim is not None:
        return FinSwimEnv
    if config.amphibious is not None:
        return FinAmphibiousEnv
    if config.terrain is not None:
        return FinTerrainEnv
    return FinCrawlRailEnv if config.rail is not None else FinCrawlEnv


__all__ = ["FIDELITY_PRESETS", "ConfigError", "EnvConfig", "Fidelity", "FinAmphibiousEnv", "FinCrawlEnv", "FinCrawlRailEnv", "FinSwimEnv", "FinTerrainEnv", "env_class_for", "load_config"]
