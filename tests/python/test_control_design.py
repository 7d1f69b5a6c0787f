"""dewing.control designs against closed forms: LQR and Kalman gains of scalar and
double-integrator plants, the PID discretisation, the closed-loop transfer functions and their
bandwidth, the stability limit of a gain sweep, the unit reading, and bad input."""


import numpy as np
import pytest

control = pytest.importorskip("control")

from dewing.control import (
    LQG,
    PID,
    check_reference,
    closed_loop,
    field_squared_to_voltage_squared,
    gain_sweep,
    reachable_lift,
    stability_limit,
)

VM2 = 500.0**2
EPS = np.finfo(float).eps


def first_order(a=1.0, b=2.0):
    """Cl' = -a Cl + b V^2."""
    return control.ss([[-a]], [[b]], [[1.0]], [[0.0]])


def test_lqr_gains_of_a_double_integrator_against_the_closed_form():
    # Plant Cl' = b V^2 with integral action z' = -Cl: with x1 = -z, x2 = Cl it is the double
    # integrator x1'' = beta u (beta = b V_max^2), whose LQR is K' = [sqrt(q1/r'), sqrt(q2/r' +
    # 2 sqrt(q1/r'))] for u' = beta u, r' = r / beta^2.
    b, q, qi, r = 3e-6, 2.0, 5.0, 0.7
    with pytest.warns(UserWarning, match="unstable pole"):
        lqg = LQG(control.ss([[0.0]], [[b]], [[1.0]], [[0.0]]), q, qi, r=r)
    beta = b * VM2
    rp = r / beta**2
    k1 = np.sqrt(qi / rp)
    k2 = np.sqrt(q / rp + 2 * np.sqrt(qi / rp))
    # u = -K [Cl; z] = -(k2 / beta) Cl + (k1 / beta) z; Riccati solved to ~1e-14, gains ~ 1e3.
    np.testing.assert_allclose(lqg.K, [[k2 / beta, -k1 / beta]], rtol=1e-10)


def test_kalman_gains_of_a_scalar_plant_against_the_closed_forms():
    a, b, ratio = 1.5, 2e-6, 1e5
    lqg = LQG(first_order(a, b), 1.0, 1e4, noise_ratio=ratio)
    beta2q = (b * VM2) ** 2 * ratio
    # Continuous: -2 a P - P^2 + beta^2 QN = 0 (RN = 1), L = P.
    np.testing.assert_allclose(lqg.kalman_gain(), [[-a + np.sqrt(a * a + beta2q)]], rtol=1e-10)
    # Discrete predictor: P = Phi^2 P - Phi^2 P^2 / (P + 1) + Gamma^2 QN, L = Phi P / (P + 1).
    dt = 0.01
    phi = np.exp(-a * dt)
    gam = (1 - phi) / a * b * VM2
    gq = gam**2 * ratio
    c1 = (1 - phi**2) - gq
    P = (-c1 + np.sqrt(c1 * c1 + 4 * gq)) / 2
    np.testing.assert_allclose(lqg.kalman_gain(dt), [[phi * P / (P + 1)]], rtol=1e-10)


def test_kalman_gains_of_a_double_integrator_against_the_closed_form():
    # x1' = x2, x2' = beta w, y = x1: L = [sqrt(2) (q)^(1/4), sqrt(q)], q = beta^2 QN / RN.
    beta, ratio = 2.0 / VM2, 1e5
    plant = control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [beta]], [[1.0, 0.0]], [[0.0]])
    with pytest.warns(UserWarning, match="unstable pole"):
        lqg = LQG(plant, 1.0, 1.0, noise_ratio=ratio)
    q = (beta * VM2) ** 2 * ratio
    # The Riccati solution's relative accuracy is ~ cond * eps with cond ~ sqrt(q) = 6e2.
    np.testing.assert_allclose(lqg.kalman_gain().ravel(), [np.sqrt(2) * q**0.25, np.sqrt(q)], rtol=1e-8)


