"""The studies behind the fidelity presets: the convergence study that defines the reference, and
the error-against-cost front over the knob combinations tried.

    fufgym bench fidelity --stage reference [--plot FILE] [--fresh]
    fufgym bench fidelity --stage pareto [--plot FILE] [--fresh]

Both run the benchmark episode (benchmarks/fidelity_runs.py) through its cache, so a re-run only
computes what is new. The reference stage rewrites benchmarks/reference/fidelity.json.
"""

from __future__ import annotations

import json
import math
import subprocess
import time

import numpy as np

from benchmarks._common import REPO_ROOT, machine_line, stage_line, table
from benchmarks.fidelity_runs import EPISODE, cached_episode, errors, load_average, measures, resolve

# The model's knobs of the reference: the accurate preset's quadrature and Newton mode, the ground
# penalty 1e7 N/m^3 (sinks the pressed fin about 0.5 mm), 1 ms steps, Newton to rtol 1e-8.
REFERENCE_BASE = {"preset": "accurate", "h_max": 0.001, "rtol": 1e-8, "atol": 1e-10, "contact_stiffness": 1e7}
# Each family refines one knob from the middle mesh (10 x 8) or, for the mesh, doubles both
# divisions; the reference is the finest mesh at the base's step and tolerance.
MIDDLE = dict(REFERENCE_BASE, n_radial=10, n_per_bay=8)
FAMILIES = {
    "mesh": [dict(REFERENCE_BASE, n_radial=5, n_per_bay=4), MIDDLE, dict(REFERENCE_BASE, n_radial=20, n_per_bay=16)],
    "step": [dict(MIDDLE, h_max=0.002), MIDDLE, dict(MIDDLE, h_max=0.0005)],
    "tolerance": [dict(MIDDLE, rtol=1e-6), MIDDLE, dict(MIDDLE, rtol=1e-10, atol=1e-12)],
    "penalty": [MIDDLE, dict(MIDDLE, contact_stiffness=3e7)],
}
# The ground penalty is part of the calibrated model (the calibration fitted the rubber with 1e7
# N/m^3): its family shows the sensitivity to the ground's stiffness, it is not refined.
MODEL_FAMILIES = ("penalty",)
REFERENCE_KNOBS = FAMILIES["mesh"][-1]
REFERENCE_FILE_NAME = "benchmarks/reference/fidelity.json"
CONVERGED = 0.005  # the next refinement moves thrust and work by less than this fraction


def label(knobs: dict) -> str:
    f = resolve(knobs)
    extra = []
    if f["chuck_cells"] is not None:
        extra.append(f"chuck {f['chuck_cells']}")
    if f["radial_grading"] != 1.0:
        extra.append(f"grading {f['radial_grading']:g}")
    return f"{f['n_radial']}x{f['n_per_bay']}" + (f" ({', '.join(extra)})" if extra else "") + f", h {1e3 * f['h_max']:g} ms, rtol {f['rtol']:g}, {f['quadrature']}, {f['newton']}, penalty {f['contact_stiffness']:.0e}"


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def richardson(values: list[float], ratio: float = 2.0) -> tuple[float, float] | None:
    """(observed order p, extrapolated value) from the last three values of a sequence refined by
    `ratio` each time, or None where the changes do not shrink monotonically (no asymptotic range)."""
    if len(values) < 3:
        return None
    a, b, c = values[-3:]
    d1, d2 = b - a, c - b
    if d1 == 0 or d2 == 0 or d1 * d2 < 0 or abs(d2) >= abs(d1):
        return None
    p = math.log(abs(d1 / d2)) / math.log(ratio)
    return p, c + d2 / (ratio**p - 1.0)


