"""rerun recordings of the water envs: fufgym.recording's content plus the water.

Added to what fufgym.recording.RerunRecorder logs:

    world/water_surface   static  Mesh3D    the free surface (translucent blue) where it is finite:
                                            the plane up . x = level of the rig's frame
    world/water_force     frame   Arrows3D  the water's total force on the fin, from the plate's
                                            centroid (recording.force_scale m/N)
    plots/wetted_fraction frame   Scalars   share of the fin's area under water

Without ground (FinSwim-v0) there is no ground plane and no contact: the fin is drawn with every
node free (no contact colours, no contact arrows) and the friction plot stays blank.
"""

from __future__ import annotations

import math

import numpy as np

from fufgym.envs.simulation import water_surface
from fufgym.recording import RerunRecorder

WATER_COLOR = (60, 120, 220, 90)
WATER_FORCE_COLOR = (20, 60, 200)


class WaterRecorder(RerunRecorder):
    """RerunRecorder of a water env (FinSwimEnv, FinAmphibiousEnv): the module docstring."""

    def _static(self, env) -> None:
        import rerun as rr

        if env.ground:
            super()._static(env)
        level, up = water_surface(env.config)
        if not math.isfinite(level):
            return
        fin = env.sim.model.fin
        L, W = fin.spec.base_length, fin.spec.width
        x = np.array([-0.3 * L, 1.3 * L + 2.0])
        y = np.array([-0.5 * W, 2.5 * W])
        # On the plane up . p = level: z = (level - up_x x) / up_z (up_z = cos(slope) > 0).
        corners = np.array([[x[i], y[j], (level - up[0] * x[i]) / up[2]] for i, j in ((0, 0), (1, 0), (1, 1), (0, 1))])
        self.rec.log("world/water_surface", rr.Mesh3D(vertex_positions=corners, triangle_indices=[[0, 1, 2], [0, 2, 3]], albedo_factor=WATER_COLOR), static=True)

    def _frame(self, env, meas: dict, info: dict) -> None:
        import rerun as rr

        if env.ground:
            super()._frame(env, meas, info)
        else:
            # No ground: the fin touches nothing, and the friction plot gets NaN, which rerun leaves blank.
            super()._frame(env, _without_contact(meas, env.sim.model.fin.mesh.n_nodes), {**info, "friction": math.nan})
        pos = env.sim.model.plate_positions(env.sim.state)
        force = np.asarray(meas["water/force"], float)
        self.rec.log("world/water_force", rr.Arrows3D(origins=[pos.mean(axis=0)], vectors=[force * self.config.force_scale], colors=WATER_FORCE_COLOR))
        self.rec.log("plots/wetted_fraction", rr.Scalars(float(meas["water/wetted_fraction"])))


def _without_contact(meas: dict, n_nodes: int) -> dict:
    """meas with the contact entries RerunRecorder draws for a fin touching nothing: every node
    free (state 0), no contact forces (n_nodes, 3)."""
    return {**meas, "ground/state": np.zeros(n_nodes, dtype=int), "ground/normal_force": np.zeros((n_nodes, 3)), "ground/friction_force": np.zeros((n_nodes, 3))}
