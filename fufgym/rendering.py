"""Off-screen pictures of the fin for render_mode="rgb_array" (Gymnasium's RecordVideo, SB3's
VecVideoRecorder): an oblique view of the plate surface coloured by contact state, the rays'
chucks, the ground, marker M and a line of text (time, mu, thrust of the last step).

Drawn with matplotlib's Agg backend (no screen needed): the plate's triangles are projected by a
fixed camera, sorted far to near (painter's algorithm: the fin is one smooth sheet, so this is
exact except where it folds over itself) and filled; about 30-60 ms a frame for the env meshes.
"""

from __future__ import annotations

import numpy as np

FREE = (0.59, 0.67, 0.78)
STICK = (0.16, 0.67, 0.24)
SLIP = (0.94, 0.55, 0.12)
GROUND = (0.80, 0.78, 0.74)
WATER = (0.72, 0.83, 0.93)  # the floor of a scene without ground (deep water)
SOIL = (0.59, 0.44, 0.28)  # FinTerrain-v0's soft sections


class FinRenderer:
    """Renders a fufgym env's current state to an (height, width, 3) uint8 array.

    Args:
        width, height: picture size [pixels].
        elevation, azimuth: camera angles [deg] (elevation above the ground plane; azimuth about
            Z from the -Y axis, positive towards +X).
    """

    def __init__(self, width: int = 640, height: int = 360, elevation: float = 28.0, azimuth: float = -35.0):
        if width < 64 or height < 64:
            raise ValueError(f"a rendering needs at least 64 x 64 pixels, got {width} x {height}")
        self.width, self.height = int(width), int(height)
        el, az = np.deg2rad(elevation), np.deg2rad(azimuth)
        # Camera basis: right (screen x), up (screen y), towards the viewer (depth).
        right = np.array([np.cos(az), np.sin(az), 0.0])
        back = np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
        up = np.cross(back, right)
        self._view = np.stack([right, up, back])
        self._figure = None

    def _canvas(self):
        if self._figure is None:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            dpi = 100
            fig = Figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
            FigureCanvasAgg(fig)
            ax = fig.add_axes((0, 0, 1, 1))
            self._figure, self._axes = fig, ax
        return self._figure, self._axes

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, 2) screen coordinates [m] and (n,) depths (larger: nearer) of (n, 3) points [m]."""
        p = points @ self._view.T
        return p[:, :2], p[:, 2]

    def frame(self, env) -> np.ndarray:
        """The picture of env's current state (env: a fufgym FinCrawl env after reset)."""
        from matplotlib.collections import LineCollection, PolyCollection

        sim = env.sim
        if sim is None:
            raise RuntimeError("render() needs a reset() first")
        model = sim.model
        fin = model.fin
        spec = fin.spec
        meas = env.last_measurements
        pos = model.plate_positions(sim.state)
        has_ground = "ground/state" in meas  # FinSwim-v0 has none: the floor is drawn as water
        state = np.asarray(meas["ground/state"]) if has_ground else np.zeros(fin.mesh.n_nodes, dtype=int)
        soil = model.soil
        if soil is not None:  # a node the soil carries shows the soil's stick or slip
            state = np.where(state != 0, state, np.asarray(meas["soil/state"]))
        fig, ax = self._canvas()
        ax.clear()
        ax.set_axis_off()
        x_c = sim.carriage_x
        L, W = spec.base_length, spec.width
        ground = np.array([[x_c - 0.15 * L, -0.4 * W, 0.0], [x_c + 1.15 * L, -0.4 * W, 0.0], [x_c + 1.15 * L, 2.0 * W, 0.0], [x_c - 0.15 * L, 2.0 * W, 0.0]])
        g2, _ = self.project(ground)
        ax.add_collection(PolyCollection([g2], facecolors=[GROUND if has_ground else WATER], edgecolors="none", zorder=0))
        for patch in (soil.patches or ()) if soil is not None else ():  # soft soil in view, at its surface
            x0, x1 = max(patch.x_min, ground[0, 0]), min(patch.x_max, ground[1, 0])
            if x0 < x1:
                y0, y1 = max(patch.y_min, ground[0, 1]), min(patch.y_max, ground[2, 1])
                strip, _ = self.project(np.array([[x0, y0, patch.level], [x1, y0, patch.level], [x1, y1, patch.level], [x0, y1, patch.level]]))
                ax.add_collection(PolyCollection([strip], facecolors=[SOIL], edgecolors="none", zorder=0.5))
        # Shadow of the fin on the ground: where it is, how high it is.
        shadow = pos.copy()
        shadow[:, 2] = 0.0
        s2, _ = self.project(shadow)
        tri = fin.mesh.triangles
        ax.add_collection(PolyCollection(s2[tri], facecolors=[(0.62, 0.60, 0.56)], edgecolors="none", zorder=1))
        # The fin, far to near; a triangle takes the "strongest" state of its nodes.
        p2, depth = self.project(pos)
        order = np.argsort(depth[tri].mean(axis=1))
        tri_state = state[tri].max(axis=1)
        colors = np.array([FREE, STICK, SLIP])[np.clip(tri_state, 0, 2)]
        # Shade by the facet's normal against a light from the camera side, so the wave reads.
        a, b, c = pos[tri[:, 0]], pos[tri[:, 1]], pos[tri[:, 2]]
        n = np.cross(b - a, c - a)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        light = 0.55 + 0.45 * np.abs(n @ self._view[2])
        ax.add_collection(PolyCollection(p2[tri][order], facecolors=(colors * light[:, None])[order], edgecolors="none", zorder=2))
        theta = np.asarray(meas["ray_angle"])
        base = np.stack([fin.ray_x + x_c, np.zeros_like(theta), np.full_like(theta, spec.base_height)], axis=1)
        tip = base + spec.chuck_length * np.stack([np.zeros_like(theta), np.cos(theta), np.sin(theta)], axis=1)
        b2, _ = self.project(base)
        t2, _ = self.project(tip)
        ax.add_collection(LineCollection(np.stack([b2, t2], axis=1), colors="0.15", linewidths=2.5, zorder=3))
        line = np.array([[x_c, 0.0, spec.base_height], [x_c + L, 0.0, spec.base_height]])
        l2, _ = self.project(line)
        ax.plot(l2[:, 0], l2[:, 1], color="0.3", lw=1.5, zorder=3)
        m2, _ = self.project(np.asarray(meas["marker/M"], float)[None, :])
        ax.plot(m2[:, 0], m2[:, 1], "o", color=(0.1, 0.1, 0.8), ms=4, zorder=4)
        # Limits with the picture's aspect ratio (equal scales on both axes), the ground in view
        # and headroom for the fin above it.
        lo, hi = g2.min(axis=0), g2.max(axis=0)
        hi = hi + np.array([0.0, 0.6 * (hi[1] - lo[1])])
        centre, half = 0.5 * (lo + hi), 0.52 * (hi - lo)
        half = np.maximum(half, half[::-1] * np.array([self.width / self.height, self.height / self.width]))
        ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
        ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
        thrust = getattr(env, "_last_thrust", 0.0)
        status = f"t = {sim.t:5.2f} s   " + (f"mu = {sim.friction:.2f}   " if has_ground else "") + f"thrust {thrust:+.3f} N"
        if has_ground:
            status += f"   contact {int(meas['ground/n_contact'])} nodes"
        if soil is not None and int(meas["soil/n_contact"]):
            status += f"   soil {int(meas['soil/n_contact'])} nodes, sinkage {1e3 * float(meas['soil/mean_sinkage']):.1f} mm"
        if "water/wetted_fraction" in meas:
            status += f"   wetted {100 * float(meas['water/wetted_fraction']):.0f} %"
        ax.text(0.01, 0.98, status, transform=ax.transAxes, va="top", ha="left", fontsize=9, family="monospace", color="0.1")
        for k, (label, color) in enumerate((("slip", SLIP), ("stick", STICK), ("free", FREE))):
            ax.text(0.99 - 0.07 * k, 0.98, label, transform=ax.transAxes, va="top", ha="right", fontsize=8, color=color, fontweight="bold")
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[..., :3])
