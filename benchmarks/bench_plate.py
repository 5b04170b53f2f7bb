"""Plate benchmark: assembly, linear algebra, Newton iterations and start-up cost of the ANCF plate.

Prints tables (no timed assertions anywhere); docs/performance.md explains every column and holds
the figures of a real run. Run it as

    fufgym bench plate [--quick] [--json] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_plate.py [--quick] [--json] [--markdown FILE]

What is measured (median of several repeats of time.perf_counter after a warm-up call):
  - per element [us]: the force kernel alone (kernels.plate_forces), the force-only
    Scene.evaluate(ctx, want_tangent=False) (Plate.elastic_forces + the serial scatter), the
    force+tangent kernel alone (kernels.plate_forces_tangents), Plate.elastic_forces with the
    tangent, and Scene.evaluate(ctx, want_tangent=True);
  - the factorisation (physics.solvers.factorization.Factorization, the path its rule picks) and
    solve of the clamped plate's tangent, and one static Newton iteration: evaluate with tangent +
    factorise + solve;
  - the kernels with NUMBA_NUM_THREADS=1 (the "one core" of the targets) and =2, side by side;
  - the quadrature rules gauss3 / gauss6 / radon7 / duffy16 at about 5,000 DOF;
  - dense LU against SuperLU on the same matrices (Factorization forced to either path by patching
    the module constant in a worker process) from ~100 to ~1,000 (5,000) unknowns;
  - fresh processes: interpreter start, `import physics`, and the first force+tangent evaluation
    of a small plate, with an empty NUMBA_CACHE_DIR (compile) and again with the filled one (load).

Every measurement that depends on the thread count runs in a fresh worker process
(`--worker NAME --options JSON`, stdout: one JSON document) with NUMBA_NUM_THREADS and the BLAS
thread variables set; this module imports only the standard library at module level.

The scene: a square plate 0.1 m x 0.1 m, rectangle_mesh(..., n, n) ("right" diagonals, 2 n^2
elements, 9 (n+1)^2 DOF), NeoHookean(mu = 0.5 MPa), h = 2 mm, rho = 1200 kg/m^3, force
quadrature radon7 unless stated, clamped along its left edge (x = 0), evaluated at a deformed state:
the reference plus a smooth random displacement field of amplitude 1e-3 m (slopes consistent with
it, zero at the clamp).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]

# ---- targets (one core) --------------------------------------------------------------------
TARGET_FORCE_TANGENT_US = 20.0  # force + tangent per element [us]
TARGET_FORCE_US = 3.0  # force only per element [us]
TARGET_NEWTON_S = 0.5  # one static Newton iteration on ~10,000 DOF [s]
TARGET_READY_S = 3.0  # fresh process, warm cache, to the first force+tangent evaluation [s]

# ---- the benchmark scene ---------------------------------------------------------------------
PLATE_WIDTH = 0.1  # [m]
SHEAR_MODULUS = 0.5e6  # [Pa]
THICKNESS = 2e-3  # [m]
DENSITY = 1200.0  # [kg/m^3]
PERTURBATION = 1e-3  # amplitude of the displacement field of the deformed state [m]
TIP_LOAD = 2e-3  # total -Z force on the free edge in the solve_static timing [N]
DEFAULT_RULE = "radon7"
NOISE_CORES = 0.1  # other processes' average CPU use above which a stage is flagged as noisy [cores]
COMPARED_RULES = ("gauss3", "gauss6", "radon7", "duffy16")


@dataclass(frozen=True)
class Settings:
    """How much to measure.

    divisions: n of the n x n meshes of the assembly/Newton table.
    newton_divisions: the mesh whose figures are compared with the targets (~10,000 DOF).
    quadrature_divisions: the mesh of the quadrature comparison (~5,000 DOF).
    linear_sizes: target unknown counts of the dense-versus-SuperLU comparison.
    repeats: timed samples per quantity (the median is reported).
    min_sample: a sample repeats the call until it lasts at least this long [s].
    cold_runs, warm_runs: fresh processes with an empty / filled numba cache.
    """

    divisions: tuple[int, ...]
    newton_divisions: int
    quadrature_divisions: int
    linear_sizes: tuple[int, ...]
    repeats: int
    min_sample: float
    cold_runs: int
    warm_runs: int
    thread_counts: tuple[int, ...] = (1, 2)


FULL = Settings(
    divisions=(2, 3, 5, 7, 10, 15, 23, 33, 47),
    newton_divisions=33,
    quadrature_divisions=23,
    linear_sizes=(100, 200, 300, 400, 500, 700, 1000, 2000, 5000),
    repeats=7,
    min_sample=0.05,
    cold_runs=2,
    warm_runs=5,
)
QUICK = Settings(
    divisions=(2, 10, 23, 33),
    newton_divisions=33,
    quadrature_divisions=23,
    linear_sizes=(100, 200, 300, 400, 500, 1000),
    repeats=3,
    min_sample=0.01,
    cold_runs=1,
    warm_runs=2,
)


# ============================================================================================
# Scene construction and timing (used inside the worker processes)
# ============================================================================================


def build_case(nx: int, ny: int, rule: str = DEFAULT_RULE, seed: int = 0):
    """(plate, scene, q): a clamped nx x ny plate with square cells and a deformed state q."""
    import numpy as np

    from physics import Clamp, NeoHookean, Plate, Scene, rectangle_mesh

    length = PLATE_WIDTH * nx / ny
    mesh = rectangle_mesh(length, PLATE_WIDTH, nx, ny, pattern="right")
    plate = Plate(mesh, NeoHookean(SHEAR_MODULUS), THICKNESS, DENSITY, quadrature=rule)
    scene = Scene([plate], supports=[Clamp(plate, mesh.node_set("left"))])

    # Smooth random field u = A s^2 g(s, t), s = x / L, t = y / L: zero value and slopes at x = 0.
    rng = np.random.default_rng(seed)
    s = mesh.nodes[:, 0] / PLATE_WIDTH
    t = mesh.nodes[:, 1] / PLATE_WIDTH
    u = np.zeros((mesh.n_nodes, 3))
    ux = np.zeros((mesh.n_nodes, 3))
    uy = np.zeros((mesh.n_nodes, 3))
    for d in range(3):
        for _ in range(3):
            kx, ky = rng.integers(1, 3, size=2) * np.pi
            amp, phase = rng.standard_normal(), rng.uniform(0.0, 2.0 * np.pi)
            g = amp * np.sin(kx * s + ky * t + phase)
            gs = amp * kx * np.cos(kx * s + ky * t + phase)
            gt = amp * ky * np.cos(kx * s + ky * t + phase)
            u[:, d] += s**2 * g
            ux[:, d] += (2.0 * s * g + s**2 * gs) / PLATE_WIDTH
            uy[:, d] += s**2 * gt / PLATE_WIDTH
    scale = PERTURBATION / np.abs(u).max()
    q = scene.reference.copy().reshape(-1, 3, 3)
    q[:, 0, :] += scale * u
    q[:, 1, :] += scale * ux
    q[:, 2, :] += scale * uy
    q = q.ravel()
    q[scene.prescribed] = scene.static_targets()
    return plate, scene, q


def median_time(fn, repeats: int, min_sample: float) -> float:
    """Median seconds per call of fn() over `repeats` samples, after one warm-up call.

    A sample calls fn as many times as needed to last at least `min_sample` seconds (short calls
    are timed in batches so that the timer resolution and loop overhead do not matter).
    """
    from time import perf_counter

    fn()  # warm-up: compile or load numba code, touch memory
    number = 1
    while True:
        start = perf_counter()
        for _ in range(number):
            fn()
        elapsed = perf_counter() - start
        if elapsed >= min_sample or number >= 100_000:
            break
        number = min(100_000, max(2 * number, int(1.2 * number * min_sample / max(elapsed, 1e-9))))
    samples = [elapsed / number]
    for _ in range(repeats - 1):
        start = perf_counter()
        for _ in range(number):
            fn()
        samples.append((perf_counter() - start) / number)
    return statistics.median(samples)


def _worker_assembly(options: dict) -> dict:
    """Per-element assembly times (and optionally factorisation, solve, Newton) of square meshes."""
    import numba
    import numpy as np

    from physics import EvaluationContext
    from physics.elements import kernels
    from physics.solvers.factorization import Factorization

    repeats, min_sample = options["repeats"], options["min_sample"]
    rows = []
    for case in options["cases"]:
        n, rule = case["divisions"], case["rule"]
        plate, scene, q = build_case(n, n, rule)
        ctx = EvaluationContext(scene=scene, q=q)
        E = plate.n_elements
        dofs = plate.element_coordinates + scene.offset(plate)
        fe = np.empty((E, 27))
        Ke = np.empty((E, 27, 27))
        energy = np.empty(E)
        status = np.zeros(E, dtype=np.int64)
        # The kernels' inputs exactly as Plate.elastic_forces passes them.
        inputs = (q, dofs, plate._phi, plate._weights, plate._kind, plate._params, plate.thickness, plate._Dm, plate._Db)
        kernels.plate_forces_tangents(*inputs, fe, Ke, energy, status)
        if status.any():
            raise RuntimeError(f"the deformed state of the {n}x{n} plate has failed elements")

        row = dict(
            divisions=n,
            rule=rule,
            points=int(plate._weights.shape[1]),
            nodes=plate.mesh.n_nodes,
            dof=plate.n_coordinates,
            elements=E,
            unknowns=scene.n_unknowns,
            nnz=int(scene.pattern.nnz),
        )
        row["force_kernel"] = median_time(lambda: kernels.plate_forces(*inputs, fe, energy, status), repeats, min_sample)
        row["force_evaluate"] = median_time(lambda: scene.evaluate(ctx, want_tangent=False), repeats, min_sample)
        row["tangent_kernel"] = median_time(lambda: kernels.plate_forces_tangents(*inputs, fe, Ke, energy, status), repeats, min_sample)
        if options.get("plate", True):
            row["tangent_plate"] = median_time(lambda: plate.elastic_forces(q, dofs, want_tangent=True), repeats, min_sample)
        row["tangent_evaluate"] = median_time(lambda: scene.evaluate(ctx, want_tangent=True), repeats, min_sample)

        if case.get("linear"):
            ev = scene.evaluate(ctx, want_tangent=True)
            matrix = scene.pattern.matrix(ev.tangent)
            rhs = ev.residual[scene.unknowns]
            fact = Factorization(matrix)
            row["method"] = fact.method
            row["factor"] = median_time(lambda: Factorization(matrix), repeats, min_sample)
            row["solve"] = median_time(lambda: fact.solve(rhs), repeats, min_sample)

            def newton_iteration():
                ev = scene.evaluate(ctx, want_tangent=True)
                step = Factorization(scene.pattern.matrix(ev.tangent), "the static tangent stiffness")
                return step.solve(ev.residual[scene.unknowns])

            if not np.all(np.isfinite(newton_iteration())):
                raise RuntimeError("the Newton step of the benchmark is not finite")
            row["newton"] = median_time(newton_iteration, repeats, min_sample)
        if case.get("solve_static"):
            row["solve_static"] = _time_solve_static(plate)
        rows.append(row)
    return dict(threads=numba.get_num_threads(), threading_layer=numba.threading_layer(), rows=rows)


def _time_solve_static(plate) -> dict:
    """solve_static of the clamped plate under a tip load (1 load step) from the reference: wall time per iteration.

    Unlike the bare iteration above, this includes what solve_static adds per iteration (the
    safeguard's trial force evaluation, the force scale, copies).
    """
    from physics import Clamp, NodalForce, Scene, solve_static

    mesh = plate.mesh
    tip = mesh.node_set("right")
    load = NodalForce(plate, tip, (0.0, 0.0, -TIP_LOAD / len(tip)))
    scene = Scene([plate], effects=[load], supports=[Clamp(plate, mesh.node_set("left"))])
    solve_static(scene, load_steps=1)  # warm-up
    start = time.perf_counter()
    solution = solve_static(scene, load_steps=1)
    seconds = time.perf_counter() - start
    tip_z = float(solution.positions(plate, tip)[:, 2].mean())
    return dict(seconds=seconds, iterations=solution.newton_iterations, substeps=solution.substeps, tip_deflection=-tip_z)


def _shape_for_unknowns(target: int) -> tuple[int, int]:
    """(nx, ny), 2 <= nx <= ny <= 3 nx, whose left-clamped mesh has closest to `target` unknowns."""
    best = None
    for nx in range(2, 200):
        for ny in range(nx, 3 * nx + 1):
            unknowns = 9 * nx * (ny + 1)
            key = (abs(unknowns - target), ny - nx)
            if best is None or key < best[0]:
                best = (key, (nx, ny))
    return best[1]


def _worker_linear(options: dict) -> dict:
    """Dense LU against SuperLU on the same clamped-plate tangents (Factorization forced to each path)."""
    import numpy as np
    import scipy.linalg
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from physics import EvaluationContext
    from physics.solvers import factorization

    repeats, min_sample = options["repeats"], options["min_sample"]
    saved = (factorization.DENSE_LIMIT, factorization.BANDED_LIMIT, factorization.CHOLESKY)
    rows = []
    try:
        for target in options["sizes"]:
            nx, ny = _shape_for_unknowns(target)
            plate, scene, q = build_case(nx, ny)
            ev = scene.evaluate(EvaluationContext(scene=scene, q=q), want_tangent=True)
            matrix = scene.pattern.matrix(ev.tangent)
            rhs = ev.residual[scene.unknowns]
            row = dict(target=target, nx=nx, ny=ny, unknowns=scene.n_unknowns, nnz=int(matrix.nnz), default_method=factorization.Factorization(matrix).method)
            row["default_factor"] = median_time(lambda: factorization.Factorization(matrix), repeats, min_sample)
            # This table compares dense LU with SuperLU (the banded paths: bench_solvers).
            factorization.BANDED_LIMIT, factorization.CHOLESKY = -1, False
            solutions = {}
            for path, limit in (("dense", 1 << 62), ("sparse", -1)):
                factorization.DENSE_LIMIT = limit  # read by Factorization at construction
                fact = factorization.Factorization(matrix)
                assert fact.dense == (path == "dense")
                row[f"{path}_factor"] = median_time(lambda: factorization.Factorization(matrix), repeats, min_sample)
                row[f"{path}_solve"] = median_time(lambda: fact.solve(rhs), repeats, min_sample)
                solutions[path] = fact.solve(rhs)
            factorization.DENSE_LIMIT, factorization.BANDED_LIMIT, factorization.CHOLESKY = saved
            row["agreement"] = float(np.linalg.norm(solutions["dense"] - solutions["sparse"]) / np.linalg.norm(solutions["dense"]))
            # The library calls alone, on the Jacobi-scaled matrix, to show the wrapper's own cost.
            scale = 1.0 / np.sqrt(np.abs(matrix.diagonal()))
            scaled = sp.diags(scale) @ matrix @ sp.diags(scale)
            row["lapack_factor"] = median_time(lambda: scipy.linalg.lu_factor(scaled.toarray(), check_finite=False), repeats, min_sample)
            row["superlu_factor"] = median_time(
                lambda: spla.splu(scaled.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1), repeats, min_sample
            )
            rows.append(row)
    finally:
        factorization.DENSE_LIMIT, factorization.BANDED_LIMIT, factorization.CHOLESKY = saved
    return dict(rows=rows)


WORKERS = {"assembly": _worker_assembly, "linear": _worker_linear}

# The fresh-process probe: only what a simulation worker does before its first step.
STARTUP_PROBE = r"""
import time
t_start = time.time()
import json
import physics
t_import = time.time()
from physics import Clamp, EvaluationContext, NeoHookean, Plate, Scene, rectangle_mesh
mesh = rectangle_mesh(0.1, 0.1, 2, 2)
plate = Plate(mesh, NeoHookean(0.5e6), 0.002, 1200.0)
scene = Scene([plate], supports=[Clamp(plate, mesh.node_set("left"))])
ctx = EvaluationContext(scene=scene, q=scene.reference.copy())
scene.evaluate(ctx, want_tangent=True)
t_tangent = time.time()
scene.evaluate(ctx, want_tangent=False)
t_force = time.time()
print(json.dumps(dict(start=t_start, imported=t_import, tangent=t_tangent, force=t_force)))
"""


# ============================================================================================
# Running the workers (parent process)
# ============================================================================================


def _worker_env(threads: int, **extra: str) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env["NUMBA_NUM_THREADS"] = str(threads)
    # One core means one BLAS thread too (LAPACK getrf in the dense path).
    for name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
        env[name] = str(threads)
    env.update(extra)
    return env


def _spawn(worker: str, options: dict, threads: int) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", worker, "--options", json.dumps(options)]
    proc = subprocess.run(cmd, env=_worker_env(threads), cwd=REPO_ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark worker {worker!r} ({threads} threads) failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _fresh_process(cache_dir: str) -> dict:
    """Times of one fresh interpreter (one numba thread) running STARTUP_PROBE with `cache_dir`."""
    env = _worker_env(1, NUMBA_CACHE_DIR=cache_dir)
    spawned = time.time()
    proc = subprocess.run([sys.executable, "-c", STARTUP_PROBE], env=env, cwd=REPO_ROOT, capture_output=True, text=True)
    ended = time.time()
    if proc.returncode != 0:
        raise RuntimeError(f"the start-up probe failed:\n{proc.stderr}")
    t = json.loads(proc.stdout.strip().splitlines()[-1])
    return dict(
        interpreter=t["start"] - spawned,
        import_physics=t["imported"] - t["start"],
        first_tangent=t["tangent"] - t["imported"],
        ready=t["tangent"] - spawned,
        first_force=t["force"] - t["tangent"],
        process=ended - spawned,
    )


def _startup(settings: Settings) -> dict:
    with tempfile.TemporaryDirectory(prefix="fufgym-bench-numba-") as root:
        cold = []
        for i in range(settings.cold_runs):
            cache = os.path.join(root, f"cache{i}")
            os.mkdir(cache)
            cold.append(_fresh_process(cache))
        warm = [_fresh_process(cache) for _ in range(settings.warm_runs)]
    return dict(cold=cold, warm=warm)


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine_info() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    def ver(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return dict(
        cpu=_cpu_model(),
        cores=os.cpu_count(),
        usable_cores=usable,
        system=f"{platform.system()} {platform.release()}",
        python=platform.python_version(),
        numpy=ver("numpy"),
        numba=ver("numba"),
        scipy=ver("scipy"),
        date=time.strftime("%Y-%m-%d %H:%M"),
    )


# ============================================================================================
# Tables
# ============================================================================================


_NUMBER = re.compile(r"^[<>= ]*[-+]?\.?\d")


@dataclass
class Table:
    """A titled table of string cells; numeric columns (every cell starts with a number) align right."""

    title: str
    headers: list[str]
    rows: list[list[str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def _right(self) -> list[bool]:
        return [bool(self.rows) and all(_NUMBER.match(r[i]) for r in self.rows) for i in range(len(self.headers))]

    def text(self) -> str:
        widths = [max([len(h)] + [len(r[i]) for r in self.rows]) for i, h in enumerate(self.headers)]
        right = self._right()

        def line(cells):
            return "  ".join(c.rjust(w) if r else c.ljust(w) for c, w, r in zip(cells, widths, right)).rstrip()

        out = [self.title, line(self.headers), "  ".join("-" * w for w in widths)]
        out += [line(r) for r in self.rows]
        out += [f"  {n}" for n in self.notes]
        return "\n".join(out)

    def markdown(self) -> str:
        out = [f"**{self.title}**", "", "| " + " | ".join(self.headers) + " |"]
        out.append("|" + "|".join("---:" if r else ":---" for r in self._right()) + "|")
        out += ["| " + " | ".join(r) + " |" for r in self.rows]
        if self.notes:
            out.append("")
            out += [f"- {n}" for n in self.notes]
        return "\n".join(out)


def _us(seconds_per_call: float, elements: int) -> str:
    return f"{1e6 * seconds_per_call / elements:.2f}"


def _ms(seconds: float) -> str:
    return f"{1e3 * seconds:.3g}" if seconds < 0.1 else f"{1e3 * seconds:.0f}"


def _s(seconds: float) -> str:
    return f"{seconds:.2f}"


def _mesh(row: dict) -> str:
    return f"{row['divisions']}x{row['divisions']}"


def _median(values) -> float:
    return statistics.median(values)


def build_tables(machine: dict, settings: Settings, results: dict) -> tuple[str, list[Table]]:
    one = results["assembly"][1]
    layer = one["threading_layer"]
    foreign = results.get("foreign", [])
    noisy = [label for label, cores in foreign if cores > NOISE_CORES]
    header = "\n".join(
        [
            f"fufgym plate benchmark ({'quick' if settings is QUICK else 'full'}), {machine['date']}",
            f"machine: {machine['cpu']}, {machine['cores']} logical cores ({machine['usable_cores']} usable), {machine['system']}",
            f"python {machine['python']}, numpy {machine['numpy']}, numba {machine['numba']} (threading layer {layer}), scipy {machine['scipy']}",
            f"plate: {PLATE_WIDTH} m square, rectangle_mesh n x n ('right'), NeoHookean mu={SHEAR_MODULUS / 1e6:g} MPa, h={THICKNESS * 1e3:g} mm, "
            f"rho={DENSITY:g} kg/m^3, quadrature {DEFAULT_RULE} unless stated; left edge clamped; deformed state: "
            f"reference + smooth random field, amplitude {PERTURBATION:g} m",
            "other processes' CPU use during each stage [cores]: "
            + ("; ".join(f"{label} {cores:.2f}" for label, cores in foreign) if foreign else "not measured"),
            *(
                [f"WARNING: other processes used more than {NOISE_CORES:g} core during: {'; '.join(noisy)}; those timings are noisy"]
                if noisy
                else []
            ),
            f"timing: median of {settings.repeats} samples (time.perf_counter) after a warm-up call; short calls batched "
            f"to >= {settings.min_sample * 1e3:g} ms per sample; F = force only, FT = force + tangent; us/el = microseconds per element",
        ]
    )
    tables = []

    # ---- assembly, one core ---------------------------------------------------------------
    t = Table(
        "Assembly per element, one core (NUMBA_NUM_THREADS=1)",
        ["mesh", "nodes", "DOF", "elements", "F kernel us/el", "F evaluate us/el", "FT kernel us/el", "FT Plate us/el", "FT evaluate us/el"],
    )
    for r in one["rows"]:
        E = r["elements"]
        t.rows.append(
            [_mesh(r), str(r["nodes"]), str(r["dof"]), str(E), _us(r["force_kernel"], E), _us(r["force_evaluate"], E),
             _us(r["tangent_kernel"], E), _us(r["tangent_plate"], E), _us(r["tangent_evaluate"], E)]
        )
    t.notes = [
        "kernel: kernels.plate_forces / plate_forces_tangents on preallocated outputs; Plate: Plate.elastic_forces "
        "(allocates outputs, checks status); evaluate: Scene.evaluate (Plate + serial scatter into the residual / CSR values)",
    ]
    tables.append(t)

    # ---- linear algebra and Newton, one core ------------------------------------------------
    t = Table(
        "Factorisation, solve and one static Newton iteration, one core",
        ["mesh", "unknowns", "nnz", "path", "FT evaluate ms", "factorise ms", "solve ms", "Newton iteration ms", "evaluate/factor/solve %"],
    )
    for r in one["rows"]:
        if "newton" not in r:
            continue
        ev = r["tangent_evaluate"]
        parts = ev + r["factor"] + r["solve"]
        share = "/".join(f"{100 * x / parts:.0f}" for x in (ev, r["factor"], r["solve"]))
        t.rows.append(
            [_mesh(r), str(r["unknowns"]), str(r["nnz"]), r["method"], _ms(ev), _ms(r["factor"]),
             _ms(r["solve"]), _ms(r["newton"]), share]
        )
    t.notes = [
        "factorise: physics.solvers.factorization.Factorization (Jacobi scaling, checks, the path it picks: `fufgym bench solvers`); "
        "Newton iteration = Scene.evaluate(want_tangent=True) + Factorization + solve",
    ]
    for r in one["rows"]:
        if "solve_static" in r:
            ss = r["solve_static"]
            per = ss["seconds"] / max(ss["iterations"], 1)
            t.notes.append(
                f"solve_static on {_mesh(r)} (clamped, {TIP_LOAD:g} N tip load, 1 load step, from the reference): {ss['iterations']} "
                f"iterations in {ss['substeps']} sub-step(s), {ss['seconds']:.2f} s = {_ms(per)} ms per iteration "
                f"(tip deflection {1e3 * ss['tip_deflection']:.1f} mm); includes the safeguard's trial force evaluation per iteration"
            )
    tables.append(t)

    # ---- threads ----------------------------------------------------------------------------
    counts = sorted(results["assembly"])
    if len(counts) > 1:
        hdr = ["mesh", "elements"]
        for what in ("F kernel", "FT kernel", "FT evaluate"):
            hdr += [f"{what} {c}T us/el" for c in counts] + [f"{what} speed-up"]
        t = Table("Kernel times by thread count (NUMBA_NUM_THREADS, each in its own process)", hdr)
        by_count = {c: {(r["divisions"], r["rule"]): r for r in results["assembly"][c]["rows"]} for c in counts}
        for key, r1 in by_count[counts[0]].items():
            if key[1] != DEFAULT_RULE or any(key not in by_count[c] for c in counts):
                continue
            E = r1["elements"]
            cells = [_mesh(r1), str(E)]
            for name in ("force_kernel", "tangent_kernel", "tangent_evaluate"):
                cells += [_us(by_count[c][key][name], E) for c in counts]
                cells.append(f"{r1[name] / by_count[counts[-1]][key][name]:.2f}")
            t.rows.append(cells)
        t.notes = [f"speed-up = time with {counts[0]} thread(s) / time with {counts[-1]} threads; this machine has {machine['usable_cores']} usable cores"]
        tables.append(t)

    # ---- quadrature ---------------------------------------------------------------------------
    quad = [r for r in results["quadrature"]["rows"]]
    if quad:
        base = next((r for r in quad if r["rule"] == DEFAULT_RULE), quad[0])
        r0 = quad[0]
        t = Table(
            f"Quadrature rules at {r0['dof']} DOF ({_mesh(r0)}, {r0['elements']} elements), one core",
            ["rule", "points", "F kernel us/el", "FT kernel us/el", "FT kernel us/point", "FT evaluate us/el", f"FT evaluate / {DEFAULT_RULE}"],
        )
        for r in quad:
            E = r["elements"]
            t.rows.append(
                [r["rule"], str(r["points"]), _us(r["force_kernel"], E), _us(r["tangent_kernel"], E),
                 _us(r["tangent_kernel"], E * r["points"]), _us(r["tangent_evaluate"], E),
                 f"{r['tangent_evaluate'] / base['tangent_evaluate']:.2f}"]
            )
        tables.append(t)

    # ---- dense versus SuperLU -----------------------------------------------------------------
    lin = results["linear"]["rows"]
    t = Table(
        "Dense LU versus SuperLU on the same clamped-plate tangents, one core",
        ["mesh", "unknowns", "nnz", "dense factor ms", "dense solve ms", "SuperLU factor ms", "SuperLU solve ms",
         "dense / SuperLU", "faster", "Factorization picks", "its factor ms", "lu_factor only ms", "splu only ms"],
    )
    for r in lin:
        dense = r["dense_factor"] + r["dense_solve"]
        sparse_ = r["sparse_factor"] + r["sparse_solve"]
        t.rows.append(
            [f"{r['nx']}x{r['ny']}", str(r["unknowns"]), str(r["nnz"]), _ms(r["dense_factor"]), _ms(r["dense_solve"]),
             _ms(r["sparse_factor"]), _ms(r["sparse_solve"]), f"{dense / sparse_:.2f}", "dense" if dense < sparse_ else "SuperLU",
             r["default_method"], _ms(r["default_factor"]), _ms(r["lapack_factor"]), _ms(r["superlu_factor"])]
        )
    t.notes = [
        "dense/SuperLU = (factor + solve) ratio through Factorization (its limits patched in the worker to force each path); "
        "lu_factor/splu only: the bare scipy calls on the already scaled matrix",
        f"largest relative difference of the two solutions: {max(r['agreement'] for r in lin):.1e}",
    ]
    tables.append(t)

    # ---- start-up -------------------------------------------------------------------------------
    st = results["startup"]
    t = Table(
        "Fresh process (NUMBA_NUM_THREADS=1): interpreter start to the first force+tangent evaluation of a 2x2 plate",
        ["numba cache", "runs", "interpreter s", "import physics s", "first FT evaluate s", "ready s", "then first F evaluate s", "process total s"],
    )
    for label, runs in (("empty (compile)", st["cold"]), ("filled (load)", st["warm"])):
        if runs:
            t.rows.append(
                [label, str(len(runs))] + [_s(_median([r[k] for r in runs])) for k in ("interpreter", "import_physics", "first_tangent", "ready", "first_force", "process")]
            )
    t.notes = [
        "medians over the runs; ready = interpreter start + import physics + build the plate/scene + first Scene.evaluate(want_tangent=True); "
        "the force-only kernel is a separate compiled function, loaded (or compiled) on its own first call",
    ]
    tables.append(t)

    # ---- targets ----------------------------------------------------------------------------------
    newton_row = next(r for r in one["rows"] if r["divisions"] == settings.newton_divisions)
    E = newton_row["elements"]
    at = f"{newton_row['dof']} DOF"
    t = Table("Targets (one core)", ["quantity", "measured", "target", "met", "measured / target"])

    def target_row(name, value, target, unit, fmt="{:.2f}"):
        t.rows.append([name, f"{fmt.format(value)} {unit}", f"<= {fmt.format(target)} {unit}", "yes" if value <= target else "NO", f"{value / target:.2f}"])

    target_row(f"force + tangent per element, Scene.evaluate, {at}", 1e6 * newton_row["tangent_evaluate"] / E, TARGET_FORCE_TANGENT_US, "us")
    target_row(f"force + tangent per element, kernel alone, {at}", 1e6 * newton_row["tangent_kernel"] / E, TARGET_FORCE_TANGENT_US, "us")
    target_row(f"force only per element, Scene.evaluate, {at}", 1e6 * newton_row["force_evaluate"] / E, TARGET_FORCE_US, "us")
    target_row(f"force only per element, kernel alone, {at}", 1e6 * newton_row["force_kernel"] / E, TARGET_FORCE_US, "us")
    target_row(f"static Newton iteration, {at} ({newton_row['unknowns']} unknowns)", newton_row["newton"], TARGET_NEWTON_S, "s", "{:.3f}")
    if st["warm"]:
        target_row("fresh process, warm cache: start to first force+tangent", _median([r["ready"] for r in st["warm"]]), TARGET_READY_S, "s")
    # Where the default path goes against the two compared here (the rule is bench_solvers').
    beaten = [r["unknowns"] for r in lin if r["default_factor"] > min(r["dense_factor"], r["sparse_factor"])]
    t.rows.append(["Factorization's own path factorises no slower than the better of dense LU and SuperLU", f"{len(lin) - len(beaten)} of {len(lin)} sizes", "all", "yes" if not beaten else "NO", "-"])
    tables.append(t)
    tables += _accuracy_tables(results["accuracy"])
    return header, tables


def _accuracy_tables(acc: dict) -> list[Table]:
    u_ref, w_ref = acc["reference"]
    t = Table(
        "Accuracy per DOF: Sze end-shear cantilever (10 load steps, P L^2/EI = 4), tip errors against the elastica",
        ["mesh", "pattern", "rule", "unknowns", "W error", "-U error", "solve [s]"],
    )
    for r in acc["rows"]:
        t.rows.append([f"{r['nx']}x1", r["pattern"], r["rule"], str(r["unknowns"]), f"{100 * r['w_error']:+.3f} %", f"{100 * r['u_error']:+.3f} %", f"{r['seconds']:.3f}"])
    t.notes.append(f"reference: the inextensible elastica, -U = {u_ref:.5f} m, W = {w_ref:.5f} m (Sze, Liu & Lo 2004 S4R: 3.286, 6.698)")
    d = Table(
        "What limits it (right, radon7): bending alone and membrane locking",
        ["mesh", "linear W error (bending only)", "W error at L/t = 100", "W error at L/t = 33"],
    )
    main = {r["nx"]: r for r in acc["rows"] if r["pattern"] == "right" and r["rule"] == "radon7"}
    for r in acc["diagnostics"]:
        d.rows.append([f"{r['nx']}x1", f"{100 * r['linear_w_error']:+.3f} %", f"{100 * main[r['nx']]['w_error']:+.3f} %", f"{100 * r['thick_w_error']:+.3f} %"])
    d.notes.append("linear: P L^2/EI = 1e-3 against P L^3/(3 EI), where membrane and bending decouple; L/t = 33: t = 0.3 with the load x 27 (same elastica)")
    return [t, d]


# ============================================================================================
# Entry points
# ============================================================================================


def _cpu_seconds() -> tuple[float, float] | None:
    """(CPU seconds the whole machine was busy or stolen, CPU seconds of this process and its waited-for children).

    Their difference over a stage is what other processes took from the machine meanwhile.
    None where /proc/stat is unavailable.
    """
    import resource

    try:
        with open("/proc/stat") as f:
            fields = [int(x) for x in f.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    user, nice, system, _idle, _iowait, irq, softirq, steal = fields + [0] * (8 - len(fields))
    busy = (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")
    ours = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        usage = resource.getrusage(who)
        ours += usage.ru_utime + usage.ru_stime
    return busy, ours


def measure(settings: Settings, progress=None) -> dict:
    """Run every measurement (in worker processes) and return the raw results.

    results["foreign"] lists, per stage, the average number of cores other processes kept busy
    while it ran (0 on an idle machine): the noise indicator printed in the header.
    """
    results = {"assembly": {}, "foreign": []}

    def stage(label, fn):
        if progress:
            progress(label)
        before, start = _cpu_seconds(), time.perf_counter()
        value = fn()
        after, wall = _cpu_seconds(), time.perf_counter() - start
        if before and after and wall > 0:
            foreign = ((after[0] - before[0]) - (after[1] - before[1])) / wall
            results["foreign"].append((label, max(foreign, 0.0)))
        return value

    sizes = [dict(divisions=n, rule=DEFAULT_RULE, linear=True, solve_static=n == settings.newton_divisions) for n in settings.divisions]
    common = dict(repeats=settings.repeats, min_sample=settings.min_sample)
    for threads in settings.thread_counts:
        if threads == 1:
            results["assembly"][1] = stage(
                "assembly + Newton 1 thread", lambda: _spawn("assembly", dict(common, cases=sizes), threads=1)
            )
        else:
            cases = [dict(c, linear=False, solve_static=False) for c in sizes]
            results["assembly"][threads] = stage(
                f"assembly {threads} threads", lambda: _spawn("assembly", dict(common, cases=cases, plate=False), threads=threads)
            )
    rules = [dict(divisions=settings.quadrature_divisions, rule=rule) for rule in COMPARED_RULES]
    results["quadrature"] = stage("quadrature rules", lambda: _spawn("assembly", dict(common, cases=rules), threads=1))
    results["linear"] = stage("dense vs SuperLU", lambda: _spawn("linear", dict(common, sizes=list(settings.linear_sizes)), threads=1))
    results["startup"] = stage("fresh processes", lambda: _startup(settings))
    results["accuracy"] = stage("accuracy per DOF (Sze cantilever)", lambda: _spawn("accuracy", dict(repeats=1 if settings is QUICK else 2), threads=1))
    return results


# ---- accuracy per degree of freedom: the Sze end-shear cantilever -------------------------------
ACCURACY_MESHES = (4, 8, 16, 32)  # cells along the strip, one across
ACCURACY_VARIANTS = (("right", "radon7"), ("right", "gauss6"), ("crossed", "radon7"), ("crossed", "gauss6"))


def elastica_tip(load_parameter: float) -> tuple[float, float]:
    """(-U / L, W / L) of the inextensible elastica clamped at s = 0 under an end force of fixed
    direction, P L^2 / EI = load_parameter: theta'' = -k cos(theta), theta(0) = 0, theta'(1) = 0,
    solved by shooting on theta'(0) (scipy, rtol 1e-12). The plate's membrane stretch changes
    the Sze tip by ~3e-5 relative."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def end(c):
        rhs = lambda s, y: [y[1], -load_parameter * math.cos(y[0]), math.cos(y[0]), math.sin(y[0])]
        return solve_ivp(rhs, (0.0, 1.0), [0.0, c, 0.0, 0.0], rtol=1e-12, atol=1e-14).y[:, -1]

    c = brentq(lambda c: end(c)[1], 0.0, load_parameter, xtol=1e-14)
    y = end(c)
    return 1.0 - y[2], y[3]


def _worker_accuracy(options: dict) -> dict:
    """The Sze cantilever (L = 10, b = 1, t = 0.1, E = 1.2e6, nu = 0, end shear P = 4, 10 load
    steps) per mesh, pattern and rule: tip errors against the elastica and the solve time (fastest
    of `repeats`); plus the two diagnostics of the locking (see build_tables)."""
    import numpy as np

    from physics import Clamp, LineLoad, Plate, SaintVenantKirchhoff, Scene, rectangle_mesh, solve_static

    u_ref, w_ref = elastica_tip(4.0)

    def solve(nx, pattern, rule, thickness=0.1, load=4.0, steps=10):
        mesh = rectangle_mesh(10.0, 1.0, nx, 1, pattern=pattern)
        plate = Plate(mesh, SaintVenantKirchhoff(1.2e6, 0.0), thickness, 1.0, quadrature=rule)
        tip = mesh.node_set("right")
        scene = Scene([plate], [LineLoad(plate, tip, total_force=(0.0, 0.0, load))], [Clamp(plate, mesh.node_set("left"))])
        best = math.inf
        for _ in range(options["repeats"]):
            start = time.perf_counter()
            sol = solve_static(scene, load_steps=steps)
            best = min(best, time.perf_counter() - start)
        p = sol.positions(plate, tip).mean(axis=0)
        return dict(unknowns=scene.n_unknowns, u=10.0 - float(p[0]), w=float(p[2]), seconds=best)

    rows = []
    for pattern, rule in ACCURACY_VARIANTS:
        for nx in ACCURACY_MESHES:
            r = solve(nx, pattern, rule)
            rows.append(dict(r, nx=nx, pattern=pattern, rule=rule, u_error=r["u"] / (10 * u_ref) - 1, w_error=r["w"] / (10 * w_ref) - 1))
    # Diagnostics (right, radon7): (a) the linear cantilever, P L^2/EI = 1e-3, against P L^3/(3 EI):
    # bending alone, no membrane coupling; (b) the same elastica at t = 0.3 (L/t = 33 instead of
    # 100, load x 27 so that P L^2/EI stays 4): membrane locking grows with (cell/t)^2.
    diagnostics = []
    for nx in ACCURACY_MESHES:
        lin = solve(nx, "right", "radon7", load=1e-3, steps=1)
        thick = solve(nx, "right", "radon7", thickness=0.3, load=4.0 * 27.0)
        diagnostics.append(dict(nx=nx, linear_w_error=lin["w"] / (1e-3 * 1e3 / 300.0) - 1, thick_w_error=thick["w"] / (10 * w_ref) - 1))
    return dict(rows=rows, diagnostics=diagnostics, reference=(10 * u_ref, 10 * w_ref))


WORKERS["accuracy"] = _worker_accuracy


def run(quick: bool = False, markdown: str | None = None, json_out: bool = False) -> int:
    """Measure, print the tables to stdout (progress to stderr), optionally write them as markdown;
    json_out: the tables' rows as a JSON list on stdout instead (the text goes to stderr)."""
    settings = QUICK if quick else FULL
    start = time.perf_counter()
    machine = machine_info()
    results = measure(settings, progress=lambda msg: print(f"bench plate: {msg} ...", file=sys.stderr, flush=True))
    header, tables = build_tables(machine, settings, results)
    elapsed = time.perf_counter() - start
    footer = f"benchmark wall time {elapsed:.0f} s"
    print("\n\n".join([header] + [t.text() for t in tables] + [footer]), file=sys.stderr if json_out else sys.stdout)
    if json_out:
        print(json.dumps(json_rows(machine, results, tables), indent=1, allow_nan=False))
    if markdown:
        body = ["```text\n" + header + "\n```"] + [t.markdown() for t in tables] + [footer]
        Path(markdown).write_text("\n\n".join(body) + "\n")
        print(f"markdown tables written to {markdown}", file=sys.stderr)
    return 0


def json_rows(machine: dict, results: dict, tables: list[Table]) -> list[dict]:
    """One dict per table row: benchmark, table (its title), cpu, load (the 1-minute load average
    at the end), other_cores (the most cores other processes kept busy in any stage) and one key
    per column (numbers where the cell is a number)."""
    from benchmarks._common import cell_value

    load = round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None
    other = max((cores for _, cores in results.get("foreign", [])), default=None)
    out = []
    for t in tables:
        for row in t.rows:
            entry = {"benchmark": "plate", "table": t.title, "cpu": machine["cpu"], "load": load, "other_cores": None if other is None else round(other, 3)}
            entry.update((h, cell_value(c)) for h, c in zip(t.headers, row))
            out.append(entry)
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="fewer meshes, repeats and fresh processes (about a minute)")
    parser.add_argument("--markdown", metavar="FILE", help="also write the tables as markdown to FILE")
    parser.add_argument("--json", action="store_true", help="print every table's rows as a JSON list on stdout (the tables go to stderr)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_arguments(parser)
    parser.add_argument("--worker", choices=sorted(WORKERS), help=argparse.SUPPRESS)
    parser.add_argument("--options", default="{}", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(WORKERS[args.worker](json.loads(args.options))))
        return 0
    return run(quick=args.quick, markdown=args.markdown, json_out=args.json)


if __name__ == "__main__":
    raise SystemExit(main())
