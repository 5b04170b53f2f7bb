"""One formed fin whatever the rounding, and what a start perturbation does to an episode.

The formation's start guess perturbed at round-off level (relative 1e-12, several seeds) must
give the same branch and the same episode; the env's start randomisation (1 um) gives distinct
but statistically stable episodes. The OpenBLAS kernel-set comparison is a benchmark run by hand
(`fufgym bench reproducibility`); tests leave OpenBLAS's settings alone.
"""

import numpy as np
import pytest

from fufgym.envs.config import load_config
from fufgym.envs.simulation import FinModel, Simulation

SECONDS = 1.0  # the half-period ramp and half a steady period of the 1 Hz nominal wave


def _episode_thrust(model: FinModel, q_start) -> tuple[float, float]:
    """(mean thrust [N], positive work [J]) of the nominal wave from q_start over SECONDS."""
    sim = Simulation(model, 0.6, q_start=q_start)
    thrust, work = [], 0.0
    for k in range(int(round(SECONDS * 10))):
        s = sim.advance((k + 1) / 10)
        thrust.append(s.thrust)
        work += s.positive_work
    return float(np.mean(thrust)), work


@pytest.fixture(scope="module")
def model():
    config = load_config(None, fidelity="fast")
    return FinModel(config, config.scene.base_height, config.scene.shear_modulus)


@pytest.fixture(scope="module")
def reference(model):
    return _episode_thrust(model, model.q0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_off_perturbed_formation_gives_the_same_branch_and_episode(model, reference, seed):
    fin = model.fin
    guess = fin.rest_guess()
    guess = guess * (1.0 + 1e-12 * np.random.default_rng(seed).standard_normal(guess.size))
    q = fin.form_rest(guess=guess)
    assert tuple(int(np.sign(o)) for o in fin.buckle_offsets(q)) == fin.spec.rest_pattern
    thrust, work = _episode_thrust(model, q)
    # Tolerance 1e-6 relative: the formed states differ by ~1e-14; the fast preset's Newton
    # tolerance (rtol 1e-2) is met at the same iterates unless a difference crosses a stick-slip
    # or convergence decision, which a 1e-14 difference does not do in 1 s (measured: equal to
    # the last digit).
    assert thrust == pytest.approx(reference[0], rel=1e-6, abs=1e-9)
    assert work == pytest.approx(reference[1], rel=1e-6, abs=1e-12)


def test_start_randomisation_moves_the_start_by_at_most_its_radius(model):
    rng = np.random.default_rng(7)
    q = model.perturbed_start(rng, 1e-6)
    moved = np.abs(q - model.q0)
    assert 0 < np.max(moved) <= 1e-6
    # Only free nodes' positions move: the tied (chuck) coordinates and every slope stay.
    assert np.count_nonzero(moved) <= 3 * model.fin.mesh.n_nodes
    assert np.all(moved[model.fin.scene.prescribed] == 0)
    assert model.perturbed_start(rng, 0.0) is model.q0
