"""Feedback control of lift (the paper's section IV.C): PID and LQG designed on a linear plant
(the ROM's ``control.StateSpace``), analysed by their closed-loop transfer functions, and run as
discrete state-space laws inside the C++ loops (``dewing::control::StateSpaceController``).

SI units: time in s, the command in V^2, St = f c / V_inf. See docs/control.md.
"""

from .analysis import (
    ClosedLoop,
    FrequencyResponse,
    GainSweep,
    closed_loop,
    gain_sweep,
    stability_limit,
    strouhal,
)
from .design import (
    LQG,
    PAPER_Q_INTEGRAL,
    PAPER_Q_INTEGRAL_SWEEP,
    PID,
    check_reference,
    low_pass,
    paper_q_states,
    reachable_lift,
)
from .law import DiscreteLaw
from .references import sine_reference, step_reference
from .units import (
    PAPER_CHORD,
    PAPER_THICKNESS,
    PAPER_VELOCITY,
    V_MAX,
    field_squared_to_voltage_squared,
    voltage_squared_to_field_squared,
)

__all__ = [
    "LQG",
    "PAPER_CHORD",
    "PAPER_Q_INTEGRAL",
    "PAPER_Q_INTEGRAL_SWEEP",
    "PAPER_THICKNESS",
    "PAPER_VELOCITY",
    "PID",
    "V_MAX",
    "ClosedLoop",
    "DiscreteLaw",
    "FrequencyResponse",
    "GainSweep",
    "check_reference",
    "closed_loop",
    "field_squared_to_voltage_squared",
    "gain_sweep",
    "low_pass",
    "paper_q_states",
    "reachable_lift",
    "sine_reference",
    "stability_limit",
    "step_reference",
    "strouhal",
    "voltage_squared_to_field_squared",
]
