"""The C++ controller (dewing::control::StateSpaceController) against python-control: the same
discrete law simulated by control.forced_response, open loop and in closed loop with a plant
held over each sample; the actuator limits; the estimator fed the saturated command."""

import dataclasses

import numpy as np
import pytest

control = pytest.importorskip("control")

from dewing.control import LQG, PID

VM2 = 500.0**2


def plant2():
    """A lightly damped mode (20 Hz, zeta = 0.05) in physical states (Cl, Cl' / w), DC gain
    1e-6 per V^2 (0.25 Cl at V_max)."""
    w, zeta, g = 2 * np.pi * 20, 0.05, 1e-6
    return control.ss([[0.0, w], [-w, -2 * zeta * w]], [[0.0], [w * g]], [[1.0, 0.0]], [[0.0]])


@pytest.mark.parametrize("design", [
    PID(1.35e5, 2e7, 50.0, derivative_filter=2e-3),
    PID(1.35e5, 2e7, method="tustin"),
    "lqg",
    "lqg with a pressure tap",
])
def test_core_matches_forced_response_of_the_same_discrete_law(design):
    dt, n = 1e-3, 400
    if design == "lqg":
        design = LQG(plant2(), [1.0, 1.0], 1e4)
    elif design == "lqg with a pressure tap":
        p = plant2()
        tapped = control.ss(p.A, p.B, np.vstack([p.C, [[0.3, -0.2]]]), np.zeros((2, 1)))
        design = LQG(tapped, [1.0, 1.0], 1e4, measurements=(0, 1), cl0=[0.47, 0.1])
    # Without limits the law is linear: the one python-control simulates.
    law = dataclasses.replace(design.law(dt), u_min=np.array([-np.inf]), u_max=np.array([np.inf]))
    rng = np.random.default_rng(1)
    t = dt * np.arange(n)
    y = 0.02 * np.cumsum(rng.standard_normal(n)) * np.sqrt(dt)
    r = 0.01 * np.sin(2 * np.pi * 5 * t)
    core = law.to_core((t, r))
    ys = np.vstack([y + k * 0.1 for k in range(law.n_measurements)])  # Cl, then the taps
    u_core = np.array([core.update(tk, yk)[0] for tk, yk in zip(t, ys.T)])
    # The law works on deviations from its operating point w_op.
    U = np.vstack([ys, r]) - law.w_op[:, None]
    res = control.forced_response(law.system(), T=t, U=U)
    scale = np.max(np.abs(u_core))
    assert np.max(np.abs(res.outputs - u_core)) <= 1e-12 * scale  # same sums, reassociated


def test_core_in_closed_loop_matches_python_control_h1():
    # The C++ plant (rom.LinearSystem, exact zero-order hold) and the C++ controller close the
    # loop, one sample per step as the run loop's hook does; python-control simulates
    # closed_loop(...).H1, the same discrete loop, at the same dt.
    from dewing.control import closed_loop

    dt, n = 1e-3, 600
    plant = plant2()
    for design in (PID(3e4, 5e6), LQG(plant, [1.0, 1.0], 1e4)):
        assert closed_loop(plant, design, dt=dt).stable
        rom = _rom_plant(plant)
        t = dt * np.arange(n)
        r = 0.02 * (1 - np.cos(2 * np.pi * 4 * t))
        core = design.law(dt).to_core((t, r))
        cl = np.empty(n)
        for k in range(n):
            cl[k] = rom.outputs()[rom.output_index("cl")]
            u = core.update(rom.time, np.array([cl[k]]))
            assert 0.0 <= u[0] <= VM2
            rom.set_input(0, u[0])
            rom.step(dt)
        assert core.saturated_updates == 0  # a linear comparison
        H1 = closed_loop(plant, design, dt=dt).H1
        ref = control.forced_response(H1, T=t, U=r).outputs
        # The ZOH maps are computed by two codes (expm here and there): ~1e-15 relative.
        assert np.max(np.abs(ref - cl)) <= 1e-12 * np.max(np.abs(cl))


def test_command_never_leaves_the_limits_and_the_estimator_sees_the_saturated_command():
    dt, n = 1e-3, 500
    plant = plant2()
    lqg = LQG(plant, [1.0, 1.0], 1e4, bias_voltage=200.0)
    law = lqg.law(dt)
    rng = np.random.default_rng(2)
    t = dt * np.arange(n)
    y = 0.3 * rng.standard_normal(n)  # wild measurements: both limits are hit
    core = law.to_core(0.0)
    xs, us = [], []
    for tk, yk in zip(t, y):
        xs.append(np.array(core.state))
        us.append(core.update(tk, np.array([yk]))[0])
    us, xs = np.array(us), np.array(xs)
    assert np.all(us >= 0.0) and np.all(us <= VM2)
    assert np.any(us == 0.0) and np.any(us == VM2) and core.saturated_updates > 50
    # The estimator, written from the plant held over dt, fed the applied (saturated)
    # normalised command: x_{k+1} = Phi x + Gamma mu + L (y - y_op - C x).
    Phi, Gam = lqg.held_plant(dt)
    L = lqg.kalman_gain(dt)
    C = np.asarray(plant.C)
    y_op = np.real(plant.dcgain()) * 200.0**2
    nx = Phi.shape[0]
    for k in range(n - 1):
        xh = xs[k, :nx]
        mu = (us[k] - 200.0**2) / VM2
        expected = Phi @ xh + Gam[:, 0] * mu + L[:, 0] * (y[k] - y_op - (C @ xh).item())
        np.testing.assert_allclose(xs[k + 1, :nx], expected, rtol=1e-9, atol=1e-12 * np.max(np.abs(xs)))