def test_discrete_lqr_tends_to_the_continuous_one_at_first_order():
    w, zeta, g = 2 * np.pi * 20, 0.05, 1e-6
    plant = control.ss([[0.0, w], [-w, -2 * zeta * w]], [[0.0], [w * g]], [[1.0, 0.0]], [[0.0]])
    lqg = LQG(plant, [1.0, 1.0], 1e4, lqr="discrete")
    e1, e2 = (np.max(np.abs(lqg.gains(dt) - lqg.K)) for dt in (1e-3, 5e-4))
    assert np.log2(e1 / e2) == pytest.approx(1.0, abs=0.05)
    assert np.array_equal(LQG(plant, [1.0, 1.0], 1e4).gains(1e-3), lqg.K)  # continuous default


def test_pid_zoh_is_the_forward_rectangle_integral_and_the_exact_filter():
    kp, ki, kd, tf, dt = 2.0, 3.0, 0.5, 0.05, 0.01
    sys = PID(kp, ki, kd, derivative_filter=tf).system(dt)
    a = np.exp(-dt / tf)
    np.testing.assert_allclose(sys.A, np.diag([1.0, a]), atol=1e-15)
    # e = r - y: the B and D columns are -/+ those from e.
    np.testing.assert_allclose(sys.B, [[-dt, dt], [-(1 - a), 1 - a]], atol=1e-15)
    np.testing.assert_allclose(sys.C, [[ki, -kd / tf]], atol=1e-12)
    np.testing.assert_allclose(sys.D, [[-(kp + kd / tf), kp + kd / tf]], atol=1e-12)


def test_pid_setpoint_weights_act_on_the_reference_only():
    kp, ki, kd, tf = 2.0, 3.0, 0.5, 0.05
    sys = PID(kp, ki, kd, derivative_filter=tf, setpoint_weights=(0.5, 0.0)).system()
    np.testing.assert_allclose(sys.D, [[-(kp + kd / tf), 0.5 * kp]], atol=1e-14)
    np.testing.assert_allclose(sys.B, [[-1.0, 1.0], [-1.0 / tf, 0.0]], atol=1e-14)


def pi_loop_analytic(s, a, b, kp, ki):
    den = s * s + (a + b * kp) * s + b * ki
    return b * (kp * s + ki) / den, s * (s + a) / den


def test_closed_loop_transfer_functions_and_bandwidth_of_pi_on_a_first_order_plant():
    a, b, kp, ki = 1.0, 2.0, 1.5, 4.0
    velocity, chord = 1.445, 0.03
    cl = closed_loop(first_order(a, b), PID(kp, ki), velocity=velocity, chord=chord)
    assert cl.stable
    np.testing.assert_allclose(np.sort_complex(cl.poles()), [-2 - 2j, -2 + 2j], atol=1e-12)
    st = np.logspace(-4, -1, 7)
    resp = cl.frequency_response(st)
    s = 2j * np.pi * st * velocity / chord
    h1, h2 = pi_loop_analytic(s, a, b, kp, ki)
    np.testing.assert_allclose(resp.H1, h1, rtol=1e-12)
    np.testing.assert_allclose(resp.H2, h2, rtol=1e-12)
    # -3 dB of H1: 2 |b(kp jw + ki)|^2 = |den(jw)|^2, a polynomial in w^2.
    A2, B2 = (a + b * kp) ** 2, b * ki
    # |den|^2 = w^4 + (A2 - 2 B2) w^2 + B2^2; 2|num|^2 = 2 b^2 (kp^2 w^2 + ki^2).
    roots = np.roots([1.0, A2 - 2 * B2 - 2 * b * b * kp * kp, B2 * B2 - 2 * b * b * ki * ki])
    w3 = np.sqrt(max(r.real for r in roots if r.real > 0))
    st3 = w3 / (2 * np.pi) * chord / velocity
    # Bisection to 1e-10 relative.
    assert cl.tracking_bandwidth() == pytest.approx(st3, rel=1e-8)
    # |H2| = 1: |jw (jw + a)|^2 = |den|^2 -> w^2 (w^2 + a^2) = w^4 + (A2 - 2 B2) w^2 + B2^2.
    w1 = np.sqrt(B2 * B2 / (a * a - A2 + 2 * B2))
    assert cl.rejection_bandwidth() == pytest.approx(w1 / (2 * np.pi) * chord / velocity, rel=1e-8)
    _, pm, _, _ = cl.margins()
    assert pm > 0


