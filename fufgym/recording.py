"""rerun recordings of fin episodes: one .rrd file per episode, or a stream to a viewer.

Two ways in, both off by default and free when off (rerun is imported only when recording):

    env = gym.make("fufgym/FinCrawl-v0", render_mode="rerun", recording={"folder": "runs/rrd"})
    env = RecordEpisodes(gym.make("fufgym/FinCrawl-v0"), folder="runs/rrd")   # any fufgym env

Every episode gets its own RecordingStream (application "fufgym", recording id
"episode_NNNN") saved to FOLDER/episode_NNNN.rrd with a blueprint that opens on a 3D view beside
the plots. One frame is logged at reset and one per env step, on the "physics_time" timeline
(duration, seconds of simulated time):

    world/ground                static  Mesh3D    the ground: the plane z = 0, or with a friction field
                                                  or a height field (FinTerrain-v0) a 5 mm grid of
                                                  the surface, shaded by mu_s (darker: grippier)
    world/fin                   frame   Mesh3D    the plate surface, vertices coloured by contact
                                                  state (free grey-blue, stick green, slip orange)
    world/rays                  frame   LineStrips3D  each ray's chuck, from the base line outwards
    world/contact_forces        frame   Arrows3D  normal + friction force on each touching node
                                                  (recording.force_scale m/N)
    world/marker_M              frame   Points3D  marker M
    world/marker_M_trail        frame   LineStrips3D  marker M's path so far
    plots/thrust                step    Scalars   mean X friction force of the step [N]
    plots/power                 step    Scalars   mean positive actuator power of the step [W]
    plots/reward/<term>, plots/reward/total  step Scalars   the reward terms and their sum
    plots/mu                    frame   Scalars   the episode's friction coefficient
    plots/speed                 step    Scalars   rail env: carriage speed [m/s]
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

FREE_COLOR = (150, 170, 200)
STICK_COLOR = (40, 170, 60)
SLIP_COLOR = (240, 140, 30)
TIMELINE = "physics_time"


def blueprint():
    """The default layout: the 3D view (2/3 of the width) beside a column of time series."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="fin"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/plots/thrust", name="thrust [N]"),
                rrb.TimeSeriesView(origin="/plots/power", name="power [W]"),
                rrb.TimeSeriesView(origin="/plots/reward", name="reward terms"),
                rrb.TimeSeriesView(origin="/plots/mu", name="mu"),
            ),
            column_shares=[2, 1],
        ),
        collapse_panels=True,
    )


