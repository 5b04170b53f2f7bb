"""Hard contact cases stay numerically stable.

Each case completes without NaN, with bounded energy and with bounded stick/slip switching
(adaptive steps allowed). Runs are short and on a coarse fin (the cases probe robustness, not
accuracy). Bounds:
- kinetic energy of the fin <= 10 x 1/2 m (A omega w)^2, ten times that of the whole fin moving at
  the rays' outer-edge speed (a plate that flaps or is flung by contact would exceed it);
- switching: the number of points changing state per accepted step, averaged over the run, stays
  below the number of points that are in contact at all (no cycling every step), and fewer than
  half of the attempted steps are rejected.
"""

import math

import numpy as np
import pytest

from physics.bodies.plate import Plate
from physics.effects.contact import GroundContact, Plane, plate_nodes
from physics.effects.base import EvaluationContext
from physics.effects.loads import Gravity
from physics.effects.material_damping import KelvinVoigtDamping
from physics.errors import ConvergenceError
from physics.fin import Fin, FinSpec
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.materials import NeoHookean
from physics.mesh import rectangle_mesh
from physics.scene import Scene

pytestmark = pytest.mark.slow  # minutes on a loaded 2-core machine: not in the fast subset

COARSE = dict(n_per_bay=2, n_radial=5)  # the 0.06 m chuck ends on a node


def _crawl(t_end, mu=0.6, penalty=1e7, base_drop=0.0, amplitude=30.0, frequency=1.0, h=5e-3):
    """Run the coarse fin on the ground; returns (fin, contact, integrator, stats dict)."""
    spec = FinSpec(**COARSE, amplitude=amplitude, frequency=frequency, ramp_periods=0.5, base_height=0.045 - base_drop)
    made = {}

    def contact(fin):
        made["c"] = GroundContact(Plane(), plate_nodes(fin.plate), penalty, mu_s=mu, name="ground")
        return made["c"]

    fin = Fin(spec, extra_effects=[contact, lambda fin: KelvinVoigtDamping(fin.plate, 0.01)])
    c = made["c"]
    integ = GeneralizedAlpha(fin.scene, IntegratorSettings(rho_inf=0.8, h_max=h, h_min=1e-7, rtol=1e-6, atol=1e-8, newton="modified"))
    state = integ.initial_state(q=fin.form(0.0), extras=fin.initial_extras(), h=h)
    rec = {"ke": [], "switches": [], "ever": np.zeros(c.n_points, dtype=bool), "prev": state.extras[c.history_key].state}

    def on_step(s):
        st = s.extras[c.history_key].state
        assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.v))
        rec["ke"].append(fin.scene.kinetic_energy(s.v))
        rec["switches"].append(int(np.count_nonzero(st != rec["prev"])))
        rec["ever"] |= st != 0
        rec["prev"] = st

    integ.advance(state, t_end, on_step=on_step)
    omega = 2 * math.pi * frequency
    ke_bound = 10 * 0.5 * fin.plate.mass * (math.radians(amplitude) * omega * spec.width) ** 2
    return fin, c, integ, rec, ke_bound


def _check(integ, rec, ke_bound):
    assert max(rec["ke"]) <= ke_bound, (max(rec["ke"]), ke_bound)
    assert rec["ever"].any(), "the case never touched the ground"
    assert np.mean(rec["switches"]) < rec["ever"].sum(), (np.mean(rec["switches"]), rec["ever"].sum())
    assert integ.stats.rejected < 0.5 * (integ.stats.steps + integ.stats.rejected)


@pytest.mark.parametrize(
    "label, kwargs",
    [
        ("mu = 2.0", dict(mu=2.0)),
        ("penalty 1e9 N/m^3", dict(penalty=1e9)),
        ("base 10 mm lower", dict(base_drop=0.010)),
        ("45 deg at 3 Hz", dict(amplitude=45.0, frequency=3.0, h=2e-3)),
    ],
)
def test_hard_fin_contact_cases_complete(label, kwargs):
    """1 s at 1 Hz (0.5 s ramp, then half a period of crawling), or 2/3 s (2 periods) at 3 Hz:
    completes with bounded energy and switching."""
    t_end = 2.0 / 3.0 if kwargs.get("frequency", 1.0) > 1.0 else 1.0
    try:
        fin, c, integ, rec, bound = _crawl(t_end, **kwargs)
    except ConvergenceError as exc:  # allowed only with a message saying what failed
        pytest.fail(f"{label}: raised ConvergenceError ({exc}); the case should complete")
    _check(integ, rec, bound)


def test_plate_dropped_flat_from_5_cm_lands_and_settles():
    """A 0.1 m square rubber plate dropped flat from 5 cm: lands (contact), never gains energy
    (kinetic + strain + gravity + penalty energy <= the initial one + 1 % of m g h), ends nearly at rest
    (kinetic energy < 1 % of m g h after 0.3 s) and on the ground (mid-surface at h/2 within 0.1 mm)."""
    plate = Plate(rectangle_mesh(0.1, 0.1, 3, 3, "crossed"), NeoHookean(5e5), 0.002, 1200.0, "gauss3")
    gravity = Gravity([plate])
    # Rubber on the ground does not bounce elastically: normal damping at half the critical value
    # of the plate's face on the penalty, c = 2 zeta sqrt(k_N rho h) per unit area. (Undamped, the
    # 1.5 ms penalty impact is resolved by 1.5 steps of 1 ms and the rebound gains 12 % of the
    # impact energy: measured, and why the damping is part of this case.)
    damping = 2 * 0.5 * math.sqrt(1e7 * plate.density * plate.thickness)
    contact = GroundContact(Plane(), plate_nodes(plate), 1e7, mu_s=0.6, normal_damping=damping)
    scene = Scene([plate], [gravity, contact, KelvinVoigtDamping(plate, 0.01)])
    q = scene.reference.copy()
    drop = 0.05
    q[2::9] = 0.5 * plate.thickness + drop
    integ = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=1e-3, h_min=1e-8, rtol=1e-6, atol=1e-9))
    state = integ.initial_state(q=q, h=1e-3)
    mgh = plate.mass * 9.81 * drop

    def energy(s):
        ctx = EvaluationContext(scene, s.q, s.v, s.t, 1.0, s.extras)
        return scene.kinetic_energy(s.v) + scene.evaluate(ctx, False).strain_energy + gravity.potential_energy(ctx) + contact.potential_energy(ctx)

    e0 = energy(state)
    worst = [0.0]
    touched = [False]

    def on_step(s):
        assert np.all(np.isfinite(s.q))
        worst[0] = max(worst[0], energy(s) - e0)
        touched[0] |= bool(np.any(s.extras[contact.history_key].state != 0))

    end = integ.advance(state, math.sqrt(2 * drop / 9.81) + 0.3, on_step=on_step)
    assert touched[0]
    # Total energy includes the penalty springs' elastic energy; 1 % of m g h for the integrator.
    assert worst[0] <= 0.01 * mgh, (worst[0], mgh)
    assert scene.kinetic_energy(end.v) < 0.01 * mgh
    assert np.max(np.abs(end.q[2::9] - 0.5 * plate.thickness)) < 1e-4
