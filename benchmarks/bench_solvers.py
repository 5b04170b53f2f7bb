"""Linear-solver benchmark: which factorisation path is fastest for the Newton matrices of strips,
square plates and fins, and whether the rule in physics/solvers/factorization.py picks it.

    fufgym bench solvers [--quick] [--json] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_solvers.py [--quick] [--json] [--markdown FILE]

The matrices are generalised-alpha iteration matrices (mass / (beta h^2) + damping + tangent
stiffness, h = 1 ms, rho_inf = 0.8, as the integrator forms them) at the start of a run: clamped
plates at rest (strips one and four cells across, 10 m x 1 m, the Sze cantilever's; squares
0.1 m, NeoHookean 0.5 MPa, 2 mm) and fins formed at rest (physics.fin.Fin at the default spec).
Each matrix is factorised through Factorization.of_pattern, the integrator's call, forced to each
path by patching the module's limits: banded Cholesky, dense LU, banded LU, SuperLU; the fastest
of 5 rounds of repeated calls. Dense LU is skipped above DENSE_SKIP unknowns (seconds per call).

Two rules are checked against the measurements: the Cholesky family (what a symmetric positive
definite matrix gets: the fin while no contact point slips, every static plate) and the LU family
(what a matrix Cholesky does not take gets: multipliers, a slipping contact's asymmetry beyond the
approximation, an indefinite matrix), each as the path it picks and its time against the fastest
path of that family. The measuring process runs on one thread.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._common import fastest_call, machine_line, publish, reexec_single_core, stage_line, table  # noqa: E402

DENSE_SKIP = 2500  # unknowns above which dense LU is not timed
STEP = 1e-3  # [s] the iteration matrix's time step
# (family, label, builder arguments)
STRIPS = ((4, 1), (8, 1), (16, 1), (32, 1), (16, 4), (48, 4))
SQUARES = (2, 3, 5, 7, 10, 16, 20, 30, 40)
FINS = ((5, 1), (5, 2), (5, 4), (5, 6), (8, 6), (10, 8), (20, 16))
QUICK_STRIPS = ((4, 1), (16, 1), (16, 4))
QUICK_SQUARES = (2, 5, 10)
QUICK_FINS = ((5, 1), (5, 4), (10, 8))
PATHS = {  # path: (DENSE_LIMIT, BANDED_LIMIT, CHOLESKY_BAND_LIMIT, CHOLESKY) that force it
    "chol": (-1, -1, 1 << 62, True),
    "dense": (1 << 62, -1, -1, False),
    "banded LU": (-1, 1 << 62, -1, False),
    "SuperLU": (-1, -1, -1, False),
}


def _plate_matrix(nx: int, ny: int, length: float, width: float, pattern: str):
    import physics as ph

    mesh = ph.rectangle_mesh(length, width, nx, ny, pattern=pattern)
    plate = ph.Plate(mesh, ph.NeoHookean(shear_modulus=0.5e6), thickness=0.002, density=1200.0)
    scene = ph.Scene([plate], effects=[], supports=[ph.Clamp(plate, mesh.node_set("left"))])
    return _iteration_matrix(scene)


def _fin_matrix(n_radial: int, n_per_bay: int):
    from physics.fin import Fin, FinSpec

    marker = (("M", 1.5),) if n_per_bay % 2 == 0 else (("M", 1.0),)  # a mid-bay marker needs an outer-edge node there
    fin = Fin(FinSpec(n_radial=n_radial, n_per_bay=n_per_bay, marker_positions=marker))
    return _iteration_matrix(fin.scene, fin.form(0.0), fin.initial_extras())


def _iteration_matrix(scene, q=None, extras=None):
    """(SparsePattern, values) of the scene's generalised-alpha iteration matrix at its start."""
    from physics import EvaluationContext
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    integ = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=STEP))
    st = integ.initial_state(q=q, extras=extras, h=STEP)
    ev = scene.evaluate(EvaluationContext(scene, st.q, st.v, st.t, 1.0, st.extras), True, tangent_weights=integ.iteration_weights(STEP))
    return scene.pattern, ev.combined


def _fastest(fn, n: int) -> float:
    """Seconds per call: the fastest of 5 rounds, each of enough calls to last ~0.3 ms x n^2/1e3."""
    return fastest_call(fn, calls=max(2, int(3e5 / n**2)))


