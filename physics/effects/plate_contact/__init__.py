"""Plate-plate frictional contact: slave points of one plate against the curved surface of a
master plate (docs/formulation.md, eq. (7.6); docs/contact.md; Wriggers, Computational Contact
Mechanics, ch. 4 and 5 for the node-to-surface formulation).

Slave points: points linear in a body's coordinates (`physics.effects.contact.SlavePoints`; by
default the slave plate's nodes), each with a gap offset of half the slave's thickness plus half
the master's (the contact is between the two faces) and a tributary area.

Master: the ANCF surface r(x, y) = S(x, y) e of a plate, in its shared material frame (x, y).

Per slave point x_s and per evaluation:
  1. candidate search: a uniform grid over padded bounding boxes of the master elements (7 surface
     samples per element: vertices, edge midpoints, centroid), rebuilt at every evaluation, so
     search and projection cost O(E + P) instead of O(E P) (benchmarks/bench_plate_contact.py);
  2. closest-point projection: Newton on phi(xi) = 1/2 |r(xi) - x_s|^2 over the material point xi
     (full Hessian, Gauss-Newton when it is not positive definite), walking to the neighbour
     element across the edge the iterate leaves by (all elements share the material frame, so xi
     is kept); leaving across a boundary edge clamps to it, and a point whose projection stays
     outside the master is free; a point whose iterate bounces across one edge (a kink of the
     non-conforming surface) is projected on that edge;
  3. gap along the master's unit normal n = side (r_x x r_y)/|r_x x r_y| at the projection:
     g = n.(x_s - r(xi*)) - offset (< 0 penetrates); side = +1: slaves on the side r_x x r_y
     points to, -1: the other side; a point deeper than `max_penetration` is taken as passed
     through and free;
  4. the shared point law (physics.effects.friction.point_law): penalty normal force, Coulomb
     friction by return mapping against the stick anchor, a material point of the master
     (element, area coordinates) that moves with the master. The relative velocity is the slave's
     minus the master's material velocity at xi*.
The reaction -F acts on the master at xi*: Q_master = -S(xi*)^T F.

The anchor is evaluated with the contact element's interpolation at the anchor's material
coordinates (extrapolated when the anchor lies across an edge of the contact element, which
happens only within the elastic slip distance mu f_N / k_T of an edge: Specht's element is C0,
so both interpolations agree there up to a term quadratic in that distance). Force and tangent
then involve only the slave point's coordinates and the contact element's 27 coordinates.

Tangent (consistent): exact derivatives of the force on the slave point and of the reaction with
respect to the slave point's coordinates and the contact element's 27 coordinates: the gap (the
closest-point property removes the projection's motion from it), the tangential slip measured on
the surface, x_rel = r(xi*) - S(xi_a) e (foot point minus anchor), the relative velocity, the
motion of the contact point xi* (implicit derivative of the projection's optimality condition,
H dxi = -dR) in the reaction's shape functions, the foot point and the master velocity, and the
rotation of the normal n (in f_N n, in the tangential projector I - n n^T, and in the gap rate),
with the stick or slip branch of the return map. Not differentiated: a point projected on an edge
(EDGE: xi* constrained, its motion left out) and a point entering contact without a previous
projection (its anchor is put at xi* itself, so x_rel = 0 for that step). Newton then converges
quadratically (tests/physics/test_plate_contact.py: the tangent against central differences to
1e-6 of its largest entry; residual histories of a step on a flexible, free master).

Tangent coupling in the scene's fixed sparse pattern: blocks (slave point, its coordinates)
always; when the master has unknowns also blocks (slave point, master element) for every pair
(`tangent_reach=None`) or for pairs within `tangent_reach` in the scene's reference
configuration. A contact in an element outside the point's pairs keeps its exact force and the
slave part of its tangent and drops the cross terms (counted in the 'tangent_misses' measurement
of the last tangent evaluation). Dropping them costs Newton its convergence on a free master (in
the test set-up: ~10 iterations per step and repeated step cuts instead of 3 iterations), so
keep the reach above the distance a point slides during a run.

History (stick anchors, states, last projections as warm starts) lives in the state's extras
under "contact/<name>", committed after each converged step like GroundContact's.

Modules: surface (shape functions and surface data at one material point), search_grid (the
candidate grid), projection (the closest-point projection), kernel (forces, reactions and
tangent of a slave set; slip anchors), effect (the PlateContact effect and its history).
"""

from physics.effects.plate_contact.effect import PlateContact, PlateContactHistory
from physics.effects.plate_contact.projection import EDGE, INSIDE, NOT_CONVERGED, OUTSIDE

__all__ = ["EDGE", "INSIDE", "NOT_CONVERGED", "OUTSIDE", "PlateContact", "PlateContactHistory"]
