"""Friction fields on the ground contact (physics.effects.terrain): the field itself, and the
contact with a field against the contact without one. The piecewise-exact slide across a patch
edge is the validation case friction-patch-slider (tests/physics/test_validation_cases.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics.bodies.reference_node import PointMass
from physics.effects.base import EvaluationContext
from physics.effects.contact import GroundContact, Plane, body_points
from physics.effects.loads import Gravity
from physics.effects.terrain import FrictionField, FrictionMode, FrictionPatch
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings
from physics.scene import Scene

G = 9.81
AREA = 0.01
PENALTY = 1e7


def test_patches_stack_later_on_top_and_strips_span_the_ground():
    field = FrictionField(
        (0.5, 0.4),
        (FrictionPatch(0.9, 0.8, x_min=0.0, x_max=1.0, y_min=0.0, y_max=1.0), FrictionPatch.strip_x(0.5, 2.0, 0.1)),
    )
    mu_s, mu_k = field.coefficients(np.array([[-1.0, 0.0], [0.25, 0.25], [0.75, 0.25], [1.5, -7.0], [2.0, 0.0]]))
    # default; first patch; the strip over the first patch; the strip outside the square; the strip's open upper bound.
    np.testing.assert_array_equal(mu_s, [0.5, 0.9, 0.1, 0.1, 0.5])
    np.testing.assert_array_equal(mu_k, [0.4, 0.8, 0.1, 0.1, 0.4])


def test_smooth_modes_scale_both_coefficients():
    field = FrictionField((0.6, 0.3), modes=(FrictionMode(0.2, lx=0.4), FrictionMode(-0.1, ly=1.0, phase=0.5)))
    xy = np.array([[0.1, 0.2], [0.35, -0.4]])
    scale = 1.0 + 0.2 * np.cos(2 * math.pi * xy[:, 0] / 0.4) - 0.1 * np.cos(2 * math.pi * xy[:, 1] / 1.0 + 0.5)
    mu_s, mu_k = field.coefficients(xy)
    np.testing.assert_allclose(mu_s, 0.6 * scale, rtol=1e-15)  # the formula of the module docstring, to round-off
    np.testing.assert_allclose(mu_k, 0.3 * scale, rtol=1e-15)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: FrictionPatch(0.3, 0.5), "exceeds mu_s"),
        (lambda: FrictionPatch(-0.1), ">= 0"),
        (lambda: FrictionPatch(float("nan")), "finite"),
        (lambda: FrictionPatch(0.3, x_min=1.0, x_max=0.0), "x_min < x_max"),
        (lambda: FrictionMode(0.1, lx=0.0), "non-zero"),
        (lambda: FrictionField(0.5, modes=(FrictionMode(0.6), FrictionMode(-0.5))), "sum to less than 1"),
        (lambda: FrictionField(0.5, patches=((0.0, 1.0),)), "FrictionPatch"),
        (lambda: FrictionField((0.5, 0.2, 0.1)), "mu_s or"),
        (lambda: FrictionField("high"), "number"),
    ],
)
def test_bad_fields_raise_clear_errors(make, message):
    with pytest.raises((ValueError, TypeError), match=message):
        make()


def _slider(field=None, mu=0.4, compiled=True):
    """A point mass launched at 1.5 m/s along +X on the floor, 0.6 s; (t, x, v, contact states)."""
    body = PointMass(1.0, position=(0.0, 0.0, -G / (PENALTY * AREA)), name="slider")
    c = 2.0 * math.sqrt(PENALTY * AREA) / AREA  # critical for 1 kg
    contact = GroundContact(Plane(), body_points(body, None, AREA), PENALTY, mu_s=mu, normal_damping=c, tangential_damping=c, friction_field=field)
    scene = Scene([body], [Gravity([body], (0.0, 0.0, -G)), contact])
    ga = GeneralizedAlpha(scene, IntegratorSettings(rho_inf=0.8, h_max=1e-3, h_min=1e-7, compiled_iterations=compiled))
    rows = []
    ga.advance(ga.initial_state(v=(1.5, 0.0, 0.0), h=1e-3), 0.6, on_step=lambda s: rows.append((s.t, *s.q, *s.v, int(s.extras["contact/ground"].state[0]))))
    return np.array(rows)


@pytest.mark.parametrize("compiled", [pytest.param(True, id="compiled core"), pytest.param(False, id="Python loop", marks=pytest.mark.slow)])
def test_a_uniform_field_is_bitwise_the_constant_coefficient(compiled):
    np.testing.assert_array_equal(_slider(FrictionField.uniform(0.4), compiled=compiled), _slider(None, mu=0.4, compiled=compiled))


@pytest.mark.slow
def test_the_field_follows_the_point_and_the_two_paths_agree():
    # A slippery strip from x = 0.1 m: the slider slows at 0.7 g, then at 0.1 g beyond the edge.
    field = FrictionField(0.7, (FrictionPatch.strip_x(0.1, math.inf, 0.1),))
    a, b = _slider(field, compiled=True), _slider(field, compiled=False)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)  # the same physics through both evaluation paths (m, m/s)
    t, x, v = a[:, 0], a[:, 1], a[:, 4]
    early, late = (t > 0.01) & (x < 0.09), x > 0.12
    assert -np.polyfit(t[early], v[early], 1)[0] == pytest.approx(0.7 * G, rel=1e-3)  # Coulomb deceleration mu g
    assert -np.polyfit(t[late & (v > 0.05)], v[late & (v > 0.05)], 1)[0] == pytest.approx(0.1 * G, rel=1e-3)


def test_the_contact_publishes_the_coefficients_it_will_use():
    body = PointMass(1.0, position=(0.3, 0.0, -G / (PENALTY * AREA)), name="m")
    field = FrictionField(0.3, (FrictionPatch.strip_x(0.2, 1.0, 0.9, 0.7),))
    contact = GroundContact(Plane(), body_points(body, None, AREA), PENALTY, friction_field=field)
    scene = Scene([body], [Gravity([body], (0.0, 0.0, -G)), contact])
    state = GeneralizedAlpha(scene, IntegratorSettings(h_max=1e-3)).initial_state(h=1e-3)
    m = contact.measurements(EvaluationContext(scene, state.q, state.v, state.t, 1.0, state.extras))
    assert (m["mu_s"].tolist(), m["mu_k"].tolist()) == ([0.9], [0.7])  # the point rests on the strip


def test_with_friction_replaces_the_default_and_keeps_the_patches():
    body = PointMass(1.0, name="m")
    contact = GroundContact(Plane(), body_points(body, None, AREA), friction_field=FrictionField(0.3, (FrictionPatch.strip_x(0.0, 1.0, 0.9),)))
    assert (contact.mu_s, contact.mu_k) == (0.3, 0.3)
    contact.with_friction(0.5, 0.4)
    assert contact.friction_field.default == (0.5, 0.4) and len(contact.friction_field.patches) == 1
    with pytest.raises(TypeError, match="FrictionField"):
        GroundContact(Plane(), body_points(body, None, AREA), friction_field={"mu": 0.5})
