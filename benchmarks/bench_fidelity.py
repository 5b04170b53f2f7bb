"""Fidelity benchmark: each preset's error against the converged reference and its speed, on the
paper-rig, in one run on one core.

    fufgym bench fidelity [--quick] [--json] [--markdown FILE]       presets against the stored reference
    fufgym bench fidelity --stage reference [--plot FILE]            the convergence study; rewrites the reference
    fufgym bench fidelity --stage pareto [--plot FILE]               error against cost over the knob combinations tried
    fufgym bench fidelity --stage ranking [--json]                   do the presets rank the grid's gaits as a fine mesh does?

The episode (benchmarks/fidelity_runs.py): the nominal gait of the tethered env at mu = 0.6 for
4 s; thrust and positive work over t in (1, 4] s, marker M every 0.1 s. The reference is stored
in benchmarks/reference/fidelity.json (its trajectory summary and the convergence table that
justifies it), so the presets stage compares against it in minutes instead of recomputing it.

Speed is the steady rate: env steps in the window per CPU second of those steps (the process's
CPU time, so waiting for a shared core does not count), the fastest of interleaved rounds (fast,
balanced, accurate, fast, balanced, accurate, ...), and as a cost ratio against the fast preset
measured in the same run, which carries over between machines better than the absolute rate. The machine,
the thread settings and the load average are printed at the start and the end of each stage.

The measuring process runs with one thread (it re-executes itself with the thread variables set).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._common import REPO_ROOT, machine_line, publish, reexec_single_core, stage_line, table  # noqa: E402

REFERENCE_FILE = REPO_ROOT / "benchmarks" / "reference" / "fidelity.json"
PRESETS = ("fast", "balanced", "accurate")
# The targets per preset: |thrust error| and |work error| (fractions), marker M RMS [mm], env
# steps per CPU second (fast: the target 100, the floor 50).
TARGETS = {
    "fast": {"error": 0.05, "marker_rms_mm": 3.0, "rate": 100.0, "floor": 50.0},
    "balanced": {"error": 0.02, "marker_rms_mm": 1.0, "rate": 30.0},
    "accurate": {"error": 0.005, "marker_rms_mm": 0.3, "rate": 8.0},
}
STAGES = ("presets", "reference", "pareto", "ranking")


def load_reference(path: Path = REFERENCE_FILE) -> dict:
    """The stored reference summary; a clear error naming the regenerating command if missing."""
    if not path.exists():
        raise FileNotFoundError(f"no stored fidelity reference at {path}: run `fufgym bench fidelity --stage reference` to compute it")
    return json.loads(path.read_text())


def met(preset: str, row: dict) -> str:
    """'met' or the list of targets the row misses."""
    t = TARGETS.get(preset)
    if t is None:
        return ""
    missed = []
    if not abs(row["thrust_error"]) <= t["error"]:
        missed.append("thrust")
    if not abs(row["work_error"]) <= t["error"]:
        missed.append("work")
    if not row["marker_rms_mm"] <= t["marker_rms_mm"]:
        missed.append("M")
    if not row["env_steps_per_cpu_s"] >= t["rate"]:
        floor = t.get("floor")
        missed.append("speed" if floor is None or row["env_steps_per_cpu_s"] < floor else "speed (floor met)")
    return "met" if not missed else "missed: " + ", ".join(missed)


def preset_rows(quick: bool, progress=print) -> tuple[list[dict], list[str]]:
    """One row per preset (errors against the stored reference, best steady speed of the rounds)
    and the stage's log lines."""
    from benchmarks.fidelity_runs import errors, load_average, measures, run_episode
    from fufgym.machine import cpu_model

    reference = load_reference()
    rounds = 2 if quick else 3
    log = [stage_line("presets start")]
    best: dict[str, dict] = {}
    for k in range(rounds):
        for name in PRESETS:
            progress(f"  round {k + 1}/{rounds}: {name} ...")
            run = run_episode(name)
            m = measures(run)
            if name not in best:
                best[name] = dict(run=run, rate=m["env_steps_per_cpu_s"])
            else:
                # The physics is deterministic: a round that differs is a defect, not noise.
                if run["thrust"] != best[name]["run"]["thrust"]:
                    raise RuntimeError(f"{name}: the episode's thrust differs between rounds (the physics should be deterministic)")
                best[name]["rate"] = max(best[name]["rate"], m["env_steps_per_cpu_s"])
    log.append(stage_line("presets end"))
    cpu, load = cpu_model(), round(load_average(), 2)
    rows = []
    for name in PRESETS:
        run = best[name]["run"]
        e = errors(run, reference)
        m = measures(run)
        rows.append({
            "preset": name,
            "dof": run["dof"],
            "thrust": m["thrust"],
            "thrust_error": e["thrust_error"],
            "work": m["work"],
            "work_error": e["work_error"],
            "marker_rms_mm": e["marker_rms_mm"],
            "marker_max_mm": e["marker_max_mm"],
            "env_steps_per_cpu_s": best[name]["rate"],
            "cost_vs_fast": best["fast"]["rate"] / best[name]["rate"] if best[name]["rate"] > 0 else math.nan,
            "physics_steps": run["physics_steps"],
            "rejected": run["rejected"],
            "cpu": cpu,
            "load": load,
        })
    return rows, log


