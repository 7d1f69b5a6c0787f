"""Mesh-refinement study of the flow solver's meshes (issue 11, item 1).

Parts (``--part``, several allowed):

* ``membrane-o``, ``membrane-c``: the rigid membrane at the paper's reference flow (Re 2500,
  alpha 4 deg, V 1.445 m/s, c 30 mm, M from ``FlowConditions``; characteristic
  far field) on a family of O- or
  C-grids refined systematically: every mesh parameter scaled together by the ratio
  ``RATIO`` = 1.5 per level (faces around the body, faces on each cap, cells across and in
  the wake times 1.5; first cell height / 1.5; the wall growth ratio to the power 1 / 1.5),
  the far field fixed at 100 chords. Steady solves (``FlowSolver.solve_steady``); a level
  that does not converge is run in time from its free stream and time-averaged (reported).
  Observed order, Richardson-extrapolated cl and cd and Roache's GCI (safety factor 1.25)
  from each three consecutive levels (``dewing.analysis.grid_convergence``).
* ``sensitivity``: one parameter at a time changed on the family's level-1 O-grid (caps,
  wall faces, first cell, cells across, far field), the change of cl and cd.
* ``presets``: cl and cd of the ``coarse``, ``quick`` and ``paper`` presets (O and C),
  cells, max skewness, and their errors against the finest extrapolation in the JSON given
  by ``--reference``.
* ``step-cost``: seconds per flow step (dt* = 0.01, median of ``--steps``, after a step in
  incidence from the steady flow) and Newton iterations per step on each O-grid preset; run it
  with the thread count to be reported (OMP_NUM_THREADS).
* ``dfg``: DFG 2D-1 (Re 20, ``dewing.fv.dfg_mesh``, M 0.01, steady to a residual drop of
  1e-8, ``bench_fv_steady.one_run``) on the Gmsh meshes of sizes ``--dfg-h``: cD, cL (and
  their pressure and viscous parts) and the pressure difference Delta p, their errors against
  ``DFG_2D1_REFERENCE``, order, extrapolation and GCI with h = N^(-1/2); and, for the mesh
  noise, each level ``--dfg-samples`` times at ``h (1 + s)``, s evenly over +-``--dfg-spread``
  (the same resolution, another triangulation). ``dfg_mesh``'s defaults (the mirrored mesh)
  unless ``--dfg-mesh-options`` says otherwise (session 8's meshes: ``--dfg-h
  0.0192,0.0136,0.009,0.00608 --dfg-mesh-options '{"mirror": false,
  "cylinder_refinement": 5, "wake_refinement": 1.5}'``).
* ``cylinder``: the Re 100 cylinder (St, mean cd) on ``cylinder_mesh`` refined by 1.5 per
  level (cells around and across; first cell from the default rule), far field 40 D, dt* the
  same on all levels, short runs (t* to ``--cylinder-t-end``, measured over the last
  ``--cylinder-window``).

Writes a Markdown table of each part to stdout and, with ``--json``, all results.

    OMP_NUM_THREADS=1 python benchmarks/study_mesh_refinement.py --part membrane-o \\
        --json study_membrane_o.json
"""

import argparse
import json
import os
import time

import numpy as np

import dewing
from dewing import fv
from dewing.analysis import grid_convergence, periodic_statistics
from dewing.errors import ConvergenceError

RATIO = 1.5
# Level 0 of the membrane family (level k: counts x RATIO^k, first cell / RATIO^k, wall
# growth^(1 / RATIO^k)); integer at every level up to 3 (RATIO^3 = 27 / 8).
MEMBRANE_LEVEL0 = dict(n_around=160, cap_cells=16, n_across=48, first_cell_height=20e-6,
                       wall_growth=1.1 ** RATIO**3, n_wake=32, far_field_chords=100.0)
CYLINDER_LEVEL0 = dict(n_around=64, n_radial=40)


def membrane_level(k, level0=MEMBRANE_LEVEL0):
    """Mesh options of level k of the membrane family (k may be fractional for a probe)."""
    s = RATIO**k
    out = dict(level0)
    for name in ("n_around", "cap_cells", "n_across", "n_wake"):
        v = level0[name] * s
        if abs(v - round(v)) > 1e-9:
            raise ValueError(f"level {k}: {name} = {v} is not an integer")
        out[name] = int(round(v))
    out["first_cell_height"] = level0["first_cell_height"] / s
    out["wall_growth"] = level0["wall_growth"] ** (1.0 / s)
    return out


