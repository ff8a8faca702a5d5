"""The validated physical parameters of one tracer-in-gas system (docs/theory.md §1)."""
from __future__ import annotations

from dataclasses import dataclass, asdict

import math

from .errors import ParameterError
from .validation import in_range

#: solid fraction of close packing: hexagonal disks π/(2√3), fcc spheres π/(3√2); no gas reaches it
CLOSE_PACKING = {2: math.pi / (2 * math.sqrt(3)), 3: math.pi / (3 * math.sqrt(2))}
#: solid fraction where the hard-particle fluid orders (2D: the hexatic phase near 0.70, 3D:
#: freezing at 0.494); beyond it the Enskog χ of the fluid is an extrapolation
FLUID_LIMIT = {2: 0.70, 3: 0.494}
#: largest mass ratio Δ and size ratio σ/σ_g: beyond, the collision rates overflow float64
#: (Δ = 10⁶ is a tracer a million times lighter than a gas particle)
MAX_MASS_RATIO = MAX_SIZE_RATIO = 1e6


@dataclass(frozen=True)
class Parameters:
    """Tracer and gas parameters in units m_g = σ_g = 1 (k_B = 1).

    dimension: 2 (disks) or 3 (spheres); mass_ratio: Δ = m_g/m; alpha: tracer–gas
    restitution; alpha_g: gas–gas restitution; size_ratio: σ/σ_g; solid_fraction: φ.
    """

    dimension: int
    mass_ratio: float
    alpha: float
    alpha_g: float
    size_ratio: float = 1.0
    solid_fraction: float = 0.0

    def __post_init__(self):
        d = self.dimension
        if isinstance(d, bool) or d not in (2, 3):
            raise ParameterError("dimension", "2 or 3", d)
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("dimension", int(d))
        set_("mass_ratio", in_range("mass_ratio", self.mass_ratio, 0.0, MAX_MASS_RATIO, low_open=True))
        set_("alpha", in_range("alpha", self.alpha, 0.0, 1.0))
        set_("alpha_g", in_range("alpha_g", self.alpha_g, 0.0, 1.0, low_open=True))
        set_("size_ratio", in_range("size_ratio", self.size_ratio, 0.0, MAX_SIZE_RATIO, low_open=True))
        phi = in_range("solid_fraction", self.solid_fraction, 0.0, 1.0, high_open=True)
        top = CLOSE_PACKING[self.dimension]
        if phi >= top:
            shape = "disks" if self.dimension == 2 else "spheres"
            raise ParameterError("solid_fraction", f"below close packing of {shape}, {top:.4f} in d = {self.dimension} "
                                 f"(and below {FLUID_LIMIT[self.dimension]:g} for a fluid)", phi)
        set_("solid_fraction", phi)

    # Derived symbols of docs/theory.md §1
    @property
    def a(self) -> float:
        return 0.5 * (1.0 + self.alpha)

    @property
    def mu(self) -> float:
        """μ = Δ/(1+Δ) = m_g/(m + m_g)."""
        return self.mass_ratio / (1.0 + self.mass_ratio)

    @property
    def contact_distance(self) -> float:
        """σ_0 = (σ + σ_g)/2 in units of σ_g."""
        return 0.5 * (1.0 + self.size_ratio)

    def to_dict(self) -> dict:
        return asdict(self)

    def replace(self, **changes) -> "Parameters":
        return Parameters(**{**self.to_dict(), **changes})
