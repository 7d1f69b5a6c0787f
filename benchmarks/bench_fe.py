"""Benchmark of the structural model (issue 2, part 5) on the default 800-element membrane.

Prints, as medians over several repetitions (these machines are shared and noisy):
  - the static solve (prestress, then a uniform 0.6 Pa load at 0 and 250 V): time, Newton
    iterations;
  - one converged implicit dynamic step (generalized-alpha, Newton to 1e-8 mu h0): time,
    Newton iterations, tangent factorisations, steps per second;
  - the cost of one residual and one residual + tangent evaluation, and their ratio;
  - peak memory of the process.
Single core: the structural kernels do not use threads (OMP_NUM_THREADS=1 is set anyway).

    python benchmarks/bench_fe.py [--repeat 5] [--steps 200] [--json out.json]
"""

import argparse
import os
import resource
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # idle BLAS threads would spin on the 2nd core


import dewing  # noqa: E402


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--n-chord", type=int, default=800)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    membrane = dewing.Membrane(n_chord=args.n_chord)
    res = {"n_chord": args.n_chord}

    def prestress():
        m = dewing.StructuralModel(membrane)
        return m, m.prestressed

    t, (model, pre) = median_time(prestress, args.repeat)
    res["prestress_s"] = t
    res["prestress_newton"] = pre.report.newton_iterations
    res["n_free_dofs"] = model._core.n_free
    for V in (0.0, 250.0):
        t, s = median_time(lambda: model.solve_static(pressure_jump=0.6, voltage=V), args.repeat)
        res[f"static_{V:.0f}V_s"] = t
        res[f"static_{V:.0f}V_newton"] = s.report.newton_iterations

    act = model.actuation(pressure_jump=0.6)
    core = model._core
    n_eval = 50
    t_r, _ = median_time(lambda: [core.residual(pre.u, act, False) for _ in range(n_eval)], args.repeat)
    t_k, _ = median_time(lambda: [core.residual(pre.u, act, True) for _ in range(n_eval)], args.repeat)
    res["residual_ms"] = 1e3 * t_r / n_eval
    res["residual_tangent_ms"] = 1e3 * t_k / n_eval
    res["us_per_element_residual"] = 1e6 * t_r / n_eval / args.n_chord

    # Dynamic steps, dt = 1e-4 s (~1/400 of the first period): 0.6 Pa applied suddenly at t = 0
    # ("sudden"), or ramped over the first 20 steps ("ramp").
    for case in ("sudden", "ramp"):
        per_step, its, facs = [], [], []
        for _ in range(args.repeat):
            ts = model.time_stepper()
            t = time.perf_counter()
            it = fa = 0
            for k in range(args.steps):
                p = 0.6 if case == "sudden" else 0.6 * min(1.0, (k + 1) / 20)
                rep = ts.step(1e-4, pressure_jump=p)
                it += rep.iterations
                fa += rep.factorizations
            per_step.append((time.perf_counter() - t) / args.steps)
            its.append(it / args.steps)
            facs.append(fa / args.steps)
        res[f"dynamic_{case}_step_ms"] = 1e3 * statistics.median(per_step)
        res[f"dynamic_{case}_steps_per_s"] = 1.0 / statistics.median(per_step)
        res[f"dynamic_{case}_newton_per_step"] = statistics.median(its)
        res[f"dynamic_{case}_factorizations_per_step"] = statistics.median(facs)
    res["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    print(f"dewing structural benchmark: {args.n_chord} elements, {res['n_free_dofs']} free dofs, "
          f"median of {args.repeat}")
    print(f"  prestress solve          {res['prestress_s'] * 1e3:8.1f} ms  ({res['prestress_newton']} Newton its)")
    for V in (0, 250):
        print(f"  static 0.6 Pa, {V:3d} V     {res[f'static_{V}V_s'] * 1e3:8.1f} ms  "
              f"({res[f'static_{V}V_newton']} Newton its)")
    print(f"  residual                 {res['residual_ms']:8.3f} ms  ({res['us_per_element_residual']:.2f} us/element)")
    print(f"  residual + tangent       {res['residual_tangent_ms']:8.3f} ms  "
          f"(ratio {res['residual_tangent_ms'] / res['residual_ms']:.2f})")
    for case in ("sudden", "ramp"):
        print(f"  dynamic step, {case:6s}     {res[f'dynamic_{case}_step_ms']:8.3f} ms  "
              f"({res[f'dynamic_{case}_steps_per_s']:.0f} steps/s, "
              f"{res[f'dynamic_{case}_newton_per_step']:.2f} Newton its, "
              f"{res[f'dynamic_{case}_factorizations_per_step']:.2f} factorisations per step)")
    print(f"  peak memory              {res['peak_memory_mb']:8.1f} MB")
    if args.json:
        from dewing.io import atomic_write_json
        atomic_write_json(args.json, res)
    return res


if __name__ == "__main__":
    main()
