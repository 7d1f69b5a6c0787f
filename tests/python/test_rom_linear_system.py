"""dewing.rom.LinearSystem (C++ rom::LinearSystem) from Python: the exact ZOH against
python-control, the actuator limits, and a closed loop run by the C++ loop of the time layer
against the analytic discrete recursion."""

import control
import numpy as np
import pytest
from dewing import _core, rom


def oscillator(w=2.0, z=0.1):
    A = np.array([[-2 * z * w, -w * w], [1.0, 0.0]])
    return A, np.array([[1.0], [0.0]]), np.array([[0.0, 1.0]])


class Proportional(_core.time.Controller):
    """u = r - k y."""

    def __init__(self, k, r):
        super().__init__()
        self.k, self.r = k, r

    def n_measurements(self):
        return 1

    def n_commands(self):
        return 1

    def update(self, t, y):
        return np.array([self.r - self.k * y[0]])


def test_zoh_matches_control_c2d():
    A, B, C = oscillator()
    s = rom.LinearSystem(A, B, C, inputs=["V2"], outputs=["cl"])
    Ad, Bd = s.transition(0.05)
    sysd = control.c2d(control.ss(A, B, C, 0), 0.05, method="zoh")
    np.testing.assert_allclose(Ad, sysd.A, rtol=0, atol=1e-14)
    np.testing.assert_allclose(Bd, sysd.B, rtol=0, atol=1e-14)
    assert isinstance(s, _core.time.Stepper)
    assert [f.name for f in s.output_fields()] == ["cl", "state", "saturated"]


def test_closed_loop_run_with_saturation_matches_the_recursion():
    A, B, C = oscillator()
    dt, gain, r, umax = 0.02, 3.0, 6.0, 5.0
    s = rom.LinearSystem(A, B, C, inputs=["V2"], outputs=["cl"], input_limits={"V2": (0.0, umax)},
                         state=[0.0, 0.1])
    Ad, Bd = s.transition(dt)
    res = s.run(300 * dt, dt, controller=Proportional(gain, r), measured=["cl"], commanded=["V2"])
    x = np.array([0.0, 0.1])
    u_hist, sat = [], []
    for _ in range(300):
        request = r - gain * x[1]
        u = min(max(request, 0.0), umax)
        u_hist.append(u)
        sat.append(u != request)
        x = Ad @ x + Bd[:, 0] * u
    np.testing.assert_allclose(res.output("state")[-1], x, rtol=0, atol=1e-13)
    # The recorder's inputs are those in force over the step ending at each sample.
    np.testing.assert_allclose(res.input("V2")[1:], u_hist, rtol=0, atol=1e-13)
    assert 0 < sum(sat) < 300


def test_discrete_system_and_from_statespace():
    A, B, C = oscillator()
    sysd = control.c2d(control.ss(A, B, C, 0), 0.02)
    s = rom.LinearSystem.from_statespace(sysd, inputs=["V2"], outputs=["cl"])
    assert s.is_discrete and s.dt == 0.02
    res = s.run(0.2, 0.02, inputs={"V2": 1.0})
    _t, y = control.forced_response(sysd, np.arange(11) * 0.02, np.ones(11))[:2]
    np.testing.assert_allclose(res.output("cl"), y, rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match="cannot take a step"):
        s.step(0.03)


def test_bad_arguments_are_named():
    A, B, C = oscillator()
    with pytest.raises(ValueError, match="B must have 2 rows"):
        rom.LinearSystem(A, np.ones((3, 1)), C)
    with pytest.raises(ValueError, match="D must have shape"):
        rom.LinearSystem(A, B, C, np.ones((2, 1)))
    with pytest.raises(ValueError, match="A holds NaN"):
        rom.LinearSystem(np.full((2, 2), np.nan), B, C)
    with pytest.raises(ValueError, match="input_limits: unknown input"):
        rom.LinearSystem(A, B, C, inputs=["V2"], input_limits={"V": (0, 1)})
    with pytest.raises(ValueError, match="input_min <= input_max"):
        rom.LinearSystem(A, B, C, inputs=["V2"], input_limits={"V2": (1, 0)})
