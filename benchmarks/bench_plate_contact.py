"""Plate-plate contact benchmark: cost of one contact evaluation against the number of points.

Prints a table (no timed assertions). Run on one core as

    NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PYTHONPATH=. python benchmarks/bench_plate_contact.py [--quick]

Scene per size n: a master plate of 2n x n cells (E = 4 n^2 elements, 0.4 x 0.2 m) bent on a
cylinder of radius 0.3 m and held, and a slave plate of n x n cells (P = (n+1)^2 nodes,
0.2 x 0.2 m) bent concentrically 0.2 mm inside the contact distance, so every slave point is in
contact (stick). What is measured, median of several repeats, each at least `min_sample` s:
  - grid [ms]: PlateContact.evaluate, forces only, with the candidate grid (box and grid build,
    search, projection, point law), rebuilt at every evaluation; also per point [us];
  - grid+tangent [ms]: evaluate with the tangent (the same pass plus the 30 x 30 blocks);
  - brute [ms]: the forces, projecting every point on every element (search="brute"), which grows
    as P x E; skipped above --brute-limit pairs;
  - candidates per point: mean number of elements whose padded box holds the point.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

import physics as ph  # noqa: E402
from physics.effects.base import EvaluationContext  # noqa: E402
from physics.effects.plate_contact import PlateContact  # noqa: E402
from physics.effects.plate_contact.search_grid import candidates  # noqa: E402

R = 0.3
H = 0.002


def _cylinder(nodes, radius, centre_height):
    x, y = nodes[:, 0], nodes[:, 1]
    th = x / radius
    r = np.stack([radius * np.sin(th), y, radius * np.cos(th) + centre_height], 1)
    rx = np.stack([np.cos(th), 0 * x, -np.sin(th)], 1)
    ry = np.stack([0 * x, 1 + 0 * x, 0 * x], 1)
    return np.stack([r, rx, ry], 1).reshape(-1)


def build(n: int, search: str):
    mat = ph.SaintVenantKirchhoff(1e7, 0.3)
    master = ph.Plate(ph.rectangle_mesh(0.4, 0.2, 2 * n, n, origin=(-0.2, -0.1)), mat, H, 1000.0, quadrature="gauss3", name="master")
    slave = ph.Plate(ph.rectangle_mesh(0.2, 0.2, n, n, origin=(-0.1, -0.1)), mat, H, 1000.0, quadrature="gauss3", name="slave")
    contact = PlateContact(master, slave, 1e7, mu_s=0.5, mu_k=0.3, search=search)
    scene = ph.Scene([master, slave], [contact], [ph.Clamp(master, np.arange(master.mesh.n_nodes))])
    q = scene.reference.copy()
    mo, so = scene.offset(master), scene.offset(slave)
    q[mo : mo + master.n_coordinates] = _cylinder(master.mesh.nodes, R, -R)
    q[so : so + slave.n_coordinates] = _cylinder(slave.mesh.nodes, R + H - 2e-4, -R)
    extras = scene.with_history(EvaluationContext(scene, q, None, 0.0))
    ctx = EvaluationContext(scene, q, None, 0.0, 1.0, extras)
    return scene, contact, ctx


def timed(fn, repeats: int, min_sample: float) -> float:
    """Median seconds per call over `repeats` samples of >= min_sample seconds each."""
    fn()
    samples = []
    for _ in range(repeats):
        calls, start = 0, time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_sample:
                break
        samples.append(elapsed / calls)
    return statistics.median(samples)


def mean_candidates(contact, ctx) -> float:
    _, mdofs, per, _ = contact._get_layout(ctx.scene)
    _, grid = contact._master_state(ctx, mdofs)
    sdofs = per[0][0].dofs
    out = np.empty(contact.master.n_elements, dtype=np.int64)
    counts = [candidates(ctx.q[sdofs[p]], grid, out) for p in range(sdofs.shape[0])]
    return float(np.mean(counts))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes and shorter samples")
    ap.add_argument("--brute-limit", type=int, default=300_000, help="largest P x E timed by brute force")
    args = ap.parse_args(argv)
    sizes = (2, 4, 8, 16) if args.quick else (2, 4, 8, 16, 32, 64)
    repeats, min_sample = (3, 0.05) if args.quick else (5, 0.2)
    header = f"{'n':>3} {'P':>6} {'E':>6} {'P x E':>9} {'cand/pt':>8} {'grid ms':>9} {'us/pt':>7} {'+tangent ms':>12} {'brute ms':>10} {'brute/grid':>10}"
    print(header)
    print("-" * len(header))
    for n in sizes:
        scene, contact, ctx = build(n, "grid")
        P, E = contact.n_points, contact.master.n_elements
        f = np.zeros(scene.n_coordinates)
        t_grid = timed(lambda: contact.evaluate(ctx, f, False), repeats, min_sample)
        t_tan = timed(lambda: contact.evaluate(ctx, f, True), repeats, min_sample)
        cand = mean_candidates(contact, ctx)
        if P * E <= args.brute_limit:
            scene_b, contact_b, ctx_b = build(n, "brute")
            fb = np.zeros(scene_b.n_coordinates)
            t_brute = timed(lambda: contact_b.evaluate(ctx_b, fb, False), 1 if P * E > 100_000 else repeats, min_sample)
            brute = f"{1e3 * t_brute:10.2f} {t_brute / t_grid:10.1f}"
        else:
            brute = f"{'-':>10} {'-':>10}"
        print(f"{n:3d} {P:6d} {E:6d} {P * E:9d} {cand:8.2f} {1e3 * t_grid:9.3f} {1e6 * t_grid / P:7.2f} {1e3 * t_tan:12.3f} {brute}")


if __name__ == "__main__":
    main()
