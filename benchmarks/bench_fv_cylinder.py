"""Benchmark of the flow solver: vortex shedding behind a circular cylinder at Re = 100.

Published (Williamson 1996; Park, Kwon and Choi 1998; the issue's band): Strouhal number
St = f D / V = 0.160-0.170, mean drag coefficient 1.30-1.40, lift amplitude ~0.33.

The run starts from the free stream with a brief incidence pulse (alpha = 5 deg for
t* < ``--pulse``) that breaks the symmetry, advances with BDF2 at ``dt*`` = dt V / D until
``--t-end``, and measures over t* > ``--t-start`` (periodic shedding):

* St from the upward zero crossings of cl - mean(cl) (linearly interpolated) and, as a check,
  from the peak of the Hann-windowed FFT of cl (parabolic interpolation of the peak);
* mean cd over the whole number of periods between the first and the last crossing;
* cl amplitude: half the mean peak-to-peak per period;
* wall time per step and per shedding period.

Prints progress every ``--progress`` convective times and the results; ``--json`` writes them
(atomically: a temporary file renamed over the target).

    python benchmarks/bench_fv_cylinder.py --n-around 192 --n-radial 128 --far-field 40 \\
        --dt-star 0.05 --t-end 200 --json fv_cylinder.json
"""

import argparse
import json
import os
import tempfile
import time

import numpy as np

from dewing.analysis import periodic_statistics


def shedding_statistics(t, cl, cd):
    """St, mean cd and cl amplitude of periodic histories (``dewing.analysis``).

    t : convective times (t V / D) of the samples, uniformly spaced; cl, cd : coefficients.
    """
    try:
        s = periodic_statistics(t, cl, cd)
    except ValueError as e:
        raise RuntimeError(f"{e} (longer --t-end?)") from None
    return {
        "strouhal": s["frequency"],
        "strouhal_fft": s["frequency_fft"],
        "strouhal_period_spread": s["period_spread"],
        "periods_measured": s["periods"],
        "cd_mean": s["other_mean"],
        "cd_amplitude": s["other_amplitude"],
        "cl_amplitude": s["amplitude"],
        "cl_mean": s["mean"],
    }


def write_json_atomically(path, data):
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".bench_fv_cylinder.", suffix=".json")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(data, f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def run(a):
    import dewing
    from dewing import fv

    if a.preset is not None:  # the preset's mesh (fv.CYLINDER_PRESETS) replaces the three
        p = fv.CYLINDER_PRESETS[a.preset]
        a.n_around, a.n_radial, a.far_field = (p[k] for k in ("n_around", "n_radial",
                                                              "far_field_diameters"))
    mesh = fv.cylinder_mesh(diameter=1.0, n_around=a.n_around, n_radial=a.n_radial,
                            far_field_diameters=a.far_field)
    cond = dewing.FlowConditions(reynolds=a.reynolds, velocity=1.0, chord=1.0, alpha_deg=0.0,
                                 mach=a.mach)
    solver = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": a.boundary})
    print(f"bench_fv_cylinder: Re {a.reynolds}, M {a.mach}, {a.n_around} x {a.n_radial} = "
          f"{mesh.n_cells} cells, far field {a.far_field} D ({a.boundary}), dt* {a.dt_star}, "
          f"t* 0-{a.t_end} (measured from {a.t_start}), "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}", flush=True)
    n = int(round(a.t_end / a.dt_star))
    t, cl, cd, its, wall = (np.empty(n) for _ in range(5))
    t0 = time.perf_counter()
    next_report = a.progress
    for k in range(n):
        ts = time.perf_counter()
        tk = (k + 1) * a.dt_star
        rep = solver.step(a.dt_star, alpha_deg=5.0 if tk <= a.pulse else 0.0)
        wall[k] = time.perf_counter() - ts
        t[k], cl[k], cd[k], its[k] = rep.time, rep.cl, rep.cd, rep.iterations
        if tk >= next_report - 1e-9:
            next_report += a.progress
            last = slice(max(0, k - int(a.progress / a.dt_star) + 1), k + 1)
            print(f"  t* {tk:7.1f}: cl {cl[k]:+.4f} (range {cl[last].min():+.3f} to "
                  f"{cl[last].max():+.3f}), cd {cd[k]:.4f}, {its[last].mean():.1f} "
                  f"iterations/step, {wall[last].mean():.3f} s/step, "
                  f"{time.perf_counter() - t0:.0f} s elapsed", flush=True)
    if a.history:
        np.savez(a.history, time_convective=t, cl=cl, cd=cd, iterations=its, seconds=wall)
    keep = t >= a.t_start
    out = shedding_statistics(t[keep], cl[keep], cd[keep])
    steps_per_period = 1.0 / (out["strouhal"] * a.dt_star)
    out.update({
        "reynolds": a.reynolds, "mach": a.mach, "n_around": a.n_around,
        "n_radial": a.n_radial, "preset": a.preset, "cells": mesh.n_cells, "far_field_diameters": a.far_field,
        "boundary": a.boundary, "dt_star": a.dt_star, "t_end": a.t_end, "t_start": a.t_start,
        "steps": n, "iterations_per_step": float(its[keep].mean()),
        "seconds_per_step": float(wall[keep].mean()),
        "seconds_per_period": float(wall[keep].mean() * steps_per_period),
        "wall_seconds": float(wall.sum()),
        "threads": os.environ.get("OMP_NUM_THREADS", "unset"),
    })
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-around", type=int, default=192, help="cells around the cylinder")
    p.add_argument("--n-radial", type=int, default=128, help="cells from wall to far field")
    p.add_argument("--far-field", type=float, default=40.0, help="far-field radius (D)")
    p.add_argument("--preset", default=None, choices=("quick", "paper"),
                   help="the mesh of dewing.fv.CYLINDER_PRESETS (replaces the three above)")
    p.add_argument("--boundary", default="far_field", choices=("far_field", "free_stream"))
    p.add_argument("--reynolds", type=float, default=100.0)
    p.add_argument("--mach", type=float, default=0.05)
    p.add_argument("--dt-star", type=float, default=0.05, help="dt V / D")
    p.add_argument("--t-end", type=float, default=200.0, help="end time (D / V)")
    p.add_argument("--t-start", type=float, default=120.0, help="start of the measurement")
    p.add_argument("--pulse", type=float, default=5.0, help="incidence pulse length (D / V)")
    p.add_argument("--progress", type=float, default=10.0, help="report every (D / V)")
    p.add_argument("--json", default=None, help="write the results to this file")
    p.add_argument("--history", default=None, help="save t*, cl, cd per step to this .npz")
    a = p.parse_args()
    if not 0 <= a.t_start < a.t_end:
        p.error("need 0 <= --t-start < --t-end")
    out = run(a)
    print(f"St {out['strouhal']:.4f} (FFT {out['strouhal_fft']:.4f}, period spread "
          f"{100 * out['strouhal_period_spread']:.2f} % over {out['periods_measured']} periods), "
          f"mean cd {out['cd_mean']:.4f} (amplitude {out['cd_amplitude']:.4f}), "
          f"cl amplitude {out['cl_amplitude']:.4f}, {out['iterations_per_step']:.1f} "
          f"iterations/step, {out['seconds_per_step']:.3f} s/step, "
          f"{out['seconds_per_period']:.1f} s per shedding period, "
          f"{out['wall_seconds']:.0f} s in all", flush=True)
    if a.json:
        write_json_atomically(a.json, out)


if __name__ == "__main__":
    main()
