"""What the paper reports about its crawl, and how a simulated crawl is measured against it.

The paper (Soft Robotics, DOI 10.1089/soro.2023.0260) reports, for its tethered fin crawling on
the ground, but not the table of its rig's parameters:

1. the mean longitudinal friction force over the last full gait cycle: 1.8856 N from its model,
   1.8185 N measured (3.7 % apart);
2. marker M on the outer edge (midway between the 2nd and 3rd ray) traces a figure "8" in the XZ
   plane whose lower lobe, in contact with the ground, is wider than the upper one; while in
   contact the contact points slide against the travelling wave (M's X decreases for a wave
   travelling towards +X), so the friction on the fin points along the wave;
3. the thrust rises with the friction coefficient while the contact area changes much less;
4. pressing the base lower changes the outer edge's waveform below the base line a lot and the
   waveform above it very little;
5. its Fig. 9 shows five fin shapes at t = 0, 2, 4, 6, 8 s, the wave passed on in order from the
   first to the fifth.

Item 5 fixes the gait frequency. With the paper's five rays and a 90 deg phase lag between
neighbours, a quarter period moves the wave by exactly one ray spacing; five snapshots 2 s apart
in which the wave is passed on in order, ray by ray, over one cycle (the fifth repeating the
first) are four quarter periods: T = 8 s, f = 0.125 Hz. (Aliased readings, f = 0.125 + 0.5 k Hz,
would show the wave jumping more than a ray spacing between snapshots, and 0.25 Hz would show the
first, third and fifth shapes identical.)

This module turns a crawl's histories into those quantities (`crawl_shape`) and states the
pass/fail rules the validation cases and the calibration use.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

PAPER_THRUST_MODEL = 1.8856  # N, mean longitudinal friction force over the last full cycle, the paper's model
PAPER_THRUST_EXPERIMENT = 1.8185  # N, the same force measured on the paper's rig
THRUST_TOLERANCE = 0.03  # relative: the calibrated rig reproduces the model's value within 3 %

FIG9_SNAPSHOT_TIMES = (0.0, 2.0, 4.0, 6.0, 8.0)  # s, the paper's Fig. 9
FIG9_PERIOD = FIG9_SNAPSHOT_TIMES[-1] - FIG9_SNAPSHOT_TIMES[0]  # one cycle over the five snapshots
PAPER_FREQUENCY = 1.0 / FIG9_PERIOD  # 0.125 Hz
PAPER_AMPLITUDE_DEG = 30.0  # the paper's ray amplitude in its crawl (the design wave)
PAPER_PHASE_LAG_DEG = 90.0  # five rays, one wave over the base


@dataclass(frozen=True)
class CrawlShape:
    """Marker M's motion over the last full gait cycle and what the paper says of it.

    Attributes:
        x_harmonics: (4,) amplitudes [m] of M's X motion at f, 2f, 3f, 4f over the last cycle.
        dominant_harmonic: k of the largest of them (the paper: 2).
        crossings: self-intersections of M's XZ path over the cycle (a figure 8 has one).
        lower_lobe_width, upper_lobe_width: X extents [m] of the two loops the first crossing
            splits the path into, the lower (smaller mean Z) first; 0 without a crossing.
        contact_fraction: share of the cycle M is in contact [-].
        contact_sliding_back: share of M's contact time in which M moves against the wave
            (dX/dt opposite to the wave direction) [-].
        friction_along_wave: mean X friction on the whole fin over the cycle, signed along the
            wave direction [N] (the thrust; the paper: positive).
    """

    x_harmonics: tuple
    dominant_harmonic: int
    crossings: int
    lower_lobe_width: float
    upper_lobe_width: float
    contact_fraction: float
    contact_sliding_back: float
    friction_along_wave: float

    @property
    def is_figure_eight(self) -> bool:
        """The paper's figure "8": X dominated by 2 f, one crossing, the lower lobe wider."""
        return self.dominant_harmonic == 2 and self.crossings >= 1 and self.lower_lobe_width > self.upper_lobe_width

    def as_dict(self) -> dict:
        out = asdict(self)
        out["x_harmonics"] = list(self.x_harmonics)
        out["is_figure_eight"] = self.is_figure_eight
        return out


def last_cycle(t: np.ndarray, period: float) -> np.ndarray:
    """Boolean mask (n,) of the samples in the last full period [t_end - period, t_end]."""
    return t >= t[-1] - period - 1e-12


