"""`fufgym calibrate`: identify the rig's unknown parameters from what the paper reports.

Stages (each reads the trials it needs from the cache, so an interrupted calibration resumes
where it stopped and a finished one re-runs in seconds):

1. sensitivity: the crawl's mean thrust at a start rig and at the low and high end of each
   parameter's plausible range, the others held: how much of the thrust each parameter can move
   across its range (a tornado chart). The two that move it most span the map.
2. map: the thrust over a grid of those two parameters (the others at the start rig), with the
   paper's 1.8856 N drawn as a contour: the family of rigs that match.
3. fit: on the map's smooth interpolant, the point of the contour closest to the assumed values
   (in each parameter's range-normalised coordinate) is the most plausible matching rig; then,
   on the reference mesh, the map's more influential parameter moves (the rest held) until the
   real crawl's thrust matches within ACCEPT: Newton steps on ln(thrust), the slope from the map
   or the sensitivity and then the secant of the last two crawls, and scipy.optimize.brentq once
   the paper's thrust is bracketed, so the result does not rest on the
   interpolant or on the map's coarser mesh. A parameter that reaches the end of its plausible
   range stays there and the next one of the sensitivity ranking moves instead; a range is
   never widened.
4. branch: every buckle pattern of the formed fin at rest on the reference mesh; the rig takes
   the lowest-energy one that every env preset's mesh also holds.
5. verify: the chosen rig's crawl on the reference mesh, M's path shape and the mu trend, each
   against the paper.
6. meshes: the chosen rig's crawl on a ladder of meshes (how the thrust converges, what each
   refinement costs).

Outputs (in --out): trials/ (the cache), sensitivity.csv/.png, map.csv/.png, fit.json,
verify.json, meshes.csv/.png, calibration.json (the rig, fitted and assumed values with their sources) and the
paper-rig scene values to paste into fufgym.envs.config.SCENE_PRESETS and
configs/scenes/paper-rig.yaml.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fufgym.calibration.evaluate import Trial, TrialCache, evaluate_trials
from fufgym.calibration.paper import PAPER_AMPLITUDE_DEG, PAPER_THRUST_EXPERIMENT, PAPER_THRUST_MODEL, THRUST_TOLERANCE
from fufgym.calibration.parameters import PARAMETERS, chuck_clearance

SCENE_PARAMETERS = tuple(PARAMETERS)
# How far the rigid chuck's face stays above the ground at the paper's amplitude [m]: 0, it may
# touch the ground but not press into it (a rig whose rays dig into the floor is not the paper's).
CLEARANCE = 0.0
# The fit stops when a crawl on the reference mesh meets the paper's thrust within this fraction
# (a tenth of the validation's 3 % tolerance).
ACCEPT = 0.003


class _Accepted(Exception):
    """A crawl met the paper's thrust within ACCEPT: the root find stops at u."""

    def __init__(self, u: float):
        super().__init__(u)
        self.u = u


@dataclass(frozen=True)
class CalibrationSettings:
    """What `fufgym calibrate` runs.

    Attributes:
        out: output folder (the trial cache lives in out/trials).
        start: the start rig (parameter -> value); parameters not given take their assumed value.
        mesh: (n_radial, n_per_bay) of the sensitivity and map stages; reference_mesh: of the
            fit's final root find and of the verification.
        periods: gait periods per crawl (the first is the amplitude ramp; means over the last).
        map_points: grid points per map axis.
        axes: the two map parameters (None: the two the sensitivity ranks first).
        frictions: the mu sweep of the verification's trend check.
        mesh_ladder: the meshes of the convergence stage, coarse to fine.
        workers: crawl processes in parallel.
    """

    out: Path = Path("results/calibration")
    start: tuple = (("base_height", 0.032),)
    mesh: tuple = (5, 8)
    reference_mesh: tuple = (10, 16)
    periods: float = 3.0
    map_points: int = 5
    axes: tuple | None = None
    frictions: tuple = (0.2, 0.4, 0.6, 0.8, 1.0)
    mesh_ladder: tuple = ((5, 8), (10, 8), (5, 16), (10, 16), (20, 16))
    workers: int = 2

    @staticmethod
    def quick(out: Path = Path("results/calibration-quick"), workers: int = 2) -> "CalibrationSettings":
        """A reduced calibration (coarse mesh, 3 x 3 map, 2 periods) that shows every stage's
        output in minutes; its numbers are not the calibration's."""
        return CalibrationSettings(out=out, mesh=(5, 2), reference_mesh=(5, 4), periods=2.0, map_points=3, frictions=(0.2, 0.6, 1.0),
                                   mesh_ladder=((5, 2), (5, 4)), workers=workers)

    def start_values(self) -> dict:
        values = {name: p.assumed for name, p in PARAMETERS.items()}
        values.update(dict(self.start))
        return values


