"""Free-stream conditions and the gas (its relations computed once, by the C++ GasModel)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import _core
from .._validate import bounded, finite, positive

__all__ = ["FlowConditions", "GAS_CONSTANT", "GAMMA", "PRANDTL", "gas_model"]

#: Air: specific gas constant R (J/(kg K)), ratio of specific heats and Prandtl number.
GAS_CONSTANT = 287.05
GAMMA = 1.4
PRANDTL = 0.72


def gas_model(viscosity: float = 0.0, reference_pressure: float = 0.0):
    """The C++ ideal gas (air) with the given viscosity (Pa s) and reference pressure (Pa)."""
    gas = _core.fv.GasModel()
    gas.gas_constant, gas.gamma, gas.prandtl = GAS_CONSTANT, GAMMA, PRANDTL
    gas.viscosity, gas.reference_pressure = viscosity, reference_pressure
    return gas


_AIR = gas_model()

#: Accepted ranges of the free-stream scalars (name, low, high, unit).
_RANGES = (("reynolds", 1e-6, 1e9, ""), ("velocity", 1e-9, 1e6, "m/s"),
           ("chord", 1e-9, 1e6, "m"), ("density", 1e-6, 1e6, "kg/m^3"),
           ("temperature", 1e-3, 1e6, "K"))
_MACH_MIN = 1e-6


@dataclass(frozen=True)
class FlowConditions:
    """Free-stream conditions of a flow.

    Parameters
    ----------
    reynolds : float
        Reynolds number rho V c / mu on the chord (-). Sets the viscosity.
    velocity : float
        Free-stream speed V (m/s).
    chord : float
        Reference length c (m): the chord, or the diameter of a cylinder.
    alpha_deg : float
        Flow angle to the x axis (degrees).
    density : float
        Free-stream density (kg/m^3). Default 1.225.
    temperature : float
        Free-stream temperature (K). Default 288.15. Ignored when ``mach`` is given.
    mach : float, optional
        When given, sets the speed of sound to V / mach (through the temperature), for
        studies of Mach-number dependence. The paper's case is M = V / 340 ~ 0.004.
    """

    reynolds: float
    velocity: float
    chord: float
    alpha_deg: float
    density: float = 1.225
    temperature: float = 288.15
    mach: Optional[float] = None

    def __post_init__(self):
        # Generous physical ranges: beyond them products such as rho V^2 c in the core's scales
        # overflow or underflow (1e300, 1e-300) and the solve would report NaN or a false
        # convergence.
        for name, low, high, unit in _RANGES:
            object.__setattr__(self, name, bounded(getattr(self, name), name, low, high, unit))
        object.__setattr__(self, "alpha_deg", finite(self.alpha_deg, "alpha_deg"))
        if self.mach is not None:
            m = positive(self.mach, "mach")
            if m >= 0.9:
                raise ValueError(f"mach must be below 0.9 (subsonic solver), got {self.mach!r}")
            if m < _MACH_MIN:
                raise ValueError(f"mach must be at least {_MACH_MIN:g} (below it the flow's "
                                 f"pressure differences fall under round-off), got {self.mach!r}")
            object.__setattr__(self, "mach", m)
            bounded(self.static_temperature, "the temperature V / mach gives", 1e-3, 1e6, "K")
        else:
            m = self.mach_number
            if not _MACH_MIN <= m < 0.9:
                raise ValueError(f"velocity {self.velocity!r} m/s at temperature "
                                 f"{self.temperature!r} K gives Mach {m:.3g}: it must lie in "
                                 f"[{_MACH_MIN:g}, 0.9) (subsonic solver); change the velocity "
                                 f"or give mach")

    @property
    def static_temperature(self) -> float:
        """Free-stream temperature (K), from ``mach`` when it is given."""
        if self.mach is None:
            return self.temperature
        a = self.velocity / self.mach
        return _AIR.temperature_of_sound_speed(a)

    @property
    def speed_of_sound(self) -> float:
        """Free-stream speed of sound (m/s)."""
        return _AIR.sound_speed(self.static_temperature)

    @property
    def mach_number(self) -> float:
        """Free-stream Mach number V / a (-)."""
        return self.velocity / self.speed_of_sound

    @property
    def viscosity(self) -> float:
        """Dynamic viscosity rho V c / Re (Pa s)."""
        return self.density * self.velocity * self.chord / self.reynolds

    @property
    def pressure(self) -> float:
        """Free-stream static pressure rho R T (Pa)."""
        return _AIR.pressure_of(self.density, self.static_temperature)

    @property
    def dynamic_pressure(self) -> float:
        """rho V^2 / 2 (Pa)."""
        return 0.5 * self.density * self.velocity**2

    @property
    def convective_time(self) -> float:
        """c / V (s)."""
        return self.chord / self.velocity

    def velocity_vector(self, alpha_deg: Optional[float] = None) -> np.ndarray:
        """Free-stream velocity (m/s) at ``alpha_deg`` (default: the conditions' angle)."""
        a = math.radians(self.alpha_deg if alpha_deg is None else alpha_deg)
        return self.velocity * np.array([math.cos(a), math.sin(a)])

    def free_stream_state(self, alpha_deg: Optional[float] = None) -> np.ndarray:
        """The solver's state ``(p - p_inf, u, v, T)`` of the free stream."""
        u = self.velocity_vector(alpha_deg)
        return np.array([0.0, u[0], u[1], self.static_temperature])


