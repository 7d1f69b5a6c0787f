"""dewing: electro-aeromechanics, model reduction and feedback control of dielectric-elastomer
membrane wings (after Buoso & Palacios, *On-demand aerodynamics in integrally actuated membranes
with feedback control*).

SI units throughout. The structural model of the paper's section II.A::

    import dewing
    membrane = dewing.Membrane()                    # the paper's reference membrane
    model = dewing.StructuralModel(membrane)
    state = model.solve_static(pressure_jump=0.5, voltage=250.0)
    modes = model.modes(3, voltage=250.0)
"""

from . import fv  # the flow solver (issue 3)
from .fv import FlowConditions, FlowSolver
from .errors import ConvergenceError, DewingError, InstabilityError
from .materials import GentMaterial
from .fe import Membrane, Modes, StaticState, StructuralModel, TimeHistory, TimeStepper
from . import io, plots, time
from . import fsi, signals
from .fsi import CoupledModel
from . import control  # feedback control of lift (issue 10)

__version__ = "0.1.0"

__all__ = [
    "fv",
    "io",
    "plots",
    "time",
    "fsi",
    "signals",
    "control",
    "CoupledModel",
    "ConvergenceError",
    "DewingError",
    "FlowConditions",
    "FlowSolver",
    "GentMaterial",
    "InstabilityError",
    "Membrane",
    "Modes",
    "StaticState",
    "StructuralModel",
    "TimeHistory",
    "TimeStepper",
]
