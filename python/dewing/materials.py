"""Constitutive model of the dielectric elastomer (paper, section II.A)."""

from dataclasses import dataclass

from . import _core
from ._validate import positive

__all__ = ["GentMaterial", "VACUUM_PERMITTIVITY"]

#: Vacuum permittivity epsilon_0 (F/m).
VACUUM_PERMITTIVITY = _core.materials.VACUUM_PERMITTIVITY
#: The largest actuation voltage (V): the paper's V_max (section IV.C), within the validity of
#: the electromechanical material model. The actuators of the ROMs and the controllers hold
#: 0 <= V^2 <= V_MAX^2.
V_MAX = 500.0


@dataclass(frozen=True)
class GentMaterial:
    """Nearly incompressible Gent dielectric elastomer.

    Energy per unit reference volume: ``W = -(mu*jm/2) ln(1 - (I1bar-3)/jm) + bulk*(J-1)**2``
    (the paper's Eq. 1 and ``U = K (J-1)^2`` exactly as written, so the small-strain bulk
    modulus is ``2*bulk``), plus the Maxwell stress of Eq. 2 with permittivity
    ``eps_r * epsilon_0``.

    Parameters
    ----------
    mu : float
        Shear modulus (Pa). Default 20 kPa (VHB 4905 fit of the paper).
    jm : float
        Gent limiting-stretch constant (-). Default 100.
    bulk : float
        K of the volumetric penalty (Pa). Default 3.8e8.
    eps_r : float
        Relative permittivity (-). Default 2.7.
    density : float
        Reference mass density (kg/m^3). Default 960, the VHB 4905 datasheet value (the paper
        gives none).
    """

    mu: float = 20.0e3
    jm: float = 100.0
    bulk: float = 3.8e8
    eps_r: float = 2.7
    density: float = 960.0

    def __post_init__(self):
        for name in ("mu", "jm", "bulk", "eps_r", "density"):
            object.__setattr__(self, name, positive(getattr(self, name), name))

    @property
    def permittivity(self):
        """Absolute permittivity epsilon = eps_r * epsilon_0 (F/m)."""
        return self.eps_r * VACUUM_PERMITTIVITY

    def _to_core(self):
        m = _core.materials.GentMaterial()
        m.mu, m.jm, m.bulk, m.eps_r, m.density = (
            self.mu, self.jm, self.bulk, self.eps_r, self.density)
        return m
