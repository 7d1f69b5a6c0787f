"""The paper's control study (section IV.C) end to end, rerunnable: train, design, run, report.

    python benchmarks/control_scenarios.py train  [--t-star 8]        a short coupled chirp run
    python benchmarks/control_scenarios.py design [--history H.h5]    ROM, sweeps, bandwidths
    python benchmarks/control_scenarios.py fom --scenarios step --controllers open,pid,lqg
    python benchmarks/control_scenarios.py report                     table and figures

Everything goes to ``--out`` (default /work/shared-data/ctl, or a temporary folder with
DEWING_QUICK=1, which also shrinks the case to seconds). The full-order model is the reference
case (Re 2500, 1.445 m/s, alpha 4 deg) on the **coarse** coupled mesh (3 840 cells) about a
membrane of ``--n-chord`` elements, started at its quasi-steady state at 0 V. The aeroelastic
ROM is identified (dewing.rom.AeroelasticROM, two structural and two pressure modes) from a
coupled chirp history: ``--history`` (a dewing.fsi history file with its station pressures, or
``--pressure`` a file with them) or the ``train`` run's. Run the full-order
scenarios one at a time (OMP_NUM_THREADS=1).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import dewing
from dewing import fsi, rom, signals
from dewing.control import (LQG, PAPER_Q_INTEGRAL, PAPER_Q_INTEGRAL_SWEEP, PID, closed_loop,
                            gain_sweep, paper_q_states)
from dewing.control import scenarios as sc
from dewing.io import atomic_write_json, read_h5

QUICK = bool(int(os.environ.get("DEWING_QUICK", "0")))
VELOCITY, CHORD = 1.445, 0.03
TC = CHORD / VELOCITY
#: The paper's PID read as squared field (docs/control.md): K_p 5.4e13, K_i 8e15 (V/m)^2.
PAPER_PID_FIELD = (5.4e13, 8e15)


def build(n_chord, preset, tolerance=1e-4):
    """(structure, model, snapshot at the quasi-steady start, cl0). ``tolerance``: the
    coupling's interface tolerance in thicknesses. Cl follows the wall acceleration, whose error
    is the interface error over dt^2: at the default 1e-3 and dt* = 0.01 the coarse case's Cl
    scatters by +-0.1 from step to step (one sub-iteration a step), at 1e-4 and dt* = 0.02 by
    about 1e-3."""
    structure = dewing.StructuralModel(dewing.Membrane(n_chord=n_chord, supports="end_faces"))
    if QUICK:
        mesh = fsi.coupled_mesh(structure, None, n_around=48, n_across=16, first_cell_height=4e-4,
                                far_field_chords=8.0)
    else:
        mesh = fsi.coupled_mesh(structure, preset)
    cond = dewing.FlowConditions(reynolds=2500, velocity=VELOCITY, chord=CHORD, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    flow = dewing.FlowSolver(mesh, cond, bcs)
    model = dewing.CoupledModel(structure, flow, tolerance=tolerance)
    model.solve_quasi_steady(voltage=0.0, tolerance=1e-4)
    cl0 = float(model._core.outputs()[model._core.output_index("cl")])
    print(f"coupled model: {mesh.n_cells} cells, {n_chord} elements, cl0 {cl0:.4f} at 0 V",
          flush=True)
    return structure, model, model.save(), cl0


def train(a):
    """A chirp V = V0 |sin(2 pi St_v t*)|, St_v rising to ``--st-end`` over ``--t-star``,
    recorded every ``--record`` c/V (the history holds the station pressures)."""
    _, model, _, _ = build(a.n_chord, a.preset, a.tolerance)
    v = signals.chirp(a.amplitude, TC, a.st_end, a.t_star)

    def chirp(t):  # the structure takes V >= 0; the Maxwell stress sees V^2 alike
        return abs(v(t))

    t0 = time.perf_counter()
    hist = model.run(a.t_star * TC, a.dt * TC, voltage=chirp, record_every=a.record,
                     progress=a.progress)
    case = {"kind": "chirp", "amplitude": a.amplitude, "strouhal_end": a.st_end,
            "duration": a.t_star, "dt_star": a.dt, "n_chord": a.n_chord, "preset": a.preset,
            "tolerance": a.tolerance, "quick": QUICK, "wall_seconds": time.perf_counter() - t0}
    path = Path(a.out) / "train_chirp.h5"
    hist.write(path, case=case)
    print(f"train: {len(hist.time)} samples over t* = {a.t_star:g} in {case['wall_seconds']:.0f} s "
          f"-> {path}")


#: The ROM's n = k: three modes on the T* = 90 sweep with the added mass (its DC gain 5.33e-7
#: per V^2 against the full-order Fig. 5 run's mean 5.39e-7; n = k = 2 gives 3.6e-7; docs/control.md).
ROM_MODES = 3
#: The paper's Q for the pressure modes (1e2, 1.2e2), the third weighted as the second.
Q_PRESSURE = (1e2, 1.2e2, 1.2e2)


def _q_states(plant):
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
    if pressure is not None:
        arr["pressure_jump"] = np.asarray(pressure, dtype=float)[:arr["cl"].size].T
    return rom.AeroelasticROM.identify(
        string, arr["displacement"], arr["velocity"], arr["acceleration"], arr["pressure_jump"],
        arr["v2"], arr["cl"], dt=arr["dt"], n_modes=n_modes, chord=CHORD,
        velocity_inf=VELOCITY, taps=[0.25 * CHORD, 0.5 * CHORD], reference=0, added_mass=added_mass,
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


def _lqg(plant, q_integral):
    from dewing.control import low_pass

    flt = None if LQG_FILTER_ST is None else low_pass(LQG_FILTER_ST / TC, order=2)
    return LQG(plant, _q_states(plant), q_integral, lqr="discrete", noise_ratio=LQG_NOISE_RATIO,
               v_max=V_LIMIT, measurement_filter=flt)


def designs(plant, dt=None):
    """The chosen designs (PID, LQG); the LQG is None, with the reason printed, if the ROM
    refuses it (an unstable mode it cannot reach, ...)."""
    pid = PID(PID_KP, PID_KI, v_max=V_LIMIT)
    try:
        lqg = _lqg(plant, PAPER_Q_INTEGRAL * LQG_Q_SCALE)
    except ValueError as e:
        print(f"LQG refused on this ROM: {e}", flush=True)
        lqg = None
    return pid, lqg


def design(a):
    out = Path(a.out)
    hist_path = Path(a.history) if a.history else out / "train_chirp.h5"
    hist = fsi.read_history(hist_path)
    pressure = None
    if getattr(hist, "station_force", None) is None and hist.pressure_jump is None:
        # a history written before the coupled model recorded pressures
        pressure = read_h5(a.pressure or out / "train_chirp_pressure.h5")[0]["pressure_jump"]
    structure = dewing.StructuralModel(dewing.Membrane(n_chord=hist.x.size - 1, supports="end_faces"))
    model = identify(structure, hist, pressure)
    model.save(out / "rom.h5")
    print(model.modal_table())
    plant = model.to_statespace()
    st = np.logspace(-3, np.log10(0.5), 300)
    dt = a.dt * TC
    pid, lqg = designs(plant)
    kis = np.array([1e6, 2e6, 5e6, 1e7, 2e7, 4e7])
    pid_sweep = gain_sweep(plant, lambda ki: PID(PID_KP, ki, v_max=V_LIMIT), kis, name="K_i (V^2/s)", strouhal=st,
                           dt=dt)
    q = _q_states(plant)
    lqg_sweep = None
    if lqg is not None:
        lqg_sweep = gain_sweep(plant, lambda qi: _lqg(plant, qi),
                               np.asarray(PAPER_Q_INTEGRAL_SWEEP) * LQG_Q_SCALE, name="Q_i", strouhal=st, dt=dt)
        paper_sweep = gain_sweep(plant, lambda qi: _lqg(plant, qi),
                                 PAPER_Q_INTEGRAL_SWEEP, name="Q_i (paper's values)", strouhal=st,
                                 dt=dt)
    chosen = {"pid": closed_loop(plant, pid, dt=dt)}
    if lqg is not None:
        chosen["lqg"] = closed_loop(plant, lqg, dt=dt)
        if LQG_FILTER_ST is not None:  # the same LQG without its roll-off, for comparison
            chosen["lqg_unfiltered"] = closed_loop(plant, LQG(
                plant, q, lqg.q_integral, lqr="discrete", noise_ratio=LQG_NOISE_RATIO, v_max=V_LIMIT),
                dt=dt)
    res = {"rom": str(out / "rom.h5"), "history": str(hist_path),
           "modal_table": str(model.modal_table()),
           "dc_gain_cl_per_v2": float(np.real(plant.dcgain()[0, 0])), "cl0_rom": float(model.output_offset[0]),
           "dt_star": a.dt,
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
    sweeps = [("pid_sweep", pid_sweep), ("lqg_sweep", lqg_sweep)]
    if lqg is not None:
        sweeps.append(("lqg_paper_sweep", paper_sweep))
    for key, sw in sweeps:
        if sw is not None:
            res[key] = {"name": sw.name, "values": sw.values.tolist(), "stable": sw.stable.tolist(),
                        "bandwidths_st": sw.bandwidths().tolist(), "stability_limit": sw.stability_limit,
                        "h1_peak": [float(np.max(np.abs(r.H1))) for r in sw.responses]}
    atomic_write_json(out / "design.json", res)
    print(json.dumps({k: v for k, v in res.items() if k != "modal_table"}, indent=1, default=str))
    _sweep_figures(out, pid_sweep, lqg_sweep, pid.ki, PAPER_Q_INTEGRAL * LQG_Q_SCALE)
    _roll_off_figure(out, chosen, dt)


#: Strouhal numbers at which design.json reports the laws' gains (the bandwidth, the
#: aeroelastic mode, the ROM's top mode, and the coupled model's membrane modes at St 5-13).
ROLL_OFF_ST = (0.04, 0.36, 1.0, 2.0, 5.0, 11.0, 20.0)


def _roll_off_figure(out, loops, dt):
    """|K_y| (V^2 per unit Cl) and |L| against St for the chosen designs, to the Nyquist St."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dewing.io import atomic_savefig

    st = np.logspace(-3, np.log10(0.99 * 0.5 * TC / dt), 400)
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
    a1.set_title(f"laws on the design ROM, dt* = {dt / TC:g}")
    atomic_savefig(fig, out / "roll_off.png", dpi=110)
    plt.close(fig)


