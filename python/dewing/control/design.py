"""Controller designs: PID (the paper's Eq. 13) and LQG with integral action (Eq. 14).

Each design is continuous in time (its gains and weights); ``system(dt)`` gives the linear law
as a ``control.StateSpace`` (continuous with ``dt=None``, for analysis; discrete otherwise) and
``law(dt)`` / ``to_core(dt, reference)`` the discrete law with the actuator limits
0 <= V^2 <= V_max^2 and anti-windup that runs inside the C++ loops. Sign conventions: the error
is e = Cl_ref - Cl; the command is V^2 (V^2), V^2 = V_b^2 + delta with an optional bias V_b.
Riccati solutions, c2d, lqr and dlqe come from python-control.
"""

import warnings

import numpy as np

from .._validate import finite, positive
from ._plant import as_statespace
from .law import law as _make_law
from .law import reference_samples
from .units import V_MAX

__all__ = [
    "LQG",
    "PAPER_Q_INTEGRAL",
    "PAPER_Q_INTEGRAL_SWEEP",
    "PID",
    "check_reference",
    "low_pass",
    "paper_q_states",
    "reachable_lift",
]

#: The paper's LQG integral weights (section IV.C.2): the sweep 0.6e10 ... 1.6e10 in steps of
#: 0.2e10 (1.6e10 destabilised its full-order model) and the chosen 1.0e10.
PAPER_Q_INTEGRAL_SWEEP = tuple(float(q) for q in np.arange(0.6e10, 1.61e10, 0.2e10))
PAPER_Q_INTEGRAL = 1.0e10

_DISCRETISATIONS = ("zoh", "tustin", "bilinear", "backward_diff", "euler", "foh")


def _nonnegative(value, name):
    v = finite(value, name)
    if v < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def _limits(v_max, bias_voltage):
    v_max = positive(v_max, "v_max")
    vb = _nonnegative(bias_voltage, "bias_voltage")
    if vb > v_max:
        raise ValueError(f"bias_voltage ({vb} V) must not exceed v_max ({v_max} V)")
    return v_max, vb


