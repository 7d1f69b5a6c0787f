"""The control study of the paper's section IV.C on a coupled history: the aeroelastic ROM,
the PID and LQG designs with their sweeps, the gust channel and the figures. Moved here from
benchmarks/control_scenarios.py (which is now its command line) so that the reproduction
pipeline (:mod:`dewing.reproduce`) and the script design alike; the reasons for each constant
are in docs/control.md."""

from __future__ import annotations

import numpy as np

from .. import rom
from ..control import (LQG, PAPER_Q_INTEGRAL, PAPER_Q_INTEGRAL_SWEEP, PID, closed_loop,
                       gain_sweep, paper_q_states)
from ..control import scenarios as sc
from ..io import read_h5

#: The paper's reference case, V_inf (m/s) and c (m), and its convective time c / V_inf (s): the
#: default of the functions that are given a bare plant (``tc=``); the others take the scales of
#: the ROM they are given (:func:`convective_time`), so that another case designs alike.
VELOCITY, CHORD = 1.445, 0.03
TC = CHORD / VELOCITY
#: The paper's PID read as squared field (docs/control.md): K_p 5.4e13, K_i 8e15 (V/m)^2.
PAPER_PID_FIELD = (5.4e13, 8e15)
#: The strouhal grid of the designs' frequency responses and sweeps.
STROUHAL = np.logspace(-3, np.log10(0.5), 300)
#: The PID sweep's K_i (V^2/s), Fig. 8.
PID_KI_SWEEP = (1e6, 2e6, 5e6, 1e7, 2e7, 4e7)


#: The ROM's n = k: three modes on the T* = 90 sweep with the added mass (its DC gain 5.33e-7
#: per V^2 against the full-order Fig. 5 run's mean 5.39e-7; n = k = 2 gives 3.6e-7; docs/control.md).
ROM_MODES = 3
#: The paper's Q for the pressure modes (1e2, 1.2e2), the third weighted as the second.
Q_PRESSURE = (1e2, 1.2e2, 1.2e2)


def convective_time(model):
    """c / V_inf (s) of a ROM (a :class:`~dewing.rom.StateSpaceROM` with its ``chord`` and
    ``velocity``); ValueError naming the ROM if it has none."""
    if getattr(model, "chord", None) is None or getattr(model, "velocity", None) is None:
        raise ValueError("model: the ROM has no chord and velocity (identify it with chord= and "
                         "velocity_inf=): its convective time is unknown")
    return float(model.chord) / float(model.velocity)


def _scales(model):
    """The ROM's chord and velocity as keywords (validated by :func:`convective_time`)."""
    convective_time(model)
    return {"chord": float(model.chord), "velocity": float(model.velocity)}


def q_states(plant):
    k = sum(1 for n in plant.state_labels if str(n).startswith("a_f"))
    return paper_q_states(plant, pressure=Q_PRESSURE[:k])


def identify(structure, hist, pressure=None, n_modes=ROM_MODES, added_mass=True):
    """The aeroelastic ROM (Eqs. 9-12) of the history, identified as the ROM study identifies
    it (benchmarks/rom_from_coupled_data.py, docs/rom.md): the string model of the prestressed
    membrane with the history's first sample (the quasi-steady state at 0 V) as the reference
    deflection of Eq. 8 and as the equilibrium (``reference=0``), the pressure jump from the
    recorded station forces (``rom.history_arrays``), the first ``n_modes`` vacuum modes and
    pressure POD modes, and the added mass (``added_mass``: Eq. 10 as printed gives unstable
    ROMs on the T* = 90 sweep, docs/rom.md). ``pressure`` (m, N): the pressure jump of a history written before the
    coupled model recorded its station forces."""
    string = rom.string_from_structure(structure, reference_deflection=hist.deflection[0])
    arr = rom.history_arrays(hist, string)
    # The history's scales: t* = t V_inf / c.
    chord = float(structure.membrane.chord)
    velocity = chord * float(hist.time_convective[-1]) / float(hist.time[-1])
    if pressure is not None:
        arr["pressure_jump"] = np.asarray(pressure, dtype=float)[:arr["cl"].size].T
    return rom.AeroelasticROM.identify(
        string, arr["displacement"], arr["velocity"], arr["acceleration"], arr["pressure_jump"],
        arr["v2"], arr["cl"], dt=arr["dt"], n_modes=n_modes, chord=chord,
        velocity_inf=velocity, taps=[0.25 * chord, 0.5 * chord], reference=0, added_mass=added_mass,
        training_case={"history_samples": int(arr["cl"].size), "dt": arr["dt"]})


