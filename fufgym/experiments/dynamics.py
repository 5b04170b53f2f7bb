"""Experiments of the fin's formation and of plate dynamics (no contact)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fufgym.experiments.common import experiment, pyplot as _pyplot, write_csv as _write_csv


@experiment("static-deformation", "outer-edge shape Z(X) and Y(X) of the formed fin at amplitudes 0, 10, 20, 30, 40 deg")
def static_deformation(out: Path, quick: bool = False) -> list[Path]:
    from tqdm import tqdm

    from fufgym.experiments.contact import fin_spec_of, load_config, quick_config
    from physics.fin import Fin

    config = load_config("crawl")  # the rig and the mesh of the crawl experiment
    config = quick_config(config) if quick else config  # (quick: its coarse mesh)
    fin = Fin(fin_spec_of(config))
    amplitudes = (0.0, 10.0, 20.0, 30.0, 40.0)
    rows, edges = [], {}
    for A in tqdm(amplitudes, desc="formation", unit="pose"):
        q = fin.form(A)
        edge = fin.outer_edge(q)
        edges[A] = edge
        rows += [(A, *p) for p in edge]
    csv_path = _write_csv(out / "static_deformation.csv", ["amplitude_deg", "x_m", "y_m", "z_m"], rows)
    plt = _pyplot()
    fig, (ax_z, ax_y) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for A, e in edges.items():
        ax_z.plot(e[:, 0], e[:, 2], marker=".", label=f"A = {A:.0f} deg")
        ax_y.plot(e[:, 0], e[:, 1], marker=".")
    ax_z.axhline(fin.spec.base_height, color="0.6", lw=0.8, ls="--")
    for x in fin.ray_x:
        ax_z.axvline(x, color="0.85", lw=0.8)
    ax_z.set_ylabel("outer edge Z [m]")
    ax_y.set_ylabel("outer edge Y [m]")
    ax_y.set_xlabel("X along the base [m]")
    ax_z.legend(fontsize=8)
    ax_z.set_title(f"Formed fin, outer edge at gait phase 0 (scene {config.scene.name})", fontsize=10)
    fig.tight_layout()
    png = out / "static_deformation.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [csv_path, png]


@experiment("plate-pendulum", "Dufva-Shabana thin-plate pendulum, 0.3 s: deformed-plate snapshots and energies")
def plate_pendulum(out: Path) -> list[Path]:
    import physics as ph
    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    mesh = ph.rectangle_mesh(0.3, 0.3, 6, 6)
    plate = ph.Plate(mesh, ph.SaintVenantKirchhoff(1e5, 0.3), 0.01, 7810.0)
    gravity = ph.Gravity(plate)
    scene = ph.Scene([plate], [gravity], [ph.Pin(plate, mesh.node_set("corner_lower_left"))])
    integ = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=1.0, h_max=5e-4, h_min=1e-6))
    state = integ.initial_state(h=5e-4)
    snaps, energy = [], []
    times = (0.0, 0.1, 0.2, 0.3)

    def total(st):
        ctx = ph.EvaluationContext(scene, st.q, st.v, st.t)
        ev = scene.evaluate(ctx, False)
        return scene.kinetic_energy(st.v), ev.strain_energy, gravity.potential_energy(ctx)

    energy.append((0.0, *total(state)))
    snaps.append((0.0, plate.positions(state.q)))
    for t in times[1:]:
        state = integ.advance(state, t, on_step=lambda st: energy.append((st.t, *total(st))))
        snaps.append((t, plate.positions(state.q)))
    rows = [(t, n, *p) for t, pos in snaps for n, p in enumerate(pos)]
    paths = [
        _write_csv(out / "plate_pendulum_snapshots.csv", ["t_s", "node", "x_m", "y_m", "z_m"], rows),
        _write_csv(out / "plate_pendulum_energy.csv", ["t_s", "kinetic_J", "strain_J", "gravity_J"], energy),
    ]
    plt = _pyplot()
    fig = plt.figure(figsize=(11, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    tri = mesh.triangles
    for t, pos in snaps:
        ax.plot_trisurf(pos[:, 0], pos[:, 1], pos[:, 2], triangles=tri, alpha=0.6, label=f"t = {t:.1f} s")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z [m]")
    ax.set_title("snapshots t = 0, 0.1, 0.2, 0.3 s")
    e = np.array(energy)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(e[:, 0], e[:, 1], label="kinetic")
    ax2.plot(e[:, 0], e[:, 2], label="strain")
    ax2.plot(e[:, 0], e[:, 3], label="gravity")
    ax2.plot(e[:, 0], e[:, 1:].sum(axis=1), "k--", label="total")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("energy [J]")
    ax2.legend()
    fig.tight_layout()
    png = out / "plate_pendulum.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return paths + [png]
