"""Case modules; importing this package registers every case (in this order)."""

from physics.validation.cases import plate  # noqa: F401