#: The chosen designs on the coupled model's ROM, by the paper's own criteria (section IV.C):
#: PID, the largest K_i of the sweep whose |H1| stays <= 1 (no step overshoot) at a tenth of
#: the paper's K_p (read as squared field: 1.35e5 V^2 gives |H1| peaks >= 2 at the aeroelastic
#: mode for every stable K_i); LQG, the paper's Q on the states, Q_i where the rejection
#: bandwidth is St ~ 0.04 (the paper's 1e10 under its normalisation is 1e8 here: the paper's
#: sweep 0.6e10 ... 1.6e10 is shown scaled by 1e-2), LQR discrete (dlqr at the run's sample
#: time; the continuous gain applied at dt* = 0.02 destabilises the discrete loop).
#: On the T* = 90 data's ROM (docs/control.md), whose Cl has a direct feedthrough from V^2 (the
#: added mass): the paper's noise ratio 1e5 gives an LQG that leans on that feedthrough (unstable
#: when D is 0.4 of the ROM's, and in the coupled model within 1.3 c/V); a ratio of 10 is robust
#: to D from 0 to 1, a feedthrough spread over two samples and the plant's gain scaled by 0.5 ... 3,
#: with Q_i = 2e7 (the paper's 1e10 scaled by 2e-3) for a rejection bandwidth of St 0.037.
PID_KP, PID_KI = 1.35e4, 5e6
LQG_Q_SCALE = 2e-3
LQG_NOISE_RATIO = 10.0
#: The actuator limit of the designs: below the membrane's slack voltage (475 V at prestretch
#: 1.02; a 471 V command went slack in the coupled model), not the paper's 500 V.
V_LIMIT = 450.0
#: The LQG's roll-off (issue 10; docs/control.md "Roll-off"): a second-order Butterworth
#: low-pass at St 0.25 on the measured Cl, built into the design plant (LQG measurement_filter).
#: Without it (None) the LQG's gain at St ~11 is ten times the PID's and drives the coupled
#: model's membrane modes until the structure fails (t* 17.1 in the step).
LQG_FILTER_ST = 0.25
#: The PID's optional roll-off (``PID(..., rolloff=)``, "pidr" in control_scenarios.py): the same
#: second-order Butterworth at St 0.25 on its proportional path. On the design ROM it leaves the
#: rejection bandwidth (St 0.0327) and the phase margin (88 deg) as they were, the gain margin
#: 4.40 -> 4.52, and lowers the law's gain at St 11 from 1.31e4 to 1.53e3 V^2 per unit Cl (the
#: integral's K_i / w). Off in the chosen design (the paper's law).
PID_ROLLOFF_ST = 0.25
#: The LQG's design plant: the ROM with its V^2 input through the lead-lag W = 1 - k tau s /
#: (tau s + 1) (dewing.control.correction) fitted to the full-order closed-loop step of the
#: LQG designed on the bare ROM (ctl10's fom_step_lqg.h5, dt* 0.01, t* 1-40: k 0.496,
#: tau* 2.85; the replay's rms error 0.0020 -> 0.00075, and on the held-out PID step, LQG sine
#: and 0.1 deg gust 0.0016 -> 0.0008, 0.0026 -> 0.0008, 0.0014 -> 0.0007). The full-order lift
#: builds up more slowly than the ROM's; designed on the bare ROM the LQG's integral winds up
#: over that lag and the full-order step overshot by 19 % (docs/control.md). None: the bare ROM.
LQG_INPUT_LAG = (0.496, 2.85)
#: Strouhal numbers at which design.json reports the laws' gains (the bandwidth, the
#: aeroelastic mode, the ROM's top mode, and the coupled model's membrane modes at St 5-13).
ROLL_OFF_ST = (0.04, 0.36, 1.0, 2.0, 5.0, 11.0, 20.0)
#: The paper's reductions of the lift oscillation (section IV.C.3, Fig. 12), both controllers.
PAPER_GUST_REDUCTION = {"gust_slow": 0.70, "gust_st0.02_0.1deg": 0.08, "gust_st0.02_0.4deg": 0.04}


