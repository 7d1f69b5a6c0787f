"""The LQG's roll-off (docs/control.md "Roll-off: a frequency-weighted LQG"): a low-pass on the
measured Cl built into the design plant (``LQG(..., measurement_filter=low_pass(f_c))``).

Checked: the Butterworth filter against its definition; the filtered design tends to the
unfiltered one as the cutoff rises (first order in 1/f_c); the law's high-frequency slope is
that of the filter plus the estimator's one order; on the design ROM of the coupled model the
filtered LQG's gain above St 2 is far below the PID's while its rejection bandwidth stays near
the paper's St 0.04, with the margins it reports; bad filters are refused."""

import json
from pathlib import Path

import numpy as np
import pytest

control = pytest.importorskip("control")

from dewing.control import LQG, PID, closed_loop, low_pass, paper_q_states

TC = 0.03 / 1.445  # c / V_inf (s)


def mode_plant(d=0.0):
    """A lightly damped mode (20 Hz, zeta 0.05) in states (Cl, Cl' / w), DC gain 1e-6 per V^2
    (+ d, a direct feedthrough)."""
    w, zeta, g = 2 * np.pi * 20, 0.05, 1e-6
    return control.ss([[0.0, w], [-w, -2 * zeta * w]], [[0.0], [w * g]], [[1.0, 0.0]], [[d]])


def law_gain(design, f_hz):
    """|K_y(j 2 pi f)| of the continuous law from Cl to V^2."""
    K = design.system()
    return np.array([abs(K(2j * np.pi * f)[0, 0]) for f in np.atleast_1d(f_hz)])


@pytest.mark.parametrize("order", [1, 2, 3])
def test_low_pass_is_a_unit_dc_gain_butterworth(order):
    fc = 7.0
    F = low_pass(fc, order)
    assert F.isctime() and F.nstates == order and np.all(np.asarray(F.D) == 0)
    assert np.real(F.dcgain()) == pytest.approx(1.0, abs=1e-12)
    # |F(j w)|^2 = 1 / (1 + (w / wc)^(2 n)): -3.01 dB at the cutoff, -20 n dB a decade far above.
    for f in (0.1 * fc, fc, 3 * fc):
        assert abs(F(2j * np.pi * f)) == pytest.approx((1 + (f / fc) ** (2 * order)) ** -0.5, rel=1e-10)
    slope = np.log10(abs(F(2j * np.pi * 1e4 * fc)) / abs(F(2j * np.pi * 1e3 * fc)))
    assert slope == pytest.approx(-order, abs=1e-6)


def test_bad_filters_are_refused():
    p = mode_plant()
    s = control.tf("s")
    bad = {
        "DC gain": control.ss(2.0 / (s / 50 + 1)),
        "stable": control.ss(1.0 / (-s / 50 + 1)),
        "strictly proper": control.ss((s / 100 + 1) / (s / 50 + 1)),
        "continuous": control.c2d(control.ss(1.0 / (s / 50 + 1)), 1e-3),
        "SISO": control.append(low_pass(50.0), low_pass(60.0)),
    }
    for what, flt in bad.items():
        with pytest.raises(ValueError, match="measurement_filter"):
            LQG(p, [1.0, 1.0], 1e4, measurement_filter=flt)
    with pytest.raises(ValueError, match="measurement_filter"):
        LQG(p, [1.0, 1.0], 1e4, measurement_filter="low")
    with pytest.raises(ValueError, match="cutoff_hz"):
        low_pass(-1.0)
    with pytest.raises(ValueError, match="order"):
        low_pass(1.0, order=0)
    # A transfer function is accepted as well as a state space, with the same design.
    a = LQG(p, [1.0, 1.0], 1e4, measurement_filter=control.tf(low_pass(50.0)))
    b = LQG(p, [1.0, 1.0], 1e4, measurement_filter=low_pass(50.0))
    np.testing.assert_allclose(a.K, b.K, rtol=1e-9)