def membrane_flow(mesh, average_t_end=30.0, average_from=15.0, dt_star=0.02):
    """cl, cd of the rigid membrane on ``mesh`` at the reference flow: steady, or (when the
    steady solve does not converge) time-averaged over t* in [average_from, average_t_end]."""
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    solver = dewing.FlowSolver(mesh, cond, bcs)
    t0 = time.perf_counter()
    try:
        r = solver.solve_steady(tolerance=1e-6)
        return {"cl": r.cl, "cd": r.cd, "cm": r.cm, "steady": True, "iterations": r.iterations,
                "linear_iterations": r.linear_iterations, "seconds": time.perf_counter() - t0}
    except ConvergenceError as e:
        print(f"    steady solve failed ({e}); time-averaging", flush=True)
    unit = cond.chord / cond.velocity
    h = solver.run(average_t_end * unit, dt_star * unit)
    keep = h.time_convective >= average_from
    return {"cl": float(h.cl[keep].mean()), "cd": float(h.cd[keep].mean()),
            "cm": float(h.cm[keep].mean()), "steady": False,
            "cl_range": float(np.ptp(h.cl[keep])), "cd_range": float(np.ptp(h.cd[keep])),
            "iterations": int(np.sum(h.iterations)), "seconds": time.perf_counter() - t0}


def refinement_table(rows, keys):
    """GCI of each three consecutive levels (rows fine to coarse by their ``h``)."""
    rows = sorted(rows, key=lambda r: r["h"])
    out = []
    for i in range(len(rows) - 2):
        tri = rows[i:i + 3]
        g = {k: grid_convergence([r["h"] for r in tri], [r[k] for r in tri]) for k in keys}
        out.append({"levels": [r["level"] for r in tri], **g})
    return out


def study_membrane(topology, levels):
    rows = []
    for k in levels:
        opts = membrane_level(k)
        mesh = fv.membrane_mesh(None, topology=topology, support_length=0.0, **opts)
        print(f"  {topology}-grid level {k}: {mesh.n_cells} cells ...", flush=True)
        r = membrane_flow(mesh)
        r.update(level=k, cells=mesh.n_cells, h=RATIO**-k, skewness=float(mesh.skewness.max()),
                 options=opts)
        print(f"    cl {r['cl']:.5f} cd {r['cd']:.6f} ({'steady' if r['steady'] else 'mean'}, "
              f"{r['iterations']} iterations, {r['seconds']:.0f} s)", flush=True)
        rows.append(r)
    return {"levels": rows, "gci": refinement_table(rows, ("cl", "cd"))}


