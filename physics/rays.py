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
from numba import njit


@njit(cache=True)
def _smootherstep(x: float):
    """(R, R', R'') of 6x^5 - 15x^4 + 10x^3 on [0, 1] (derivatives with respect to x)."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x), 30.0 * x * x * (1.0 - x) * (1.0 - x), 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)


@njit(cache=True)
def _segment_values(T, t0, p0, v0, p1, t, p, dp, ddp):
    """Values, rates and second rates at t of every parameter's cubic Hermite segment, into
    p, dp, ddp (P,): from (p0, v0) at t0 to (p1, 0) at t0 + T; a parameter with T = 0, or whose
    segment has ended, rests at p1; times before a segment's start (never stepped to) report p0, v0."""
    for k in range(T.size):
        Tk = T[k]
        dt = t - t0[k]
        if Tk > 0.0 and 0.0 <= dt < Tk:
            s = dt / Tk
            s2 = s * s
            s3 = s2 * s
            p[k] = (2.0 * s3 - 3.0 * s2 + 1.0) * p0[k] + (s3 - 2.0 * s2 + s) * Tk * v0[k] + (-2.0 * s3 + 3.0 * s2) * p1[k]
            dp[k] = ((6.0 * s2 - 6.0 * s) * p0[k] + (3.0 * s2 - 4.0 * s + 1.0) * Tk * v0[k] + (-6.0 * s2 + 6.0 * s) * p1[k]) / Tk
            ddp[k] = ((12.0 * s - 6.0) * p0[k] + (6.0 * s - 4.0) * Tk * v0[k] + (-12.0 * s + 6.0) * p1[k]) / (Tk * Tk)
        elif Tk > 0.0 and dt < 0.0:
            p[k] = p0[k]
            dp[k] = v0[k]
            ddp[k] = 0.0
        else:
            p[k] = p1[k]
            dp[k] = 0.0
            ddp[k] = 0.0


@njit(cache=True)
def _segment_antiderivative(T, t0, p0, v0, p1, t):
    """Int_{t0}^{t} of one parameter's segment value (exact for the cubic)."""
    dt = t - t0
    if T <= 0.0 or dt <= 0.0:
        return p1 * dt if T <= 0.0 else p0 * dt
    if dt >= T:
        return T * (0.5 * p0 + T * v0 / 12.0 + 0.5 * p1) + (dt - T) * p1
    s = dt / T
    s2 = s * s
    H00 = s - s2 * s + s2 * s2 / 2.0
    H10 = s2 / 2.0 - 2.0 * s2 * s / 3.0 + s2 * s2 / 4.0
    H01 = s2 * s - s2 * s2 / 2.0
    return T * (H00 * p0 + H10 * T * v0 + H01 * p1)


@njit(cache=True)
def _ray_angles(n, T, t0, p0, v0, p1, psi0, t_psi, ramp_time, t, theta, dtheta, ddtheta):
    """theta_i = R A_i sin(psi + phi_i) + b_i and its first two rates at t, into theta, dtheta,
    ddtheta (n,) [rad, rad/s, rad/s^2]; returns psi [rad]. Parameters 0..n-1: A, n..2n-1: phi,
    2n..3n-1: b, 3n: f [Hz]; (T, t0, p0, v0, p1) their segments (RayKinematics' filter state)."""
    P = T.size
    p = np.empty(P)
    dp = np.empty(P)
    ddp = np.empty(P)
    _segment_values(T, t0, p0, v0, p1, t, p, dp, ddp)
    f_k = 3 * n
    a, b = t0[f_k], T[f_k]
    psi = psi0 + 2.0 * np.pi * (_segment_antiderivative(b, a, p0[f_k], v0[f_k], p1[f_k], t) - _segment_antiderivative(b, a, p0[f_k], v0[f_k], p1[f_k], t_psi))
    if ramp_time > 0.0:
        R, dR, ddR = _smootherstep(t / ramp_time)
        dR = dR / ramp_time
        ddR = ddR / (ramp_time * ramp_time)
    else:
        R, dR, ddR = 1.0, 0.0, 0.0
    dPhi0 = 2.0 * np.pi * p[f_k]
    ddPhi0 = 2.0 * np.pi * dp[f_k]
    for i in range(n):
        A, dA, ddA = p[i], dp[i], ddp[i]
        Phi = psi + p[n + i]
        dPhi = dPhi0 + dp[n + i]
        ddPhi = ddPhi0 + ddp[n + i]
        s, c = np.sin(Phi), np.cos(Phi)
        RA = R * A
        dRA = dR * A + R * dA
        ddRA = ddR * A + 2.0 * dR * dA + R * ddA
        theta[i] = RA * s + p[2 * n + i]
        dtheta[i] = dRA * s + RA * c * dPhi + dp[2 * n + i]
        ddtheta[i] = ddRA * s + 2.0 * dRA * c * dPhi + RA * (c * ddPhi - s * dPhi * dPhi) + ddp[2 * n + i]
    return psi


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
        """Values, rates, second rates (each (P,)) of every parameter at t (_segment_values)."""
        P = x["p1"].size
        p, dp, ddp = np.empty(P), np.empty(P), np.empty(P)
        _segment_values(x["duration"], x["t0"], x["p0"], x["v0"], x["p1"], float(t), p, dp, ddp)
        return p, dp, ddp

    @staticmethod
    def _integral(x: dict, k: int, t_a: float, t_b: float) -> float:
        """Int_{t_a}^{t_b} p_k dt for parameter k (exact for the cubic segment)."""
        args = (float(x["duration"][k]), float(x["t0"][k]), float(x["p0"][k]), float(x["v0"][k]), float(x["p1"][k]))
        return _segment_antiderivative(*args, float(t_b)) - _segment_antiderivative(*args, float(t_a))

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
        theta, dtheta, ddtheta = np.empty(n), np.empty(n), np.empty(n)
        psi = _ray_angles(n, extras["duration"], extras["t0"], extras["p0"], extras["v0"], extras["p1"], float(extras["psi0"]), float(extras["t_psi"]), self.ramp_time, float(t), theta, dtheta, ddtheta)
        return theta, dtheta, ddtheta, float(psi)
