"""Units of the actuation and the paper's reading of them (docs/control.md, "Units").

The ROM and the full-order model are linear in V^2 (the Maxwell stress is eps (V/h)^2), so the
controllers command V^2 in V^2. The paper quotes its PID gains (K_p = 5.4e13 "V^2",
K_i = 8e15 "V^2/s") and Fig. 3's forcing ("Phi in 10^12 V^2") in numbers that only make sense
as the squared field (V/h)^2 in (V/m)^2: 250 V across h = 0.05 mm is (V/h)^2 = 2.5e13 (V/m)^2,
while as V^2 a gain of 5.4e13 would ask for megavolts. These helpers convert between the two.
"""

from .._validate import positive

__all__ = [
    "PAPER_CHORD",
    "PAPER_THICKNESS",
    "PAPER_VELOCITY",
    "V_MAX",
    "field_squared_to_voltage_squared",
    "voltage_squared_to_field_squared",
]

from ..materials import V_MAX  # noqa: E402  (the one definition)
#: The paper's stress-free membrane thickness h (m).
PAPER_THICKNESS = 0.05e-3
#: The paper's free-stream velocity V_inf (m/s) and chord c (m): St = f c / V_inf.
PAPER_VELOCITY = 1.445
PAPER_CHORD = 0.03


def field_squared_to_voltage_squared(value, thickness=PAPER_THICKNESS):
    """A quantity in squared field, (V/m)^2 (the paper's "V^2"), as V^2: ``value * h^2``.

    Parameters
    ----------
    value : float or array_like
        In (V/m)^2, or a gain in (V/m)^2 per unit of its input (per unit Cl error, per unit
        Cl error and second, ...).
    thickness : float
        Membrane thickness h (m). Default: the paper's stress-free 0.05 mm (the prestretched
        thickness h / lambda_p^2 = 0.048 mm would change the result by 8 %).
    """
    h = positive(thickness, "thickness")
    return value * h * h


def voltage_squared_to_field_squared(value, thickness=PAPER_THICKNESS):
    """The inverse of :func:`field_squared_to_voltage_squared`: V^2 as (V/m)^2, ``value / h^2``."""
    h = positive(thickness, "thickness")
    return value / (h * h)
