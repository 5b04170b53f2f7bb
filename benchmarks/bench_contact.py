"""Crawl-scene benchmark: the cost of ground contact, real-time factors, accuracy and its cost.

Prints tables (no timed assertions). Run it as

    fufgym bench contact [--quick] [--json] [--markdown FILE] [--plot FILE.png]
    PYTHONPATH=. python benchmarks/bench_contact.py [--quick] [--json] [--markdown FILE] [--plot FILE.png]

The scene is configs/experiments/crawl.yaml at 0.25 Hz (the tethered fin, the paper's wave, ground
contact with mu = 0.6, Kelvin-Voigt damping) with the mesh overridden:
1. contact overhead: from one state in the crawl (t = 6 s, points in contact), the same fixed-step
   window integrated with and without the contact effect in the scene, interleaved, min of rounds;
2. steps per second and real-time factor of the crawl with the config's adaptive steps (h_max
   and rtol of crawl.yaml) over its last gait period (8..12 s) and each half of it, for three
   meshes, and on the coarse mesh for each Newton mode at the config's rtol and at 1e-6, and for
   the linear-solver paths (the factorisations by path, their cost against banded LU, and the
   period with and without the skew correction);
3. the solver settings' own error: the last-cycle mean thrust and marker M over the whole crawl
   (3 periods) for several (Newton mode, rtol, h_max) against full Newton at rtol 1e-8 and
   h 2.5 ms on the same mesh, with wall times (coarse and medium; --quick: coarse only);
4. accuracy and its cost: the mean thrust over the second gait period (4..8 s) per mesh and
   largest step, against the finest run (finest mesh, smallest step), with its wall time;
   --plot draws this and the solver settings' table as error against wall time (log-log).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._common import interleaved_min, json_rows, machine_line, reexec_single_core, stage_line, table  # noqa: E402

# (label, n_radial, n_per_bay)
MESHES = (("coarse", 5, 2), ("medium", 5, 4), ("fine", 10, 8))  # n_radial: the 0.06 m chuck ends on a node
QUICK_MESHES = MESHES[:2]
STEPS = (1e-2, 5e-3, 2.5e-3)
QUICK_STEPS = (1e-2, 5e-3)
OVERHEAD_START = 6.0  # [s] (the second period, M in contact around 8 s; several points at 6 s)
OVERHEAD_WINDOW = 0.25  # [s]
# The real-time factor is measured over the last gait period of the crawl (the one its means use):
# a whole period, because its cost is uneven. The half in which M and its neighbours touch down
# (10..12 s) takes 2-3x the steps' time of the other (8..10 s), through stick-slip switching
# (refactorisations and rejected steps); timing only 4..6 s, an easy half, overstated the factor
# by ~1.8x (docs/performance.md, "The crawl over a whole gait period").
RTF_WINDOW = (8.0, 12.0)
THRUST_WINDOW = (4.0, 8.0)  # the second gait period at 0.25 Hz


# The windows above are times of a 0.25 Hz gait (a 4 s period): the benchmark runs the crawl
# config at that frequency, whatever the experiment's own (the paper's 0.125 Hz).
BENCH_FREQUENCY = 0.25


STOP_TANGENTIAL_SCALES = (1.0, 100.0, 10000.0)
STOP_STEPS = (1e-3, 2.5e-4)
STOP_MASSES = (0.01, 1.0, 100.0)  # [kg]: omega h from 3.2 (the step does not resolve the stick spring) to 0.03
STOP_DAMPING_RATIOS = (1.0, 0.3)
STOP_MASS_T_END = 2.3  # [s]: 2 s after the stop, for the heaviest slider's slower recovery


def stop_stiffness() -> float:
    """The incline slider's stick spring k_T = k_N (per area) x its area [N/m]."""
    from physics.validation.cases.contact import AREA, PENALTY

    return PENALTY * AREA


