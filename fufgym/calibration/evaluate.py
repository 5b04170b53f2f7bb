"""One evaluation of a candidate rig: the paper's crawl with the rig's parameters, summarised as
the quantities the paper reports, cached on disk.

A `Trial` is everything a crawl run depends on (the scene values, the gait, the mesh, the solver
settings, the friction coefficient, the run's length). Its result is cached as JSON under a key
made of the trial and a hash of the physics source, so a calibration resumes where it stopped and
re-running it evaluates nothing twice, while a change of the physics code recomputes everything.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from fufgym.calibration.paper import PAPER_AMPLITUDE_DEG, PAPER_FREQUENCY, PAPER_PHASE_LAG_DEG

REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Trial:
    """A crawl run of one candidate rig.

    Attributes:
        scene: SceneConfig values over the paper-rig scene (name -> value, SI units).
        frequency: gait frequency [Hz]; amplitude_deg, phase_lag_deg: the ray wave.
        mesh: (n_radial, n_per_bay) plate cells across the width and per ray bay.
        periods: gait periods simulated (the first is the amplitude ramp; means use the last).
        friction: mu_s = mu_k of the ground (None: the scene's).
        step, rtol, newton: the integrator's largest step [s], Newton tolerance and mode.
    """

    scene: tuple = ()
    frequency: float = PAPER_FREQUENCY
    amplitude_deg: float = PAPER_AMPLITUDE_DEG
    phase_lag_deg: float = PAPER_PHASE_LAG_DEG
    mesh: tuple = (5, 8)
    periods: float = 3.0
    friction: float | None = None
    step: float = 1e-2
    rtol: float = 1e-3
    newton: str = "modified"

    @staticmethod
    def of(scene: dict, **kwargs) -> "Trial":
        return Trial(scene=tuple(sorted((k, _value(v)) for k, v in scene.items())), **kwargs)

    def label(self) -> str:
        parts = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={list(v)}" for k, v in self.scene]
        if self.friction is not None:
            parts.append(f"mu={self.friction:g}")
        return ", ".join(parts + [f"f={self.frequency:g} Hz", f"mesh {self.mesh[0]}x{self.mesh[1]}"])

    def key(self) -> str:
        text = json.dumps({"trial": asdict(self), "physics": physics_hash()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def crawl_config(self):
        """The fufgym.experiments.contact.CrawlConfig of this trial (configs/experiments/crawl.yaml
        with the trial's values over it)."""
        from fufgym.experiments.contact import load_config

        overrides = {
            "scene": {"preset": "paper-rig", **dict(self.scene)},
            "fin": {"n_radial": int(self.mesh[0]), "n_per_bay": int(self.mesh[1]), "frequency": self.frequency, "amplitude": self.amplitude_deg, "phase_lag": self.phase_lag_deg},
            "dynamics": {"step": self.step, "rtol": self.rtol, "newton": self.newton},
            "periods": self.periods,
        }
        if self.friction is not None:
            overrides["contact"] = {"mu_s": self.friction, "mu_k": self.friction}
        return load_config("crawl", overrides)


def _value(v):
    """A scene value as a trial stores it: numbers as floats, sequences (rest_buckles) as tuples."""
    return tuple(int(x) for x in v) if isinstance(v, (list, tuple)) else float(v)


_PHYSICS_HASH: str | None = None


def physics_hash() -> str:
    """A fingerprint of what the physics computes, not of its source: the forces, the iteration
    matrix and 5 ms of the dynamics of a small pressed fin on the ground (5 x 2 mesh, contact
    active, Kelvin-Voigt damping), each array quantised to 1e-6 of its largest entry, so that
    round-off (a refactor's reassociation, another BLAS kernel) keeps the fingerprint while any
    change of the model or the solver moves it. Trials cached under another fingerprint are recomputed."""
    global _PHYSICS_HASH
    if _PHYSICS_HASH is None:
        import numpy as np

        from fufgym.envs.simulation import build_fin
        from physics.effects.base import EvaluationContext
        from physics.fin import FinSpec
        from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

        fin, _ = build_fin(FinSpec(n_radial=5, n_per_bay=2, base_height=0.03, thickness=0.003, frequency=1.0, ramp_periods=0.0), 1e7, mu_s=0.6, damping_time=0.01)
        q = fin.rest_guess()
        q[fin.scene.body_slice(fin.plate)][2::9] -= 0.003  # press the guess into the ground
        sc = fin.scene
        extras = sc.with_history(EvaluationContext(sc, q, None, 0.0, 1.0, fin.initial_extras()))
        ev = sc.evaluate(EvaluationContext(sc, q, np.zeros_like(q), 0.0, 1.0, extras), want_tangent=True)
        integ = GeneralizedAlpha(sc, IntegratorSettings(rho_inf=0.8, h_max=1e-3, h_min=1e-7, rtol=1e-8, newton="full"))
        state = integ.advance(integ.initial_state(q=q, extras=fin.initial_extras(), h=1e-4), 5e-3)
        h = hashlib.sha256()
        for x in (ev.residual, sc.pattern.matrix(ev.tangent).toarray(), state.q, state.v):
            x = np.asarray(x, dtype=float)
            h.update(np.rint(x / (1e-6 * np.max(np.abs(x)))).astype(np.int64).tobytes())
        _PHYSICS_HASH = h.hexdigest()[:16]
    return _PHYSICS_HASH


def run_trial(trial: Trial) -> dict:
    """Run one trial's crawl; returns the crawl summary (fufgym.experiments.contact.crawl_summary),
    M's path shape over the last cycle (fufgym.calibration.paper.crawl_shape), the chuck's
    clearance and the wall and CPU time. A physics failure is returned as {"error": message}."""
    from fufgym.calibration.paper import crawl_shape
    from fufgym.calibration.parameters import chuck_clearance
    from fufgym.experiments.contact import crawl_summary, scene_of, simulate_crawl
    from physics.errors import PhysicsError

    config = trial.crawl_config()
    scene = scene_of(config)
    start, cpu = time.perf_counter(), time.process_time()
    out = {"trial": asdict(trial), "label": trial.label(), "clearance_m": chuck_clearance(scene.base_height, scene.chuck_length, scene.thickness, trial.amplitude_deg)}
    try:
        run = simulate_crawl(config, progress=False)
    except PhysicsError as exc:
        out.update(error=f"{type(exc).__name__}: {exc}", wall_s=time.perf_counter() - start, cpu_s=time.process_time() - cpu)
        return out
    summary = crawl_summary(run)
    shape = crawl_shape(run["t"], run["marker_M"], run["in_contact_M"], run["friction"][:, 0], run["fin"].spec.frequency, summary["wave_direction_x"])
    summary.pop("wall_s", None)
    out.update(summary=summary, shape=shape.as_dict(), fin_weight_N=float(run["fin"].plate.mass * scene.gravity),
               wall_s=time.perf_counter() - start, cpu_s=time.process_time() - cpu)
    return out


@dataclass
class TrialCache:
    """Results of trials as JSON files in `folder` (one file per trial key)."""

    folder: Path
    hits: int = field(default=0)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def path(self, trial: Trial) -> Path:
        return self.folder / f"{trial.key()}.json"

    def get(self, trial: Trial) -> dict | None:
        path = self.path(trial)
        if path.is_file():
            self.hits += 1
            return json.loads(path.read_text())
        return None

    def put(self, trial: Trial, result: dict) -> None:
        tmp = self.path(trial).with_suffix(".tmp")
        tmp.write_text(json.dumps(result, indent=1))
        os.replace(tmp, self.path(trial))  # atomic: a killed run leaves no half-written result


def _worker_init() -> None:
    for var in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def evaluate_trials(trials: list[Trial], cache: TrialCache, workers: int = 1, log=print, what: str = "crawl") -> list[dict]:
    """Results of `trials` in order: cached ones read, the others run on `workers` processes
    (1: in this process) and cached as they finish. `log` gets one line per finished trial (and
    a tqdm bar is shown on a terminal), so a long calibration reports progress in a log file too."""
    results: list[dict | None] = [cache.get(t) for t in trials]
    first: dict = {}  # a trial asked for twice runs once
    for i, t in enumerate(trials):
        first.setdefault(t, i)
    todo = [i for i, r in enumerate(results) if r is None and first[trials[i]] == i]
    if len(trials) > len(todo):
        log(f"{what}: {len(trials) - len(todo)} of {len(trials)} trials from the cache ({cache.folder})")
    if not todo:
        return results  # type: ignore[return-value]
    from tqdm import tqdm

    bar = tqdm(total=len(todo), desc=what, unit="crawl", disable=not sys.stderr.isatty(), leave=False)
    started = time.perf_counter()

    def done(i: int, result: dict, k: int) -> None:
        cache.put(trials[i], result)
        results[i] = result
        bar.update(1)
        what_ = result.get("error") or f"thrust {result['summary']['mean_thrust_N']:+.4f} N"
        log(f"{what} [{k}/{len(todo)}, {time.perf_counter() - started:.0f} s] {trials[i].label()}: {what_} ({result['wall_s']:.0f} s)")

    if workers <= 1 or len(todo) == 1:
        for k, i in enumerate(todo, 1):
            done(i, run_trial(trials[i]), k)
    else:
        import multiprocessing

        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init) as pool:
            futures = {pool.submit(run_trial, trials[i]): i for i in todo}
            for k, fut in enumerate(as_completed(futures), 1):
                done(futures[fut], fut.result(), k)
    bar.close()
    for i, t in enumerate(trials):
        if results[i] is None:
            results[i] = results[first[t]]
    return results  # type: ignore[return-value]
