"""Benchmark of the coupled model: the chirp training run's cost per convective time.

The reference case (Re 2500, alpha 4 deg) on a coupled mesh preset, its quasi-steady start
(timed apart), then ``--t-star`` convective times of the paper's chirp (V0 ``--amplitude``,
St_v rising 0 -> 0.4 over T* = 90, here its first ``--t-star``) at ``--dt-star``. Prints the
wall time per convective time and per step, the sub-iterations per step, where the time goes
(flow, structure and the rest from the reports), the projected wall time of the whole T* = 90
run and peak memory; median of ``--repeats`` runs of the timed part.

    python benchmarks/bench_fsi.py --preset quick --n-chord 200 --t-star 0.5 --repeats 3
"""

import argparse
import resource
import statistics
import time

import numpy as np

from study_coupled import build  # the reference case on a coupled mesh preset

from dewing import signals


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="quick")
    ap.add_argument("--n-chord", type=int, default=200)
    ap.add_argument("--dt-star", type=float, default=0.01)
    ap.add_argument("--t-star", type=float, default=0.5, help="convective times timed per run")
    ap.add_argument("--amplitude", type=float, default=250.0)
    ap.add_argument("--method", default="iqn-ils")
    ap.add_argument("--tolerance", type=float, default=1e-5)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    model, flow, structure = build(a.preset, a.n_chord, tolerance=a.tolerance, method=a.method)
    mesh, cond = flow.mesh, flow.conditions
    t0 = time.perf_counter()
    state = model.solve_quasi_steady()
    t_quasi = time.perf_counter() - t0
    snap, tc = model.save(), cond.convective_time
    chirp = signals.chirp(a.amplitude, tc)
    walls, subits = [], []
    for _ in range(a.repeats):
        model.restore(snap)
        t0 = time.perf_counter()
        h = model.run(a.t_star * tc, a.dt_star * tc, voltage=lambda t: abs(chirp(t)),
                      record_every=None)
        walls.append(time.perf_counter() - t0)
        subits.append(float(np.mean(h.sub_iterations[1:])))
    wall = statistics.median(walls)
    steps = len(h.time) - 1
    res = {"cells": mesh.n_cells, "n_chord": a.n_chord, "dt_star": a.dt_star,
           "quasi_steady_s": t_quasi, "quasi_steady_iterations": model.quasi_steady_iterations,
           "camber": state.max_deflection / 0.03, "cl": float(h.cl[0]),
           "seconds_per_convective_time": wall / a.t_star, "ms_per_step": 1e3 * wall / steps,
           "sub_iterations_per_step": statistics.median(subits),
           "projected_training_run_h": wall / a.t_star * 90.0 / 3600.0,
           "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
    print(f"bench_fsi: {a.preset} coupled mesh ({mesh.n_cells} cells), {a.n_chord} elements, "
          f"dt* {a.dt_star}, {a.method} to {a.tolerance:g} thicknesses, median of {a.repeats}")
    print(f"  quasi-steady start {t_quasi:.1f} s ({model.quasi_steady_iterations} iterations): "
          f"cl {res['cl']:.4f}, y/c {res['camber']:.4f}")
    print(f"  chirp V0 {a.amplitude:g} V: {res['seconds_per_convective_time']:.1f} s per c/V, "
          f"{res['ms_per_step']:.0f} ms per step, {res['sub_iterations_per_step']:.2f} "
          f"sub-iterations per step; T* = 90 projected {res['projected_training_run_h']:.2f} h; "
          f"peak {res['peak_memory_mb']:.0f} MB")
    if a.json:
        from dewing.io import atomic_write_json
        atomic_write_json(a.json, res)
    return res


if __name__ == "__main__":
    main()
