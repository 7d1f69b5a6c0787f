"""The linear reduced-order model as a stepper of the time layer (C++ ``rom::LinearSystem``):
defaults and argument checks here, the stepping in C++ (exact zero-order hold)."""

from __future__ import annotations

import numpy as np

from .. import _core

__all__ = ["V2_LIMITS", "V_MAX", "BilinearSystem", "LinearSystem"]

from ..materials import V_MAX  # noqa: E402  (the one definition, dewing.materials)
#: Limits of the input V^2 (V^2): 0 <= V^2 <= V_MAX^2.
V2_LIMITS = (0.0, V_MAX**2)


def _matrix(value, name, shape=None):
    a = np.atleast_2d(np.asarray(value, dtype=float))
    if a.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array, got shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} holds NaN or inf")
    return np.ascontiguousarray(a)


def _arguments(A, B, C, D, inputs, outputs, input_limits, dt):
    """The C++ constructor's arguments from the Python defaults (see :class:`LinearSystem`)."""
    A = _matrix(A, "A")
    B = _matrix(B, "B")
    C = _matrix(C, "C")
    m, p = B.shape[1], C.shape[0]
    D = np.zeros((p, m)) if D is None else _matrix(D, "D", (p, m))
    inputs = [f"u{i}" for i in range(m)] if inputs is None else [str(s) for s in inputs]
    if outputs is None:
        outputs = {f"y{i}": 1 for i in range(p)}
    elif not isinstance(outputs, dict):
        outputs = {str(s): 1 for s in outputs}
    lo, hi = np.full(m, -np.inf), np.full(m, np.inf)
    for key, (a, b) in (input_limits or {}).items():
        if key not in inputs:
            raise ValueError(f"input_limits: unknown input {key!r}; the inputs are {inputs}")
        i = inputs.index(key)
        lo[i] = -np.inf if a is None else float(a)
        hi[i] = np.inf if b is None else float(b)
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"dt must be a number, got {dt!r}") from None
    return A, B, C, D, inputs, list(outputs), [int(v) for v in outputs.values()], lo, hi, dt


class _StepperMethods:
    """What the Python stepper classes add to the C++ ones."""

    def run(self, t_end, dt, **kwargs):
        """Advance to ``t_end`` (s) in steps of ``dt`` (s) by the C++ run loop; the keywords
        (inputs, controller, measured, commanded, record_every, checkpoint, ...) are those of
        :func:`dewing.time.run`. Returns its :class:`~dewing.time.RunResult`."""
        from .. import time as _time

        return _time.run(self, t_end, dt, **kwargs)

    def set(self, name, value):
        """Set the input ``name`` (clipped into its limits); returns the value applied."""
        i = self.input_index(name)
        self.set_input(i, value)
        return self.input(i)

    def output(self, name):
        """The output entry ``name`` ("cl", "state[2]", ...) now."""
        return float(self.outputs()[self.output_index(name)])

    def __repr__(self):
        kind = f"discrete, dt={self.dt:g} s" if self.is_discrete else "continuous"
        return (f"{type(self).__name__}({self.n_states} states, inputs {self.input_names()}, "
                f"outputs {[f.name for f in self.output_fields()]}, {kind})")


class LinearSystem(_StepperMethods, _core.rom.LinearSystem):
    """x' = A x + B u, y = C x + D u (``dt = 0``), or x_{k+1} = A x_k + B u_k with sample time
    ``dt`` (s), stepped in C++ by the run loop of the time layer.

    A continuous system is stepped exactly for inputs held over each step (zero-order hold,
    ``exp([[A, B], [0, 0]] dt)``, computed once per step size).

    Parameters
    ----------
    A, B, C : array_like, shapes (n, n), (n, m), (p, n)
    D : array_like, shape (p, m), optional
        Default zeros.
    inputs : sequence of str, optional
        Names of the m inputs (default "u0", "u1", ...).
    outputs : sequence of str, or dict of {str: int}, optional
        Names of the p rows of C, or named fields of consecutive rows with their sizes
        (default "y0", "y1", ...). Fields "state" (n) and "saturated" (m, 1.0 where the last
        value set was clipped) follow.
    input_limits : dict of {str: (float, float)}, optional
        [min, max] per input name (e.g. ``{"V2": V2_LIMITS}``); None bounds are open.
    dt : float
        0 (default): continuous; > 0: the sample time (s) of a discrete system.
    state : array_like, shape (n,), optional
        Initial state (default zeros).
    """

    def __init__(self, A, B, C, D=None, *, inputs=None, outputs=None, input_limits=None, dt=0.0,
                 state=None):
        super().__init__(*_arguments(A, B, C, D, inputs, outputs, input_limits, dt))
        if state is not None:
            self.set_state(np.asarray(state, dtype=float))

    @classmethod
    def from_statespace(cls, sys, **kwargs):
        """From a ``control.StateSpace`` (its dt: 0 continuous, > 0 discrete)."""
        if sys.dt is True:
            raise ValueError("sys: a discrete system with an unspecified sample time (dt=True)")
        dt = float(sys.dt) if sys.dt else 0.0
        return cls(sys.A, sys.B, sys.C, sys.D, dt=dt, **kwargs)


class BilinearSystem(_StepperMethods, _core.rom.BilinearSystem):
    """x' = A x + B u + sum_j u_j N_j x (``dt = 0``) or its discrete form, stepped in C++
    exactly for inputs held over each step (the ZOH with A + sum_j u_j N_j): the nonlinear
    aeroelastic ROM. Parameters as :class:`LinearSystem`, and ``N``, one (n, n) matrix per
    input."""

    def __init__(self, A, B, C, D=None, *, N, inputs=None, outputs=None, input_limits=None,
                 dt=0.0, state=None):
        args = _arguments(A, B, C, D, inputs, outputs, input_limits, dt)
        n = args[0].shape[0]
        N = [_matrix(Nj, f"N[{j}]", (n, n)) for j, Nj in enumerate(N)]
        super().__init__(*args, N)
        if state is not None:
            self.set_state(np.asarray(state, dtype=float))
