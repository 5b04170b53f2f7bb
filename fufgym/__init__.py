"""fufgym: a Gymnasium environment for crawling gaits of a flexible undulatory fin robot.

Importing fufgym registers the environments with Gymnasium:

    import gymnasium as gym
    import fufgym  # noqa: F401
    env = gym.make("fufgym/FinCrawl-v0", fidelity="fast")

Registration is declarative (ENV_SPECS). So that `import fufgym` (and `fufgym --help`) stays
light, gymnasium is not imported here: if it is already imported the envs are registered at
once, otherwise a one-shot import hook registers them right after gymnasium's own import.
"""

import sys

__version__ = "0.1.0"

# (id, entry point, max_episode_steps): 50 control steps of 0.1 s = 5 s, five nominal 1 Hz periods.
ENV_SPECS = (
    ("fufgym/FinCrawl-v0", "fufgym.envs.fin_crawl:FinCrawlEnv", 50),
    ("fufgym/FinCrawlRail-v0", "fufgym.envs.fin_crawl:FinCrawlRailEnv", 50),
    ("fufgym/FinTerrain-v0", "fufgym.envs.fin_crawl:FinTerrainEnv", 50),
    ("fufgym/FinSwim-v0", "fufgym.envs.fin_swim:FinSwimEnv", 50),
    ("fufgym/FinAmphibious-v0", "fufgym.envs.fin_swim:FinAmphibiousEnv", 50),
)


def register_envs() -> None:
    """Register ENV_SPECS with gymnasium (idempotent)."""
    from gymnasium.envs.registration import register, registry

    for env_id, entry_point, max_steps in ENV_SPECS:
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)


class _RegisterAfterGymnasium:
    """A meta-path finder that lets the real finder load gymnasium, then registers the envs."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        import importlib.util

        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader
        exec_module = loader.exec_module

        def exec_and_register(module):
            exec_module(module)
            register_envs()

        class _Loader:
            def create_module(self, spec):
                return loader.create_module(spec)

            def exec_module(self, module):
                exec_and_register(module)

        spec.loader = _Loader()
        return spec


if "gymnasium" in sys.modules:
    register_envs()
elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterAfterGymnasium())
