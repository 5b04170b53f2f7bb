"""The rail env against the tethered one: a carriage of (practically) infinite mass does not
move, so the rail env must reproduce the tethered fin."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import fufgym  # noqa: F401


def run(env_id, steps=3, **kw):
    env = gym.make(env_id, **kw)
    env.reset(seed=0, options={"friction": 0.6})
    a = env.unwrapped.action_mapping.nominal_action()
    infos = [env.step(a)[4] for _ in range(steps)]
    env.close()
    return infos


def test_heavy_carriage_reproduces_the_tethered_fin():
    """carriage_mass 1e9 kg: a = F/M <= 1e-9 m/s^2 moves the base by < 1e-10 m in 0.2 s, so the
    rail env must reproduce the tethered env (the reference, same run). Tolerance 1e-7 m on
    marker M (measured 6e-9 m: the two runs stop Newton at different iterates within rtol 1e-8)
    over the first 0.2 s, before the first step rejection: after one, the rail's coupling intervals (each its own advance() call) change
    the adaptive step sequence and the trajectories differ at the solver-tolerance level
    (measured: 6e-6 m at 0.3 s; 0.2 mm and 3 mN once contact starts). So the check runs the
    light-touch scene, whose fin makes no ground contact in those 0.2 s; the paper-rig's is pressed
    from the start (its thrusts differ by 2e-5 N at 0.1 s)."""
    tight = {"rtol": 1e-8, "atol": 1e-10}
    still = {"start_perturbation": 0.0}  # the formed fin itself: a perturbed start rejects a step earlier
    tethered = run("fufgym/FinCrawl-v0", steps=2, scene="light-touch", fidelity=tight, randomization=still)
    rail = run("fufgym/FinCrawlRail-v0", steps=2, scene="light-touch", rail={"carriage_mass": 1e9}, fidelity=tight, randomization=still)
    for t, r in zip(tethered, rail):
        assert abs(r["carriage_position"]) < 1e-9
        assert abs(t["thrust"] - r["thrust"]) < 1e-6
        assert np.max(np.abs(t["marker_M"] - r["marker_M"])) < 1e-7
        # The work comes from reaction torques, which contain the accelerations: those differ
        # more between two Newton stopping points than positions (measured 1.5e-4 relative).
        assert abs(t["positive_work"] - r["positive_work"]) <= 1e-3 * abs(t["positive_work"]) + 1e-9
