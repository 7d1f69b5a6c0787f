"""The fluid model of the paper (section II.B): 2D laminar compressible Navier-Stokes equations
for an ideal gas, cell-centred finite volumes on unstructured meshes of quadrilaterals and
triangles, with an all-speed (low-Mach) flux, implicit pseudo-time iterations and BDF2 dual time
stepping on moving (ALE) meshes.

Conventions:

* SI units; forces and moments per metre of span.
* x runs along the free stream at zero incidence, y is up. The free stream comes at
  ``alpha_deg`` to the x axis (positive: from below, the usual angle of attack).
* Pressure coefficients use the free-stream static pressure and dynamic pressure
  q = rho V^2 / 2; moments are about ``reference_point`` (default the quarter chord,
  ``(chord / 4, 0)``), positive nose up.
* The solver's state is one row ``(p - p_inf, u, v, T)`` per cell (Pa, m/s, m/s, K).

Example::

    import dewing
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0, mach=0.05)
    mesh = dewing.fv.cylinder_mesh(diameter=1.0, n_around=64, n_radial=48)
    solver = dewing.FlowSolver(mesh, cond, boundaries={"wall": "wall", "far_field": "far_field"})
    result = solver.solve_steady()
    print(result.cd)
"""

from .conditions import GAMMA, GAS_CONSTANT, PRANDTL, FlowConditions, gas_model
from .mesh import Mesh, read_mesh
from .meshes import CYLINDER_PRESETS, MEMBRANE_PRESETS, MEMBRANE_TOPOLOGIES, PRESET_CHORD, cylinder_mesh, membrane_mesh
from .results import FlowHistory, StepReport, SteadyResult, SurfaceData
from .solver import BOUNDARY_KINDS, LINEAR_SOLVERS, FlowSolver
from .io import write_vtk
from .dfg import (DFG_2D1_GEOMETRY, DFG_2D1_REFERENCE, dfg_inlet_profile, dfg_mesh,
                  dfg_pressure_difference, dfg_solver)

__all__ = [
    "FlowConditions",
    "Mesh",
    "FlowSolver",
    "SteadyResult",
    "StepReport",
    "FlowHistory",
    "SurfaceData",
    "BOUNDARY_KINDS",
    "membrane_mesh",
    "cylinder_mesh",
    "read_mesh",
    "write_vtk",
    "CYLINDER_PRESETS",
    "MEMBRANE_PRESETS",
    "MEMBRANE_TOPOLOGIES",
    "PRESET_CHORD",
    "LINEAR_SOLVERS",
    "GAS_CONSTANT",
    "GAMMA",
    "PRANDTL",
    "gas_model",
    "dfg_mesh",
    "dfg_inlet_profile",
    "dfg_solver",
    "dfg_pressure_difference",
    "DFG_2D1_REFERENCE",
    "DFG_2D1_GEOMETRY",
]