class RerunRecorder:
    """Writes fin episodes to rerun. Fed by the env (render_mode="rerun") or by RecordEpisodes.

    Args:
        config: fufgym.envs.config.RecordingConfig (folder, stream, url, force_scale).
        path: write the next episode to exactly this file instead of FOLDER/episode_NNNN.rrd
            (one-episode recordings such as `fufgym simulate --rrd`).
    """

    def __init__(self, config, path: str | Path | None = None, announce: bool = False):
        import rerun  # noqa: F401  (fail early if rerun-sdk is missing)

        self.config = config
        self.announce = announce  # say on stderr where each episode goes (render_mode="rerun")
        self.path = Path(path) if path is not None else None
        self.episode = -1
        self.rec = None
        self.files: list[Path] = []
        self._trail: list[np.ndarray] = []
        self._static_done = False

    # ---- episodes -----------------------------------------------------------------------------
    def start_episode(self, env, meas: dict, info: dict) -> None:
        import rerun as rr

        self.close()
        self.episode += 1
        rec_id = f"episode_{self.episode:04d}"
        self.rec = rr.RecordingStream("fufgym", recording_id=rec_id)
        bp = blueprint()
        cfg = self.config
        if cfg.stream == "spawn":
            self.rec.spawn(default_blueprint=bp)
        elif cfg.stream == "connect":
            if cfg.url:
                self.rec.connect_grpc(cfg.url, default_blueprint=bp)
            else:
                self.rec.connect_grpc(default_blueprint=bp)
        else:
            if self.path is not None:
                path = self.path
            else:
                path = Path(cfg.folder) / f"{rec_id}.rrd"
            path.parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(path, default_blueprint=bp)
            self.files.append(path)
        if self.announce:
            import sys

            where = str(self.files[-1]) if cfg.stream == "none" else (f"a viewer at {cfg.url}" if cfg.url else "the rerun viewer")
            print(f"fufgym: recording episode {self.episode} to {where}", file=sys.stderr, flush=True)
        self._trail = []
        self._static(env)
        self._frame(env, meas, info)

    def log_step(self, env, meas: dict, info: dict, reward: float) -> None:
        if self.rec is None:
            return
        import rerun as rr

        rec = self.rec
        self._frame(env, meas, info)
        rec.log("plots/thrust", rr.Scalars(float(info["thrust"])))
        rec.log("plots/power", rr.Scalars(float(info["mean_positive_power"])))
        for name, value in info["reward_terms"].items():
            rec.log(f"plots/reward/{name}", rr.Scalars(float(value)))
        rec.log("plots/reward/total", rr.Scalars(float(reward)))
        if "speed" in info:
            rec.log("plots/speed", rr.Scalars(float(info["speed"])))

    def close(self) -> None:
        """Finish the current episode's file or stream."""
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None

    # ---- content ------------------------------------------------------------------------------
    def _static(self, env) -> None:
        import rerun as rr

        fin = env.sim.model.fin
        L, W = fin.spec.base_length, fin.spec.width
        x0, x1, y0, y1 = -0.3 * L, 1.3 * L + 2.0, -0.5 * W, 2.5 * W
        contact = env.sim.model.contact
        if getattr(contact, "friction_field", None) is None and getattr(contact, "field", None) is None:
            ground = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
            self.rec.log("world/ground", rr.Mesh3D(vertex_positions=ground, triangle_indices=[[0, 1, 2], [0, 2, 3]], albedo_factor=(205, 200, 190, 255)), static=True)
        else:
            vertices, triangles, colors = ground_grid(contact, (x0, x1), (y0, y1), soil=env.sim.model.soil)
            self.rec.log("world/ground", rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles, vertex_colors=colors), static=True)
        self.rec.log("plots/mu", rr.SeriesLines(names="mu"), static=True)

    def _frame(self, env, meas: dict, info: dict) -> None:
        import rerun as rr

        rec = self.rec
        sim = env.sim
        model = sim.model
        fin = model.fin
        rec.set_time(TIMELINE, duration=float(sim.t))
        pos = model.plate_positions(sim.state)
        state = np.asarray(meas["ground/state"])
        if "soil/state" in meas:  # a point the soil carries shows the soil's stick or slip
            state = np.where(state != 0, state, np.asarray(meas["soil/state"]))
        colors = np.empty((pos.shape[0], 3), dtype=np.uint8)
        colors[:] = FREE_COLOR
        colors[state == 1] = STICK_COLOR
        colors[state == 2] = SLIP_COLOR
        rec.log("world/fin", rr.Mesh3D(vertex_positions=pos, triangle_indices=fin.mesh.triangles, vertex_colors=colors))
        theta = np.asarray(meas["ray_angle"])
        x_c = sim.carriage_x
        base = np.stack([fin.ray_x + x_c, np.zeros_like(theta), np.full_like(theta, fin.spec.base_height)], axis=1)
        tip = base + fin.spec.chuck_length * np.stack([np.zeros_like(theta), np.cos(theta), np.sin(theta)], axis=1)
        rec.log("world/rays", rr.LineStrips3D(np.stack([base, tip], axis=1), radii=0.003, colors=(60, 60, 60)))
        forces = np.asarray(meas["ground/normal_force"]) + np.asarray(meas["ground/friction_force"])
        if "soil/state" in meas:  # soft soil carries points too (FinTerrain-v0's soft sections)
            forces = forces + np.asarray(meas["soil/normal_force"]) + np.asarray(meas["soil/friction_force"])
        touching = state != 0
        forces = forces[touching]
        rec.log("world/contact_forces", rr.Arrows3D(origins=pos[touching], vectors=forces * self.config.force_scale, colors=(200, 40, 40)))
        m = np.asarray(meas["marker/M"], float)
        self._trail.append(m)
        rec.log("world/marker_M", rr.Points3D([m], radii=0.005, colors=(30, 30, 220)))
        rec.log("world/marker_M_trail", rr.LineStrips3D([np.array(self._trail)], radii=0.0015, colors=(30, 30, 220)))
        rec.log("plots/mu", rr.Scalars(float(info["friction"])))