@dataclass
class Calibration:
    """The stages' results as they are computed (see the module docstring)."""

    settings: CalibrationSettings
    log: object = print
    cache: TrialCache = field(init=False)
    sensitivity_rows: list = field(default_factory=list)
    map_result: dict = field(default_factory=dict)
    fit_result: dict = field(default_factory=dict)
    branch_result: dict = field(default_factory=dict)
    verify_result: dict = field(default_factory=dict)
    mesh_rows: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self.settings.out.mkdir(parents=True, exist_ok=True)
        self.cache = TrialCache(self.settings.out / "trials")

    # ---- helpers ----------------------------------------------------------------------------
    def trial(self, values: dict, mesh=None, friction=None) -> Trial:
        s = self.settings
        scene = {k: v for k, v in values.items() if k != "friction"}
        mu = values.get("friction") if friction is None else friction
        return Trial.of(scene, mesh=tuple(mesh or s.mesh), periods=s.periods, friction=mu)

    def run(self, trials: list[Trial], what: str) -> list[dict]:
        return evaluate_trials(trials, self.cache, workers=self.settings.workers, log=self.log, what=what)

    def feasible(self, name: str, values: dict) -> tuple[float, float]:
        """The part of a parameter's plausible range in which the rigid chuck stays clear of the
        ground at the paper's amplitude (by CLEARANCE), the other parameters at `values`."""
        p = PARAMETERS[name]
        sin_a = math.sin(math.radians(PAPER_AMPLITUDE_DEG))
        # Rounded inwards to 0.1 mm, so that a bound equal to a start value is that value.
        if name == "base_height":
            return max(p.low, math.ceil(1e4 * (values["chuck_length"] * sin_a + 0.5 * values["thickness"] + CLEARANCE) - 1e-6) / 1e4), p.high
        if name == "chuck_length":
            return p.low, min(p.high, math.floor(1e4 * (values["base_height"] - 0.5 * values["thickness"] - CLEARANCE) / sin_a + 1e-6) / 1e4)
        return p.low, p.high

    @staticmethod
    def thrust(result: dict) -> float:
        return float("nan") if "error" in result else float(result["summary"]["mean_thrust_N"])

    # ---- 1. sensitivity ---------------------------------------------------------------------
    def sensitivity(self) -> list[dict]:
        base = self.settings.start_values()
        trials = [self.trial(base)]
        ends = {name: self.feasible(name, base) for name in SCENE_PARAMETERS}
        for name in SCENE_PARAMETERS:
            lo, hi = ends[name]
            trials += [self.trial({**base, name: lo}), self.trial({**base, name: hi})]
        results = self.run(trials, "sensitivity")
        t0 = self.thrust(results[0])
        rows = []
        for k, name in enumerate(SCENE_PARAMETERS):
            p = PARAMETERS[name]
            lo, hi = self.thrust(results[1 + 2 * k]), self.thrust(results[2 + 2 * k])
            rows.append({
                "parameter": name, "unit": p.unit, "base": base[name] * p.scale, "low": ends[name][0] * p.scale, "high": ends[name][1] * p.scale,
                "thrust_low_N": lo, "thrust_base_N": t0, "thrust_high_N": hi,
                "span_N": abs(hi - lo) if math.isfinite(lo) and math.isfinite(hi) else float("nan"),
            })
        rows.sort(key=lambda r: -(r["span_N"] if math.isfinite(r["span_N"]) else -1))
        self.sensitivity_rows = rows
        _write_rows(self.settings.out / "sensitivity.csv", rows)
        self._plot_sensitivity(rows, t0)
        return rows

    def axes(self) -> tuple[str, str]:
        if self.settings.axes:
            return tuple(self.settings.axes)
        if not self.sensitivity_rows:
            self.sensitivity()
        # friction is the ground's, not the rig's: the paper sweeps it; the map spans the rig.
        ranked = [r["parameter"] for r in self.sensitivity_rows if r["parameter"] != "friction" and math.isfinite(r["span_N"])]
        return ranked[0], ranked[1]

    # ---- 2. map -----------------------------------------------------------------------------
    def thrust_map(self) -> dict:
        s = self.settings
        a, b = self.axes()
        pa, pb = PARAMETERS[a], PARAMETERS[b]
        base = s.start_values()
        (la, ha), (lb, hb) = self.feasible(a, base), self.feasible(b, base)
        ua = np.linspace(pa.to_unit(la), pa.to_unit(ha), s.map_points)
        ub = np.linspace(pb.to_unit(lb), pb.to_unit(hb), s.map_points)
        grid = [(pa.from_unit(x), pb.from_unit(y)) for y in ub for x in ua]
        trials = [self.trial({**base, a: va, b: vb}) for va, vb in grid]
        results = self.run(trials, "map")
        thrust = np.array([self.thrust(r) for r in results]).reshape(len(ub), len(ua))
        figure8 = np.array([("shape" in r and r["shape"]["is_figure_eight"]) for r in results]).reshape(thrust.shape)
        clearance = np.array([r["clearance_m"] for r in results]).reshape(thrust.shape)
        self.map_result = {"axes": (a, b), "values_a": [pa.from_unit(x) for x in ua], "values_b": [pb.from_unit(y) for y in ub],
                           "thrust_N": thrust.tolist(), "figure_eight": figure8.tolist(), "clearance_m": clearance.tolist(), "mesh": list(s.mesh)}
        rows = [{a: va, b: vb, "thrust_N": self.thrust(r), "figure_eight": ("shape" in r and r["shape"]["is_figure_eight"]),
                 "M_contact_fraction": r.get("shape", {}).get("contact_fraction", float("nan")), "chuck_clearance_m": r["clearance_m"]}
                for (va, vb), r in zip(grid, results)]
        _write_rows(s.out / "map.csv", rows)
        return self.map_result

    # ---- 3. fit -----------------------------------------------------------------------------
    def fit(self) -> dict:
        from scipy.interpolate import RectBivariateSpline
        from scipy.optimize import brentq, minimize

        if not self.map_result:
            self.thrust_map()
        s = self.settings
        a, b = self.map_result["axes"]
        pa, pb = PARAMETERS[a], PARAMETERS[b]
        base = s.start_values()
        ua = np.array([pa.to_unit(v) for v in self.map_result["values_a"]])
        ub = np.array([pb.to_unit(v) for v in self.map_result["values_b"]])
        thrust = np.array(self.map_result["thrust_N"])
        if not np.all(np.isfinite(thrust)):
            raise RuntimeError(f"the map has {np.count_nonzero(~np.isfinite(thrust))} failed crawls: cannot interpolate the thrust")
        k = min(3, len(ua) - 1)
        surface = RectBivariateSpline(ub, ua, thrust, kx=k, ky=k)  # T(u_b, u_a) [N]
        target = PAPER_THRUST_MODEL
        prior = np.array([pa.to_unit(PARAMETERS[a].assumed), pb.to_unit(PARAMETERS[b].assumed)])

        def clearance(u):
            vals = {**base, a: pa.from_unit(u[0]), b: pb.from_unit(u[1])}
            return chuck_clearance(vals["base_height"], vals["chuck_length"], vals["thickness"], PAPER_AMPLITUDE_DEG) - CLEARANCE

        cons = [{"type": "eq", "fun": lambda u: float(surface(u[1], u[0])[0, 0]) - target},
                {"type": "ineq", "fun": lambda u: clearance(u)}]
        starts = [np.array([x, y]) for y in np.linspace(0.1, 0.9, 3) for x in np.linspace(0.1, 0.9, 3)]
        best = None
        for u0 in starts:
            sol = minimize(lambda u: float(np.sum((u - prior) ** 2)), u0, method="SLSQP", bounds=[(0, 1), (0, 1)], constraints=cons)
            if sol.success and (best is None or sol.fun < best.fun):
                best = sol
        if best is None:
            # The map does not reach the paper's thrust: start from its grid point nearest to it
            # (on its edge), and let the root find walk on along the ranking.
            j, i = np.unravel_index(np.argmin(np.abs(thrust - target)), thrust.shape)
            ua_star, ub_star = float(ua[i]), float(ub[j])
            self.log(f"fit: no rig of the map reaches {target} N (thrust over the map {thrust.min():.3f}..{thrust.max():.3f} N); "
                     f"starting from its point nearest to it, {thrust[j, i]:.3f} N")
        else:
            ua_star, ub_star = (float(x) for x in best.x)
        estimate = {a: pa.from_unit(ua_star), b: pb.from_unit(ub_star)}
        self.log(f"fit: map estimate {a} = {estimate[a] * pa.scale:.4g} {pa.unit}, {b} = {estimate[b] * pb.scale:.4g} {pb.unit}")
        # Root find on the reference mesh: the map's more influential parameter moves, the rest
        # hold; if it reaches the end of its range first, it stays there and the next parameter
        # of the sensitivity ranking moves instead (the map's other one first).
        ranked = [r["parameter"] for r in self.sensitivity_rows] if self.sensitivity_rows else [a, b]
        first = a if ranked.index(a) < ranked.index(b) else b
        # The ground's friction coefficient moves last: the paper sweeps it, the rig is the fin.
        order = [first, b if first == a else a] + [p for p in ranked if p not in (a, b, "friction")] + ["friction"]
        rig = {**base, **estimate}
        evaluations: list[dict] = []

        def log_slope(name: str) -> float:
            """d ln(thrust) / d u_name: from the interpolant for the map's parameters, from the
            sensitivity's range ends for the others (nan where a thrust there is not positive)."""
            if name in (a, b):
                du = 0.05
                if name == a:
                    lo_t, hi_t = (float(surface(ub_star, min(max(ua_star + d, 0.0), 1.0))[0, 0]) for d in (-du, du))
                else:
                    lo_t, hi_t = (float(surface(min(max(ub_star + d, 0.0), 1.0), ua_star)[0, 0]) for d in (-du, du))
                span = 2 * du
            else:
                row = next(r for r in self.sensitivity_rows if r["parameter"] == name)
                p = PARAMETERS[name]
                lo_t, hi_t = row["thrust_low_N"], row["thrust_high_N"]
                span = p.to_unit(row["high"] / p.scale) - p.to_unit(row["low"] / p.scale)
            if lo_t > 0 and hi_t > 0 and span > 0:
                return math.log(hi_t / lo_t) / span
            return math.copysign(float("nan"), hi_t - lo_t)

        def next_u(u: float, r: float, g: float, lo_u: float, hi_u: float) -> float:
            """Newton's step on ln(thrust) with slope g, at least 0.02 and at most 0.5 of the range;
            a fixed 0.1 step in the slope's direction where ln(thrust) is not defined."""
            t = r + target
            if t > 0 and math.isfinite(g) and abs(g) > 1e-9:
                du = math.log(target / t) / g
            else:
                du = -0.1 * math.copysign(1.0, r) * math.copysign(1.0, g if not math.isnan(g) else 1.0)
            du = math.copysign(min(max(abs(du), 0.02), 0.5), du)
            return min(max(u + du, lo_u), hi_u)

        moved = []
        found = None
        for moving in order:
            moved.append(moving)
            pm = PARAMETERS[moving]
            lo_u, hi_u = (pm.to_unit(x) for x in self.feasible(moving, rig))
            residual = functools.partial(_thrust_residual, self, rig, moving, evaluations)
            u0 = min(max(pm.to_unit(rig[moving]), lo_u), hi_u)
            r0 = residual(u0)
            g = log_slope(moving)
            u1, r1 = u0, r0
            while abs(r1) > ACCEPT * target:
                u1 = next_u(u0, r0, g, lo_u, hi_u)
                if u1 == u0:
                    break  # at the end of the range in the direction that helps
                r1 = residual(u1)
                if r0 * r1 <= 0 or abs(r1) <= ACCEPT * target:
                    break
                t0, t1 = r0 + target, r1 + target
                if t0 > 0 and t1 > 0 and math.log(t1 / t0) / (u1 - u0) * g > 0:
                    g = math.log(t1 / t0) / (u1 - u0)  # the secant of the last two crawls
                u0, r0 = u1, r1
            if abs(r1) <= ACCEPT * target:
                found = u1
                break
            if r0 * r1 <= 0:
                break
            rig[moving] = pm.from_unit(u1)  # at the end of its range: the next one moves now
            self.log(f"fit: {moving} reached the end of its range ({rig[moving] * pm.scale:.4g} {pm.unit}) with the thrust still {r1:+.4f} N from the paper's")
        else:
            raise RuntimeError(f"fit: on the reference mesh no rig inside the plausible ranges reaches {PAPER_THRUST_MODEL} N, every parameter at the end of its range "
                               f"that raises the thrust: {', '.join(f'{k} = {rig[k]:.5g}' for k in order)}; thrust {[round(e['thrust_N'], 4) for e in evaluations]} N")
        if found is None:
            lo, hi = sorted((u0, u1))

            def bracketed(u: float) -> float:
                r = residual(u)
                if abs(r) <= ACCEPT * target:
                    raise _Accepted(u)
                return r

            try:
                found = brentq(bracketed, lo, hi, xtol=2e-3, maxiter=12)
            except _Accepted as hit:
                found = hit.u
        rig[moving] = pm.from_unit(found)
        final = self.run([self.trial(rig, mesh=s.reference_mesh)], "fit")[0]
        self.fit_result = {
            "axes": [a, b], "map_estimate": estimate, "moved": moved, "rig": rig,
            "thrust_N": self.thrust(final), "evaluations": evaluations, "reference_mesh": list(s.reference_mesh),
            "relative_error": self.thrust(final) / PAPER_THRUST_MODEL - 1.0,
        }
        (s.out / "fit.json").write_text(json.dumps(self.fit_result, indent=2) + "\n")
        self._plot_map()
        return self.fit_result

    # ---- 4. branch --------------------------------------------------------------------------
    def branch(self) -> dict:
        """The formed fin's branch at rest for the fitted rig: every buckle pattern's energy on the
        reference mesh (branches.csv); the rig takes the lowest-energy pattern that every env
        preset's mesh and the map's mesh also hold."""
        if not self.fit_result:
            self.fit()
        s = self.settings
        rig = {k: v for k, v in self.fit_result["rig"].items() if k != "friction"}
        rows = rest_branches(rig, s.reference_mesh, log=self.log, cache_folder=self.cache.folder, workers=s.workers)
        _write_rows(s.out / "branches.csv", rows)
        # A preset's mesh is its cells and their split between chuck and free part.
        meshes = list(dict.fromkeys([tuple(s.mesh)] + [(f.n_radial, f.n_per_bay, f.chuck_cells) for f in _fidelity_presets()]))
        # Mirror-image patterns (x -> L0 - x) have the same energy up to rounding: energies within
        # 1e-6 relative are ties, broken by the pattern's text ('+' before '-'), so the choice
        # cannot depend on the CPU's rounding.
        held = [r for r in rows if r["holds"]]
        tie = 1e-6 * min((abs(r["energy_J"]) for r in held), default=1.0)  # (the list reads empty while it sorts)
        held.sort(key=lambda r: (round(r["energy_J"] / tie), r["pattern"]))
        for row in held:
            signs = tuple(1 if c == "+" else -1 for c in row["pattern"])
            if all(rest_branches(rig, mesh, patterns=[signs], log=self.log, cache_folder=self.cache.folder)[0]["holds"] for mesh in meshes):
                self.fit_result["rig"]["rest_buckles"] = signs
                self.branch_result = {"pattern": row["pattern"], "energy_J": row["energy_J"], "meshes": [list(m) for m in meshes], "table": rows}
                (s.out / "fit.json").write_text(json.dumps(self.fit_result, indent=2) + "\n")
                self.log(f"branch: the rig's formed fin at rest buckles {row['pattern']} (lowest energy held on the {s.reference_mesh[0]}x{s.reference_mesh[1]} mesh and on {meshes})")
                return self.branch_result
        raise RuntimeError("branch: no buckle pattern is held on every preset's mesh")

    # ---- 5. verify --------------------------------------------------------------------------
    def verify(self) -> dict:
        from fufgym.calibration.paper import friction_trend

        if not self.branch_result:
            self.branch()
        s = self.settings
        rig = dict(self.fit_result["rig"])
        nominal = self.run([self.trial(rig, mesh=s.reference_mesh)], "verify")[0]
        sweep = self.run([self.trial(rig, mesh=s.reference_mesh, friction=mu) for mu in s.frictions], "mu sweep")
        trend = friction_trend(np.array(s.frictions), np.array([self.thrust(r) for r in sweep]), np.array([r["summary"]["mean_contact_area_m2"] for r in sweep]))
        thrust = self.thrust(nominal)
        self.verify_result = {
            "rig": rig, "reference_mesh": list(s.reference_mesh), "thrust_N": thrust,
            "thrust_error": thrust / PAPER_THRUST_MODEL - 1.0, "thrust_within_tolerance": abs(thrust / PAPER_THRUST_MODEL - 1.0) <= THRUST_TOLERANCE,
            "paper_thrust_model_N": PAPER_THRUST_MODEL, "paper_thrust_experiment_N": PAPER_THRUST_EXPERIMENT,
            "shape": nominal["shape"], "summary": nominal["summary"], "fin_weight_N": nominal["fin_weight_N"],
            "mu_sweep": [{"mu": mu, "thrust_N": self.thrust(r), "contact_area_m2": r["summary"]["mean_contact_area_m2"], "normal_N": r["summary"]["mean_normal_N"]} for mu, r in zip(s.frictions, sweep)],
            "friction_trend": trend,
        }
        (s.out / "verify.json").write_text(json.dumps(self.verify_result, indent=2) + "\n")
        (s.out / "calibration.json").write_text(json.dumps(self.record(), indent=2) + "\n")
        return self.verify_result

    # ---- 6. meshes --------------------------------------------------------------------------
    def meshes(self) -> list[dict]:
        """The chosen rig's crawl on each mesh of the ladder: thrust, its change against the finest
        mesh, M's dominant X harmonic and the CPU time (meshes.csv, meshes.png)."""
        if not self.branch_result:
            self.branch()
        s = self.settings
        rig = dict(self.fit_result["rig"])
        runs = self.run([self.trial(rig, mesh=m) for m in s.mesh_ladder], "meshes")
        finest = self.thrust(runs[-1])
        n_bays = 4  # five rays
        self.mesh_rows = [
            {"mesh": f"{m[0]}x{m[1]}", "triangles": 2 * m[0] * m[1] * n_bays, "thrust_N": self.thrust(r),
             "change_vs_finest": self.thrust(r) / finest - 1.0, "M_x_dominant_harmonic": r["shape"]["dominant_harmonic"],
             "cpu_s": r["cpu_s"]}
            for m, r in zip(s.mesh_ladder, runs)
        ]
        _write_rows(s.out / "meshes.csv", self.mesh_rows)
        self._plot_meshes()
        return self.mesh_rows

    def record(self) -> dict:
        """The calibrated rig: every parameter fitted or assumed, with its source."""
        fitted = set(self.fit_result.get("axes", ())) | set(self.fit_result.get("moved", ()))
        start = dict(self.settings.start)  # set for the calibration, not fitted
        rig = self.fit_result.get("rig", self.settings.start_values())
        out = {
            name: {"value": rig[name], "status": _status(name, rig[name], fitted, start), "range": [p.low, p.high], "source": p.source}
            for name, p in PARAMETERS.items()
        }
        if self.branch_result:
            out["rest_buckles"] = {"value": list(rig["rest_buckles"]), "status": "chosen", "range": None,
                                   "source": "the lowest-energy buckle pattern at rest that every preset's mesh holds (branches.csv)"}
        return out

    # ---- report -----------------------------------------------------------------------------
    def report(self) -> str:
        """The stages' results as Markdown tables (written to OUT/report.md by `calibrate`)."""
        s = self.settings
        out = [f"Calibration: map mesh {s.mesh[0]}x{s.mesh[1]}, reference mesh {s.reference_mesh[0]}x{s.reference_mesh[1]}, "
               f"{s.periods:g} gait periods per crawl (means over the last), the paper's gait (30 deg, 90 deg lag, 0.125 Hz).", ""]
        if self.sensitivity_rows:
            out += ["Sensitivity (the start rig, each parameter at the ends of its plausible range, the others held):", "",
                    "| parameter | range | thrust at the low end [N] | at the high end [N] | span [N] |", "|---|---|---:|---:|---:|"]
            for r in self.sensitivity_rows:
                out.append(f"| {r['parameter']} | {r['low']:.4g}-{r['high']:.4g} {r['unit']} | {r['thrust_low_N']:.4f} | {r['thrust_high_N']:.4f} | {r['span_N']:.4f} |")
            out += ["", f"Start rig thrust: {self.sensitivity_rows[0]['thrust_base_N']:.4f} N.", ""]
        if self.map_result:
            m = self.map_result
            a, b = m["axes"]
            pa, pb = PARAMETERS[a], PARAMETERS[b]
            out += [f"Map of the thrust [N] over {a} (columns, {pa.unit}) and {b} (rows, {pb.unit}), mesh {m['mesh'][0]}x{m['mesh'][1]}:", "",
                    "| " + b + " \\ " + a + " | " + " | ".join(f"{v * pa.scale:.4g}" for v in m["values_a"]) + " |",
                    "|---|" + "---:|" * len(m["values_a"])]
            for vb, row in zip(m["values_b"], m["thrust_N"]):
                out.append(f"| {vb * pb.scale:.4g} | " + " | ".join(f"{t:.3f}" for t in row) + " |")
            out.append("")
        if self.fit_result:
            f = self.fit_result
            out += [f"Fit: the map's contour point closest to the assumed values: " + ", ".join(f"{k} = {v:.5g}" for k, v in f["map_estimate"].items()) + "; "
                    f"root find on the reference mesh moving {', '.join(f['moved'])}:", "", "| moving | value | thrust [N] |", "|---|---:|---:|"]
            seen = set()
            for e in f["evaluations"]:
                key = (e["moving"], e[e["moving"]])
                if key not in seen:  # brentq asks for the bracket's ends again (from the cache)
                    seen.add(key)
                    out.append(f"| {e['moving']} | {e[e['moving']]:.6g} | {e['thrust_N']:.4f} |")
            out += ["", f"Fitted rig: thrust {f['thrust_N']:.4f} N ({100 * f['relative_error']:+.2f} % against the paper's {PAPER_THRUST_MODEL} N).", ""]
        if self.branch_result:
            out += ["Formed fin at rest, every buckle pattern on the reference mesh (energy = strain + gravity + ground penalty):", "",
                    "| pattern | held | energy [J] | mid-bay offsets [mm] |", "|---|---|---:|---|"]
            for r in self.branch_result["table"]:
                out.append(f"| {r['pattern']} | {'yes' if r['holds'] else 'no'} | {r['energy_J']:.5f} | {r['offsets_mm']} |")
            out += ["", f"Chosen: {self.branch_result['pattern']} (lowest energy held on every preset's mesh).", ""]
        if self.record():
            out += ["The rig:", "", "| parameter | value | status | plausible range | source |", "|---|---:|---|---|---|"]
            for name, e in self.record().items():
                p = PARAMETERS.get(name)
                value = f"{e['value'] * p.scale:.5g} {p.unit}" if p else str(e["value"])
                rng = f"{e['range'][0] * p.scale:.4g}-{e['range'][1] * p.scale:.4g}" if p else ""
                out.append(f"| {name} | {value} | {e['status']} | {rng} | {e['source']} |")
            out.append("")
        if self.verify_result:
            v = self.verify_result
            sh = v["shape"]
            out += ["Verification on the reference mesh:", "",
                    "| quantity | ours | the paper |", "|---|---|---|",
                    f"| mean thrust over the last cycle | {v['thrust_N']:.4f} N ({100 * v['thrust_error']:+.2f} %) | {PAPER_THRUST_MODEL} N (model), {PAPER_THRUST_EXPERIMENT} N (experiment) |",
                    f"| mean normal force; the fin's weight | {v['summary']['mean_normal_N']:.3f} N; {v['fin_weight_N']:.3f} N | not reported |",
                    f"| M's X motion: amplitudes at f, 2f, 3f, 4f | {', '.join(f'{1e3 * a:.2f}' for a in sh['x_harmonics'])} mm (dominant {sh['dominant_harmonic']} f) | dominated by 2 f |",
                    f"| M's XZ path: self-crossings, lower / upper lobe width | {sh['crossings']}, {1e3 * sh['lower_lobe_width']:.1f} / {1e3 * sh['upper_lobe_width']:.1f} mm | a figure 8, the lower (contact) lobe wider |",
                    f"| M in contact; moving against the wave then | {100 * sh['contact_fraction']:.1f} % of the cycle; {100 * sh['contact_sliding_back']:.0f} % of it | in contact in the lower lobe, sliding against the wave |",
                    f"| thrust along the wave | {'yes' if v['summary']['thrust_along_wave'] else 'no'} | yes |", "",
                    "Friction sweep on the reference mesh:", "", "| mu | thrust [N] | contact area [cm^2] | normal force [N] |", "|---:|---:|---:|---:|"]
            for r in v["mu_sweep"]:
                out.append(f"| {r['mu']:g} | {r['thrust_N']:.4f} | {1e4 * r['contact_area_m2']:.2f} | {r['normal_N']:.3f} |")
            t = v["friction_trend"]
            out += ["", f"Thrust rises at every step: {'yes' if t['thrust_rises'] else 'no'}; relative span of the thrust {100 * t['thrust_span']:.0f} %, of the contact area {100 * t['area_span']:.0f} %.", ""]
        if self.mesh_rows:
            out += [f"The rig's crawl on each mesh ({s.periods:g} periods; change against the finest mesh, {self.mesh_rows[-1]['mesh']}):", "",
                    "| mesh (radial x per bay) | triangles | thrust [N] | change | M's dominant X harmonic | CPU time [s] |",
                    "|---|---:|---:|---:|---:|---:|"]
            for r in self.mesh_rows:
                out.append(f"| {r['mesh']} | {r['triangles']} | {r['thrust_N']:.4f} | {100 * r['change_vs_finest']:+.2f} % | {r['M_x_dominant_harmonic']} f | {r['cpu_s']:.0f} |")
            out.append("")
        text = "\n".join(out) + "\n"
        (s.out / "report.md").write_text(text)
        return text

    # ---- plots ------------------------------------------------------------------------------
    def _plot_sensitivity(self, rows: list, t0: float) -> None:
        from fufgym.experiments.common import pyplot

        plt = pyplot()
        fig, ax = plt.subplots(figsize=(8, 0.5 * len(rows) + 1.5))
        for k, r in enumerate(reversed(rows)):
            ax.plot([r["thrust_low_N"], r["thrust_high_N"]], [k, k], color="0.6", lw=6, solid_capstyle="butt")
            ax.plot(r["thrust_low_N"], k, "o", color="C0", label="low end of the range" if k == 0 else None)
            ax.plot(r["thrust_high_N"], k, "s", color="C3", label="high end" if k == 0 else None)
        ax.set_yticks(range(len(rows)))
        ax.set_yticklabels([f"{r['parameter']} [{r['low']:.3g}, {r['high']:.3g}] {r['unit']}" for r in reversed(rows)], fontsize=8)
        ax.axvline(t0, color="k", lw=0.8, label=f"start rig {t0:.3f} N")
        ax.axvline(PAPER_THRUST_MODEL, color="C2", ls="--", lw=1, label=f"paper {PAPER_THRUST_MODEL} N")
        ax.set_xlabel("mean thrust over the last cycle [N]")
        ax.set_title(f"what each parameter moves across its plausible range (mesh {self.settings.mesh[0]}x{self.settings.mesh[1]})", fontsize=10)
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        fig.savefig(self.settings.out / "sensitivity.png", dpi=120)
        plt.close(fig)

    def _plot_meshes(self) -> None:
        from fufgym.experiments.common import pyplot

        plt = pyplot()
        rows = self.mesh_rows
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        ax.plot([r["triangles"] for r in rows], [r["thrust_N"] for r in rows], "o-", color="C0")
        for r in rows:
            ax.annotate(r["mesh"], (r["triangles"], r["thrust_N"]), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.axhline(PAPER_THRUST_MODEL, color="C2", ls="--", lw=1, label=f"paper {PAPER_THRUST_MODEL} N")
        ax.axhspan(PAPER_THRUST_MODEL * (1 - THRUST_TOLERANCE), PAPER_THRUST_MODEL * (1 + THRUST_TOLERANCE), color="C2", alpha=0.12, label="paper +-3 %")
        ax.set_xscale("log")
        ax.set_xlabel("triangles")
        ax.set_ylabel("mean thrust over the last cycle [N]")
        ax.set_title("the calibrated rig's crawl against the mesh", fontsize=10)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(self.settings.out / "meshes.png", dpi=120)
        plt.close(fig)

    def _plot_map(self) -> None:
        from fufgym.experiments.common import pyplot

        plt = pyplot()
        m = self.map_result
        a, b = m["axes"]
        pa, pb = PARAMETERS[a], PARAMETERS[b]
        A = np.array(m["values_a"]) * pa.scale
        B = np.array(m["values_b"]) * pb.scale
        T = np.array(m["thrust_N"])
        fig, ax = plt.subplots(figsize=(7.5, 6.5))
        cs = ax.contourf(A, B, T, levels=12, cmap="viridis")
        fig.colorbar(cs, ax=ax, label="mean thrust [N]")
        ax.contour(A, B, T, levels=[PAPER_THRUST_MODEL], colors="w", linewidths=2)
        ax.plot([], [], color="w", lw=2, label=f"paper's {PAPER_THRUST_MODEL} N")
        f8 = np.array(m["figure_eight"])
        AA, BB = np.meshgrid(A, B)
        ax.scatter(AA[f8], BB[f8], marker="8", facecolors="none", edgecolors="C1", s=80, label="M traces a figure 8")
        ax.scatter(AA, BB, s=6, color="k")
        clear = np.array(m["clearance_m"]) < 0
        if clear.any():
            ax.scatter(AA[clear], BB[clear], marker="x", color="C3", label="chuck would touch the ground")
        if self.fit_result:
            est = self.fit_result["map_estimate"]
            ax.plot(est[a] * pa.scale, est[b] * pb.scale, "o", color="C1", ms=8, label="closest to the assumed values (map)")
            rig = self.fit_result["rig"]
            ax.plot(rig[a] * pa.scale, rig[b] * pb.scale, "*", color="C3", ms=14, label=f"fitted on the {self.settings.reference_mesh[0]}x{self.settings.reference_mesh[1]} mesh")
        ax.plot(pa.assumed * pa.scale, pb.assumed * pb.scale, "D", color="w", ms=6, label="assumed values")
        ax.set_xlabel(f"{a} [{pa.unit}]")
        ax.set_ylabel(f"{b} [{pb.unit}]")
        ax.set_title(f"thrust over {a} and {b} (mesh {m['mesh'][0]}x{m['mesh'][1]}, others at the start rig)", fontsize=9)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, frameon=False)
        fig.tight_layout()
        fig.savefig(self.settings.out / "map.png", dpi=120)
        plt.close(fig)


