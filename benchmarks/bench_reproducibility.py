"""Reproducibility benchmark: does a traveling-wave episode give the same thrust and work whatever
the CPU's BLAS kernels and whatever micrometre the start is off by?

Run it by hand, in a command of its own (it sets OPENBLAS_CORETYPE for its worker processes;
tests and CI never touch OpenBLAS's settings):

    fufgym bench reproducibility [--quick] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_reproducibility.py [--quick]

For each scene (paper-rig, light-touch) and preset (fast; also balanced without --quick) it runs
the env's nominal traveling-wave episode (fufgym/FinCrawl-v0, mu 0.6, 5 s) in fresh processes:
1. under each OpenBLAS kernel set (the machine's default, Haswell, Sandybridge, Prescott), from the
   unperturbed formed fin: the formation's branch signature, the largest difference of the formed
   coordinates from the default kernels' and the episode's mean thrust and positive work;
2. from the formed fin perturbed by the env's start randomisation (randomization.start_perturbation
   = 1 um) with several seeds: mean, spread and 95 % confidence interval of thrust and work.
The formed fin is solved in each process (the form cache is per process), so the kernel sets
reach the formation too.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._common import REPO_ROOT, machine_line, publish, table  # noqa: E402

CORETYPES = (None, "Haswell", "Sandybridge", "Prescott")
SCENES = ("paper-rig", "light-touch")
SEEDS = (1, 2, 3, 4, 5, 6, 7, 8)
QUICK_SEEDS = (1, 2, 3, 4)
FRICTION = 0.6


def episode(scene: str, fidelity: str, perturbation: float, seed: int) -> dict:
    """One traveling-wave episode in this process: formed-fin signature and coordinates' summary,
    mean thrust [N] and positive work [J] over the 5 s episode."""
    import gymnasium as gym
    import numpy as np

    import fufgym  # noqa: F401  (registers the envs)

    env = gym.make("fufgym/FinCrawl-v0", fidelity=fidelity, scene=scene, action={"mode": "residual"},
                   randomization={"friction": [FRICTION, FRICTION], "start_perturbation": perturbation})
    obs, info = env.reset(seed=seed)
    sim = env.unwrapped.sim
    q0 = np.asarray(sim.model.q0)
    offsets = sim.model.fin.buckle_offsets(q0)
    thrust, work, steps = [], 0.0, 0
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    while True:
        obs, reward, terminated, truncated, info = env.step(zero)
        if "physics_error" in info:
            return {"error": info["physics_error"]}
        thrust.append(info["thrust"])
        work += info["positive_work"]
        steps += 1
        if terminated or truncated:
            break
    env.close()
    return {"signature": [int(np.sign(o)) for o in offsets], "offsets_mm": [float(1e3 * o) for o in offsets], "q0": q0.tolist(),
            "thrust": float(np.mean(thrust)), "work": float(work), "steps": steps}


def _worker(args: list[str]) -> int:
    scene, fidelity, perturbation, seed = args[0], args[1], float(args[2]), int(args[3])
    print(json.dumps(episode(scene, fidelity, perturbation, seed)))
    return 0


def _run(scene: str, fidelity: str, perturbation: float, seed: int, coretype: str | None) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    env.pop("OPENBLAS_CORETYPE", None)
    if coretype:
        env["OPENBLAS_CORETYPE"] = coretype
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get("PYTHONPATH")]))
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", scene, fidelity, str(perturbation), str(seed)],
                         capture_output=True, text=True, env=env, cwd=str(REPO_ROOT))
    if out.returncode != 0:
        raise RuntimeError(f"worker ({scene}, {fidelity}, coretype {coretype}) failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _ci95(values):
    """(mean, half-width of the 95 % confidence interval of the mean: Student t)."""
    import numpy as np
    from scipy import stats

    v = np.asarray(values, float)
    if v.size < 2:
        return float(v.mean()), float("nan")
    return float(v.mean()), float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size))


def run(quick: bool = False, markdown: str | None = None) -> int:
    import numpy as np
    from tqdm import tqdm

    presets = ("fast",) if quick else ("fast", "balanced")
    seeds = QUICK_SEEDS if quick else SEEDS
    lines = [machine_line(), "", "Traveling-wave episode (fufgym/FinCrawl-v0, nominal 30 deg / 90 deg lag / 1 Hz, mu 0.6, 5 s)", ""]
    kernel_rows, start_rows = [], []
    jobs = [(s, p) for s in SCENES for p in presets]
    bar = tqdm(total=len(jobs) * (len(CORETYPES) + len(seeds)), desc="reproducibility", unit="episode", disable=not sys.stderr.isatty())
    for scene, preset in jobs:
        base = None
        for coretype in CORETYPES:
            r = _run(scene, preset, 0.0, 0, coretype)
            bar.update(1)
            if "error" in r:
                kernel_rows.append([scene, preset, coretype or "default", "physics error", "", "", "", r["error"][:60]])
                continue
            base = base or r
            dq = float(np.max(np.abs(np.array(r["q0"]) - np.array(base["q0"]))))
            kernel_rows.append([scene, preset, coretype or "default", "".join("+" if s > 0 else "-" for s in r["signature"]), f"{dq:.1e}",
                                f"{r['thrust']:.5f}", f"{100 * (r['thrust'] / base['thrust'] - 1):+.3f}", f"{r['work']:.5f}", f"{100 * (r['work'] / base['work'] - 1):+.3f}"])
        runs = [_run(scene, preset, 1e-6, seed, None) for seed in seeds for _ in [bar.update(1)]]
        ok = [r for r in runs if "error" not in r]
        thrust, work = [r["thrust"] for r in ok], [r["work"] for r in ok]
        (tm, th), (wm, wh) = _ci95(thrust), _ci95(work)
        start_rows.append([scene, preset, f"{len(ok)}/{len(runs)}", f"{tm:.5f}", f"{100 * np.ptp(thrust) / abs(tm):.3f}", f"{100 * th / abs(tm):.3f}",
                           f"{wm:.5f}", f"{100 * np.ptp(work) / abs(wm):.3f}", f"{100 * wh / abs(wm):.3f}"])
    bar.close()
    lines.append("1. OpenBLAS kernel sets (fresh processes; formed fin unperturbed; differences against the default kernels)")
    lines += table(["scene", "preset", "kernels", "branch", "max |dq0|", "thrust [N]", "d thrust [%]", "work [J]", "d work [%]"], kernel_rows, "lllllrrrr")
    lines += ["", f"2. Start randomised by 1 um (randomization.start_perturbation), seeds {seeds[0]}..{seeds[-1]}: spread = (max - min) / mean, CI = 95 % interval of the mean"]
    lines += table(["scene", "preset", "episodes", "thrust [N]", "spread [%]", "CI [%]", "work [J]", "spread [%]", "CI [%]"], start_rows, "lllrrrrrr")
    return publish(lines, markdown)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        raise SystemExit(_worker(sys.argv[2:]))
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--markdown")
    a = parser.parse_args()
    raise SystemExit(run(quick=a.quick, markdown=a.markdown))