GROUND_SPACING = 0.005  # [m] grid of a recorded terrain


SOIL_COLOR = np.array([150, 112, 72])  # soft soil, before the friction shading


def ground_grid(contact, x_range, y_range, spacing: float = GROUND_SPACING, soil=None):
    """(vertices (V, 3) [m], triangles (T, 3), colours (V, 3) uint8) of the ground under a contact
    with a friction field and/or a height field, on a grid of `spacing` over x_range x y_range:
    the surface z = h(x, y) (0 without a height field), shaded from light (mu_s 0) to dark (mu_s 1.2
    and above). With `soil` (a SoftGroundContact with patches) the soft patches are drawn at their
    soil's surface (not the rigid bed under it) in brown."""
    xs = np.arange(x_range[0], x_range[1] + 0.5 * spacing, spacing)
    ys = np.arange(y_range[0], y_range[1] + 0.5 * spacing, spacing)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    field = getattr(contact, "field", None)
    Z = (field.height(X, Y) if field is not None else np.zeros_like(X)).ravel().copy()
    points = np.stack([X.ravel(), Y.ravel()], axis=1)
    friction = getattr(contact, "friction_field", None)
    mu = friction.coefficients(points)[0] if friction is not None else np.full(X.size, contact.mu_s)
    shade = 1.0 - 0.55 * np.clip(mu / 1.2, 0.0, 1.0)
    base = np.tile(np.array([215, 208, 195]), (X.size, 1))
    for patch in (soil.patches or ()) if soil is not None else ():
        inside = patch.contains(points)
        Z[inside] = patch.level
        base[inside] = SOIL_COLOR
    colors = (base * shade[:, None]).astype(np.uint8)
    nx, ny = X.shape
    k = np.arange(nx * ny).reshape(nx, ny)[:-1, :-1].ravel()
    triangles = np.concatenate([np.stack([k, k + ny, k + ny + 1], axis=1), np.stack([k, k + ny + 1, k + 1], axis=1)])
    return np.stack([X.ravel(), Y.ravel(), Z], axis=1), triangles, colors


class RecordEpisodes(gym.Wrapper):
    """A gymnasium wrapper that records every episode of a fufgym env to rerun (the same
    content as render_mode="rerun").

    Args:
        env: a fufgym env (possibly wrapped); folder: where episode_NNNN.rrd files go;
        stream: "none", "spawn" or "connect" (then url); force_scale: arrow length [m/N].
    """

    def __init__(self, env, folder="recordings", stream="none", url=None, force_scale=0.05):
        super().__init__(env)
        from fufgym.envs.config import RecordingConfig

        recorder = type(env.unwrapped).recorder_class() if hasattr(env.unwrapped, "recorder_class") else RerunRecorder
        self.recorder = recorder(RecordingConfig(folder=str(folder), stream=stream, url=url, force_scale=force_scale))

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        base = self.env.unwrapped
        self.recorder.start_episode(base, base.last_measurements, info)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if "physics_error" not in info:
            base = self.env.unwrapped
            self.recorder.log_step(base, base.last_measurements, info, reward)
        return obs, reward, terminated, truncated, info

    def close(self):
        self.recorder.close()
        super().close()
