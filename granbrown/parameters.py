"""The validated physical parameters of one tracer-in-gas system (docs/theory.md §1)."""
from __future__ import annotations

from dataclasses import dataclass, asdict

from .errors import ParameterError
from .validation import in_range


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
        set_("mass_ratio", in_range("mass_ratio", self.mass_ratio, 0.0, None, low_open=True))
        set_("alpha", in_range("alpha", self.alpha, 0.0, 1.0))
        set_("alpha_g", in_range("alpha_g", self.alpha_g, 0.0, 1.0, low_open=True))
        set_("size_ratio", in_range("size_ratio", self.size_ratio, 0.0, None, low_open=True))
        set_("solid_fraction", in_range("solid_fraction", self.solid_fraction, 0.0, 1.0, high_open=True))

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
