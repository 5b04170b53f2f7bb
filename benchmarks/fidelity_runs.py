"""The measured episode behind the fidelity benchmark, its cache and its error measures.

One fidelity run is the nominal gait (30 deg, 90 deg lag, 1 Hz, amplitude ramp over 0.5 s) of the
tethered env (fufgym/FinCrawl-v0, default scene: the paper-rig) at mu = 0.6 for 4 s from the formed
fin. Its summary holds per env step (0.1 s) the mean thrust [N], the positive actuator work [J]
and the CPU seconds of the step, and marker M every 0.1 s [m]. The measures compared across
fidelities are

- thrust: the time mean of the X friction force over t in (1, 4] s (after the ramp and one period);
- work: the positive actuator work summed over the same window (the reward's energy term);
- marker M: the RMS and largest distance to the reference's M over the 41 samples.

Runs are deterministic (docs/calibration.md, reproducibility), so a run is cached by its knobs
in results/fidelity/runs/<hash>.json and only its CPU time changes between repeats.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[1]
CACHE = REPO_ROOT / "results" / "fidelity" / "runs"
SECONDS = 4.0
WINDOW = (1.0, 4.0)  # [s]: the measures' window
MU = 0.6
CONTROL_STEP = 0.1  # [s] per env step (control_frequency 10 Hz)
EPISODE = "nominal gait (30 deg, 90 deg lag, 1 Hz, ramp 0.5 s), tethered FinCrawl-v0, paper-rig, mu = 0.6, 4 s"


def resolve(knobs) -> dict:
    """The full Fidelity of a preset name or knob mapping, as a plain dict."""
    from fufgym.envs.config import fidelity_preset

    return asdict(fidelity_preset(knobs))


# Knobs at these values leave the physics as it was before the knob existed: they stay out of the
# key, so runs cached before a knob was added remain valid.
NEUTRAL_KNOBS = {"radial_grading": 1.0, "chuck_cells": None}
# Knobs the tethered env does not read (the rail's carriage coupling).
UNUSED_KNOBS = ("name", "coupling_interval")


def key_of(fidelity: dict, seconds: float = SECONDS, mu: float = MU) -> str:
    """Cache key of a run: every knob the tethered env reads (NEUTRAL_KNOBS only away from their
    neutral value), the episode length and mu."""
    fields = {k: v for k, v in sorted(fidelity.items()) if k not in UNUSED_KNOBS and not (k in NEUTRAL_KNOBS and v == NEUTRAL_KNOBS[k])}
    text = json.dumps({"fidelity": fields, "seconds": seconds, "mu": mu, "scene": "paper-rig"}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def run_episode(knobs, seconds: float = SECONDS, mu: float = MU) -> dict:
    """Run the benchmark episode at `knobs` (a preset name or a knob mapping) and return its summary
    (JSON-able): thrust, work, step_cpu per env step; marker (n+1, 3) [m]; dof, physics_steps,
    rejected, cpu, wall [s], error (None or the PhysicsError message), fidelity (all knobs)."""
    import gymnasium as gym

    import fufgym  # noqa: F401  (registers the envs)

    fidelity = resolve(knobs)
    env = gym.make("fufgym/FinCrawl-v0", fidelity=fidelity).unwrapped  # no TimeLimit: any length
    try:
        _, info = env.reset(seed=0, options={"friction": mu})
        action = env.action_mapping.nominal_action()
        n = int(round(seconds / CONTROL_STEP))
        thrust, work, step_cpu, marker = [], [], [], [info["marker_M"].tolist()]
        steps = rejected = 0
        error = None
        w0, c0 = time.perf_counter(), time.process_time()
        for _ in range(n):
            s0 = time.process_time()
            _, _, _, _, info = env.step(action)
            step_cpu.append(time.process_time() - s0)
            if "physics_error" in info:
                error = info["physics_error"]
                break
            thrust.append(float(info["thrust"]))
            work.append(float(info["positive_work"]))
            marker.append(info["marker_M"].tolist())
            steps += int(info["physics_steps"])
            rejected += int(info["rejected_steps"])
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        dof = int(env.sim.model.fin.scene.n_unknowns)
    finally:
        env.close()
    return {
        "episode": EPISODE,
        "seconds": seconds,
        "mu": mu,
        "fidelity": fidelity,
        "dof": dof,
        "thrust": thrust,
        "work": work,
        "step_cpu": step_cpu,
        "marker": marker,
        "physics_steps": steps,
        "rejected": rejected,
        "cpu": cpu,
        "wall": wall,
        "error": error,
    }


def cached_episode(knobs, seconds: float = SECONDS, mu: float = MU, fresh: bool = False) -> dict:
    """run_episode through the cache (results/fidelity/runs); `fresh` re-runs and overwrites."""
    fidelity = resolve(knobs)
    path = CACHE / f"{key_of(fidelity, seconds, mu)}.json"
    if path.exists() and not fresh:
        return json.loads(path.read_text())
    run = run_episode(fidelity, seconds, mu)
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(run))
    os.replace(tmp, path)
    return run


def window_mask(n_steps: int) -> np.ndarray:
    """(n_steps,) bool: the env steps whose end time lies in WINDOW."""
    t = np.arange(1, n_steps + 1) * CONTROL_STEP
    return (t > WINDOW[0] + 1e-9) & (t <= WINDOW[1] + 1e-9)


def measures(run: dict) -> dict:
    """thrust [N] (window mean), work [J] (window sum), steady env steps per CPU second (the
    window's steps over their CPU time) of one run; NaN for a run that failed."""
    if run["error"] or len(run["thrust"]) < round(SECONDS / CONTROL_STEP):
        return {"thrust": math.nan, "work": math.nan, "env_steps_per_cpu_s": math.nan}
    w = window_mask(len(run["thrust"]))
    cpu = float(np.sum(np.asarray(run["step_cpu"])[w]))
    return {
        "thrust": float(np.mean(np.asarray(run["thrust"])[w])),
        "work": float(np.sum(np.asarray(run["work"])[w])),
        "env_steps_per_cpu_s": float(w.sum() / cpu) if cpu > 0 else math.inf,
    }


def errors(run: dict, reference: dict) -> dict:
    """Errors of `run` against `reference` (a run or the stored reference summary): thrust_error and
    work_error as signed fractions of the reference's, marker_rms_mm and marker_max_mm [mm]."""
    m, r = measures(run), reference_measures(reference)
    if math.isnan(m["thrust"]):
        return {"thrust_error": math.nan, "work_error": math.nan, "marker_rms_mm": math.nan, "marker_max_mm": math.nan}
    d = np.linalg.norm(np.asarray(run["marker"]) - np.asarray(reference["marker"]), axis=1)
    return {
        "thrust_error": (m["thrust"] - r["thrust"]) / abs(r["thrust"]),
        "work_error": (m["work"] - r["work"]) / abs(r["work"]),
        "marker_rms_mm": 1e3 * float(np.sqrt(np.mean(d**2))),
        "marker_max_mm": 1e3 * float(d.max()),
    }


def reference_measures(reference: dict) -> dict:
    """The stored reference's measures (its own `measures` entry) or those of a plain run."""
    return reference["measures"] if "measures" in reference else measures(reference)


def load_average() -> float:
    """The 1-minute load average of the machine (NaN where the OS has none)."""
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return math.nan
