"""What every linear reduced-order model offers once identified: its state space about the
equilibrium at V^2 = 0, the modal table (St, damping ratio; the paper's Table 1), frequency
responses of its outputs to Phi = V^2 (Fig. 3), controllability and observability, a
``control.StateSpace``, a C++ stepper, and HDF5 files. The linear algebra is python-control's
and scipy's; this module only arranges it."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from .._validate import positive

__all__ = ["Controllability", "FrequencyResponse", "ModalTable", "StateSpaceROM"]


@dataclass
class ModalTable:
    """Natural frequencies and damping of a linear system, one row per oscillatory mode (one
    of each complex-conjugate pair) or real pole, ordered by frequency.

    Attributes
    ----------
    poles : ndarray (complex), shape (k,)
        Continuous-time eigenvalues (1/s), the one with non-negative imaginary part per pair.
    frequency : ndarray, shape (k,)
        Natural frequency |lambda| / (2 pi) (Hz).
    strouhal : ndarray, shape (k,)
        St = f c / V_inf (-).
    damping_ratio : ndarray, shape (k,)
        xi = -Re(lambda) / |lambda| (-); the paper's Table 1 lists 100 xi (%).
    """

    poles: np.ndarray
    frequency: np.ndarray
    strouhal: np.ndarray
    damping_ratio: np.ndarray

    def oscillatory(self):
        """The rows with a complex-conjugate pair (Im lambda > 0)."""
        keep = self.poles.imag > 0
        return ModalTable(self.poles[keep], self.frequency[keep], self.strouhal[keep],
                          self.damping_ratio[keep])

    def __str__(self):
        rows = ["mode   St       xi (%)   f (Hz)"]
        for i, (st, xi, f) in enumerate(zip(self.strouhal, self.damping_ratio, self.frequency)):
            rows.append(f"{i + 1:4d}   {st:7.4f}  {100 * xi:7.3f}  {f:8.3f}")
        return "\n".join(rows)


@dataclass
class FrequencyResponse:
    """Response of one output to Phi = V^2 at effective forcing Strouhal numbers.

    Attributes
    ----------
    strouhal : ndarray, shape (k,)
        St of the forcing Phi (twice the voltage's, section IV.A).
    response : ndarray (complex), shape (k,)
        Output per unit V^2 (e.g. Cl per V^2).
    output : str
    """

    strouhal: np.ndarray
    response: np.ndarray
    output: str

    @property
    def magnitude(self):
        return np.abs(self.response)

    @property
    def phase_deg(self):
        return np.degrees(np.unwrap(np.angle(self.response)))

    def plot(self, ax=None, label=None, scale=1.0, phi="voltage", thickness=None):
        """The output per ``scale`` units of Phi against St. ``phi="voltage"`` (default): Phi =
        V^2 in V^2, |response| * scale; ``"field"``: Phi = (V/h)^2 in (V/m)^2, the reading of
        the paper's Fig. 3 ("Phi in 1e12 V^2") and gains in docs/control.md: |response| * h^2 *
        scale, h = ``thickness`` (default the paper's 0.05 mm). Fig. 3: scale 1e12."""
        from ..plots import frequency_response_plot

        factor, unit = phi_scale(phi, scale, thickness)
        return frequency_response_plot(self, ax=ax, label=label, scale=factor,
                                       unit=f"{scale:g} {unit}")


#: How Phi (the input of the transfer functions) is counted: "voltage" (V^2, the ROMs' own
#: input) or "field" ((V/h)^2 in (V/m)^2, the paper's Fig. 3 and gains, docs/control.md).
PHI_UNITS = ("voltage", "field")


def phi_scale(phi="field", scale=1.0, thickness=None):
    """(factor, unit): |Cl / V^2| * factor is the output per ``scale`` units of Phi counted as
    ``phi`` (see :data:`PHI_UNITS`); for "field", factor = scale h^2 (h = ``thickness``,
    default the paper's 0.05 mm)."""
    from ..control.units import PAPER_THICKNESS, field_squared_to_voltage_squared

    if phi not in PHI_UNITS:
        raise ValueError(f"phi must be one of {PHI_UNITS}, got {phi!r}")
    scale = positive(scale, "scale")
    if phi == "voltage":
        return scale, "V^2"
    h = PAPER_THICKNESS if thickness is None else thickness
    return field_squared_to_voltage_squared(scale, h), "(V/m)^2"


@dataclass
class Controllability:
    """Ranks of the controllability and observability matrices and, for a stable system, the
    Gramians' eigenvalues and condition numbers.

    ``rank_tolerance`` is relative to the largest singular value of each matrix.
    """

    n_states: int
    controllability_rank: int
    observability_rank: int
    controllability_gramian: np.ndarray | None
    observability_gramian: np.ndarray | None
    controllability_condition: float
    observability_condition: float
    hankel_singular_values: np.ndarray | None
    rank_tolerance: float

    @property
    def controllable(self):
        return self.controllability_rank == self.n_states

    @property
    def observable(self):
        return self.observability_rank == self.n_states


def modal_table(sys, chord, velocity) -> ModalTable:
    """St and damping ratio of a ``control.StateSpace``, continuous or discrete (``control.damp``
    maps z = exp(lambda dt)), one row per complex pair (and real pole), by frequency."""
    import control

    c, v = positive(chord, "chord"), positive(velocity, "velocity")
    wn, zeta, poles = control.damp(sys, doprint=False)
    poles = np.asarray(poles)
    keep = poles.imag >= 0
    wn, zeta, poles = wn[keep], zeta[keep], poles[keep]
    order = np.argsort(wn)
    f = wn[order] / (2 * np.pi)
    return ModalTable(poles[order], f, f * c / v, zeta[order])


def _rank(M, rtol):
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0


def optional_scale(value, name):
    """None, or ``value`` as a positive finite float (ValueError naming ``name``): a ROM's
    training chord (m) or speed (m/s)."""
    return None if value is None else positive(value, name)


@dataclass(repr=False)
class StateSpaceROM:
    """A linear ROM x' = A x + B u, y = C x + D u in deviations from its equilibrium at
    u = V^2 = 0 (s, SI units; the input is V^2 in V^2).

    Attributes
    ----------
    A, B, C, D : ndarray
    state_names : list of str
    output_names : list of str
        One per row of C ("cl", "pressure[0]", ...).
    state_offset : ndarray, shape (n,)
        The equilibrium state at V^2 = 0: total state = state_offset + x.
    output_offset : ndarray, shape (p,)
        The outputs at that equilibrium: total outputs = output_offset + y.
    chord, velocity : float or None
        c (m) and V_inf (m/s) for the non-dimensional St and t*.
    settings : dict
        The identification settings and diagnostics (stored in HDF5 files).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: list
    output_names: list
    state_offset: np.ndarray
    output_offset: np.ndarray
    chord: float | None = None
    velocity: float | None = None
    settings: dict = field(default_factory=dict)
    input_names: list = field(default_factory=lambda: ["V2"])

    kind = "StateSpaceROM"

    def __post_init__(self):
        # The training run's scales: St and t* of every analysis follow from them.
        self.chord = optional_scale(self.chord, "chord")
        self.velocity = optional_scale(self.velocity, "velocity")

    def __repr__(self):
        return (f"{type(self).__name__}({self.n_states} states, input V2, outputs "
                f"{self.output_names}, {self.settings.get('n_snapshots', '?')} snapshots)")

    # -- basic ---------------------------------------------------------------------------------
    @property
    def n_states(self):
        return self.A.shape[0]

    def output_index(self, name):
        try:
            return self.output_names.index(name)
        except ValueError:
            raise ValueError(f"output must be one of {self.output_names}, got {name!r}") from None

    def _scales(self, chord, velocity):
        c = self.chord if chord is None else chord
        v = self.velocity if velocity is None else velocity
        if c is None or v is None:
            raise ValueError("chord and velocity are needed for Strouhal numbers: give them here "
                             "or when identifying the ROM")
        return positive(c, "chord"), positive(v, "velocity")

    def to_statespace(self, dt=None):
        """A ``control.StateSpace``: continuous (dt None), or its zero-order hold of sample time
        ``dt`` (s) by ``control.c2d``."""
        import control

        sys = control.ss(self.A, self.B, self.C, self.D, inputs=self.input_names,
                         outputs=self.output_names, states=self.state_names)
        return sys if dt is None else control.c2d(sys, positive(dt, "dt"), method="zoh")

    def to_stepper(self, *, v2_limits=None, dt=0.0, outputs=None):
        """The ROM as a C++ stepper (:class:`~dewing.rom.LinearSystem`), input "V2" clipped into
        ``v2_limits`` (default: none; :data:`~dewing.rom.V2_LIMITS` for the actuator's
        0 <= V^2 <= V_max^2). Output fields "cl", "pressure" (taps), ... as in ``output_names``;
        they are deviations from ``output_offset``."""
        from .linear_system import LinearSystem

        fields = self._output_fields()
        if dt:
            sys = self.to_statespace(dt)
            A, B = sys.A, sys.B
        else:
            A, B = self.A, self.B
        return LinearSystem(A, B, self.C, self.D, inputs=self.input_names, outputs=fields,
                            input_limits=None if v2_limits is None else {"V2": v2_limits}, dt=dt)

    def _output_fields(self):
        fields = {}
        for name in self.output_names:
            base = name.split("[")[0]
            fields[base] = fields.get(base, 0) + 1
        return fields

    # -- analysis ------------------------------------------------------------------------------
    def modal_table(self, chord=None, velocity=None) -> ModalTable:
        """St and damping ratio of each mode (the paper's Table 1), from ``control.damp``."""
        return modal_table(self.to_statespace(), *self._scales(chord, velocity))

    def frequency_response(self, strouhal, output="cl", chord=None, velocity=None) -> FrequencyResponse:
        """The response of ``output`` to Phi = V^2 at the forcing Strouhal numbers ``strouhal``
        (the transfer function of ``to_statespace()`` at s = 2 pi j St V_inf / c)."""
        c, v = self._scales(chord, velocity)
        st = np.atleast_1d(np.asarray(strouhal, dtype=float))
        if st.ndim != 1 or np.any(st < 0) or not np.all(np.isfinite(st)):
            raise ValueError("strouhal must be a 1-D array of non-negative finite numbers")
        i = self.output_index(output)
        sys = self.to_statespace()[i, 0]
        # StateSpace.__call__ evaluates the transfer function at s = j omega (in the order given).
        resp = np.asarray(sys(1j * 2 * np.pi * st * v / c)).reshape(-1)
        return FrequencyResponse(st, resp, output)

    def controllability(self, output=None, rank_tolerance=1e-10) -> Controllability:
        """Controllability from V^2 and observability from ``output`` (default: all outputs):
        ranks (``control.ctrb`` / ``control.obsv``) and, when A is stable, the Gramians
        (Lyapunov equations by scipy) with their condition numbers and the Hankel singular
        values."""
        import control

        C = self.C if output is None else self.C[[self.output_index(output)]]
        Wc_m, Wo_m = control.ctrb(self.A, self.B), control.obsv(self.A, C)
        rc, ro = _rank(Wc_m, rank_tolerance), _rank(Wo_m, rank_tolerance)
        Wc = Wo = hsv = None
        cc = co = float("nan")
        if np.max(np.linalg.eigvals(self.A).real) < 0:
            Wc = sla.solve_continuous_lyapunov(self.A, -self.B @ self.B.T)
            Wo = sla.solve_continuous_lyapunov(self.A.T, -C.T @ C)
            Wc, Wo = 0.5 * (Wc + Wc.T), 0.5 * (Wo + Wo.T)
            cc, co = float(np.linalg.cond(Wc)), float(np.linalg.cond(Wo))
            hsv = np.sqrt(np.abs(np.sort(np.linalg.eigvals(Wc @ Wo).real)[::-1]))
        return Controllability(self.n_states, rc, ro, Wc, Wo, cc, co, hsv, rank_tolerance)

    def simulate(self, t, v2, x0=None, **stepper_options):
        """Outputs (totals, with the offsets) at the uniformly spaced times ``t`` (s) for V^2
        (V^2) held at ``v2[k]`` over [t_k, t_k+1), run by the C++ loop of the time layer on
        :meth:`to_stepper`. ``x0`` is the total initial state (default: the equilibrium at
        V^2 = 0); ``stepper_options`` go to :meth:`to_stepper`. Returns an array of shape
        (len(t), p).
        """
        s = self.to_stepper(**stepper_options)
        if x0 is not None:
            s.set_state(np.asarray(x0, dtype=float) - self.state_offset)
        x, v2 = run_states(s, t, v2)
        # Outputs with the input of the interval that starts at each sample (the recorder's
        # are with the one that ended there; they differ only through D).
        return x @ self.C.T + np.outer(v2, self.D[:, 0]) + self.output_offset

    # -- files ---------------------------------------------------------------------------------
    def _extra_arrays(self):
        return {}

    def save(self, path):
        """Write the ROM, its identification settings and diagnostics to an HDF5 file."""
        import h5py

        from ..io import _atomic

        def write(tmp):
            with h5py.File(tmp, "w") as f:
                f.attrs["kind"] = self.kind
                f.attrs["format"] = "dewing.rom/1"
                for k in ("A", "B", "C", "D", "state_offset", "output_offset"):
                    f.create_dataset(k, data=getattr(self, k))
                f.attrs["state_names"] = json.dumps(self.state_names)
                f.attrs["output_names"] = json.dumps(self.output_names)
                f.attrs["input_names"] = json.dumps(self.input_names)
                for k in ("chord", "velocity"):
                    if getattr(self, k) is not None:
                        f.attrs[k] = getattr(self, k)
                f.attrs["settings"] = json.dumps(self.settings, default=_jsonable)
                g = f.create_group("extra")
                for k, v in self._extra_arrays().items():
                    g.create_dataset(k, data=v)

        return _atomic(path, write)

    @classmethod
    def load(cls, path):
        """Read a file of :meth:`save` (of this kind or a subclass's)."""
        import h5py

        with h5py.File(path, "r") as f:
            kind = f.attrs.get("kind", "")
            if f.attrs.get("format", "") != "dewing.rom/1":
                raise ValueError(f"path: {path} is not a dewing ROM file")
            kw = {k: np.array(f[k]) for k in ("A", "B", "C", "D", "state_offset", "output_offset")}
            kw["state_names"] = json.loads(f.attrs["state_names"])
            kw["output_names"] = json.loads(f.attrs["output_names"])
            kw["input_names"] = json.loads(f.attrs["input_names"])
            for k in ("chord", "velocity"):
                kw[k] = float(f.attrs[k]) if k in f.attrs else None
            kw["settings"] = json.loads(f.attrs["settings"])
            extra = {k: np.array(v) for k, v in f["extra"].items()}
        target = _KINDS.get(kind, StateSpaceROM)
        if not issubclass(target, cls):
            raise ValueError(f"path: {path} holds a {kind}, not a {cls.kind}")  # noqa: TRY004
        return target._from_file(kw, extra)

    @classmethod
    def _from_file(cls, kw, extra):
        return cls(**kw)


def run_states(stepper, t, v2):
    """Run a single-input stepper from its current state over the uniformly spaced times ``t``
    (s) with V^2 held at ``v2[k]`` over [t_k, t_k+1), by the C++ loop of the time layer.
    Returns the states, shape (len(t), n), and v2 as an array."""
    from .. import time as _time

    t = np.asarray(t, dtype=float)
    v2 = np.broadcast_to(np.asarray(v2, dtype=float), t.shape)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)):
        raise ValueError("t must be a 1-D array of at least two finite times")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if np.max(np.abs(np.diff(t) - dt)) > 1e-9 * dt:
        raise ValueError("t must be uniformly spaced")
    stepper.set_time(float(t[0]))
    # The loop sets an input from its signal at the end of each step: the value at t_k+1 is
    # the one held over [t_k, t_k+1).
    signal = (t[1:], v2[:-1]) if t.size > 2 else float(v2[0])
    res = _time.run(stepper, float(t[-1]), dt, inputs={stepper.input_names()[0]: signal})
    return res.output("state").reshape(len(t), -1), v2


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not serialisable: {type(o)}")


_KINDS = {"StateSpaceROM": StateSpaceROM}


def register_kind(cls):
    """Class decorator: files of ``cls.kind`` load as ``cls``."""
    _KINDS[cls.kind] = cls
    return cls