def _config(step=None):
    """The crawl config (configs/experiments/crawl.yaml) at BENCH_FREQUENCY, with its largest
    step replaced if given."""
    from fufgym.experiments.contact import load_config

    cfg = load_config("crawl")
    cfg = dataclasses.replace(cfg, fin=dataclasses.replace(cfg.fin, frequency=BENCH_FREQUENCY))
    return cfg if step is None else dataclasses.replace(cfg, dynamics=dataclasses.replace(cfg.dynamics, step=step))


def _run(fin, q0, extras, t0, t1, step, on_step=None, fixed=False, v0=None, newton=None, rtol=None):
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    cfg = _config(step).dynamics
    settings = IntegratorSettings(
        rho_inf=cfg.rho_inf, h_max=step, h_min=step / 64 if fixed else cfg.min_step, rtol=cfg.rtol if rtol is None else rtol, atol=cfg.atol, newton=newton or cfg.newton
    )
    integ = GeneralizedAlpha(fin.scene, settings)
    state = integ.initial_state(q=q0, v=v0, extras=extras, t=t0, h=step)
    start = time.perf_counter()
    state = integ.advance(state, t1, on_step=on_step)
    return time.perf_counter() - start, integ, state


def _fin(n_radial, n_per_bay, with_contact=True):
    from fufgym.experiments.contact import crawling_fin, fin_spec_of, scene_of
    from physics.effects.material_damping import KelvinVoigtDamping
    from physics.fin import Fin

    cfg = _config()
    if with_contact:
        return crawling_fin(cfg, n_radial=n_radial, n_per_bay=n_per_bay)
    spec = fin_spec_of(cfg, n_radial=n_radial, n_per_bay=n_per_bay)
    return Fin(spec, extra_effects=[lambda fin: KelvinVoigtDamping(fin.plate, scene_of(cfg).damping_time)]), None


def overhead(mesh, rounds):
    """Per-step wall time and Newton iterations of one fixed-step window from a crawl state:
    the fin in air (no contact effect), with the contact effect listed but the ground 1 m below
    (evaluated, never active: the pure cost of the effect), and crawling (contact active)."""
    from fufgym.experiments.contact import friction_of, scene_of
    from physics.effects.contact import GroundContact, Plane, plate_nodes
    from physics.effects.material_damping import KelvinVoigtDamping
    from physics.fin import Fin

    label, nr, nb = mesh
    fin, contact = _fin(nr, nb)
    q0 = fin.form(0.0)
    cfg = _config()
    _, _, state = _run(fin, q0, fin.initial_extras(), 0.0, OVERHEAD_START, cfg.dynamics.step)
    air, _ = _fin(nr, nb, with_contact=False)
    c = cfg.contact
    tau = scene_of(cfg).damping_time
    far = Fin(air.spec, extra_effects=[
        lambda f: GroundContact(Plane(point=(0.0, 0.0, -1.0)), plate_nodes(f.plate), c.normal_stiffness, c.tangential_stiffness, mu_s=friction_of(cfg)[0], mu_k=friction_of(cfg)[1], name="ground"),
        lambda f: KelvinVoigtDamping(f.plate, tau),
    ])
    extras_air = {k: v for k, v in state.extras.items() if not k.startswith("contact/")}
    h = 2.5e-3
    n_active = int((state.extras[contact.history_key].state != 0).sum())

    def window(f, extras):
        def run():
            w, integ, _ = _run(f, state.q, extras, state.t, state.t + OVERHEAD_WINDOW, h, fixed=True, v0=state.v)
            return w / integ.stats.steps, integ.stats.iterations / integ.stats.steps

        return run

    best = interleaved_min({"air": window(air, extras_air), "far": window(far, extras_air), "crawl": window(fin, state.extras)}, rounds)
    return label, fin.scene.unknowns.size, n_active, best


def _window_start(mesh):
    """(fin, the crawl's state at RTF_WINDOW[0], the config's h_max) on one mesh."""
    _, nr, nb = mesh
    fin, _ = _fin(nr, nb)
    h = _config().dynamics.step
    _, _, state = _run(fin, fin.form(0.0), fin.initial_extras(), 0.0, RTF_WINDOW[0], h)
    return fin, state, h