def _sweep_figures(out, pid_sweep, lqg_sweep, ki, qi):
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


def _gust_plant(out):
    """The ROM with the gust channel identified from the open-loop gust run (None before)."""
    path = out / "gust_channel.h5"
    if not path.exists():
        return None
    import control

    arrays, _ = read_h5(path)
    return control.ss(arrays["A"], arrays["B"], arrays["C"], arrays["D"])


def _identify_gust(out, plant, r, dt):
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
    print(f"gust channel: relative residual {g.relative_residual:.3g}, dCl/dalpha "
          f"{float(np.real(np.atleast_2d(p.dcgain())[0, 1])):.4g} per deg", flush=True)


def fom(a):
    out = Path(a.out)
    model_rom = rom.StateSpaceROM.load(out / "rom.h5")
    plant = model_rom.to_statespace()
    cl0_rom = float(model_rom.output_offset[0])
    stable = bool(np.max(np.linalg.eigvals(model_rom.A).real) < 0)
    pid, lqg = designs(plant)
    by_name = {"open": None, "pid": pid, "lqg": lqg}
    structure, model, snap, cl0 = build(a.n_chord, a.preset, a.tolerance)
    dt = a.dt * TC
    for name in a.scenarios.split(","):
        s = sc.PAPER_SCENARIOS[name]
        if a.t_star:
            s = sc.Scenario(s.name, s.kind, a.t_star, s.fraction, s.strouhal, s.delta_deg)
        for c in a.controllers.split(","):
            # "pid+ff", "lqg+ff": with gust feed-forward from a probe 2 c/V upstream (the gain
            # of the gust channel identified from the open-loop gust run).
            base, ff = (c[:-3], True) if c.endswith("+ff") else (c, False)
            design_ = by_name[base]
            if c != "open" and design_ is None:
                print(f"{name} {c}: skipped (no design on this ROM)")
                continue
            feedforward = None
            if ff:
                _, attrs = read_h5(out / "gust_channel.h5")
                feedforward = (float(attrs["feedforward_gain_v2_per_deg"]), 2.0)
            model.restore(snap)
            t0 = time.perf_counter()
            step_v2 = sc.open_loop_v2(plant, s.fraction * cl0) if s.kind == "step" else None
            try:
                r = sc.run_coupled(model, s, design_, dt_convective=a.dt, cl0=cl0,
                                   open_loop_step=step_v2, progress=a.progress,
                                   feedforward=feedforward)
            except (ValueError, RuntimeError) as e:  # dewing's solver errors; the next run goes on
                print(f"{name} {c}: FAILED after {time.perf_counter() - t0:.0f} s: "
                      f"{type(e).__name__}: {e}", flush=True)
                continue
            r.model = f"full-order ({'quick' if QUICK else a.preset} mesh, {a.n_chord} elements)"
            r.write(out / f"fom_{name}_{c}.h5")
            print(f"{name} {c}: {time.perf_counter() - t0:.0f} s, {json.dumps(r.summary())}", flush=True)
            if s.kind == "gust" and c == "open" and stable and not (
                    a.keep_gust_channel and (out / "gust_channel.h5").exists()):
                _identify_gust(out, plant, r, dt)
            rom_plant = _gust_plant(out) if s.kind == "gust" else plant
            if not stable or rom_plant is None:
                print(f"{name} {c}: no ROM prediction ({'unstable ROM' if not stable else 'no gust channel yet'})")
                continue
            rr = sc.run_rom(rom_plant, cl0_rom, s, design_, dt_convective=a.dt,
                            open_loop_step=None if step_v2 is None else
                            sc.open_loop_v2(plant, s.fraction * cl0_rom), feedforward=feedforward)
            rr.write(out / f"rom_{name}_{c}.h5")


