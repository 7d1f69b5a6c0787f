"""The paper's scenarios (dewing.control.scenarios) on a linear ROM, against python-control's
simulation of the same discrete closed loop, and a short closed-loop run of the coupled
full-order model: the command stays within 0 <= V <= V_max and Cl moves toward the reference."""

import numpy as np
import pytest

control = pytest.importorskip("control")

import dewing  # noqa: E402
from dewing.control import LQG, PID, closed_loop, low_pass  # noqa: E402
from dewing.control import scenarios as sc  # noqa: E402

TC = 0.03 / 1.445
CL0 = 0.47


def plant():
    """A lightly damped aeroelastic-like mode (St 0.5, 10 % damping) and a slow fluid lag
    (St 0.1), DC gain 2e-6 per V^2 (0.5 of lift at V_max^2), time in s, states scaled alike
    (q, q' / w1 in Cl units, the lagged lift)."""
    w1, w2 = 2 * np.pi * 0.5 / TC, 2 * np.pi * 0.1 / TC
    A = [[0.0, w1, 0.0], [-w1, -0.2 * w1, 0.0], [w2, 0.0, -w2]]
    return control.ss(A, [[0.0], [w1 * 2e-6], [0.0]], [[0.0, 0.0, 1.0]], [[0.0]])


def lqg():
    p = plant()
    return LQG(p, 1.0, 1e3)


@pytest.mark.parametrize("design", [PID(2e4, 5e6), lqg()], ids=["pid", "lqg"])
@pytest.mark.parametrize("name", ["step", "sine_st0.04"])
def test_rom_scenario_is_the_discrete_closed_loop_of_python_control(design, name):
    s = sc.Scenario(name, sc.PAPER_SCENARIOS[name].kind, 30.0, sc.PAPER_SCENARIOS[name].fraction,
                    sc.PAPER_SCENARIOS[name].strouhal)
    dt_c = 0.02
    r = sc.run_rom(plant(), CL0, s, design, dt_convective=dt_c)
    dt = dt_c * TC
    # No saturation here (V^2 within limits): the loop is linear, H1 of closed_loop(dt).
    assert r.saturated == 0 and np.all(r.voltage_squared >= 0)
    h1 = closed_loop(plant(), design, dt=dt).H1
    t = np.arange(r.time_convective.size) * dt
    ref = r.cl_ref - CL0
    y = control.forced_response(h1, t, ref).outputs
    # The recorder's Cl at sample k is the plant's output after step k - 1, the same as the
    # sampled system's y_k; round-off of 400-1500 steps of an exact ZOH.
    np.testing.assert_allclose(r.cl - CL0, y, rtol=0, atol=1e-10 * np.max(np.abs(ref)))
    if name == "step":
        assert abs(r.cl[-1] - CL0 * 1.05) < 0.02 * CL0 * 0.05  # settled within 2 % of the step


def feedthrough_plant():
    p = plant()
    return control.ss(p.A, p.B, p.C, [[-1e-6]])  # against the DC gain 2e-6: an opposite jump


@pytest.mark.parametrize("kind", ["pid", "lqg", "lqg_filtered"])
def test_a_plant_with_feedthrough_closes_the_loop_as_the_run_loop_does(kind):
    """The aeroelastic ROM with the added mass has a direct V^2 -> Cl feedthrough D (the
    pressure of the membrane's acceleration; docs/rom.md). The run loop measures Cl after each
    step with that step's command still set, y_k = C x_k + D u_(k-1): closed_loop(dt) holds
    the plant so (without it a PID with K_p != 0 is an algebraic loop), and the discrete LQG
    is designed on that sampled model (LQG.discrete_model)."""
    p, pd = plant(), feedthrough_plant()
    s = sc.Scenario("step", "step", 30.0, fraction=0.05)
    # lqg_filtered: with the roll-off (a Butterworth at St 0.5 on the measured Cl, inside the law).
    flt = low_pass(0.5 / TC) if kind == "lqg_filtered" else None
    design = PID(2e4, 5e6) if kind == "pid" else LQG(pd, 1.0, 1e3, lqr="discrete", measurement_filter=flt)
    r = sc.run_rom(pd, CL0, s, design, dt_convective=0.02)
    dt = 0.02 * TC
    assert r.saturated == 0
    h1 = closed_loop(pd, design, dt=dt).H1
    t = np.arange(r.time_convective.size) * dt
    ref = r.cl_ref - CL0
    y = control.forced_response(h1, t, ref).outputs
    np.testing.assert_allclose(r.cl - CL0, y, rtol=0, atol=1e-10 * np.max(np.abs(ref)))
    assert closed_loop(pd, design, dt=dt).stable
    if kind == "pid":  # settled within 2 % of the step; the D = 0 loop is c2d's alone
        assert abs(r.cl[-1] - CL0 * 1.05) < 0.02 * CL0 * 0.05
        h0 = closed_loop(p, design, dt=dt).H1
        assert h1.nstates == h0.nstates + 1  # the input of the last step