SENSITIVITY = [
    ("cap_cells", "faces on each cap x 1.5", lambda o: dict(o, cap_cells=int(o["cap_cells"] * 1.5))),
    ("n_around_flat", "flat-side faces x 1.5 (caps kept)",
     lambda o: dict(o, n_around=o["n_around"] + (o["n_around"] - 2 * o["cap_cells"]) // 2)),
    ("wall_growth", "wall growth ratio 1.1", lambda o: dict(o, wall_growth=1.1)),
    ("first_cell", "first cell / 2 (cells across kept)",
     lambda o: dict(o, first_cell_height=0.5 * o["first_cell_height"])),
    ("n_across", "cells across x 1.5 (first cell kept)",
     lambda o: dict(o, n_across=int(o["n_across"] * 1.5))),
    ("far_field_50", "far field 50 c (cells across kept)", lambda o: dict(o, far_field_chords=50.0)),
    ("far_field_200", "far field 200 c (cells across kept)",
     lambda o: dict(o, far_field_chords=200.0)),
]


def study_sensitivity(level):
    base = membrane_level(level)
    out = []
    for name, what, change in [("base", f"level {level}", lambda o: o)] + SENSITIVITY:
        opts = change(dict(base))
        mesh = fv.membrane_mesh(None, support_length=0.0, **opts)
        r = membrane_flow(mesh)
        r.update(name=name, what=what, cells=mesh.n_cells, options=opts)
        print(f"  {what}: {mesh.n_cells} cells, cl {r['cl']:.5f} cd {r['cd']:.6f} "
              f"({r['seconds']:.0f} s)", flush=True)
        out.append(r)
    return out


def study_presets(topologies=("o", "c")):
    out = []
    for topology in topologies:
        for preset in fv.MEMBRANE_PRESETS:
            mesh = fv.membrane_mesh(preset, topology=topology, support_length=0.0)
            r = membrane_flow(mesh)
            r.update(preset=preset, topology=topology, cells=mesh.n_cells,
                     skewness=float(mesh.skewness.max()))
            print(f"  {preset} {topology}: {mesh.n_cells} cells, cl {r['cl']:.5f} cd "
                  f"{r['cd']:.6f} ({r['seconds']:.0f} s)", flush=True)
            out.append(r)
    return out


def study_step_cost(steps, dt_star=0.01, topologies=("o",)):
    """Seconds per physical step of dt* (median of ``steps``, from the steady flow) and the
    Newton iterations per step, on each preset (the coupled model's reading, support_length 0:
    its flow sub-step)."""
    out = []
    for topology in topologies:
        for preset in fv.MEMBRANE_PRESETS:
            mesh = fv.membrane_mesh(preset, topology=topology, support_length=0.0)
            cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
            bcs = {g: "wall" for g in mesh.groups}
            bcs["far_field"] = "far_field"
            solver = dewing.FlowSolver(mesh, cond, bcs)
            solver.solve_steady(tolerance=1e-6)
            dt = dt_star * cond.chord / cond.velocity
            seconds, its = [], []
            for _ in range(steps):
                t0 = time.perf_counter()
                rep = solver.step(dt, alpha_deg=4.5)  # a step in incidence: work each step
                seconds.append(time.perf_counter() - t0)
                its.append(rep.iterations)
            r = {"preset": preset, "topology": topology, "cells": mesh.n_cells,
                 "seconds_per_step": float(np.median(seconds)),
                 "newton_per_step": float(np.mean(its)),
                 "threads": os.environ.get("OMP_NUM_THREADS", "unset")}
            print(f"  {preset} {topology}: {mesh.n_cells} cells, {r['seconds_per_step']:.3f} s "
                  f"per step, {r['newton_per_step']:.1f} Newton iterations", flush=True)
            out.append(r)
    return out


def study_cylinder(levels, t_end, window, dt_star, far_field=40.0):
    rows = []
    for k in levels:
        s = RATIO**k
        na, nr = (int(round(CYLINDER_LEVEL0[n] * s)) for n in ("n_around", "n_radial"))
        mesh = fv.cylinder_mesh(diameter=1.0, n_around=na, n_radial=nr,
                                far_field_diameters=far_field)
        cond = dewing.FlowConditions(reynolds=100, velocity=1.0, chord=1.0, alpha_deg=0.0,
                                     mach=0.05)
        solver = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
        t0 = time.perf_counter()
        # a brief incidence pulse breaks the symmetry (as in bench_fv_cylinder.py)
        h = solver.run(t_end, dt_star, alpha_deg=lambda t: 5.0 if t < 5.0 else 0.0)
        keep = h.time_convective > t_end - window
        st = periodic_statistics(h.time_convective[keep], h.cl[keep], h.cd[keep])
        r = {"level": k, "n_around": na, "n_radial": nr, "cells": mesh.n_cells, "h": 1.0 / s,
             "st": st["frequency"], "cd": st["other_mean"], "cl_amplitude": st["amplitude"],
             "periods": st["periods"], "seconds": time.perf_counter() - t0}
        print(f"  cylinder {na} x {nr}: St {r['st']:.4f} cd {r['cd']:.4f} cl amplitude "
              f"{r['cl_amplitude']:.3f} ({r['periods']} periods, {r['seconds']:.0f} s)", flush=True)
        rows.append(r)
    return {"levels": rows, "gci": refinement_table(rows, ("st", "cd"))}


DFG_KEYS = ("cd", "cl", "delta_p", "cd_pressure", "cd_viscous", "cl_pressure", "cl_viscous")


def study_dfg(sizes, samples, spread, quads=False, boundary_layer=False, mesh_options=None):
    """Each level's mesh and ``samples`` triangulations of it at h (1 + s), s evenly over
    [-spread, spread] (Gmsh's frontal-Delaunay mesh does not change with its random seed):
    per level the centre mesh's values and the samples' mean and standard deviation."""
    from bench_fv_steady import one_run  # benchmarks/ is the script's folder

    offsets = np.linspace(-spread, spread, samples) if samples > 1 else np.zeros(1)
    rows = []
    for k, size in enumerate(sizes):
        runs = []
        for o in offsets:
            r = one_run(size * (1 + o), 1e-8, None, quads, 0.01, boundary_layer, mesh_options)
            r["size"] = size * (1 + o)
            print(f"  DFG 2D-1, h {r['size']:.5g}: {r['cells']} cells, cD {r['cd']:.5f} cL "
                  f"{r['cl']:.6f} (pressure {r['cl_pressure']:.6f}, viscous "
                  f"{r['cl_viscous']:.6f}) dp {r['delta_p']:.5f} ({r['seconds']:.0f} s)", flush=True)
            runs.append(r)
        centre = runs[int(np.argmin(np.abs(offsets)))]
        row = {"level": k, "size": size, "samples": runs, "centre": centre,
               "cells": float(np.mean([r["cells"] for r in runs])),
               "wall_faces": centre["wall_faces"]}
        for key in DFG_KEYS:
            v = np.array([r[key] for r in runs])
            row[key] = float(v.mean())
            row[key + "_std"] = float(v.std(ddof=1)) if len(v) > 1 else 0.0
        row["h"] = row["cells"] ** -0.5
        rows.append(row)
    keys = ("cd", "cl", "delta_p")
    centres = [dict(r["centre"], level=r["level"], h=r["centre"]["cells"] ** -0.5) for r in rows]
    return {"levels": rows, "gci": refinement_table(rows, keys),
            "gci_centre": refinement_table(centres, keys)}


def print_dfg(res):
    ref = fv.DFG_2D1_REFERENCE
    keys = ("cd", "cl", "delta_p")
    n = len(res["levels"][0]["samples"])
    print(f"\n### DFG 2D-1 (each level: the mean of {n} triangulations, +- their standard "
          "deviation)\n")
    print("| level | cells | wall faces | cD | cL | Delta p | cD error | cL error | Delta p error "
          "| cL pressure | cL viscous |")
    print("|---" * 11 + "|")
    for r in res["levels"]:
        print(f"| {r['level']} | {r['cells']:.0f} | {r['wall_faces']} | {r['cd']:.5f} +- "
              f"{r['cd_std']:.5f} | {r['cl']:.6f} +- {r['cl_std']:.6f} | {r['delta_p']:.5f} +- "
              f"{r['delta_p_std']:.5f} | "
              + " | ".join(f"{100 * (r[k] / ref[k] - 1):+.3f} %" for k in keys)
              + f" | {r['cl_pressure']:.6f} +- {r['cl_pressure_std']:.6f} | "
              f"{r['cl_viscous']:.6f} +- {r['cl_viscous_std']:.6f} |")
    for name, gci, rows in (("means", res["gci"], res["levels"]),
                            ("centre meshes", res["gci_centre"],
                             [r["centre"] for r in res["levels"]])):
        print(f"\n{name}: " + ", ".join(f"{r['cells']:.0f} cells cL {r['cl']:.6f}" for r in rows))
        print("| levels | " + " | ".join(f"{k}: order, extrapolated (error), GCI fine" for k in keys)
              + " |")
        print("|---" * (1 + len(keys)) + "|")
        for g in gci:
            print(f"| {g['levels']} | " + " | ".join(
                f"{g[k]['order']:.2f}, {g[k]['extrapolated']:.6g} "
                f"({100 * (g[k]['extrapolated'] / ref[k] - 1):+.3f} %), "
                f"{100 * g[k]['gci_fine']:.2f} %" for k in keys) + " |")


def print_refinement(name, res, keys):
    print(f"\n### {name}\n")
    print("| level | cells | " + " | ".join(keys) + " |")
    print("|---" * (2 + len(keys)) + "|")
    for r in res["levels"]:
        flag = "" if r.get("steady", True) else " (mean)"
        print(f"| {r['level']} | {r['cells']} | "
              + " | ".join(f"{r[k]:.5g}{flag}" for k in keys) + " |")
    print("\n| levels | " + " | ".join(f"{k}: order, extrapolated, GCI fine, ratio" for k in keys)
          + " |")
    print("|---" * (1 + len(keys)) + "|")
    for g in res["gci"]:
        print(f"| {g['levels']} | " + " | ".join(
            f"{g[k]['order']:.2f}, {g[k]['extrapolated']:.5g}, {100 * g[k]['gci_fine']:.2f} %, "
            f"{g[k]['asymptotic_ratio']:.3f} ({g[k]['convergence']})" for k in keys) + " |")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--part", action="append", required=True,
                   choices=("membrane-o", "membrane-c", "sensitivity", "presets", "step-cost",
                            "cylinder", "dfg"))
    p.add_argument("--levels", type=float, nargs="+", default=[0, 1, 2, 3],
                   help="membrane levels k (counts x 1.5^k; a fractional k whose counts are "
                        "integers, e.g. 3 + log(2) / log(1.5) for level 3 doubled)")
    p.add_argument("--sensitivity-level", type=int, default=1)
    p.add_argument("--reference", default=None,
                   help="JSON of a membrane-o run: the presets' errors against its extrapolation")
    p.add_argument("--steps", type=int, default=10, help="step-cost: steps timed per preset")
    p.add_argument("--cylinder-levels", type=int, nargs="+", default=[0, 1, 2, 3])
    p.add_argument("--cylinder-t-end", type=float, default=120.0)
    p.add_argument("--cylinder-window", type=float, default=40.0)
    p.add_argument("--cylinder-dt-star", type=float, default=0.1)
    p.add_argument("--dfg-h", default="0.018,0.0125,0.0085,0.0057",
                   help="dfg: comma-separated element sizes away from the cylinder (m)")
    p.add_argument("--dfg-samples", type=int, default=5,
                   help="dfg: triangulations per level, at h (1 + s) for s evenly in "
                        "[-spread, spread] (1: the level's h only)")
    p.add_argument("--dfg-spread", type=float, default=0.02, help="dfg: see --dfg-samples")
    p.add_argument("--dfg-quads", action="store_true", help="dfg: recombined quadrilaterals")
    p.add_argument("--dfg-boundary-layer", action="store_true",
                   help="dfg: quadrilateral layers on the cylinder")
    p.add_argument("--dfg-mesh-options", default="{}",
                   help="dfg: dfg_mesh's keyword arguments as JSON (bench_fv_steady.py's "
                        "--mesh-options)")
    p.add_argument("--json", default=None)
    a = p.parse_args()
    print(f"study_mesh_refinement: OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}",
          flush=True)
    out = {}
    for part in a.part:
        if part in ("membrane-o", "membrane-c"):
            res = study_membrane(part[-1], a.levels)
            print_refinement(f"rigid membrane, {part[-1].upper()}-grid", res, ("cl", "cd"))
        elif part == "sensitivity":
            res = study_sensitivity(a.sensitivity_level)
            base = res[0]
            print("\n| change | cells | cl | cd | d cl | d cd |\n|---|---|---|---|---|---|")
            for r in res:
                print(f"| {r['what']} | {r['cells']} | {r['cl']:.5f} | {r['cd']:.6f} | "
                      f"{100 * (r['cl'] / base['cl'] - 1):+.2f} % | "
                      f"{100 * (r['cd'] / base['cd'] - 1):+.2f} % |")
            # The domain's own error: Richardson in 1 / D over the 200, 100, 50 c far fields.
            far = {r["name"]: r for r in res}
            tri = [far["far_field_200"], base, far["far_field_50"]]
            for k in ("cl", "cd"):
                g = grid_convergence([1 / 200, 1 / 100, 1 / 50], [r[k] for r in tri])
                print(f"\nunbounded domain, {k}: {g['extrapolated']:.5g} (order {g['order']:.2f} "
                      f"in 1/D; {100 * (g['extrapolated'] / base[k] - 1):+.2f} % from 100 c)")
        elif part == "presets":
            res = study_presets()
            ref = None
            if a.reference:
                with open(a.reference) as f:
                    ref = json.load(f)
            print("\n| preset | topology | cells | skewness | cl | cd | cl error | cd error |")
            print("|---|---|---|---|---|---|---|---|")
            for r in res:
                err = ["", ""]
                if ref:  # each topology against its own study if there is one, else the O-grid's
                    g = ref.get(f"membrane-{r['topology']}", ref.get("membrane-o"))["gci"][0]
                    err = [f"{100 * (r[k] / g[k]['extrapolated'] - 1):+.2f} %" for k in ("cl", "cd")]
                print(f"| {r['preset']} | {r['topology']} | {r['cells']} | {r['skewness']:.2f} | "
                      f"{r['cl']:.5f} | {r['cd']:.6f} | {err[0]} | {err[1]} |")
        elif part == "dfg":
            res = study_dfg([float(x) for x in a.dfg_h.split(",")], a.dfg_samples,
                            a.dfg_spread, a.dfg_quads, a.dfg_boundary_layer,
                            json.loads(a.dfg_mesh_options))
            print_dfg(res)
        elif part == "step-cost":
            res = study_step_cost(a.steps)
        else:
            res = study_cylinder(a.cylinder_levels, a.cylinder_t_end, a.cylinder_window,
                                 a.cylinder_dt_star)
            print_refinement("cylinder Re 100", res, ("st", "cd"))
        out[part] = res
        if a.json:
            with open(a.json + ".tmp", "w") as f:
                json.dump(out, f, indent=1, default=float)
            os.replace(a.json + ".tmp", a.json)


if __name__ == "__main__":
    main()