def report(a):
    out = Path(a.out)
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
    gust = _gust_report(out, a.dt)
    atomic_write_json(out / "report.json", {"runs": rows, "gust": gust})
    for r in rows:
        print({k: (round(v, 5) if isinstance(v, float) else v) for k, v in r.items()})
    print(json.dumps(gust, indent=1))
    _scenario_figures(out)


#: The paper's reductions of the lift oscillation (section IV.C.3, Fig. 12), both controllers.
PAPER_GUST_REDUCTION = {"gust_slow": 0.70, "gust_st0.02_0.1deg": 0.08, "gust_st0.02_0.4deg": 0.04}


def matrix(a):
    """The gust matrix (Fig. 12's cases) and the step and sine runs of ``--out``: every
    closed loop against its open loop, full-order and ROM, per gust period
    (``scenarios.gust_comparison``), with the ROM's linear periodic-state prediction
    1 - |H2 / H2_open| at St_alpha (through the gust channel); to ``--results`` (JSON)."""
    out = Path(a.out)
    model_rom = rom.StateSpaceROM.load(out / "rom.h5")
    pid, lqg = designs(model_rom.to_statespace())
    gp = _gust_plant(out)
    res = {"out": str(out), "lqg_measurement_filter_st": LQG_FILTER_ST, "gust": {}, "runs": {}}
    for path in sorted(out.glob("fom_*.h5")):
        r = sc.read_result(path)
        rp = out / path.name.replace("fom_", "rom_")
        row = {"full_order": r.summary(), "dt_star": float(r.time_convective[1] - r.time_convective[0]),
               "t_star_end": float(r.time_convective[-1])}
        if rp.exists():
            row["rom"] = sc.read_result(rp).summary()
        res["runs"][path.stem[4:]] = row
    for name, paper in PAPER_GUST_REDUCTION.items():
        op, orom = out / f"fom_{name}_open.h5", out / f"rom_{name}_open.h5"
        if not op.exists():
            continue
        ol, olr = sc.read_result(op), sc.read_result(orom) if orom.exists() else None
        case = {"paper_reduction": paper, "strouhal": ol.scenario.strouhal,
                "delta_deg": ol.scenario.delta_deg, "controllers": {}}
        for c, d in (("pid", pid), ("lqg", lqg)):
            fp, rp = out / f"fom_{name}_{c}.h5", out / f"rom_{name}_{c}.h5"
            if not fp.exists():
                continue
            cl = sc.read_result(fp)
            t_end = min(cl.time_convective[-1], ol.time_convective[-1])
            periods = sc.gust_periods(cl.scenario, t_end)
            entry = {"dt_star": float(cl.time_convective[1] - cl.time_convective[0]),
                     "t_star_end": float(cl.time_convective[-1]),
                     "full_order": [sc.gust_comparison(ol, cl, w) for w in periods]}
            if rp.exists() and olr is not None:
                rr = sc.read_result(rp)
                entry["rom"] = [sc.gust_comparison(olr, rr, w) for w in periods
                                if w[1] <= rr.time_convective[-1] + 1e-9]
            if gp is not None and d is not None:
                f = closed_loop(gp, d, dt=entry["dt_star"] * TC, disturbance=1).frequency_response(
                    [cl.scenario.strouhal])
                entry["rom_linear_periodic_reduction"] = float(1 - abs(f.H2[0]) / abs(f.H2_open[0]))
                # The ROM over three periods (the full-order runs cover one or two): its third.
                s3 = dataclasses.replace(cl.scenario, duration=3.0 / cl.scenario.strouhal)
                cl0_rom = float(model_rom.output_offset[0])
                o3 = sc.run_rom(gp, cl0_rom, s3, None, dt_convective=entry["dt_star"])
                c3 = sc.run_rom(gp, cl0_rom, s3, d, dt_convective=entry["dt_star"])
                entry["rom_third_period"] = sc.gust_comparison(o3, c3, sc.gust_periods(s3)[-1])
            case["controllers"][c] = entry
        res["gust"][name] = case
    path = Path(a.results)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(path, res)
    for name, case in res["gust"].items():
        for c, e in case["controllers"].items():
            for k, fo in enumerate(e["full_order"]):
                ro = e.get("rom", [])[k] if k < len(e.get("rom", [])) else {}
                print(f"{name} {c} period {fo['window']}: full-order amplitude {fo['amplitude']:.4f} "
                      f"(open {fo['open_amplitude']:.4f}) reduction {fo['reduction']:+.1%}, "
                      f"ROM {ro.get('reduction', float('nan')):+.1%}, worst loss reduction "
                      f"{fo['reduction_max_deviation']:+.1%} (ROM {ro.get('reduction_max_deviation', float('nan')):+.1%}), "
                      f"V max {fo['voltage_max']:.0f}, saturated {fo['saturated_time_convective']:.2f} c/V; "
                      f"linear {e.get('rom_linear_periodic_reduction', float('nan')):+.1%}, paper {case['paper_reduction']:.0%}")
    print(f"-> {path}")


