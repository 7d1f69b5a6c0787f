"""The coupled model's entry points under the reliability discipline (issue 12): bad arguments
refused naming them, and a refused or failed step leaves the model exactly as it was."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dewing
from conftest import small_coupled_case

FAST = settings(max_examples=30, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])
BAD = st.sampled_from([math.nan, math.inf, -math.inf, "x", None, [1.0], -1.0, 0.0, 1e300, True])


@pytest.fixture(scope="module")
def tiny():
    """A 20-element membrane in a 640-cell O-grid: a coupled step takes tens of milliseconds."""
    m, flow = small_coupled_case(20, n_around=32, n_across=20, far_field_chords=8.0)
    cond = flow.conditions
    flow.solve_steady(tolerance=1e-5)
    model = dewing.CoupledModel(m, flow, tolerance=1e-4)
    model.step(0.01 * cond.convective_time, voltage=100.0)
    return m, flow, model


OPTIONS = {"method": st.sampled_from(["iqn", "IQN-ILS", "", 3, None]),
           "tolerance": BAD, "max_sub_iterations": st.sampled_from([0, -3, 2.5, "x", 10**9]),
           "max_backtracks": st.sampled_from([-1, 1.5, "x", 10**6]),
           "relaxation": st.sampled_from([0.0, -0.5, 1.5, math.nan, "x"]),
           "reuse_steps": st.sampled_from([-1, 0.5, 10**6, "x"])}


@FAST
@given(name=st.sampled_from(sorted(OPTIONS)), data=st.data())
def test_bad_coupling_options_are_refused_naming_them(tiny, name, data):
    m, flow, _ = tiny
    value = data.draw(OPTIONS[name])
    with pytest.raises(ValueError, match=name.split("_")[0]):
        dewing.CoupledModel(m, flow, **{name: value})


def _snapshot(model):
    return (model.time, np.array(model.stepper.state.u), np.array(model.flow.state),
            np.array(model.flow.mesh.nodes), model.stepper._core.target.voltage)


def _same(a, b):
    assert a[0] == b[0] and a[4] == b[4]
    for x, y in zip(a[1:4], b[1:4]):
        np.testing.assert_array_equal(x, y)


@FAST
@given(name=st.sampled_from(["dt", "voltage", "alpha_deg"]), value=BAD)
def test_a_refused_coupled_step_changes_nothing(tiny, name, value):
    _, flow, model = tiny
    if name in ("voltage", "alpha_deg") and (value is None or (
            isinstance(value, float) and math.isfinite(value))):
        value = math.nan  # None keeps the input; finite voltages and angles are valid inputs
    before = _snapshot(model)
    args = {"dt": 0.01 * flow.conditions.convective_time, name: value}
    # dt = 1e300 s is a number the solvers try and refuse (they do not converge)
    with pytest.raises((ValueError, dewing.ConvergenceError)):
        model.step(args.pop("dt"), **args)
    _same(_snapshot(model), before)


def test_a_coupled_step_that_does_not_converge_changes_nothing(tiny):
    """One sub-iteration allowed at a tight tolerance: ConvergenceError naming the time and the
    residual, and both solvers as before (the next valid step equals one from a snapshot)."""
    m, flow, model = tiny
    dt = 0.01 * flow.conditions.convective_time
    snap = model.save()
    before = _snapshot(model)
    strict = dewing.CoupledModel(m, flow, tolerance=1e-9, max_sub_iterations=1,
                                 state=model.stepper.state)
    model.restore(snap)
    with pytest.raises(dewing.ConvergenceError, match="did not converge"):
        strict.step(dt, voltage=300.0)
    model.restore(snap)
    _same(_snapshot(model), before)
    a = model.step(dt, voltage=200.0)
    after = _snapshot(model)
    model.restore(snap)
    b = model.step(dt, voltage=200.0)
    _same(_snapshot(model), after)
    assert a.history == b.history


@FAST
@given(mode=st.sampled_from(["inlet", "", None, 1, "Convected"]))
def test_a_bad_gust_mode_is_refused_before_the_run(tiny, mode):
    _, flow, model = tiny
    before = _snapshot(model)
    with pytest.raises(ValueError, match="gust_mode"):
        model.run(model.time + flow.conditions.convective_time, 0.01 * flow.conditions.convective_time,
                  gust=1.0, gust_mode=mode)
    _same(_snapshot(model), before)


@FAST
@given(entry=BAD)
def test_a_bad_gust_entry_is_refused_naming_it(tiny, entry):
    _, flow, model = tiny
    if entry is None:
        return  # None is the default (two chords)
    with pytest.raises(ValueError, match="entry_distance"):
        model.enable_convected_gust(entry)
