"""Validation cases of the fin: its formation (issue 3)."""

from __future__ import annotations

import numpy as np

from physics.fin import Fin, FinSpec
from physics.validation.registry import Metric, register

FORMATION_AMPLITUDES = (0.0, 10.0, 20.0, 30.0, 40.0)


@register(
    "fin-formation",
    "formation of the paper-like fin at amplitudes 0..40 deg (one wave) and of a 1.5-wave sector at 30 deg",
    "robustness: each formation converges (ConvergenceError otherwise) with a finite state; heights reported",
)
def fin_formation() -> list[Metric]:
    out = []
    fin = Fin(FinSpec())
    H = fin.spec.base_height
    for A in FORMATION_AMPLITUDES:
        q = fin.form(A)
        edge = fin.outer_edge(q)
        finite = float(np.all(np.isfinite(q)))
        out.append(Metric.at_least(f"A={A:.0f} deg: converged, finite state (1 = yes)", finite, 1.0))
        # Reported quantity: the outer edge's height range. Geometric sanity bounds: no point of the
        # fin is farther than its width from the base line, and the outer edge spans at least the
        # heights of the chuck tips (2 l_c sin A for rays at 0, -A, 0, A, 0), which the stiff
        # clamped part of the fin reaches exactly.
        out.append(Metric.bound(f"A={A:.0f} deg: outer edge max |z - H| [m] (<= width)", float(np.abs(edge[:, 2] - H).max()), fin.spec.width))
        out.append(Metric.at_least(f"A={A:.0f} deg: outer edge z range [m] (>= chuck-tip range 2 l_c sin A)", float(np.ptp(edge[:, 2])), 2 * fin.spec.chuck_length * np.sin(np.deg2rad(A))))
    wavy = Fin(FinSpec(waves=1.5, phase_lag=135.0, n_per_bay=4))
    q = wavy.form(30.0)
    edge = wavy.outer_edge(q)
    out.append(Metric.at_least("1.5 waves (Phi = %.1f deg), A=30: converged, finite (1 = yes)" % np.rad2deg(wavy.phi), float(np.all(np.isfinite(q))), 1.0))
    return out