def design_plant(plant, corrected=False, tc=TC):
    """The plant the LQG is designed on: the ROM, with ``corrected`` (and ``LQG_INPUT_LAG``
    set) its V^2 input through the fitted lead-lag (``dewing.control.correction``; its tau in
    c / V_inf, ``tc`` the plant's, s)."""
    from ..control.correction import with_input_lag

    if not corrected or LQG_INPUT_LAG is None:
        return plant
    return with_input_lag(plant, LQG_INPUT_LAG[0], LQG_INPUT_LAG[1] * tc)


def lqg_design(plant, q_integral, filtered=True, tc=TC, corrected=False, measurements=(0,)):
    """The study's LQG with integral weight ``q_integral`` on the ROM ``plant``;
    ``filtered=False``: without its roll-off (the paper's design, for comparison). ``tc``: the
    plant's c / V_inf (s), which places the roll-off at St ``LQG_FILTER_ST``.
    ``corrected=True``: designed on :func:`design_plant` (the lag fitted to the v5 coarse
    80-element coupled model; the default False is the bare ROM, ctl10's design and the
    reproduction pipeline's, whose ROMs are of other cases); ``measurements``: the ROM's
    outputs measured (0 is Cl; 1, 2 the pressure taps at x/c 0.25, 0.5)."""
    from ..control import low_pass

    flt = None if (LQG_FILTER_ST is None or not filtered) else low_pass(LQG_FILTER_ST / tc, order=2)
    q = q_states(plant)
    dp = design_plant(plant, corrected, tc)
    q = np.concatenate([np.zeros(dp.nstates - q.size), q])  # no weight on the lag's state
    return LQG(dp, q, q_integral, lqr="discrete", noise_ratio=LQG_NOISE_RATIO,
               v_max=V_LIMIT, measurement_filter=flt, measurements=measurements)


def designs(plant, dt=None, log=print, tc=TC, corrected=False, measurements=(0,),
            pid_rolloff=False, q_integral=None):
    """The chosen designs (PID, LQG); the LQG is None, with the reason logged, if the ROM
    refuses it (an unstable mode it cannot reach, ...). ``tc``: the plant's c / V_inf (s).
    ``corrected``, ``measurements``: of the LQG (:func:`lqg_design`); ``q_integral``: its
    Q_i (default the chosen 2e7); ``pid_rolloff``: the PID with its roll-off
    (``PID_ROLLOFF_ST``)."""
    from ..control import low_pass

    pid = PID(PID_KP, PID_KI, v_max=V_LIMIT,
              rolloff=low_pass(PID_ROLLOFF_ST / tc, order=2) if pid_rolloff else None)
    qi = PAPER_Q_INTEGRAL * LQG_Q_SCALE if q_integral is None else q_integral
    try:
        lqg = lqg_design(plant, qi, tc=tc, corrected=corrected, measurements=measurements)
    except ValueError as e:
        log(f"LQG refused on this ROM: {e}")
        lqg = None
    return pid, lqg



def sweep_figures(out, pid_sweep, lqg_sweep, ki, qi):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dewing.io import atomic_savefig

    for name, sw, sel in (("fig8_pid_ki_sweep", pid_sweep, ki), ("fig9_lqg_qi_sweep", lqg_sweep, qi)):
        if sw is None:
            continue
        axes = sw.plot(selected=sel)
        axes[0, 0].legend(fontsize=6)
        fig = axes[0, 0].figure
        fig.suptitle(f"{name}: {sw.name} (stability limit {sw.stability_limit:.3g})")
        atomic_savefig(fig, out / f"{name}.png", dpi=110)
        plt.close(fig)


def gust_plant(out):
    """The ROM with the gust channel identified from the open-loop gust run (None before)."""
    path = out / "gust_channel.h5"
    if not path.exists():
        return None
    import control

    arrays, _ = read_h5(path)
    return control.ss(arrays["A"], arrays["B"], arrays["C"], arrays["D"])


