"""Interquartile mean and the stratified bootstrap interval (agents.statistics)."""

import numpy as np
import pytest
from scipy import stats

from agents.statistics import bootstrap_ci, iqm, summarize


def test_iqm_is_scipys_trimmed_mean():
    """Reference: scipy.stats.trim_mean(x, 0.25), the interquartile mean; tolerance 1e-12 relative."""
    rng = np.random.default_rng(3)
    for n in (1, 3, 4, 7, 25, 100):
        x = rng.normal(size=n)
        assert iqm(x) == pytest.approx(stats.trim_mean(x, 0.25), rel=1e-12, abs=1e-15)


def test_iqm_ignores_a_quarter_at_each_end():
    # 8 scores sorted -50, 1, 2, 3, 4, 5, 6, 100: the 2 lowest and 2 highest are cut, the mean of 2, 3, 4, 5 is 3.5 (by hand).
    assert iqm([100.0, 1, 2, 3, 4, 5, 6, -50]) == 3.5


def test_a_constant_score_has_a_zero_width_interval():
    assert bootstrap_ci(np.full((5, 3), 2.5)) == (2.5, 2.5)


def test_the_bootstrap_resamples_runs_not_only_episodes():
    """Two runs, each constant: an episode-only bootstrap would always give 5; drawing runs with
    replacement gives 0 (both draws the first run, probability 1/4), 5 or 10, so the 95 % interval
    is [0, 10] (by hand)."""
    low, high = bootstrap_ci([[0.0, 0.0, 0.0, 0.0], [10.0, 10.0, 10.0, 10.0]])
    assert (low, high) == (0.0, 10.0)


def test_ragged_runs_and_the_loop_agree_with_the_vectorised_path():
    """Rows of different lengths take the per-resample loop; with equal lengths the vectorised
    path. Both draw from the same generator in a different order, so the comparison is of the
    intervals' agreement as estimates: within 0.15 (their Monte Carlo error, about 0.03 at 2000
    resamples for these unit-variance scores, is smaller at the 4000 used here)."""
    rng = np.random.default_rng(1)
    table = rng.normal(size=(5, 6))
    vectorised = bootstrap_ci(table, resamples=4000)
    looped = bootstrap_ci(table, statistic=lambda x: iqm(x), resamples=4000)
    assert vectorised == pytest.approx(looped, abs=0.15)
    ragged = summarize([table[0], table[1, :4], table[2]])
    assert ragged["runs"] == 3 and ragged["episodes"] == 16 and ragged["ci_low"] <= ragged["iqm"] <= ragged["ci_high"]


def test_coverage_of_the_interval_on_normal_scores():
    """Of 200 tables of 5 runs x 5 episodes (run effects N(0, 1), episode noise N(0, 0.5)), the
    95 % interval holds the true centre 0 in 85-99 % of them: a percentile bootstrap over 5 runs
    covers a little below its nominal level (seeded: the count is fixed)."""
    rng = np.random.default_rng(7)
    hits = 0
    for k in range(200):
        table = rng.normal(size=(5, 1)) + 0.5 * rng.normal(size=(5, 5))
        low, high = bootstrap_ci(table, resamples=1000, seed=k)
        hits += low <= 0.0 <= high
    assert 170 <= hits <= 198


def test_the_interval_is_reproducible_and_rejects_nan():
    table = np.random.default_rng(0).normal(size=(3, 4))
    assert bootstrap_ci(table, seed=5) == bootstrap_ci(table, seed=5)
    with pytest.raises(ValueError, match="finite"):
        bootstrap_ci([[1.0, float("nan")]])


def test_paired_difference_resolves_what_the_episodes_share():
    """Two policies whose episodes vary a lot together (hard and easy courses) but differ by a
    constant 5: the unpaired intervals overlap, the paired difference is exactly 5 (every
    bootstrap resample too: its interval is [5, 5] to round-off) and every pair is better."""
    from agents.statistics import paired_difference

    courses = np.array([10.0, 200.0, 50.0, 400.0, 120.0, 30.0])
    policy = np.stack([courses + 5.0, courses + 5.0])
    low_p, _ = bootstrap_ci(policy)
    _, high_b = bootstrap_ci(courses[None, :])
    assert low_p < high_b and policy.mean() > courses.mean()  # unpaired: the intervals overlap
    d = paired_difference(policy, courses)
    assert d["mean"] == pytest.approx(5.0, rel=1e-12) and d["ci_low"] == pytest.approx(5.0, rel=1e-12) and d["ci_high"] == pytest.approx(5.0, rel=1e-12)
    assert d["better"] == 1.0
    with pytest.raises(ValueError, match="baseline's 6 episodes"):
        paired_difference(policy[:, :4], courses)