def test_rom_open_loop_step_is_the_dc_gain_step():
    s = sc.Scenario("step", "step", 60.0, fraction=0.05)
    r = sc.run_rom(plant(), CL0, s, None, dt_convective=0.05)
    assert r.controller == "open" and r.saturated == 0
    assert r.voltage_squared[-1] == pytest.approx(0.05 * CL0 / 2e-6, rel=1e-12)
    assert r.cl[-1] == pytest.approx(CL0 * 1.05, rel=1e-6)  # 60 c/V: the fluid lag decayed


def test_saturation_respected_and_reductions_on_a_rom_gust_channel():
    """A plant with a gust input (deg): the lowering gust of Eq. 16 against open loop and PID."""
    p = plant()
    w2 = 2 * np.pi * 0.1 / TC
    gust = control.ss(control.tf([0.05 * w2], [1.0, w2]))  # 0.05 Cl per deg through the fluid lag
    both = control.append(p, gust)
    both = control.ss(both.A, both.B, both.C[[0]] + both.C[[1]], [[0.0, 0.0]])
    s = sc.Scenario("gust", "gust", 100.0, strouhal=0.01, delta_deg=0.4)
    ol = sc.run_rom(both, CL0, s, None, dt_convective=0.05)
    cl = sc.run_rom(both, CL0, s, PID(2e4, 5e6), dt_convective=0.05)
    # Open loop: the lift follows the gust, 0.05 per deg * 0.4 deg amplitude (slow: quasi-steady).
    assert ol.amplitude() == pytest.approx(0.05 * 0.4, rel=0.02)
    assert np.all((cl.voltage_squared >= 0) & (cl.voltage_squared <= 500.0**2))
    red = sc.reduction(ol, cl)
    assert 0.5 < red < 1.0
    # The integral winds the command up against the gust's lift loss; nothing clipped here.
    assert cl.voltage_squared.max() > 0 and cl.saturated == 0


def test_periodic_gust_reduction_is_the_linear_prediction():
    """Over the second gust period (the transient of the first decayed, nothing clipped) the
    reduction of the lift oscillation of a linear loop is 1 - |H2 / H2_open| at St_alpha:
    the cosine part of Eq. 16 passes through H2, its mean is rejected by the integral.
    gust_comparison over each of gust_periods against the same reduction()."""
    p = plant()
    w2 = 2 * np.pi * 0.1 / TC
    gust = control.ss(control.tf([0.05 * w2], [1.0, w2]))
    both = control.append(p, gust)
    both = control.ss(both.A, both.B, both.C[[0]] + both.C[[1]], [[0.0, 0.0]])
    s = sc.Scenario("gust", "gust", 200.0, strouhal=0.02, delta_deg=0.4)
    dt_c = 0.05
    ol = sc.run_rom(both, CL0, s, None, dt_convective=dt_c)
    for design in (PID(2e4, 5e6), LQG(p, 1.0, 1e3, lqr="discrete", measurement_filter=low_pass(0.5 / TC))):
        cl = sc.run_rom(both, CL0, s, design, dt_convective=dt_c)
        periods = sc.gust_periods(s)
        assert periods == [(0.0, 50.0), (50.0, 100.0), (100.0, 150.0), (150.0, 200.0)]
        rows = [sc.gust_comparison(ol, cl, w) for w in periods]
        for w, row in zip(periods, rows):
            assert row["reduction"] == sc.reduction(ol, cl, "amplitude", w)
            assert row["reduction_max_deviation"] == sc.reduction(ol, cl, "max_deviation", w)
        # The first period's transient clips at V = 0 (the one-sided actuator); the last is linear.
        assert rows[-1]["time_at_zero_voltage_convective"] == 0 and np.all(cl.voltage_squared[-1000:] > 0)
        f = closed_loop(both, design, dt=dt_c * TC, disturbance=1).frequency_response([0.02])
        linear = 1 - abs(f.H2[0]) / abs(f.H2_open[0])
        # Sampled at 1000 points a period, the peak-to-peak is within 1e-5 of the continuous one.
        assert rows[-1]["reduction"] == pytest.approx(linear, abs=2e-3)
        assert 0.1 < linear < 1.0