class PID:
    """PID on the lift error (the paper's Eq. 13) with a filtered derivative.

    Continuous law, from e = Cl_ref - Cl to the command::

        V^2 = V_b^2 + K_p e + K_i int e dt + K_d s / (T_f s + 1) e

    Parameters
    ----------
    kp : float
        Proportional gain K_p (V^2 per unit Cl).
    ki : float
        Integral gain K_i (V^2 per unit Cl and second). Default 0.
    kd : float
        Derivative gain K_d (V^2 s per unit Cl). Default 0 (the paper's choice).
    derivative_filter : float, optional
        Time constant T_f (s) of the derivative's first-order filter; required when kd > 0 and
        kp = 0, default T_d / 10 = K_d / (10 K_p) otherwise.
    bias_voltage : float
        V_b (V): the command is V_b^2 + delta, so that the law can also stiffen the membrane
        (delta < 0) down to V = 0. Default 0 (the paper's one-sided actuator).
    v_max : float
        Actuator limit (V): 0 <= V^2 <= v_max^2. Default 500 V.
    anti_windup : bool
        Back-calculation on the integral (default True): the integral's contribution to the
        command is pulled towards the saturated command with the tracking time T_t.
    tracking_time : float, optional
        T_t (s). Default T_i = K_p / K_i (Astrom and Hagglund's PI choice), or the sample time
        when K_p = 0 (the integral then stops at the limit within one sample).
    method : str
        Discretisation of the continuous law by ``control.c2d``: "zoh" (default: the error held
        over a sample, so the integral is a forward rectangle and the filter exact for held
        inputs), "tustin", "backward_diff", "euler", "foh".
    rolloff : control.StateSpace or TransferFunction, optional
        A low-pass F (continuous, stable, strictly proper SISO, unit DC gain: :func:`low_pass`)
        on the proportional and derivative path, V^2 = V_b^2 + K_i int e + F(s) (K_p e +
        K_d s / (T_f s + 1) e): the law's gain then falls above F's cutoff instead of tending
        to K_p (beyond the paper; docs/control.md). The integral is unfiltered, so the steady
        state and the anti-windup are unchanged. Default None: the paper's law, bitwise.

    Notes
    -----
    Law inputs are [Cl, Cl_ref] (e = Cl_ref - Cl is formed inside the law), its command V^2.
    The paper's gains K_p = 5.4e13, K_i = 8e15 are squared-field gains ((V/m)^2): build them with
    :meth:`from_field_gains`.
    """

    def __init__(self, kp, ki=0.0, kd=0.0, *, derivative_filter=None, bias_voltage=0.0,
                 v_max=V_MAX, anti_windup=True, tracking_time=None, method="zoh",
                 setpoint_weights=(1.0, 1.0), rolloff=None):
        self.kp = _nonnegative(kp, "kp")
        self.ki = _nonnegative(ki, "ki")
        self.kd = _nonnegative(kd, "kd")
        if self.kp == 0 and self.ki == 0 and self.kd == 0:
            raise ValueError("kp, ki and kd are all zero: that is no controller")
        if self.kd > 0:
            if derivative_filter is None:
                if self.kp == 0:
                    raise ValueError("derivative_filter (s) is required when kd > 0 and kp = 0")
                derivative_filter = self.kd / (10.0 * self.kp)
            self.derivative_filter = positive(derivative_filter, "derivative_filter")
        else:
            self.derivative_filter = None
        self.v_max, self.bias_voltage = _limits(v_max, bias_voltage)
        self.anti_windup = bool(anti_windup)
        self.tracking_time = None if tracking_time is None else positive(tracking_time, "tracking_time")
        if method not in _DISCRETISATIONS:
            raise ValueError(f"method must be one of {_DISCRETISATIONS}, got {method!r}")
        self.method = method
        try:
            b, c = (float(w) for w in setpoint_weights)
        except (TypeError, ValueError):
            raise ValueError(f"setpoint_weights must be a pair (b, c), got {setpoint_weights!r}") from None
        self.setpoint_weights = (_nonnegative(b, "setpoint_weights[0]"), _nonnegative(c, "setpoint_weights[1]"))
        self.rolloff = rolloff
        self._rolloff = None if rolloff is None else _measurement_filter(rolloff, "rolloff")

    @classmethod
    def from_field_gains(cls, kp, ki=0.0, kd=0.0, *, thickness=None, **kwargs):
        """A PID from gains in squared field, (V/m)^2 per unit Cl (the paper's reading:
        K_p = 5.4e13, K_i = 8e15 /s), converted with V^2 = (V/h)^2 h^2; ``thickness`` h (m)
        defaults to the paper's 0.05 mm."""
        from .units import PAPER_THICKNESS
        from .units import field_squared_to_voltage_squared as f2v

        h = PAPER_THICKNESS if thickness is None else thickness
        return cls(f2v(_nonnegative(kp, "kp"), h), f2v(_nonnegative(ki, "ki"), h),
                   f2v(_nonnegative(kd, "kd"), h), **kwargs)

    def field_gains(self, thickness=None):
        """(K_p, K_i, K_d) in squared field, (V/m)^2 per unit Cl (and per s, times s)."""
        from .units import PAPER_THICKNESS
        from .units import voltage_squared_to_field_squared as v2f

        h = PAPER_THICKNESS if thickness is None else thickness
        return v2f(self.kp, h), v2f(self.ki, h), v2f(self.kd, h)

    n_measurements = 1
    measurements = (0,)

    def _continuous(self):
        """Continuous state space from [Cl, Cl_ref] to V^2 - V_b^2; states [int e, filter]
        where present (the integral is state 0)."""
        b, c = self.setpoint_weights
        A, B, C = [], [], []
        D = np.array([-self.kp, b * self.kp])
        if self.ki > 0:
            A.append(0.0), B.append([-1.0, 1.0]), C.append(self.ki)
        if self.kd > 0:
            tf = self.derivative_filter
            # K_d s / (T_f s + 1) acting on e_d = c Cl_ref - Cl: (K_d / T_f)(e_d - x_f),
            # x_f' = (e_d - x_f) / T_f.
            A.append(-1.0 / tf), B.append([-1.0 / tf, c / tf]), C.append(-self.kd / tf)
            D = D + np.array([-1.0, c]) * self.kd / tf
        n = len(A)
        A, B, C, D = (np.diag(A).reshape(n, n), np.array(B).reshape(n, 2), np.array(C).reshape(1, n),
                      D.reshape(1, 2))
        if self._rolloff is None:
            return A, B, C, D
        # F on the proportional and derivative path: the integral (state 0) keeps its output
        # C[0, 0] x_0; the rest, (C_pd x_d + D w), feeds F's states x_F, whose C_F x_F replaces it.
        Af, Bf, Cf = self._rolloff
        ni = 1 if self.ki > 0 else 0
        Ci, Cpd = C[:, :ni], C[:, ni:]
        nf = Af.shape[0]
        A2 = np.block([[A, np.zeros((n, nf))], [np.zeros((nf, ni)), Bf @ Cpd, Af]])
        B2 = np.vstack([B, Bf @ D])
        C2 = np.hstack([Ci, np.zeros((1, n - ni)), Cf])
        return A2, B2, C2, np.zeros((1, 2))

    def system(self, dt=None):
        """The linear law (no limits) as a ``control.StateSpace`` from [Cl, Cl_ref] to
        V^2 - V_b^2: continuous with ``dt=None``, else discretised by ``method`` at dt (s)."""
        import control

        sys = control.ss(*self._continuous(), inputs=["cl", "cl_ref"], outputs=["v2"])
        if dt is not None:
            sys = control.c2d(sys, positive(dt, "dt"), method=self.method)
        return sys

    def law(self, dt):
        """The discrete law at sample time dt (s) with the limits and anti-windup."""
        dt = positive(dt, "dt")
        sys = self.system(dt)
        n = sys.nstates
        B_aw = np.zeros((n, 1))
        if self.anti_windup and self.ki > 0:
            tt = self.tracking_time
            if tt is None:
                tt = self.kp / self.ki if self.kp > 0 else dt
            # State 0 is the integral; its share of the command is C[0, 0] x_0, which the
            # back-calculation moves by (dt / T_t)(u - v) per sample.
            B_aw[0, 0] = dt / (tt * sys.C[0, 0])
        return _make_law(
            sys.A, sys.B, sys.C, sys.D, B_aw=B_aw, u_op=[self.bias_voltage**2], u_min=[0.0],
            u_max=[self.v_max**2], dt=dt, n_measurements=1, input_names=("cl", "cl_ref"),
            output_names=("v2",),
        )

    def to_core(self, dt, reference, *, plant=None, cl0=0.0, t_end=None, command="voltage_squared"):
        """The C++ controller at sample time dt (s) tracking ``reference`` (Cl_ref: a constant,
        (times, values) samples, or a callable of t in s sampled every dt up to ``t_end``).
        With ``plant`` (and its lift at V = 0, ``cl0``) a reference that 0 <= V <= v_max
        cannot hold in steady state raises ValueError. ``command="voltage"`` for a model whose
        input is V (the law still works in V^2; the model gets its square root)."""
        reference = reference_samples(reference, dt=dt, t_end=t_end)
        if plant is not None:
            check_reference(reference, plant, cl0=cl0, v_max=self.v_max)
        return self.law(dt).to_core(reference, command=command)

    def __repr__(self):
        return (f"PID(kp={self.kp:.4g} V^2, ki={self.ki:.4g} V^2/s, kd={self.kd:.4g} V^2 s, "
                f"bias_voltage={self.bias_voltage:g} V, v_max={self.v_max:g} V)")


