"""Exceptions raised by dewing.

Bad input raises the built-in :class:`ValueError` with a message that names the argument. Solver
failures raise the classes below, which carry what a user needs to act on them.
"""

__all__ = ["DewingError", "ConvergenceError", "InstabilityError"]


class DewingError(RuntimeError):
    """Base class of dewing's run-time errors."""


class ConvergenceError(DewingError):
    """A nonlinear solve (Newton, a time step) did not converge."""


class InstabilityError(ConvergenceError):
    """The membrane went slack or lost stability.

    Slack: the Maxwell stress cancelled the prestress, so the tension fell below a small
    fraction of it somewhere (StructuralModel.SLACK_TENSION_RATIO); unstable: the tangent
    stiffness became indefinite. ``voltage`` is the voltage (V) at which it was detected.
    """

    def __init__(self, message, voltage=float("nan")):
        super().__init__(message, voltage)
        self.message = message
        self.voltage = float(voltage)

    def __str__(self):
        return self.message
