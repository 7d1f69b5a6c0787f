"""Krylov and Newton iterations per physical step against the mesh size (issue 11, item 3).

The rigid membrane of ``bench_fv.py`` (Re 2500, alpha 4 deg, the gust alpha = 4 + 2 sin(pi t*),
dt* = 0.01) on a family of O-grids, the presets and the levels of
``study_mesh_refinement.py`` (3 456 to 87 480 cells). Each mesh starts from its steady state to
``--start-tolerance`` (1e-6; cached as a checkpoint under ``--cache``), then takes ``--steps`` steps; every variant
starts from the same state. Iteration counts are deterministic (thread-count independent), so
the machine's load does not matter for them.

    python benchmarks/study_krylov_scaling.py --meshes quick level0 paper --steps 12
    python benchmarks/study_krylov_scaling.py --meshes paper --variants default cycle=V \\
        linear_tolerance=0.05 coarsest_rows=400

A variant is ``default`` or comma-separated ``name=value`` pairs: ``step`` options
(``linear_tolerance``, ``tolerance``, ``multigrid_levels``, ``multigrid_cycle``,
``multigrid_strength``, ``reuse_preconditioner``, ``preconditioner_steps``, ...) or
``MultigridOptions`` / ``GmresOptions`` fields (``coarsest_rows``, ``pre_smoothing``,
``smoother_partitions``, ``partition_window``, ``restart``, ``max_iterations``).
"""

import argparse
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

MULTIGRID_FIELDS = ("coarsest_rows", "pre_smoothing", "smoother_partitions", "partition_window",
                    "fused_smoothing")
GMRES_FIELDS = ("restart", "max_iterations")


def mesh_options(name):
    """Keyword arguments of ``membrane_mesh`` for a preset name or ``levelK``."""
    if name.startswith("level"):
        from study_mesh_refinement import membrane_level

        return dict(membrane_level(float(name[5:])), support_length=0.0)
    return {"preset": name}


def parse_variant(text):
    if text == "default":
        return {}
    out = {}
    for item in text.split(","):
        k, v = item.split("=")
        try:
            out[k] = json.loads(v)
        except json.JSONDecodeError:
            out[k] = v
    return out


def start(name, cache, tolerance):
    """The solver on mesh ``name`` at its steady state to ``tolerance`` (from the cache if
    there)."""
    import dewing

    opts = mesh_options(name)
    preset = opts.pop("preset", None)
    mesh = dewing.fv.membrane_mesh(preset, **opts)
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    solver = dewing.FlowSolver(mesh, cond, bcs)
    path = os.path.join(cache, f"krylov_start_{name}_{tolerance:g}.npz")
    if os.path.exists(path):
        solver.load_checkpoint(path)
    else:
        solver.solve_steady(tolerance=tolerance)
        os.makedirs(cache, exist_ok=True)
        solver.save_checkpoint(path)
    return solver, cond


def run_variant(solver, cond, variant, steps, dt_star, jump=0.0):
    """Per-step Newton and Krylov counts of ``steps`` gust steps with ``variant``'s options."""
    import dewing

    extra_mg = {k: variant.pop(k) for k in list(variant) if k in MULTIGRID_FIELDS}
    extra_gm = {k: variant.pop(k) for k in list(variant) if k in GMRES_FIELDS}
    original = dewing.FlowSolver._options

    def options(*a, **k):
        o = original(*a, **k)
        for key, v in extra_mg.items():
            setattr(o.multigrid, key, v)
        for key, v in extra_gm.items():
            setattr(o.gmres, key, v)
        return o

    dewing.FlowSolver._options = staticmethod(options)
    try:
        dt = dt_star * cond.convective_time
        rows = []
        t0 = time.perf_counter()
        for k in range(steps):
            alpha = 4.0 + jump + 2.0 * math.sin(2 * math.pi * 0.5 * (k + 1) * dt_star)
            rep = solver.step(dt, alpha_deg=alpha, **variant)
            rows.append({"newton": rep.iterations, "krylov": rep.linear_iterations,
                         "cl": rep.cl, "cd": rep.cd})
        seconds = time.perf_counter() - t0
    finally:
        dewing.FlowSolver._options = staticmethod(original)
    return rows, seconds


def summary(rows, skip):
    use = rows[skip:]
    n = sum(r["newton"] for r in use)
    k = sum(r["krylov"] for r in use)
    return {"newton_per_step": n / len(use), "krylov_per_step": k / len(use),
            "krylov_per_newton": k / n}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--meshes", nargs="+",
                   default=["quick", "level0", "level1", "paper", "level2", "level3"])
    p.add_argument("--variants", nargs="+", default=["default"])
    p.add_argument("--steps", type=int, default=12)
    p.add_argument("--skip", type=int, default=2, help="steps not counted in the means")
    p.add_argument("--dt-star", type=float, default=0.01)
    p.add_argument("--start-tolerance", type=float, default=1e-6,
                   help="the steady start's residual drop")
    p.add_argument("--alpha-jump", type=float, default=0.0,
                   help="a sudden change of the flow angle (deg) at the first step")
    p.add_argument("--cache", default="/tmp/dewing-krylov-starts")
    p.add_argument("--json", default=None, help="append the rows to this JSON-lines file")
    a = p.parse_args()
    print("| mesh | cells | variant | Newton / step | Krylov / Newton | Krylov / step | "
          f"all {a.steps} steps: Newton, Krylov / step | cl at the end | s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in a.meshes:
        solver, cond = start(name, a.cache, a.start_tolerance)
        snap = solver.save()
        for vtext in a.variants:
            solver.restore(snap)
            rows, seconds = run_variant(solver, cond, parse_variant(vtext), a.steps, a.dt_star,
                                        a.alpha_jump)
            s, s_all = summary(rows, a.skip), summary(rows, 0)
            print(f"| {name} | {solver.mesh.n_cells} | {vtext} | {s['newton_per_step']:.2f} | "
                  f"{s['krylov_per_newton']:.2f} | {s['krylov_per_step']:.1f} | "
                  f"{s_all['newton_per_step']:.2f}, {s_all['krylov_per_step']:.1f} | "
                  f"{rows[-1]['cl']:.6f} | {seconds:.0f} |", flush=True)
            if a.json:
                with open(a.json, "a") as f:
                    f.write(json.dumps({"mesh": name, "cells": solver.mesh.n_cells,
                                        "variant": vtext, "rows": rows, "seconds": seconds})
                            + "\n")


if __name__ == "__main__":
    main()