def real_time(mesh, rounds):
    """(label, unknowns, steps, rejected, steps/s, real-time factor over RTF_WINDOW, and over its
    first and second halves) with the config's settings, the fastest of `rounds` runs from the
    same state (the same steps each run)."""
    label = mesh[0]
    fin, state, h = _window_start(mesh)
    middle = 0.5 * (RTF_WINDOW[0] + RTF_WINDOW[1])

    def run():
        first, integ, mid = _run(fin, state.q, state.extras, state.t, middle, h, v0=state.v)
        second, integ2, _ = _run(fin, mid.q, mid.extras, mid.t, RTF_WINDOW[1], mid.h, v0=mid.v)
        steps = integ.stats.steps + integ2.stats.steps
        return first + second, first, second, steps, integ.stats.rejected + integ2.stats.rejected

    wall, first, second, steps, rejected = interleaved_min({"crawl": run}, rounds)["crawl"]
    half = 0.5 * (RTF_WINDOW[1] - RTF_WINDOW[0])
    return label, fin.scene.unknowns.size, steps, rejected, steps / wall, 2 * half / wall, half / first, half / second


def newton_modes(mesh, rounds):
    """Real-time factor and Newton statistics of the RTF window for each Newton mode and two
    tolerances (the config's and 1e-6, its former one) at the config's h_max,
    interleaved rounds, fastest kept."""
    label = mesh[0]
    fin, state, h = _window_start(mesh)
    span = RTF_WINDOW[1] - RTF_WINDOW[0]

    def window(newton, rtol):
        def run():
            wall, integ, _ = _run(fin, state.q, state.extras, state.t, RTF_WINDOW[1], h, v0=state.v, newton=newton, rtol=rtol)
            S = integ.stats
            return wall, span / wall, S.iterations / S.steps, S.factorizations / S.steps, S.rejected

        return run

    variants = {(n, r): window(n, r) for n in ("modified", "per-step") for r in (_config().dynamics.rtol, 1e-6)}
    return label, fin.scene.unknowns.size, interleaved_min(variants, rounds)


