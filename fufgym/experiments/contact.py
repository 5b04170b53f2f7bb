"""The paper's ground experiments: static contact, crawling, friction sweep.

Each experiment reads its config from configs/experiments/<name>.yaml (a CrawlConfig; the file
holds overrides of its defaults): `scene` names the rig (a scene of
fufgym.envs.config.SCENE_PRESETS, by default the calibrated `paper-rig`, or a mapping of scene
values over it), `fin` holds the gait and the mesh (the FinSpec fields that are not the rig's),
`contact` the ground's penalties (and, optionally, a friction coefficient other than the scene's)
and `dynamics` the integrator settings. It is loaded like every config (fufgym.configuration):
unknown keys and invalid values raise ConfigError naming the key and the allowed keys or values.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Mapping, Optional

import numpy as np
from pydantic import Field

from fufgym.configuration import ConfigError, Integer, ListOf, Number, fields_of, load, number, read_config, section
from fufgym.envs.config import FIN_NAMES, FIN_SCENE_FIELDS, BayDivisions, NewtonMode, Quadrature, SceneConfig
from fufgym.experiments.common import experiment, pyplot, write_csv

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs" / "experiments"


@section("contact")
class ContactSettings:
    """Ground contact of the fin: penalties and damping per unit area, and the friction
    coefficients (null: the scene's friction, mu_k = kinetic_friction_ratio mu_s)."""

    normal_stiffness: Number = Field(1e7, gt=0, description="Normal penalty per unit area [N/m^3].")
    tangential_stiffness: Number = Field(1e7, gt=0, description="Tangential (stick) penalty per unit area [N/m^3].")
    mu_s: Optional[Number] = Field(None, ge=0, description="Static friction coefficient; null means the scene's friction.")
    mu_k: Optional[Number] = Field(None, ge=0, description="Kinetic friction coefficient; null means kinetic_friction_ratio times mu_s.")
    normal_damping: Number = Field(0.0, ge=0, description="Normal contact damping per unit area [N s/m^3].")
    tangential_damping: Number = Field(0.0, ge=0, description="Tangential contact damping per unit area [N s/m^3].")


@section("dynamics")
class DynamicsSettings:
    """Integrator settings of a crawl run (the rubber's material damping is the scene's
    damping_time)."""

    rho_inf: Number = Field(0.8, ge=0, le=1, description="Spectral radius at infinity of generalised-alpha (numerical damping).")
    step: Number = Field(5e-3, gt=0, description="Largest time step of the adaptive stepper [s].")
    min_step: Number = Field(1e-6, gt=0, description="Smallest time step before the step raises a ConvergenceError [s].")
    rtol: Number = Field(1e-6, ge=0, description="Newton tolerance relative to the force terms.")
    atol: Number = Field(1e-8, ge=0, description="Newton absolute tolerance [N].")
    newton: NewtonMode = Field("modified", description="Newton mode of the integrator: 'full', 'modified' or 'per-step'.")


@section("fin")
class FinSettings:
    """The crawl's gait and mesh: the FinSpec fields (same names) that are not the rig's. The
    defaults are the paper's crawl (its Fig. 9) on the 5 x 4 mesh."""

    amplitude: Number = Field(30.0, ge=0, le=90, description="Amplitude of the ray angles [deg].")
    frequency: Number = Field(0.125, gt=0, description="Gait frequency [Hz].")
    phase_lag: Number = Field(90.0, description="Phase lag between neighbouring rays [deg]; positive is a wave towards +X.")
    offset: Number = Field(0.0, ge=-90, le=90, description="Offset of the ray angles [deg].")
    ramp_periods: Number = Field(1.0, ge=0, description="The amplitude ramps in over this many gait periods from the start.")
    n_radial: Integer = Field(5, ge=1, description="Plate elements across the fin width.")
    n_per_bay: BayDivisions = Field(4, description="Plate elements along the base between two rays.")
    quadrature: Quadrature = Field("gauss6", description="Force quadrature rule of the plate elements.")


@section("")
class CrawlConfig:
    """One ground experiment: the rig (scene), the fin's gait and mesh, its contact, its dynamics
    and the run's length."""

    scene: SceneConfig = Field(default_factory=SceneConfig, description="The rig: a scene name (paper-rig, light-touch) or a mapping of scene values.")
    fin: FinSettings = Field(default_factory=FinSettings, description="The gait and the mesh.")
    contact: ContactSettings = Field(default_factory=ContactSettings, description="The ground contact.")
    dynamics: DynamicsSettings = Field(default_factory=DynamicsSettings, description="The integrator settings.")
    periods: Number = Field(3.0, gt=0, description="Simulated gait periods; the first one is the amplitude ramp.")
    base_heights: ListOf(number(gt=0), non_empty=False) = Field((), description="Base heights the static-contact experiment presses the fin at [m].")
    frictions: ListOf(number(ge=0), non_empty=False) = Field((), description="Friction coefficients of the friction sweep (mu_s = mu_k).")


# The reduced runs of `run_experiment(..., quick=True)` and of the behaviour tests: the coarse mesh
# (5 x 8 cells, the chuck on a node) and one steady period after the ramp.
QUICK_FIN = {"n_radial": 5, "n_per_bay": 2}
QUICK_PERIODS = 2.0


# `fufgym experiment NAME --quick` only shows the files: a quarter period after the ramp.
SMOKE_PERIODS = 1.25


def quick_config(config: CrawlConfig, periods: float = QUICK_PERIODS) -> CrawlConfig:
    """config on the coarse mesh with `periods` gait periods (default: one after the ramp), two
    base heights, two mus."""
    return dataclasses.replace(
        config,
        fin=dataclasses.replace(config.fin, **QUICK_FIN),
        periods=min(config.periods, periods),
        base_heights=config.base_heights[1::3] if config.base_heights else (),
        frictions=(config.frictions[0], config.frictions[-1]) if config.frictions else (),
    )


def load_config(name_or_path, overrides: Mapping | None = None) -> CrawlConfig:
    """A CrawlConfig from configs/experiments/<name>.yaml or from a path, with `overrides` (a
    nested mapping in the file's format) over it; errors name the file and the key."""
    path = Path(name_or_path)
    if not path.suffix:
        path = CONFIG_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"no experiment config {path}")
    data = read_config(CrawlConfig, path)
    fin = data.get("fin")
    if isinstance(fin, Mapping):
        by_fin_name = {FIN_NAMES.get(n, n): n for n in FIN_SCENE_FIELDS}
        owned = [k for k in fin if k in by_fin_name and k not in fields_of(FinSettings)]
        if owned:
            raise ConfigError(f"{path}: fin.{owned[0]} belongs to the rig: set it in the scene section (scene: {{preset: NAME, {by_fin_name[owned[0]]}: ...}})")
    config = load(CrawlConfig, data, source=path)
    return load(CrawlConfig, overrides, config) if overrides else config


