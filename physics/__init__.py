"""fufgym's physics: nonlinear flexible multibody dynamics of ANCF thin plates (numpy, scipy, numba).

Knows nothing about reinforcement learning. The public API:

    mesh          rectangle_mesh, annular_sector_mesh, slit_annulus_mesh, mesh_from_arrays, Mesh
    materials     SaintVenantKirchhoff, NeoHookean, MooneyRivlin
    bodies        Plate
    supports      Clamp, Pin, Fix, Prescribe (POSITION, SLOPE_X, SLOPE_Y coordinate groups)
    effects       NodalForce, LineLoad, SurfaceLoad, Gravity
    scene         Scene
    statics       solve_static, NewtonSettings, StaticSolution
    dynamics      GeneralizedAlpha, IntegratorSettings, State
    rigid bodies  ReferenceNode, PointMass, Tie
    more effects  SpringDamper, MassDamping, KelvinVoigtDamping, RayleighDamping
    the fin       physics.fin.Fin, FinSpec; physics.rays.RayKinematics, RayCommands
    errors        PhysicsError, ConvergenceError, SingularSystemError, NonFiniteStateError, FormationError

Nothing is compiled at import: numba kernels compile (or load from the cache) on first use. The
cache lives in a directory per version of the source (physics.kernel_cache), set up first.
"""

from physics import kernel_cache

kernel_cache.configure()


from physics.bodies.plate import ElementFailureError, Plate
from physics.bodies.reference_node import PointMass, ReferenceNode
from physics.effects.material_damping import KelvinVoigtDamping, RayleighDamping
from physics.effects.springs import MassDamping, SpringDamper
from physics.integrators.generalized_alpha import GeneralizedAlpha, IntegratorSettings, State
from physics.ties import Tie
from physics.boundary import POSITION, SLOPE_X, SLOPE_Y, Clamp, Fix, Pin, Prescribe, PrescribeRotation, Support
from physics.effects.base import Effect, EvaluationContext
from physics.effects.loads import Gravity, LineLoad, NodalForce, SurfaceLoad
from physics.effects.moments import EdgeMoment, NodalMoment
from physics.elements.quadrature import RULE_NAMES as QUADRATURE_RULES
from physics.errors import ConvergenceError, FormationError, NonFiniteStateError, PhysicsError, SingularSystemError
from physics.materials import MooneyRivlin, NeoHookean, SaintVenantKirchhoff
from physics.mesh import Mesh, annular_sector_mesh, mesh_from_arrays, rectangle_mesh, slit_annulus_mesh
from physics.scene import ConstraintConflictError, Scene
from physics.solvers.static import NewtonSettings, StaticSolution, StaticState, solve_static

__all__ = [
    "GeneralizedAlpha",
    "IntegratorSettings",
    "KelvinVoigtDamping",
    "MassDamping",
    "RayleighDamping",
    "PointMass",
    "ReferenceNode",
    "SpringDamper",
    "State",
    "Tie",
    "QUADRATURE_RULES",
    "POSITION",
    "SLOPE_X",
    "SLOPE_Y",
    "Clamp",
    "ConstraintConflictError",
    "ConvergenceError",
    "EdgeMoment",
    "Effect",
    "ElementFailureError",
    "EvaluationContext",
    "Fix",
    "Gravity",
    "LineLoad",
    "Mesh",
    "MooneyRivlin",
    "NeoHookean",
    "NewtonSettings",
    "NodalForce",
    "NodalMoment",
    "NonFiniteStateError",
    "PhysicsError",
    "Pin",
    "Plate",
    "Prescribe",
    "PrescribeRotation",
    "SaintVenantKirchhoff",
    "Scene",
    "SingularSystemError",
    "FormationError",
    "StaticSolution",
    "StaticState",
    "Support",
    "SurfaceLoad",
    "annular_sector_mesh",
    "mesh_from_arrays",
    "rectangle_mesh",
    "slit_annulus_mesh",
    "solve_static",
]