def test_pid_bias_and_limits():
    core = PID(1e5, bias_voltage=200.0).law(1e-3).to_core(0.5)
    assert core.update(0.0, np.array([0.5]))[0] == pytest.approx(200.0**2, rel=1e-15)
    assert core.update(1e-3, np.array([10.0]))[0] == 0.0  # relaxing past V = 0 is clamped
    assert core.update(2e-3, np.array([-10.0]))[0] == VM2
    with pytest.raises(ValueError, match="sample time"):
        core.update(5e-3, np.array([0.5]))
    # A model whose input is the voltage V gets sqrt of the clamped V^2.
    volts = PID(1e5, bias_voltage=200.0).to_core(1e-3, 0.5, command="voltage")
    assert volts.update(0.0, np.array([0.5]))[0] == pytest.approx(200.0, rel=1e-15)
    assert volts.update(1e-3, np.array([-10.0]))[0] == 500.0
    with pytest.raises(ValueError, match="command"):
        PID(1e5).to_core(1e-3, 0.5, command="V")


def test_references_reach_the_controller_exactly_at_its_updates():
    from dewing.control import sine_reference, step_reference

    dt = 1e-3
    t, r = sine_reference(0.47, 0.025, 0.04, t_end=0.2, dt=dt)
    core = PID(1e4, 1e6).law(dt).to_core((t, r))
    tstar = lambda tk: tk * 1.445 / 0.03
    for k in range(150):
        core.update(k * dt, np.array([0.47]))
        exact = 0.47 * (1 + 0.025 * (1 - np.cos(2 * np.pi * 0.04 * tstar(k * dt))))
        assert core.law_input[1] == pytest.approx(exact, rel=1e-15, abs=1e-16)
    core = PID(1e4, 1e6).law(dt).to_core(step_reference(0.47, 0.05, t_step=0.05))
    seen = []
    for k in range(100):
        core.update(k * dt, np.array([0.47]))
        seen.append(core.law_input[1])
    assert seen[49] == 0.47 and seen[50] == pytest.approx(0.47 * 1.05, rel=1e-15)


def _rom_plant(plant):
    from dewing import _core

    return _core.rom.LinearSystem(plant.A, plant.B, plant.C, plant.D, ["voltage_squared"], ["cl"],
                                  [1], [0.0], [VM2], 0.0)


def test_closed_loop_in_the_cpp_run_loop_matches_python_control():
    # No Python per step: dewing.time.run drives the ROM stepper and the controller hook.
    from dewing.control import closed_loop, sine_reference
    from dewing.time import run

    dt, t_end = 1e-3, 0.6
    plant = plant2()
    for design in (PID(3e4, 5e6), LQG(plant, [1.0, 1.0], 1e4)):
        # Cl_ref from 0.01 up to 0.02 at 4 Hz (V^2 = 1e4 ... 2e4 in steady state).
        ref = sine_reference(0.01, 0.5, 4.0 * 0.03 / 1.445, t_end=t_end, dt=dt)
        core = design.law(dt).to_core(ref)
        res = run(_rom_plant(plant), t_end, dt, controller=core, measured=["cl"],
                  commanded=["voltage_squared"])
        cl = res.output("cl")
        assert core.saturated_updates == 0 and cl.size == 601
        assert np.max(cl) > 0.012  # it tracks: not a trivial comparison
        expected = control.forced_response(closed_loop(plant, design, dt=dt).H1, T=res.time,
                                           U=np.interp(res.time, *ref)).outputs
        assert np.max(np.abs(expected - cl)) <= 1e-12 * np.max(np.abs(cl))
        # Recorded inputs are those in force over the step ending at each sample.
        assert np.all(res.input("voltage_squared") >= 0) and np.all(res.input("voltage_squared") <= VM2)


