"""Benchmark of the stepping protocol: the run loop's per-step overhead and the cost of a
snapshot and a restore, against the step they serve.

1. Run-loop overhead: the structural model (``--n-chord`` elements) stepped ``--steps`` times
   by a bare loop of ``step`` calls, and by the C++ run loop with a voltage signal, a recorder
   of every output at every step and a progress observer; the median over ``--repeats`` of each,
   alternated, and their ratio.
2. Snapshot and restore: ``save`` + ``restore`` against one ``step`` on the quick membrane
   mesh (flow, fixed and moving mesh) and on the structural model: median times and ratios.

    python benchmarks/bench_time.py [--repeats 5] [--steps 200] [--json out.json]
"""

import argparse
import os
import resource
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import dewing  # noqa: E402
from dewing import _core  # noqa: E402


def loop_overhead(n_chord, steps, repeats):
    """Per-step wall time of a bare loop of ``step`` calls (the voltage set before each), of
    the C++ run loop with the same voltage as a signal (the driver itself), and of the run loop
    with a recorder of every output at every step and a progress observer; the three in turn,
    ``repeats`` times, medians and ratios to the bare loop."""
    model = dewing.StructuralModel(dewing.Membrane(n_chord=n_chord))
    dt = 1e-4
    volts = lambda t: 200.0 * np.sin(300.0 * t) ** 2  # noqa: E731
    sig = dewing.time.signal(volts, 0.0, steps * dt, dt, "voltage")
    times = {"bare": [], "driver": [], "recorded": []}

    def fresh():
        ts = model.time_stepper()
        ts._core.set_actuation(model.actuation(pressure_jump=0.6))
        return ts._core

    for _ in range(repeats):
        core = fresh()
        t0 = time.perf_counter()
        for k in range(steps):
            core.set_input(0, sig((k + 1) * dt))
            core.step(dt)
        times["bare"].append((time.perf_counter() - t0) / steps)
        core = fresh()
        t0 = time.perf_counter()
        _core.time.run(core, steps * dt, dt, [_core.time.SignalInput(0, sig)])
        times["driver"].append((time.perf_counter() - t0) / steps)
        core = fresh()
        obs = [_core.time.SignalInput(0, sig), _core.time.Recorder(0.0),
               _core.time.Progress(lambda *a: None, 0.2)]
        t0 = time.perf_counter()
        _core.time.run(core, steps * dt, dt, obs)
        times["recorded"].append((time.perf_counter() - t0) / steps)
    med = {k: statistics.median(v) for k, v in times.items()}
    return {"bare_step_ms": 1e3 * med["bare"], "run_loop_step_ms": 1e3 * med["driver"],
            "recorded_step_ms": 1e3 * med["recorded"],
            "driver_overhead": med["driver"] / med["bare"] - 1.0,
            "recorder_overhead": med["recorded"] / med["bare"] - 1.0,
            "pairwise_driver_overhead": statistics.median(
                d / b - 1.0 for d, b in zip(times["driver"], times["bare"]))}


def median_seconds(fn, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def restore_cost(repeats):
    res = {}
    mesh = dewing.fv.membrane_mesh("quick")
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    s = dewing.FlowSolver(mesh, cond, bcs)
    s.solve_steady(tolerance=1e-3)
    dt = 0.01 * cond.convective_time
    x0 = s.mesh.nodes
    for moving in (False, True):
        def nodes(k):
            return x0 + (np.array([0.0, 1e-6 * k]) if moving else 0.0)

        for k in range(3):
            s.step(dt, nodes=nodes(k + 1) if moving else None)
        step_t, save_t, restore_t = [], [], []
        for r in range(repeats):
            t0 = time.perf_counter()
            snap = s.save()
            save_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            s.step(dt, nodes=nodes(4 + r) if moving else None)
            step_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            s.restore(snap)
            restore_t.append(time.perf_counter() - t0)
        key = "flow_moving" if moving else "flow_fixed"
        st, sv, rs = (statistics.median(v) for v in (step_t, save_t, restore_t))
        res[key] = {"cells": mesh.n_cells, "step_ms": 1e3 * st, "save_ms": 1e3 * sv,
                    "restore_ms": 1e3 * rs, "restore_over_step": rs / st,
                    "save_over_step": sv / st}
    model = dewing.StructuralModel(dewing.Membrane())
    ts = model.time_stepper()
    ts.step(1e-4, pressure_jump=0.6)
    snap = ts.save()
    st = median_seconds(lambda: (ts.step(1e-4, pressure_jump=0.6), ts.restore(snap)), repeats)
    sv = median_seconds(lambda: ts.save(), repeats)
    rs = median_seconds(lambda: ts.restore(snap), repeats)
    res["structure"] = {"step_ms": 1e3 * (st - rs), "save_ms": 1e3 * sv, "restore_ms": 1e3 * rs,
                        "restore_over_step": rs / (st - rs)}
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--n-chord", type=int, default=800)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    res = {"loop": loop_overhead(a.n_chord, a.steps, a.repeats), "restore": restore_cost(a.repeats)}
    res["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    lo = res["loop"]
    print(f"bench_time: median of {a.repeats}")
    print(f"  structural step ({a.n_chord} elements): bare loop {lo['bare_step_ms']:.3f} ms, "
          f"C++ run loop with a signal {lo['run_loop_step_ms']:.3f} ms "
          f"(driver overhead {100 * lo['driver_overhead']:+.2f} %, pairwise "
          f"{100 * lo['pairwise_driver_overhead']:+.2f} %), with a recorder of every output "
          f"and progress {lo['recorded_step_ms']:.3f} ms ({100 * lo['recorder_overhead']:+.2f} %)")
    for k, v in res["restore"].items():
        print(f"  {k:12s} step {v['step_ms']:8.2f} ms, save {v['save_ms']:.3f} ms, restore "
              f"{v['restore_ms']:.3f} ms ({100 * v['restore_over_step']:.2f} % of a step)")
    print(f"  peak memory {res['peak_memory_mb']:.0f} MB")
    if a.json:
        from dewing.io import atomic_write_json
        atomic_write_json(a.json, res)
    return res


if __name__ == "__main__":
    main()
