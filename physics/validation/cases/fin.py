"""Validation cases of the fin: formation and the energy balance of the driven fin (issue 3)."""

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
        # Reported quantity: the outer edge's height range; it must span the rays' reach at least
        # (w sin A below and above the base for A > 0) and stay within the fin width of the base.
        out.append(Metric.bound(f"A={A:.0f} deg: outer edge max |z - H| [m] (<= width)", float(np.abs(edge[:, 2] - H).max()), fin.spec.width))
        out.append(Metric.at_least(f"A={A:.0f} deg: outer edge z range [m] (>= ray reach 2 w sin A - 1 cm)", float(np.ptp(edge[:, 2])), 2 * fin.spec.width * np.sin(np.deg2rad(A)) - 0.01))
    wavy = Fin(FinSpec(waves=1.5, phase_lag=135.0, n_per_bay=4))
    q = wavy.form(30.0)
    edge = wavy.outer_edge(q)
    out.append(Metric.at_least("1.5 waves (Phi = %.1f deg), A=30: converged, finite (1 = yes)" % np.rad2deg(wavy.phi), float(np.all(np.isfinite(q))), 1.0))
    return out


def energy_balance_run(spec: FinSpec | None = None, seconds: float = 1.0, h: float = 2e-3, alpha: float = 2.0, rho_inf: float = 1.0):
    """Drive the fin in air with mass damping from its formed rest state.

    Returns a dict of histories: t, actuator power (sum over rays) [W], damping power [W],
    kinetic, strain and gravity energy [J].
    """
    spec = spec or FinSpec(n_per_bay=2, frequency=1.0, amplitude=30.0, ramp_periods=0.5)
    fin = Fin(spec, extra_effects=[lambda f: MassDamping([f.plate], alpha)])
    q0 = fin.form(0.0)  # the ramp starts the rays at theta = b = 0
    integ = GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=rho_inf, h_max=h, h_min=h / 64, rtol=1e-10, atol=1e-12))
    state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=h)
    rows = []

    def record(st):
        m = fin.measure(st)
        rows.append((st.t, float(np.sum(m["ray_power"])), m["mass-damping/power"], m["kinetic_energy"], m["strain_energy"], m["gravity_energy"]))

    record(state)
    integ.advance(state, seconds, on_step=record)
    data = np.array(rows)
    return {k: data[:, i] for i, k in enumerate(("t", "actuator_power", "damping_power", "kinetic", "strain", "gravity"))}


def _trapezoid(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


@register(
    "energy-balance",
    "driven fin in air with mass damping, 1 s at 1 Hz: actuator work = change of kinetic + strain + gravity energy + damped energy",
    "energy conservation (exact for the continuous system); tolerance 1 % of the actuator work (trapezoidal power integrals)",
)
def energy_balance() -> list[Metric]:
    d = energy_balance_run()
    work = _trapezoid(d["actuator_power"], d["t"])
    damped = _trapezoid(d["damping_power"], d["t"])
    stored = (d["kinetic"][-1] - d["kinetic"][0]) + (d["strain"][-1] - d["strain"][0]) + (d["gravity"][-1] - d["gravity"][0])
    return [
        Metric.relative("actuator work [J] vs stored + damped energy", work, stored + damped, 0.01),
        Metric.at_least("damped energy [J] > 0", damped, 1e-12),
    ]