def _rank(M, tol):
    """Numerical rank after equilibrating rows and columns (identified ROMs mix entries of
    very different size: V^2 inputs normalised by V_max^2, frequencies squared)."""
    M = np.array(M, dtype=complex)
    for _ in range(5):
        r = np.linalg.norm(M, axis=1)
        M /= np.where(r > 0, r, 1.0)[:, None]
        c = np.linalg.norm(M, axis=0)
        M /= np.where(c > 0, c, 1.0)[None, :]
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > tol * s[0])) if s.size and s[0] > 0 else 0


def _pbh_modes(A, B, tol=1e-9):
    """Eigenvalues of A that B does not reach (Popov-Belevitch-Hautus: rank [A - l I, B] < n)."""
    n = A.shape[0]
    return [lam for lam in np.linalg.eigvals(A)
            if _rank(np.hstack([A - lam * np.eye(n), B]), tol) < n]


def reachable_lift(plant, *, cl0=0.0, v_max=V_MAX, output=0, input=0):
    """The steady lift range 0 <= V <= v_max can hold on a stable linear plant.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous (or discrete) model from V^2 (V^2, input ``input``) to Cl deviations (output
        ``output``) about V = 0.
    cl0 : float
        Lift at V = 0 (added to the plant's output).

    Returns
    -------
    (float, float)
        The lowest and highest steady Cl, from the DC gain g = dCl/dV^2: cl0 and cl0 + g v_max^2.
    """
    g = float(np.real(np.atleast_2d(as_statespace(plant).dcgain())[output, input]))
    ends = (cl0, cl0 + g * v_max**2)
    return min(ends), max(ends)


def check_reference(reference, plant, *, cl0=0.0, v_max=V_MAX, output=0, input=0):
    """Raise ValueError if a reference (a constant or (times, values) samples) asks for a
    steady lift outside :func:`reachable_lift`: the integral would wind up against a limit."""
    from ..time import signal

    signal(reference, 0.0, 0.0, 1.0, "reference")  # validates: a number or (times, values)
    values = np.atleast_1d(np.asarray(reference if np.ndim(reference) == 0 else reference[1], dtype=float))
    lo, hi = reachable_lift(plant, cl0=cl0, v_max=v_max, output=output, input=input)
    tol = 1e-12 * max(abs(lo), abs(hi), 1.0)
    bad = values[(values < lo - tol) | (values > hi + tol)]
    if bad.size:
        raise ValueError(
            f"reference: Cl_ref = {bad[0]:.6g} cannot be held with 0 <= V <= {v_max:g} V: the "
            f"plant's steady lift spans [{lo:.6g}, {hi:.6g}] (DC gain "
            f"{(hi - lo) / v_max**2:.4g} per V^2)"
        )


