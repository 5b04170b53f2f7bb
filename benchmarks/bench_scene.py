"""Scene overhead benchmark: a scene that lists no effects costs what the bare elastic plate costs.

Prints one table (no timed assertions). Run it as

    fufgym bench scene [--quick] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_scene.py [--quick] [--markdown FILE]

For clamped square plates (benchmarks/bench_plate.py's case: 0.1 m, neo-Hookean 0.5 MPa, 2 mm,
radon7, left edge clamped; flat, with a smooth transverse initial velocity field) it times one
generalised-alpha step (h = 1 ms, rho_inf = 0.8, full and modified Newton) three ways, side by side
in one process:

  minimal   a hand-written loop doing the plate's work directly: Plate.elastic_forces, the serial
            scatter into a SparsePattern built once, the constant mass rows, Factorization and solve,
            with the integrator's algorithm written out (prediction, the same Newton test and
            updates, the same reuse rule for modified Newton); no Scene, no GeneralizedAlpha;
  scene     GeneralizedAlpha.step on Scene([plate], effects=[], supports=[Clamp]);
  gravity   the same with effects=[Gravity([plate])] (the cheapest effect).

The three run interleaved (minimal, scene, gravity, minimal, ...) over several rounds from the same
start and each keeps its fastest round: the ratios are measured side by side. The minimal loop
reproduces the scene's states bit for bit (checked and printed), so both do the same work.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._common import interleaved_min, machine_line, publish, reexec_single_core, table

H = 1e-3
RHO_INF = 0.8
MESHES = (2, 4, 8, 16)  # n x n cells
QUICK_MESHES = (2, 8)
STEPS = {2: 50, 4: 30, 8: 15, 16: 8}  # short runs: the gravity scene's plate must not sag far (modified Newton then stalls)
ROUNDS = {2: 30, 4: 20, 8: 15, 16: 15}  # interleaved rounds per mesh (more where a round is long and noise bursts hit)
QUICK_ROUNDS = 3
INITIAL_SPEED = 0.05  # peak transverse speed of the initial velocity field [m/s]


class MinimalPlateLoop:
    """Generalised-alpha for one plate with constant supports, written directly on the plate.

    The same arithmetic as GeneralizedAlpha.step for this case (no effects, no constraints, no
    moving prescribed coordinates), so its states equal the scene's bit for bit.
    """

    def __init__(self, plate, prescribed: np.ndarray, reference: np.ndarray, settings):
        import numpy as np
        import scipy.sparse as sp

        from physics.solvers.assembly import SparsePattern, scatter_blocks

        self.plate, self.settings = plate, settings
        n = plate.n_coordinates
        self.n = n
        self.prescribed = prescribed
        self.q_prescribed = reference[prescribed]
        free = np.ones(n, dtype=bool)
        free[prescribed] = False
        self.u = np.flatnonzero(free)
        reduced = np.full(n, -1, dtype=np.int64)
        reduced[self.u] = np.arange(self.u.size)
        self.dofs = plate.element_coordinates
        midx, mvals = plate.mass_blocks()
        self.pattern = SparsePattern(reduced, [self.dofs, midx])
        self.k_positions, m_positions = self.pattern.positions
        self.mass_data = self.pattern.new_data()
        scatter_blocks(mvals, m_positions, self.mass_data)
        rows = np.broadcast_to(midx[:, :, None], mvals.shape).ravel()
        cols = np.broadcast_to(midx[:, None, :], mvals.shape).ravel()
        mass = sp.csr_matrix((mvals.ravel(), (rows, cols)), shape=(n, n))
        self.mass_u = mass[self.u].tocsr()
        self.factor = None

    def step(self, q0, v0, a0, qdd0, h):
        import numpy as np

        from physics.integrators.generalized_alpha import _csr_matvec
        from physics.solvers.assembly import scatter_blocks, scatter_vectors
        from physics.solvers.factorization import Factorization

        s = self.settings
        am, af, gamma, beta = s.coefficients
        u, plate, dofs = self.u, self.plate, self.dofs
        a_tilde = (af * qdd0 - am * a0) / (1.0 - am)
        c_qdd = (1.0 - af) / (1.0 - am)
        q_base = q0 + h * v0 + h * h * (0.5 - beta) * a0 + h * h * beta * a_tilde
        v_base = v0 + h * (1.0 - gamma) * a0 + h * gamma * a_tilde
        qdd = qdd0.copy()
        qdd[self.prescribed] = 0.0
        q = q_base + h * h * beta * c_qdd * qdd
        v = v_base + h * gamma * c_qdd * qdd
        q[self.prescribed], v[self.prescribed] = self.q_prescribed, 0.0
        beta_p = (1.0 - am) / (h * h * beta * (1.0 - af))
        gamma_p = gamma / (h * beta)
        scale_rows = beta * h * h
        inertia = np.empty(u.size)
        zero_u = np.zeros(u.size)
        prev = None
        for it in range(s.max_iterations + 1):
            reuse = s.newton == "modified" and self.factor is not None and self.factor[0] == h
            fe, Ke, _ = plate.elastic_forces(q, dofs, not reuse and it == 0)
            residual = np.zeros(self.n)
            scatter_vectors(fe, dofs, residual)
            _csr_matvec(self.mass_u.indptr, self.mass_u.indices, self.mass_u.data, qdd, inertia)
            res_u = residual[u]
            r = inertia + res_u + zero_u
            rnorm = math.sqrt(r.dot(r))
            scale = math.sqrt(inertia.dot(inertia)) + math.sqrt(res_u.dot(res_u))
            if rnorm <= s.rtol * scale + s.atol and it > 0:
                break
            if it == s.max_iterations:
                raise RuntimeError("minimal loop: Newton did not converge")
            if not reuse:
                if Ke is None:
                    _, Ke, _ = plate.elastic_forces(q, dofs, True)
                stiffness = self.pattern.new_data()
                scatter_blocks(Ke, self.k_positions, stiffness)
                Ke = None  # as in Scene.evaluate, the element blocks are not kept beyond the scatter
                data = (1.0 - am) / (1.0 - af) * self.mass_data + beta * h * h * stiffness
                fact = Factorization(self.pattern.matrix(data))
                if s.newton == "modified":
                    self.factor = (h, fact)
            else:
                fact = self.factor[1]
            dq = fact.solve(scale_rows * r)
            q[u] -= dq
            v[u] -= gamma_p * dq
            qdd[u] -= beta_p * dq
            if reuse and prev is not None and rnorm > 0.5 * prev:
                self.factor = None
            prev = rnorm
        return q, v, a_tilde + c_qdd * qdd, qdd, it


def _case(n: int):
    """(plate, scene, gravity scene, q0, v0): the clamped n x n plate, flat, with a smooth transverse
    velocity field v_z = V s^2 g(s, t) (s = x / L, t = y / L; zero at the clamp; slope rates
    consistent), peak V = INITIAL_SPEED: a bending vibration."""
    import numpy as np

    from benchmarks.bench_plate import PLATE_WIDTH, build_case
    from physics import Gravity, Scene

    plate, scene, _ = build_case(n, n)
    gravity_scene = Scene([plate], [Gravity([plate])], supports=scene.supports)
    mesh = plate.mesh
    rng = np.random.default_rng(0)
    s = mesh.nodes[:, 0] / PLATE_WIDTH
    t = mesh.nodes[:, 1] / PLATE_WIDTH
    w, wx, wy = np.zeros(mesh.n_nodes), np.zeros(mesh.n_nodes), np.zeros(mesh.n_nodes)
    for _ in range(3):
        kx, ky = rng.integers(1, 3, size=2) * np.pi
        amp, phase = rng.standard_normal(), rng.uniform(0.0, 2.0 * np.pi)
        g = amp * np.sin(kx * s + ky * t + phase)
        c = amp * np.cos(kx * s + ky * t + phase)
        w += s**2 * g
        wx += (2.0 * s * g + s**2 * kx * c) / PLATE_WIDTH
        wy += s**2 * ky * c / PLATE_WIDTH
    k = INITIAL_SPEED / np.abs(w).max()
    v = np.zeros((mesh.n_nodes, 3, 3))
    v[:, 0, 2], v[:, 1, 2], v[:, 2, 2] = k * w, k * wx, k * wy
    v = v.ravel()
    v[scene.prescribed] = 0.0
    return plate, scene, gravity_scene, scene.reference.copy(), v


def measure(quick: bool) -> list[str]:
    import numpy as np

    from physics.errors import PhysicsError
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    lines = [f"fufgym scene-overhead benchmark ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", machine_line(), ""]
    rows = []
    for n in QUICK_MESHES if quick else MESHES:
        plate, scene, gscene, q0, v0 = _case(n)
        steps = STEPS[n]
        rounds = QUICK_ROUNDS if quick else ROUNDS[n]
        for newton in ("full", "modified"):
            settings = IntegratorSettings(rho_inf=RHO_INF, h_max=H, h_min=H, newton=newton)

            def run_scene(sc=scene):
                integ = GeneralizedAlpha(sc, settings)
                st = integ.initial_state(q=q0, v=v0, h=H)
                t0 = time.perf_counter()
                for _ in range(steps):
                    st = integ.step(st, H)
                return time.perf_counter() - t0, integ.stats.iterations, st.q

            def run_minimal():
                loop = MinimalPlateLoop(plate, scene.prescribed, q0, settings)
                st = GeneralizedAlpha(scene, settings).initial_state(q=q0, v=v0, h=H)  # same start (not timed)
                q, v, a, qdd = st.q.copy(), st.v.copy(), st.a.copy(), st.qdd.copy()
                iterations = 0
                t0 = time.perf_counter()
                for _ in range(steps):
                    q, v, a, qdd, it = loop.step(q, v, a, qdd, H)
                    iterations += it
                return time.perf_counter() - t0, iterations, q

            try:
                run_minimal(), run_scene(), run_scene(gscene)  # warm-up (numba cache, memory)
                best = interleaved_min({"minimal": run_minimal, "scene": run_scene, "gravity": lambda: run_scene(gscene)}, rounds)
            except (PhysicsError, RuntimeError) as exc:
                rows.append([f"{n}x{n}", scene.n_unknowns, plate.n_elements, newton, steps, f"failed: {type(exc).__name__}: {str(exc)[:60]}"] + [""] * 8)
                continue
            t_min, it_min, q_min = best["minimal"]
            t_sc, it_sc, q_sc = best["scene"]
            t_g, it_g, _ = best["gravity"]
            same = "bitwise" if np.array_equal(q_min, q_sc) else f"{np.abs(q_min - q_sc).max():.1e}"
            ms = lambda t: f"{1e3 * t / steps:.3f}"
            rows.append([
                f"{n}x{n}", scene.n_unknowns, plate.n_elements, newton, steps,
                f"{it_sc / steps:.2f}", f"{it_g / steps:.2f}",
                ms(t_min), ms(t_sc), ms(t_g),
                f"{t_sc / t_min:.3f}", f"{t_g / t_min:.3f}",
                f"{1e6 * (t_sc - t_min) / steps:+.1f}",
                same,
            ])
    head = ["mesh", "unknowns", "elements", "newton", "steps", "it/step", "it/step grav", "minimal ms/step", "scene ms/step",
            "gravity ms/step", "scene/minimal", "gravity/minimal", "scene-minimal us/step", "scene q vs minimal"]
    lines += table(head, rows, "lrrlrrrrrrrrrl")
    lines += [
        "",
        f"one generalised-alpha step, h = {H:g} s, rho_inf = {RHO_INF:g}; clamped plate, flat, smooth transverse initial velocity (peak {INITIAL_SPEED:g} m/s);",
        "minimal = hand-written loop (Plate.elastic_forces + scatter + Factorization + solve, no Scene/GeneralizedAlpha);",
        "scene = Scene([plate], effects=[], supports=[Clamp]); gravity = the same with effects=[Gravity]; it/step: Newton",
        "corrections per step (equal for minimal and scene). Times: fastest of "
        + ("3" if quick else ", ".join(f"{r} ({n}x{n})" for n, r in ROUNDS.items())) + " interleaved rounds per variant.",
    ]
    return lines


def run(quick: bool = False, markdown: str | None = None) -> int:
    code = reexec_single_core(__file__, (["--quick"] if quick else []) + (["--markdown", markdown] if markdown else []))
    if code is not None:
        return code
    return publish(measure(quick), markdown)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="two meshes, fewer steps and rounds")
    p.add_argument("--markdown", metavar="FILE", help="also write the table to FILE")
    a = p.parse_args(argv)
    return run(quick=a.quick, markdown=a.markdown)


if __name__ == "__main__":
    sys.exit(main())