def _status(name: str, value: float, fitted: set, start: dict) -> str:
    """How the calibration set a parameter: fitted (and whether it stopped at an end of its
    plausible range), the start rig's value, or its assumed value."""
    p = PARAMETERS[name]
    if name in fitted:
        for end, where in ((p.low, "bottom"), (p.high, "top")):
            if math.isclose(value, end, rel_tol=1e-9):
                return f"fitted: at the {where} of its range"
        return "fitted"
    return "start rig" if name in start else "assumed"


def _fidelity_presets():
    from fufgym.envs.config import FIDELITY_PRESETS

    return list(FIDELITY_PRESETS.values())


def rest_branch(scene_values: dict, mesh: tuple, signs: tuple) -> dict:
    """One buckle pattern `signs` of the rig's formed fin at rest (scene values over paper-rig) on
    `mesh` ((n_radial, n_per_bay) or (n_radial, n_per_bay, chuck_cells)): whether the rig holds it (physics.fin.Fin.form_rest, FormationError otherwise), its
    potential energy (strain + gravity + ground penalty) [J] and the bays' mid-bay offsets [mm]."""
    from fufgym.envs.config import scene_preset
    from fufgym.envs.simulation import build_fin
    from physics.effects.base import EvaluationContext
    from physics.errors import PhysicsError
    from physics.fin import FinSpec

    scene = scene_preset({"preset": "paper-rig", **scene_values})
    chuck_cells = mesh[2] if len(mesh) > 2 else None
    spec = FinSpec(**{**scene.fin_fields(), "rest_buckles": tuple(signs)}, n_radial=int(mesh[0]), n_per_bay=int(mesh[1]), chuck_cells=chuck_cells, quadrature="gauss6")
    fin, contact = build_fin(spec, 1e7, mu_s=scene.friction, damping_time=scene.damping_time)
    label = "".join("+" if b > 0 else "-" for b in signs)
    try:
        q = fin.form_rest()
    except PhysicsError as exc:
        return {"pattern": label, "holds": False, "energy_J": float("nan"), "offsets_mm": "", "note": type(exc).__name__}
    sc = fin.scene
    ctx = EvaluationContext(sc, q, None, 0.0, 1.0, {"ray_angles": fin.rest_angles()})
    ctx = EvaluationContext(sc, q, None, 0.0, 1.0, sc.with_history(ctx))
    energy = sc.evaluate(ctx, want_tangent=False).strain_energy + fin.gravity.potential_energy(ctx) + contact.potential_energy(ctx)
    offsets = " ".join(f"{1e3 * o:+.1f}" for o in fin.buckle_offsets(q))
    return {"pattern": label, "holds": True, "energy_J": float(energy), "offsets_mm": offsets, "note": ""}