def paper_q_states(plant, *, structural=1.0, pressure=(1e2, 1.2e2)):
    """The paper's diagonal Q by state name: 1 for the structural amplitudes and their rates,
    1e2 and 1.2e2 for the first and second pressure modes.

    Parameters
    ----------
    plant : control.StateSpace, a ROM with ``to_statespace()``, or a sequence of state names
        The aeroelastic ROM's state names: "da_s<i>" and "a_s<i>" (structural), "a_f<i>"
        (pressure modes), as ``dewing.rom.AeroelasticROM`` names them.
    structural : float
        Weight of every structural state.
    pressure : sequence of float
        Weight of pressure mode i, one per mode.

    Returns
    -------
    ndarray, shape (n_states,)
    """
    import re

    names = plant
    if not isinstance(plant, (list, tuple)):
        names = list(as_statespace(plant).state_labels)
    q = []
    for name in names:
        if re.fullmatch(r"d?a_s\d+", str(name)):
            q.append(_nonnegative(structural, "structural"))
        elif m := re.fullmatch(r"a_f(\d+)", str(name)):
            i = int(m.group(1))
            if i >= len(pressure):
                raise ValueError(f"pressure: a weight for pressure mode {i} is needed ({len(pressure)} given)")
            q.append(_nonnegative(pressure[i], f"pressure[{i}]"))
        else:
            raise ValueError(f"state {name!r} is neither structural (da_s<i>, a_s<i>) nor a pressure "
                             f"mode (a_f<i>): give q_states explicitly")
    return np.array(q)


#: The Riccati solver behind python-control's lqr / lqe / dlqr / dlqe. "scipy" (scipy.linalg's
#: solve_continuous_are / solve_discrete_are, with balancing): on an aeroelastic ROM identified
#: from the coupled model (states from 1e-6 modal amplitudes to pressure modes in Pa) slycot's
#: sb02md failed ("H cannot be ordered") or returned a wrong gain (integral gain -43.7 where
#: the closed form sqrt(Q_i / R) is 100, float32 eigenvalues) for Q_i from 1e2 to 1e10, where
#: scipy's gives the closed form to 1e-9.
RICCATI_METHOD = "scipy"


def _riccati(solve, what, *args):
    """A python-control Riccati-based design (method :data:`RICCATI_METHOD`); its failures (no
    stabilising solution: a mode the PBH test passed as reachable but numerically is not, or
    weights the solver cannot balance) become a ValueError naming the plant and the weights."""
    try:
        return solve(*args, method=RICCATI_METHOD)
    except (ArithmeticError, np.linalg.LinAlgError, ValueError) as e:
        raise ValueError(f"plant: {what} has no stabilising Riccati solution ({type(e).__name__}: "
                         f"{str(e).strip().splitlines()[0] if str(e).strip() else e!r}); check the "
                         f"plant's unstable modes and the weights q_states, q_integral, r") from None
    except Exception as e:  # python-control's and slycot's own exception classes
        if type(e).__module__.split(".")[0] in ("control", "slycot"):
            raise ValueError(f"plant: {what} failed in python-control ({type(e).__name__}: "
                             f"{' '.join(str(e).split())}); check the plant's unstable modes and "
                             f"the weights q_states, q_integral, r") from None
        raise


def low_pass(cutoff_hz, order=2):
    """A Butterworth low-pass filter as a continuous ``control.StateSpace`` (unit DC gain,
    strictly proper, -3 dB at ``cutoff_hz``; ``scipy.signal.butter``), for the roll-off of an
    LQG (``LQG(..., measurement_filter=low_pass(f_c))``). ``cutoff_hz`` in Hz: a Strouhal
    number St is f = St V_inf / c (:func:`dewing.control.strouhal` the other way).
    ``order`` >= 1: the roll-off is -20 ``order`` dB a decade above the cutoff."""
    import control
    from scipy import signal as _signal

    wc = 2 * np.pi * positive(cutoff_hz, "cutoff_hz")
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ValueError(f"order must be an integer >= 1, got {order!r}")
    num, den = _signal.butter(int(order), wc, btype="low", analog=True)
    return control.ss(control.tf(num, den))


def _measurement_filter(flt, what="measurement_filter"):
    """(A_f, B_f, C_f) of a measurement filter (or a PID's ``rolloff``): a continuous,
    stable, strictly proper SISO system with unit DC gain (so the integral still tracks the
    lift itself); ValueError naming ``what`` otherwise."""
    import control

    if isinstance(flt, control.TransferFunction):
        flt = control.ss(flt)
    if not isinstance(flt, control.StateSpace):
        raise ValueError(f"{what} must be a control.StateSpace or TransferFunction "
                         f"(e.g. low_pass(cutoff_hz)), got {type(flt).__name__}")
    if not flt.isctime() or flt.ninputs != 1 or flt.noutputs != 1 or flt.nstates == 0:
        raise ValueError(f"{what} must be a continuous SISO system with states")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (flt.A, flt.B, flt.C, flt.D))
    if np.any(D != 0):
        raise ValueError(f"{what} must be strictly proper (D = 0): a roll-off, no direct path")
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise ValueError(f"{what} must be stable")
    g0 = float(np.real(-C @ np.linalg.solve(A, B))[0, 0])
    if abs(g0 - 1.0) > 1e-9:
        raise ValueError(f"{what} must have unit DC gain (got {g0:.12g}): the integral acts on the "
                         f"filtered lift and would track a scaled one")
    return A, B, C