def solver_paths(mesh, rounds, sample=20):
    """The linear-solver paths of the crawl's RTF window (physics.solvers.factorization.Factorization, as
    the integrator calls it): {method: (count, ms per factorisation on that path, ms for banded LU
    of the same matrices)} over up to `sample` recorded matrices per method (fastest of 3 x 5
    calls each), and the window's real-time factor with the skew correction and without it
    (SKEW_RANK_FRACTION = 0: banded LU where the symmetric part is not enough), interleaved rounds,
    fastest kept: {label: (wall, real-time factor, factorisation seconds, steps, rejected)}."""
    from physics.solvers import factorization

    fin, state, h = _window_start(mesh)
    span = RTF_WINDOW[1] - RTF_WINDOW[0]
    recorded: dict = {}
    integrators_call = factorization.Factorization.__dict__["of_pattern"]

    def recording(cls, pattern, data, *args, **kwargs):
        f = integrators_call.__func__(cls, pattern, data, *args, **kwargs)
        recorded.setdefault(f.method, []).append((pattern, data.copy(), args, kwargs))
        return f

    factorization.Factorization.of_pattern = classmethod(recording)
    try:
        _run(fin, state.q, state.extras, state.t, RTF_WINDOW[1], h, v0=state.v)
    finally:
        factorization.Factorization.of_pattern = integrators_call

    def best_ms(call):
        out = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            for _ in range(5):
                call()
            out = min(out, (time.perf_counter() - t0) / 5)
        return 1e3 * out

    def banded_lu(pattern, data):
        cholesky = factorization.CHOLESKY
        factorization.CHOLESKY = False
        try:
            return factorization.Factorization(pattern.matrix(data))
        finally:
            factorization.CHOLESKY = cholesky

    paths = {}
    for method, calls in recorded.items():
        chosen = calls[:: max(1, len(calls) // sample)][:sample]
        own = [best_ms(lambda c=c: factorization.Factorization.of_pattern(c[0], c[1], *c[2], **c[3])) for c in chosen]
        lu = [best_ms(lambda c=c: banded_lu(c[0], c[1])) for c in chosen]
        paths[method] = (len(calls), sum(own) / len(own), sum(lu) / len(lu))

    def window(fraction):
        def run():
            kept = factorization.SKEW_RANK_FRACTION
            factorization.SKEW_RANK_FRACTION = fraction
            try:
                wall, integ, _ = _run(fin, state.q, state.extras, state.t, RTF_WINDOW[1], h, v0=state.v)
            finally:
                factorization.SKEW_RANK_FRACTION = kept
            S = integ.stats
            return wall, span / wall, S.factorization_seconds, S.steps, S.rejected

        return run

    windows = interleaved_min({f"skew correction (SKEW_RANK_FRACTION {factorization.SKEW_RANK_FRACTION:g})": window(factorization.SKEW_RANK_FRACTION), "banded LU instead (0)": window(0.0)}, rounds)
    return mesh[0], fin.scene.unknowns.size, paths, windows


# (newton, rtol, h_max) of the solver-settings table; the first is the reference.
SOLVER_REFERENCE = ("full", 1e-8, 2.5e-3)
SOLVER_VARIANTS = (("modified", 1e-6, 5e-3), ("modified", 1e-4, 1e-2), ("modified", 1e-3, 5e-3), ("modified", 1e-3, 1e-2), ("per-step", 1e-3, 1e-2))


def solver_error(mesh):
    """{(newton, rtol, h_max): (last-cycle mean thrust [N], max |M - M_ref| over 4..12 s [m], wall
    [s], steps, rejected)} of the whole crawl (config.periods) on one mesh, for SOLVER_REFERENCE
    and SOLVER_VARIANTS: the error the solver settings add on that mesh."""
    import numpy as np

    from fufgym.experiments.contact import crawl_summary, simulate_crawl

    label, nr, nb = mesh
    cfg = _config()
    grid = np.linspace(1.0 / cfg.fin.frequency, cfg.periods / cfg.fin.frequency, 2001)  # after the ramp
    out = {}
    for newton, rtol, h in (SOLVER_REFERENCE,) + SOLVER_VARIANTS:
        c = dataclasses.replace(cfg, dynamics=dataclasses.replace(cfg.dynamics, newton=newton, rtol=rtol, step=h))
        run = simulate_crawl(c, progress=False, n_radial=nr, n_per_bay=nb)
        M = np.stack([np.interp(grid, run["t"], run["marker_M"][:, k]) for k in range(3)], axis=1)
        summary = crawl_summary(run)
        out[(newton, rtol, h)] = (summary["mean_thrust_N"], M, run["wall"], run["steps"], run["rejected"])
    ref_M = out[SOLVER_REFERENCE][1]
    return {k: (T, float(np.abs(M - ref_M).max()), wall, steps, rej) for k, (T, M, wall, steps, rej) in out.items()}


def mean_thrust(mesh, step):
    """(mean X friction over THRUST_WINDOW [N], wall seconds of the whole 0..8 s run)."""
    import numpy as np

    label, nr, nb = mesh
    fin, contact = _fin(nr, nb)
    q0 = fin.form(0.0)
    rows = []
    key = contact.history_key

    def rec(s):
        if s.t >= THRUST_WINDOW[0] - 1e-12:
            rows.append((s.t, float(s.extras[key].friction_force[:, 0].sum())))

    wall, integ, _ = _run(fin, q0, fin.initial_extras(), 0.0, THRUST_WINDOW[1], step, on_step=rec)
    r = np.array(rows)
    return float(np.trapezoid(r[:, 1], r[:, 0]) / (r[-1, 0] - r[0, 0])), wall, integ.stats.steps


def plot_accuracy_cost(path, thrust_rows, ref_key, solver_tables) -> Path:
    """What accuracy costs in time, as a PNG at `path`: (left) the mean-thrust error against the
    finest run over the wall time of 0..8 s, one line per mesh through its step sizes; (right) the
    solver settings' thrust error against the same mesh's tight solve over the whole crawl's wall
    time, one marker per (Newton mode, rtol, h_max). Errors are drawn as |error| on a log axis
    (an error of exactly 0 at 1e-3 %); the references themselves are left out."""
    from fufgym.experiments.common import pyplot

    plt = pyplot()
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    fig, (left, right) = plt.subplots(1, 2, figsize=(12.5, 4.2))
    for label in dict.fromkeys(label for label, _ in thrust_rows):
        points = [(wall, 100 * err, h) for (lab, h), (err, wall) in thrust_rows.items() if lab == label and (lab, h) != ref_key]
        if not points:
            continue
        walls, errs, hs = zip(*sorted(points))
        left.plot(walls, errs, "o-", label=label)
        for w, e, h in points:
            left.annotate(f"{1e3 * h:g} ms", (w, e), textcoords="offset points", xytext=(4, 4), fontsize=8)
    left.set(xscale="log", yscale="log", xlabel="wall time for 0..8 s of crawl [s]", ylabel="|mean thrust error| vs the finest run [%]",
             title=f"mesh and step (reference: {ref_key[0]}, {1e3 * ref_key[1]:g} ms)")
    left.grid(True, which="both", alpha=0.3)
    left.legend(title="mesh")
    markers = dict(zip(SOLVER_VARIANTS, "osD^v"))
    for colour, (mesh, rows) in enumerate(solver_tables.items()):
        for key, (err, wall) in rows.items():
            if key != SOLVER_REFERENCE:
                right.plot([wall], [max(abs(err), 1e-3)], markers.get(key, "x"), color=f"C{colour}", markersize=7)
    meshes = [right.plot([], [], "s", color=f"C{c}", label=mesh)[0] for c, mesh in enumerate(solver_tables)]
    settings = [right.plot([], [], m, color="grey", label=f"{newton} {rtol:.0e} {1e3 * h:g} ms")[0] for (newton, rtol, h), m in markers.items()]
    right.add_artist(right.legend(handles=meshes, title="mesh", loc="best", fontsize=8))
    right.legend(handles=settings, title="newton, rtol, h_max", loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7)
    right.set(xscale="log", yscale="log", xlabel="wall time for the whole 12 s crawl [s]", ylabel="|thrust error| vs full Newton, rtol 1e-8, 2.5 ms [%]",
              title="solver settings (same mesh)")
    right.grid(True, which="both", alpha=0.3)
    for ax in (left, right):
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
            axis.set_minor_formatter(NullFormatter())
    fig.suptitle("What accuracy costs in time: the crawl (configs/experiments/crawl.yaml), one core")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def friction_stop_table() -> list[str]:
    """What a friction stop's accuracy costs: the incline slider's final position against the exact
    Coulomb stop for tangential penalties k_T / k_N and time steps h (the table's lines)."""
    from physics.validation.cases.contact import stop_accuracy

    from physics.effects.contact import STICK_RECOVERY

    rows, base = [], None
    for scale in STOP_TANGENTIAL_SCALES:
        for h in STOP_STEPS:
            for kappa in (0.0, STICK_RECOVERY):
                r = stop_accuracy(scale, h, stick_recovery=kappa)
                base = base if rows else r["cpu_s"]
                rows.append([f"{scale:g}", f"{1e3 * h:g}", f"{kappa:g}", f"{1e6 * r['final_error']:+.2f}", f"{1e6 * r['max_error_after_stop']:.2f}", f"{1e6 * r['interpolated_stop_error']:+.2f}", r["steps"], f"{r['cpu_s']:.2f}", f"{r['cpu_s'] / base:.2f}"])
    lines = table(
        ["k_T / k_N", "h ms", "stick recovery", "final - exact stop um", "max |x - exact| after the stop um", "velocity reversal - exact um", "steps", "CPU s", "cost x first"], rows,
        title="Friction stop: the incline slider (1 kg, 15 deg, mu 0.6, launched up at 2.5 m/s, 1.3 s) at rest against the exact Coulomb stop, by tangential penalty, step and stick recovery (critical damping scaled with k_T)",
    )
    rows = []
    for mass in STOP_MASSES:
        for zeta in STOP_DAMPING_RATIOS:
            for kappa in (0.0, STICK_RECOVERY):
                r = stop_accuracy(stick_recovery=kappa, mass=mass, damping_ratio=zeta, t_end=STOP_MASS_T_END)
                omega_h = math.sqrt(stop_stiffness() / mass) * STOP_STEPS[0]
                rows.append([f"{mass:g}", f"{omega_h:.3g}", f"{zeta:g}", f"{kappa:g}", f"{1e6 * r['final_error']:+.2f}", f"{1e6 * r['max_error_after_stop']:.2f}"])
    lines += [""] + table(
        ["mass kg", "omega h", "damping ratio", "stick recovery", f"final - exact stop um (at {STOP_MASS_T_END:g} s)", "max |x - exact| after the stop um"], rows,
        title="Friction stop by the slider's mass (default k_T, h = 1 ms): omega h = sqrt(k_T / m) h says whether the step resolves the stick spring",
    )
    return lines + [stage_line("friction stop")]


def main(argv=None) -> int:
    code = reexec_single_core(__file__, list(sys.argv[1:] if argv is None else argv))
    if code is not None:
        return code
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two meshes, two step sizes, fewer rounds, the solver-settings table on the coarse mesh only")
    parser.add_argument("--markdown", type=Path, help="also write the tables to this file")
    parser.add_argument("--plot", type=Path, help="also draw what accuracy costs in time (PNG) to this file")
    parser.add_argument("--json", action="store_true", help="print every table's rows as a JSON list on stdout (the tables go to stderr)")
    parser.add_argument("--stage", choices=("all", "friction-stop"), default="all", help="run every table (default) or only the friction stop's accuracy and cost")
    args = parser.parse_args(argv)
    if not args.json:
        return _measure(args)
    with contextlib.redirect_stdout(sys.stderr):
        code = _measure(args)
    print(json.dumps(json_rows("contact"), indent=1, allow_nan=False))
    return code


def _measure(args: argparse.Namespace) -> int:
    """Run the stages, print each table as it is done; 0."""
    meshes = QUICK_MESHES if args.quick else MESHES
    steps = QUICK_STEPS if args.quick else STEPS
    lines = [machine_line(), ""]
    print(lines[0], flush=True)

    block = friction_stop_table()
    print("\n".join(block), flush=True)
    lines += block + [""]
    if args.stage == "friction-stop":
        if args.markdown:
            args.markdown.write_text("```\n" + "\n".join(lines) + "\n```\n")
        return 0

    rows = []
    for mesh in meshes:
        label, n, active, best = overhead(mesh, rounds=2 if args.quick else 3)
        air, far, crawl = best["air"], best["far"], best["crawl"]
        rows.append([label, n, active, f"{1e3 * air[0]:.2f}", f"{1e3 * far[0]:.2f}", f"{far[0] / air[0]:.2f}", f"{1e3 * crawl[0]:.2f}", f"{crawl[0] / air[0]:.2f}", f"{air[1]:.2f}", f"{far[1]:.2f}", f"{crawl[1]:.2f}"])
    block = table(
        ["mesh", "unknowns", "points in contact", "air ms/step", "listed ms/step", "listed/air", "crawl ms/step", "crawl/air", "air its", "listed its", "crawl its"], rows,
        title=f"Contact overhead (fixed h = 2.5 ms, {OVERHEAD_WINDOW:g} s from the crawl state at t = {OVERHEAD_START:g} s; min of interleaved rounds)",
    ) + ["air: no contact effect; listed: contact effect evaluated, ground 1 m below (never active); crawl: contact active", stage_line("contact overhead")]
    print("\n".join(block), flush=True)
    lines += block + [""]

    rows, base = [], None
    for mesh in meshes:
        label, n, nsteps, rej, sps, rtf, rtf_first, rtf_second = real_time(mesh, rounds=2 if args.quick else 3)
        base = base if rows else rtf  # the first mesh's real-time factor: the run's baseline
        rows.append([label, n, nsteps, rej, f"{sps:.0f}", f"{rtf:.2f}", f"{base / rtf:.2f}", f"{rtf_first:.2f}", f"{rtf_second:.2f}"])
    cfg = _config()
    d = cfg.dynamics
    settings = f"the config: {d.newton} Newton, rtol {d.rtol:g}, adaptive steps up to {1e3 * d.step:g} ms"
    mid = 0.5 * (RTF_WINDOW[0] + RTF_WINDOW[1])
    block = table(
        ["mesh", "unknowns", "steps", "rejected", "steps/s", "real-time factor", f"cost x {meshes[0][0]}", f"{RTF_WINDOW[0]:g}..{mid:g} s", f"{mid:g}..{RTF_WINDOW[1]:g} s"], rows,
        title=f"Crawl real-time factor ({settings}; the last gait period {RTF_WINDOW[0]:g}..{RTF_WINDOW[1]:g} s and its halves, fastest of {2 if args.quick else 3} runs; cost = wall time per simulated second against the first mesh's)",
    ) + [stage_line("real-time factor")]
    print("\n".join(block), flush=True)
    lines += block + [""]

    label, n, best = newton_modes(meshes[0], rounds=1 if args.quick else 2)
    base = next(iter(best.values()))[1]  # the first mode's real-time factor: the run's baseline
    first = "/".join(str(k) for k in next(iter(best)))
    rows = [[label, n, newton, f"{rtol:.0e}", f"{rtf:.2f}", f"{base / rtf:.2f}", f"{its:.2f}", f"{facts:.2f}", rej] for (newton, rtol), (_, rtf, its, facts, rej) in best.items()]
    block = table(
        ["mesh", "unknowns", "newton", "rtol", "real-time factor", f"cost x {first}", "it/step", "fact/step", "rejected"], rows,
        title=f"Newton modes on the crawl ({label} mesh, adaptive steps up to {1e3 * d.step:g} ms, window {RTF_WINDOW[0]:g}..{RTF_WINDOW[1]:g} s; {settings})",
    ) + [stage_line("Newton modes")]
    print("\n".join(block), flush=True)
    lines += block + [""]

    label, n, paths, windows = solver_paths(meshes[0], rounds=1 if args.quick else 2)
    total = sum(count for count, _, _ in paths.values())
    rows = [[label, n, method, count, f"{100 * count / total:.0f}", f"{own:.3f}", f"{lu:.3f}", f"{lu / own:.2f}"] for method, (count, own, lu) in sorted(paths.items())]
    block = table(
        ["mesh", "unknowns", "path", "factorisations", "share %", "ms each", "banded LU ms", "LU/path"], rows,
        title=f"Linear-solver paths in the crawl ({label} mesh, {RTF_WINDOW[0]:g}..{RTF_WINDOW[1]:g} s; {settings}): Factorization.of_pattern as the integrator calls it, against banded LU of the same matrices (up to 20 per path, fastest of 3 x 5 calls)",
    )
    rows = [[label, name, f"{rtf:.2f}", f"{fact:.3f}", steps, rej] for name, (_, rtf, fact, steps, rej) in windows.items()]
    block += [""] + table(
        ["mesh", "factorisation", "real-time factor", "factorisation s", "steps", "rejected"], rows,
        title=f"The same window with and without the skew correction (interleaved, fastest of {1 if args.quick else 2})",
    ) + [stage_line("solver paths")]
    print("\n".join(block), flush=True)
    lines += block + [""]

    crawl_seconds = cfg.periods / cfg.fin.frequency
    solver_tables = {}  # {mesh: {(newton, rtol, h_max): (thrust error %, wall s)}}, for the plot
    for mesh in meshes[:1] if args.quick else meshes[:2]:
        errors = solver_error(mesh)
        ref_T = errors[SOLVER_REFERENCE][0]
        percent = solver_tables[mesh[0]] = {key: (100 * (T - ref_T) / abs(ref_T), wall) for key, (T, _, wall, _, _) in errors.items()}
        rows = [
            [mesh[0], newton, f"{rtol:.0e}", f"{1e3 * h:g}", f"{T:.5f}", "reference" if (newton, rtol, h) == SOLVER_REFERENCE else f"{percent[(newton, rtol, h)][0]:+.2f}", f"{1e3 * dM:.3f}", steps, rej, f"{wall:.1f}", f"{crawl_seconds / wall:.2f}"]
            for (newton, rtol, h), (T, dM, wall, steps, rej) in errors.items()
        ]
        block = table(
            ["mesh", "newton", "rtol", "h_max ms", "thrust N", "thrust error %", "M error mm", "steps", "rejected", "wall s", "real-time factor"], rows,
            title=f"Solver settings against full Newton at rtol 1e-8, h 2.5 ms on the same mesh ({mesh[0]}): last-cycle mean thrust and max marker M distance after the ramp, whole crawl",
        ) + [stage_line("solver settings")]
        print("\n".join(block), flush=True)
        lines += block + [""]

    results = {}
    for mesh in meshes:
        for h in steps:
            results[(mesh[0], h)] = mean_thrust(mesh, h)
            print(f"  {mesh[0]} h={h:g}: thrust {results[(mesh[0], h)][0]:.5f} N in {results[(mesh[0], h)][1]:.1f} s", flush=True)
    ref_key = (meshes[-1][0], min(steps))
    ref = results[ref_key][0]
    thrust_rows = {}  # {(mesh, h_max): (relative thrust error, wall s)}, for the plot
    rows = []
    for (label, h), (thrust, wall, nsteps) in results.items():
        err = abs(thrust - ref) / abs(ref) if (label, h) != ref_key else 0.0
        thrust_rows[(label, h)] = (err, wall)
        rows.append([label, f"{1e3 * h:g}", f"{thrust:.5f}", f"{100 * err:.1f}" if (label, h) != ref_key else "reference", nsteps, f"{wall:.1f}", f"{(THRUST_WINDOW[1]) / wall:.2f}"])
    block = table(
        ["mesh", "h_max ms", "mean thrust N", "error %", "steps", "wall s (0..8 s)", "real-time factor"], rows,
        title=f"Mean thrust over {THRUST_WINDOW[0]:g}..{THRUST_WINDOW[1]:g} s (second gait period) vs the finest run ({ref_key[0]}, h = {1e3 * ref_key[1]:g} ms)",
    ) + [stage_line("thrust vs mesh and step")]
    print("\n".join(block), flush=True)
    lines += block
    if args.markdown:
        args.markdown.write_text("```\n" + "\n".join(lines) + "\n```\n")
    if args.plot:
        print(f"plot: {plot_accuracy_cost(args.plot, thrust_rows, ref_key, solver_tables)}", flush=True)
    return 0


def run(quick: bool = False, markdown=None, plot=None, json_out: bool = False, stage: str = "all") -> int:
    """Entry point of `fufgym bench contact`."""
    argv = (["--quick"] if quick else []) + (["--markdown", str(markdown)] if markdown else []) + (["--plot", str(plot)] if plot else []) + (["--json"] if json_out else []) + ["--stage", stage]
    return main(argv)


if __name__ == "__main__":
    raise SystemExit(main())