def test_without_a_filter_the_design_is_the_unfiltered_one_bitwise():
    p = mode_plant(-0.5e-6)
    a, b = LQG(p, [1.0, 1.0], 1e4, lqr="discrete"), LQG(p, [1.0, 1.0], 1e4, lqr="discrete",
                                                      measurement_filter=None)
    la, lb = a.law(1e-3), b.law(1e-3)
    for k in ("A", "B", "C", "D", "B_aw", "w_op"):
        assert np.array_equal(getattr(la, k), getattr(lb, k))


def test_the_filtered_design_tends_to_the_unfiltered_one_as_the_cutoff_rises():
    """F -> 1 as f_c -> infinity: the LQR gains on the plant's states tend to the unfiltered
    ones and the law's frequency response at 1 Hz (well inside the loop's band) too, at first
    order in 1 / f_c (the filter's phase lag 1.41 f / f_c)."""
    p = mode_plant()
    base = LQG(p, [1.0, 1.0], 1e4)
    k0 = base.system()(2j * np.pi * 1.0)[0, 0]
    errs = []
    cutoffs = np.array([1e3, 1e4, 1e5])
    for fc in cutoffs:
        d = LQG(p, [1.0, 1.0], 1e4, measurement_filter=low_pass(fc))
        errs.append(abs(d.system()(2j * np.pi * 1.0)[0, 0] / k0 - 1))
        if fc == 1e4:
            np.testing.assert_allclose(d.K[0, :2], base.K[0, :2], rtol=1e-9)
            assert d.K[0, -1] == pytest.approx(base.K[0, -1], rel=1e-9)  # sqrt(Q_i / R)
    order = -np.diff(np.log10(errs)) / np.diff(np.log10(cutoffs))
    np.testing.assert_allclose(order, 1.0, atol=0.05)
    assert errs[-1] < 2e-4


@pytest.mark.parametrize("order", [1, 2, 3])
def test_the_law_rolls_off_with_the_filter(order):
    """The LQG law K = -K_x (sI - A_c)^-1 L is strictly proper (slope -1 far above its
    dynamics); behind a filter of order n it falls as f^-(1 + n)."""
    p = mode_plant()
    base = LQG(p, [1.0, 1.0], 1e4)
    d = LQG(p, [1.0, 1.0], 1e4, measurement_filter=low_pass(50.0, order))
    f = np.array([1e4, 1e5])
    assert np.diff(np.log10(law_gain(base, f)))[0] == pytest.approx(-1.0, abs=0.01)
    assert np.diff(np.log10(law_gain(d, f)))[0] == pytest.approx(-1.0 - order, abs=0.01)
    for dt in (None, 1e-4):  # the designed loops are stable, continuous and sampled
        assert closed_loop(p, d, dt=dt).stable


def design_rom():
    data = json.loads((Path(__file__).parent / "data" / "design_rom_v5.json").read_text())
    return control.ss(*(np.array(data[k]) for k in "ABCD"), states=data["states"])