def test_disturbance_through_a_plant_input():
    # Cl' = -a Cl + b V^2 + b_g g: H2 = b_g s / den, open loop b_g / (s + a); their ratio is
    # the output disturbance's H2, so the rejection bandwidths agree.
    a, b, bg, kp, ki = 1.0, 2.0, 0.3, 1.5, 4.0
    plant = control.ss([[-a]], [[b, bg]], [[1.0]], [[0.0, 0.0]])
    gust = closed_loop(plant, PID(kp, ki), disturbance=1)
    st = np.logspace(-4, -1, 5)
    s = 2j * np.pi * st * 1.445 / 0.03
    resp = gust.frequency_response(st)
    np.testing.assert_allclose(resp.H2, bg * s / (s * s + (a + b * kp) * s + b * ki), rtol=1e-12)
    np.testing.assert_allclose(resp.H2_open, bg / (s + a), rtol=1e-12)
    output = closed_loop(first_order(a, b), PID(kp, ki))
    assert gust.rejection_bandwidth() == pytest.approx(output.rejection_bandwidth(), rel=1e-9)
    with pytest.raises(ValueError, match="disturbance"):
        closed_loop(plant, PID(kp, ki), disturbance=0)


def test_discrete_closed_loop_approaches_the_continuous_one_at_first_order():
    plant = first_order()
    errs = []
    for dt in (0.01, 0.005):
        r = closed_loop(plant, PID(1.5, 4.0), dt=dt).frequency_response([0.001, 0.01])
        c = closed_loop(plant, PID(1.5, 4.0)).frequency_response([0.001, 0.01])
        errs.append(np.max(np.abs(r.H1 - c.H1)))
    assert np.log2(errs[0] / errs[1]) == pytest.approx(1.0, abs=0.1)


def test_integral_gain_sweep_finds_the_routh_limit():
    # 1/(s+1)^3 with V^2 = K_i int e: s^4 + 3 s^3 + 3 s^2 + s + K_i; Routh's last pivot is
    # 1 - 9 K_i / 8, so the loop is stable iff K_i < 8/9.
    plant = control.ss(control.tf([1.0], [1.0, 3.0, 3.0, 1.0]))
    sweep = gain_sweep(plant, lambda k: PID(0.0, k), [0.2, 0.4, 0.6, 1.0, 1.2], name="K_i")
    assert list(sweep.stable) == [True, True, True, False, False]
    assert sweep.stability_limit == pytest.approx(8 / 9, rel=1e-5)  # bisection to 1e-6
    limit = stability_limit(plant, lambda k: PID(0.0, k), 0.1, 2.0, rtol=1e-9)
    assert limit == pytest.approx(8 / 9, rel=1e-8)
    # The proportional loop: s^3 + 3 s^2 + 3 s + 1 + K_p, stable iff K_p < 8.
    assert stability_limit(plant, lambda k: PID(k), 1.0, 20.0, rtol=1e-9) == pytest.approx(8.0, rel=1e-8)
    bw = sweep.bandwidths()
    assert bw.shape == (5, 2) and np.all(np.diff(bw[:3, 1]) > 0)  # more K_i, wider rejection


