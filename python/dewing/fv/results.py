"""Results of the flow solver: computed apart from plotting (``.plot()`` delegates to
``dewing.plots``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SteadyResult", "StepReport", "FlowHistory", "SurfaceData"]


@dataclass
class SteadyResult:
    """A converged steady flow: coefficients on the load walls and the convergence record."""

    cl: float
    cd: float
    cm: float
    iterations: int
    residual_history: np.ndarray
    converged: bool
    linear_iterations: int = 0
    #: Per pseudo-iteration (as ``residual_history``): its CFL number, GMRES iterations and
    #: GMRES's final relative residual (the continuation's record: where the CFL stopped
    #: growing and why).
    cfl_history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    linear_history: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    linear_residual_history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: Wall time (s) of the solve's phases: residuals (outside the Krylov solver), Jacobian
    #: assembly, preconditioner factorisation, Krylov solves (the operator included).
    seconds: dict = None


@dataclass
class StepReport:
    """One physical time step."""

    time: float
    iterations: int
    initial_residual: float
    final_residual: float
    cl: float
    cd: float
    cm: float
    #: GMRES iterations summed over the step's Newton iterations.
    linear_iterations: int = 0
    #: Scaled size of each Newton update (the measure ``tolerance`` applies to).
    updates: tuple = ()
    #: Wall time (s) of the step's phases: residuals, Jacobian assembly, preconditioner
    #: factorisation, Krylov solves.
    seconds: dict = None


@dataclass
class FlowHistory:
    """Coefficient histories of a run (one entry per step), time in s and in c/V units."""

    time: np.ndarray
    time_convective: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    iterations: np.ndarray

    def plot(self, ax=None, coefficients=("cl", "cd")):
        """The coefficients against t* (:func:`dewing.plots.flow_history_plot`)."""
        from ..plots import flow_history_plot

        return flow_history_plot(self, ax=ax, coefficients=coefficients)


@dataclass
class SurfaceData:
    """Wall distributions of one group, per face, in the group's face order."""

    centre: np.ndarray     # (n, 2) m
    normal: np.ndarray     # (n, 2) unit, out of the fluid into the body
    length: np.ndarray     # (n,) m
    pressure: np.ndarray   # (n,) p - p_inf (Pa)
    cp: np.ndarray         # (n,) (p - p_inf) / q
    shear: np.ndarray      # (n, 2) viscous traction on the body (Pa)
    cf: np.ndarray         # (n,) tangential skin friction / q, along the free stream's sense

    def plot(self, chord, ax=None, quantity="cp"):
        """-cp (or cf) against x / c (:func:`dewing.plots.surface_plot`)."""
        from ..plots import surface_plot

        return surface_plot(self, chord, ax=ax, quantity=quantity)