class LQG:
    """LQG with integral action on the lift error (the paper's Eq. 14).

    LQR on the augmented continuous plant [x; z], z' = Cl_ref - Cl, minimising
    J = int (x^T Q x + Q_i e^2 + R u^2) dt with the normalised input u = (V^2 - V_b^2) / V_max^2
    (the ROM is linear in V^2, so the paper's u = V / V_max is read as V^2 / V_max^2), and a
    Kalman filter with zero cross-correlation, process noise on the input and a process to
    measurement noise ratio ``noise_ratio`` (1e5 in the paper).

    Parameters
    ----------
    plant : control.StateSpace or a ROM with ``to_statespace()``
        Continuous model (SI time) from V^2 (V^2, input 0; other inputs ignored) to its outputs
        about V = 0 and x = 0; output 0 is Cl (deviation from ``cl0``). The measurements and the
        reference the controller sees must be in the same terms: absolute Cl (the full-order
        model) with ``cl0`` the lift at V = 0, deviations (a ROM stepper's outputs) with
        ``cl0 = 0``.
    q_states : float or array_like
        Diagonal of Q, one weight per plant state (a scalar: all equal). >= 0.
    q_integral : float
        Q_i > 0, the weight of the integrated lift error.
    r : float
        Weight R > 0 of the normalised input. Default 1.
    noise_ratio : float
        QN / RN of the Kalman filter. Default 1e5.
    measurements : sequence of int
        Plant outputs measured (the first must be 0, Cl; pressure taps may follow). Default (0,).
    cl0 : float or array_like
        Values of the measured outputs at V = 0 (cl0 for Cl). Default 0.
    bias_voltage : float
        V_b (V): the operating point V^2 = V_b^2 about which the law commands deviations.
    v_max : float
        Actuator limit (V), also the input normalisation. Default 500 V.
    tracking_time : float, optional
        Back-calculation time T_t (s) of the integral. Default: the sample time (the integral
        stops at the limit within one sample). The estimator is always fed the saturated
        command.
    anti_windup : bool
        False: neither back-calculation nor the saturated command to the estimator (for
        comparison). Default True.
    lqr : str
        "continuous" (default, Eq. 14 as written: ``control.lqr``, the gains applied at every
        sample) or "discrete" (``control.dlqr`` on the plant held over the sample time, see
        :meth:`gains`).
    measurement_filter : control.StateSpace or TransferFunction, optional
        Roll-off (a frequency-weighted design): a continuous, stable, strictly proper SISO
        low-pass with unit DC gain (:func:`low_pass`) applied to every measurement inside the
        law; the LQR, the Kalman filter and the integral (on the filtered Cl) are designed on
        the plant followed by the filter (:meth:`design_model`, :meth:`discrete_model`), so the
        law is the LQG of plant + filter in series with the filter. The discrete law filters
        the samples with the filter held over a sample (``control.c2d``, zoh). Default None:
        no filter, the paper's design.

    Raises
    ------
    ValueError
        Negative weights; an unstable mode the input cannot reach or the measurements cannot
        see; a plant with a zero at s = 0 (integral action cannot track). Unstable but
        stabilisable plants and stable uncontrollable or unobservable modes give a warning.
    """

    def __init__(self, plant, q_states, q_integral, *, r=1.0, noise_ratio=1e5, measurements=(0,),
                 cl0=0.0, bias_voltage=0.0, v_max=V_MAX, tracking_time=None, anti_windup=True,
                 lqr="continuous", measurement_filter=None):
        import control

        plant = as_statespace(plant)
        if not plant.isctime():
            raise ValueError("plant must be continuous in time (dt = 0); LQG discretises it itself")
        self.v_max, self.bias_voltage = _limits(v_max, bias_voltage)
        n = plant.nstates
        q = np.asarray(q_states, dtype=float)
        q = np.full(n, float(q)) if q.ndim == 0 else q.ravel()
        if q.size != n:
            raise ValueError(f"q_states must have one weight per plant state ({n}), got {q.size}")
        if not np.all(np.isfinite(q)) or np.any(q < 0):
            raise ValueError("q_states must be finite and >= 0")
        self.q_states = q
        self.q_integral = positive(q_integral, "q_integral")
        self.r = positive(r, "r")
        self.noise_ratio = positive(noise_ratio, "noise_ratio")
        meas = tuple(int(i) for i in measurements)
        if not meas or meas[0] != 0 or len(set(meas)) != len(meas) or max(meas) >= plant.noutputs or min(meas) < 0:
            raise ValueError(f"measurements must start with output 0 (Cl) and name distinct plant outputs "
                             f"0..{plant.noutputs - 1}, got {measurements!r}")
        self.measurements = meas
        y0 = np.asarray(cl0, dtype=float)
        self.y0 = np.full(len(meas), float(y0)) if y0.ndim == 0 else y0.ravel()
        if self.y0.size != len(meas):
            raise ValueError(f"cl0 must be a number or one value per measurement ({len(meas)})")
        self.tracking_time = None if tracking_time is None else positive(tracking_time, "tracking_time")
        self.anti_windup = bool(anti_windup)
        if lqr not in ("continuous", "discrete"):
            raise ValueError(f"lqr must be 'continuous' or 'discrete', got {lqr!r}")
        self.lqr = lqr
        self.measurement_filter = measurement_filter
        self._filter = None if measurement_filter is None else _measurement_filter(measurement_filter)

        self.plant = plant
        A = np.asarray(plant.A)
        Bn = np.asarray(plant.B)[:, [0]] * self.v_max**2
        Cm = np.asarray(plant.C)[list(meas), :]
        Dm = np.asarray(plant.D)[list(meas), :][:, [0]] * self.v_max**2
        self._A, self._B, self._C, self._D = A, Bn, Cm, Dm
        self._check_plant()
        # Augmented plant [x; z], z' = r - Cl = -(C_cl x + D_cl u) (r enters outside the design);
        # with a measurement filter x holds the filter's states too and Cl is the filtered lift.
        A, Bn, Cm, Dm = self.design_model()
        n = A.shape[0]
        Aa = np.block([[A, np.zeros((n, 1))], [-Cm[[0], :], np.zeros((1, 1))]])
        Ba = np.vstack([Bn, -Dm[[0], :]])
        K, _, _ = _riccati(control.lqr, "the LQR", Aa, Ba, self._weights(n - self._A.shape[0]),
                           [[self.r]])
        self.K = np.asarray(K)  # (1, n + 1): u = -K [x_hat; z], the continuous design
        self.Kx, self.Ki = self.K[:, :n], float(self.K[0, n])

    def _filter_blocks(self, dt=None):
        """The measurement filter for every measurement (block diagonal): (A_f, B_f, C_f)
        continuous, or (Phi_f, Gamma_f, C_f) held over dt (s) (``control.c2d``, zoh); None
        without a filter."""
        import control

        if self._filter is None:
            return None
        Af, Bf, Cf = self._filter
        if dt is not None:
            fd = control.c2d(control.ss(Af, Bf, Cf, [[0.0]]), positive(dt, "dt"), method="zoh")
            Af, Bf, Cf = np.asarray(fd.A), np.asarray(fd.B), np.asarray(fd.C)
        eye = np.eye(self._C.shape[0])
        return np.kron(eye, Af), np.kron(eye, Bf), np.kron(eye, Cf)

    @staticmethod
    def _cascade(A, B, C, D, flt):
        """(A, B, C, D) followed by the filter blocks: states [x; x_f], x_f fed by the
        outputs C x + D u, the filtered outputs C_f x_f (no direct path)."""
        Af, Bf, Cf = flt
        n, nf = A.shape[0], Af.shape[0]
        return (np.block([[A, np.zeros((n, nf))], [Bf @ C, Af]]), np.vstack([B, Bf @ D]),
                np.hstack([np.zeros((Cf.shape[0], n)), Cf]), np.zeros((Cf.shape[0], B.shape[1])))

    def design_model(self):
        """(A, B, C, D): the continuous model the LQG is designed on, normalised input, the
        measured outputs: the plant, or with ``measurement_filter`` the plant followed by the
        filter on every measurement (states [x; x_f], outputs the filtered measurements)."""
        m = (self._A, self._B, self._C, self._D)
        return m if self._filter is None else self._cascade(*m, self._filter_blocks())

    def _weights(self, n_extra=0):
        return np.diag(np.concatenate([self.q_states, np.zeros(n_extra), [self.q_integral]]))

    def gains(self, dt=None):
        """The state-feedback gain K, shape (1, n + 1), u = -K [x; z]: the continuous LQR of
        Eq. 14 (``control.lqr``), or with ``lqr="discrete"`` and a sample time dt (s) the
        ``control.dlqr`` of the plant held over dt with the integral by forward rectangles,
        z_{k+1} = z_k + dt e_k, and the weights Q dt, Q_i dt, R dt (the integral cost by
        rectangles); it tends to the continuous gain as dt -> 0."""
        import control

        if dt is None or self.lqr == "continuous":
            return self.K
        dt = positive(dt, "dt")
        Phi, Gam, C, D = self.discrete_model(dt)
        n = Phi.shape[0]
        Ad = np.block([[Phi, np.zeros((n, 1))], [-dt * C[[0], :], np.ones((1, 1))]])
        Bd = np.vstack([Gam, -dt * D[[0], :]])
        K, _, _ = _riccati(control.dlqr, "the discrete LQR", Ad, Bd,
                           self._weights(n - self._A.shape[0]) * dt, [[self.r * dt]])
        return np.asarray(K)

    def discrete_model(self, dt):
        """(Phi, Gamma, C, D): the plant as the run loop samples it, the normalised input held
        over dt (s) (:meth:`held_plant`) and the outputs measured after each step with that
        step's input still set, y_k = C x_k + D u_(k-1). A plant with a direct feedthrough D
        (the added-mass ROM's, docs/rom.md) gets one more state, the input of the last step:
        Phi = [[Phi, 0], [0, 0]], Gamma = [Gamma; 1], C = [C, D], D = 0. Without D it is
        (Phi, Gamma, C, 0). With a measurement filter the filter held over dt (zoh) follows,
        fed by those samples: states [x; (u_(k-1)); x_f], outputs the filtered measurements."""
        Phi, Gam = self.held_plant(dt)
        C, D = self._C, self._D
        if np.any(D):
            n = Phi.shape[0]
            Phi = np.block([[Phi, np.zeros((n, 1))], [np.zeros((1, n + 1))]])
            Gam, C, D = np.vstack([Gam, [[1.0]]]), np.hstack([C, D]), np.zeros_like(D)
        if self._filter is None:
            return Phi, Gam, C, D
        return self._cascade(Phi, Gam, C, D, self._filter_blocks(dt))

    def _check_plant(self):
        A, B, C, D = self._A, self._B, self._C, self._D
        unstable = [lam for lam in np.linalg.eigvals(A) if lam.real >= 0]
        unc, uno = _pbh_modes(A, B), _pbh_modes(A.T, C.T)
        for kind, modes in (("uncontrollable", unc), ("unobservable", uno)):
            bad = [m for m in modes if m.real >= 0]
            if bad:
                raise ValueError(
                    f"plant: mode(s) {np.round(bad, 6)} are unstable and {kind} from "
                    f"{'V^2' if kind == 'uncontrollable' else 'the measurements'}: no LQG can "
                    f"stabilise them (is the identified model non-minimal?)")
            if modes:
                warnings.warn(f"plant: stable {kind} mode(s) {np.round(modes, 6)} (a non-minimal "
                              f"realisation; reduce it with control.minimal_realization)", stacklevel=3)
        if unstable:
            warnings.warn(f"plant: unstable pole(s) {np.round(unstable, 6)}; the design stabilises "
                          f"them, but an identified ROM should usually be stable", stacklevel=3)
        n = A.shape[0]
        if _rank(np.block([[A, B], [C[[0], :], D[[0], :]]]), 1e-9) < n + 1:
            raise ValueError("plant: Cl has a zero at s = 0 (zero DC gain from V^2): integral action "
                             "cannot track a lift reference")

    @property
    def n_measurements(self):
        return len(self.measurements)

    def system(self, dt=None):
        """The linear law (no limits) as a ``control.StateSpace`` from [measurements, Cl_ref]
        (deviations from cl0) to V^2 - V_b^2: continuous (Kalman-Bucy filter from
        ``control.lqe``) with ``dt=None``, else the discrete law at dt (s)."""
        import control

        if dt is not None:
            return self.law(dt).system()
        A, B, C, D = self.design_model()
        nm, n = C.shape[0], A.shape[0]
        L = self.kalman_gain()
        Bp = B - L @ D
        Ac = np.block([[A - L @ C - Bp @ self.Kx, -Bp * self.Ki], [np.zeros((1, n)), np.zeros((1, 1))]])
        e1 = np.zeros((1, nm))
        e1[0, 0] = 1.0
        Bc = np.block([[L, np.zeros((n, 1))], [-e1, np.ones((1, 1))]])
        Cc = -self.v_max**2 * self.K
        Ac, Bc, Cc = self._behind_filter(Ac, Bc, Cc, self._filter_blocks())
        return control.ss(Ac, Bc, Cc, np.zeros((1, nm + 1)), inputs=self._input_names(), outputs=["v2"])

    @staticmethod
    def _behind_filter(A, B, C, flt, *rows):
        """The law (A, B, C) whose first nm inputs are the filtered measurements, put behind
        the filter blocks: states [law; x_f], x_f fed by the measurements, the law by C_f x_f.
        ``rows``: further (n, p) arrays on the law's states (anti-windup), padded with zeros."""
        if flt is None:
            return (A, B, C, *rows)
        Af, Bf, Cf = flt
        nm, nf, n = Cf.shape[0], Af.shape[0], A.shape[0]
        A2 = np.block([[A, B[:, :nm] @ Cf], [np.zeros((nf, n)), Af]])
        B2 = np.block([[np.zeros((n, nm)), B[:, nm:]], [Bf, np.zeros((nf, B.shape[1] - nm))]])
        C2 = np.hstack([C, np.zeros((C.shape[0], nf))])
        return (A2, B2, C2, *(np.vstack([r, np.zeros((nf, r.shape[1]))]) for r in rows))

    def held_plant(self, dt):
        """(Phi, Gamma): the plant's state transition over dt (s) with the normalised input held
        (``control.c2d``, zoh), shapes (n, n) and (n, 1)."""
        import control

        pd = control.c2d(control.ss(self._A, self._B, self._C, self._D), positive(dt, "dt"), method="zoh")
        return np.asarray(pd.A), np.asarray(pd.B)

    def kalman_gain(self, dt=None):
        """The Kalman gain L, shape (n, n_measurements): continuous (``control.lqe``: process
        noise QN = noise_ratio on the normalised input, measurement noise RN = I, no
        cross-correlation) with ``dt=None``; else the predictor gain of ``control.dlqe`` for
        the plant held over dt (s), process noise on the held input with the same ratio (a held
        white input of intensity QN has variance QN / dt over a sample, averaged measurements
        RN / dt: the ratio is unchanged)."""
        import control

        nm = self._C.shape[0]
        # QN = noise_ratio on G as G' = sqrt(noise_ratio) G with QN' = 1: python-control forms
        # G QN G^T as (G QN) G^T, which for QN != 1 can lose symmetry in the last bit and be
        # refused by its Riccati check; G' 1 G'^T is exactly symmetric.
        g = np.sqrt(self.noise_ratio)
        if dt is None:
            A, B, C, _ = self.design_model()
            L, _, _ = _riccati(control.lqe, "the Kalman filter", A, g * B, C, [[1.0]], np.eye(nm))
        else:
            Phi, Gam, C, _ = self.discrete_model(dt)
            L, _, _ = _riccati(control.dlqe, "the Kalman filter", Phi, g * Gam, C, [[1.0]],
                               np.eye(nm))
        return np.asarray(L)

    def _input_names(self):
        return ["cl"] + [f"y{i}" for i in self.measurements[1:]] + ["cl_ref"]

    def law(self, dt):
        """The discrete law at sample time dt (s): the plant held over a sample (``control.c2d``,
        zoh), the predictor Kalman filter of ``control.dlqe`` on it (process noise on the held
        input, the same noise ratio), the integral by forward rectangles, the gains of
        :meth:`gains`; the estimator is fed the saturated command. With a measurement filter the
        law's states are [x_hat; z; x_f]: the filter held over a sample (zoh) runs on the
        measured samples and the LQG of :meth:`discrete_model` (plant + filter) on its output."""
        dt = positive(dt, "dt")
        Phi, Gam, C, D = self.discrete_model(dt)
        nm, n = C.shape[0], Phi.shape[0]
        L = self.kalman_gain(dt)
        K = self.gains(dt)
        if K.shape[1] < n + 1:  # the continuous gain: none on the last input's state
            nr = self._A.shape[0]  # the plant's states; the filter's (if any) follow that state
            K = np.hstack([K[:, :nr], np.zeros((1, n + 1 - K.shape[1])), K[:, nr:]])
        Kx, Ki = K[:, :n], float(K[0, n])
        Gp = Gam - L @ D
        vm2 = self.v_max**2
        Ad = np.block([[Phi - L @ C - Gp @ Kx, -Gp * Ki], [np.zeros((1, n)), np.ones((1, 1))]])
        e1 = np.zeros((1, nm))
        e1[0, 0] = 1.0
        Bd = np.block([[L, np.zeros((n, 1))], [-dt * e1, dt * np.ones((1, 1))]])
        Cd = -vm2 * K
        tt = dt if self.tracking_time is None else self.tracking_time
        B_aw = np.vstack([Gp / vm2, [[-(dt / tt) / (vm2 * Ki)] if Ki != 0 else [0.0]]])
        if not self.anti_windup:
            B_aw[:] = 0.0
        Ad, Bd, Cd, B_aw = self._behind_filter(Ad, Bd, Cd, self._filter_blocks(dt), B_aw)
        # Operating point: V^2 = V_b^2, where the measured outputs sit at y0 + G(0) V_b^2.
        y_op = self.y0.copy()
        if self.bias_voltage > 0:
            g0 = np.real(np.atleast_2d(self.plant.dcgain()))[list(self.measurements), 0]
            y_op += g0 * self.bias_voltage**2
        w_op = np.append(y_op, y_op[0])
        return _make_law(Ad, Bd, Cd, np.zeros((1, nm + 1)), B_aw=B_aw, w_op=w_op,
                         u_op=[self.bias_voltage**2], u_min=[0.0], u_max=[vm2], dt=dt,
                         n_measurements=nm, input_names=tuple(self._input_names()), output_names=("v2",))

    def to_core(self, dt, reference, *, check=True, t_end=None, command="voltage_squared"):
        """The C++ controller at sample time dt (s) tracking ``reference`` (Cl_ref: a constant,
        (times, values) samples, or a callable of t in s sampled every dt up to ``t_end``);
        ValueError if 0 <= V <= v_max cannot hold it in steady state (``check=False`` to
        skip). ``command="voltage"`` for a model whose input is V (it gets the square root of
        the clamped V^2)."""
        reference = reference_samples(reference, dt=dt, t_end=t_end)
        if check:
            check_reference(reference, self.plant, cl0=self.y0[0], v_max=self.v_max)
        return self.law(dt).to_core(reference, command=command)

    def __repr__(self):
        return (f"LQG(q_integral={self.q_integral:.4g}, r={self.r:g}, noise_ratio={self.noise_ratio:g}, "
                f"measurements={self.measurements}, bias_voltage={self.bias_voltage:g} V)")
