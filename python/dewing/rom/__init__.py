"""Reduced-order models of the actuated membrane wing (the paper's section III), identified
from full-order data, and their linear analysis (section IV.A-B).

* :func:`pod` - proper orthogonal decomposition with the energy criterion (99.95 %).
* :class:`StructureBasedROM` - Eqs. 3-5: POD of the displacements, C*, K*, G*, Gamma.
* :class:`StringModel` - the string finite-element model of Eqs. 6 and 8.
* :class:`AeroelasticROM` - Eqs. 9-12: string modes, POD of the pressure jump, A_p, B_a, C_v,
  D_d, the monolithic Omega, Sigma; Cl and pressure taps as outputs; the nonlinear ROM with
  the stiffness of Eq. 6 updated from V(t).
* :class:`LinearSystem`, :class:`BilinearSystem` - any of them (or any state space) as a C++
  stepper of the time layer (exact zero-order hold).
* :mod:`~dewing.rom.baselines` - ERA and operator inference (opinf) on the same data.
* :func:`history_arrays`, :func:`string_from_structure` - a coupled history (any object with
  the attributes of ``dewing.fsi.CoupledHistory``) as these arrays.

This package depends on the time layer only, never on the structural or flow solvers: it
takes their histories as arrays (one snapshot per column, SI units).
"""

from . import baselines  # noqa: F401 - the module dewing.rom.baselines
from ._lstsq import LeastSquaresFit, regularized_lstsq
from .aeroelastic import PROJECTIONS, AeroelasticROM
from .amplitude_study import AmplitudeStudy, amplitude_study
from .data import history_arrays, nodal_electrode, string_from_structure
from .linear_system import V2_LIMITS, V_MAX, BilinearSystem, LinearSystem
from .pod import DEFAULT_ENERGY, POD, pod
from .statespace import (PHI_UNITS, Controllability, FrequencyResponse, ModalTable,
                         StateSpaceROM, phi_scale)
from .string_model import StringModel, StringModes
from .structure_based import StructureBasedROM

__all__ = [
    "DEFAULT_ENERGY",
    "POD",
    "PHI_UNITS",
    "PROJECTIONS",
    "V2_LIMITS",
    "V_MAX",
    "AeroelasticROM",
    "AmplitudeStudy",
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
    "amplitude_study",
    "history_arrays",
    "nodal_electrode",
    "phi_scale",
    "pod",
    "regularized_lstsq",
    "string_from_structure",
]
