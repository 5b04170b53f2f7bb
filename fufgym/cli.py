"""The `fufgym` command-line interface.

Each subcommand is a pair of functions, `configure_<name>(parser)` adding its arguments and
`run_<name>(args) -> int` doing the work, listed once in `SUBCOMMANDS`. To add a subcommand, write
that pair and append a `Subcommand` entry; `build_parser` and `main` need no change.

Only the standard library is imported at module level so that `fufgym --help` stays fast; the
physics, numpy, tqdm, ... are imported inside the `run_*` functions.

Exit codes: 0 success, 1 a failure (e.g. a validation case that fails or raises), 2 a usage error
(bad arguments, unknown names), 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from typing import Callable, Sequence

# One thread per process unless the user sets these: the physics factorises many small matrices
# and runs numba loops over tens to thousands of elements, where extra threads mostly wait on each
# other; on a shared 2-core machine at load 8 a 144-unknown LU took 80 ms with default OpenBLAS
# threads against 0.2 ms with one, and a coarse fin's force kernel 7 ms against ~50 us. numpy and
# numba read them when first imported, which happens after this module is loaded.
for _var in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


@dataclass(frozen=True)
class Subcommand:
    """One `fufgym <name>` subcommand."""

    name: str
    help: str
    description: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# --------------------------------------------------------------------------------------------
# fufgym validate
# --------------------------------------------------------------------------------------------

# Column order of the table and keys (in order) of the JSON contract.
VALIDATE_COLUMNS = ("case", "metric", "value", "reference", "error", "tolerance", "passed", "seconds")
_NUMBER_COLUMNS = ("value", "reference", "error", "tolerance", "seconds")


def configure_validate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "cases",
        nargs="*",
        metavar="CASE",
        help="validation cases to run (default: all registered cases, in registration order)",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print only a JSON list of result rows (keys: %s) to stdout" % ", ".join(VALIDATE_COLUMNS),
    )
    parser.add_argument(
        "--list",
        action="store_true",
        help="list the registered cases with their descriptions and sources instead of running them",
    )


def run_validate(args: argparse.Namespace) -> int:
    from physics.validation import registry

    registry.case_names()  # the physics cases first, in their order
    import fufgym.calibration.cases  # noqa: F401  (then the calibrated rig's cases)

    known = registry.case_names()
    names = list(dict.fromkeys(args.cases)) if args.cases else known  # dedupe, keep order

    # Check every name before running anything.
    unknown = [name for name in names if name not in known]
    if unknown:
        if not known:
            message = f"unknown validation case(s) {', '.join(map(repr, unknown))}; no cases are registered"
        elif len(unknown) == 1:
            message = str(registry.UnknownCaseError(unknown[0], known))
        else:
            message = f"unknown validation cases {', '.join(map(repr, unknown))}; known cases: {', '.join(known)}"
        print(f"fufgym validate: error: {message}", file=sys.stderr)
        return EXIT_USAGE

    if args.list:
        return _list_cases(registry, names, as_json=args.json)

    if not names:
        print("fufgym validate: no validation cases are registered", file=sys.stderr)

    import time

    from fufgym.compilation import announce_compilation
    from fufgym.progress import Progress

    rows: list[dict] = []
    n_passed = 0
    known_failures, unexpected_passes = [], []
    start = time.perf_counter()
    announce_compilation("validate")
    # On stderr: a bar on a terminal, else one line per case (a case can take minutes).
    progress = Progress(len(names), "validate", "case", every=0)
    for name in names:
        progress.set_postfix(f"running {name}")
        case_rows, passed = _run_one_case(registry, name, report=progress.write)
        reason = registry.get_case(name).known_failure
        if reason is not None:
            (unexpected_passes if passed else known_failures).append((name, reason))
            for row in case_rows:
                row["known_failure"] = True
        rows.extend(case_rows)
        n_passed += passed
        progress.set_postfix(f"{name} {'passed' if passed else 'failed (known)' if reason else 'FAILED'}")
        progress.update()
    progress.close()
    total_seconds = time.perf_counter() - start

    summary = f"{n_passed} of {len(names)} cases passed in {total_seconds:.2f} s"
    if known_failures:
        summary += f"; {len(known_failures)} known failure{'s' if len(known_failures) > 1 else ''} (the model does not meet these references):"
        summary += "".join(f"\n  {name}: {reason}" for name, reason in known_failures)
    if unexpected_passes:
        summary += "".join(f"\n  {name} passed although it is marked as a known failure: remove the mark" for name, _ in unexpected_passes)
    if args.json:
        import json

        print(json.dumps([_json_row(row) for row in rows], indent=2, allow_nan=False))
        print(summary, file=sys.stderr)
    else:
        print(format_table(rows))
        print(summary)
    # Success: every case passes, except those marked as known failures, which must fail.
    return EXIT_OK if n_passed + len(known_failures) == len(names) and not unexpected_passes else EXIT_FAILED


def _run_one_case(registry, name: str, report: Callable[[str], None]) -> tuple[list[dict], bool]:
    """Run one case; an exception (or no metrics at all) becomes one failed row."""
    import time

    nan = float("nan")
    start = time.perf_counter()
    try:
        result = registry.run_case(name)
    except Exception as exc:  # noqa: BLE001 - a failing case must not stop the others
        seconds = time.perf_counter() - start
        report(f"case {name!r} raised {type(exc).__name__}: {exc}")
        row = dict(case=name, metric="exception", value=nan, reference=nan, error=nan, tolerance=nan)
        return [dict(row, passed=False, seconds=seconds)], False
    rows = result.rows()
    if not rows:
        report(f"case {name!r} returned no metrics")
        row = dict(case=name, metric="no metrics", value=nan, reference=nan, error=nan, tolerance=nan)
        return [dict(row, passed=False, seconds=result.seconds)], False
    return rows, result.passed


def _list_cases(registry, names: list[str], as_json: bool) -> int:
    cases = [registry.get_case(name) for name in names]
    if as_json:
        import json

        listing = [{"name": c.name, "description": c.description, "source": c.source, "known_failure": c.known_failure} for c in cases]
        print(json.dumps(listing, indent=2))
        return EXIT_OK
    if not cases:
        print("no validation cases are registered")
    for case in cases:
        print(case.name)
        print(f"    {case.description}")
        print(f"    source: {case.source}")
        if case.known_failure:
            print(f"    known failure: {case.known_failure}")
    return EXIT_OK


def _json_row(row: dict) -> dict:
    """A row with exactly the contract's keys; non-finite numbers become null."""
    import math

    out = {}
    for key in VALIDATE_COLUMNS:
        value = row[key]
        if key in _NUMBER_COLUMNS:
            value = float(value)
            value = value if math.isfinite(value) else None
        elif key == "passed":
            value = bool(value)
        else:
            value = str(value)
        out[key] = value
    return out