def reference_study(quick: bool = False, fresh: bool = False, plot: str | None = None, progress=print) -> list[str]:
    """Run the families, print the convergence table, write the reference file (and the plot)."""
    lines = [stage_line("reference start"), f"episode: {EPISODE}", ""]
    runs: dict[str, dict] = {}
    plan = [(fam, k) for fam, ks in FAMILIES.items() for k in ks]
    for i, (fam, knobs) in enumerate(plan):
        name = label(knobs)
        if name not in runs:
            progress(f"  [{i + 1}/{len(plan)}] {fam}: {name} ...")
            runs[name] = cached_episode(knobs, fresh=fresh)
            if runs[name]["error"]:
                raise RuntimeError(f"reference study: {name} failed: {runs[name]['error']}")
    head = ["family", "run", "DOF", "thrust N", "change %", "work J", "change %", "M change mm", "CPU s", "rej"]
    body = []
    verdict = {}
    for fam, ks in FAMILIES.items():
        prev = None
        for knobs in ks:
            r = runs[label(knobs)]
            m = measures(r)
            if prev is None:
                ch = ("", "", "")
            else:
                e = errors(r, prev)  # against the coarser step of the family
                ch = (f"{100 * e['thrust_error']:+.2f}", f"{100 * e['work_error']:+.2f}", f"{e['marker_rms_mm']:.2f}")
                verdict[fam] = max(abs(e["thrust_error"]), abs(e["work_error"]))
            body.append([fam, label(knobs), r["dof"], f"{m['thrust']:.4f}", ch[0], f"{m['work']:.4f}", ch[1], ch[2], f"{r['cpu']:.0f}", r["rejected"]])
            prev = r
    lines += table(head, body, "llrrrrrrrr")
    lines.append("change: against the previous run of the family (thrust, work as % of it; M: RMS distance of the trajectories).")
    lines.append("")
    mesh_thrust = [measures(runs[label(k)])["thrust"] for k in FAMILIES["mesh"]]
    mesh_work = [measures(runs[label(k)])["work"] for k in FAMILIES["mesh"]]
    rt, rw = richardson(mesh_thrust), richardson(mesh_work)
    estimate = {}
    for fam, v in verdict.items():
        if fam in MODEL_FAMILIES:
            lines.append(f"{fam:9s}: a 3x stiffer ground moves thrust/work by up to {100 * v:.2f} % (a model parameter, the calibrated ground's 1e7 N/m^3: not refined)")
            continue
        lines.append(f"{fam:9s}: last refinement moves thrust/work by up to {100 * v:.2f} % -> {'converged' if v < CONVERGED else 'NOT converged'} (criterion {100 * CONVERGED:g} %)")
        estimate[fam] = v
    for what, r, vals in (("thrust", rt, mesh_thrust), ("work", rw, mesh_work)):
        if r is None:
            lines.append(f"mesh Richardson ({what}): changes do not shrink monotonically ({', '.join(f'{x:.4f}' for x in vals)}): no extrapolation")
        else:
            p, ext = r
            lines.append(f"mesh Richardson ({what}): observed order {p:.2f}, extrapolated {ext:.4f} (finest {vals[-1]:.4f}: {100 * (vals[-1] - ext) / abs(ext):+.2f} % from it)")
            estimate[f"mesh_{what}_extrapolated"] = ext
    ref_run = runs[label(REFERENCE_KNOBS)]
    m = measures(ref_run)
    est_text = ", ".join(f"last {fam} refinement {100 * v:.2f} %" for fam, v in verdict.items() if fam not in MODEL_FAMILIES)
    if rt is not None:
        est_text += f"; mesh extrapolation: thrust {100 * (m['thrust'] - rt[1]) / abs(rt[1]):+.2f} %"
    if rw is not None:
        est_text += f", work {100 * (m['work'] - rw[1]) / abs(rw[1]):+.2f} %"
    summary = {
        "label": label(REFERENCE_KNOBS),
        "episode": EPISODE,
        "command": "fufgym bench fidelity --stage reference",
        "generated": time.strftime("%Y-%m-%d %H:%M"),
        "commit": _commit(),
        "machine": machine_line(),
        "fidelity": ref_run["fidelity"],
        "dof": ref_run["dof"],
        "measures": {"thrust": m["thrust"], "work": m["work"]},
        "estimated_error": est_text,
        "refinement": {fam: v for fam, v in verdict.items() if fam not in MODEL_FAMILIES},
        "model_sensitivity": {fam: v for fam, v in verdict.items() if fam in MODEL_FAMILIES},
        "extrapolated": {k: v for k, v in estimate.items() if k.endswith("extrapolated")},
        "thrust": ref_run["thrust"],
        "work": ref_run["work"],
        "marker": ref_run["marker"],
        "convergence": [dict(zip(head, row)) for row in body],
    }
    path = REPO_ROOT / REFERENCE_FILE_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1) + "\n")
    lines += ["", f"wrote {REFERENCE_FILE_NAME} (reference: {summary['label']}, {summary['dof']} DOF)"]
    if plot:
        _plot_convergence(runs, plot)
        lines.append(f"wrote {plot}")
    lines.append(stage_line("reference end"))
    return lines


