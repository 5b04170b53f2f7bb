"""Aggregate scores over training seeds and episodes: interquartile mean and bootstrap intervals.

An RL result is a distribution over training seeds (the runs) and over the episodes each run is
evaluated on (here: randomised starts). Following the practice of reporting robust aggregates
with interval estimates (the interquartile mean, IQM, with a stratified bootstrap confidence
interval), a score table per friction coefficient is a (runs, episodes) array and:

    iqm(scores)                 mean of the middle 50 % of all scores (scipy's trim_mean, 25 % each side)
    bootstrap_ci(scores, ...)   95 % percentile interval of the IQM under a two-level bootstrap:
                                runs drawn with replacement, then each drawn run's episodes with
                                replacement (a deterministic baseline has one run: its episodes only)
    paired_difference(s, base)  a policy against a baseline on the same episodes: the mean of the
                                per-episode differences with the same bootstrap's interval

The bootstrap is seeded, so a table is reproducible to the last digit.
"""

from __future__ import annotations

import numpy as np

TRIM = 0.25  # the interquartile mean trims a quarter on each side
DEFAULT_RESAMPLES = 2000


def iqm(scores) -> float:
    """Interquartile mean of every entry of `scores` (any shape): the mean of the entries between
    the 25th and the 75th percentile (scipy.stats.trim_mean with 0.25; for fewer than 4 entries
    nothing is trimmed and it is the mean)."""
    x = np.asarray(scores, dtype=float).ravel()
    if x.size == 0:
        return float("nan")
    return float(_trimmed_means(x[None, :])[0])


def _trimmed_means(values: np.ndarray) -> np.ndarray:
    """Interquartile mean of each row of a (B, n) array: int(TRIM * n) entries cut from each end
    of the sorted row (scipy.stats.trim_mean's cut)."""
    n = values.shape[1]
    cut = int(TRIM * n)
    return np.sort(values, axis=1)[:, cut : n - cut].mean(axis=1)


def bootstrap_ci(scores, statistic=iqm, confidence: float = 0.95, resamples: int = DEFAULT_RESAMPLES, seed: int = 0) -> tuple[float, float]:
    """(low, high) percentile bootstrap interval of `statistic` over a (runs, episodes) score array.

    Each resample draws `runs` runs with replacement and, for each drawn run, its episodes with
    replacement, and applies `statistic` to the resampled (runs, episodes) array. Rows may have
    different lengths (a list of 1-D arrays). With one run and one episode the interval is that
    score. NaN scores are an error: a failed episode must be reported, not averaged away.
    """
    rows = score_rows(scores)
    if not rows:
        return float("nan"), float("nan")
    if any(not np.all(np.isfinite(r)) for r in rows):
        raise ValueError("bootstrap_ci: scores must be finite")
    rng = np.random.default_rng(seed)
    n_runs = len(rows)
    picked = rng.integers(0, n_runs, size=(resamples, n_runs))
    if statistic is iqm and len({r.size for r in rows}) == 1:  # vectorised: (B, runs, episodes) at once
        table = np.stack(rows)
        n_eps = table.shape[1]
        episodes = rng.integers(0, n_eps, size=(resamples, n_runs, n_eps))
        values = _trimmed_means(table[picked[:, :, None], episodes].reshape(resamples, -1))
    else:
        values = np.empty(resamples)
        for b in range(resamples):
            values[b] = statistic(np.concatenate([rows[i][rng.integers(0, rows[i].size, size=rows[i].size)] for i in picked[b]]))
    alpha = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(values, [alpha, 100.0 - alpha])
    return float(low), float(high)


def score_rows(scores) -> list[np.ndarray]:
    """The non-empty runs of `scores` as 1-D float arrays: a 2-D array's rows, a list's entries
    (of any lengths), or a 1-D array as one run."""
    if isinstance(scores, np.ndarray) and scores.dtype != object:
        scores = np.atleast_2d(scores.astype(float))
    rows = [np.asarray(r, dtype=float).ravel() for r in scores]
    return [r for r in rows if r.size]


def summarize(scores, confidence: float = 0.95, resamples: int = DEFAULT_RESAMPLES, seed: int = 0) -> dict:
    """{iqm, ci_low, ci_high, mean, runs, episodes} of a (runs, episodes) score array (rows may
    differ in length)."""
    rows = score_rows(scores)
    flat = np.concatenate(rows) if rows else np.array([])
    low, high = bootstrap_ci(rows, confidence=confidence, resamples=resamples, seed=seed)
    return {"iqm": iqm(flat), "ci_low": low, "ci_high": high, "mean": float(np.mean(flat)) if flat.size else float("nan"), "runs": len(rows), "episodes": int(flat.size)}


def paired_difference(scores, baseline, confidence: float = 0.95, resamples: int = DEFAULT_RESAMPLES, seed: int = 0) -> dict:
    """A policy's (runs, episodes) scores against a baseline's (episodes,) scores on the same
    episodes (episode k of every run met the baseline's episode k: the same start, the same
    course): {mean, ci_low, ci_high, better} of the differences score - baseline, the interval the
    two-level bootstrap of bootstrap_ci applied to their mean, `better` the share of (run,
    episode) pairs above the baseline. Pairing removes what the episodes share (a hard course is
    hard for both), so it resolves differences the two unpaired intervals cannot."""
    rows = score_rows(scores)
    base = np.asarray(baseline, dtype=float).ravel()
    if not rows or any(r.size != base.size for r in rows):
        raise ValueError(f"paired_difference: every run needs the baseline's {base.size} episodes, got {[r.size for r in rows]}")
    diffs = [r - base for r in rows]
    low, high = bootstrap_ci(diffs, statistic=np.mean, confidence=confidence, resamples=resamples, seed=seed)
    flat = np.concatenate(diffs)
    return {"mean": float(flat.mean()), "ci_low": low, "ci_high": high, "better": float(np.mean(flat > 0.0))}
