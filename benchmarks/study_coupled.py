"""Verification studies of the coupled model (issue 8), each a rerunnable part writing a JSON
table (atomically) under ``--out`` and printing it; docs/fsi.md quotes the results.

Parts:

* ``reference`` -- the paper's reference case (alpha 4 deg, 0 V, Re 2500): the quasi-steady
  start on each fluid mesh preset (cl, camber y/c and where), then a dynamic run from it at two
  time steps (the long-time state against the steady one).
* ``tolerance`` -- a 300 V step (or with ``--signal harmonic`` the smooth Fig. 5 input) at
  several interface tolerances: cl and mid-chord deflection over ``--t-star`` against the
  tightest, and sub-iterations per step.
* ``pulse`` -- the coupled natural frequencies and damping about the ``--voltage`` equilibrium
  from the response to a short voltage pulse (ERA of V^2 -> mid-chord deflection and cl), in the
  paper's Table 1 form (St, 100 xi).
* ``fig5`` -- the open-loop response to V = 250 sin(2 pi 0.08 t*) (the paper's Fig. 5 case).

    python benchmarks/study_coupled.py reference --presets coarse quick --dt-star 0.02 0.01
    python benchmarks/study_coupled.py pulse --preset coarse --n-chord 100 --t-star 25
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

import dewing
from dewing import fsi
from dewing.io import atomic_write_json

PAPER = {"cl": 0.47, "camber": 0.020, "x_camber": 0.43, "strouhal": [0.34, 0.84, 1.36]}


def build(preset, n_chord, *, tolerance=1e-3, method="iqn-ils", **mesh_options):
    """The paper's reference case on a coupled mesh preset: (model, flow, structure)."""
    structure = dewing.StructuralModel(dewing.Membrane(n_chord=n_chord, supports="end_faces"))
    mesh = fsi.coupled_mesh(structure, preset, **mesh_options)
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    flow = dewing.FlowSolver(mesh, cond, bcs)
    model = dewing.CoupledModel(structure, flow, method=method, tolerance=tolerance)
    return model, flow, structure


def _camber(model):
    s = model.stepper.state
    y = np.asarray(s.deflection)
    j = int(np.argmax(np.abs(y)))
    c = model.structure.membrane.chord
    return float(y[j] / c), float(model.structure.x[j] / c)


def reference(a):
    rows = []
    for preset in a.presets:
        model, flow, _ = build(preset, a.n_chord, tolerance=a.coupling_tolerance)
        t0 = time.perf_counter()
        model.solve_quasi_steady(voltage=0.0, tolerance=1e-4)
        camber, xc = _camber(model)
        row = {"preset": preset, "cells": flow.mesh.n_cells, "n_chord": a.n_chord,
               "quasi_steady": {"cl": flow.coefficients()["cl"], "camber": camber,
                                "x_camber": xc, "iterations": model.quasi_steady_iterations,
                                "seconds": time.perf_counter() - t0},
               "dynamic": []}
        snap, tc = model.save(), flow.conditions.convective_time
        for dt_star in a.dt_star:
            model.restore(snap)
            t0 = time.perf_counter()
            h = model.run(a.t_star * tc, dt_star * tc)
            tail = h.time_convective >= a.t_star - 2.0
            row["dynamic"].append({
                "dt_star": dt_star, "t_star": a.t_star,
                "cl_end": float(h.cl[-1]), "cl_mean_last_2": float(np.mean(h.cl[tail])),
                "cl_range_last_2": float(np.ptp(h.cl[tail])),
                "camber_end": float(h.camber[-1, 0]), "x_camber_end": float(h.camber[-1, 1]),
                "sub_iterations_mean": float(np.mean(h.sub_iterations[1:])),
                "seconds": time.perf_counter() - t0})
        rows.append(row)
        print(json.dumps(row), flush=True)
    return {"paper": PAPER, "rows": rows}


def tolerance(a):
    rows = []
    for tol in a.tolerances:
        model, flow, _ = build(a.preset, a.n_chord, tolerance=tol)
        model.solve_quasi_steady(voltage=0.0, tolerance=1e-4)
        tc = flow.conditions.convective_time
        t0 = time.perf_counter()
        volts = a.voltage
        if a.signal == "harmonic":  # smooth: |V0 sin(2 pi 0.08 t*)|, the Fig. 5 input
            wave = dewing.signals.harmonic(a.voltage, tc, 0.08)
            volts = lambda t: abs(wave(t))  # noqa: E731
        h = model.run(a.t_star * tc, a.dt_star * tc, voltage=volts, record_every=None)
        mid = h.deflection.shape[1] // 2
        rows.append({"tolerance": tol, "cl": h.cl.tolist(), "deflection_mid": h.deflection[:, mid].tolist(),
                     "sub_iterations_mean": float(np.mean(h.sub_iterations[1:])),
                     "seconds": time.perf_counter() - t0})
        print(tol, rows[-1]["sub_iterations_mean"], h.cl[-1], h.deflection[-1, mid], flush=True)
    ref = rows[int(np.argmin(a.tolerances))]
    for r in rows:
        r["cl_error_max"] = float(np.max(np.abs(np.subtract(r["cl"], ref["cl"]))))
        r["deflection_error_max"] = float(np.max(np.abs(np.subtract(r["deflection_mid"],
                                                                     ref["deflection_mid"]))))
        r["deflection_scale"] = float(np.max(np.abs(ref["deflection_mid"])))
        print(f"tolerance {r['tolerance']:g}: {r['sub_iterations_mean']:.2f} sub-its, "
              f"cl error {r['cl_error_max']:.2e}, mid deflection error "
              f"{r['deflection_error_max'] / r['deflection_scale']:.2e} relative", flush=True)
    return {"preset": a.preset, "n_chord": a.n_chord, "dt_star": a.dt_star, "voltage": a.voltage,
            "signal": a.signal, "rows": [{k: v for k, v in r.items() if k not in ("cl", "deflection_mid")} for r in rows]}


