"""The rig's unknown parameters: each with its assumed value, its physically plausible range and
the source of both.

The paper gives the fin's base line (L0 = 0.4 m), its five rays, that it is rubber, and the crawl
figures of fufgym.calibration.paper; its table of dimensions and material was not available. Every
other value of the rig is one of these parameters. The calibration fits as few of them as the
paper's figures identify and keeps the rest at their assumed values; a range is never widened to
force a match.

Rubber stiffness: Gent's relation between Shore A hardness s and Young's modulus,
E [MPa] = 0.0981 (56 + 7.66 s) / (0.137505 (254 - 2.54 s)) (A. N. Gent, Trans. Inst. Rubber Ind.
34 (1958) 46), gives E = 1.15, 2.47, 5.54 MPa at Shore 30A, 50A, 70A, the span of the soft
rubbers fins are cut from; incompressible: G = E / 3 = 0.38, 0.82, 1.85 MPa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def gent_shear_modulus(shore_a: float) -> float:
    """Shear modulus [Pa] of an incompressible rubber of Shore A hardness `shore_a` (Gent 1958)."""
    youngs_mpa = 0.0981 * (56.0 + 7.66 * shore_a) / (0.137505 * (254.0 - 2.54 * shore_a))
    return youngs_mpa * 1e6 / 3.0


@dataclass(frozen=True)
class Parameter:
    """One unknown of the rig.

    Attributes:
        name: the SceneConfig field (or "frequency", the gait's, a FinSpec field).
        assumed: the value used when the parameter is not fitted.
        low, high: the physically plausible range (fits stay inside it).
        unit: for tables; scale: multiply by it for display in that unit.
        source: where the assumed value and the range come from.
        log: vary it on a logarithmic scale (stiffnesses, thicknesses).
    """

    name: str
    assumed: float
    low: float
    high: float
    unit: str
    scale: float
    source: str
    log: bool = False

    def __post_init__(self) -> None:
        if not self.low <= self.assumed <= self.high:
            raise ValueError(f"{self.name}: assumed value {self.assumed} outside its range [{self.low}, {self.high}]")

    def clip(self, value: float) -> float:
        return min(max(float(value), self.low), self.high)

    def to_unit(self, value: float) -> float:
        """value in [0, 1] across the range (logarithmic for log parameters)."""
        if self.log:
            return (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (value - self.low) / (self.high - self.low)

    def from_unit(self, u: float) -> float:
        if self.log:
            return math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)


PARAMETERS: dict[str, Parameter] = {
    p.name: p
    for p in (
        Parameter(
            "base_height", 0.045, 0.020, 0.050, "mm", 1e3,
            "assumed 45 mm in the light-touch scene; the paper presses the fin by lowering the base, so any height "
            "at which the fin reaches the ground is plausible, down to where the rigid chuck's face would press into "
            "the ground at the paper's 30 deg (base_height >= chuck_length sin 30 deg + thickness / 2)",
        ),
        Parameter(
            "shear_modulus", gent_shear_modulus(50.0), gent_shear_modulus(30.0), gent_shear_modulus(70.0), "MPa", 1e-6,
            "rubber of Shore 30A to 70A by Gent's relation (0.38-1.85 MPa), assumed 50A (0.82 MPa)", log=True,
        ),
        Parameter(
            "thickness", 0.002, 0.001, 0.004, "mm", 1e3,
            "not in the available text; fins of this size are cut from 1-4 mm rubber sheet, assumed 2 mm", log=True,
        ),
        Parameter(
            "density", 1200.0, 1000.0, 1300.0, "kg/m^3", 1.0,
            "rubber compounds: natural rubber ~1000, silicone 1100-1250, filled compounds up to 1300; assumed 1200",
        ),
        Parameter(
            "chuck_length", 0.06, 0.04, 0.08, "mm", 1e3,
            "the rigid part of each ray from the inner edge; assumed 0.6 of the 0.1 m width, the rest of the fin "
            "free and flexible (20-60 mm free)",
        ),
        Parameter(
            "design_amplitude_deg", 30.0, 20.0, 40.0, "deg", 1.0,
            "the sector is cut to fit a one-wave ray pose of this amplitude, which sets the sector angle (34.9 deg at "
            "30 deg) and the outer edge's length; assumed the paper's gait amplitude, 30 deg (the fin cut to its wave); "
            "20-40 deg gives an outer edge 7 % shorter to 9 % longer than the 30 deg wave needs",
        ),
        Parameter(
            "width", 0.1, 0.08, 0.12, "mm", 1e3,
            "fin width r_out - r_in; assumed a quarter of L0 = 0.4 m",
        ),
        Parameter(
            "friction", 0.6, 0.5, 1.0, "-", 1.0,
            "dry rubber on a hard floor (engineering tables: 0.5-1.0); assumed 0.6",
        ),
    )
}


def chuck_clearance(base_height: float, chuck_length: float, thickness: float, amplitude_deg: float = 45.0) -> float:
    """Height [m] of the rigid chuck's lowest face above the ground when its ray is at
    -amplitude_deg (negative: the chuck would be pressed into the ground)."""
    return base_height - chuck_length * math.sin(math.radians(amplitude_deg)) - 0.5 * thickness