def test_lqg_closed_loop_tracks_and_is_stable_on_a_second_order_plant():
    # A lightly damped mode (20 Hz, zeta = 0.05) in states (Cl, Cl' / w), DC gain 1e-6 per V^2.
    w, zeta, g = 2 * np.pi * 20, 0.05, 1e-6
    plant = control.ss([[0.0, w], [-w, -2 * zeta * w]], [[0.0], [w * g]], [[1.0, 0.0]], [[0.0]])
    for dt in (None, 1e-3):
        cl = closed_loop(plant, LQG(plant, [1.0, 1.0], 1e4), dt=dt)
        assert cl.stable
        # Integral action: unit tracking at zero frequency, disturbance rejected there.
        r = cl.frequency_response([1e-6])
        assert abs(r.H1[0] - 1) < 1e-4 and abs(r.H2[0]) < 1e-4
    # Multi-sensor: a pressure tap beside Cl; integral action on Cl only.
    tapped = control.ss(plant.A, plant.B, np.vstack([plant.C, [[0.3, -0.2]]]), np.zeros((2, 1)))
    lqg2 = LQG(tapped, [1.0, 1.0], 1e4, measurements=(0, 1))
    assert lqg2.kalman_gain().shape == (2, 2)
    cl2 = closed_loop(tapped, lqg2, dt=1e-3)
    assert cl2.stable and abs(cl2.frequency_response([1e-6]).H1[0] - 1) < 1e-4


def test_margins_of_integral_control_on_a_lightly_damped_mode():
    # L = K_i g w^2 / (s (s^2 + 2 zeta w s + w^2)): the phase is -180 deg at s = j w, where
    # |L| = K_i g / (2 zeta w), so the gain margin is 2 zeta w / (K_i g) at f = 20 Hz.
    w, zeta, g, ki = 2 * np.pi * 20, 0.05, 1e-6, 5e6
    plant = control.ss([[0.0, w], [-w, -2 * zeta * w]], [[0.0], [w * g]], [[1.0, 0.0]], [[0.0]])
    cl = closed_loop(plant, PID(0.0, ki))
    gm, pm, _, st_phase = cl.margins()
    assert gm == pytest.approx(2 * zeta * w / (ki * g), rel=1e-9)
    assert st_phase == pytest.approx(20.0 * 0.03 / 1.445, rel=1e-9)
    assert cl.stable and 0 < pm < 180


def test_paper_gains_read_as_squared_field():
    pid = PID.from_field_gains(5.4e13, 8e15)
    h = 0.05e-3
    assert pid.kp == pytest.approx(5.4e13 * h * h, rel=4 * EPS)  # 1.35e5 V^2 per unit Cl
    assert pid.ki == pytest.approx(2.0e7, rel=4 * EPS)
    np.testing.assert_allclose(pid.field_gains()[:2], [5.4e13, 8e15], rtol=4 * EPS)
    assert field_squared_to_voltage_squared(2.5e13) == pytest.approx(250.0**2, rel=4 * EPS)


def test_bad_input_is_refused_or_warned():
    plant = first_order()
    with pytest.raises(ValueError, match="kp"):
        PID(-1.0)
    with pytest.raises(ValueError, match="q_states"):
        LQG(plant, -1.0, 1e10)
    with pytest.raises(ValueError, match="q_integral"):
        LQG(plant, 1.0, -1e10)
    with pytest.raises(ValueError, match="noise_ratio"):
        LQG(plant, 1.0, 1e10, noise_ratio=0.0)
    with pytest.raises(ValueError, match="bias_voltage"):
        PID(1.0, bias_voltage=600.0)
    # An unstable mode the voltage cannot reach.
    unreachable = control.ss([[-1.0, 0.0], [0.0, 0.5]], [[1.0], [0.0]], [[1.0, 1.0]], [[0.0]])
    with pytest.raises(ValueError, match="unstable and uncontrollable"):
        LQG(unreachable, 1.0, 1e10)
    # A stable mode it cannot reach: a non-minimal realisation, warned.
    nonminimal = control.ss([[-1.0, 0.0], [0.0, -2.0]], [[1.0], [0.0]], [[1.0, 1.0]], [[0.0]])
    with pytest.warns(UserWarning, match="uncontrollable"):
        LQG(nonminimal, 1.0, 1e10)
    # Zero DC gain: integral action cannot track.
    washout = control.ss(control.tf([1.0, 0.0], [1.0, 1.0]))
    with pytest.raises(ValueError, match="zero at s = 0"):
        LQG(washout, 1.0, 1e10)
    with pytest.raises(ValueError, match="continuous"):
        LQG(control.c2d(plant, 0.1), 1.0, 1e10)
    with pytest.raises(TypeError, match="StateSpace"):
        LQG([[1.0]], 1.0, 1e10)
    swapped = control.ss([[-1.0]], [[1.0]], [[0.5], [1.0]], [[0.0], [0.0]], outputs=["tap", "cl"])
    with pytest.raises(ValueError, match="output 0 must be the lift"):
        closed_loop(swapped, PID(1.0, 1.0))


