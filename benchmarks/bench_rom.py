"""ROM integration: a run of T* = 90 at dt* = 0.02 (4 500 steps) of a 17-state linear ROM with
the actuator limits 0 <= V^2 <= V_max^2 in force, by the C++ loop of the time layer, side by side
with python-control's forced_response of the same system in the same run (issue 9's target:
<= 1 ms; forced_response was quoted at about 32 ms).

C++ runs timed: open loop with a V^2 signal that saturates (no Python in the loop), the
bilinear (nonlinear ROM) stepper on the same signal, a closed loop with a proportional
controller written in Python (a Python callback per step: the price of a Python controller),
and the closed loop with issue 10's C++ PID (dewing.control.PID, anti-windup, the actuator
limits applied inside the law) tracking a reference that drives it into saturation: the
issue's target case, with no Python per step.

    python benchmarks/bench_rom.py --repeat 7 [--json out.json]
"""

import argparse
import json
import time

import control
import numpy as np
from dewing import _core, rom
from dewing.control import PID

CHORD, VELOCITY = 0.03, 1.445
DT = 0.02 * CHORD / VELOCITY
STEPS = 4500


class Proportional(_core.time.Controller):
    def __init__(self, k, r):
        super().__init__()
        self.k, self.r = k, r

    def n_measurements(self):
        return 1

    def n_commands(self):
        return 1

    def update(self, t, y):
        return np.array([self.r - self.k * y[0]])


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), float(np.min(times))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json")
    args = ap.parse_args()

    np.random.seed(4)
    sys = control.rss(17, 1, 1, strictly_proper=True)
    # Time scale of the ROM: poles of order V/c (the membrane's St ~ 0.3-1.4).
    scale = VELOCITY / CHORD
    A, B, C = sys.A * scale, sys.B, sys.C
    C = C * np.sign((C @ np.linalg.solve(-A, B))[0, 0])  # a positive DC gain, as Cl / V^2
    t = np.arange(STEPS + 1) * DT
    v0 = 500.0
    # The training sweep at 10 % above V_max: V^2 saturates at its peaks.
    st_v = 0.4 * (t * VELOCITY / CHORD) / 90.0
    v2 = (1.1 * v0 * np.sin(2 * np.pi * np.cumsum(st_v) * 0.02)) ** 2
    lim = rom.V2_LIMITS

    lin = rom.LinearSystem(A, B, C, inputs=["V2"], outputs=["cl"], input_limits={"V2": lim})
    sig = (t[1:], v2[:-1])

    def open_loop():
        lin.set_state(np.zeros(17))
        lin.set_time(0.0)
        return lin.run(t[-1], DT, inputs={"V2": sig})

    core_signal = _core.time.Signal(*sig)

    def open_loop_core():
        # The C++ loop alone (what dewing.time.run calls), with a recorder of every step; the
        # Python wrapper adds the signal's checks and the numpy copies of the record.
        lin.set_state(np.zeros(17))
        lin.set_time(0.0)
        rec = _core.time.Recorder(0.0)
        return _core.time.run(lin, t[-1], DT, [_core.time.SignalInput(0, core_signal), rec], None)

    N = 1e-7 * np.eye(17)
    bil = rom.BilinearSystem(A, B, C, N=[N], inputs=["V2"], outputs=["cl"], input_limits={"V2": lim})

    def bilinear():
        bil.set_state(np.zeros(17))
        bil.set_time(0.0)
        return bil.run(t[-1], DT, inputs={"V2": sig})

    controller = Proportional(1e5, 1e5)

    def closed_loop():
        lin.set_state(np.zeros(17))
        lin.set_time(0.0)
        return lin.run(t[-1], DT, controller=controller, measured=["cl"], commanded=["V2"])

    # The C++ PID in the loop: a reference the actuator cannot reach for part of the run
    # (a square wave between 0 and twice the output at V_max^2), so the law saturates and
    # its anti-windup acts.
    gain = float((C @ np.linalg.solve(-A, B))[0, 0])
    ref_t = t[::500]
    ref_v = np.where((np.arange(ref_t.size) % 2) == 1, 2.0, 0.25) * gain * lim[1]
    pid = PID(0.5 / gain, 0.5 * scale / gain)

    law = pid.to_core(DT, (ref_t, ref_v))  # built once (python-control's c2d); reset per run

    def closed_loop_cpp_pid():
        lin.set_state(np.zeros(17))
        lin.set_time(0.0)
        law.reset()
        return lin.run(t[-1], DT, controller=law, measured=["cl"], commanded=["V2"])

    idx_y, idx_u = [lin.output_index("cl")], [lin.input_index("V2")]

    def closed_loop_cpp_core():
        # The C++ loop alone with the C++ PID (recorder + controller hook), as
        # open_loop_cpp_loop: what LinearSystem.run calls, without its Python set-up and copies.
        lin.set_state(np.zeros(17))
        lin.set_time(0.0)
        law.reset()
        rec = _core.time.Recorder(0.0)
        return _core.time.run(lin, t[-1], DT, [rec, _core.time.ControllerHook(law, idx_y, idx_u)],
                              None)

    sysd = control.ss(A, B, C, 0)
    v2_clipped = np.clip(v2, *lim)

    def python_control():
        return control.forced_response(sysd, t, v2_clipped)

    res = open_loop()
    ref = python_control()
    # Same answer: the C++ ZOH against python-control's (linear-interpolation) integration.
    diff = np.max(np.abs(res.output("cl") - ref.outputs)) / np.ptp(ref.outputs)
    sat = float(np.mean(res.output("saturated")))

    out = {}
    for name, fn in [("open_loop_cpp_loop", open_loop_core), ("open_loop_dewing_time_run", open_loop),
                     ("bilinear_cpp", bilinear),
                     ("closed_loop_python_controller", closed_loop),
                     ("closed_loop_cpp_pid", closed_loop_cpp_pid),
                     ("closed_loop_cpp_pid_cpp_loop", closed_loop_cpp_core),
                     ("python_control_forced_response", python_control)]:
        med, best = median_time(fn, args.repeat)
        out[name] = {"median_ms": round(1e3 * med, 3), "min_ms": round(1e3 * best, 3)}
    out["saturated_fraction"] = sat
    v2_cmd = closed_loop_cpp_pid().input("V2")
    out["closed_loop_cpp_pid_at_a_limit_fraction"] = float(np.mean((v2_cmd <= lim[0]) | (v2_cmd >= lim[1])))
    out["closed_loop_cpp_pid_v2_range"] = [float(v2_cmd.min()), float(v2_cmd.max())]
    out["max_difference_vs_python_control_rel"] = float(diff)
    out["ratio_python_control_over_cpp"] = out["python_control_forced_response"]["median_ms"] / out["open_loop_cpp_loop"]["median_ms"]
    print(f"{STEPS} steps of a 17-state ROM (dt* = 0.02, T* = 90), median of {args.repeat}:")
    for k, v in out.items():
        print(f"  {k}: {v}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
