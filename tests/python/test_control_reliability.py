"""The controller entry points refuse bad input naming the argument, and a refused call changes
nothing (issue 12 asked of issue 10): property tests over random designs and plants."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

control = pytest.importorskip("control")

from dewing.control import LQG, PID, check_reference, reachable_lift  # noqa: E402
from dewing.control.scenarios import Scenario, law_about, open_loop_v2  # noqa: E402

FAST = settings(max_examples=30, deadline=None)
VM2 = 500.0**2
GAIN = st.floats(1e-3, 1e9)
BAD = st.one_of(st.floats(-1e9, -1e-12), st.just(float("nan")), st.just(float("inf")),
                st.just(float("-inf")))


def plant2(g=2e-6):
    """A stable second-order plant, Cl' deviations per V^2 with DC gain g."""
    return control.ss(control.tf([g * 4.0], [1.0, 1.2, 4.0]))


@FAST
@given(name=st.sampled_from(["kp", "ki", "kd"]), bad=BAD, good=GAIN)
def test_pid_refuses_negative_or_non_finite_gains_naming_them(name, bad, good):
    gains = {"kp": good, "ki": good, "kd": 0.0, name: bad}
    with pytest.raises(ValueError, match=f"^{name} "):
        PID(gains["kp"], gains["ki"], gains["kd"])


@FAST
@given(which=st.sampled_from(["q_states", "q_integral", "r", "noise_ratio"]), bad=BAD,
       index=st.integers(0, 1))
def test_lqg_refuses_bad_weights_naming_them(which, bad, index):
    q = np.array([1.0, 1.0])
    kw = {"q_integral": 1e10, "r": 1.0, "noise_ratio": 1e5}
    if which == "q_states":
        q[index] = bad
    else:
        kw[which] = bad
    with pytest.raises(ValueError, match=f"^{which} "):
        LQG(plant2(), q, kw.pop("q_integral"), **kw)


@FAST
@given(growth=st.floats(1e-3, 10.0), stable=st.floats(-10.0, -0.1),
       kind=st.sampled_from(["uncontrollable", "unobservable"]))
def test_lqg_refuses_an_unstable_mode_it_cannot_reach_or_see(growth, stable, kind):
    A = np.diag([stable, growth])
    if kind == "uncontrollable":
        B, C = np.array([[1.0], [0.0]]), np.array([[1.0, 1.0]])
    else:
        B, C = np.array([[1.0], [1.0]]), np.array([[1.0, 0.0]])
    with pytest.raises(ValueError, match=f"plant: .*unstable and {kind}"):
        LQG(control.ss(A, B, C, [[0.0]]), 1.0, 1e10)


@FAST
@given(stable=st.floats(-10.0, -0.1), other=st.floats(-10.0, -0.1))
def test_lqg_warns_on_a_non_minimal_realisation(stable, other):
    A = np.diag([stable, stable - 1.0 + 0.5 * other / 10.0])
    with pytest.warns(UserWarning, match="uncontrollable"):
        LQG(control.ss(A, [[1.0], [0.0]], [[1.0, 1.0]], [[0.0]]), 1.0, 1e10)


@FAST
@given(cl0=st.floats(0.1, 1.0), beyond=st.floats(1e-6, 1.0), below=st.booleans())
def test_unreachable_references_are_refused_and_the_design_is_unchanged(cl0, beyond, below):
    plant = plant2()
    lo, hi = reachable_lift(plant, cl0=cl0)
    ref = lo - beyond if below else hi + beyond
    lqg = LQG(plant, 1.0, 1e10, cl0=cl0)
    before = (lqg.K.copy(), lqg.y0.copy(), lqg.law(1e-3))
    with pytest.raises(ValueError, match="reference"):
        lqg.to_core(1e-3, ([0.0, 1.0], [cl0, ref]))
    with pytest.raises(ValueError, match="reference"):
        PID(1e4, 1e5).to_core(1e-3, ref, plant=plant, cl0=cl0)
    with pytest.raises(ValueError, match="reference"):
        check_reference(ref, plant, cl0=cl0)
    assert np.array_equal(lqg.K, before[0]) and np.array_equal(lqg.y0, before[1])
    after = lqg.law(1e-3)
    for f in ("A", "B", "C", "D", "B_aw", "w_op"):
        assert np.array_equal(getattr(after, f), getattr(before[2], f))
    # Inside the range the same design accepts it.
    lqg.to_core(1e-3, 0.5 * (lo + hi))


@FAST
@given(dt=st.floats(1e-4, 1e-2), off=st.floats(1.01, 5.0), y=st.floats(-1.0, 1.0))
def test_a_refused_controller_update_changes_nothing(dt, off, y):
    core = PID(1e4, 1e6, bias_voltage=100.0).law(dt).to_core(0.5)
    core.update(0.0, np.array([y]))
    core.update(dt, np.array([y]))
    state = (np.array(core.state), core.updates, core.saturated_updates,
             np.array(core.unsaturated_command))
    with pytest.raises(ValueError, match="sample time"):
        core.update(dt * (1 + off), np.array([y]))
    assert np.array_equal(core.state, state[0]) and core.updates == state[1]
    assert core.saturated_updates == state[2]
    assert np.array_equal(core.unsaturated_command, state[3])
    # and it goes on as if the refused call had not happened
    fresh = PID(1e4, 1e6, bias_voltage=100.0).law(dt).to_core(0.5)
    for k in range(3):
        a = fresh.update(k * dt, np.array([y]))
    b = core.update(2 * dt, np.array([y]))
    assert np.array_equal(a, b)