def _gust_report(out, dt_star):
    """With the identified gust channel: H2 through it (rejection bandwidths) and the ROM's
    gust responses with feed-forward (a probe 2 c/V upstream of a frozen gust)."""
    gp = _gust_plant(out)
    if gp is None:
        return None
    from dewing.control.disturbance import feedforward_gain

    model_rom = rom.StateSpaceROM.load(out / "rom.h5")
    plant = model_rom.to_statespace()
    pid, lqg = designs(plant)
    st = np.logspace(-3, np.log10(0.5), 300)
    k = feedforward_gain(gp)
    res = {"feedforward_gain_v2_per_deg": k}
    for name, d in (("pid", pid), ("lqg", lqg)):
        if d is None:
            continue
        cl = closed_loop(gp, d, dt=dt_star * TC, disturbance=1)
        res[f"{name}_gust_rejection_bandwidth_st"] = cl.frequency_response(st).rejection_bandwidth
    for path in sorted(out.glob("fom_gust*_open.h5")):
        s = sc.read_result(path).scenario
        ol = sc.run_rom(gp, float(model_rom.output_offset[0]), s, None, dt_convective=dt_star)
        for name, d in (("pid", pid), ("lqg", lqg)):
            if d is None:
                continue
            fb = sc.run_rom(gp, float(model_rom.output_offset[0]), s, d, dt_convective=dt_star)
            ff = sc.run_rom(gp, float(model_rom.output_offset[0]), s, d, dt_convective=dt_star,
                            feedforward=(k, 2.0))
            ff.write(out / f"rom_{s.name}_{name}+ff.h5")
            for m in ("amplitude", "max_deviation"):
                res[f"{s.name}_{name}_rom_reduction_{m}"] = sc.reduction(ol, fb, m)
                res[f"{s.name}_{name}+ff_rom_reduction_{m}"] = sc.reduction(ol, ff, m)
    return res


