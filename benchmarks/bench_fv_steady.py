"""Benchmark of the steady flow solver: DFG 2D-1 (Schäfer and Turek 1996, Re = 20 channel flow
past a cylinder) on Gmsh triangle meshes of increasing size, each solved from the uniform state
to a residual drop of ``--tolerance`` (default 1e-8).

Prints, for each mesh (each solve in a fresh process with ``OMP_NUM_THREADS`` set, median of
``--repeats`` runs): cells, Newton iterations, Krylov iterations, wall time, us per cell per
Newton iteration, cD and cL and their errors against the reference values, and the exponent
of the wall time's growth with the cell count (least squares over the meshes).

    python benchmarks/bench_fv_steady.py --h 0.018,0.0125,0.0085,0.0057 --threads 2
    python benchmarks/bench_fv_steady.py --h 0.0125 --multigrid-levels 1   # plain ILU(0)
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time


def one_run(h, tolerance, levels, quads, mach, boundary_layer=False, mesh_options=None):
    import resource

    import dewing

    t0 = time.perf_counter()
    opts = dict(mesh_options or {})
    if boundary_layer:
        opts.setdefault("mirror", False)
    mesh = dewing.fv.dfg_mesh(h, quads=quads, boundary_layer=boundary_layer, **opts)
    t_mesh = time.perf_counter() - t0
    solver = dewing.fv.dfg_solver(mesh, mach)
    cond = solver.conditions
    t0 = time.perf_counter()
    kw = {} if levels is None else {"multigrid_levels": levels}
    res = solver.solve_steady(tolerance=tolerance, **kw)
    wall = time.perf_counter() - t0
    ref = dewing.fv.DFG_2D1_REFERENCE
    # the pressure and viscous parts of the force, and the pressure difference (reference
    # for rho = 1)
    loads = solver.wall_loads()
    qd = cond.dynamic_pressure * cond.chord
    delta_p = dewing.fv.dfg_pressure_difference(solver) / cond.density
    return {
        "cells": mesh.n_cells,
        "wall_faces": len(mesh.face_geometry("cylinder")["length"]),
        "mesh_seconds": t_mesh,
        "seconds": wall,
        "iterations": res.iterations,
        "krylov": res.linear_iterations,
        "us_per_cell_iteration": 1e6 * wall / (res.iterations * mesh.n_cells),
        # the solve's phases (residuals, Jacobian, factorisation, Krylov), us/cell/iteration
        "phases_us_per_cell_iteration": {k: 1e6 * v / (res.iterations * mesh.n_cells)
                                         for k, v in res.seconds.items()},
        "cd": res.cd,
        "cl": res.cl,
        "cd_error": res.cd / ref["cd"] - 1,
        "cl_error": res.cl / ref["cl"] - 1,
        "cd_pressure": float(loads["pressure_force"][0] / qd),
        "cd_viscous": float(loads["viscous_force"][0] / qd),
        "cl_pressure": float(loads["pressure_force"][1] / qd),
        "cl_viscous": float(loads["viscous_force"][1] / qd),
        "delta_p": delta_p,
        "delta_p_error": delta_p / ref["delta_p"] - 1,
        "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--h", default="0.018,0.0125,0.0085,0.0057",
                   help="comma-separated element sizes away from the cylinder (m)")
    p.add_argument("--tolerance", type=float, default=1e-8, help="residual drop")
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--threads", default="2")
    p.add_argument("--multigrid-levels", type=int, default=None,
                   help="preconditioner levels (default: solve_steady's)")
    p.add_argument("--mach", type=float, default=0.01)
    p.add_argument("--quads", action="store_true", help="recombine into quadrilaterals")
    p.add_argument("--boundary-layer", action="store_true",
                   help="quadrilateral layers on the cylinder (dfg_mesh(boundary_layer=True))")
    p.add_argument("--mesh-options", default="{}",
                   help="dfg_mesh's keyword arguments as JSON, e.g. the meshes of session 8: "
                        "'{\"mirror\": false, \"cylinder_refinement\": 5, "
                        "\"wake_refinement\": 1.5}'")
    p.add_argument("--json", default=None, help="write the results here")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.child:
        print(json.dumps(one_run(float(a.h), a.tolerance, a.multigrid_levels, a.quads, a.mach,
                                 a.boundary_layer, json.loads(a.mesh_options))))
        return
    print(f"bench_fv_steady: DFG 2D-1 (Re 20), M {a.mach}, residual drop {a.tolerance:g}, "
          f"{'quadrilaterals' if a.quads else 'triangles'}, median of {a.repeats}")
    out = []
    for threads in [int(t) for t in a.threads.split(",")]:
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        rows = []
        for h in [float(x) for x in a.h.split(",")]:
            runs = []
            for _ in range(a.repeats):
                cmd = [sys.executable, __file__, "--child", "--h", str(h),
                       "--tolerance", str(a.tolerance), "--mach", str(a.mach)]
                if a.multigrid_levels is not None:
                    cmd += ["--multigrid-levels", str(a.multigrid_levels)]
                if a.quads:
                    cmd.append("--quads")
                if a.boundary_layer:
                    cmd.append("--boundary-layer")
                cmd += ["--mesh-options", a.mesh_options]
                res = subprocess.run(cmd, env=env, capture_output=True, text=True)
                if res.returncode != 0:
                    print(f"  h {h}: failed: {res.stderr.strip().splitlines()[-1]}")
                    break
                runs.append(json.loads(res.stdout.strip().splitlines()[-1]))
            if not runs:
                continue
            r = dict(runs[0])
            for k in ("seconds", "us_per_cell_iteration", "peak_memory_mb"):
                r[k] = statistics.median(x[k] for x in runs)
            r["phases_us_per_cell_iteration"] = {
                k: statistics.median(x["phases_us_per_cell_iteration"][k] for x in runs)
                for k in runs[0]["phases_us_per_cell_iteration"]}
            r["threads"], r["h"] = threads, h
            rows.append(r)
            print(f"threads {threads}, h {h}: {r['cells']} cells, {r['iterations']} Newton "
                  f"({r['krylov']} Krylov), {r['seconds']:.1f} s "
                  f"({r['us_per_cell_iteration']:.2f} us/cell/iteration; mesh "
                  f"{r['mesh_seconds']:.1f} s), cD {r['cd']:.5f} ({100 * r['cd_error']:+.3f} %), "
                  f"cL {r['cl']:.6f} ({100 * r['cl_error']:+.2f} %), "
                  f"peak {r['peak_memory_mb']:.0f} MB; phases (us/cell/iteration) "
                  + ", ".join(f"{k} {v:.2f}" for k, v in r["phases_us_per_cell_iteration"].items()),
                  flush=True)
        if len(rows) >= 2:
            xs = [math.log(r["cells"]) for r in rows]
            ys = [math.log(r["seconds"]) for r in rows]
            mx, my = statistics.fmean(xs), statistics.fmean(ys)
            slope = (sum((x - mx) * (y - my) for x, y in zip(xs, ys))
                     / sum((x - mx) ** 2 for x in xs))
            print(f"threads {threads}: wall time ~ N^{slope:.2f} "
                  f"({rows[0]['cells']} to {rows[-1]['cells']} cells)")
        out.extend(rows)
    if a.json:
        from dewing.io import atomic_write_json

        atomic_write_json(a.json, out)


if __name__ == "__main__":
    main()
