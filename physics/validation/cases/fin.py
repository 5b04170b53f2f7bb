"""Validation cases of the fin: formation and the energy balance of the driven fin (docs/validation.md)."""

from __future__ import annotations

import numpy as np

from physics.effects.springs import MassDamping
from physics.fin import Fin, FinSpec
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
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


def energy_balance_run(seconds: float = 1.0, h: float = 1e-3, alpha: float = 10.0, rho_inf: float = 0.9):
    """Drive the fin in air (1 Hz, 30 deg, ramp over half a period) with mass damping alpha [1/s]
    from its formed rest state; returns histories t, actuator power, damping power [W] and the
    mechanical energy (kinetic + strain + gravity) [J]."""
    spec = FinSpec(n_per_bay=4, frequency=1.0, amplitude=30.0, ramp_periods=0.5)
    fin = Fin(spec, extra_effects=[lambda f: MassDamping([f.plate], alpha)])
    q0 = fin.form(0.0)  # the ramp starts the rays at theta = b = 0
    integ = GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=rho_inf, h_max=h, h_min=h / 512, rtol=1e-9, atol=1e-11, max_iterations=30))
    state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=h)
    rows = []

    def record(st):
        m = fin.measure(st)
        rows.append((st.t, float(np.sum(m["ray_power"])), m["mass-damping/power"], m["kinetic_energy"] + m["strain_energy"] + m["gravity_energy"]))

    record(state)
    integ.advance(state, seconds, on_step=record)
    data = np.array(rows)
    return data[:, 0], data[:, 1], data[:, 2], data[:, 3]


def _trapezoid(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


@register(
    "energy-balance",
    "driven fin in air with mass damping (alpha 10/s), 1 s at 1 Hz, rho_inf 0.9, h 1 ms: actuator work = "
    "change of kinetic + strain + gravity energy + damped energy",
    "energy conservation of the continuous system; tolerance 1 % of the actuator work (trapezoidal power "
    "integrals; rho_inf = 0.9's numerical dissipation is inside it)",
)
def energy_balance() -> list[Metric]:
    t, actuator, damping, mechanical = energy_balance_run()
    work = _trapezoid(actuator, t)
    damped = _trapezoid(damping, t)
    stored = mechanical[-1] - mechanical[0]
    return [
        Metric.relative("actuator work [J] vs stored + damped energy", work, stored + damped, 0.01),
        Metric.at_least("damped energy [J] > 0", damped, 1e-12),
    ]