def presets_lines(rows: list[dict], log: list[str], reference: dict) -> list[str]:
    from benchmarks.fidelity_runs import EPISODE

    ref = reference["measures"]
    lines = [
        f"episode: {EPISODE}; thrust and positive work over t in (1, 4] s, marker M every 0.1 s",
        f"reference ({REFERENCE_FILE.relative_to(REPO_ROOT)}): {reference['label']}, {reference['dof']} DOF: thrust {ref['thrust']:.4f} N, work {ref['work']:.4f} J"
        + (f"; its own estimated error: {reference['estimated_error']}" if reference.get("estimated_error") else ""),
        "",
    ]
    lines += log[:1]
    head = ["preset", "DOF", "thrust N", "err %", "work J", "err %", "M rms mm", "M max mm", "env st/CPU s", "cost x fast", "phys st", "rej", "targets"]
    body = []
    for r in rows:
        body.append([
            r["preset"], r["dof"], f"{r['thrust']:.4f}", f"{100 * r['thrust_error']:+.2f}", f"{r['work']:.4f}", f"{100 * r['work_error']:+.2f}",
            f"{r['marker_rms_mm']:.2f}", f"{r['marker_max_mm']:.2f}", f"{r['env_steps_per_cpu_s']:.1f}", f"{r['cost_vs_fast']:.2f}",
            r["physics_steps"], r["rejected"], met(r["preset"], r),
        ])
    lines += table(head, body, "lrrrrrrrrrrrl")
    lines += log[1:]
    lines.append(
        "targets: fast within 5 % (thrust, work), M rms <= 3 mm, >= 100 env st/CPU s (floor 50); balanced 2 %, 1 mm, >= 30; accurate 0.5 %, 0.3 mm, >= 8. "
        "env st/CPU s: the window's steps per CPU second, fastest of the interleaved rounds; cost x fast: CPU time per step against fast's, both at their fastest round of this run."
    )
    return lines


def run(quick: bool = False, markdown: str | None = None, plot: str | None = None, json_out: bool = False, stage: str = "presets", fresh: bool = False) -> int:
    code = reexec_single_core(__file__, _argv(quick, markdown, plot, json_out, stage, fresh))
    if code is not None:
        return code
    from fufgym.envs.vector import warm_up

    warm_up()
    say = (lambda s: print(s, file=sys.stderr, flush=True)) if json_out else (lambda s: print(s, flush=True))
    header = [f"fufgym fidelity benchmark, stage {stage} ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", machine_line(), ""]
    if stage == "presets":
        reference = load_reference()
        rows, log = preset_rows(quick, progress=say)
        if json_out:
            keys = ("preset", "thrust_error", "work_error", "marker_rms_mm", "env_steps_per_cpu_s", "cpu", "load", "dof", "marker_max_mm", "cost_vs_fast")
            print(json.dumps([{k: r[k] for k in keys} for r in rows], indent=1))
            return 0
        return publish(header + presets_lines(rows, log, reference), markdown)
    from benchmarks import fidelity_study

    if stage == "reference":
        lines = fidelity_study.reference_study(quick=quick, fresh=fresh, plot=plot, progress=say)
    elif stage == "pareto":
        lines = fidelity_study.pareto_study(quick=quick, fresh=fresh, plot=plot, progress=say)
    elif stage == "ranking":
        lines, rows = fidelity_study.ranking_study(progress=say)
        if json_out:
            print(json.dumps(rows, indent=1))
            return 0
    else:
        raise ValueError(f"unknown stage {stage!r}; choose one of {', '.join(STAGES)}")
    return publish(header + lines, markdown)


def _argv(quick, markdown, plot, json_out, stage, fresh) -> list[str]:
    out = ["--stage", stage]
    out += ["--quick"] if quick else []
    out += ["--markdown", markdown] if markdown else []
    out += ["--plot", plot] if plot else []
    out += ["--json"] if json_out else []
    out += ["--fresh"] if fresh else []
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stage", choices=STAGES, default="presets", help="presets (default): against the stored reference; reference: the convergence study; pareto: error against cost; ranking: the grid's gaits ranked per preset against a fine mesh")
    p.add_argument("--quick", action="store_true", help="presets: 2 rounds instead of 3 (about 2 minutes)")
    p.add_argument("--json", action="store_true", help="presets, ranking: print the rows as a JSON list")
    p.add_argument("--fresh", action="store_true", help="reference/pareto: re-run cached episodes")
    p.add_argument("--markdown", metavar="FILE", help="also write the tables to FILE")
    p.add_argument("--plot", metavar="FILE", help="reference/pareto: draw the figure to FILE (PNG)")
    a = p.parse_args(argv)
    return run(quick=a.quick, markdown=a.markdown, plot=a.plot, json_out=a.json, stage=a.stage, fresh=a.fresh)


if __name__ == "__main__":
    raise SystemExit(main())