def test_rolloff_on_the_design_rom():
    """The designs of docs/control.md on the coupled model's ROM (n = k = 3, added mass), at
    dt* = 0.01, limit 450 V: PID K_p 1.35e4, K_i 5e6; LQG Q the paper's (1, 1e2, 1.2e2, 1.2e2),
    Q_i 2e7, noise ratio 10, discrete LQR, with and without a second-order Butterworth at
    St 0.25 on the measured Cl. The unfiltered LQG's gain at St 11 is ten times the PID's (it
    drove the coupled model's membrane modes until the structure failed); the filtered one's
    is below a tenth of the PID's from St 2 on, and it keeps the rejection bandwidth near the
    paper's St 0.04 with its margins."""
    rom = design_rom()
    dt = 0.01 * TC
    q = paper_q_states(rom, pressure=(1e2, 1.2e2, 1.2e2))

    def lqg(flt):
        return LQG(rom, q, 2e7, lqr="discrete", noise_ratio=10.0, v_max=450.0, measurement_filter=flt)

    pid = closed_loop(rom, PID(1.35e4, 5e6, v_max=450.0), dt=dt)
    raw = closed_loop(rom, lqg(None), dt=dt)
    filt = closed_loop(rom, lqg(low_pass(0.25 / TC, 2)), dt=dt)
    assert pid.stable and raw.stable and filt.stable
    high = np.logspace(np.log10(2.0), np.log10(0.99 * 0.5 / 0.01), 200)  # St 2 to Nyquist
    k_pid, k_raw, k_filt = (c.controller_gain(high) for c in (pid, raw, filt))
    assert np.all(k_pid > 1.3e4 * 0.99)  # K_p 1.35e4 and the integral's share
    assert raw.controller_gain([11.0])[0] > 10 * pid.controller_gain([11.0])[0]
    assert np.max(k_filt / k_pid) < 0.05  # measured 0.020 at St 2, falling with St
    assert np.max(k_filt[high >= 5]) < 0.003 * np.min(k_pid)  # measured 30 V^2 at St 5
    # Above its cutoff (St 0.25) and the ROM's modes (to St 1.6) the filtered law falls at
    # least as the filter does, f^-2 (the estimator adds up to one order: measured -2.5 from
    # St 5 to 11); the unfiltered one is flat there (its gain tends to a constant).
    slope = np.diff(np.log(filt.controller_gain([5.0, 11.0]))) / np.log(11.0 / 5.0)
    assert slope[0] < -2.0
    assert abs(np.diff(np.log(raw.controller_gain([5.0, 11.0])))[0]) < np.log(2.0)
    # The loop's band is kept. Q_i was chosen for the paper's rejection bandwidth St 0.04; one
    # step of the Q_i sweep (0.2e10 of 1e10, scaled) moves it by 6-8 %, so both designs must
    # lie within 10 % of St 0.04 (measured 0.0369, 0.0391). And the filter may move the
    # bandwidth by no more than its own phase lag there in radians, sqrt(2) f / f_c for a
    # second-order Butterworth (0.21 at f = 0.037, f_c = 0.25): the redesigned loop's phase
    # at its crossing changes by that order, and the crossing's St by at most that fraction
    # (measured 6 %; a filter the design did not account for, or a broken cascade, moves it
    # by more or loses it).
    bw_raw, bw_filt = raw.rejection_bandwidth(), filt.rejection_bandwidth()
    assert abs(bw_raw / 0.04 - 1) < 0.1 and abs(bw_filt / 0.04 - 1) < 0.1
    assert abs(bw_filt / bw_raw - 1) < np.sqrt(2) * bw_raw / 0.25
    gm, pm, st_gain, st_phase = filt.margins()
    assert gm > 3.0 and pm > 60.0 and 0.03 < st_gain < 0.04 and 0.1 < st_phase < 0.2
    # The unfiltered loop's gain exceeds 1 again near the aeroelastic mode (St 0.36); the
    # filtered one's stays below 0.6 there.
    assert raw.loop_gain([0.36])[0] > 1.0 and filt.loop_gain([0.36])[0] < 0.6


def test_discrete_margins_tend_to_the_continuous_closed_form():
    """The margins of a sampled loop (its frequency response, python-control's frd) against
    the continuous closed form of integral control on a lightly damped mode: gain margin
    2 zeta w / (K_i g) at the mode's frequency, within the sample's phase lag."""
    w, zeta, g, ki = 2 * np.pi * 20, 0.05, 1e-6, 5e6
    p = mode_plant()
    gm, _, _, st_phase = closed_loop(p, PID(0.0, ki), dt=1e-5).margins()
    assert gm == pytest.approx(2 * zeta * w / (ki * g), rel=2e-3)
    assert st_phase == pytest.approx(20.0 * 0.03 / 1.445, rel=2e-3)


