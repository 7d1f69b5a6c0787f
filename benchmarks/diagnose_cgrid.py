"""Why the membrane C-grid's time steps need several times the Krylov iterations of the O-grid
(issue 11): Newton and Krylov iterations per step on the C- and O-grids of a preset, the
flow started from a steady state to 1e-2 and stepped at dt* = 0.01 through the gust of
``bench_fv.py``, with

* the scheme: second order (default) or first order (``second_order=False``: the
  Jacobian-free operator is then the derivative of the residual that the preconditioner's
  first-order Jacobian approximates, so what remains is the preconditioner's own weakness);
* the preconditioner: the W-cycle aggregation multigrid (``multigrid_levels=8``, the step's
  default) or its smoother alone (``multigrid_levels=1``, block ILU(0));
* the C-grid's wake resolution ``n_wake`` (cells on each side of the cut).

    OMP_NUM_THREADS=1 python benchmarks/diagnose_cgrid.py --preset coarse --steps 3

Prints one line per case: cells, Newton and Krylov iterations per step, Krylov per Newton,
seconds of the steps. The readings are in benchmarks/README.md ("Issue 11: the C-grid's
convergence").

``--steady-level K`` instead follows one steady solve (to 1e-6) of level K of the mesh
refinement study's family (``--topology``, default c), one line per pseudo-iteration: the
residual drop, the CFL number, GMRES's iterations and final residual
(``SteadyResult.cfl_history`` etc.; "the C family's level-3 stall" in benchmarks/README.md).

    OMP_NUM_THREADS=1 python benchmarks/diagnose_cgrid.py --steady-level 2
"""

import argparse
import math
import time

import dewing


def run(preset, topology, steps, second_order=True, levels=8, n_wake=None):
    mesh = dewing.fv.membrane_mesh(preset, topology=topology,
                                   **({} if n_wake is None else {"n_wake": n_wake}))
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    solver = dewing.FlowSolver(mesh, cond, bcs, second_order=second_order)
    solver.solve_steady(tolerance=1e-2)
    dt_star = 0.01
    newton = krylov = 0
    t0 = time.perf_counter()
    for k in range(steps):
        alpha = 4.0 + 2.0 * math.sin(2 * math.pi * 0.5 * (k + 1) * dt_star)
        rep = solver.step(dt_star * cond.convective_time, alpha_deg=alpha,
                          multigrid_levels=levels)
        newton += rep.iterations
        krylov += rep.linear_iterations
    return mesh.n_cells, newton / steps, krylov / steps, time.perf_counter() - t0


def steady_record(level, topology):
    from study_mesh_refinement import membrane_level

    mesh = dewing.fv.membrane_mesh(None, topology=topology, support_length=0.0,
                                   **membrane_level(level))
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    solver = dewing.FlowSolver(mesh, cond, bcs)
    r0 = solver.residual_norm()
    t0 = time.perf_counter()
    r = solver.solve_steady(tolerance=1e-6, require_convergence=False)
    print(f"{topology}-grid level {level}: {mesh.n_cells} cells, {r.iterations} iterations, "
          f"{r.linear_iterations} Krylov, converged {r.converged}, "
          f"{time.perf_counter() - t0:.0f} s, cl {r.cl:.5f} cd {r.cd:.6f}")
    print("| iteration | residual drop | CFL | GMRES iterations | GMRES residual |")
    print("|---|---|---|---|---|")
    for i in range(r.iterations):
        print(f"| {i} | {r.residual_history[i] / r0:.3e} | {r.cfl_history[i]:.3g} | "
              f"{r.linear_history[i]} | {r.linear_residual_history[i]:.2e} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="coarse")
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--steady-level", type=int, default=None,
                    help="follow the steady solve of this level of the refinement family")
    ap.add_argument("--topology", default="c", choices=("o", "c"))
    args = ap.parse_args()
    if args.steady_level is not None:
        steady_record(args.steady_level, args.topology)
        return
    cases = []
    for topology in ("o", "c"):
        for second_order in (True, False):
            for levels in (8, 1):
                cases.append((topology, second_order, levels, None))
    for n_wake in (10, 40):
        cases.append(("c", True, 8, n_wake))
        cases.append(("c", False, 8, n_wake))
        cases.append(("c", False, 1, n_wake))
    print("| grid | scheme | preconditioner | cells | Newton / step | Krylov / step | "
          "Krylov / Newton | s |")
    print("|---|---|---|---|---|---|---|---|")
    for topology, second_order, levels, n_wake in cases:
        cells, newton, krylov, sec = run(args.preset, topology, args.steps, second_order,
                                         levels, n_wake)
        grid = topology.upper() + ("" if n_wake is None else f", n_wake {n_wake}")
        scheme = "2nd order" if second_order else "1st order"
        pc = "multigrid W" if levels > 1 else "ILU(0)"
        print(f"| {grid} | {scheme} | {pc} | {cells} | {newton:.1f} | {krylov:.1f} | "
              f"{krylov / newton:.1f} | {sec:.1f} |", flush=True)


if __name__ == "__main__":
    main()