def identify_gust(out, plant, r, dt, log=print):
    """Fit the gust channel to an open-loop gust run (V = 0) and save it."""
    from dewing.control.disturbance import feedforward_gain, identify_gust_channel

    # The recorded inputs at sample k are those held over the step ending there.
    g = identify_gust_channel(plant, dt, r.voltage_squared[1:], r.alpha_deg[1:], r.cl[:-1] - r.cl0)
    from dewing.io import atomic_write_h5

    p = g.plant
    atomic_write_h5(out / "gust_channel.h5", {"A": np.asarray(p.A), "B": np.asarray(p.B),
                                              "C": np.asarray(p.C), "D": np.asarray(p.D)},
                    {"relative_residual": g.relative_residual, "d_gust": g.d_gust,
                     "feedforward_gain_v2_per_deg": feedforward_gain(p),
                     "dc_gain_cl_per_deg": float(np.real(np.atleast_2d(p.dcgain())[0, 1])),
                     "from": r.scenario.name})
    log(f"gust channel: relative residual {g.relative_residual:.3g}, dCl/dalpha "
          f"{float(np.real(np.atleast_2d(p.dcgain())[0, 1])):.4g} per deg")



def gust_report(out, dt_star, log=print, rom_path=None):
    """With the identified gust channel: H2 through it (rejection bandwidths) and the ROM's
    gust responses with feed-forward (a probe 2 c/V upstream of a frozen gust)."""
    gp = gust_plant(out)
    if gp is None:
        return None
    from dewing.control.disturbance import feedforward_gain

    model_rom = rom.StateSpaceROM.load(out / "rom.h5" if rom_path is None else rom_path)
    plant = model_rom.to_statespace()
    tc = convective_time(model_rom)
    pid, lqg = designs(plant, log=log, tc=tc)
    st = np.logspace(-3, np.log10(0.5), 300)
    k = feedforward_gain(gp)
    res = {"feedforward_gain_v2_per_deg": k}
    for name, d in (("pid", pid), ("lqg", lqg)):
        if d is None:
            continue
        cl = closed_loop(gp, d, dt=dt_star * tc, disturbance=1, **_scales(model_rom))
        res[f"{name}_gust_rejection_bandwidth_st"] = cl.frequency_response(st).rejection_bandwidth
    for path in sorted(out.glob("fom_gust*_open.h5")):
        s = sc.read_result(path).scenario
        ol = sc.run_rom(gp, float(model_rom.output_offset[0]), s, None, dt_convective=dt_star,
                        **_scales(model_rom))
        for name, d in (("pid", pid), ("lqg", lqg)):
            if d is None:
                continue
            fb = sc.run_rom(gp, float(model_rom.output_offset[0]), s, d, dt_convective=dt_star,
                            **_scales(model_rom))
            ff = sc.run_rom(gp, float(model_rom.output_offset[0]), s, d, dt_convective=dt_star,
                            feedforward=(k, 2.0), **_scales(model_rom))
            ff.write(out / f"rom_{s.name}_{name}+ff.h5")
            for m in ("amplitude", "max_deviation"):
                res[f"{s.name}_{name}_rom_reduction_{m}"] = sc.reduction(ol, fb, m)
                res[f"{s.name}_{name}+ff_rom_reduction_{m}"] = sc.reduction(ol, ff, m)
    return res


def scenario_figures(out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dewing.io import atomic_savefig

    names = sorted({p.name.split("_", 1)[1].rsplit("_", 1)[0] for p in out.glob("fom_*.h5")})
    for name in names:
        # Lift relative to each model's own Cl0 (the ROM's 0.514, the coupled model's 0.495).
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6.5, 5.5))
        for path in sorted(out.glob(f"fom_{name}_*.h5")):
            r = sc.read_result(path)
            (ln,) = ax1.plot(r.time_convective, 100 * (r.cl / r.cl0 - 1), lw=0.8,
                             label=f"{r.controller} full-order")
            ax2.plot(r.time_convective, r.voltage, color=ln.get_color())
            rp = out / path.name.replace("fom_", "rom_")
            if rp.exists():
                rr = sc.read_result(rp)
                ax1.plot(rr.time_convective, 100 * (rr.cl / rr.cl0 - 1), "--", color=ln.get_color(),
                         lw=1.2, label=f"{r.controller} ROM")
                ax2.plot(rr.time_convective, rr.voltage, "--", color=ln.get_color(), lw=1.0)
            if np.any(np.isfinite(r.cl_ref)):
                ax1.plot(r.time_convective, 100 * (r.cl_ref / r.cl0 - 1), "k:", lw=0.8)
        ax1.set_ylabel("Cl / Cl0 - 1 (%)")
        ax2.set_ylabel("V (V)")
        ax2.set_xlabel("t*")
        ax1.legend(fontsize=7)
        ax1.set_title(f"{name}: coarse coupled model (solid) and ROM (dashed)")
        atomic_savefig(fig, out / f"scenario_{name}.png", dpi=110)
        plt.close(fig)


