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
from dewing.control import scenarios as sc
from dewing.io import atomic_write_json, read_h5
# The study's designs and figures (moved to the package for dewing.reproduce):
from dewing.control import closed_loop
from dewing.reproduce.control_study import design_plant
from dewing.reproduce.control_study import (CHORD, LQG_FILTER_ST, LQG_NOISE_RATIO,  # noqa: F401
                                            LQG_Q_SCALE, PAPER_GUST_REDUCTION, PAPER_PID_FIELD,
                                            PID_KI, PID_KP, Q_PRESSURE, ROLL_OFF_ST, ROM_MODES,
                                            TC, V_LIMIT, VELOCITY, design_study, designs,
                                            gust_plant, gust_report, identify, identify_gust,
                                            lqg_design, q_states, rom_prediction,
                                            scenario_figures, scenario_rows, sweep_figures)

QUICK = bool(int(os.environ.get("DEWING_QUICK", "0")))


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
    res, pid_sweep, lqg_sweep = design_study(model, a.dt * TC, figures=out)
    res = {"rom": str(out / "rom.h5"), "history": str(hist_path), **res}
    atomic_write_json(out / "design.json", res)
    print(json.dumps({k: v for k, v in res.items() if k != "modal_table"}, indent=1, default=str))
    sweep_figures(out, pid_sweep, lqg_sweep, res["pid"]["ki_v2_per_s"], res["lqg"]["q_integral"])


def designs_by_name(plant):
    """The runs' designs by their names in the file names: "pid", "lqg" (ctl10's: the LQG
    designed on the bare ROM), "lqgc" (designed on the ROM with the input lag fitted to the
    full-order step, control_study.design_plant), "lqgcp" (the same measuring the ROM's two
    pressure taps too), "pidr" (the PID with its roll-off); "open": None."""
    pid, lqg = designs(plant)
    _, lqgc = designs(plant, corrected=True)
    _, lqgcp = designs(plant, corrected=True, measurements=(0, 1, 2))
    pidr, _ = designs(plant, pid_rolloff=True)
    return {"open": None, "pid": pid, "pidr": pidr, "lqg": lqg, "lqgc": lqgc, "lqgcp": lqgcp}


def periodic_open_loop(ol, t_end):
    """An open-loop gust run extended to ``t_end`` (t*) by repeating its last whole period
    (the open loop is periodic after its first: the St 0.02 runs' two periods differ by 1-2 %
    in amplitude, docs/control.md), for closed loops run longer than their open loop; ``ol``
    itself if it is long enough."""
    t = ol.time_convective
    if t[-1] >= t_end - 1e-9:
        return ol
    T = 1.0 / ol.scenario.strouhal
    dt = float(t[1] - t[0])
    n_per = int(round(T / dt))
    last = slice(t.size - 1 - n_per, t.size - 1)  # one period of samples ending at the last
    reps = int(np.ceil((t_end - t[-1]) / T))
    ext = {k: np.concatenate([getattr(ol, k)] + [getattr(ol, k)[last]] * reps)
           for k in ("cl", "cl_ref", "alpha_deg", "voltage_squared")}
    tt = dt * np.arange(ext["cl"].size)
    return dataclasses.replace(ol, time_convective=tt, **ext)


