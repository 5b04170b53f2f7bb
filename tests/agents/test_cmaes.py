"""CMA-ES baselines: the optimiser's seeding, the cache, and the gaits it finds rolled out again."""

import json

import numpy as np
import pytest

pytest.importorskip("cma", reason="CMA-ES needs the rl extra (pip install -e '.[rl]')")

from agents.cmaes import Optimisation, optimize, planned
from agents.config import CMAESConfig
from agents.parallel import LocalBackend
from fufgym.configuration import load


def test_ask_and_tell_find_the_optimum_of_a_bounded_quadratic():
    """Reference: the minimum of sum (x - c)^2 with c inside the box [-1, 1]^3 is at c; 60
    generations of 8 candidates get within 1e-3 of it (CMA-ES converges linearly here)."""
    config = load(CMAESConfig, {"generations": 60, "popsize": 8, "sigma0": 0.3})
    opt = Optimisation("quadratic", (0.0,), seed=0, fingerprint="")
    opt.start(np.zeros(3), config)
    centre = np.array([0.3, -0.5, 0.8])
    for g in range(60):
        xs = opt.ask()
        opt.tell(xs, [-float(np.sum((x - centre) ** 2)) for x in xs], g + 1, 0.0)
    assert np.max(np.abs(opt.best[1] - centre)) < 1e-3
    assert all(np.all(np.abs(x) <= 1.0) for x in xs)  # candidates stay in the action box


def test_an_optimisation_draws_the_same_candidates_whatever_else_uses_numpy():
    config = load(CMAESConfig, {"popsize": 4})
    a, b = Optimisation("a", (0.0,), 3, ""), Optimisation("b", (0.0,), 3, "")
    a.start(np.zeros(5), config)
    np.random.seed(123)
    np.random.rand(17)  # the global generator moves between the two starts and draws
    b.start(np.zeros(5), config)
    np.random.rand(5)
    assert np.array_equal(np.array(a.ask()), np.array(b.ask()))


def test_planned_optimisations():
    config = load(CMAESConfig, {"seeds": [0, 2], "friction": [0.3, 1.0]})
    assert [(n, s) for n, _, s in planned(config)] == [("robust", 0), ("oracle_mu0.3", 0), ("oracle_mu1", 0), ("robust", 2), ("oracle_mu0.3", 2), ("oracle_mu1", 2)]


class CountingBackend(LocalBackend):
    def __init__(self):
        super().__init__(1)
        self.episodes = 0

    def map(self, fn, items, **kwargs):
        items = list(items)
        self.episodes += len(items)
        return super().map(fn, items, **kwargs)


@pytest.fixture(scope="module")
def optimised(tmp_path_factory):
    """A tiny optimisation (4-step episodes, 2 generations of 3 candidates): robust over two mu and
    an oracle at one."""
    config = load(CMAESConfig, {"generations": 2, "popsize": 3, "robust_friction": [0.3, 0.8], "friction": [0.6], "episode_seed": 7})
    out = tmp_path_factory.mktemp("cma-es")
    backend = CountingBackend()
    results = optimize(config, env_config={"fidelity": "fast"}, max_episode_steps=4, out_dir=out, backend=backend, progress=False)
    return config, out, results, backend


@pytest.mark.slow  # the optimisation fixture: about 12 s
def test_results_record_the_budget_and_the_curve(optimised):
    config, out, results, backend = optimised
    assert backend.episodes == 2 * 3 * (2 + 1)  # generations x candidates x (robust's 2 mu + the oracle's 1)
    robust, oracle = results
    assert (robust["name"], oracle["name"]) == ("robust", "oracle_mu0.6")
    assert robust["episodes"] == 12 and oracle["episodes"] == 6 and robust["evaluations"] == 6
    assert [row["generation"] for row in robust["curve"]] == [1, 2]
    assert robust["best"]["reward"] == max(row["generation_best"] for row in robust["curve"])
    assert len(robust["best"]["action"]) == 11 and all(-1 <= x <= 1 for x in robust["best"]["action"])
    for name in ("curve.csv", "summary.md", "convergence.png", "runs/robust_seed0.json", "runs/oracle_mu0.6_seed0.json"):
        assert (out / name).is_file(), name


@pytest.mark.slow  # the optimisation fixture: about 12 s
def test_a_second_run_reads_the_cache_and_other_settings_do_not(optimised):
    config, out, results, _ = optimised
    again = CountingBackend()
    assert optimize(config, env_config={"fidelity": "fast"}, max_episode_steps=4, out_dir=out, backend=again, progress=False) == results
    assert again.episodes == 0
    other = CountingBackend()
    optimize(load(CMAESConfig, {"generations": 1, "popsize": 3, "robust_friction": [0.3, 0.8], "friction": [0.6], "episode_seed": 7, "targets": ["oracle"]}), env_config={"fidelity": "fast"}, max_episode_steps=4, out_dir=out / "other", backend=other, progress=False)
    assert other.episodes == 3


@pytest.mark.slow  # the optimisation fixture: about 12 s
def test_the_oracle_gait_rolled_out_again_gives_its_recorded_objective(optimised):
    """Reference: the optimiser's own record of its best candidate's objective (one episode at
    mu = 0.6 from seed 7). Rolled out again by fufgym's evaluation from the cached folder, the
    deterministic physics gives it again: relative tolerance 1e-12."""
    from agents.baselines import OptimizedGait
    from agents.evaluation import evaluate

    config, out, results, _ = optimised
    policy = OptimizedGait(out, "oracle")
    result = evaluate([policy], friction=[0.6], episodes=1, env_config={"fidelity": "fast"}, seed=7, max_episode_steps=4, progress=False)
    assert result.rows[0]["reward"] == pytest.approx(results[1]["best"]["reward"], rel=1e-12, abs=1e-15)
    assert result.rows[0]["gait"].startswith("A ")
    with pytest.raises(ValueError, match="optimised at: 0.6"):
        policy.for_friction(0.5)
    data = json.loads((out / "runs" / "oracle_mu0.6_seed0.json").read_text())
    assert data["friction"] == [0.6] and data["fingerprint"]