def test_feedforward_and_pressure_taps_with_a_filter():
    """The filter acts on every measurement (block diagonal); the gust feed-forward's
    estimator column lands on the estimator's states."""
    from dewing.control.disturbance import with_feedforward

    p = mode_plant()
    tapped = control.ss(p.A, p.B, np.vstack([p.C, [[0.3, -0.2]]]), np.zeros((2, 1)))
    d = LQG(tapped, [1.0, 1.0], 1e4, measurements=(0, 1), measurement_filter=low_pass(200.0))
    assert d.kalman_gain().shape == (2 + 2 * 2, 2)
    cl = closed_loop(tapped, d, dt=1e-3)
    assert cl.stable and abs(cl.frequency_response([1e-6]).H1[0] - 1) < 1e-4
    law = d.law(1e-3)
    ff = with_feedforward(d, 1e-3, 10.0)
    n_est = d.discrete_model(1e-3)[0].shape[0]
    assert law.n_states == n_est + 1 + 2 * 2  # estimator, integral, the two filters
    assert np.all(ff.B[n_est:, -1] == 0) and np.any(ff.B[:n_est, -1] != 0)


def test_continuous_gains_land_on_the_right_states_of_a_filtered_law_with_feedthrough():
    """lqr="continuous": the gains on [x; x_f; z] applied at every sample; the sampled model of
    a plant with D has the last input's state between x and x_f, which gets no gain."""
    p = mode_plant(-0.5e-6)
    d = LQG(p, [1.0, 1.0], 1e4, measurement_filter=low_pass(50.0))
    law = d.law(1e-3)
    vm2 = d.v_max**2
    C = law.C[0]
    # Law states [x_hat (2), u_(k-1), x_f_hat (2), z, x_f (2)].
    np.testing.assert_array_equal(C[:2], -vm2 * d.K[0, :2])
    assert C[2] == 0.0
    np.testing.assert_array_equal(C[3:5], -vm2 * d.K[0, 2:4])
    assert C[5] == -vm2 * d.K[0, 4] and np.all(C[6:] == 0.0)
    assert closed_loop(p, d, dt=1e-3).stable


def test_pid_rolloff_filters_the_proportional_and_derivative_path_only():
    """PID(..., rolloff=F): V^2 = K_i / s e + F(s) (K_p + K_d s / (T_f s + 1)) e, the
    integral unfiltered (the steady state and anti-windup unchanged); None is the paper's law
    bitwise; the law's gain at high frequency tends to the integral's K_i / w instead of K_p."""
    kp, ki, kd, tf = 1.35e4, 5e6, 20.0, 1e-4
    f = low_pass(12.0, 2)
    rolled = PID(kp, ki, kd, derivative_filter=tf, rolloff=f)
    s = 1j * 2 * np.pi * np.array([0.3, 3.0, 30.0, 300.0])
    expected = ki / s + np.array([f(x) for x in s]) * (kp + kd * s / (tf * s + 1))
    got = np.array([rolled.system()(x)[0, 1] for x in s])  # from Cl_ref: +e
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    a, b = PID(kp, ki).law(1e-3), PID(kp, ki, rolloff=None).law(1e-3)
    for m in ("A", "B", "C", "D", "B_aw"):
        np.testing.assert_array_equal(getattr(a, m), getattr(b, m))
    # The integral is still state 0 of the discrete law, with the same anti-windup gain.
    la = PID(kp, ki, rolloff=f).law(1e-3)
    assert la.C[0, 0] == a.C[0, 0] and la.B_aw[0, 0] == a.B_aw[0, 0] and np.all(la.A[1:, 0] == 0)
    w = 2 * np.pi * 3e3  # far above the cutoff: the integral's K_i / w
    assert abs(PID(kp, ki, rolloff=f).system()(1j * w)[0, 1]) == pytest.approx(ki / w, rel=1e-3)
    with pytest.raises(ValueError, match="rolloff"):
        PID(kp, ki, rolloff=control.tf([2.0], [1.0, 1.0]))