def _scenario_figures(out):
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("train", "design", "fom", "report", "matrix", "all"))
    ap.add_argument("--out", default=None)
    ap.add_argument("--preset", default="coarse")
    ap.add_argument("--n-chord", type=int, default=10 if QUICK else 40)
    ap.add_argument("--dt", type=float, default=0.02, help="time step in c/V")
    ap.add_argument("--t-star", type=float, default=None)
    ap.add_argument("--amplitude", type=float, default=250.0)
    ap.add_argument("--st-end", type=float, default=0.4)
    ap.add_argument("--record", type=float, default=0.02)
    ap.add_argument("--tolerance", type=float, default=1e-4,
                    help="coupling interface tolerance (thicknesses)")
    ap.add_argument("--history", default=None)
    ap.add_argument("--pressure", default=None)
    ap.add_argument("--scenarios", default="step")
    ap.add_argument("--controllers", default="open,pid,lqg")
    ap.add_argument("--progress", action="store_true")
    ap.add_argument("--results", default="benchmarks/results/control_fom_matrix.json",
                    help="matrix: the JSON to write")
    ap.add_argument("--keep-gust-channel", action="store_true",
                    help="keep --out's gust_channel.h5 (one channel for every gust case) instead of "
                         "refitting it to each open-loop gust run")
    a = ap.parse_args(argv)
    if a.out is None:
        a.out = tempfile.mkdtemp(prefix="dewing_ctl_") if QUICK else "/work/shared-data/ctl"
    Path(a.out).mkdir(parents=True, exist_ok=True)
    if a.command in ("train", "all"):
        b = argparse.Namespace(**vars(a))
        b.t_star = a.t_star or (4.0 if QUICK else 16.0)
        train(b)
    if a.command in ("design", "all"):
        design(a)
    if a.command in ("fom", "all"):
        b = argparse.Namespace(**vars(a))
        if QUICK:
            b.t_star = b.t_star or 1.0
        fom(b)
    if a.command in ("report", "all"):
        report(a)
    if a.command == "matrix":
        matrix(a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