def _plot_convergence(runs: dict, path: str) -> None:
    """Mesh panel: each mesh's distance to the Richardson-extrapolated value (or to the finest
    mesh where the sequence has no asymptotic range); step panel: each step's distance to the
    finest step's run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    ax = axes[0]
    mesh = [runs[label(k)] for k in FAMILIES["mesh"]]
    dof = [r["dof"] for r in mesh]
    for what, marker in (("thrust", "o-"), ("work", "s--")):
        values = [measures(r)[what] for r in mesh]
        rich = richardson(values)
        target, against = (rich[1], f"extrapolated (order {rich[0]:.2f})") if rich else (values[-1], "the finest mesh")
        ys = [100 * abs(v - target) / abs(target) for v in values]
        keep = [i for i, y in enumerate(ys) if y > 0]
        ax.loglog([dof[i] for i in keep], [ys[i] for i in keep], marker, label=f"{what} vs {against}")
    ax.set_xlabel("DOF")
    ax.set_title("mesh (5x4, 10x8, 20x16 at 1 ms, rtol 1e-8)", fontsize=9)
    ax = axes[1]
    ks = FAMILIES["step"][:-1]
    finest = runs[label(FAMILIES["step"][-1])]
    hs = [1e3 * resolve(k)["h_max"] for k in ks]
    for what, marker in (("thrust_error", "o-"), ("work_error", "s--")):
        ax.loglog(hs, [100 * abs(errors(runs[label(k)], finest)[what]) for k in ks], marker, label=what.replace("_error", "") + " vs h = 0.5 ms")
    ax.set_xlabel("time step h [ms]")
    ax.set_title("step on 10x8 (rtol 1e-8)", fontsize=9)
    for ax in axes:
        ax.axhline(100 * CONVERGED, color="0.5", lw=0.8, ls=":", label="0.5 %")
        ax.set_ylabel("|difference| [%]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("convergence of the benchmark episode (paper-rig, nominal gait, mu 0.6, penalty 1e7 N/m^3)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---- the front ----------------------------------------------------------------------------------
# Knob combinations tried for the presets: the mesh (radial cells, their split between chuck and
# free part, grading toward the edge), the quadrature, the step, the Newton tolerance and mode,
# and the ground penalty. Each sets every knob the episode reads, so it names the same physics
# whatever the presets are defined as (the presets are added by name).
LOOSE = {"quadrature": "gauss3", "h_max": 0.005, "rtol": 1e-2, "newton": "per-step"}  # the solver knobs of the former fast preset
TIGHT = {"quadrature": "gauss6", "h_max": 0.005, "rtol": 1e-5, "newton": "modified"}  # those of the former balanced preset


def _combination(nr: int, nb: int, chuck: int | None, grading: float, solver: dict, penalty: float, **change) -> dict:
    return {"preset": "fast", "n_radial": nr, "n_per_bay": nb, "chuck_cells": chuck, "radial_grading": grading, **solver, "contact_stiffness": penalty, **change}


# The fast preset before the paper-rig: 5 x 2 cells, three of five radial cells in the chuck.
FORMER_FAST = _combination(5, 2, None, 1.0, LOOSE, 3e5)


def _candidates() -> list[dict]:
    out: list[dict] = [{"preset": p} for p in ("fast", "balanced", "accurate")]
    # The former fast preset and one knob changed.
    out.append(FORMER_FAST)
    for change in ({"rtol": 1e-4}, {"quadrature": "gauss6"}, {"contact_stiffness": 3e6}, {"contact_stiffness": 1e7}, {"newton": "modified"}, {"h_max": 0.0025}):
        out.append(_combination(5, 2, None, 1.0, LOOSE, 3e5, **change))
    # Meshes at the tight solver knobs and the model's penalty 1e7 N/m^3.
    meshes = [
        (5, 2, 2, 1.0), (4, 2, 1, 1.0), (5, 4, None, 1.0), (5, 4, 1, 1.0), (5, 4, 2, 1.0), (6, 4, 2, 1.0), (6, 4, 3, 1.0), (8, 4, 4, 1.0),
        (10, 4, None, 1.0), (10, 6, None, 1.0), (10, 8, None, 1.0), (5, 6, 2, 1.0), (5, 8, 2, 1.0),
        (5, 4, 2, 0.6), (6, 4, 2, 0.6), (6, 4, 3, 0.6), (8, 4, 3, 0.6),
    ]
    for nr, nb, chuck, grading in meshes:
        out.append(_combination(nr, nb, chuck, grading, TIGHT, 1e7))
    # The 5 x 4 mesh with two cells in the chuck: solver knobs and penalty.
    for penalty, change in ((3e5, {}), (1e7, {}), (3e6, {}), (1e7, {"quadrature": "gauss6"}), (1e7, {"rtol": 1e-3}), (1e7, {"h_max": 0.01})):
        out.append(_combination(5, 4, 2, 1.0, LOOSE, penalty, **change))
    for change in ({"rtol": 1e-3}, {"newton": "per-step"}, {"quadrature": "gauss3"}):
        out.append(_combination(5, 4, 2, 1.0, TIGHT, 1e7, **change))
    # The fast preset's solver knobs (and the step, Newton mode and tolerance around them).
    for change in ({"newton": "modified"}, {"h_max": 0.01}, {"h_max": 0.01, "newton": "modified"}, {"rtol": 3e-2}):
        out.append(_combination(5, 4, 2, 1.0, LOOSE, 3e6, **change))
    # Finer meshes at the loose solver knobs.
    for nr, nb, chuck, penalty in ((5, 6, 2, 1e7), (5, 8, 2, 1e7), (5, 8, 2, 3e6), (5, 6, None, 1e7), (6, 6, 3, 1e7), (10, 6, None, 1e7)):
        out.append(_combination(nr, nb, chuck, 1.0, LOOSE, penalty))
    return out


CANDIDATES: list[dict] = _candidates()


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated (error, cost) points (both minimised), by increasing cost."""
    order = sorted(range(len(points)), key=lambda i: (points[i][1], points[i][0]))
    front, best = [], math.inf
    for i in order:
        e = points[i][0]
        if e < best:
            front.append(i)
            best = e
    return front