def _format_cell(key: str, value) -> str:
    if key == "seconds":
        return f"{float(value):.3f}"
    if key in _NUMBER_COLUMNS:
        return f"{float(value):.4g}"
    if key == "passed":
        return "pass" if value else "FAIL"
    return str(value)


def format_table(rows: list[dict]) -> str:
    """Fixed-width table of result rows: text columns left-aligned, numbers right-aligned; a
    failing metric of a case marked as a known failure reads "FAIL (known)"."""
    cells = [[_format_cell(key, row[key]) + (" (known)" if key == "passed" and row.get("known_failure") and not row[key] else "")
              for key in VALIDATE_COLUMNS] for row in rows]
    widths = [max([len(key)] + [len(line[i]) for line in cells]) for i, key in enumerate(VALIDATE_COLUMNS)]

    def line(values: Sequence[str]) -> str:
        parts = [
            v.rjust(w) if key in _NUMBER_COLUMNS else v.ljust(w)
            for key, v, w in zip(VALIDATE_COLUMNS, values, widths)
        ]
        return "  ".join(parts).rstrip()

    header = line(VALIDATE_COLUMNS)
    rule = "  ".join("-" * w for w in widths)
    return "\n".join([header, rule] + [line(c) for c in cells])


# --------------------------------------------------------------------------------------------
# fufgym bench
# --------------------------------------------------------------------------------------------

BENCHMARKS = ("fidelity", "plate", "fin", "env", "solvers", "scene", "ties", "accuracy", "contact", "viscous", "reproducibility")
STAGES = {"fidelity": ("presets", "reference", "pareto", "ranking"), "contact": ("all", "friction-stop"), "env": ("all", "speed", "rail", "terrain")}  # the benchmarks with stages, default first


