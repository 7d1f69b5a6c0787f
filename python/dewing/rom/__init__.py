"""Reduced-order models of the actuated membrane wing (the paper's section III), identified
from full-order data, and their linear analysis (section IV.A-B).

* :func:`pod` - proper orthogonal decomposition with the energy criterion (99.95 %).
* :class:`StructureBasedROM` - Eqs. 3-5: POD of the displacements, C*, K*, G*, Gamma.
* :class:`StringModel` - the string finite-element model of Eqs. 6 and 8.
* :class:`AeroelasticROM` - Eqs. 9-12: string modes, POD of the pressure jump, A_p, B_a, C_v,
  D_d, the monolithic Omega, Sigma; Cl and pressure taps as outputs; the nonlinear ROM with
  the stiffness of Eq. 6 updated from V(t).
* :class:`LinearSystem` - any of them (or any state space) as a C++ stepper of the time layer.

This package depends on the time layer only, never on the structural or flow solvers: it
takes their histories as arrays (one snapshot per column, SI units).
"""

from ._lstsq import LeastSquaresFit, regularized_lstsq
from .aeroelastic import PROJECTIONS, AeroelasticROM
from .linear_system import V2_LIMITS, V_MAX, BilinearSystem, LinearSystem
from .pod import DEFAULT_ENERGY, POD, pod
from .statespace import Controllability, FrequencyResponse, ModalTable, StateSpaceROM
from .string_model import StringModel, StringModes
from .structure_based import StructureBasedROM

__all__ = [
    "DEFAULT_ENERGY",
    "POD",
    "PROJECTIONS",
    "V2_LIMITS",
    "V_MAX",
    "AeroelasticROM",
    "BilinearSystem",
    "Controllability",
    "FrequencyResponse",
    "LeastSquaresFit",
    "LinearSystem",
    "ModalTable",
    "StateSpaceROM",
    "StringModel",
    "StringModes",
    "StructureBasedROM",
    "pod",
    "regularized_lstsq",
]
