"""The discrete state-space law that every controller compiles to, and its C++ twin.

At each sample k (time t_k, one sample per step of the run loop)::

    w_k     = [y_k; r(t_k)] - w_op                    measurements, then references
    v_k     = u_op + C x_k + D w_k                    unsaturated command (V^2)
    u_k     = clip(v_k, u_min, u_max)                 applied command (V^2)
    x_{k+1} = A x_k + B w_k + B_aw (u_k - v_k)        back-calculation anti-windup

This is ``dewing::control::StateSpaceController`` (cpp/dewing/control); :meth:`DiscreteLaw.to_core`
builds it, :meth:`DiscreteLaw.system` gives the unsaturated linear law as a
``control.StateSpace`` for analysis.
"""

from dataclasses import dataclass, field

import numpy as np

from .. import _core
from .._validate import finite, positive

__all__ = ["DiscreteLaw"]


def reference_samples(reference, *, dt=None, t_end=None, name="reference"):
    """A reference as a number or (times, values) samples: callables of t (s) are sampled at
    the sample times k dt up to ``t_end`` (s), which they then need."""
    if callable(reference):
        if dt is None or t_end is None:
            raise ValueError(f"{name}: a callable reference needs dt and t_end to be sampled")
        t = positive(dt, "dt") * np.arange(int(np.ceil(finite(t_end, "t_end") / dt - 1e-9)) + 1)
        return t, np.array([finite(reference(float(tk)), f"{name}({tk:g})") for tk in t])
    if isinstance(reference, list):
        reference = tuple(reference)
    return reference


@dataclass(frozen=True)
class DiscreteLaw:
    """A discrete controller law with its actuator limits (see the module docstring).

    Attributes
    ----------
    A, B, C, D : ndarray
        Shapes (n, n), (n, m), (p, n), (p, m); m = n_measurements + n_references law inputs.
    B_aw : ndarray
        (n, p) anti-windup gain on u - v (zeros: none).
    w_op : ndarray
        (m,) operating point of the law's inputs (measured outputs, references).
    u_op, u_min, u_max : ndarray
        (p,) command at the operating point and its limits (V^2 for the voltage).
    x0 : ndarray
        (n,) initial state.
    dt : float
        Sample time h (s); the C++ controller refuses updates that are not h apart.
    n_measurements : int
        How many of the m inputs are measured (the rest are references).
    input_names, output_names : tuple of str
        Names of the law's inputs and commands (for ``control.StateSpace`` signals).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    B_aw: np.ndarray
    w_op: np.ndarray
    u_op: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    x0: np.ndarray
    dt: float
    n_measurements: int
    input_names: tuple = field(default=())
    output_names: tuple = field(default=())

    @property
    def n_states(self):
        return self.A.shape[0]

    @property
    def n_references(self):
        return self.B.shape[1] - self.n_measurements

    def system(self):
        """The unsaturated law as a discrete ``control.StateSpace`` (sample time dt) from the
        input deviations w (n_measurements + n_references) to the command deviation v - u_op."""
        import control

        kw = {}
        if self.input_names:
            kw["inputs"] = list(self.input_names)
        if self.output_names:
            kw["outputs"] = list(self.output_names)
        return control.ss(self.A, self.B, self.C, self.D, self.dt, **kw)

    def to_core(self, reference=0.0, *, command="voltage_squared"):
        """The C++ controller (``_core.control.StateSpaceController``, a
        ``_core.time.Controller`` for the run loop) of this law.

        Parameters
        ----------
        reference : float, (times, values), or a list of those
            One reference signal per reference input (Cl_ref for the lift controllers): a
            constant or a tuple of samples (times in s, values), linear in between, constant
            beyond the ends (:func:`dewing.time.signal`).
        command : str
            "voltage_squared" (default): the model's input is V^2 (V^2), as in the ROM;
            "voltage": the model's input is V (V) and takes sqrt of the clamped V^2.
        """
        from ..time import signal

        refs = reference if isinstance(reference, list) else [reference]
        if len(refs) != self.n_references:
            raise ValueError(
                f"reference: this law takes {self.n_references} reference signal(s), got {len(refs)}"
            )
        signals = [signal(tuple(r) if isinstance(r, list) else r, 0.0, 0.0, 1.0, "reference") for r in refs]
        law = _core.control.StateSpaceLaw()
        law.A, law.B, law.C, law.D, law.B_aw = self.A, self.B, self.C, self.D, self.B_aw
        law.w_op, law.u_op, law.u_min, law.u_max = self.w_op, self.u_op, self.u_min, self.u_max
        law.x0 = self.x0
        law.sample_time = float(self.dt)
        if command not in ("voltage_squared", "voltage"):
            raise ValueError(f"command must be 'voltage_squared' or 'voltage', got {command!r}")
        law.square_root_commands = command == "voltage"
        return _core.control.StateSpaceController(law, int(self.n_measurements), signals)


def law(A, B, C, D, *, B_aw=None, w_op=None, u_op=None, u_min=None, u_max=None, x0=None, dt,
        n_measurements, input_names=(), output_names=()):
    """A :class:`DiscreteLaw` from arrays, with zeros / unbounded limits where omitted."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]

    def vec(v, size, fill):
        return np.full(size, fill) if v is None else np.asarray(v, dtype=float).reshape(size)

    return DiscreteLaw(
        A=A, B=B, C=C, D=D,
        B_aw=np.zeros((n, p)) if B_aw is None else np.asarray(B_aw, dtype=float).reshape(n, p),
        w_op=vec(w_op, m, 0.0), u_op=vec(u_op, p, 0.0),
        u_min=vec(u_min, p, -np.inf), u_max=vec(u_max, p, np.inf), x0=vec(x0, n, 0.0),
        dt=float(dt), n_measurements=int(n_measurements),
        input_names=tuple(input_names), output_names=tuple(output_names),
    )