def design_study(model, dt, log=print, figures=None):
    """The designs on the ROM ``model`` (a ``dewing.rom.StateSpaceROM``) sampled every ``dt``
    (s): the chosen PID and LQG (with its roll-off, and without it for comparison), their
    closed-loop bandwidths, margins and gains at ``ROLL_OFF_ST``, the PID K_i sweep (Fig. 8),
    the LQG Q_i sweeps (Fig. 9, scaled and at the paper's values); with ``figures`` (a folder)
    the roll-off figure ``roll_off.png`` there. Returns ``(summary dict, pid sweep, lqg sweep
    or None)``."""
    plant = model.to_statespace()
    st = STROUHAL
    tc, sc_ = convective_time(model), _scales(model)
    pid, lqg = designs(plant, log=log, tc=tc)
    pid_sweep = gain_sweep(plant, lambda ki: PID(PID_KP, ki, v_max=V_LIMIT), np.array(PID_KI_SWEEP),
                           name="K_i (V^2/s)", strouhal=st, dt=dt, **sc_)
    q = q_states(plant)
    lqg_sweep = paper_sweep = None
    if lqg is not None:
        lqg_sweep = gain_sweep(plant, lambda qi: lqg_design(plant, qi, tc=tc),
                               np.asarray(PAPER_Q_INTEGRAL_SWEEP) * LQG_Q_SCALE, name="Q_i", strouhal=st,
                               dt=dt, **sc_)
        paper_sweep = gain_sweep(plant, lambda qi: lqg_design(plant, qi, tc=tc),
                                 PAPER_Q_INTEGRAL_SWEEP, name="Q_i (paper's values)", strouhal=st,
                                 dt=dt, **sc_)
    chosen = {"pid": closed_loop(plant, pid, dt=dt, **sc_)}
    if lqg is not None:
        chosen["lqg"] = closed_loop(plant, lqg, dt=dt, **sc_)
        if LQG_FILTER_ST is not None:  # the same LQG without its roll-off, for comparison
            chosen["lqg_unfiltered"] = closed_loop(plant, lqg_design(plant, lqg.q_integral,
                                                                     filtered=False, tc=tc),
                                                   dt=dt, **sc_)
    res = {"modal_table": str(model.modal_table()),
           "dc_gain_cl_per_v2": float(np.real(np.atleast_2d(plant.dcgain())[0, 0])), "cl0_rom": float(model.output_offset[0]),
           "dt_star": dt / tc,
           "pid": {"kp_v2": pid.kp, "ki_v2_per_s": pid.ki, "field_gains": list(pid.field_gains()),
                   "paper_field_gains": PAPER_PID_FIELD},
           "lqg": {"q_integral": PAPER_Q_INTEGRAL * LQG_Q_SCALE, "q_states": q.tolist(),
                   "noise_ratio": LQG_NOISE_RATIO, "v_max": V_LIMIT,
                   "measurement_filter": None if LQG_FILTER_ST is None else
                   {"kind": "butterworth", "order": 2, "cutoff_st": LQG_FILTER_ST},
                   "refused": lqg is None}, "lqg_unfiltered": {}, "roll_off_st": list(ROLL_OFF_ST)}
    for name, cl in chosen.items():
        r = cl.frequency_response(st)
        m = cl.margins()
        res[name].update({"controller_gain_v2_per_cl": cl.controller_gain(ROLL_OFF_ST).tolist(),
                          "loop_gain": cl.loop_gain(ROLL_OFF_ST).tolist()})
        res[name].update({"stable": bool(cl.stable), "tracking_bandwidth_st": r.tracking_bandwidth,
                          "rejection_bandwidth_st": r.rejection_bandwidth,
                          "h1_peak": float(np.max(np.abs(r.H1))),
                          "gain_margin": m[0], "phase_margin_deg": m[1],
                          "gain_crossover_st": m[2], "phase_crossover_st": m[3]})
    sweeps = [("pid_sweep", pid_sweep), ("lqg_sweep", lqg_sweep), ("lqg_paper_sweep", paper_sweep)]
    for key, sw in sweeps:
        if sw is not None:
            res[key] = {"name": sw.name, "values": sw.values.tolist(), "stable": sw.stable.tolist(),
                        "bandwidths_st": sw.bandwidths().tolist(), "stability_limit": sw.stability_limit,
                        "h1_peak": [float(np.max(np.abs(r.H1))) for r in sw.responses]}
    if figures is not None:
        roll_off_figure(figures, chosen, dt)
    return res, pid_sweep, lqg_sweep


