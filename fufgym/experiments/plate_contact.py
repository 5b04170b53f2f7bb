"""The two-plate stick-slip experiment (the paper's second numerical example, Fig. 4C-D kind):
an upper plate pressed on a held lower plate and pulled by a slowly ramped force.

The set-up and its run are the validation case's (physics/validation/cases/plate_contact.py,
case `two-plate-friction`): every assumed value is stated there. Writes the upper plate's centre-
of-mass histories (CSV) and a figure of displacement, acceleration and friction force against
time with the rigid-block stick-slip reference overlaid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fufgym.experiments.common import experiment, pyplot as _pyplot, write_csv as _write_csv


@experiment("two-plate-friction", "upper plate on a held lower plate, ramped pull: stick, then slip; displacement, acceleration vs the rigid-block reference")
def two_plate_friction(out: Path) -> list[Path]:
    from physics.validation.cases.plate_contact import analytic, two_plate_run

    r = two_plate_run()
    t = r["t"]
    x_ref, v_ref, a_ref = analytic(t, r["m"], r["N"], r["rate"], r["mu_s"], r["mu_k"])
    ts = r["mu_s"] * r["N"] / r["rate"]
    rows = zip(t, r["F"], r["x"], r["v"], r["a"], r["friction_x"], r["normal"], r["n_slip"].astype(int), r["n_contact"].astype(int), x_ref, v_ref, a_ref)
    csv_path = _write_csv(
        out / "two_plate_friction.csv",
        ["t_s", "F_N", "displacement_m", "velocity_m_s", "acceleration_m_s2", "friction_x_N", "normal_N", "n_slip", "n_contact", "displacement_ref_m", "velocity_ref_m_s", "acceleration_ref_m_s2"],
        rows,
    )
    plt = _pyplot()
    fig, (ax_x, ax_a, ax_f) = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    stick = t <= ts
    ax_x.plot(t, 1e3 * r["x"], color="C0", lw=1.8, label="simulation (centre of mass)")
    ax_x.plot(t, 1e3 * x_ref, "k--", lw=1.0, label="rigid block: stick, then (F - mu_k N)/m")
    ax_x.set_ylabel("displacement [mm]")
    inset = ax_x.inset_axes([0.07, 0.35, 0.38, 0.55])
    inset.plot(t[stick], 1e6 * r["x"][stick], color="C0")
    inset.plot(t[stick], 1e6 * r["F"][stick] / (r["contact"].tangential_stiffness * r["upper"].mesh.total_area), "k--", lw=0.8)
    inset.set_title("stick: x = F / (k_T A) [um]", fontsize=7)
    inset.tick_params(labelsize=6)
    ax_a.plot(t, r["a"], color="C1", lw=1.8, label="simulation")
    ax_a.plot(t, a_ref, "k--", lw=1.0, label="(F - mu_k N)/m after t_s")
    ax_a.set_ylabel("acceleration [m/s^2]")
    ax_f.plot(t, r["F"], color="C2", label="pull F(t)")
    ax_f.plot(t, -r["friction_x"], color="C3", label="friction on the upper plate (-X)")
    ax_f.axhline(r["mu_s"] * r["N"], color="0.5", ls=":", lw=0.9)
    ax_f.axhline(r["mu_k"] * r["N"], color="0.5", ls="--", lw=0.9)
    ax_f.text(t[0], r["mu_s"] * r["N"], " mu_s N", va="bottom", fontsize=8, color="0.4")
    ax_f.text(t[0], r["mu_k"] * r["N"], " mu_k N", va="bottom", fontsize=8, color="0.4")
    ax_f.set_ylabel("force [N]")
    ax_f.set_xlabel("t [s]")
    for ax in (ax_x, ax_a, ax_f):
        ax.axvline(ts, color="0.7", lw=0.8)
        ax.legend(fontsize=8, loc="upper left" if ax is not ax_x else "lower right")
    onset = t[np.flatnonzero(r["n_slip"] == r["n_contact"])[0]]
    ax_x.set_title(
        f"Two plates in frictional contact: mu_s = {r['mu_s']:g}, mu_k = {r['mu_k']:g}, N = {r['N']:.3g} N, m = {r['m']:.3g} kg\n"
        f"onset {onset:.3f} s (analytic {ts:.3f} s)",
        fontsize=9,
    )
    fig.tight_layout()
    png = out / "two_plate_friction.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [csv_path, png]