def test_smoothed_amplitude_and_high_frequency_rms_separate_a_gust_from_membrane_jitter():
    """A St 0.02 lift oscillation of amplitude 1 with a St 11 one of 0.01 on top (the coupled
    model's membrane modes and step-to-step scatter): the 1-c/V running mean gives the slow
    amplitude (sinc(0.02) = 0.99934), the raw peak-to-peak both; the rms above St 5 is
    0.01 / sqrt(2) (less the high-pass's 0.2 % at St 11)."""
    t = np.arange(0.0, 100.0 + 1e-9, 0.01)
    y = np.sin(2 * np.pi * 0.02 * t) + 0.01 * np.sin(2 * np.pi * 11.0 * t)
    w = (25.0, 75.0)
    assert sc.oscillation_amplitude(t, y, w) == pytest.approx(1.01, abs=2e-4)
    assert sc.oscillation_amplitude(t, y, w, smooth=1.0) == pytest.approx(np.sinc(0.02), abs=1e-4)
    # Forward and backward through |H|^2 = 1 / (1 + (5 / 11)^8) of the 4th-order Butterworth.
    passed = 1.0 / (1.0 + (5.0 / 11.0) ** 8)
    assert sc.high_frequency_rms(t, y, w) == pytest.approx(passed * 0.01 / np.sqrt(2), rel=5e-4)
    with pytest.raises(ValueError, match="strouhal"):
        sc.high_frequency_rms(t, y, w, strouhal=60.0)


def test_sine_tracking_response_is_the_closed_loop_frequency_response():
    """Over the third period of a sine (St 0.04, transient decayed, nothing clipped) the fitted
    gain and lag of Cl against Cl_ref are |H1| and -arg H1 at St 0.04 (sampled:
    the mean, cos and sin fit of 500 samples a period)."""
    s = sc.Scenario("sine", "sine", 75.0, fraction=0.025, strouhal=0.04)
    for design in (PID(2e4, 5e6), lqg()):
        r = sc.run_rom(plant(), CL0, s, design, dt_convective=0.05)
        assert r.saturated == 0
        gain, lag, lag_t = r.tracking_response()
        h = closed_loop(plant(), design, dt=0.05 * TC).frequency_response([0.04]).H1[0]
        assert gain == pytest.approx(abs(h), rel=1e-3)
        assert lag == pytest.approx(-np.degrees(np.angle(h)), abs=0.1)
        assert lag_t == pytest.approx(lag / 360 / 0.04)
    with pytest.raises(ValueError, match="sine"):
        sc.run_rom(plant(), CL0, sc.Scenario("step", "step", 5.0, fraction=0.05), PID(2e4, 5e6)).tracking_response()


def test_rom_scenario_refuses_a_gust_without_a_gust_input():
    with pytest.raises(ValueError, match="gust input"):
        sc.run_rom(plant(), CL0, sc.PAPER_SCENARIOS["gust_slow"], PID(1.0, 1.0))


def test_result_round_trips_through_its_file(tmp_path):
    r = sc.run_rom(plant(), CL0, sc.Scenario("step", "step", 5.0, fraction=0.05), PID(2e4, 5e6))
    r.write(tmp_path / "r.h5")
    back = sc.read_result(tmp_path / "r.h5")
    assert back.scenario == r.scenario and back.controller == "pid"
    for k in ("time_convective", "cl", "cl_ref", "voltage_squared"):
        assert np.array_equal(getattr(back, k), getattr(r, k))
    a, b = back.summary(), r.summary()
    assert a.keys() == b.keys()
    for k in a:  # nan (a rise time not reached in 5 c/V) compares unequal to itself
        assert a[k] == b[k] or (a[k] != a[k] and b[k] != b[k])