def pareto_study(quick: bool = False, fresh: bool = False, plot: str | None = None, progress=print, candidates: list[dict] | None = None) -> list[str]:
    """Every candidate against the stored reference: error (the larger of |thrust| and |work|
    error) and CPU time per env step; the non-dominated ones marked."""
    from benchmarks.bench_fidelity import load_reference

    reference = load_reference()
    candidates = candidates or CANDIDATES
    lines = [stage_line("pareto start"), f"episode: {EPISODE}; reference: {reference['label']}", ""]
    from benchmarks.fidelity_runs import key_of

    rows, seen = [], set()
    for i, knobs in enumerate(candidates):
        key = key_of(resolve(knobs))
        if key in seen:  # a preset's knobs listed again as a combination
            continue
        seen.add(key)
        progress(f"  [{i + 1}/{len(candidates)}] {label(knobs)} ...")
        r = cached_episode(knobs, fresh=fresh)
        m, e = measures(r), errors(r, reference)
        err = max(abs(e["thrust_error"]), abs(e["work_error"]))
        rows.append(dict(knobs=knobs, name=resolve(knobs)["name"], label=label(knobs), dof=r["dof"], error=err, cost=1.0 / m["env_steps_per_cpu_s"], **e, rate=m["env_steps_per_cpu_s"]))
    ok = [i for i, r in enumerate(rows) if math.isfinite(r["error"])]
    front = set(ok[j] for j in pareto_front([(rows[i]["error"], rows[i]["cost"]) for i in ok]))
    head = ["", "knobs", "DOF", "thrust err %", "work err %", "M rms mm", "env st/CPU s"]
    body = []
    for i in sorted(range(len(rows)), key=lambda i: rows[i]["cost"]):
        r = rows[i]
        body.append(["*" if i in front else "", (r["name"] + ": " if r["name"] != "custom" else "") + r["label"], r["dof"], f"{100 * r['thrust_error']:+.2f}", f"{100 * r['work_error']:+.2f}", f"{r['marker_rms_mm']:.2f}", f"{r['rate']:.1f}"])
    lines += table(head, body, "llrrrrr")
    lines.append("* = on the front (no other combination is both cheaper and closer in the larger of the thrust and work errors); env st/CPU s from the cached run (its CPU time when it ran).")
    if plot:
        _plot_front(rows, front, plot, reference)
        lines.append(f"wrote {plot}")
    lines.append(stage_line("pareto end"))
    return lines