def test_a_rom_with_to_statespace_is_a_plant():
    class ROM:
        def to_statespace(self):
            return first_order(1.0, 2.0)

    a = closed_loop(ROM(), PID(1.5, 4.0)).frequency_response([0.01]).H1
    b = closed_loop(first_order(1.0, 2.0), PID(1.5, 4.0)).frequency_response([0.01]).H1
    assert a[0] == b[0]
    assert np.array_equal(LQG(ROM(), 1.0, 10.0).K, LQG(first_order(1.0, 2.0), 1.0, 10.0).K)


def test_references_beyond_the_actuator_are_refused():
    plant = first_order(1.0, 2e-6)  # steady Cl = 0.47 + 2e-6 V^2, up to 0.97 at 500 V
    lo, hi = reachable_lift(plant, cl0=0.47)
    assert (lo, hi) == (pytest.approx(0.47), pytest.approx(0.47 + 2e-6 * VM2))
    check_reference(0.5, plant, cl0=0.47)
    with pytest.raises(ValueError, match="cannot be held"):
        check_reference(0.40, plant, cl0=0.47)  # below the unactuated lift: V^2 < 0
    with pytest.raises(ValueError, match="cannot be held"):
        LQG(plant, 1.0, 1e10, cl0=0.47).to_core(1e-3, ([0.0, 1.0], [0.47, 1.2]))
    with pytest.raises(ValueError, match="cannot be held"):
        PID(1e4, 1e5).to_core(1e-3, 1.2, plant=plant, cl0=0.47)


def test_plots_draw_without_error():
    pytest.importorskip("matplotlib")
    plant = control.ss(control.tf([1.0], [1.0, 3.0, 3.0, 1.0]))
    sweep = gain_sweep(plant, lambda k: PID(0.0, k), [0.2, 0.4, 1.0], name="K_i")
    axes = sweep.plot(selected=0.4)
    assert axes.shape == (2, 2) and len(axes[0, 0].lines) == 3


def test_paper_weights_by_state_name():
    from dewing.control import PAPER_Q_INTEGRAL_SWEEP, paper_q_states

    names = ["da_s0", "da_s1", "a_s0", "a_s1", "a_f0", "a_f1"]
    np.testing.assert_array_equal(paper_q_states(names), [1, 1, 1, 1, 100, 120])
    plant = control.ss(-np.eye(6), np.ones((6, 1)), np.ones((1, 6)), [[0.0]], states=names)
    np.testing.assert_array_equal(paper_q_states(plant), [1, 1, 1, 1, 100, 120])
    np.testing.assert_allclose(PAPER_Q_INTEGRAL_SWEEP, [0.6e10, 0.8e10, 1.0e10, 1.2e10, 1.4e10, 1.6e10])
    with pytest.raises(ValueError, match="q_states explicitly"):
        paper_q_states(["x0"])
    with pytest.raises(ValueError, match="pressure mode 2"):
        paper_q_states(["a_f2"])