def test_closed_loop_coupled_step_respects_the_limits_and_raises_the_lift(coupled_case):
    # conftest.coupled_case: 1 536 cells about a 60-element membrane at its equilibrium.
    m, flow, _, state, snapshot = coupled_case
    flow.restore(snapshot)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-4, state=state)
    s = sc.Scenario("step", "step", 1.6, fraction=0.05)
    # An aggressive PI: the initial error alone asks for V^2 well above the limit (saturates).
    # The limit is 150 V: a sudden 500 V (the paper's V_max) slackens this loaded membrane,
    # 300 V inverts an element within five steps.
    r = sc.run_coupled(cm, s, PID(2e7, 1e8, v_max=150.0), dt_convective=0.02)
    v = r.voltage
    assert np.all((v >= 0) & (v <= 150.0)) and r.saturated > 0
    assert r.cl_ref[-1] == pytest.approx(1.05 * r.cl0, rel=1e-12)
    # Cl moves toward the reference: after the first dip (the membrane accelerating), over the
    # second half of the run, when the relaxed membrane has cambered.
    late = r.time_convective > 0.8
    assert np.mean(r.cl[late]) - r.cl0 > 0.1 * (r.cl_ref[-1] - r.cl0)
    with pytest.raises(ValueError, match="t = 0"):
        sc.run_coupled(cm, s, PID(1.0, 1.0))


def gust_plant():
    """plant() with a gust input: 0.05 Cl per deg through the fluid lag's state."""
    p = plant()
    w2 = 2 * np.pi * 0.1 / TC
    B = np.column_stack([np.asarray(p.B)[:, 0], [0.0, 0.0, 0.05 * w2]])
    return control.ss(p.A, B, p.C, [[0.0, 0.0]])


def test_gust_channel_identified_from_a_gust_run_and_feedforward_helps():
    from dewing.control.disturbance import feedforward_gain, identify_gust_channel

    truth = gust_plant()
    s = sc.Scenario("gust", "gust", 100.0, strouhal=0.02, delta_deg=0.4)
    run = sc.run_rom(truth, CL0, s, PID(2e4, 5e6), dt_convective=0.05)
    # The recorded V^2 and angle at sample k held over step k - 1: shift to "held from k".
    dt = 0.05 * TC
    g = identify_gust_channel(plant(), dt, run.voltage_squared[1:], run.alpha_deg[1:],
                              run.cl[:-1] - CL0)
    np.testing.assert_allclose(g.b_gust, np.asarray(truth.B)[:, 1], rtol=1e-6,
                               atol=1e-6 * np.max(np.abs(np.asarray(truth.B)[:, 1])))
    assert abs(g.d_gust) < 1e-8 and g.relative_residual < 1e-8
    k = feedforward_gain(g.plant)
    assert k == pytest.approx(0.05 / 2e-6, rel=1e-6)  # V^2 per deg
    fb = sc.run_rom(g.plant, CL0, s, PID(2e4, 5e6), dt_convective=0.05)
    ff = sc.run_rom(g.plant, CL0, s, PID(2e4, 5e6), dt_convective=0.05, feedforward=(k, 1.0))
    ol = sc.run_rom(g.plant, CL0, s, None, dt_convective=0.05)
    assert sc.reduction(ol, ff) > sc.reduction(ol, fb) + 0.1
    assert ff.controller == "pid+ff" and np.all(ff.voltage_squared >= 0)
    with pytest.raises(ValueError, match="no gust"):
        identify_gust_channel(plant(), dt, run.voltage_squared, 0 * run.alpha_deg, run.cl)


def test_coupled_gust_scenario_feeds_the_lowering_gust_of_eq16(coupled_case):
    m, flow, _, state, snapshot = coupled_case
    flow.restore(snapshot)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-4, state=state)
    cm.enable_convected_gust(0.1 * 0.03)  # enters a tenth of a chord upstream: 0.1 c/V delay
    s = sc.Scenario("gust", "gust", 0.3, strouhal=0.5, delta_deg=0.4)
    try:
        r = sc.run_coupled(cm, s, PID(1e4, 1e6), dt_convective=0.02)
    finally:  # the flow solver is the session fixture's: switch its gust off again
        flow._solver.set_gust_field(dewing._core.fv.GustField())
        flow.restore(snapshot)
    # The angle reaching the leading edge once the gust has crossed the 0.1 c/V from its entry:
    # alpha - alpha0 = -0.4 [1 - cos(2 pi St t*)], the lowering reading of Eq. 16.
    late = r.time_convective >= 0.1 + 1e-9
    expected = -0.4 * (1 - np.cos(2 * np.pi * 0.5 * r.time_convective))
    np.testing.assert_allclose(r.alpha_deg[late], expected[late], atol=1e-9)
    assert np.all((r.voltage >= 0) & (r.voltage <= 500.0))