def _rest_branch_job(job: tuple) -> dict:
    return rest_branch(*job)


def rest_branches(scene_values: dict, mesh: tuple, patterns=None, log=print, cache_folder: Path | None = None, workers: int = 1) -> list[dict]:
    """`rest_branch` for each pattern (default: all 2^(N-1)), cached as JSON in `cache_folder`
    (keyed like the crawl trials: the values, the mesh, the pattern and the physics'
    fingerprint) and run on `workers` processes. Returns rows sorted by energy (held first)."""
    import hashlib
    import itertools
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from fufgym.calibration.evaluate import _value, init_worker, physics_hash
    from fufgym.envs.config import scene_preset

    if patterns is None:
        patterns = list(itertools.product((1, -1), repeat=scene_preset({"preset": "paper-rig", **scene_values}).n_rays - 1))
    values = {k: _value(v) for k, v in sorted(scene_values.items())}

    def path(signs) -> Path | None:
        if cache_folder is None:
            return None
        text = json.dumps({"rest_branch": [values, list(mesh), list(signs)], "physics": physics_hash()}, sort_keys=True)
        return Path(cache_folder) / f"rest-{hashlib.sha256(text.encode()).hexdigest()[:20]}.json"

    rows: dict = {}
    for signs in patterns:
        p = path(signs)
        if p is not None and p.is_file():
            rows[tuple(signs)] = json.loads(p.read_text())
    todo = [tuple(s) for s in patterns if tuple(s) not in rows]

    def done(signs, row):
        rows[signs] = row
        p = path(signs)
        if p is not None:
            p.write_text(json.dumps(row, indent=1))
        state = f"energy {row['energy_J']:.5f} J, mid-bay offsets {row['offsets_mm']} mm" if row["holds"] else f"not held ({row['note']})"
        log(f"rest branches {row['pattern']} on {mesh[0]}x{mesh[1]}: {state}")

    if workers <= 1 or len(todo) <= 1:
        for signs in todo:
            done(signs, rest_branch(scene_values, mesh, signs))
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=init_worker) as pool:
            for signs, row in zip(todo, pool.map(_rest_branch_job, [(scene_values, mesh, signs) for signs in todo])):
                done(signs, row)
    out = [rows[tuple(s)] for s in patterns]
    out.sort(key=lambda r: (not r["holds"], r["energy_J"] if r["holds"] else 0.0))
    return out


