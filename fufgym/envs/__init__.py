"""The Gymnasium environments of the crawling fin (registered on `import fufgym`):

    fufgym/FinCrawl-v0       FinCrawlEnv: tethered fin, reward from thrust
    fufgym/FinCrawlRail-v0   FinCrawlRailEnv: fin on a free carriage, reward from forward speed

Configs: fufgym.envs.config (EnvConfig, load_config, FIDELITY_PRESETS); the task pieces:
fufgym.envs.task; vector envs with one thread per worker: fufgym.envs.vector.
"""

from fufgym.envs.config import FIDELITY_PRESETS, ConfigError, EnvConfig, Fidelity, load_config
from fufgym.envs.fin_crawl import FinCrawlEnv, FinCrawlRailEnv

__all__ = ["FIDELITY_PRESETS", "ConfigError", "EnvConfig", "Fidelity", "FinCrawlEnv", "FinCrawlRailEnv", "load_config"]