def fom(a):
    out = Path(a.out)
    model_rom = rom.StateSpaceROM.load(out / "rom.h5")
    plant = model_rom.to_statespace()
    by_name = designs_by_name(plant)
    structure, model, snap, cl0 = build(a.n_chord, a.preset, a.tolerance)
    for name in a.scenarios.split(","):
        s = sc.PAPER_SCENARIOS[name]
        if a.t_star:
            s = sc.Scenario(s.name, s.kind, a.t_star, s.fraction, s.strouhal, s.delta_deg)
        for c in a.controllers.split(","):
            # "pid+ff", "lqg+ff": with gust feed-forward from a probe 2 c/V upstream (the gain
            # of the gust channel identified from the open-loop gust run).
            base, ff = (c[:-3], True) if c.endswith("+ff") else (c, False)
            if "-qi" in base:  # "lqgc-qi1.2e7": that LQG with another Q_i
                base, qi = base.split("-qi")
                design_ = designs(plant, corrected=base.startswith("lqgc"), q_integral=float(qi),
                                  measurements=(0, 1, 2) if base == "lqgcp" else (0,))[1]
            else:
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
                # A multi-sensor LQG reads the coupled model's pressure jump at the ROM's taps.
                n_taps = len(getattr(design_, "measurements", (0,))) - 1
                taps = [f"pressure_jump[{round(x / CHORD * a.n_chord)}]"
                        for x in model_rom.taps[:n_taps]]
                r = sc.run_coupled(model, s, design_, dt_convective=a.dt, cl0=cl0,
                                   open_loop_step=step_v2, progress=a.progress,
                                   feedforward=feedforward, taps=taps)
            except (ValueError, RuntimeError) as e:  # dewing's solver errors; the next run goes on
                print(f"{name} {c}: FAILED after {time.perf_counter() - t0:.0f} s: "
                      f"{type(e).__name__}: {e}", flush=True)
                continue
            r.controller = c  # the design's name here ("lqgc", ...), as the file's
            r.model = f"full-order ({'quick' if QUICK else a.preset} mesh, {a.n_chord} elements)"
            r.write(out / f"fom_{name}_{c}.h5")
            print(f"{name} {c}: {time.perf_counter() - t0:.0f} s, {json.dumps(r.summary())}", flush=True)
            for corr in (False, True):
                rom_prediction(out, model_rom, r, design_, a.dt, feedforward,
                               keep_gust_channel=a.keep_gust_channel, corrected=corr)


def report(a):
    out = Path(a.out)
    rows = scenario_rows(out)
    gust = gust_report(out, a.dt)
    atomic_write_json(out / "report.json", {"runs": rows, "gust": gust})
    for r in rows:
        print({k: (round(v, 5) if isinstance(v, float) else v) for k, v in r.items()})
    print(json.dumps(gust, indent=1))
    scenario_figures(out)


def matrix(a):
    """The gust matrix (Fig. 12's cases) and the step and sine runs of ``--out``: every
    closed loop against its open loop, full-order and ROM, per gust period
    (``scenarios.gust_comparison``), with the ROM's linear periodic-state prediction
    1 - |H2 / H2_open| at St_alpha (through the gust channel); to ``--results`` (JSON)."""
    out = Path(a.out)
    model_rom = rom.StateSpaceROM.load(out / "rom.h5")
    by_name = designs_by_name(model_rom.to_statespace())
    gp = gust_plant(out)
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
        for c, d in by_name.items():
            fp, rp = out / f"fom_{name}_{c}.h5", out / f"rom_{name}_{c}.h5"
            if d is None or not fp.exists():
                continue
            cl = sc.read_result(fp)
            t_end = cl.time_convective[-1]
            olp = periodic_open_loop(ol, t_end)
            periods = sc.gust_periods(cl.scenario, t_end)
            entry = {"dt_star": float(cl.time_convective[1] - cl.time_convective[0]),
                     "t_star_end": float(cl.time_convective[-1]),
                     "open_loop_t_star_end": float(ol.time_convective[-1]),
                     "full_order": [sc.gust_comparison(olp, cl, w) for w in periods]}
            for prefix in ("rom", "romc"):
                rp = out / f"{prefix}_{name}_{c}.h5"
                if rp.exists() and olr is not None:
                    rr = sc.read_result(rp)
                    olrp = periodic_open_loop(olr, rr.time_convective[-1])
                    entry[prefix] = [sc.gust_comparison(olrp, rr, w) for w in periods
                                     if w[1] <= rr.time_convective[-1] + 1e-9]
            # The ROM's linear periodic prediction, on the bare ROM and on the ROM with the
            # input lag (romc): the two differ for every law, the lag slowing the V^2 path.
            for prefix, g in (("rom", gp), ("romc", None if gp is None else design_plant(gp, True))):
                if g is None:
                    continue
                f = closed_loop(g, d, dt=entry["dt_star"] * TC, disturbance=1).frequency_response(
                    [cl.scenario.strouhal])
                entry[f"{prefix}_linear_periodic_reduction"] = float(1 - abs(f.H2[0]) / abs(f.H2_open[0]))
                # The ROM over three periods: its third.
                s3 = dataclasses.replace(cl.scenario, duration=3.0 / cl.scenario.strouhal)
                cl0_rom = float(model_rom.output_offset[0])
                o3 = sc.run_rom(g, cl0_rom, s3, None, dt_convective=entry["dt_star"])
                c3 = sc.run_rom(g, cl0_rom, s3, d, dt_convective=entry["dt_star"])
                entry[f"{prefix}_third_period"] = sc.gust_comparison(o3, c3, sc.gust_periods(s3)[-1])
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