def scene_of(config: CrawlConfig) -> SceneConfig:
    """The config's SceneConfig."""
    return config.scene


def friction_of(config: CrawlConfig) -> tuple[float, float]:
    """(mu_s, mu_k) of a config: the contact section's, else the scene's."""
    scene = config.scene
    mu_s = config.contact.mu_s if config.contact.mu_s is not None else scene.friction
    mu_k = config.contact.mu_k if config.contact.mu_k is not None else mu_s * scene.kinetic_friction_ratio
    return float(mu_s), float(mu_k)


def fin_spec_of(config: CrawlConfig, **fin_overrides):
    """The FinSpec of a config (fufgym.envs.simulation.rig_fin_spec of its scene, gait and mesh),
    then fin_overrides (FinSpec fields)."""
    from fufgym.envs.simulation import rig_fin_spec

    spec = rig_fin_spec(config.scene, **dataclasses.asdict(config.fin))
    return dataclasses.replace(spec, **fin_overrides) if fin_overrides else spec


def with_friction(config: CrawlConfig, mu: float) -> CrawlConfig:
    """config with mu_s = mu_k = mu."""
    return dataclasses.replace(config, contact=dataclasses.replace(config.contact, mu_s=float(mu), mu_k=float(mu)))


def crawling_fin(config: CrawlConfig, **fin_overrides):
    """(fin, contact effect) of the fin on the ground plane z = 0, with Kelvin-Voigt damping."""
    from fufgym.envs.simulation import build_fin

    c = config.contact
    mu_s, mu_k = friction_of(config)
    return build_fin(
        fin_spec_of(config, **fin_overrides), normal_stiffness=c.normal_stiffness, tangential_stiffness=c.tangential_stiffness,
        mu_s=mu_s, mu_k=mu_k, damping_time=config.scene.damping_time, normal_damping=c.normal_damping, tangential_damping=c.tangential_damping,
    )