@FAST
@given(n=st.integers(0, 3))
def test_a_law_refuses_the_wrong_number_of_references(n):
    law = PID(1.0, 1.0).law(1e-3)
    refs = [0.5] * n
    if n == 1:
        law.to_core(refs)
        return
    with pytest.raises(ValueError, match="reference"):
        law.to_core(refs)


@FAST
@given(kind=st.sampled_from(["step", "sine", "gust"]), duration=BAD, strouhal=BAD)
def test_scenarios_refuse_bad_parameters_naming_them(kind, duration, strouhal):
    with pytest.raises(ValueError, match="^duration "):
        Scenario("s", kind, duration, strouhal=0.02)
    if kind != "step":
        with pytest.raises(ValueError, match="^strouhal "):
            Scenario("s", kind, 10.0, strouhal=strouhal)
    with pytest.raises(ValueError, match="^kind "):
        Scenario("s", "ramp", 10.0)


@FAST
@given(offset=st.floats(-2.0, 2.0), kp=GAIN, ki=GAIN, y=st.floats(-1, 1), r=st.floats(-1, 1))
def test_law_about_moves_the_operating_point_and_not_the_pid_error(offset, kp, ki, y, r):
    law = PID(kp, ki).law(1e-3)
    moved = law_about(law, offset)
    a = law.to_core(r).update(0.0, np.array([y]))
    b = moved.to_core(r + offset).update(0.0, np.array([y + offset]))
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * kp * (abs(y) + abs(r) + abs(offset)))
    assert np.array_equal(law.w_op, PID(kp, ki).law(1e-3).w_op)  # the original is untouched


def test_open_loop_step_refuses_what_the_actuator_cannot_give():
    plant = plant2(2e-6)  # 0.5 at V_max^2
    assert open_loop_v2(plant, 0.1) == pytest.approx(0.1 / 2e-6, rel=1e-12)
    with pytest.raises(ValueError, match="lift_change"):
        open_loop_v2(plant, 0.6)
    with pytest.raises(ValueError, match="lift_change"):
        open_loop_v2(plant, -0.01)
    with pytest.raises(ValueError, match="DC gain"):
        open_loop_v2(plant2(-2e-6), 0.1)


@pytest.mark.parametrize("error", [ArithmeticError("H cannot be ordered"),
                                   np.linalg.LinAlgError("singular matrix")])
def test_a_riccati_failure_is_a_value_error_naming_the_plant(monkeypatch, error):
    # The solver's failure (slycot's SlycotArithmeticError is an ArithmeticError; scipy raises
    # LinAlgError) stood in for by a patched control.lqr.
    def failing(*args, **kwargs):
        raise error

    monkeypatch.setattr(control, "lqr", failing)
    with pytest.raises(ValueError, match="^plant: the LQR has no stabilising Riccati"):
        LQG(plant2(), 1.0, 1e10)


def test_the_integral_gain_is_the_closed_form_on_an_identified_like_plant():
    # States scaled 1e-6 to 1e3 apart (as an aeroelastic ROM's modal amplitudes and pressure
    # modes are): with Q = 0 on the states the integral gain is sqrt(Q_i / R) for any stable
    # plant (the LQR of z' = -Cl with the plant's dynamics unweighted). slycot's solver gave
    # -43.7 for 100 on the coupled model's ROM; scipy's (RICCATI_METHOD) gives the closed form.
    T = np.diag([1e-6, 1e-3, 1.0, 1e3])
    A = np.array([[-0.5, 20.0, 0, 0], [-20.0, -0.5, 0, 0], [0, 0, -3.0, 0], [0, 0, 0, -40.0]])
    B = np.array([[0.0], [1.0], [1.0], [1.0]]) * 1e-6
    C = np.array([[1.0, 0.0, 1.0, 1.0]])
    p = control.ss(np.linalg.solve(T, A @ T), np.linalg.solve(T, B), C @ T, [[0.0]])
    for qi in (1e2, 1e4, 1e6):
        assert abs(LQG(p, 0.0, qi).Ki) == pytest.approx(np.sqrt(qi), rel=1e-8)


@FAST
@given(offset=st.floats(-2.0, 2.0), probe=st.floats(-1.0, 1.0), y=st.floats(-1, 1))
def test_feedforward_law_about_an_offset_does_not_shift_the_gust_probe(offset, probe, y):
    from dewing.control.disturbance import with_feedforward

    law = with_feedforward(PID(1e4, 1e5), 1e-3, 2e4)
    moved = law_about(law, offset, n_lift_references=1)
    a = law.to_core([0.5, probe]).update(0.0, np.array([y]))
    b = moved.to_core([0.5 + offset, probe]).update(0.0, np.array([y + offset]))
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-6)
    assert moved.w_op[-1] == law.w_op[-1] == 0.0