def harmonic_amplitudes(t: np.ndarray, x: np.ndarray, frequency: float, n: int = 4) -> np.ndarray:
    """(n,) amplitudes |a_k| of x's k-th harmonic, k = 1..n, over one period of samples t (n_t,)
    [s] (trapezoidal projection a_k = 2/T Int x e^(-i 2 pi k f t) dt)."""
    T = t[-1] - t[0]
    out = np.empty(n)
    for k in range(1, n + 1):
        phase = np.exp(-2j * np.pi * k * frequency * t)
        out[k - 1] = abs(2.0 / T * np.trapezoid(x * phase, t))
    return out


def _segment_crossings(p: np.ndarray) -> list[tuple[int, int, np.ndarray]]:
    """Proper crossings (i, j, point) of the closed polyline p (n, 2) between segments i < j that
    are not neighbours (segment k joins p[k] and p[k + 1 mod n])."""
    n = len(p)
    a, b = p, np.roll(p, -1, axis=0)
    d = b - a
    out = []
    for i in range(n - 2):
        j = np.arange(i + 2, n if i > 0 else n - 1)
        if j.size == 0:
            continue
        e = a[j] - a[i]
        denom = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
        ok = np.abs(denom) > 1e-30
        s = np.where(ok, (e[:, 0] * d[j, 1] - e[:, 1] * d[j, 0]) / np.where(ok, denom, 1.0), -1.0)
        u = np.where(ok, (e[:, 0] * d[i, 1] - e[:, 1] * d[i, 0]) / np.where(ok, denom, 1.0), -1.0)
        hit = ok & (s > 0) & (s < 1) & (u > 0) & (u < 1)
        for k in np.flatnonzero(hit):
            out.append((i, int(j[k]), a[i] + s[k] * d[i]))
    return out


def crawl_shape(t: np.ndarray, marker: np.ndarray, in_contact: np.ndarray, friction_x: np.ndarray, frequency: float, wave_direction: float = 1.0, samples: int = 720) -> CrawlShape:
    """M's path over the last full cycle of a crawl: harmonics of X, crossings and lobes of the XZ
    path, and its contact behaviour.

    Args:
        t: (n,) times [s]; marker: (n, 3) M's position [m]; in_contact: (n,) bool; friction_x:
            (n,) X friction on the fin [N]; frequency: gait frequency [Hz]; wave_direction: +1 for
            a wave towards +X; samples: resampling of the cycle for the path geometry.
    """
    period = 1.0 / frequency
    m = last_cycle(t, period)
    tc, xc, zc = t[m], marker[m, 0], marker[m, 2]
    harmonics = harmonic_amplitudes(tc, xc - xc.mean(), frequency)
    # The closed XZ path, uniformly in time (the adaptive steps cluster around contact events).
    tu = np.linspace(tc[0], tc[-1], samples, endpoint=False)
    path = np.column_stack([np.interp(tu, tc, xc), np.interp(tu, tc, zc)])
    crossings = _segment_crossings(path)
    lower = upper = 0.0
    if crossings:
        i, j, _ = crossings[0]
        loop_a = path[i + 1 : j + 1]
        loop_b = np.concatenate([path[j + 1 :], path[: i + 1]])
        loops = sorted((loop_a, loop_b), key=lambda loop: loop[:, 1].mean())
        lower, upper = (float(np.ptp(loop[:, 0])) if len(loop) else 0.0 for loop in loops)
    contact = in_contact[m].astype(float)
    duration = tc[-1] - tc[0]
    contact_time = float(np.trapezoid(contact, tc))
    vx = np.gradient(xc, tc)
    back = (np.sign(vx) == -np.sign(wave_direction)).astype(float) * contact
    friction = float(np.trapezoid(friction_x[m], tc) / duration) * wave_direction
    return CrawlShape(
        x_harmonics=tuple(float(a) for a in harmonics),
        dominant_harmonic=int(np.argmax(harmonics)) + 1,
        crossings=len(crossings),
        lower_lobe_width=lower,
        upper_lobe_width=upper,
        contact_fraction=contact_time / duration,
        contact_sliding_back=float(np.trapezoid(back, tc) / contact_time) if contact_time > 0 else 0.0,
        friction_along_wave=friction,
    )


def friction_trend(mu: np.ndarray, thrust: np.ndarray, contact_area: np.ndarray) -> dict:
    """The paper's mu study on a sweep (mu, thrust [N], mean contact area [m^2], each (k,)):
    whether the thrust rises with mu at every step, and the relative spans (max - min)/mean of the
    thrust and of the contact area (the paper: the area varies much less than the thrust)."""
    order = np.argsort(mu)
    thrust, area = np.asarray(thrust)[order], np.asarray(contact_area)[order]
    return {
        "thrust_rises": bool(np.all(np.diff(thrust) > 0)),
        "thrust_span": float(np.ptp(thrust) / np.mean(thrust)),
        "area_span": float(np.ptp(area) / np.mean(area)),
    }
