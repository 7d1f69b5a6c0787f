"""Benchmark of the flow solver: the rigid membrane at Re = 2500, alpha = 4 deg (the paper's
conditions, M ~ 0.004), dual time stepping at dt* = dt V / c = 0.01 through a sinusoidal gust
alpha = 4 + 2 sin(2 pi St_g t*) deg, St_g = 0.5 (so that every step has work to do).

Prints, for 1 and 2 OpenMP threads (each in a fresh process), the median over ``--repeats``
runs of: us per cell per nonlinear (pseudo-time) iteration, iterations per physical step, wall
time per convective time unit c / V, and the peak resident memory.

    python benchmarks/bench_fv.py --preset quick --steps 20 --repeats 3
    python benchmarks/bench_fv.py --n-around 256 --n-across 80     # ~20 000 cells (the target)
    python benchmarks/bench_fv.py --multigrid-levels 1              # ILU(0) alone, for the ratio
    python benchmarks/bench_fv.py --cycle V --strength 0 --coarse-strength 0   # issue 3
    python benchmarks/bench_fv.py --jacobian-product finite_difference   # before issue 11 item 3
    python benchmarks/bench_fv.py --steady-tolerance 1e-2   # the start before branch krylov11

The steps start from a steady state to ``--steady-tolerance`` (1e-6): from a looser one they
integrate what the steady solve left (see one_run).
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time


def one_run(preset, steps, dt_star, n_around=None, n_across=None, levels=8,
            steady_tolerance=1e-6, cycle="W", strength=None, product="linearized",
            coarse_strength=None):
    import resource

    import dewing

    mesh = dewing.fv.membrane_mesh(preset, n_around=n_around, n_across=n_across)
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    solver = dewing.FlowSolver(mesh, cond, bcs)
    t0 = time.perf_counter()
    # The start of the gust: a steady state to --steady-tolerance (1e-6). From a steady solve
    # stopped at 1e-2 the steps integrate that state's transient instead (its cl 0.24-0.31
    # against 0.39 steady on the 17k-87k-cell O-grids, depending on where the continuation
    # happened to stop), and their counts measure that start rather than the step: 18 -> 26
    # Krylov a step from 3k to 87k cells, against 8.4 -> 6.5 from 1e-6 (benchmarks/README.md,
    # branch krylov11).
    steady = solver.solve_steady(tolerance=steady_tolerance)
    t_steady = time.perf_counter() - t0
    dt = dt_star * cond.convective_time
    # The aggregation thresholds: the step's defaults unless given.
    thresholds = {k: v for k, v in (("multigrid_strength", strength),
                                    ("multigrid_coarse_strength", coarse_strength))
                  if v is not None}
    iters, krylov = [], []
    phases = dict.fromkeys(("residual", "jacobian", "factorization", "krylov"), 0.0)
    t0 = time.perf_counter()
    for k in range(steps):
        t_star = (k + 1) * dt_star
        alpha = 4.0 + 2.0 * math.sin(2 * math.pi * 0.5 * t_star)
        rep = solver.step(dt, alpha_deg=alpha, multigrid_levels=levels, multigrid_cycle=cycle,
                          jacobian_product=product, **thresholds)
        iters.append(rep.iterations)
        krylov.append(rep.linear_iterations)
        for key, v in rep.seconds.items():
            phases[key] += v
    wall = time.perf_counter() - t0
    n_iter = sum(iters)
    return {
        "krylov_per_step": sum(krylov) / steps,
        "ms_per_step": {k: 1e3 * v / steps for k, v in phases.items()},
        "cells": mesh.n_cells,
        "steady_iterations": steady.iterations,
        "steady_seconds": t_steady,
        "us_per_cell_iteration": 1e6 * wall / (n_iter * mesh.n_cells),
        "iterations_per_step": n_iter / steps,
        "seconds_per_convective_unit": wall / (steps * dt_star),
        "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "cl": steady.cl,
        "cd": steady.cd,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--preset", default="quick")
    p.add_argument("--steps", type=int, default=20, help="physical steps timed per run")
    p.add_argument("--dt-star", type=float, default=0.01)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", default="1,2")
    p.add_argument("--n-around", type=int, default=None, help="override the preset")
    p.add_argument("--n-across", type=int, default=None, help="override the preset")
    p.add_argument("--multigrid-levels", type=int, default=8,
                   help="preconditioner levels (1: ILU(0) only)")
    p.add_argument("--cycle", default="W", help="multigrid cycle, V or W")
    p.add_argument("--strength", type=float, default=None,
                   help="aggregation strength threshold of the finest level (0: every "
                        "neighbour; default: the step's, 0.5)")
    p.add_argument("--coarse-strength", type=float, default=None,
                   help="that of the coarse levels (default: the step's, 0.25)")
    p.add_argument("--jacobian-product", default="linearized",
                   help="the steps' Jacobian-vector product: linearized or finite_difference")
    p.add_argument("--steady-tolerance", type=float, default=1e-6,
                   help="the steady start's residual drop (1e-2: the benchmark before krylov11)")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.child:
        print(json.dumps(one_run(a.preset, a.steps, a.dt_star, a.n_around, a.n_across,
                                 a.multigrid_levels, steady_tolerance=a.steady_tolerance,
                                 cycle=a.cycle, strength=a.strength,
                                 product=a.jacobian_product,
                                 coarse_strength=a.coarse_strength)))
        return
    print(f"bench_fv: membrane preset {a.preset!r}, Re 2500, alpha 4 deg, dt* {a.dt_star}, "
          f"{a.steps} steps from a steady state to {a.steady_tolerance:g}, median of "
          f"{a.repeats} runs")
    keys = ["us_per_cell_iteration", "iterations_per_step", "seconds_per_convective_unit",
            "peak_memory_mb"]
    for threads in [int(t) for t in a.threads.split(",")]:
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        runs = []
        for _ in range(a.repeats):
            cmd = [sys.executable, __file__, "--child", "--preset", a.preset,
                   "--steps", str(a.steps), "--dt-star", str(a.dt_star),
                   "--multigrid-levels", str(a.multigrid_levels), "--cycle", a.cycle,
                   "--jacobian-product", a.jacobian_product,
                   "--steady-tolerance", str(a.steady_tolerance)]
            for flag, v in (("--strength", a.strength), ("--coarse-strength", a.coarse_strength)):
                if v is not None:
                    cmd += [flag, str(v)]
            if a.n_around:
                cmd += ["--n-around", str(a.n_around)]
            if a.n_across:
                cmd += ["--n-across", str(a.n_across)]
            out = subprocess.run(cmd,
                                 env=env, check=True, capture_output=True, text=True).stdout
            runs.append(json.loads(out.strip().splitlines()[-1]))
        med = {k: statistics.median(r[k] for r in runs) for k in keys}
        r0 = runs[0]
        ph = {k: statistics.median(r["ms_per_step"][k] for r in runs) for k in r0["ms_per_step"]}
        print(f"threads {threads}: cells {r0['cells']}, "
              f"{med['us_per_cell_iteration']:.2f} us/cell/iteration, "
              f"{med['iterations_per_step']:.2f} iterations/step "
              f"({statistics.median(r['krylov_per_step'] for r in runs):.1f} Krylov), "
              f"{med['seconds_per_convective_unit']:.2f} s per c/V, "
              f"peak {med['peak_memory_mb']:.0f} MB "
              f"(steady: {r0['steady_iterations']} iterations, {r0['steady_seconds']:.1f} s, "
              f"cl {r0['cl']:.4f}, cd {r0['cd']:.4f}); ms per step: "
              + ", ".join(f"{k} {v:.1f}" for k, v in ph.items()))


if __name__ == "__main__":
    main()