def _plot_front(rows: list[dict], front: set, path: str, reference: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchmarks.bench_fidelity import TARGETS

    fig, ax = plt.subplots(figsize=(7, 5))
    xs = np.array([r["rate"] for r in rows])
    ys = np.array([100 * r["error"] for r in rows])
    ax.scatter(xs, ys, s=18, color="0.6", label="combination tried")
    f = sorted(front, key=lambda i: xs[i])
    ax.plot(xs[f], ys[f], "k-", lw=1, label="front")
    for i, r in enumerate(rows):
        if r["name"] in TARGETS:
            ax.scatter([xs[i]], [ys[i]], s=60, marker="*", zorder=3, label=f"preset {r['name']}")
    floor = 0.2  # [%] the plot's lower edge
    for name, t in TARGETS.items():
        ax.add_patch(plt.Rectangle((t["rate"], floor), 1e4, 100 * t["error"] - floor, fill=False, ls=":", lw=0.8))
        ax.annotate(f"{name} target", (t["rate"], 100 * t["error"]), fontsize=7, va="bottom")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(1.0, 300.0)
    ax.set_ylim(floor, 400.0)
    ax.set_xlabel("env steps per CPU second (steady, one core)")
    ax.set_ylabel("max(|thrust error|, |work error|) [%]")
    ax.set_title(f"error against speed (reference {reference['label'].split(',')[0]})", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---- what fidelity does to the gaits users pick ---------------------------------------------------
RANKING_FRICTION = (0.3, 0.6, 1.0)
# The ranking's reference: the 10 x 8 mesh at the tight solver knobs and the model's penalty (the
# finest mesh whose 180 grid episodes fit in about an hour per friction coefficient on one core).
RANKING_REFERENCE = _combination(10, 8, None, 1.0, TIGHT, 1e7)
GRID_CACHE = REPO_ROOT / "results" / "fidelity" / "grids"


def grid_rewards(knobs, mu: float, n_workers: int = 2, progress: bool = True) -> dict:
    """{wave label: episode reward} of the default 60-wave grid (agents' grid-search) at one mu on
    `knobs`, one deterministic episode per wave (seed 0), cached in results/fidelity/grids/."""
    from agents.evaluation import evaluate
    from benchmarks.fidelity_runs import key_of

    fidelity = resolve(knobs)
    path = GRID_CACHE / f"{key_of(fidelity, 5.0, mu)}.json"
    if path.exists():
        return json.loads(path.read_text())["rewards"]
    result = evaluate(["grid-search"], friction=[mu], episodes=1, env_config={"fidelity": fidelity}, n_workers=n_workers, progress=progress)
    rewards = {r["gait"]: float(r["reward"]) for r in result.grid_rows}
    GRID_CACHE.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"fidelity": fidelity, "mu": mu, "rewards": rewards, "cpu_seconds": result.cpu_seconds}, indent=1))
    return rewards


RANKED = {"fast": "fast", "balanced": "balanced", "former fast": FORMER_FAST}


def ranking_study(presets: dict | None = None, reference=None, friction=RANKING_FRICTION, n_workers: int = 2, progress=print) -> tuple[list[str], list[dict]]:
    """Spearman rank correlation of the grid's episode rewards of each of `presets` ({row name:
    preset name or knobs}, default RANKED) against `reference` (default RANKING_REFERENCE: the
    accurate preset's mesh and knobs) per mu, whether the best wave is the same, what the
    preset's pick scores on the reference and how many of the reference's five best waves are
    among the preset's five best. Returns (lines, rows)."""
    from scipy.stats import spearmanr

    reference = RANKING_REFERENCE if reference is None else reference
    presets = RANKED if presets is None else presets
    lines = [stage_line("ranking start"),
             f"default grid-search grid (60 waves: A 20-40 deg, lag 30-90 deg, f 0.25/0.5/1 Hz), one 5 s episode per wave, reference: {reference if isinstance(reference, str) else label(reference)}", ""]
    rows = []
    for mu in friction:
        progress(f"  mu {mu:g}: reference grid ...")
        ref = grid_rewards(reference, mu, n_workers)
        ref_best = max(ref, key=ref.get)
        top_ref = set(sorted(ref, key=ref.get)[-5:])
        for name, p in presets.items():
            progress(f"  mu {mu:g}: {name} grid ...")
            got = grid_rewards(p, mu, n_workers)
            waves = sorted(ref)
            rho = float(spearmanr([got[w] for w in waves], [ref[w] for w in waves]).statistic)
            pick = max(got, key=got.get)
            rows.append({"preset": name, "mu": mu, "spearman": rho, "best": pick, "reference_best": ref_best, "same_best": pick == ref_best,
                         "pick_on_reference": ref[pick], "reference_best_reward": ref[ref_best], "top5_shared": len(top_ref & set(sorted(got, key=got.get)[-5:]))})
    head = ["mu", "preset", "Spearman rho", "preset's best wave", "reference's best", "same", "pick on ref.", "best on ref.", "top-5 shared"]
    lines += table(head, [[f"{r['mu']:g}", r["preset"], f"{r['spearman']:.3f}", r["best"], r["reference_best"], "yes" if r["same_best"] else "no",
                           f"{r['pick_on_reference']:.2f}", f"{r['reference_best_reward']:.2f}", r["top5_shared"]] for r in rows], "llrllrrrr")
    lines.append("pick on ref.: the reference's episode reward of the preset's best wave; top-5 shared: of the reference's five best waves, how many are among the preset's five best.")
    lines.append(stage_line("ranking end"))
    return lines, rows
