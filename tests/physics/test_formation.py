"""The formed fin at rest is one deliberate branch (physics.fin.Fin.form_rest).

At rest (rays flat) the sector's excess outer length buckles each bay up or down; which of the
2^(N-1) equilibria a plain Newton solve lands on used to depend on rounding (another OpenBLAS
kernel set gave another branch). form_rest starts inside the requested branch's well (a designed
imperfection), settles, and checks the branch by the sign of each bay's mid-bay offset.
"""

import numpy as np
import pytest

from physics.errors import FormationError
from physics.fin import Fin, FinSpec

PATTERN = (1, -1, 1, -1)


@pytest.fixture(scope="module")
def fin():
    return Fin(FinSpec(n_radial=5, n_per_bay=2, rest_buckles=PATTERN))


@pytest.fixture(scope="module")
def formed(fin):
    return fin.form_rest()


def test_formed_fin_is_on_the_requested_branch(fin, formed):
    offsets = fin.buckle_offsets(formed)
    assert tuple(int(np.sign(o)) for o in offsets) == PATTERN
    # Each bay holds its share of the excess outer length: a half-sine of the ruled surface's
    # rest_bulge_angle() reaches w sin(beta) = 25.9 mm at mid-bay; the equilibrium stays within
    # 20 % of that (measured 24.7-26.1 mm on this mesh).
    expected = fin.spec.width * np.sin(fin.rest_bulge_angle())
    assert np.all(np.abs(np.abs(offsets) - expected) <= 0.2 * expected), (offsets, expected)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_off_perturbed_guesses_form_the_same_fin(fin, formed, seed):
    # Relative 1e-12 noise on every coordinate of the start guess (round-off level): the same
    # branch and the same state. Tolerance 1e-10 m/-: the Newton solve stops at rtol 1e-8 of the
    # forces, measured differences 6e-15..9e-15.
    guess = fin.rest_guess()
    guess = guess * (1.0 + 1e-12 * np.random.default_rng(seed).standard_normal(guess.size))
    q = fin.form_rest(guess=guess)
    assert tuple(int(np.sign(o)) for o in fin.buckle_offsets(q)) == PATTERN
    assert np.max(np.abs(q - formed)) <= 1e-10


def test_form_at_amplitude_zero_is_the_rest_form(fin, formed):
    assert np.array_equal(fin.form(0.0), formed)


def test_a_branch_the_rig_cannot_hold_raises():
    # Twenty times gravity on a soft fin: bays asked to buckle up sag down.
    fin = Fin(FinSpec(n_radial=5, n_per_bay=2, gravity=200.0, shear_modulus=2e5, rest_buckles=(1, 1, 1, 1)))
    with pytest.raises(FormationError) as err:
        fin.form_rest()
    assert err.value.requested == (1, 1, 1, 1) and err.value.found == (-1, -1, -1, -1)
    assert "bay(s) [1, 2, 3, 4]" in str(err.value)


@pytest.mark.parametrize("bad", [(1, -1, 1), (1, 0, 1, -1), (2, -1, 1, -1)])
def test_rest_buckles_must_be_one_sign_per_bay(bad):
    with pytest.raises(ValueError, match="rest_buckles"):
        FinSpec(rest_buckles=bad)
