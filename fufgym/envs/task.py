"""The task layer: actions to ray commands, the observation layout, and the reward terms.

Nothing here integrates physics; the env feeds these with named measurements.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from physics.rays import RayCommands

from fufgym.envs.config import ActionConfig, EnvConfig, GaitConfig


# ---- actions ------------------------------------------------------------------------------------
def is_real_number(value) -> bool:
    """True for an int or float (Python or numpy, or a 0-d numeric array); False for bools,
    strings, complex numbers and anything else, which numpy would silently convert."""
    if isinstance(value, np.ndarray) and value.shape == ():
        return value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def real_array(values, what: str) -> np.ndarray:
    """`values` as a float64 array if every entry is a real number (is_real_number), else a
    ValueError naming `what` and the first offending entry. Numeric arrays pass unchecked."""
    if isinstance(values, np.ndarray) and values.dtype.kind in "iuf":
        return values.astype(np.float64)
    entries = np.asarray(values, dtype=object)
    for x in entries.ravel():
        if not is_real_number(x):
            raise ValueError(f"{what} must hold real numbers (int or float), got {type(x).__name__} {x!r}")
    return entries.astype(np.float64)


class ActionMapping:
    """Box[-1, 1]^(2N+1) -> RayCommands.

    Layout: a[0:N] per-ray amplitude, a[N:2N] per-ray phase offset, a[2N] the common frequency.

    absolute mode: A_i = A_lo + (a_i + 1)/2 (A_hi - A_lo), phi_i = phi_lo + (a_{N+i} + 1)/2
    (phi_hi - phi_lo), f = f_lo + (a_2N + 1)/2 (f_hi - f_lo) (defaults 0-45 deg, -180..180 deg,
    0.1-2 Hz).
    residual mode: A_i = A_c + a_i dA, phi_i = phi_c_i + a_{N+i} dphi, f = f_c + a_2N df
    around the centre gait c (action.residual_center, or the nominal travelling wave when that is
    null), then A and f clipped to their ranges (phase is free).

    An action that is not an array of real numbers (strings, complex or bool entries), NaN or Inf
    raises ValueError; components outside [-1, 1] are clipped to it.
    Phases are angles: the env moves each target phase by a multiple of 2 pi to the one nearest
    the ray's current phase before the rate limiter (fufgym.envs.simulation.Simulation.apply).
    The ray offsets b_i stay at the gait's offset. The commands are applied through the
    kinematics' rate limiter by the env, so the rays move smoothly whatever the action.
    """

    def __init__(self, n_rays: int, action: ActionConfig, gait: GaitConfig):
        self.n = int(n_rays)
        self.cfg = action
        self.gait = gait
        self.dim = 2 * self.n + 1
        nominal = RayCommands.traveling_wave(self.n, np.deg2rad(gait.amplitude_deg), gait.frequency_hz, np.deg2rad(gait.phase_lag_deg), np.deg2rad(gait.offset_deg))
        self.nominal = nominal
        self.center = nominal if action.residual_center is None else self._center(action.residual_center, nominal)
        self._A = np.deg2rad(np.asarray(action.amplitude_range_deg, float))
        self._P = np.deg2rad(np.asarray(action.phase_range_deg, float))
        self._F = np.asarray(action.frequency_range_hz, float)

    def _center(self, center, nominal: RayCommands) -> RayCommands:
        """The residual centre's RayCommands (ConfigError unless it has one value per ray)."""
        from fufgym.configuration import ConfigError

        for key in ("amplitude_deg", "phase_deg"):
            values = getattr(center, key)
            if len(values) != self.n:
                raise ConfigError(f"action.residual_center.{key}: needs one value per ray ({self.n}), got {len(values)}")
        return RayCommands(np.deg2rad(np.asarray(center.amplitude_deg, float)), np.deg2rad(np.asarray(center.phase_deg, float)), nominal.offset.copy(), float(center.frequency_hz))

    def check(self, action) -> np.ndarray:
        """(2N+1,) float64 action clipped to [-1, 1]; ValueError for entries that are not real
        numbers (strings, complex, bool), a wrong shape, NaN or Inf."""
        a = real_array(action, "action")
        if a.shape != (self.dim,):
            raise ValueError(f"action must have shape ({self.dim},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        return np.clip(a, -1.0, 1.0)

    def commands(self, action) -> RayCommands:
        """The RayCommands of an action (checked and clipped first)."""
        a = self.check(action)
        n = self.n
        if self.cfg.mode == "absolute":
            u = 0.5 * (a + 1.0)
            amp = self._A[0] + u[:n] * (self._A[1] - self._A[0])
            phase = self._P[0] + u[n : 2 * n] * (self._P[1] - self._P[0])
            freq = self._F[0] + u[2 * n] * (self._F[1] - self._F[0])
        else:
            c = self.cfg
            amp = np.clip(self.center.amplitude + a[:n] * np.deg2rad(c.residual_amplitude_deg), *self._A)
            phase = self.center.phase + a[n : 2 * n] * np.deg2rad(c.residual_phase_deg)
            freq = float(np.clip(self.center.frequency + a[2 * n] * c.residual_frequency_hz, *self._F))
        return RayCommands(np.asarray(amp, float), np.asarray(phase, float), self.nominal.offset.copy(), float(freq))

    def nominal_action(self) -> np.ndarray:
        """(2N+1,) float32 action whose commands are the nominal travelling wave (phases wrapped
        into the phase range in absolute mode; in residual mode its deviation from the centre,
        zeros without a residual_center, clipped to [-1, 1] where the residual scales cannot reach it)."""
        if self.cfg.mode == "residual":
            if self.center is self.nominal:
                return np.zeros(self.dim, dtype=np.float32)
            c, nom, cen = self.cfg, self.nominal, self.center
            a = np.concatenate([
                (nom.amplitude - cen.amplitude) / max(np.deg2rad(c.residual_amplitude_deg), 1e-300),
                (np.mod(nom.phase - cen.phase + np.pi, 2 * np.pi) - np.pi) / max(np.deg2rad(c.residual_phase_deg), 1e-300),
                [(nom.frequency - cen.frequency) / max(c.residual_frequency_hz, 1e-300)],
            ])
            return np.clip(a, -1.0, 1.0).astype(np.float32)
        n, nom = self.n, self.nominal
        lo, hi = self._P
        phase = lo + np.mod(nom.phase - lo, 2 * np.pi)
        phase = np.where(phase > hi, phase - 2 * np.pi, phase)
        a = np.concatenate(
            [
                2 * (nom.amplitude - self._A[0]) / max(self._A[1] - self._A[0], 1e-300) - 1,
                2 * (phase - lo) / max(hi - lo, 1e-300) - 1,
                [2 * (nom.frequency - self._F[0]) / max(self._F[1] - self._F[0], 1e-300) - 1],
            ]
        )
        return np.clip(a, -1.0, 1.0).astype(np.float32)


# ---- observations -------------------------------------------------------------------------------
@dataclass(frozen=True)
class ObservationEntry:
    """One named block of the observation vector."""

    name: str
    slice: slice
    units: str
    description: str


class ObservationLayout:
    """name -> (slice, units) of the flat float32 observation vector.

    Entries (N rays): ray_angle (N) rad, ray_rate (N) rad/s, gait_phase (2) [sin psi, cos psi],
    amplitude_command (N) rad, phase_command (N) rad in [-pi, pi), frequency_command (1) Hz (the
    current, rate-limited commands), contact_fraction (1) - (share of contact points touching;
    envs with ground), thrust (1) N (mean X force of the ground and the water over the last
    control step, along the task's forward direction; 0 after reset), then optionally edge_height
    (2N - 1) m (outer edge at every ray and mid-bay), in the rail envs carriage_velocity (1) m/s,
    in the terrain env with terrain.observe_ground, ground_friction (1) - (mean mu_s under the
    fin's contact points), on a course with relief ground_slope (1) - (mean dh/dx under the
    touching ones) and with soft sections ground_sinkage (1) m (mean sinkage of the points the
    soil carries, 0 off the soil), and in the water envs wetted_fraction (1) - (share of the fin's area
    below the free surface).
    """

    def __init__(self, n_rays: int, edge_heights: bool = False, rail: bool = False, ground: bool = False, contact: bool = True, water: bool = False, relief: bool = False, soil: bool = False):
        n = int(n_rays)
        spec = [
            ("ray_angle", n, "rad", "ray angles theta_i"),
            ("ray_rate", n, "rad/s", "ray angular rates"),
            ("gait_phase", 2, "-", "sin and cos of the gait phase psi"),
            ("amplitude_command", n, "rad", "current (rate-limited) amplitude commands A_i"),
            ("phase_command", n, "rad", "current (rate-limited) phase offsets phi_i, wrapped to [-pi, pi)"),
            ("frequency_command", 1, "Hz", "current (rate-limited) frequency f"),
        ]
        if contact:
            spec.append(("contact_fraction", 1, "-", "fraction of the fin's contact points touching the ground"))
        spec.append(("thrust", 1, "N", "mean forward force of the ground and the water on the fin over the last control step"))
        if edge_heights:
            spec.append(("edge_height", 2 * n - 1, "m", "outer-edge heights at every ray and mid-bay"))
        if rail:
            spec.append(("carriage_velocity", 1, "m/s", "carriage velocity along X"))
        if ground:
            spec.append(("ground_friction", 1, "-", "mean mu_s of the ground under the fin's contact points"))
        if relief:
            spec.append(("ground_slope", 1, "-", "mean slope dh/dx of the ground under the fin's touching contact points"))
        if soil:
            spec.append(("ground_sinkage", 1, "m", "mean sinkage of the fin's points into the soft soil that carries them"))
        if water:
            spec.append(("wetted_fraction", 1, "-", "share of the fin's area below the free surface"))
        entries, start = [], 0
        for name, size, units, desc in spec:
            entries.append(ObservationEntry(name, slice(start, start + size), units, desc))
            start += size
        self.entries = {e.name: e for e in entries}
        self.size = start

    def __getitem__(self, name: str) -> slice:
        return self.entries[name].slice

    def __contains__(self, name: str) -> bool:
        return name in self.entries

    def as_dict(self) -> dict:
        """{name: (start, stop, units)} (serialisable)."""
        return {e.name: (e.slice.start, e.slice.stop, e.units) for e in self.entries.values()}

    def pack(self, values: dict) -> np.ndarray:
        """The float32 observation from {name: value}; raises if an entry is missing or not finite."""
        out = np.empty(self.size, dtype=np.float32)
        for name, e in self.entries.items():
            v = np.asarray(values[name], dtype=np.float64).ravel()
            if v.size != e.slice.stop - e.slice.start:
                raise ValueError(f"observation entry {name!r} needs {e.slice.stop - e.slice.start} values, got {v.size}")
            out[e.slice] = v
        if not np.all(np.isfinite(out)):
            bad = [n for n, e in self.entries.items() if not np.all(np.isfinite(out[e.slice]))]
            raise ValueError(f"non-finite observation entries: {bad}")
        return out

    def describe(self) -> str:
        lines = [f"{'entry':20s} {'slice':>9s}  units  description"]
        for e in self.entries.values():
            lines.append(f"{e.name:20s} {e.slice.start:>3d}:{e.slice.stop:<5d}  {e.units:5s}  {e.description}")
        return "\n".join(lines)


# ---- rewards ------------------------------------------------------------------------------------
REWARD_TERMS = ("thrust", "energy", "smoothness")
RAIL_REWARD_TERMS = ("speed", "energy", "smoothness")


def reward_terms(config: EnvConfig, *, thrust: float, speed: float | None, positive_work: float, action_change_sq: float) -> dict:
    """The named reward terms of one control step (their sum is the reward).

    Args:
        thrust: mean forward force of the ground and the water on the fin over the step [N] (tethered envs).
        speed: mean carriage speed over the step [m/s] (rail env) or None (tethered).
        positive_work: actuators' positive work in the step, Int sum_i max(tau_i theta_i', 0) dt [J].
        action_change_sq: mean over components of (a_t - a_{t-1})^2 of the clipped actions [-].
    """
    r = config.reward
    terms = {}
    if speed is None:
        terms["thrust"] = r.thrust_weight * thrust
    else:
        terms["speed"] = r.speed_weight * speed
    terms["energy"] = -r.energy_weight * positive_work
    terms["smoothness"] = -r.smoothness_weight * action_change_sq
    return terms


def total_reward(terms: dict) -> float:
    """The reward: the terms summed in their order."""
    total = 0.0
    for v in terms.values():
        total += float(v)
    return total