def test_closed_loop_run_resumes_from_a_checkpoint_bitwise(tmp_path):
    from dewing.time import run

    dt = 1e-3
    plant = plant2()
    design = LQG(plant, [1.0, 1.0], 1e4)
    ref = ([0.0, 0.1, 0.1 + 1e-9], [0.0, 0.0, 0.05])

    def fresh():
        return _rom_plant(plant), design.law(dt).to_core(ref)

    rom, core = fresh()
    whole = run(rom, 0.4, dt, controller=core, measured=["cl"], commanded=["voltage_squared"])
    path = tmp_path / "loop.ckpt"
    rom, core = fresh()
    run(rom, 0.2, dt, controller=core, measured=["cl"], commanded=["voltage_squared"], checkpoint=path)
    rom, core = fresh()
    rest = run(rom, 0.4, dt, controller=core, measured=["cl"], commanded=["voltage_squared"], checkpoint=path)
    assert rest.resumed and np.max(whole.output("cl")) > 0.04  # the step is tracked
    n = rest.time.size
    np.testing.assert_array_equal(rest.output("cl"), whole.output("cl")[-n:])
    np.testing.assert_array_equal(rest.input("voltage_squared"), whole.input("voltage_squared")[-n:])
    assert core.updates > 0
    # Another law's state is refused.
    rom, other = _rom_plant(plant), LQG(plant, [1.0, 1.0], 2e4).law(dt).to_core(ref)
    with pytest.raises(ValueError, match="fingerprint"):
        run(rom, 0.4, dt, controller=other, measured=["cl"], commanded=["voltage_squared"], checkpoint=path)


def test_lqg_anti_windup_recovers_from_saturation_faster_than_without():
    # Cl_ref = 0.4 is beyond the 0.25 that V_max holds until t = 0.3 s, then 0.1. Without
    # anti-windup the integral winds up and the estimator believes in commands never applied.
    from dewing.time import run

    dt, plant = 1e-3, plant2()
    ref = ([0.0, 0.3, 0.3 + 1e-9], [0.4, 0.4, 0.1])

    def recovery(anti_windup):
        core = LQG(plant, [1.0, 1.0], 1e4, anti_windup=anti_windup).law(dt).to_core(ref)
        res = run(_rom_plant(plant), 1.5, dt, controller=core, measured=["cl"], commanded=["voltage_squared"])
        t, cl = res.time, res.output("cl")
        assert core.saturated_updates > 100 and np.all(res.input("voltage_squared") <= VM2)
        off = t[(t > 0.3) & (np.abs(cl - 0.1) > 0.005)]  # outside 5 % of the new reference
        return off.max() - 0.3

    with_aw, without = recovery(True), recovery(False)
    assert with_aw < 0.5 * without  # measured 0.138 s against 0.398 s


def test_a_python_controller_runs_in_the_same_loop_and_agrees():
    # The issue keeps Python controllers (a _core.time.Controller subclass, called per step);
    # the same PI law written in numpy gives the C++ controller's run to round-off.
    from dewing import _core
    from dewing.time import run

    dt, plant = 1e-3, plant2()
    law = PID(3e4, 5e6).law(dt)

    class PythonPI(_core.time.Controller):
        def __init__(self):
            super().__init__()
            self.x = np.zeros(law.n_states)

        def n_measurements(self):
            return 1

        def n_commands(self):
            return 1

        def update(self, t, y):
            w = np.array([y[0], 0.015])
            v = law.C @ self.x + law.D @ w
            u = np.clip(v, 0.0, VM2)
            self.x = law.A @ self.x + law.B @ w + law.B_aw @ (u - v)
            return u

    kw = {"measured": ["cl"], "commanded": ["voltage_squared"]}
    py = run(_rom_plant(plant), 0.3, dt, controller=PythonPI(), **kw).output("cl")
    cpp = run(_rom_plant(plant), 0.3, dt, controller=law.to_core(0.015), **kw).output("cl")
    assert np.max(cpp) > 0.01
    np.testing.assert_allclose(py, cpp, rtol=0, atol=1e-14 * np.max(np.abs(cpp)))


def test_designs_on_a_rom_object_run_on_its_stepper():
    # dewing.rom's StateSpaceROM: deviations about V = 0 (output_offset holds Cl_0), input "V2".
    from dewing.control import closed_loop
    from dewing.rom import V2_LIMITS, StateSpaceROM

    p, dt = plant2(), 1e-3
    rom = StateSpaceROM(A=np.asarray(p.A), B=np.asarray(p.B), C=np.asarray(p.C), D=np.asarray(p.D),
                        state_names=["cl", "cl_rate"], output_names=["cl"],
                        state_offset=np.zeros(2), output_offset=np.array([0.47]))
    lqg = LQG(rom, [1.0, 1.0], 1e4)  # in the stepper's terms: deviations, cl0 = 0
    assert closed_loop(rom, lqg, dt=dt).stable
    core = lqg.to_core(dt, 0.02)  # Cl_0 + 0.02
    res = rom.to_stepper(v2_limits=V2_LIMITS).run(0.5, dt, controller=core, measured=["cl"],
                                                   commanded=["V2"])
    assert abs(res.output("cl")[-1] - 0.02) < 1e-4  # integral action: tracked
