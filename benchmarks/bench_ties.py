"""Ties benchmark: ties eliminated (tied coordinates prescribed) against ties carried as constraints.

Prints one table (no timed assertions). Run it as

    fufgym bench ties [--quick] [--markdown FILE]
    PYTHONPATH=. python benchmarks/bench_ties.py [--quick] [--markdown FILE]

The same problem two ways: a rubber plate (0.2 m x 0.1 m, neo-Hookean 0.5 MPa, 2 mm, 1200 kg/m^3,
gauss6) whose left edge is clamped by a Tie to a full reference node, hanging under gravity (on the
plate only) from flat and at rest, for 0.1 s at h = 1 ms, rho_inf = 0.8:

  eliminated   the node is driven, holding its pose (pose(t) = reference, zero rates): the tied
               plate coordinates become prescribed coordinates (q_k = T e_R) and leave the unknowns;
  constraints  the node is free (its 6 rigidity constraints) and very heavy (MASS kg, inertia MASS
               kg m^2 about each axis): every tied node's 9 coordinates are tied by linear
               constraints with Lagrange multipliers (Arnold-Bruls scaling), all plate
               coordinates stay unknowns.

The heavy node stands in for the held one: it moves by ~ reaction / MASS, so the two answers
differ by that much (printed: the node's drift and the largest difference of the plate's
coordinates over the run). Both run interleaved over several rounds; each keeps its fastest.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._common import interleaved_min, machine_line, publish, reexec_single_core, table

H = 1e-3
T_END = 0.1
RHO_INF = 0.8
MASS = 1e6  # [kg] of the free node in the constrained variant (and its inertia [kg m^2] per axis)
MESHES = ((4, 2), (8, 4), (16, 8))
QUICK_MESHES = ((4, 2), (8, 4))
ROUNDS, QUICK_ROUNDS = 5, 2


def _scenes(nx: int, ny: int):
    """(eliminated scene, constrained scene, plate, node of each)."""
    import numpy as np

    import physics as ph
    from physics.bodies.reference_node import ReferenceNode
    from physics.ties import Tie

    mesh = ph.rectangle_mesh(0.2, 0.1, nx, ny, pattern="right")
    out = []
    for variant in ("eliminated", "constraints"):
        plate = ph.Plate(mesh, ph.NeoHookean(5e5), 0.002, 1200.0, "gauss6")
        if variant == "eliminated":
            e_ref = np.concatenate([np.zeros(3), np.eye(3).ravel()])  # at the origin, axes = world axes
            node = ReferenceNode("full", pose=lambda t, extras, e=e_ref: (e, np.zeros_like(e), np.zeros_like(e)), name="holder")
        else:
            node = ReferenceNode("full", mass=MASS, inertia=np.diag([MASS] * 3), name="holder")
        tie = Tie(plate, mesh.node_set("left"), node, "clamped")
        scene = ph.Scene([plate, node], [ph.Gravity([plate])], ties=[tie])
        out.append((scene, plate, node))
    return out


def measure(quick: bool) -> list[str]:
    import numpy as np

    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    lines = [f"fufgym ties benchmark ({'quick' if quick else 'full'}), {time.strftime('%Y-%m-%d %H:%M')}", machine_line(), ""]
    rounds = QUICK_ROUNDS if quick else ROUNDS
    rows = []
    for nx, ny in QUICK_MESHES if quick else MESHES:
        (se, pe, ne), (sc, pc, nc) = _scenes(nx, ny)
        for newton in ("full", "modified"):
            settings = IntegratorSettings(rho_inf=RHO_INF, h_max=H, h_min=H / 64, newton=newton)

            def run(scene, plate, node, record=False):
                integ = GeneralizedAlpha(scene, settings)
                st = integ.initial_state(h=H)
                traj = []
                cb = (lambda s: traj.append(s.q[scene.body_slice(plate)].copy())) if record else None
                t0 = time.perf_counter()
                st = integ.advance(st, T_END, on_step=cb)
                wall = time.perf_counter() - t0
                return wall, integ.stats, st, traj

            # Answers (recorded runs, not timed) and warm-up.
            _, _, st_e, traj_e = run(se, pe, ne, record=True)
            _, _, st_c, traj_c = run(sc, pc, nc, record=True)
            n = min(len(traj_e), len(traj_c))
            diff = max(float(np.abs(a - b).max()) for a, b in zip(traj_e[:n], traj_c[:n]))
            drift = float(np.abs(st_c.q[sc.body_slice(nc)] - nc.reference_coordinates()).max())
            plate_q = st_e.q[se.body_slice(pe)]
            sag = float(np.abs(plate_q[2::9]).max())
            best = interleaved_min({"eliminated": lambda: run(se, pe, ne), "constraints": lambda: run(sc, pc, nc)}, rounds)
            cells = [f"{nx}x{ny}", newton]
            for key, scene in (("eliminated", se), ("constraints", sc)):
                wall, stats, _, _ = best[key]
                cells += [f"{scene.n_unknowns}+{scene.n_multipliers}", f"{1e3 * wall / stats.steps:.3f}", f"{stats.iterations / stats.steps:.2f}",
                          f"{stats.factorizations / stats.steps:.2f}"]
            cells += [f"{best['constraints'][0] / best['eliminated'][0]:.2f}", f"{diff:.1e}", f"{drift:.1e}", f"{1e3 * sag:.2f}"]
            rows.append(cells)
    head = ["mesh", "newton", "elim unknowns+mult", "elim ms/step", "elim it/step", "elim fact/step",
            "constr unknowns+mult", "constr ms/step", "constr it/step", "constr fact/step", "constr/elim time",
            "max|dq_plate| [m or -]", "node drift", "max sag [mm]"]
    lines += table(head, rows, "llrrrrrrrrrrrr")
    lines += [
        "",
        f"plate 0.2 x 0.1 m, nx x ny cells, left edge clamped by a Tie to a full reference node; gravity on the plate; {T_END:g} s at h = {H:g} s, rho_inf = {RHO_INF:g}.",
        "elim = node driven (held): tied plate coordinates prescribed; constr = node free with mass "
        f"{MASS:g} kg (inertia {MASS:g} kg m^2 per axis): ties and rigidity as multiplier constraints.",
        "unknowns+mult = unknown coordinates + Lagrange multipliers; it/step = Newton corrections per step; fact/step = factorisations per step.",
        "max|dq_plate| = largest difference of any plate coordinate (positions m, slopes -) between the two runs over every step;",
        f"node drift = largest change of the free node's coordinates (it moves by ~ reaction / mass). Times: fastest of {rounds} interleaved rounds.",
    ]
    return lines


def run(quick: bool = False, markdown: str | None = None) -> int:
    code = reexec_single_core(__file__, (["--quick"] if quick else []) + (["--markdown", markdown] if markdown else []))
    if code is not None:
        return code
    return publish(measure(quick), markdown)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="two meshes, fewer rounds")
    p.add_argument("--markdown", metavar="FILE", help="also write the table to FILE")
    a = p.parse_args(argv)
    return run(quick=a.quick, markdown=a.markdown)


if __name__ == "__main__":
    sys.exit(main())
