"""The paper's closed-loop scenarios (section IV.C.3) on a linear ROM and in the full-order
coupled model, with the same scenario definitions and the same discrete laws.

* **step** (Fig. 10): Cl_ref = Cl0 (1 + fraction), fraction 5 %.
* **sine** (Eq. 15, Fig. 11): Cl_ref = Cl0 {1 + dCl [1 - cos(2 pi St_Cl t*)]} (the reading of
  :func:`~dewing.control.sine_reference`), dCl 2.5 %, St_Cl 0.02 and 0.04.
* **gust** (Eq. 16, Fig. 12): alpha = alpha0 - dalpha [1 - cos(2 pi St_alpha t*)], Cl_ref = Cl0.
  **Reading: the gust lowers the angle.** As printed (+dalpha) the gust raises the lift, which
  the paper's actuator (V^2 >= 0 only relaxes the membrane, raising the lift) cannot oppose;
  the paper describes the controllers relaxing the membrane "to compensate for the reduction
  of lift due to the gust" with a non-zero mean voltage, which is the lowering gust.

Cl0 is the lift of the model at hand at V = 0 (the ROM's output offset, the full-order model's
quasi-steady lift), so each model tracks its own 5 % step. The designs are built about V = 0
with deviations (``cl0 = 0``); :func:`law_about` moves a law to a model whose measurements are
absolute. Open loop is the ROM's inverse DC gain for the step (a constant V^2 that the ROM
says gives the step) and V = 0 for the gusts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
import numpy as np

from .._validate import finite, positive
from ..materials import V_MAX
from .design import LQG, PID
from .references import sine_reference, step_reference

__all__ = ["SCENARIO_KINDS", "PAPER_SCENARIOS", "Scenario", "ScenarioResult", "gust_comparison",
           "gust_periods", "high_frequency_rms", "law_about", "open_loop_v2", "run_rom", "run_coupled",
           "oscillation_amplitude", "reduction"]

SCENARIO_KINDS = ("step", "sine", "gust")


@dataclass(frozen=True)
class Scenario:
    """One closed-loop scenario.

    Attributes
    ----------
    name : str
    kind : {"step", "sine", "gust"}
    duration : float
        Length of the run in convective times c / V.
    fraction : float
        step: the raise of Cl_ref (0.05); sine: dCl (0.025). Fractions of Cl0.
    strouhal : float
        sine: St_Cl; gust: St_alpha.
    delta_deg : float
        gust: dalpha (deg), > 0 lowers the angle (see the module docstring).
    """

    name: str
    kind: str
    duration: float
    fraction: float = 0.0
    strouhal: float = 0.0
    delta_deg: float = 0.0

    def __post_init__(self):
        if self.kind not in SCENARIO_KINDS:
            raise ValueError(f"kind must be one of {SCENARIO_KINDS}, got {self.kind!r}")
        positive(self.duration, "duration")
        finite(self.fraction, "fraction")
        finite(self.delta_deg, "delta_deg")
        if self.kind in ("sine", "gust"):
            positive(self.strouhal, "strouhal")

    def reference(self, cl0, offset, dt, tc):
        """Cl_ref in the model's terms: ``offset`` plus the scenario's lift above Cl0 = ``cl0``
        (the base of the fractions): a constant or (times, values) samples at every dt (s);
        ``tc`` = c / V (s)."""
        if self.kind == "step":
            return offset + step_reference(cl0, self.fraction) - cl0
        if self.kind == "gust":
            return float(offset)
        t, v = sine_reference(cl0, self.fraction, self.strouhal, t_end=self.duration * tc, dt=dt,
                              velocity=1.0, chord=tc)
        return t, offset + v - cl0

    def gust(self, tc):
        """The gust: the change of the flow angle (deg) reaching the leading edge at t (s), the
        ``gust`` of :meth:`dewing.CoupledModel.run`; None except for gusts."""
        if self.kind != "gust":
            return None
        return lambda t: float(self.alpha_deviation(t / tc))

    def alpha_deviation(self, t_convective):
        """alpha - alpha0 (deg) at t* (the gust's input to a ROM with a gust channel)."""
        ts = np.asarray(t_convective, dtype=float)
        if self.kind != "gust":
            return np.zeros_like(ts)
        return -self.delta_deg * (1.0 - np.cos(2 * np.pi * self.strouhal * ts))

    @property
    def window(self):
        """(t*_start, t*_end) over which oscillation amplitudes are measured: the last gust or
        sine period."""
        if self.kind == "step":
            return 0.0, self.duration
        return max(0.0, self.duration - 1.0 / self.strouhal), self.duration


#: The paper's cases (Figs. 10-12). The paper does not give the slowest gust's St_alpha and
#: dalpha: St_alpha = 0.01 and 0.4 deg are this reproduction's choice. Durations are the
#: full-order runs' (a sine needs a period after its transient).
PAPER_SCENARIOS = {
    "step": Scenario("step", "step", 40.0, fraction=0.05),
    "sine_st0.02": Scenario("sine_st0.02", "sine", 60.0, fraction=0.025, strouhal=0.02),
    "sine_st0.04": Scenario("sine_st0.04", "sine", 40.0, fraction=0.025, strouhal=0.04),
    "gust_slow": Scenario("gust_slow", "gust", 100.0, strouhal=0.01, delta_deg=0.4),
    "gust_st0.02_0.1deg": Scenario("gust_st0.02_0.1deg", "gust", 75.0, strouhal=0.02, delta_deg=0.1),
    "gust_st0.02_0.4deg": Scenario("gust_st0.02_0.4deg", "gust", 75.0, strouhal=0.02, delta_deg=0.4),
}


@dataclass
class ScenarioResult:
    """One run of a scenario: arrays at every step (the start included).

    ``voltage_squared`` is the command in force over the step that ends at each sample (the
    recorder's convention), ``cl_ref`` the reference at each sample (NaN for open loop).
    ``saturated`` is the number of controller updates at which the command was clipped.
    """

    scenario: Scenario
    controller: str
    model: str
    time_convective: np.ndarray
    cl: np.ndarray
    cl_ref: np.ndarray
    alpha_deg: np.ndarray
    voltage_squared: np.ndarray
    saturated: int
    updates: int
    cl0: float

    @property
    def voltage(self):
        return np.sqrt(np.maximum(self.voltage_squared, 0.0))

    @property
    def saturated_time(self):
        """Convective time spent with the command clipped (0 <= V^2 <= V_max^2)."""
        dt = float(np.diff(self.time_convective[:2])[0]) if self.time_convective.size > 1 else 0.0
        return self.saturated * dt

    def amplitude(self, window=None, smooth=None):
        """Half the peak-to-peak lift over ``window`` (t*_start, t*_end), default the
        scenario's (its last period); ``smooth``: of the running mean over that many c/V
        (:func:`oscillation_amplitude`)."""
        return oscillation_amplitude(self.time_convective, self.cl,
                                     self.scenario.window if window is None else window, smooth)

    def tracking_response(self, window=None):
        """Gain and lag of Cl against Cl_ref at a sine scenario's St_Cl over ``window``
        (default the last period): both fitted by least squares with a mean, cos and sin at
        St_Cl; returns (|Cl| / |Cl_ref|, lag in degrees, lag in c/V)."""
        if self.scenario.kind != "sine" or not np.any(np.isfinite(self.cl_ref)):
            raise ValueError(f"{self.scenario.name!r}: a tracking response needs a closed-loop sine")
        t0, t1 = self.scenario.window if window is None else window
        t = self.time_convective
        sel = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        w = 2 * np.pi * self.scenario.strouhal * t[sel]
        X = np.column_stack([np.ones_like(w), np.cos(w), np.sin(w)])
        (_, ac, as_), (_, rc, rs) = (np.linalg.lstsq(X, y[sel], rcond=None)[0]
                                     for y in (self.cl, self.cl_ref))
        gain = float(np.hypot(ac, as_) / np.hypot(rc, rs))
        # y = A cos(w - phi): phi = atan2(s, c); the lag is phi_cl - phi_ref.
        lag = float(np.degrees(np.angle(np.exp(1j * (np.arctan2(as_, ac) - np.arctan2(rs, rc))))))
        return gain, lag, lag / 360.0 / self.scenario.strouhal

    def high_frequency_rms(self, window=None, strouhal=5.0):
        """The rms of Cl above St ``strouhal`` over ``window`` (default the whole run), as a
        fraction of Cl0 (:func:`high_frequency_rms`): the membrane modes' share (St 5-13)."""
        w = (0.0, float(self.time_convective[-1])) if window is None else window
        return high_frequency_rms(self.time_convective, self.cl, w, strouhal) / abs(self.cl0)

    def summary(self) -> dict:
        t0, _ = self.scenario.window
        sel = self.time_convective >= t0 - 1e-9
        out = {"scenario": self.scenario.name, "controller": self.controller, "model": self.model,
               "cl0": self.cl0, "cl_final": float(self.cl[-1]),
               "amplitude": self.amplitude(), "voltage_max": float(np.max(self.voltage)),
               "voltage_mean_window": float(np.mean(self.voltage[sel])),
               "saturated_updates": int(self.saturated),
               "saturated_time_convective": self.saturated_time, "updates": int(self.updates)}
        if self.scenario.kind == "step":
            target = self.cl0 * (1.0 + self.scenario.fraction)
            rise = (self.cl - self.cl0) / (target - self.cl0)
            hit = np.nonzero(rise >= 0.9)[0]
            out["rise_time_90"] = float(self.time_convective[hit[0]]) if hit.size else float("nan")
            out["overshoot"] = float(max(0.0, np.max(rise) - 1.0))
            out["final_error"] = float(self.cl[-1] / target - 1.0)
        if np.any(np.isfinite(self.cl_ref)):
            e = (self.cl - self.cl_ref)[sel]
            out["rms_error_window"] = float(np.sqrt(np.mean(e * e)))
            if self.scenario.kind == "sine":
                g, lag, lag_t = self.tracking_response()
                out.update({"tracking_gain": g, "tracking_lag_deg": lag, "tracking_lag_convective": lag_t})
        out["max_deviation"] = self.max_deviation()
        if self.time_convective.size > 10 and self.time_convective[1] - self.time_convective[0] < 0.1:
            out["cl_rms_above_st5"] = self.high_frequency_rms()
        return out

    def max_deviation(self, window=None):
        """The largest |Cl - Cl0| over ``window`` (t*_start, t*_end), default the scenario's
        (for a gust: the worst lift change the regulation to Cl0 left; open loop and closed
        loop alike)."""
        t0, t1 = self.scenario.window if window is None else window
        t = self.time_convective
        sel = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        return float(np.max(np.abs(self.cl[sel] - self.cl0)))

    def write(self, path):
        """HDF5 (atomic): the arrays and the summary as attributes."""
        from ..io import atomic_write_h5

        arrays = {k: getattr(self, k) for k in ("time_convective", "cl", "cl_ref", "alpha_deg",
                                                 "voltage_squared")}
        return atomic_write_h5(path, arrays, {"kind": "dewing.control.ScenarioResult",
                                              "scenario": dataclasses.asdict(self.scenario),
                                              "summary": self.summary()})


def read_result(path) -> ScenarioResult:
    """A :class:`ScenarioResult` from a file of :meth:`ScenarioResult.write`."""
    from ..io import read_h5

    arrays, attrs = read_h5(path)
    if attrs.get("kind") != "dewing.control.ScenarioResult":
        raise ValueError(f"{path}: not a scenario result (kind {attrs.get('kind')!r})")
    s = attrs["summary"]
    return ScenarioResult(Scenario(**attrs["scenario"]), s["controller"], s["model"],
                          saturated=s["saturated_updates"], updates=s["updates"], cl0=s["cl0"],
                          **arrays)


def oscillation_amplitude(t_convective, cl, window, smooth=None):
    """Half the peak-to-peak of ``cl`` for t* in ``window`` (t0, t1). ``smooth`` (c/V): of the
    centred running mean over that length instead (``scipy.ndimage.uniform_filter1d``, ends
    by the nearest sample), which removes the coupled model's step-to-step Cl scatter and
    membrane modes (St > 1 / smooth) and keeps a gust's lift (St 0.01-0.02: 1 c/V scales it
    by sinc(St) = 0.9993)."""
    t = np.asarray(t_convective, dtype=float)
    sel = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    if not np.any(sel):
        raise ValueError(f"window {window}: no samples in it")
    c = np.asarray(cl, dtype=float)
    if smooth is not None:
        from scipy.ndimage import uniform_filter1d

        n = max(1, int(round(positive(smooth, "smooth") / float(t[1] - t[0]))))
        c = uniform_filter1d(c, n, mode="nearest")
    c = c[sel]
    return 0.5 * float(np.max(c) - np.min(c))


def high_frequency_rms(t_convective, y, window, strouhal=5.0):
    """The rms over ``window`` (t0, t1) of the content of ``y`` above St ``strouhal``: a
    4th-order Butterworth high-pass run forward and backward (``scipy.signal``, zero phase) on
    the whole record, sampled uniformly in t*."""
    from scipy import signal as ss

    t = np.asarray(t_convective, dtype=float)
    fs = 1.0 / float(t[1] - t[0])
    st = positive(strouhal, "strouhal")
    if st >= 0.5 * fs:
        raise ValueError(f"strouhal: St {st:g} is above the record's Nyquist St {0.5 * fs:g}")
    sos = ss.butter(4, st, btype="high", fs=fs, output="sos")
    hp = ss.sosfiltfilt(sos, np.asarray(y, dtype=float))
    sel = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    return float(np.sqrt(np.mean(hp[sel] ** 2)))


def reduction(open_loop: ScenarioResult, closed: ScenarioResult, measure="amplitude", window=None):
    """1 - measure(closed) / measure(open): with "amplitude" (half the peak-to-peak lift, the
    paper's reduction of the lift oscillation) or "max_deviation" (the largest |Cl - Cl0|),
    over ``window`` (t*_start, t*_end; default each scenario's)."""
    if measure not in ("amplitude", "max_deviation"):
        raise ValueError(f"measure must be 'amplitude' or 'max_deviation', got {measure!r}")
    return 1.0 - getattr(closed, measure)(window) / getattr(open_loop, measure)(window)


def gust_periods(scenario: Scenario, duration=None):
    """The whole gust periods of a run of ``duration`` t* (default the scenario's), as
    windows (t*_start, t*_end): [0, T], [T, 2T], ... with T = 1 / St_alpha."""
    if scenario.kind != "gust":
        raise ValueError(f"scenario: {scenario.name!r} is not a gust")
    T = 1.0 / scenario.strouhal
    n = int(np.floor((scenario.duration if duration is None else duration) / T + 1e-9))
    return [(k * T, (k + 1) * T) for k in range(n)]


def gust_comparison(open_loop: ScenarioResult, closed: ScenarioResult, window=None) -> dict:
    """The gust rejection of one closed-loop run against the open loop of the same case over
    ``window`` (default the scenario's): the lift oscillation (half peak-to-peak) and its
    reduction (the paper's Fig. 12 measure), the worst lift loss max |Cl - Cl0| and its
    reduction, the voltage's largest and mean value, and the updates and convective time the
    command spent clipped at a limit (over the whole run, the controller's count)."""
    w = closed.scenario.window if window is None else tuple(window)
    t = closed.time_convective
    sel = (t >= w[0] - 1e-9) & (t <= w[1] + 1e-9)
    v = closed.voltage
    return {"window": list(w), "amplitude": closed.amplitude(w), "open_amplitude": open_loop.amplitude(w),
            "reduction": reduction(open_loop, closed, "amplitude", w),
            "amplitude_smoothed": closed.amplitude(w, smooth=1.0),
            "open_amplitude_smoothed": open_loop.amplitude(w, smooth=1.0),
            "reduction_smoothed": 1.0 - closed.amplitude(w, smooth=1.0) / open_loop.amplitude(w, smooth=1.0),
            "cl_rms_above_st5": closed.high_frequency_rms(w) if (t[1] - t[0]) < 0.1 else float("nan"),
            "max_deviation": closed.max_deviation(w), "open_max_deviation": open_loop.max_deviation(w),
            "reduction_max_deviation": reduction(open_loop, closed, "max_deviation", w),
            "voltage_max": float(np.max(v[sel])), "voltage_mean": float(np.mean(v[sel])),
            "saturated_updates": int(closed.saturated), "saturated_time_convective": closed.saturated_time,
            "time_at_zero_voltage_convective": float(np.count_nonzero(closed.voltage_squared[sel] <= 0.0)
                                                     * (t[1] - t[0])) if closed.controller != "open" else 0.0}


def law_about(law, offset, n_lift_references=None):
    """The same law for a model whose measured Cl and reference are ``offset`` above the
    terms it was designed in (the first measurement and the first ``n_lift_references``
    references, default all, shifted): for the PID e = Cl_ref - Cl is unchanged, for the LQG
    the operating point moves with them. Inputs after them (a gust probe) are not lifts.
    ``offset`` may be one value per measurement (Cl first, then pressure taps); the
    references move with the first."""
    m = law.n_measurements
    off = np.asarray(offset, dtype=float).ravel()
    if off.size not in (1, m):
        raise ValueError(f"offset: one value or one per measurement ({m}), got {off.size}")
    shift = np.zeros_like(law.w_op)
    shift[:m] = off if off.size == m else np.r_[off, np.zeros(m - 1)]
    lift = off[0]
    shift[m:] = lift if n_lift_references is None else 0.0
    if n_lift_references is not None:
        shift[m:m + n_lift_references] = lift
    return dataclasses.replace(law, w_op=law.w_op + shift)


def open_loop_v2(plant, lift_change):
    """The constant V^2 (V^2) that the linear plant (input 0 V^2, output 0 Cl deviations) says
    raises Cl by ``lift_change``: V^2 = dCl / G(0)."""
    from ._plant import as_statespace

    g0 = float(np.real(np.atleast_2d(as_statespace(plant).dcgain())[0, 0]))
    if g0 <= 0:
        raise ValueError(f"plant: DC gain dCl/dV^2 = {g0:g} is not positive")
    v2 = finite(lift_change, "lift_change") / g0
    if not 0 <= v2 <= V_MAX**2:
        raise ValueError(f"lift_change: a lift change of {lift_change:g} needs V^2 = {v2:g} V^2, outside "
                         f"[0, V_max^2]")
    return v2


def _measured_outputs(design):
    """The plant outputs a design measures: (0,) for the PID, the LQG's ``measurements``."""
    return tuple(getattr(design, "measurements", (0,)))


def _controller(design, dt, reference, offset, command, scenario=None, tc=None, feedforward=None):
    if design is None:
        if feedforward is not None:
            raise ValueError("feedforward: needs a feedback design (PID or LQG) to add to")
        return None
    if not isinstance(design, (PID, LQG)):
        raise ValueError("design must be a dewing.control.PID, LQG or None (open loop)")
    if feedforward is None:
        return law_about(design.law(dt), offset).to_core(reference, command=command)
    from .disturbance import with_feedforward

    gain, lead = feedforward
    lead = finite(lead, "feedforward lead")
    law = law_about(with_feedforward(design, dt, gain), offset, n_lift_references=1)
    t = dt * np.arange(int(np.ceil(scenario.duration * tc / dt - 1e-9)) + 1)
    probe = (t, scenario.alpha_deviation((t + lead * tc) / tc))
    return law.to_core([reference, probe], command=command)


def _label(design, feedforward=None):
    name = "open" if design is None else type(design).__name__.lower()
    return name + ("+ff" if feedforward is not None else "")


def run_rom(plant, cl0, scenario: Scenario, design=None, *, dt_convective=0.01, chord=None,
            velocity=None, open_loop_step=None, feedforward=None):
    """The scenario on a linear ROM in the C++ run loop (``dewing.rom.LinearSystem``, exact
    zero-order hold, V^2 clipped into [0, v_max^2]: see below).

    ``plant``: continuous ``control.StateSpace`` (or a ROM with ``to_statespace()``), input 0
    V^2 (V^2), optional input 1 the gust alpha - alpha0 (deg), output 0 Cl deviations from
    ``cl0`` (the ROM's lift at V = 0). ``design``: PID, LQG (built with cl0 = 0) or None;
    ``open_loop_step``: the constant V^2 of the open-loop step (default :func:`open_loop_v2`).
    ``feedforward``: (gain, lead) adds gust feed-forward (:mod:`dewing.control.disturbance`):
    -gain (V^2 per deg) times the gust measured ``lead`` convective times ahead of the wing.
    ``chord``, ``velocity`` (m, m/s) set the convective time: by default the plant's own (a
    ROM's training run), else the paper's 0.03 m and 1.445 m/s. V^2 is clipped into
    [0, v_max^2], v_max the design's (V_max without one).
    """
    from ..rom import LinearSystem
    from ..time import run
    from ._plant import as_statespace, flow_scales

    velocity, chord = flow_scales(plant, velocity, chord)
    # The actuator's limit: the design's (another membrane holds other voltages), else V_max.
    v_top = V_MAX if design is None else design.v_max
    sys = as_statespace(plant)
    tc = chord / velocity
    dt = positive(dt_convective, "dt_convective") * tc
    if scenario.kind == "gust" and sys.ninputs < 2:
        raise ValueError("plant: a gust scenario needs a gust input (input 1, alpha - alpha0 in deg)")
    inputs = ["V2"] + (["alpha"] if sys.ninputs > 1 else [])
    rows = list(_measured_outputs(design))  # Cl, then the pressure taps a multi-sensor LQG reads
    outputs = {"cl": 1} if len(rows) == 1 else {"cl": 1, "tap": len(rows) - 1}
    measured = ["cl"] + [f"tap[{i}]" for i in range(len(rows) - 1)]
    stepper = LinearSystem(np.asarray(sys.A), np.asarray(sys.B)[:, :len(inputs)], np.asarray(sys.C)[rows],
                           np.asarray(sys.D)[rows, :len(inputs)], inputs=inputs, outputs=outputs,
                           input_limits={"V2": (0.0, v_top**2)})
    t_end = scenario.duration * tc
    ref = scenario.reference(cl0, 0.0, dt, tc)
    ins = {}
    if len(inputs) > 1:
        ins["alpha"] = (lambda t: float(scenario.alpha_deviation(t / tc)))
    ctl = _controller(design, dt, ref, 0.0, "voltage_squared", scenario, tc, feedforward)
    if ctl is None:
        ins["V2"] = (open_loop_v2(sys, scenario.fraction * cl0) if open_loop_step is None
                     else open_loop_step) if scenario.kind == "step" else 0.0
    res = run(stepper, t_end, dt, inputs=ins, controller=ctl,
              measured=measured if ctl else None, commanded=["V2"] if ctl else None)
    t = res.time / tc
    return ScenarioResult(scenario, _label(design, feedforward), "rom", t, res.output("cl") + cl0,
                          _ref_at(ref, res.time, cl0, ctl), scenario.alpha_deviation(t),
                          res.input("V2"), ctl.saturated_updates if ctl else 0,
                          ctl.updates if ctl else 0, float(cl0))


def _ref_at(ref, t, offset, ctl):
    if ctl is None:
        return np.full(t.shape, np.nan)
    if isinstance(ref, tuple):
        return np.interp(t, ref[0], ref[1]) + offset
    return np.full(t.shape, float(ref) + offset)


def run_coupled(model, scenario: Scenario, design=None, *, dt_convective=0.01, cl0=None,
                open_loop_step=None, gust_mode="convected", checkpoint=None, progress=False,
                feedforward=None, taps=None):
    """The scenario in the full-order coupled model (``dewing.CoupledModel`` at its
    quasi-steady start at 0 V), the law in the C++ run loop commanding the voltage.

    ``cl0``: the model's lift at V = 0 (default: its Cl now). ``open_loop_step``: V^2 (V^2)
    of the open-loop step (required for an open-loop step: the ROM's :func:`open_loop_v2`).
    ``gust_mode``: "convected" (default: the gust reaches the leading edge as Eq. 16 from t = 0)
    or "boundary" (the paper's far-field angle, arriving after crossing the domain).
    ``feedforward``: as in :func:`run_rom`. ``taps``: for an LQG that measures pressure
    taps too (``measurements=(0, i, ...)``), the coupled model's output entries they are, in
    order (e.g. ``("pressure_jump[20]", "pressure_jump[40]")``); the law works about their
    values at the start, as about ``cl0``.
    """
    if model.time != 0.0:
        raise ValueError(f"model: a scenario starts at t = 0 (the quasi-steady start), the model is "
                         f"at t = {model.time:g} s")
    tc = model.flow.conditions.convective_time
    dt = positive(dt_convective, "dt_convective") * tc
    if cl0 is None:
        cl0 = float(model._core.outputs()[model._core.output_index("cl")])
    t_end = scenario.duration * tc
    ref = scenario.reference(cl0, cl0, dt, tc)
    n_taps = len(_measured_outputs(design)) - 1 if design is not None else 0
    taps = () if taps is None else tuple(str(x) for x in taps)
    if len(taps) != n_taps:
        raise ValueError(f"taps: the design measures {n_taps} pressure tap(s), got {len(taps)} names")
    offset = cl0
    if taps:
        y = model._core.outputs()
        offset = [cl0]
        offset += [float(y[model._core.output_index(name)]) for name in taps]
    ctl = _controller(design, dt, ref, offset, "voltage", scenario, tc, feedforward)
    voltage = None
    if ctl is None:
        if scenario.kind == "step":
            if open_loop_step is None:
                raise ValueError("open_loop_step: an open-loop step needs its V^2 (open_loop_v2)")
            voltage = math.sqrt(positive(open_loop_step, "open_loop_step"))
        else:
            voltage = 0.0
    h = model.run(t_end, dt, voltage=voltage, gust=scenario.gust(tc), gust_mode=gust_mode,
                  record_every=None, controller=ctl, checkpoint=checkpoint, progress=progress,
                  measured=("cl", *taps))
    if scenario.kind != "gust":
        gust = np.zeros_like(h.time)
    elif gust_mode == "convected":
        gust = h.gust_deg
    else:
        gust = h.alpha_deg - h.alpha_deg[0]
    return ScenarioResult(scenario, _label(design, feedforward), "full-order", h.time_convective, h.cl,
                          _ref_at(ref, h.time, 0.0, ctl), gust, h.voltage**2,
                          ctl.saturated_updates if ctl else 0, ctl.updates if ctl else 0,
                          float(cl0))