def pulse(a):
    from dewing.rom.statespace import modal_table
    from dewing.rom.baselines import era

    model, flow, structure = build(a.preset, a.n_chord, tolerance=a.coupling_tolerance)
    model.solve_quasi_steady(voltage=a.voltage, tolerance=1e-4)
    tc = flow.conditions.convective_time
    v0, width = a.voltage, a.width * tc
    volts = lambda t: v0 + (a.pulse if t <= width + 1e-12 else 0.0)  # noqa: E731
    t0 = time.perf_counter()
    h = model.run(a.t_star * tc, a.dt_star * tc, voltage=volts, record_every=a.record_every)
    wall = time.perf_counter() - t0
    dt = np.diff(h.time).mean()
    u = h.voltage ** 2 - v0 ** 2
    mid = h.deflection.shape[1] // 2
    out = {"preset": a.preset, "cells": flow.mesh.n_cells, "n_chord": a.n_chord,
           "voltage": v0, "pulse": a.pulse, "width_star": a.width, "dt_star": a.dt_star,
           "t_star": a.t_star, "seconds": wall, "paper_strouhal": PAPER["strouhal"], "fits": {}}
    for name, y in (("deflection_mid", h.deflection[:, mid]), ("deflection_quarter",
                                                                h.deflection[:, mid // 2]),
                    ("cl", h.cl)):
        fit = era(u, y, dt, a.order, arx_order=3 * a.order, hankel_size=a.hankel)
        tab = modal_table(fit.system, structure.membrane.chord, flow.conditions.velocity).oscillatory()
        out["fits"][name] = {"strouhal": tab.strouhal.tolist(),
                             "damping_percent": (100 * tab.damping_ratio).tolist()}
        print(name, "\n", tab, flush=True)
    np.savez(Path(a.out) / "pulse_history.npz", t_star=h.time_convective, cl=h.cl,
             deflection=h.deflection, voltage=h.voltage)
    return out


def fig5(a):
    model, flow, _ = build(a.preset, a.n_chord, tolerance=a.coupling_tolerance)
    model.solve_quasi_steady(voltage=0.0, tolerance=1e-4)
    tc = flow.conditions.convective_time
    volts = dewing.signals.harmonic(250.0, tc, 0.08)
    t0 = time.perf_counter()
    h = model.run(a.t_star * tc, a.dt_star * tc, voltage=lambda t: abs(volts(t)))
    h.write(Path(a.out) / "fig5_history.h5", case={"voltage": "250 sin(2 pi 0.08 t*)",
                                                    "preset": a.preset, "n_chord": a.n_chord})
    late = h.time_convective > a.t_star / 2
    return {"preset": a.preset, "cells": flow.mesh.n_cells, "n_chord": a.n_chord,
            "dt_star": a.dt_star, "t_star": a.t_star, "seconds": time.perf_counter() - t0,
            "cl_min": float(h.cl[late].min()), "cl_max": float(h.cl[late].max()),
            "cl_mean": float(h.cl[late].mean()), "cl_0": float(h.cl[0]),
            "sub_iterations_mean": float(np.mean(h.sub_iterations[1:]))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=["reference", "tolerance", "pulse", "fig5"])
    ap.add_argument("--out", default="benchmarks/results")
    ap.add_argument("--presets", nargs="+", default=["coarse", "quick", "paper"])
    ap.add_argument("--preset", default="coarse")
    ap.add_argument("--n-chord", type=int, default=100)
    ap.add_argument("--dt-star", type=float, nargs="+", default=None)
    ap.add_argument("--t-star", type=float, default=None)
    ap.add_argument("--tolerances", type=float, nargs="+", default=[1e-2, 3e-3, 1e-3, 1e-4, 1e-5])
    ap.add_argument("--voltage", type=float, default=None)
    ap.add_argument("--pulse", type=float, default=50.0, help="pulse height (V) over the voltage")
    ap.add_argument("--width", type=float, default=0.1, help="pulse width (c/V)")
    ap.add_argument("--order", type=int, default=8, help="ERA order")
    ap.add_argument("--hankel", type=int, default=200)
    ap.add_argument("--record-every", type=float, default=0.02)
    ap.add_argument("--tag", default="", help="suffix of the result file's name")
    ap.add_argument("--signal", choices=["step", "harmonic"], default="step",
                    help="tolerance: a --voltage step, or |V sin(2 pi 0.08 t*)| (smooth)")
    ap.add_argument("--coupling-tolerance", type=float, default=1e-5,
                    help="interface tolerance (thicknesses) of reference, pulse and fig5")
    a = ap.parse_args(argv)
    defaults = {"reference": ([0.02, 0.01], 10.0, 0.0), "tolerance": ([0.01], 1.0, 300.0),
                "pulse": ([0.01], 25.0, 250.0), "fig5": ([0.01], 30.0, 250.0)}[a.part]
    a.dt_star = a.dt_star or defaults[0]
    if a.part != "reference":
        a.dt_star = a.dt_star[0]
    a.t_star = a.t_star or defaults[1]
    a.voltage = defaults[2] if a.voltage is None else a.voltage
    Path(a.out).mkdir(parents=True, exist_ok=True)
    res = {"reference": reference, "tolerance": tolerance, "pulse": pulse, "fig5": fig5}[a.part](a)
    res["dewing_version"] = dewing.__version__
    path = Path(a.out) / f"study_coupled_{a.part}{a.tag}.json"
    atomic_write_json(path, res)
    print("wrote", path)
    return res


if __name__ == "__main__":
    main()
