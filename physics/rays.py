"""Fin-ray kinematics: theta_i(t) = R(t) A_i(t) sin(psi(t) + phi_i(t)) + b_i(t), with psi' = 2 pi f(t).

Commands (A_i, phi_i, b_i, f) may change at run time only through smooth transitions: each
parameter follows a cubic Hermite segment from its current value and rate to the new target, its
duration set by a rate limit (the peak rate of such a segment is 1.5 |change| / duration) and a
minimum duration. Values and rates are therefore continuous (C1) and accelerations bounded, so
ray angles stay smooth whatever the commands do. The phase psi integrates the frequency exactly.
R(t) is a C2 amplitude ramp over the first `ramp_time` seconds.

The filter state lives in a plain dict of arrays (a State's extras): `with_commands` returns a new
one, nothing is mutated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _smootherstep(x: float):
    """(R, R', R'') of 6x^5 - 15x^4 + 10x^3 on [0, 1] (derivatives with respect to x)."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    return x**3 * (10 - 15 * x + 6 * x * x), 30 * x * x * (1 - x) ** 2, 60 * x * (1 - x) * (1 - 2 * x)


@dataclass(frozen=True)
class RayCommands:
    """Targets of the ray law (radians, hertz).

    Attributes:
        amplitude: (N,) A_i [rad]; phase: (N,) phi_i [rad]; offset: (N,) b_i [rad]; frequency: f [Hz].
    """

    amplitude: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    frequency: float

    def vector(self) -> np.ndarray:
        return np.concatenate([self.amplitude, self.phase, self.offset, [self.frequency]]).astype(float)

    @staticmethod
    def traveling_wave(n_rays: int, amplitude: float, frequency: float, phase_lag: float, offset: float = 0.0) -> "RayCommands":
        """A_i = amplitude, phi_i = -i phase_lag (a wave travelling towards +X), b_i = offset."""
        i = np.arange(n_rays)
        return RayCommands(np.full(n_rays, amplitude), -i * phase_lag, np.full(n_rays, offset), float(frequency))


class RayKinematics:
    """Smooth, rate-limited ray angles for N rays.

    Args:
        n_rays: N.
        nominal: RayCommands at t = 0.
        ramp_time: duration of the start-up amplitude ramp [s] (0: none).
        amplitude_rate, phase_rate, offset_rate: rate limits [rad/s]; frequency_rate [Hz/s].
        min_transition: shortest command transition [s] (bounds the accelerations).
    """

    def __init__(self, n_rays: int, nominal: RayCommands, ramp_time: float = 4.0, amplitude_rate: float = np.deg2rad(60.0), phase_rate: float = np.pi, offset_rate: float = np.deg2rad(60.0), frequency_rate: float = 1.0, min_transition: float = 0.2):
        self.n = int(n_rays)
        self.nominal = nominal
        self.ramp_time = float(ramp_time)
        n = self.n
        self.rates = np.concatenate([np.full(n, amplitude_rate), np.full(n, phase_rate), np.full(n, offset_rate), [frequency_rate]])
        if np.any(self.rates <= 0) or min_transition <= 0:
            raise ValueError("rate limits and min_transition must be positive")
        self.min_transition = float(min_transition)
        self._check(nominal)

    def _check(self, cmd: RayCommands) -> None:
        vec = cmd.vector()
        if vec.size != 3 * self.n + 1:
            raise ValueError(f"commands must have {self.n} amplitudes, phases and offsets")
        if not np.all(np.isfinite(vec)):
            raise ValueError("ray commands must be finite")
        if cmd.frequency < 0:
            raise ValueError(f"frequency must be >= 0, got {cmd.frequency!r}")

    def initial_extras(self, t: float = 0.0) -> dict:
        p = self.nominal.vector()
        return {"t0": np.full(p.size, t), "duration": np.zeros(p.size), "p0": p.copy(), "v0": np.zeros(p.size), "p1": p.copy(), "psi0": 0.0, "t_psi": float(t)}

    # ---- segments ---------------------------------------------------------------------------
    @staticmethod
    def _segment(x: dict, t: float):
        """Values, rates, second rates (each (P,)) of every parameter at t, and Int f dt since t_psi."""
        T = x["duration"]
        dt = t - x["t0"]
        p0, v0, p1 = x["p0"], x["v0"], x["p1"]
        positive = T > 0
        if not (positive & (dt < T)).any():
            # Every parameter rests at its target (no transition running or to come): the common
            # case between commands, and the same values as the general branch below.
            return p1.copy(), np.zeros(p1.shape), np.zeros(p1.shape)
        # Times before the segment started are never stepped to; report the start value there.
        active = positive & (dt >= 0) & (dt < T)
        before = positive & (dt < 0)
        Ts = np.where(positive, T, 1.0)
        s = np.clip(dt / Ts, 0.0, 1.0)
        s2, s3 = s**2, s**3
        h00 = 2 * s3 - 3 * s2 + 1
        h10 = s3 - 2 * s2 + s
        h01 = -2 * s3 + 3 * s2
        p = np.where(active, h00 * p0 + h10 * Ts * v0 + h01 * p1, np.where(before, p0, p1))
        dp = np.where(active, ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * Ts * v0 + (-6 * s2 + 6 * s) * p1) / Ts, np.where(before, v0, 0.0))
        ddp = np.where(active, ((12 * s - 6) * p0 + (6 * s - 4) * Ts * v0 + (-12 * s + 6) * p1) / Ts**2, 0.0)
        return p, dp, ddp

    @staticmethod
    def _integral(x: dict, k: int, t_a: float, t_b: float) -> float:
        """Int_{t_a}^{t_b} p_k dt for parameter k (exact for the cubic segment)."""

        def antiderivative(t):
            T, t0 = x["duration"][k], x["t0"][k]
            p0, v0, p1 = x["p0"][k], x["v0"][k], x["p1"][k]
            dt = t - t0
            if T <= 0 or dt <= 0:
                return p1 * dt if T <= 0 else p0 * dt
            if dt >= T:
                return T * (0.5 * p0 + T * v0 / 12.0 + 0.5 * p1) + (dt - T) * p1
            s = dt / T
            H00 = s - s**3 + s**4 / 2
            H10 = s**2 / 2 - 2 * s**3 / 3 + s**4 / 4
            H01 = s**3 - s**4 / 2
            return T * (H00 * p0 + H10 * T * v0 + H01 * p1)

        return antiderivative(t_b) - antiderivative(t_a)

    def with_commands(self, extras: dict, t: float, commands: RayCommands) -> dict:
        """New filter state at time t heading for `commands` (nothing is mutated)."""
        self._check(commands)
        target = commands.vector()
        p, dp, _ = self._segment(extras, t)
        f_k = 3 * self.n
        psi = extras["psi0"] + 2 * np.pi * self._integral(extras, f_k, extras["t_psi"], t)
        change = np.abs(target - p)
        duration = np.maximum(self.min_transition, 1.5 * change / self.rates)
        moving = (change > 0) | (np.abs(dp) > 0)
        return {
            "t0": np.full(p.size, float(t)),
            "duration": np.where(moving, duration, 0.0),
            "p0": p,
            "v0": dp,
            "p1": target,
            "psi0": float(psi),
            "t_psi": float(t),
        }

    def current_commands(self, extras: dict, t: float) -> RayCommands:
        p, _, _ = self._segment(extras, t)
        n = self.n
        return RayCommands(p[:n], p[n : 2 * n], p[2 * n : 3 * n], float(p[3 * n]))

    def target_commands(self, extras: dict) -> RayCommands:
        p, n = extras["p1"], self.n
        return RayCommands(p[:n], p[n : 2 * n], p[2 * n : 3 * n], float(p[3 * n]))

    # ---- angles -----------------------------------------------------------------------------
    def angles(self, extras: dict, t: float):
        """(theta, theta_dot, theta_ddot), each (N,) [rad, rad/s, rad/s^2], and the gait phase psi [rad]."""
        n = self.n
        p, dp, ddp = self._segment(extras, t)
        A, dA, ddA = p[:n], dp[:n], ddp[:n]
        ph, dph, ddph = p[n : 2 * n], dp[n : 2 * n], ddp[n : 2 * n]
        b, db, ddb = p[2 * n : 3 * n], dp[2 * n : 3 * n], ddp[2 * n : 3 * n]
        f, df = p[3 * n], dp[3 * n]
        psi = extras["psi0"] + 2 * np.pi * self._integral(extras, 3 * n, extras["t_psi"], t)
        if self.ramp_time > 0:
            R, dR, ddR = _smootherstep(t / self.ramp_time)
            dR, ddR = dR / self.ramp_time, ddR / self.ramp_time**2
        else:
            R, dR, ddR = 1.0, 0.0, 0.0
        Phi = psi + ph
        dPhi = 2 * np.pi * f + dph
        ddPhi = 2 * np.pi * df + ddph
        s, c = np.sin(Phi), np.cos(Phi)
        RA = R * A
        dRA = dR * A + R * dA
        ddRA = ddR * A + 2 * dR * dA + R * ddA
        theta = RA * s + b
        dtheta = dRA * s + RA * c * dPhi + db
        ddtheta = ddRA * s + 2 * dRA * c * dPhi + RA * (c * ddPhi - s * dPhi**2) + ddb
        return theta, dtheta, ddtheta, float(psi)
