"""Steady solves with the linearised and the finite-difference Jacobian-vector product (issue 11):
the membrane at Re 2500 (O- and C-grid presets), the Re 40 cylinder (64 x 48 to 30 D) and
DFG 2D-1 on Gmsh triangles, each from the uniform state to ``--tolerance`` (default 1e-8)
in a fresh process. Prints one JSON line per solve: cells, Newton and Krylov iterations,
wall seconds, cl, cd.

    OMP_NUM_THREADS=1 python benchmarks/bench_fv_steady_products.py --cases mem-quick-c,dfg-0.02
    # one solve with the old GMRES settings (for farm-bench pairs):
    python benchmarks/bench_fv_steady_products.py --cases mem-quick-c \\
        --products finite_difference --options '{"linear_restart": 40, "linear_max_iterations": 200}'

Cases: ``mem-PRESET-TOPOLOGY`` (``mem-quick-c``), ``cyl-MACH`` (``cyl-0.01``), ``dfg-H``
(``dfg-0.02``). Readings: benchmarks/README.md, "Steady solves".
"""

import argparse
import json
import subprocess
import sys
import time

CASES = "mem-coarse-o,mem-quick-o,mem-coarse-c,mem-quick-c,cyl-0.1,cyl-0.01,cyl-0.001,dfg-0.03,dfg-0.02"


def solver_of(case):
    import dewing
    from dewing import fv

    kind, _, rest = case.partition("-")
    if kind == "mem":
        preset, topology = rest.split("-")
        mesh = fv.membrane_mesh(preset, topology=topology)
        cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
        bcs = {g: "wall" for g in mesh.groups}
        bcs["far_field"] = "far_field"
        return dewing.FlowSolver(mesh, cond, bcs)
    if kind == "cyl":
        mesh = fv.cylinder_mesh(diameter=1.0, n_around=64, n_radial=48, far_field_diameters=30.0)
        cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0,
                                     mach=float(rest))
        return dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"},
                                 far_field_speed_ratio=1.0)
    if kind == "dfg":
        # session 8's unmirrored meshes, on which benchmarks/README.md's rows were measured
        return fv.dfg_solver(fv.dfg_mesh(float(rest), mirror=False, cylinder_refinement=5,
                                         wake_refinement=1.5))
    raise SystemExit(f"unknown case {case!r}")


def one(case, product, tolerance, options):
    s = solver_of(case)
    t0 = time.perf_counter()
    r = s.solve_steady(tolerance=tolerance, jacobian_product=product, require_convergence=False,
                       **options)
    h = r.residual_history
    return {"case": case, "product": product, "cells": s.mesh.n_cells, "newton": r.iterations,
            "krylov": r.linear_iterations, "seconds": round(time.perf_counter() - t0, 2),
            "converged": bool(r.converged), "drop": float(h[-1] / h[0]), "cl": r.cl, "cd": r.cd}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default=CASES)
    p.add_argument("--products", default="linearized,finite_difference")
    p.add_argument("--tolerance", type=float, default=1e-8)
    p.add_argument("--options", default="{}", help="further solve_steady options (JSON)")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    options = json.loads(a.options)
    if a.child:
        print(json.dumps(one(a.cases, a.products, a.tolerance, options)), flush=True)
        return
    for case in a.cases.split(","):
        for product in a.products.split(","):
            subprocess.run([sys.executable, __file__, "--child", "--cases", case, "--products",
                            product, "--tolerance", str(a.tolerance), "--options", a.options],
                           check=True)


if __name__ == "__main__":
    main()