def roll_off_figure(out, loops, dt):
    """|K_y| (V^2 per unit Cl) and |L| against St for the chosen designs, to the Nyquist St."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dewing.io import atomic_savefig

    first = next(iter(loops.values()))
    tc = first.chord / first.velocity
    st = np.logspace(-3, np.log10(0.99 * 0.5 * tc / dt), 400)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6.5, 5.5))
    for name, cl in loops.items():
        if name == "lqg" and LQG_FILTER_ST is not None:
            name = f"lqg, Butterworth at St {LQG_FILTER_ST:g} on Cl"
        a1.loglog(st, cl.controller_gain(st), label=name)
        a2.loglog(st, cl.loop_gain(st), label=name)
    a2.axhline(1.0, color="k", lw=0.5)
    a1.set_ylabel("|K_y| (V^2 per unit Cl)")
    a2.set_ylabel("|L| = |K_y G|")
    a2.set_xlabel("St")
    a1.legend(fontsize=7)
    a1.set_title(f"laws on the design ROM, dt* = {dt / tc:g}")
    atomic_savefig(fig, out / "roll_off.png", dpi=110)
    plt.close(fig)


def scenario_rows(out):
    """The summaries of the full-order scenario runs ``fom_*.h5`` in ``out`` with the ROM's
    predicted amplitude beside each and, for gusts, the reduction against the open loop."""
    rows = []
    for path in sorted(out.glob("fom_*.h5")):
        r = sc.read_result(path)
        rp = out / path.name.replace("fom_", "rom_")
        rr = sc.read_result(rp) if rp.exists() else None
        row = r.summary()
        row["rom_amplitude"] = rr.amplitude() if rr else None
        rows.append(row)
    opens = {r["scenario"]: r for r in rows if r["controller"] == "open"}
    for r in rows:
        o = opens.get(r["scenario"])
        gust = o is not None and r["scenario"].startswith("gust")
        r["reduction"] = (1 - r["amplitude"] / o["amplitude"]) if gust else None
        r["reduction_max_deviation"] = (1 - r["max_deviation"] / o["max_deviation"]) if gust else None
    return rows


def rom_prediction(out, model_rom, r, design, dt_star, feedforward=None, log=print,
                   keep_gust_channel=False, corrected=False):
    """The ROM's run of the full-order result ``r``'s scenario with the same ``design`` (and
    ``feedforward``), written to ``out/rom_SCENARIO_CONTROLLER.h5``; for the open-loop gust run
    the gust channel is first identified from ``r`` (``identify_gust``; with
    ``keep_gust_channel`` an existing ``out/gust_channel.h5`` is kept, one channel for every
    gust case). None (logged why) if the ROM is unstable or a gust run has no gust channel
    yet. ``corrected``: on the ROM with the fitted input lag (:func:`design_plant`), written to
    ``out/romc_SCENARIO_CONTROLLER.h5``."""
    plant = model_rom.to_statespace()
    cl0_rom = float(model_rom.output_offset[0])
    stable = bool(np.max(np.linalg.eigvals(model_rom.A).real) < 0)
    s = r.scenario
    if s.kind == "gust" and r.controller == "open" and stable and not (
            keep_gust_channel and (out / "gust_channel.h5").exists()):
        identify_gust(out, plant, r, dt_star * convective_time(model_rom), log=log)
    rom_plant = gust_plant(out) if s.kind == "gust" else plant
    if corrected and rom_plant is not None:
        rom_plant = design_plant(rom_plant, True, convective_time(model_rom))
    if not stable or rom_plant is None:
        log(f"{s.name} {r.controller}: no ROM prediction "
            f"({'unstable ROM' if not stable else 'no gust channel yet'})")
        return None
    step_v2 = sc.open_loop_v2(plant, s.fraction * cl0_rom) if s.kind == "step" else None
    rr = sc.run_rom(rom_plant, cl0_rom, s, design, dt_convective=dt_star, open_loop_step=step_v2,
                    feedforward=feedforward, **_scales(model_rom))
    rr.write(out / f"{'romc' if corrected else 'rom'}_{s.name}_{r.controller}.h5")
    return rr