def configure_bench(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("benchmark", choices=BENCHMARKS, help="which benchmark to run (benchmarks/bench_<name>.py: fidelity (each preset's error against the stored reference and its speed; --stage reference|pareto for the studies behind it), plate, fin, env, solvers (the fastest factorisation path per matrix and the rule's pick), scene (scene overhead), ties (eliminated vs constraint ties), accuracy (marker error vs step and its cost), contact (crawl: contact overhead, real-time factor, thrust accuracy vs cost), viscous (Kelvin-Voigt kernels against an older copy))")
    parser.add_argument("--quick", action="store_true", help="fewer meshes, repeats and fresh processes (about a minute)")
    parser.add_argument("--markdown", metavar="FILE", help="also write the tables as markdown to FILE")
    parser.add_argument("--plot", metavar="FILE", help="also draw a figure as a PNG to FILE (contact: what accuracy costs in time; fidelity --stage reference|pareto)")
    parser.add_argument("--json", action="store_true", help="print the rows as a JSON list on stdout, the tables on stderr (fidelity, env, contact, fin, plate, solvers)")
    parser.add_argument("--stage", choices=STAGES["fidelity"] + STAGES["contact"] + STAGES["env"][1:], help="fidelity: presets (default), reference (the convergence study, rewrites the stored reference), pareto (error against cost), ranking (the grid's gaits ranked per preset against a fine mesh; long); contact: all (default) or friction-stop (only the friction stop's accuracy against k_T and h, and its cost); env: all (default), speed, rail or terrain (FinTerrain-v0's cost per course kind)")
    parser.add_argument("--fresh", action="store_true", help="fidelity --stage reference|pareto: re-run the cached episodes")


PLOTTING_BENCHMARKS = ("contact", "fidelity")
JSON_BENCHMARKS = ("fidelity", "env", "contact", "fin", "plate", "solvers")


def run_bench(args: argparse.Namespace) -> int:
    import importlib
    from pathlib import Path

    if args.plot and args.benchmark not in PLOTTING_BENCHMARKS:
        print(f"fufgym bench: error: --plot is only for {', '.join(PLOTTING_BENCHMARKS)} (the {args.benchmark} benchmark prints tables only)", file=sys.stderr)
        return EXIT_USAGE
    if args.json and args.benchmark not in JSON_BENCHMARKS:
        print(f"fufgym bench: error: --json is only for {', '.join(JSON_BENCHMARKS)}", file=sys.stderr)
        return EXIT_USAGE
    if args.stage and args.stage not in STAGES.get(args.benchmark, ()):
        offered = "; ".join(f"{name}: {', '.join(stages)}" for name, stages in STAGES.items())
        print(f"fufgym bench: error: --stage {args.stage} is not a stage of {args.benchmark} (stages: {offered})", file=sys.stderr)
        return EXIT_USAGE
    if args.fresh and args.benchmark != "fidelity":
        print("fufgym bench: error: --fresh is only for fidelity", file=sys.stderr)
        return EXIT_USAGE
    # The benchmarks live next to the packages in the source tree, not in the installed package.
    repo_root = str(Path(__file__).resolve().parents[1])
    if repo_root not in sys.path:
        sys.path.insert(0, repo_root)
    try:
        module = importlib.import_module(f"benchmarks.bench_{args.benchmark}")
    except ModuleNotFoundError as exc:
        print(f"fufgym bench: error: cannot import the benchmark ({exc}); run it from a source checkout", file=sys.stderr)
        return EXIT_FAILED
    try:
        extra = {"plot": args.plot} if args.plot else {}
        if args.benchmark in JSON_BENCHMARKS:
            extra.update(json_out=args.json)
        if args.benchmark == "fidelity":
            extra.update(stage=args.stage or "presets", fresh=args.fresh)
        elif args.benchmark in STAGES:
            extra.update(stage=args.stage or STAGES[args.benchmark][0])
        return module.run(quick=args.quick, markdown=args.markdown, **extra)
    except (RuntimeError, FileNotFoundError) as exc:  # a worker process failed (its stderr is in the message), or a stored reference is missing
        print(f"fufgym bench: error: {exc}", file=sys.stderr)
        return EXIT_FAILED


# --------------------------------------------------------------------------------------------
# fufgym experiment
# --------------------------------------------------------------------------------------------


def configure_experiment(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", nargs="?", help="experiment name (omit with --list)")
    parser.add_argument("--out", default="results", help="results folder (default: ./results); files go to OUT/NAME/")
    parser.add_argument("--list", action="store_true", help="list the experiments")
    parser.add_argument("--quick", action="store_true", help="a reduced run (coarse mesh, short), where the experiment offers one")


def run_experiment(args: argparse.Namespace) -> int:
    from pathlib import Path

    from fufgym.experiments import EXPERIMENTS, run_experiment as run

    if args.list or not args.name:
        for name, (description, _) in EXPERIMENTS.items():
            print(f"{name:24s} {description}")
        return EXIT_OK if args.list else EXIT_USAGE
    if args.name not in EXPERIMENTS:
        print(f"fufgym experiment: unknown experiment {args.name!r}; known: {', '.join(EXPERIMENTS)}", file=sys.stderr)
        return EXIT_USAGE
    from fufgym.compilation import announce_compilation

    announce_compilation("experiment")
    paths = run(args.name, Path(args.out), quick=args.quick)
    print(f"{args.name}: wrote")
    for p in paths:
        print(f"  {p}")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# fufgym simulate
# --------------------------------------------------------------------------------------------

SIMULATE_GAITS = ("traveling-wave", "random")


def configure_simulate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="FILE", help="env config YAML (configs/env/*.yaml); its sections select the env: swim (FinSwim), amphibious (FinAmphibious), terrain (FinTerrain), rail (FinCrawlRail), none of them FinCrawl; default: the defaults")
    parser.add_argument("--gait", choices=SIMULATE_GAITS, default="traveling-wave", help="scripted gait: traveling-wave (the config's nominal wave) or random (uniform random actions); default traveling-wave")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--friction", type=float, help="friction coefficient mu (default: drawn from the config's range with --seed)")
    parser.add_argument("--fidelity", help="fidelity preset: fast, balanced or accurate (default: the config's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episode (default 0)")
    parser.add_argument("--rrd", metavar="FILE", help="write a rerun recording of the run to FILE")


def run_simulate(args: argparse.Namespace) -> int:
    import math
    import os

    # One thread per process: multithreaded BLAS/numba slow small dense solves down (docs/performance.md).
    for var in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    if not (math.isfinite(args.seconds) and args.seconds > 0):
        print(f"fufgym simulate: error: --seconds must be a positive number, got {args.seconds}", file=sys.stderr)
        return EXIT_USAGE
    from fufgym.compilation import announce_compilation
    from fufgym.envs.config import ConfigError, load_config
    from fufgym.envs import env_class_for
    from fufgym.progress import Progress

    try:
        overrides = {"fidelity": args.fidelity} if args.fidelity else {}
        config = load_config(args.config, **overrides)
    except ConfigError as exc:
        print(f"fufgym simulate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    announce_compilation("simulate")
    env_class = env_class_for(config)
    try:
        env = env_class(config=config)
    except (ValueError, ConfigError) as exc:
        print(f"fufgym simulate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    recorder = None
    options = {} if args.friction is None else {"friction": args.friction}
    try:
        obs, info = env.reset(seed=args.seed, options=options)
    except ValueError as exc:
        print(f"fufgym simulate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if args.rrd:
        recorder = env_class.recorder_class()(config.recording, path=args.rrd)
        recorder.start_episode(env, env.last_measurements, info)
    env.action_space.seed(args.seed)
    nominal = env.action_mapping.nominal_action()
    n_steps = max(1, int(round(args.seconds * config.control_frequency)))
    thrust, work, distance, steps, error = [], 0.0, 0.0, 0, None
    progress = Progress(n_steps, "simulate", "step")
    for _ in range(n_steps):
        action = nominal if args.gait == "traveling-wave" else env.action_space.sample()
        obs, reward, terminated, truncated, info = env.step(action)
        if "physics_error" in info:
            error = info["physics_error"]
            break
        steps += 1
        thrust.append(info["thrust"])
        work += info["positive_work"]
        distance += info.get("distance", 0.0)
        if recorder is not None:
            recorder.log_step(env, env.last_measurements, info, reward)
        progress.set_postfix(f"t={info['time']:.1f}s, thrust={info['thrust']:+.3f}N")
        progress.update()
    progress.close()
    if recorder is not None:
        recorder.close()
    env.close()
    seconds = steps / config.control_frequency
    ramp = config.gait.ramp_periods / config.gait.frequency_hz
    after = [f for k, f in enumerate(thrust) if (k + 1) / config.control_frequency > ramp + 1e-9]
    kind = env_class.__name__.removesuffix("Env")
    ground = f", mu = {info['friction']:.3f}" if "friction" in info else ""
    print(f"{kind}, fidelity {config.fidelity.name}{ground}, gait {args.gait}: {seconds:.2f} s simulated")
    print(f"mean thrust: {sum(thrust) / max(len(thrust), 1):+.4f} N over the run, {sum(after) / max(len(after), 1):+.4f} N after the {ramp:g} s ramp")
    print(f"energy: positive actuator work {work:.4f} J, mean positive power {work / max(seconds, 1e-12):.4f} W")
    if env.rail:
        print(f"carriage: distance {distance:+.4f} m, mean speed {distance / max(seconds, 1e-12):+.4f} m/s")
    if args.rrd:
        print(f"recording: {args.rrd}")
    if error:
        print(f"fufgym simulate: physics error after {seconds:.2f} s: {error}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# fufgym calibrate
# --------------------------------------------------------------------------------------------


def _mesh(text: str) -> tuple[int, int]:
    try:
        nr, nb = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a mesh is N_RADIALxN_PER_BAY, e.g. 10x16, got {text!r}") from None
    if nr < 1 or nb < 2 or nb % 2:
        raise argparse.ArgumentTypeError(f"mesh {text!r}: n_radial >= 1 and an even n_per_bay >= 2 (marker M lies mid-bay)")
    return nr, nb


def configure_calibrate(parser: argparse.ArgumentParser) -> None:
    from fufgym.calibration import STAGES

    parser.add_argument("--out", default=None, help="output folder with the trial cache (default results/calibration, or results/calibration-quick with --quick)")
    parser.add_argument("--quick", action="store_true", help="a reduced run (coarse meshes, 3 x 3 map, 2 periods) that shows every output in minutes; not the calibration's numbers")
    parser.add_argument("--stage", nargs="+", choices=STAGES, default=list(STAGES), help="stages to run (each runs what it needs of the earlier ones; default all)")
    parser.add_argument("--workers", type=int, default=2, help="crawl processes in parallel (default 2)")
    parser.add_argument("--mesh", type=_mesh, help="mesh of the sensitivity and map stages, e.g. 5x8")
    parser.add_argument("--reference-mesh", type=_mesh, help="mesh of the fit's root find and of the verification, e.g. 10x16")
    parser.add_argument("--periods", type=float, help="gait periods per crawl (default 3; the first is the ramp)")
    parser.add_argument("--map-points", type=int, help="grid points per map axis (default 5)")
    parser.add_argument("--axes", nargs=2, metavar=("A", "B"), help="the map's two parameters (default: the two the sensitivity ranks first)")
    parser.add_argument("--start", nargs="+", default=[], metavar="NAME=VALUE", help="start-rig values in SI units (default: base_height=0.032, the rest assumed)")


def run_calibrate(args: argparse.Namespace) -> int:
    import dataclasses
    from pathlib import Path

    from fufgym.calibration.calibrate import CalibrationSettings, calibrate
    from fufgym.calibration.parameters import PARAMETERS

    if args.workers < 1:
        print(f"fufgym calibrate: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return EXIT_USAGE
    settings = CalibrationSettings.quick(workers=args.workers) if args.quick else CalibrationSettings(workers=args.workers)
    start = dict(settings.start)
    for item in args.start:
        name, _, value = item.partition("=")
        if name not in PARAMETERS:
            print(f"fufgym calibrate: unknown parameter {name!r} in --start; known: {', '.join(PARAMETERS)}", file=sys.stderr)
            return EXIT_USAGE
        try:
            start[name] = float(value)
        except ValueError:
            print(f"fufgym calibrate: --start {item!r}: the value must be a number", file=sys.stderr)
            return EXIT_USAGE
    if args.axes and (len(set(args.axes)) != 2 or any(a not in PARAMETERS for a in args.axes)):
        print(f"fufgym calibrate: --axes takes two different parameters of {', '.join(PARAMETERS)}", file=sys.stderr)
        return EXIT_USAGE
    if args.map_points is not None and args.map_points < 3:
        print("fufgym calibrate: --map-points must be >= 3", file=sys.stderr)
        return EXIT_USAGE
    changes = {"start": tuple(sorted(start.items()))}
    for field, value in (("out", Path(args.out) if args.out else None), ("mesh", args.mesh), ("reference_mesh", args.reference_mesh),
                         ("periods", args.periods), ("map_points", args.map_points), ("axes", tuple(args.axes) if args.axes else None)):
        if value is not None:
            changes[field] = value
    settings = dataclasses.replace(settings, **changes)
    print(f"fufgym calibrate: stages {', '.join(args.stage)}; output and cache in {settings.out}", flush=True)

    def log(line: str) -> None:
        print(line, flush=True)

    try:
        cal = calibrate(settings, stages=args.stage, log=log)
    except RuntimeError as exc:
        print(f"fufgym calibrate: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(f"fufgym calibrate: done; {cal.cache.hits} trials came from the cache. Files in {settings.out}:")
    for path in sorted(settings.out.glob("*.*")):
        print(f"  {path}")
    if cal.verify_result:
        v = cal.verify_result
        print(f"calibrated rig: thrust {v['thrust_N']:.4f} N against the paper's {v['paper_thrust_model_N']} N ({100 * v['thrust_error']:+.2f} %)")
        for name, entry in cal.record().items():
            value = f"{entry['value']:.6g}" if isinstance(entry["value"], float) else str(entry["value"])
            print(f"  {name:22s} {value} ({entry['status']})")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# The one place where subcommands are registered.
# --------------------------------------------------------------------------------------------

SUBCOMMANDS: tuple[Subcommand, ...] = (
    Subcommand(
        name="experiment",
        help="reproduce one of the paper's studies (CSV and PNG files)",
        description="Run a study of the paper (or a validation experiment) and write CSV data and PNG plots to OUT/NAME/.",
        configure=configure_experiment,
        run=run_experiment,
    ),
    Subcommand(
        name="validate",
        help="run the physics validation cases against their references",
        description=(
            "Run validation cases (scenes with analytic or published references and tolerances) and "
            "print one row per measured quantity. Exit 0 if all pass, 1 if any fails or raises, "
            "2 for an unknown case name."
        ),
        configure=configure_validate,
        run=run_validate,
    ),
    Subcommand(
        name="simulate",
        help="run an env scene with a scripted gait (headless) and print mean thrust and energy",
        description=(
            "Run the crawling fin of an env config with a scripted gait for some simulated seconds, headless, with a "
            "progress bar; print the mean thrust [N] (speed on the rail) and the positive actuator work [J]; "
            "optionally write a rerun recording (--rrd). Exit 1 if the physics fails."
        ),
        configure=configure_simulate,
        run=run_simulate,
    ),
    Subcommand(
        name="calibrate",
        help="identify the rig's unknown parameters from the paper's reported crawl",
        description=(
            "Fit the rig's unknown parameters (base height, rubber modulus, thickness, ...) to what the paper reports: "
            "a sensitivity study over each parameter's plausible range, a thrust map over the two most influential, the "
            "contour point closest to the assumed values refined by a root find on the reference mesh, and the verification "
            "against the paper (thrust, M's figure 8, the mu trend). Crawls are cached in OUT/trials: an interrupted run "
            "resumes. Writes CSV, JSON and PNG files to OUT (docs/calibration.md)."
        ),
        configure=configure_calibrate,
        run=run_calibrate,
    ),
    Subcommand(
        name="bench",
        help="run a performance benchmark and print its table",
        description=(
            "Measure the physics' cost and print tables with the targets: `fufgym bench plate` times the plate's "
            "force and tangent assembly, factorisation, Newton iterations, thread counts, quadrature rules, dense "
            "versus sparse LU and fresh-process start-up (docs/performance.md). No timed assertions: it always exits 0 "
            "unless the benchmark itself fails."
        ),
        configure=configure_bench,
        run=run_bench,
    ),
)


def build_parser() -> argparse.ArgumentParser:
    from fufgym import __version__

    parser = argparse.ArgumentParser(
        prog="fufgym",
        description="fufgym: flexible undulatory fin robot physics, validation and learning.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for sub in SUBCOMMANDS:
        sub_parser = subparsers.add_parser(sub.name, help=sub.help, description=sub.description)
        sub.configure(sub_parser)
        sub_parser.set_defaults(_run=sub.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `fufgym` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return exc.code if isinstance(exc.code, int) else (EXIT_OK if exc.code is None else EXIT_USAGE)
    try:
        return int(args._run(args))
    except KeyboardInterrupt:
        print("fufgym: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    raise SystemExit(main())