def _thrust_residual(cal: Calibration, rig: dict, name: str, evaluations: list, u: float) -> float:
    """Thrust [N] on the reference mesh minus the paper's, with `name` at unit coordinate u (the
    rest of `rig` as is); each crawl is appended to `evaluations`."""
    p = PARAMETERS[name]
    values = {**rig, name: p.from_unit(u)}
    result = cal.run([cal.trial(values, mesh=cal.settings.reference_mesh)], "fit")[0]
    t = cal.thrust(result)
    evaluations.append({"moving": name, name: values[name], "thrust_N": t, "clearance_m": result["clearance_m"]})
    if not math.isfinite(t):
        raise RuntimeError(f"fit: the crawl at {name} = {values[name]:.5g} failed: {result.get('error')}")
    return t - PAPER_THRUST_MODEL


def _write_rows(path: Path, rows: list[dict]) -> None:
    from fufgym.experiments.common import write_csv

    if rows:
        keys = list(rows[0])
        write_csv(path, keys, [[r[k] for k in keys] for r in rows])


from fufgym.calibration import STAGES  # noqa: E402  (the CLI reads it without numpy)


def calibrate(settings: CalibrationSettings, stages=STAGES, log=print) -> Calibration:
    """Run the calibration's stages in order (each runs what it needs of the earlier ones)."""
    cal = Calibration(settings, log=log)
    for stage in STAGES:
        if stage in stages:
            {"sensitivity": cal.sensitivity, "map": cal.thrust_map, "fit": cal.fit, "branch": cal.branch, "verify": cal.verify,
             "meshes": cal.meshes}[stage]()
    cal.report()
    return cal
