"""Case modules; importing this package registers every case (in this order)."""

from physics.validation.cases import plate  # noqa: F401
from physics.validation.cases import fin  # noqa: F401
from physics.validation.cases import dynamics  # noqa: F401
from physics.validation.cases import contact  # noqa: F401
from physics.validation.cases import plate_contact  # noqa: F401
from physics.validation.cases import fluid  # noqa: F401
from physics.validation.cases import terrain  # noqa: F401