def simulate_crawl(config: CrawlConfig, progress: bool = True, **fin_overrides) -> dict:
    """Run the tethered fin crawling for config.periods gait periods from the formed fin.

    Returns a dict of (n_steps,) / (n_steps, k) histories: t [s], marker_M (3,) [m], in_contact_M,
    friction (3,) [N], normal [N], n_contact, contact_area [m^2], power [W], plus "fin", "wall" [s].
    """
    import time

    from tqdm import tqdm

    from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings

    fin, contact = crawling_fin(config, **fin_overrides)
    d = config.dynamics
    q0 = fin.form(0.0)  # the amplitude ramp starts from the rays at rest, theta = 0
    settings = IntegratorSettings(rho_inf=d.rho_inf, h_max=d.step, h_min=d.min_step, rtol=d.rtol, atol=d.atol, newton=d.newton)
    integ = GeneralizedAlpha(fin.scene, settings)
    state = integ.initial_state(q=q0, extras=fin.initial_extras(), h=d.step)
    t_end = config.periods / fin.spec.frequency
    rows = []
    bar = tqdm(total=t_end, desc="crawl", unit="sim s", disable=not progress, mininterval=1.0, bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
    marker = fin.markers["M"]
    plate_slice = fin.scene.body_slice(fin.plate)
    key = contact.history_key

    def record(s):
        h = s.extras[key]
        qp = s.q[plate_slice]
        rows.append((s.t, *qp[9 * marker : 9 * marker + 3], float(h.state[marker] != 0), *h.friction_force.sum(axis=0), float(h.normal_force[:, 2].sum()), float(np.count_nonzero(h.state)), float(contact._areas[h.state != 0].sum())))
        bar.update(s.t - bar.n)

    start = time.perf_counter()
    state = integ.advance(state, t_end, on_step=record)
    wall = time.perf_counter() - start
    bar.close()
    r = np.array(rows)
    return {
        "t": r[:, 0], "marker_M": r[:, 1:4], "in_contact_M": r[:, 4].astype(bool), "friction": r[:, 5:8], "normal": r[:, 8],
        "n_contact": r[:, 9], "contact_area": r[:, 10], "fin": fin, "wall": wall, "steps": integ.stats.steps, "rejected": integ.stats.rejected,
    }


def last_cycle_mean(t: np.ndarray, x: np.ndarray, period: float) -> np.ndarray:
    """Time average of x (n,) or (n, k) over the last full period (trapezoidal, variable steps)."""
    m = t >= t[-1] - period - 1e-12
    return np.trapezoid(x[m], t[m], axis=0) / (t[m][-1] - t[m][0])


def dominant_frequency(t: np.ndarray, x: np.ndarray, t_start: float) -> float:
    """Frequency of the largest spectral peak of x after t_start (resampled uniformly) [Hz]."""
    m = t >= t_start
    tu = np.linspace(t[m][0], t[m][-1], 4096)
    xu = np.interp(tu, t[m], x[m])
    spec = np.abs(np.fft.rfft((xu - xu.mean()) * np.hanning(tu.size)))
    freqs = np.fft.rfftfreq(tu.size, tu[1] - tu[0])
    return float(freqs[1 + np.argmax(spec[1:])])


# Reported beside our result, never compared as a pass/fail: our parameters are assumed.
PAPER_THRUST_MODEL = 1.8856  # N, mean longitudinal friction force, the paper's model
PAPER_THRUST_EXPERIMENT = 1.8185  # N, the paper's experiment


def crawl_summary(run: dict) -> dict:
    """Mean forces over the last full cycle, the wave direction, and M's dominant X frequency."""
    fin = run["fin"]
    f = fin.spec.frequency
    period = 1.0 / f
    mean_friction = last_cycle_mean(run["t"], run["friction"], period)
    # The wave travels towards the lagging rays: +X when ray i lags ray i-1 (phase_lag > 0).
    wave_direction = 1.0 if fin.spec.phase_lag > 0 else -1.0
    ramp_end = fin.spec.ramp_periods * period
    return {
        "mean_thrust_N": float(mean_friction[0]),
        "mean_lateral_N": float(mean_friction[1]),
        "mean_normal_N": float(last_cycle_mean(run["t"], run["normal"], period)),
        "mean_contact_area_m2": float(last_cycle_mean(run["t"], run["contact_area"], period)),
        "wave_direction_x": wave_direction,
        "thrust_along_wave": bool(mean_friction[0] * wave_direction > 0),
        "M_x_dominant_frequency_Hz": dominant_frequency(run["t"], run["marker_M"][:, 0], ramp_end),
        "ray_frequency_Hz": f,
        "M_contact_fraction": float(last_cycle_mean(run["t"], run["in_contact_M"].astype(float), period)),  # a time share, not a share of the (adaptive) steps
        "wall_s": run["wall"],
        "real_time_factor": float(run["t"][-1] / run["wall"]),
        "steps": run["steps"],
        "rejected_steps": run["rejected"],
    }


def _write_summary(out: Path, name: str, summary: dict) -> Path:
    import json

    path = out / f"{name}_summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path


@experiment("crawl", "tethered fin crawling on the ground: marker M histories and XZ path, friction forces, mean thrust vs the paper")
def crawl(out: Path, quick: bool = False) -> list[Path]:
    config = load_config("crawl")
    config = quick_config(config, SMOKE_PERIODS) if quick else config
    run = simulate_crawl(config)
    summary = crawl_summary(run)
    summary.update({"paper_model_thrust_N": PAPER_THRUST_MODEL, "paper_experiment_thrust_N": PAPER_THRUST_EXPERIMENT})
    t, M, F = run["t"], run["marker_M"], run["friction"]
    csv_path = write_csv(
        out / "crawl.csv",
        ["t_s", "M_x_m", "M_y_m", "M_z_m", "M_in_contact", "friction_x_N", "friction_y_N", "friction_z_N", "normal_N", "n_contact", "contact_area_m2"],
        np.column_stack([t, M, run["in_contact_M"], F, run["normal"], run["n_contact"], run["contact_area"]]),
    )
    paths = [csv_path, _write_summary(out, "crawl", summary)]
    plt = pyplot()
    period = 1.0 / run["fin"].spec.frequency
    last = t >= t[-1] - period
    fig, axes = plt.subplots(2, 2, figsize=(12, 7))
    ax = axes[0, 0]
    ax.plot(t, M[:, 0], label="X")
    ax.plot(t, M[:, 2], label="Z")
    _shade(ax, t, run["in_contact_M"])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("marker M [m]")
    ax.legend(fontsize=8)
    ax.set_title("marker M (shaded: M in contact)", fontsize=10)
    ax = axes[0, 1]
    ax.plot(M[last, 0], M[last, 2], lw=1.0, color="0.4")
    ax.scatter(M[last, 0][run["in_contact_M"][last]], M[last, 2][run["in_contact_M"][last]], s=4, color="C3", label="in contact")
    ax.set_xlabel("M X [m]")
    ax.set_ylabel("M Z [m]")
    ax.set_title("XZ path of M over the last cycle", fontsize=10)
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    ax.plot(t, F[:, 0], label="longitudinal (X)")
    ax.plot(t, F[:, 1], label="lateral (Y)")
    ax.axhline(summary["mean_thrust_N"], color="C0", ls="--", lw=0.8, label=f"mean X, last cycle: {summary['mean_thrust_N']:.3f} N")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("friction on the fin [N]")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(t, run["n_contact"], color="C2")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("points in contact")
    fig.suptitle(f"crawl (assumed parameters): mean thrust {summary['mean_thrust_N']:.3f} N; paper 1.8856 N (model), 1.8185 N (experiment)", fontsize=10)
    fig.tight_layout()
    png = out / "crawl.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    paths.append(png)
    _print_summary("crawl", summary)
    return paths


def _shade(ax, t, flags):
    """Shade the intervals where flags is true."""
    edges = np.flatnonzero(np.diff(np.r_[0, flags.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, t.size) - 1], color="C3", alpha=0.15, lw=0)


def _print_summary(name: str, summary: dict) -> None:
    print(f"{name}:")
    for k, v in summary.items():
        print(f"  {k}: {v:.6g}" if isinstance(v, float) else f"  {k}: {v}")


def friction_sweep_runs(config: CrawlConfig, progress: bool = True) -> list[dict]:
    """crawl_summary of a crawl run per friction coefficient in config.frictions (mu_s = mu_k)."""
    out = []
    for mu in config.frictions:
        cfg = with_friction(config, mu)
        summary = crawl_summary(simulate_crawl(cfg, progress=progress))
        out.append({"mu": mu, **summary})
    return out


@experiment("friction-sweep", "mean thrust and contact area of the crawling fin for mu from 0.2 to 1.0")
def friction_sweep(out: Path, quick: bool = False) -> list[Path]:
    config = load_config("friction-sweep")
    config = quick_config(config, SMOKE_PERIODS) if quick else config
    rows = friction_sweep_runs(config)
    keys = ["mu", "mean_thrust_N", "mean_lateral_N", "mean_normal_N", "mean_contact_area_m2", "M_contact_fraction", "real_time_factor"]
    csv_path = write_csv(out / "friction_sweep.csv", keys, [[r[k] for k in keys] for r in rows])
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    mu = [r["mu"] for r in rows]
    a1.plot(mu, [r["mean_thrust_N"] for r in rows], marker="o")
    a1.set_xlabel("friction coefficient mu")
    a1.set_ylabel("mean thrust, last cycle [N]")
    a2.plot(mu, [1e4 * r["mean_contact_area_m2"] for r in rows], marker="o", color="C1")
    a2.set_xlabel("friction coefficient mu")
    a2.set_ylabel("mean contact area [cm^2]")
    fig.suptitle("friction sweep (assumed parameters)", fontsize=10)
    fig.tight_layout()
    png = out / "friction_sweep.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    for r in rows:
        print(f"mu = {r['mu']:.2f}: mean thrust {r['mean_thrust_N']:+.4f} N, contact area {1e4 * r['mean_contact_area_m2']:.3f} cm^2")
    return [csv_path, png]


def static_contact_shapes(config: CrawlConfig, progress: bool = True) -> dict:
    """Outer edges of the formed fin in air and pressed on a frictionless ground per base height.

    The press is a static equilibrium from the fin formed in air at the same base height; friction
    is left out because a static press has no loading history for the stick anchors (the
    tangential state would depend on how the fin was lowered, which a static solve cannot know).
    Returns {base_height: {"air": (n, 3), "ground": (n, 3), "contact_x": (k,)}}.
    """
    from tqdm import tqdm

    from physics.solvers.static import NewtonSettings, solve_static

    frictionless = with_friction(config, 0.0)
    amplitude = config.fin.amplitude
    out = {}
    for H in tqdm(config.base_heights, desc="static contact", unit="height", disable=not progress):
        from physics.fin import Fin

        fin, contact = crawling_fin(frictionless, base_height=H)
        # The same fin without the ground (same coordinate layout): the waveform in air.
        q_air = Fin(fin_spec_of(config, base_height=H)).form(amplitude)
        extras = {"ray_angles": fin.wave_angles(amplitude)}
        sol = solve_static(fin.scene, load_steps=1, settings=NewtonSettings(rtol=1e-8, max_iterations=80, line_search="energy"), q_start=q_air, extras=extras)
        q = sol.final.q
        pos = fin.plate.positions(q[fin.scene.body_slice(fin.plate)])
        touching = pos[:, 2] < 0.5 * fin.spec.thickness
        out[H] = {"air": fin.outer_edge(q_air), "ground": fin.outer_edge(q), "contact_x": np.sort(pos[touching, 0])}
    return out


@experiment("static-contact", "formed fin pressed on the ground at several base heights: waveforms, contact extent, change above/below the base line")
def static_contact(out: Path, quick: bool = False) -> list[Path]:
    config = load_config("static-contact")
    config = quick_config(config) if quick else config
    shapes = static_contact_shapes(config)
    rows, summary = [], []
    for H, s in shapes.items():
        for (xa, ya, za), (xg, yg, zg) in zip(s["air"], s["ground"]):
            rows.append((H, xa, ya, za, xg, yg, zg))
        dz = s["ground"][:, 2] - s["air"][:, 2]
        above = s["air"][:, 2] > H
        # No contact at this height: the extent is left empty (not NaN) in the CSV.
        extent = (float(s["contact_x"].min()), float(s["contact_x"].max())) if s["contact_x"].size else ("", "")
        summary.append((H, float(np.max(np.abs(dz[above]))) if above.any() else 0.0, float(np.max(np.abs(dz[~above]))) if (~above).any() else 0.0, s["contact_x"].size, *extent))
    paths = [
        write_csv(out / "static_contact_edges.csv", ["base_height_m", "air_x_m", "air_y_m", "air_z_m", "ground_x_m", "ground_y_m", "ground_z_m"], rows),
        write_csv(out / "static_contact_summary.csv", ["base_height_m", "max_dz_above_base_m", "max_dz_below_base_m", "nodes_in_contact", "contact_x_min_m", "contact_x_max_m"], summary),
    ]
    plt = pyplot()
    fig, (az, ay) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for k, (H, s) in enumerate(shapes.items()):
        color = f"C{k}"
        az.plot(s["air"][:, 0], s["air"][:, 2] - H, color=color, ls=":", lw=1)
        az.plot(s["ground"][:, 0], s["ground"][:, 2] - H, color=color, marker=".", label=f"H = {1000 * H:.0f} mm")
        az.axhline(-H, color=color, lw=0.6, alpha=0.5)
        ay.plot(s["ground"][:, 0], s["ground"][:, 1], color=color, marker=".")
    az.axhline(0.0, color="0.5", lw=0.8, ls="--")
    az.set_ylabel("outer edge Z - base height [m]\n(dotted: in air; thin lines: ground)")
    ay.set_ylabel("outer edge Y [m]")
    ay.set_xlabel("X along the base [m]")
    az.legend(fontsize=8)
    az.set_title("static contact (frictionless press; assumed parameters)", fontsize=10)
    fig.tight_layout()
    png = out / "static_contact.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    for H, above, below, n, x0, x1 in summary:
        where = f" over X {x0:.3f}..{x1:.3f} m" if n else ""
        print(f"H = {1000 * H:.0f} mm: waveform change above the base line {1000 * above:.2f} mm, below {1000 * below:.2f} mm, {n} nodes in contact{where}")
    return paths + [png]
