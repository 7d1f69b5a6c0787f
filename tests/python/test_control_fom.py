"""A lift controller inside the coupled full-order model (dewing.CoupledModel) through the C++
run loop: the model's "voltage" channel gets sqrt of the clamped V^2, and every command is the
law applied to the lift measured after the step before (replayed here from the record)."""

import numpy as np
import pytest

import dewing
from dewing.control import PID
from dewing.time import run


def test_pid_commands_the_voltage_of_the_coupled_model(coupled_case):
    # conftest.coupled_case: 1 536 cells about a 60-element membrane at its equilibrium.
    m, flow, _, state, snapshot = coupled_case
    flow.restore(snapshot)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-4, state=state)
    tc = cm.flow.conditions.convective_time
    dt = 0.01 * tc
    cl0 = float(cm._core.outputs()[cm._core.output_index("cl")])
    # A 5 % step (Fig. 10) with the paper's gains read as squared field.
    pid = PID.from_field_gains(5.4e13, 8e15)
    law = pid.law(dt)
    core = pid.to_core(dt, cl0 * 1.05, command="voltage")
    res = run(cm._core, 4 * dt, dt, controller=core, measured=["cl"], commanded=["voltage"])
    cl, volts = res.output("cl"), res.input("voltage")
    assert core.updates == 5 and res.time.size == 5
    # Replay: the recorder holds, at sample k, the voltage in force over step k - 1, which the
    # law computed from cl[k - 1].
    x = np.zeros(law.n_states)
    for k in range(4):
        w = np.array([cl[k], cl0 * 1.05])
        v = (law.C @ x + law.D @ w).item()
        u = min(max(v, 0.0), 500.0**2)
        x = law.A @ x + law.B @ w + law.B_aw[:, 0] * (u - v)
        assert volts[k + 1] == pytest.approx(np.sqrt(u), rel=1e-12)
    assert np.all((volts >= 0) & (volts <= 500.0)) and volts[-1] > 40.0  # K_p e alone: ~50 V


def test_a_multi_sensor_lqg_reads_pressure_taps_of_the_coupled_model(coupled_case):
    """run_coupled(..., taps=[...]): an LQG measuring Cl and a pressure tap takes the tap from
    the coupled model's output entries, about its value at the start; a tap count that does not
    match the design's measurements is refused before the run."""
    import control

    from dewing.control import LQG
    from dewing.control import scenarios as sc

    m, flow, _, state, snapshot = coupled_case
    flow.restore(snapshot)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-4, state=state)
    w = 2 * np.pi * 20.0
    plant = control.ss([[0.0, w], [-w, -0.1 * w]], [[0.0], [w * 5e-7]], [[1.0, 0.0], [0.0, 0.5]],
                       [[0.0], [0.0]])
    lqg = LQG(plant, [1.0, 1.0], 1e6, measurements=(0, 1), lqr="discrete", noise_ratio=10.0)
    s = sc.Scenario("step", "step", 0.03, fraction=0.05)
    with pytest.raises(ValueError, match="taps"):
        sc.run_coupled(cm, s, lqg, dt_convective=0.01)
    r = sc.run_coupled(cm, s, lqg, dt_convective=0.01, taps=["pressure_jump[30]"])
    assert r.updates == 4 and np.all(np.isfinite(r.cl))
    assert np.all((r.voltage >= 0) & (r.voltage <= 500.0)) and r.voltage[-1] > 0