def measure_matrix(pattern, data) -> dict:
    """{path: seconds} for each path of PATHS (dense skipped above DENSE_SKIP), and the paths the
    current rule picks: {"pick cholesky family": method, "pick LU family": method}."""
    from physics.solvers import factorization as F

    names = ("DENSE_LIMIT", "BANDED_LIMIT", "CHOLESKY_BAND_LIMIT", "CHOLESKY")
    saved = tuple(getattr(F, k) for k in names)

    def factorise():
        return F.Factorization.of_pattern(pattern, data, symmetric_approximation=True)

    out = {}
    try:
        out["pick cholesky family"] = factorise().method
        F.CHOLESKY = False
        out["pick LU family"] = factorise().method
        for path, limits in PATHS.items():
            if path == "dense" and pattern.n > DENSE_SKIP:
                continue
            for k, v in zip(names, limits):
                setattr(F, k, v)
            method = factorise().method
            expected = {"chol": "banded-cholesky", "dense": "dense", "banded LU": "banded", "SuperLU": "sparse"}[path]
            if not method.startswith(expected):
                raise RuntimeError(f"forcing the {path} path gave {method}")
            out[path] = _fastest(factorise, pattern.n)
    finally:
        for k, v in zip(names, saved):
            setattr(F, k, v)
    return out


def _cases(quick: bool):
    strips, squares, fins = (QUICK_STRIPS, QUICK_SQUARES, QUICK_FINS) if quick else (STRIPS, SQUARES, FINS)
    for nx, ny in strips:
        yield "strip", f"{nx}x{ny} {'right' if ny == 1 else 'crossed'}", lambda nx=nx, ny=ny: _plate_matrix(nx, ny, 10.0, 1.0, "right" if ny == 1 else "crossed")
    for n in squares:
        yield "square", f"{n}x{n}", lambda n=n: _plate_matrix(n, n, 0.1, 0.1, "right")
    for nr, nb in fins:
        yield "fin", f"{nr}x{nb}", lambda nr=nr, nb=nb: _fin_matrix(nr, nb)


def _ms(seconds) -> str:
    return "" if seconds is None else f"{1e3 * seconds:.3f}" if seconds < 0.01 else f"{1e3 * seconds:.1f}"


LABELS = {"banded-cholesky": "chol", "banded-cholesky+skew": "chol", "dense": "dense", "banded": "banded LU", "sparse": "SuperLU"}


def solver_table(quick: bool, progress) -> list[str]:
    from physics.solvers import factorization as F

    rows = []
    for family, label, build in _cases(quick):
        progress(f"{family} {label} ...")
        pattern, data = build()
        m = measure_matrix(pattern, data)
        times = {p: m[p] for p in PATHS if p in m}
        fastest = min(times, key=times.get)
        lu_times = {p: t for p, t in times.items() if p != "chol"}
        lu_fastest = min(lu_times, key=lu_times.get)
        chol_pick, lu_pick = LABELS[m["pick cholesky family"]], LABELS[m["pick LU family"]]
        rows.append([
            family, label, pattern.n, F.pattern_band_plan(pattern).half_band, *(_ms(times.get(p)) for p in PATHS), fastest,
            chol_pick, f"{times[chol_pick] / times[fastest]:.2f}" if chol_pick in times else "",
            lu_pick, f"{times[lu_pick] / times[lu_fastest]:.2f}" if lu_pick in times else "",
        ])
    return table(
        ["family", "mesh", "unknowns", "half-band", "chol ms", "dense ms", "banded LU ms", "SuperLU ms", "fastest", "rule: SPD", "x fastest", "rule: LU family", "x fastest LU"],
        rows, "llrrrrrrlllll"[:4] + "rrrrlrlrlr"[:0] + "rrrrlrrlr",
        title=f"Factorization.of_pattern per path on generalised-alpha iteration matrices (h = {STEP * 1e3:g} ms), fastest of 5 rounds",
    ) + [
        f"limits: CHOLESKY_BAND_LIMIT = {F.CHOLESKY_BAND_LIMIT} (banded Cholesky at any size), LU family: DENSE_LIMIT = {F.DENSE_LIMIT} unknowns, BANDED_LIMIT = {F.BANDED_LIMIT};",
        "rule: SPD = the path a symmetric positive definite matrix gets, x fastest its time against the fastest path; rule: LU family = the path with Cholesky",
        f"off (CHOLESKY = False), x fastest LU against the fastest of dense, banded LU and SuperLU; dense not timed above {DENSE_SKIP} unknowns.",
    ]


def measure(quick: bool) -> list[str]:
    lines = [f"fufgym solvers benchmark ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", machine_line(), ""]
    lines += solver_table(quick, progress=lambda msg: print(f"bench solvers: {msg}", file=sys.stderr, flush=True)) + [stage_line("solver paths")]
    return lines


def run(quick: bool = False, markdown: str | None = None, json_out: bool = False) -> int:
    argv = (["--quick"] if quick else []) + (["--markdown", markdown] if markdown else []) + (["--json"] if json_out else [])
    code = reexec_single_core(__file__, argv)
    if code is not None:
        return code
    return publish(measure(quick), markdown, json_out=json_out, benchmark="solvers")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="three matrices per family")
    p.add_argument("--markdown", metavar="FILE", help="also write the tables to FILE")
    p.add_argument("--json", action="store_true", help="print the rows as a JSON list on stdout (the tables go to stderr)")
    a = p.parse_args(argv)
    return run(quick=a.quick, markdown=a.markdown, json_out=a.json)


if __name__ == "__main__":
    raise SystemExit(main())
