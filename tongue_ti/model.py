"""TongueModel: the mesh, the vocal tract and the physical parameters, as frozen dataclasses.

Nothing here touches Taichi: a model is plain data that the simulator converts at the kernel
boundary.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from . import geometry


@dataclass(frozen=True)
class ModelParams:
    """Physical and numerical parameters of the tongue model.

    Units: moduli Pa, lengths mm, density kg/m^3, damping coefficients 1/s (alpha) and s (beta).
    """

    E_passive_pa: float = 12250.0  # paper §2.2.3
    E_max_pa: float = 100000.0  # paper §2.2.3
    nu: float = 0.49  # quasi-incompressible tissue (plane strain)
    thickness_mm: float = 30.0  # out-of-plane thickness (see README: calibration)
    density_kg_m3: float = 1040.0  # soft tissue, 1000-1050 kg/m^3
    rayleigh_alpha_per_s: float = 5.0  # mass-proportional damping
    rayleigh_beta_s: float = 2.0e-4  # stiffness-proportional damping
    floor_stiffness_n_per_mm: float = 50.0  # one-sided mouth-floor support (penalty)
    formulation: str = "corotational"  # or "linear" (strict small strain)

    def __post_init__(self):
        checks = {
            "E_passive_pa": (self.E_passive_pa, 0.0, None),
            "E_max_pa": (self.E_max_pa, self.E_passive_pa, None),
            "thickness_mm": (self.thickness_mm, 0.0, None),
            "density_kg_m3": (self.density_kg_m3, 0.0, None),
        }
        for name, (value, lo, hi) in checks.items():
            if not (value == value) or value <= lo or (hi is not None and value > hi):
                raise ValueError(f"{name}={value!r} must be a finite number > {lo}")
        if not (0.0 <= self.nu < 0.5):
            raise ValueError(f"nu={self.nu!r} must lie in [0, 0.5)")
        if self.rayleigh_alpha_per_s < 0 or self.rayleigh_beta_s < 0:
            raise ValueError("rayleigh_alpha_per_s and rayleigh_beta_s must be >= 0")
        if self.formulation not in ("corotational", "linear"):
            raise ValueError(
                f"formulation={self.formulation!r}: allowed values are 'corotational', 'linear'"
            )

    def replace(self, **changes) -> "ModelParams":
        unknown = sorted(set(changes) - set(self.__dataclass_fields__))
        if unknown:
            raise KeyError(
                f"unknown model parameter(s) {unknown}; valid: {sorted(self.__dataclass_fields__)}"
            )
        return replace(self, **changes)


@dataclass(frozen=True)
class TongueModel:
    """The default tongue: rest mesh, vocal-tract contours and parameters."""

    mesh: geometry.Mesh
    vocal_tract: geometry.VocalTract
    params: ModelParams = field(default_factory=ModelParams)

    @staticmethod
    def default() -> "TongueModel":
        return _default_model()

    def with_params(self, **changes) -> "TongueModel":
        return replace(self, params=self.params.replace(**changes))


@lru_cache(maxsize=1)
def _default_model() -> TongueModel:
    from . import geometry

    mesh, vocal_tract = geometry.load_default_geometry()
    return TongueModel(mesh=mesh, vocal_tract=vocal_tract)
