"""Validation cases of the calibrated rig against the paper's reported crawl.

They run the crawl experiment as configured (configs/experiments/crawl.yaml: the paper-rig scene,
the paper's gait, the experiment's mesh and solver settings) and compare with
fufgym.calibration.paper. They live in the fufgym layer, not in physics.validation, because the
rig is a scene of fufgym's configs; importing this module registers them in the same registry
`fufgym validate` and the tests run.
"""

from __future__ import annotations

import functools

import numpy as np

from fufgym.calibration.paper import PAPER_THRUST_MODEL, THRUST_TOLERANCE, crawl_shape, friction_trend
from physics.validation.registry import Metric, register

TREND_FRICTIONS = (0.2, 0.6, 1.0)


def _scene_friction() -> float:
    from fufgym.experiments.contact import friction_of, load_config

    return friction_of(load_config("crawl"))[0]


@functools.lru_cache(maxsize=4)
def _crawl(mu: float) -> tuple[dict, object]:
    """(crawl_summary, CrawlShape) of configs/experiments/crawl.yaml at mu, run once per process
    and mu."""
    from fufgym.experiments.contact import crawl_summary, load_config, simulate_crawl, with_friction

    run = simulate_crawl(with_friction(load_config("crawl"), mu), progress=False)
    summary = crawl_summary(run)
    shape = crawl_shape(run["t"], run["marker_M"], run["in_contact_M"], run["friction"][:, 0], run["fin"].spec.frequency, summary["wave_direction_x"])
    return summary, shape


@register(
    "paper-crawl-thrust",
    "the calibrated rig (paper-rig) crawling with the paper's gait (30 deg, 90 deg lag, 0.125 Hz, mu 0.6): "
    "mean longitudinal friction force over the last full cycle",
    "the paper's model, 1.8856 N (its experiment: 1.8185 N); tolerance 3 % (docs/calibration.md)",
)
def paper_crawl_thrust() -> list[Metric]:
    summary, shape = _crawl(_scene_friction())
    return [
        Metric.relative("mean thrust over the last cycle [N]", summary["mean_thrust_N"], PAPER_THRUST_MODEL, THRUST_TOLERANCE),
        Metric.at_least("thrust along the travelling wave (1 = yes)", float(summary["thrust_along_wave"]), 1.0),
    ]


@register(
    "paper-figure-eight",
    "the calibrated rig's crawl: marker M's path in XZ over the last cycle",
    "the paper's figure 8: M's X motion dominated by 2 f, the path crossing itself, the lower (contact) "
    "lobe wider than the upper; while in contact M moves against the wave",
    known_failure=(
        "the calibrated rig's marker M never reaches the ground: a fin stiff enough for the paper's thrust, on chucks "
        "that may not press into the floor (base >= 32 mm), lifts M off it, so M's X motion has f and 2 f about "
        "equal (3.07 and 3.02 mm) and its lower lobe is the narrower (8.7 against 13.6 mm); no rig of the map or "
        "the sensitivity traced the figure 8 (docs/calibration.md, section 5)"
    ),
)
def paper_figure_eight() -> list[Metric]:
    _, shape = _crawl(_scene_friction())
    return [
        Metric.absolute("dominant harmonic of M's X motion [multiples of f]", shape.dominant_harmonic, 2, 0),
        Metric.at_least("self-crossings of M's XZ path", shape.crossings, 1),
        Metric.at_least("lower lobe width / upper lobe width", shape.lower_lobe_width / max(shape.upper_lobe_width, 1e-12), 1.0 + 1e-9),
        Metric.at_least("share of M's contact time moving against the wave", shape.contact_sliding_back, 0.5),
    ]


@register(
    "paper-friction-trend",
    f"the calibrated rig's crawl at mu = {', '.join(map(str, TREND_FRICTIONS))}: mean thrust and mean contact area",
    "the paper's mu study: the thrust rises with mu while the contact area changes much less "
    "(relative span (max - min)/mean of the area below that of the thrust)",
)
def paper_friction_trend() -> list[Metric]:
    runs = [_crawl(mu)[0] for mu in TREND_FRICTIONS]
    trend = friction_trend(np.array(TREND_FRICTIONS), np.array([r["mean_thrust_N"] for r in runs]), np.array([r["mean_contact_area_m2"] for r in runs]))
    return [
        Metric.at_least("thrust rises at every step of mu (1 = yes)", float(trend["thrust_rises"]), 1.0),
        Metric.bound("contact-area span / thrust span", trend["area_span"] / trend["thrust_span"], 1.0),
    ]
