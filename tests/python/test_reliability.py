"""Reliability (issue 12): a failed call changes nothing, every input is checked at the door.

Each test compares the object after a failed call with a fresh one given the same valid
history, bitwise: a rollback restores stored arrays, it does not recompute them.
"""

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

import dewing
from dewing import fv

CONDITIONS = dict(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
BOUNDARIES = {"wall": "wall", "far_field": "far_field"}
FAST = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def small_solver():
    """The issue's small cylinder solver (64 cells): a step takes milliseconds."""
    mesh = fv.cylinder_mesh(n_around=16, n_radial=4)
    return fv.FlowSolver(mesh, dewing.FlowConditions(**CONDITIONS), BOUNDARIES)


def fresh_after(n_steps, dt=0.1):
    s = small_solver()
    for _ in range(n_steps):
        s.step(dt)
    return s


def assert_same_flow(a, b):
    """Bitwise the same solver state, and the same next step."""
    assert a.time == b.time
    assert a.alpha_deg == b.alpha_deg
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.mesh.nodes, b.mesh.nodes)
    ra, rb = a.step(0.1), b.step(0.1)
    assert (ra.cl, ra.cd, ra.cm, ra.iterations) == (rb.cl, rb.cd, rb.cm, rb.iterations)
    np.testing.assert_array_equal(a.state, b.state)


# -- 1. failed calls change nothing ------------------------------------------------------------
def test_step_with_a_bad_option_raises_before_setting_the_flow_angle():
    s = fresh_after(1)
    with pytest.raises(ValueError, match="update_norm"):
        s.step(0.1, alpha_deg=30, update_norm="l2")
    assert s.alpha_deg == 0.0
    assert_same_flow(s, fresh_after(1))


def test_step_to_inverted_nodes_leaves_the_mesh_and_the_next_step_as_a_fresh_solver():
    s = fresh_after(1)
    with pytest.raises(ValueError, match="inverted"):
        s.step(0.1, alpha_deg=30, nodes=s.mesh.nodes * [-1, 1])
    np.testing.assert_array_equal(np.array(s._model.mesh.nodes), fresh_after(0).mesh.nodes)
    assert_same_flow(s, fresh_after(1))


def test_step_to_a_reflex_quadrilateral_is_refused():
    s = fresh_after(1)
    x = s.mesh.nodes
    cell = s.mesh.cells[0]
    # Pull one corner across the diagonal of its neighbours: the cell stays positive but
    # non-convex, which the skewness test alone misses.
    mid = 0.5 * (x[cell[0]] + x[cell[2]])
    x[cell[1]] = mid + 0.1 * (x[cell[3]] - mid)
    with pytest.raises(ValueError, match="non-convex"):
        s.step(0.1, nodes=x)
    assert_same_flow(s, fresh_after(1))


def test_a_steady_solve_that_fails_goes_back_to_where_it_started():
    s = fresh_after(1)
    with pytest.raises(dewing.ConvergenceError, match="did not converge"):
        s.solve_steady(max_iterations=1)
    assert_same_flow(s, fresh_after(1))


def test_run_whose_nodes_fail_stops_at_the_last_good_step():
    s = small_solver()
    x0 = s.mesh.nodes

    def nodes(t):
        return x0 if t < 0.15 else x0 * [-1, 1]

    with pytest.raises(ValueError, match="inverted"):
        s.run(0.3, 0.1, nodes=nodes)
    assert math.isclose(s.time, 0.1)
    assert_same_flow(s, fresh_after(1))


@pytest.mark.parametrize("damage", ["truncated", "garbage", "foreign", "missing"])
def test_load_checkpoint_of_a_bad_file_leaves_the_solver_unchanged(tmp_path, damage):
    good = tmp_path / "good.ckpt"
    fresh_after(2).save_checkpoint(good)
    path = tmp_path / "bad.ckpt"
    if damage == "truncated":
        data = good.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"DEWCKPT1" + bytes(range(256)) * 4)
    elif damage == "foreign":
        model = dewing.StructuralModel(dewing.Membrane(n_chord=8))
        model.time_stepper().run(2e-4, 1e-4, checkpoint=path)
    s = fresh_after(1)
    with pytest.raises(ValueError, match="bad.ckpt"):
        s.load_checkpoint(path)
    assert_same_flow(s, fresh_after(1))
    # And the good file still loads into it: the same steps as a run that checkpointed there
    # (a checkpoint drops the kept preconditioner, docs/architecture.md).
    s.load_checkpoint(good)
    ref = fresh_after(2)
    ref.save_checkpoint(tmp_path / "ref.ckpt")
    assert_same_flow(s, ref)


TAMPER = {
    "nan angle": ("alpha_deg", lambda a: a * np.nan),
    "nan boundary": ("boundary/far_field", lambda a: np.where(np.arange(a.shape[0])[:, None] == 3,
                                                             np.nan, a)),
    "negative time": ("time", lambda a: a * 0 - 1e3),
    "inverted nodes": ("nodes", lambda a: a * [-1.0, 1.0]),
    "missing boundary": ("boundary/wall", None),
    "boundary rows": ("boundary/wall", lambda a: a[:-1]),
}


@pytest.mark.parametrize("damage", sorted(TAMPER))
def test_load_checkpoint_with_damaged_contents_leaves_the_solver_unchanged(tmp_path, damage):
    from dewing import time as dtime

    good = tmp_path / "good.ckpt"
    fresh_after(2).save_checkpoint(good)
    c = dtime.read_checkpoint(good)
    name, change = TAMPER[damage]
    arrays = dict(c.arrays)
    if change is None:
        del arrays[name]
    else:
        arrays[name] = np.asarray(change(np.array(arrays[name])), dtype=float)
    c.arrays = arrays
    dtime.write_checkpoint(tmp_path / "bad.ckpt", c)
    s = fresh_after(1)
    with pytest.raises(ValueError, match="bad.ckpt"):
        s.load_checkpoint(tmp_path / "bad.ckpt")
    assert_same_flow(s, fresh_after(1))


def test_a_stepper_checkpoint_at_a_negative_time_is_refused(tmp_path):
    from dewing import time as dtime

    model = dewing.StructuralModel(dewing.Membrane(n_chord=8))
    path = tmp_path / "ts.ckpt"
    model.time_stepper().run(2e-4, 1e-4, checkpoint=path)
    c = dtime.read_checkpoint(path)
    arrays = dict(c.arrays)
    arrays["time"] = np.array([[-1e3]])
    c.arrays = arrays
    dtime.write_checkpoint(path, c)
    ts = model.time_stepper()
    with pytest.raises(ValueError, match="time"):
        ts.run(1e-3, 1e-4, checkpoint=path)  # would plan 1e7 steps
    assert ts.time == 0.0


def test_a_checkpoint_of_the_same_mesh_with_renumbered_cells_is_refused(tmp_path):
    """Same sizes, other numbering: the states would land in the wrong cells."""
    x = np.array([[0, 0], [1, 0], [2, 0], [0, 1], [1, 1], [2, 1]], dtype=float)
    cells = [[0, 1, 4, 3], [1, 2, 5, 4]]
    edges = {"bottom": [(0, 1), (1, 2)], "top": [(5, 4), (4, 3)], "left": [(3, 0)],
             "right": [(2, 5)]}
    cond = dewing.FlowConditions(reynolds=10, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
    kinds = {"bottom": "wall", "top": "far_field", "left": "far_field", "right": "far_field"}
    a = fv.FlowSolver(fv.Mesh(x, cells, edges), cond, kinds)
    b = fv.FlowSolver(fv.Mesh(x, cells[::-1], edges), cond, kinds)
    a.step(0.1)
    a.save_checkpoint(tmp_path / "a.ckpt")
    state, t = b.state, b.time
    with pytest.raises(ValueError, match="a.ckpt"):
        b.load_checkpoint(tmp_path / "a.ckpt")
    np.testing.assert_array_equal(b.state, state)
    assert b.time == t


def test_load_checkpoint_of_another_mesh_is_refused(tmp_path):
    other = fv.FlowSolver(fv.cylinder_mesh(n_around=16, n_radial=4, far_field_diameters=20),
                          dewing.FlowConditions(**CONDITIONS), BOUNDARIES)
    other.step(0.1)
    other.save_checkpoint(tmp_path / "other.ckpt")
    s = fresh_after(1)
    with pytest.raises(ValueError):
        s.load_checkpoint(tmp_path / "other.ckpt")
    assert_same_flow(s, fresh_after(1))


# -- 2. inputs checked at the door --------------------------------------------------------------
SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], dtype=float)
FAN = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]
OUTER = {"outer": [(0, 1), (1, 2), (2, 3), (3, 0)]}


@pytest.mark.parametrize("nodes, cells, boundaries, kw, word", [
    (SQUARE, [[0, 1.7, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]], OUTER, {}, r"cells\[0\].*integer"),
    (SQUARE, [[0, 1, float("nan")]] + FAN[1:], OUTER, {}, r"cells\[0\].*integer"),
    (SQUARE, FAN + [[0, 1, 4]], OUTER, {}, r"cells\[4\] duplicates cells\[0\]"),
    (SQUARE, FAN, OUTER, {"max_skewness": float("nan")}, "max_skewness"),
    (SQUARE, FAN, OUTER, {"max_skewness": 2.0}, "max_skewness"),
    (SQUARE, FAN, {"outer": [(0, 1.5), (1, 2), (2, 3), (3, 0)]}, {}, "outer"),
    (SQUARE, "cells", OUTER, {}, "cells"),
    ("nodes", FAN, OUTER, {}, "nodes"),
    (SQUARE, [[0, 1, 2, 3, 4]], OUTER, {}, r"cells\[0\].*3 or 4"),
    (SQUARE, [[0, 1, 9]] + FAN[1:], OUTER, {}, r"cells\[0\].*node 9"),
    (SQUARE, [[0, 1, 1]] + FAN[1:], OUTER, {}, "repeats"),
    # Non-convex: 0-1-2-4 turns right at the centre node 4 (a dart of positive area).
    (SQUARE, [[0, 1, 2, 4], [2, 3, 4], [3, 0, 4]], OUTER, {}, "non-convex"),
    # Two triangles over each other, each with its own boundary.
    (np.array([[0, 0], [1, 0], [0, 1], [0.2, 0.2], [1.2, 0.2], [0.2, 1.2]]),
     [[0, 1, 2], [3, 4, 5]], {"b": [(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3)]}, {},
     "overlap"),
    # A triangle lying inside a cell of another: no boundary crossing, covered twice.
    (np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.4, 0.4], [0.6, 0.4], [0.5, 0.6]]),
     [[0, 1, 2, 3], [4, 5, 6]], {"b": [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 4)]},
     {}, "covered 2 times"),
    # A cell folded over its neighbour: the shared edge runs the same way in both.
    (SQUARE, [[0, 1, 4], [0, 1, 2]], {"b": [(0, 1)]}, {}, "over each other"),
])
def test_mesh_refuses_bad_input_naming_it(nodes, cells, boundaries, kw, word):
    with pytest.raises(ValueError, match=word):
        fv.Mesh(nodes, cells, boundaries, **kw)


def test_mesh_accepts_the_good_fan():
    m = fv.Mesh(SQUARE, FAN, OUTER)
    assert m.volumes.sum() == pytest.approx(1.0, rel=1e-15)


@pytest.mark.parametrize("point, word", [((math.nan, 0.0), "NaN"), ((1, 2, 3), r"\(2,\)"),
                                         ("ab", "reference_point")])
def test_reference_point_is_checked_before_anything_is_built(point, word):
    with pytest.raises(ValueError, match=word):
        fv.FlowSolver(fv.cylinder_mesh(n_around=16, n_radial=4),
                      dewing.FlowConditions(**CONDITIONS), BOUNDARIES, reference_point=point)


@pytest.mark.parametrize("name", ["reynolds", "velocity", "chord", "density", "temperature"])
@pytest.mark.parametrize("value", [1e300, 1e-300, math.inf, math.nan, -1.0, 0.0, "x"])
def test_flow_conditions_refuse_extreme_scalars(name, value):
    args = dict(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0)
    args[name] = value
    with pytest.raises(ValueError, match=name):
        dewing.FlowConditions(**args)


def test_flow_conditions_refuse_a_supersonic_or_vanishing_mach_number():
    with pytest.raises(ValueError, match="Mach"):
        dewing.FlowConditions(reynolds=40, velocity=400.0, chord=1.0, alpha_deg=0.0)
    with pytest.raises(ValueError, match="mach"):
        dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=1e-9)


@pytest.mark.parametrize("kw, word", [
    (dict(n_around=16.7), "n_around"), (dict(n_around="16"), "n_around"),
    (dict(n_radial=math.nan), "n_radial"), (dict(first_cell_height=0.0), "first_cell_height"),
    (dict(first_cell_height=-1e-3), "first_cell_height"), (dict(n_around=2**40), "n_around"),
    (dict(far_field_diameters=0.5), "far_field_diameters"),
])
def test_cylinder_mesh_refuses_what_it_used_to_replace(kw, word):
    with pytest.raises(ValueError, match=word):
        fv.cylinder_mesh(**{"n_around": 16, "n_radial": 4, **kw})


def test_cylinder_mesh_takes_integral_floats():
    assert fv.cylinder_mesh(n_around=16.0, n_radial=4).n_cells == 64


@pytest.mark.parametrize("kw, word", [
    (dict(max_iterations=2**40), "max_iterations"), (dict(max_iterations="a"), "max_iterations"),
    (dict(max_iterations=math.nan), "max_iterations"), (dict(nodes="abc"), "nodes"),
    (dict(nodes=np.zeros((3, 2))), "nodes"), (dict(linear_solver=["gmres"]), "linear_solver"),
    (dict(preconditioner_steps=2**40), "preconditioner_steps"), (dict(alpha_deg="x"), "alpha_deg"),
    (dict(multigrid_levels=0), "multigrid_levels"), (dict(tolerance=-1), "tolerance"),
])
def test_step_arguments_give_value_errors_naming_them(kw, word):
    s = fresh_after(1)
    with pytest.raises(ValueError, match=word):
        s.step(0.1, **kw)
    assert_same_flow(s, fresh_after(1))


def test_array_setters_name_their_argument():
    s = small_solver()
    with pytest.raises(ValueError, match="state"):
        s.state = "abc"
    with pytest.raises(ValueError, match="source"):
        s.set_source([["x"]])
    with pytest.raises(ValueError, match="wall velocity"):
        s.set_wall_velocity("wall", ["a", "b"])
    with pytest.raises(ValueError, match="state of 'far_field'"):
        s.set_boundary_state("far_field", [1.0, math.nan, 0.0, 0.0])
    assert_same_flow(s, fresh_after(0))


GMSH_GOOD_HEAD = """$MeshFormat
2.2 0 8
$EndMeshFormat
"""
GMSH_BODY = """$Nodes
5
1 0 0 0
2 1 0 0
3 1 1 0
4 0 1 0
5 0.5 0.5 0
$EndNodes
$Elements
8
1 1 2 1 1 1 2
2 1 2 1 1 2 3
3 1 2 1 1 3 4
4 1 2 1 1 4 1
5 2 2 2 2 1 2 5
6 2 2 2 2 2 3 5
7 2 2 2 2 3 4 5
8 2 2 2 2 4 1 5
$EndElements
"""
GMSH_NAMES = """$PhysicalNames
2
1 1 "outer"
2 2 "fluid"
$EndPhysicalNames
"""


def test_read_mesh_of_a_good_file(tmp_path):
    p = tmp_path / "good.msh"
    p.write_text(GMSH_GOOD_HEAD + GMSH_NAMES + GMSH_BODY)
    m = fv.read_mesh(p)
    assert m.groups == ["outer"] and m.n_cells == 4
    assert m.volumes.sum() == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize("content, word", [
    (None, "no such file"),
    (GMSH_GOOD_HEAD + GMSH_BODY, "physical"),               # no physical names
    ("$NOD\n5\n1 0 0 0\n$ENDNOD\n$ELM\n0\n$ENDELM\n", "cannot be read"),  # Gmsh v1
    (b"$MeshFormat\n2.2 1 8\n\x01\x00\x00\x00" + b"\xff" * 40 + GMSH_BODY.encode(),
     ""),                                                   # a binary header, an ASCII body
    (b"\x89PNG\r\n\x1a\n" + bytes(range(256)), "cannot be read"),
    ("", ""),
    (GMSH_GOOD_HEAD + GMSH_NAMES + GMSH_BODY.replace("2 2 2 2 1 2 5", "2 2 2 2 1 5 2"),
     "inverted"),                                           # cells of both orientations
    (GMSH_GOOD_HEAD + GMSH_NAMES + GMSH_BODY.replace("1 0 0 0\n", "1 0 0 nan\n"), ""),
])
def test_read_mesh_gives_one_value_error_naming_the_file(tmp_path, content, word):
    p = tmp_path / "bad.msh"
    if isinstance(content, bytes):
        p.write_bytes(content)
    elif content is not None:
        p.write_text(content)
    with pytest.raises(ValueError, match="bad.msh") as err:
        fv.read_mesh(p)
    assert word in str(err.value)


def test_read_mesh_survives_a_reader_that_exits(tmp_path, monkeypatch):
    import meshio

    def exits(*args, **kwargs):
        sys.exit("meshio gave up")

    monkeypatch.setattr(meshio, "read", exits)
    p = tmp_path / "any.msh"
    p.write_text(GMSH_GOOD_HEAD + GMSH_NAMES + GMSH_BODY)
    with pytest.raises(ValueError, match="any.msh.*SystemExit"):
        fv.read_mesh(p)


def test_read_mesh_checks_max_skewness(tmp_path):
    p = tmp_path / "good.msh"
    p.write_text(GMSH_GOOD_HEAD + GMSH_NAMES + GMSH_BODY)
    with pytest.raises(ValueError, match="max_skewness"):
        fv.read_mesh(p, max_skewness=math.nan)


# -- 3. the dynamic stepper's slack limit --------------------------------------------------------
@pytest.fixture(scope="module")
def small_membrane():
    model = dewing.StructuralModel(dewing.Membrane(n_chord=20))
    return model, model.slack_voltage()


def test_a_step_that_goes_slack_raises_and_changes_nothing(small_membrane):
    model, v_slack = small_membrane
    ts = model.time_stepper()
    ts.step(1e-4, voltage=0.5 * v_slack)
    with pytest.raises(dewing.InstabilityError, match="slack") as err:
        ts.step(1e-4, voltage=1.5 * v_slack)
    assert err.value.voltage == pytest.approx(1.5 * v_slack, rel=1e-15)
    assert f"{1.5 * v_slack:g} V" in str(err.value) and "t = 0.0002 s" in str(err.value)
    ref = model.time_stepper()
    ref.step(1e-4, voltage=0.5 * v_slack)
    assert ts.time == ref.time
    np.testing.assert_array_equal(ts.state.u, ref.state.u)
    np.testing.assert_array_equal(ts.velocity, ref.velocity)
    assert ts._core.target.voltage == ref._core.target.voltage
    ts.step(1e-4, voltage=0.6 * v_slack)
    ref.step(1e-4, voltage=0.6 * v_slack)
    np.testing.assert_array_equal(ts.state.u, ref.state.u)
    # Every tension of an accepted step is above the limit the static solver uses.
    limit = model.SLACK_TENSION_RATIO * np.median(model.prestressed.tension_element)
    assert ts.state.tension_element.min() > limit


def test_a_run_ramping_past_the_slack_voltage_raises(small_membrane):
    model, v_slack = small_membrane
    ts = model.time_stepper()
    with pytest.raises(dewing.InstabilityError, match="slack"):
        ts.run(0.02, 1e-3, voltage=lambda t: 3.0 * v_slack * t / 0.02)
    assert ts.state.tension_element.min() > 0.0


def test_a_step_far_past_the_slack_voltage_is_reported_as_slack(small_membrane):
    """At ten times the slack voltage Newton fails before any tension can be tested: the
    failure is named as slack (Eq. (6) on the flat membrane), not as a time-step problem."""
    model, v_slack = small_membrane
    ts = model.time_stepper()
    with pytest.raises(dewing.InstabilityError, match="slack voltage of the flat membrane"):
        ts.step(1e-4, voltage=10 * v_slack)
    assert ts.time == 0.0
    np.testing.assert_array_equal(ts.state.u, model.prestressed.u)
    # The flat-membrane estimate agrees with the bisected one (which includes the pins'
    # non-uniform prestress, docs/structure.md) to a few per cent.
    assert ts._flat_slack_voltage == pytest.approx(v_slack, rel=0.05)


def test_states_of_another_model_are_refused(small_membrane):
    model, _ = small_membrane
    other = dewing.StructuralModel(dewing.Membrane(n_chord=20, thickness=1e-4))
    for call in (lambda: model.modes(3, state=other.prestressed),
                 lambda: model.tangent(other.prestressed),
                 lambda: model.solve_static(initial=other.prestressed),
                 lambda: model.time_stepper(other.prestressed)):
        with pytest.raises(ValueError, match="another model"):
            call()
    with pytest.raises(ValueError, match="restore"):
        model.time_stepper().restore(other.time_stepper().save())


def test_the_slack_check_can_be_turned_off_explicitly(small_membrane):
    model, v_slack = small_membrane
    ts = model.time_stepper(check_slack=False)
    ts.step(1e-4, voltage=1.5 * v_slack)
    assert ts.state.tension_element.min() < 0.0  # compression: what the check refuses
    with pytest.raises(ValueError, match="check_slack"):
        model.time_stepper(check_slack="yes")


# -- 4. property-based: bad inputs are refused, and refusing changes nothing --------------------
# Never a valid positive scalar: NaN, infinities, zero, negatives, strings, bools, lists.
BAD_SCALARS = st.one_of(
    st.floats(max_value=0.0, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, "1", "x", None, [1.0], True, b"1"]),
)
# Positive but extreme: refused where a range applies.
EXTREME = st.sampled_from([1e300, 1e-300, 1e200, 1e-200, 5e-324, 1.7e308])
ANY_SCALARS = st.one_of(BAD_SCALARS, EXTREME, st.floats(1e-3, 1e3))


@FAST
@given(name=st.sampled_from(["reynolds", "velocity", "chord", "density", "temperature", "mach"]),
       value=ANY_SCALARS)
def test_flow_conditions_are_valid_or_refused(name, value):
    args = dict(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0)
    args[name] = value
    try:
        c = dewing.FlowConditions(**args)
    except ValueError as e:
        assert name in str(e) or "Mach" in str(e) or "temperature" in str(e)
        return
    derived = [c.viscosity, c.pressure, c.dynamic_pressure, c.speed_of_sound, c.convective_time]
    assert all(math.isfinite(v) and v > 0 for v in derived)
    assert c.mach_number < 0.9


ENTRY = st.one_of(st.integers(-3, 8), st.floats(allow_nan=True, allow_infinity=True),
                  st.sampled_from(["0", None, True, 2**70]))


@FAST
@given(cell=st.integers(0, 3), corner=st.integers(0, 2), value=ENTRY)
def test_mesh_with_a_changed_entry_is_refused_or_covers_the_square(cell, corner, value):
    cells = [list(c) for c in FAN]
    cells[cell][corner] = value
    try:
        m = fv.Mesh(SQUARE, cells, OUTER)
    except ValueError:
        return
    # Accepted: then it is a valid mesh of the unit square, nothing truncated.
    assert np.all(m.volumes > 0) and m.volumes.sum() == pytest.approx(1.0, rel=1e-14)
    assert all(isinstance(i, int) for c in m.cells for i in c)


@pytest.fixture(scope="module")
def stepped_solver():
    return fresh_after(1)


STEP_OPTIONS = {
    "tolerance": BAD_SCALARS, "residual_tolerance": BAD_SCALARS, "cfl": BAD_SCALARS,
    "max_iterations": st.one_of(BAD_SCALARS, st.integers(2**31, 2**70), st.integers(-5, 0)),
    "linear_tolerance": st.one_of(BAD_SCALARS, st.floats(1.0, 10.0)),
    "update_norm": st.one_of(st.text(max_size=4), st.none(), st.integers()),
    "linear_solver": st.one_of(st.text(max_size=6), st.none()),
    "multigrid_levels": st.one_of(st.integers(-5, 0), st.integers(65, 2**40), BAD_SCALARS),
    "alpha_deg": st.sampled_from([math.nan, math.inf, "x", [1, 2]]),
    "nodes": st.sampled_from(["x", np.zeros((3, 2)), np.full((80, 2), np.nan), 1.0]),
}


@FAST
@given(name=st.sampled_from(sorted(STEP_OPTIONS)), data=st.data(),
       dt=st.one_of(st.just(0.1), BAD_SCALARS))
def test_a_refused_step_changes_nothing(stepped_solver, name, data, dt):
    s = stepped_solver
    value = data.draw(STEP_OPTIONS[name])
    before = (s.time, s.alpha_deg, s.state, s.mesh.nodes)
    with pytest.raises(ValueError):
        s.step(dt, **{name: value})
    assert (s.time, s.alpha_deg) == before[:2]
    np.testing.assert_array_equal(s.state, before[2])
    np.testing.assert_array_equal(s.mesh.nodes, before[3])


def test_the_solver_after_many_refused_steps_equals_a_fresh_one(stepped_solver):
    """Runs after the property test above has thrown its examples at the shared solver."""
    assert_same_flow(stepped_solver, fresh_after(1))


LOADS = st.one_of(st.sampled_from([math.nan, math.inf, "x", "1", None, True]),
                  st.sampled_from([np.zeros(7), "abc", np.full(21, np.nan), [[1.0, 2.0]]]))


@FAST
@given(name=st.sampled_from(["dt", "voltage", "pressure_jump", "upper_shear"]), value=LOADS)
def test_a_refused_structural_step_changes_nothing(small_membrane, name, value):
    model, v_slack = small_membrane
    ts = model.time_stepper()
    ts.step(1e-4, voltage=0.3 * v_slack)
    u, t, target = ts.state.u.copy(), ts.time, ts._core.target.voltage
    args = {"dt": 1e-4, "voltage": 0.3 * v_slack, name: value}
    with pytest.raises(ValueError):
        ts.step(args.pop("dt"), **args)
    assert ts.time == t and ts._core.target.voltage == target
    np.testing.assert_array_equal(ts.state.u, u)


@FAST
@given(name=st.sampled_from(["chord", "thickness", "prestretch", "n_chord"]),
       value=st.one_of(BAD_SCALARS, EXTREME))
def test_membrane_scalars_are_refused_with_their_name(name, value):
    with pytest.raises(ValueError, match=name):
        dewing.Membrane(**{"n_chord": 8, name: value})


# -- 5. files: fault injection ------------------------------------------------------------------
# A VTK write that fails midway: tests/python/test_fv.py
# (test_write_vtk_that_fails_midway_leaves_the_earlier_file).


def test_a_checkpoint_on_a_full_disk_keeps_the_old_file(tmp_path):
    """A file-size limit (RLIMIT_FSIZE, its signal ignored) makes writes fail with EFBIG, as a
    full disk does; in a child process, so that the limit binds nothing else."""
    good = tmp_path / "flow.ckpt"
    s = fresh_after(1)
    s.save_checkpoint(good)
    data = good.read_bytes()
    code = textwrap.dedent(f"""
        import resource, signal, sys
        sys.path[:0] = {sys.path!r}
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        import dewing
        from dewing import fv
        s = fv.FlowSolver(fv.cylinder_mesh(n_around=16, n_radial=4),
                          dewing.FlowConditions(**{CONDITIONS!r}), {BOUNDARIES!r})
        s.step(0.1); s.step(0.1)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({len(data) // 2}, resource.RLIM_INFINITY))
        try:
            s.save_checkpoint({str(good)!r})
        except Exception as e:
            print(type(e).__name__, e)
            sys.exit(3)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 3, out.stdout + out.stderr
    assert good.read_bytes() == data
    assert sorted(os.listdir(tmp_path)) == ["flow.ckpt"]
    s2 = small_solver()
    s2.load_checkpoint(good)
    assert_same_flow(s2, fresh_after(1))


# -- a random history of valid and refused calls equals the valid history alone -----------------
class FlowHistoryMachine(RuleBasedStateMachine):
    """Valid steps go to two solvers; refused calls (bad options, inverted or non-convex
    meshes, damaged checkpoints) only to the first. Both must stay bitwise equal."""

    def __init__(self):
        super().__init__()
        self.tested, self.reference = small_solver(), small_solver()

    @rule(alpha=st.floats(-5.0, 5.0), dt=st.sampled_from([0.05, 0.1]))
    def valid_step(self, alpha, dt):
        self.tested.step(dt, alpha_deg=alpha)
        self.reference.step(dt, alpha_deg=alpha)

    @rule(name=st.sampled_from(sorted(STEP_OPTIONS)), data=st.data(),
          alpha=st.floats(-5.0, 5.0))
    def refused_option(self, name, data, alpha):
        options = {"alpha_deg": alpha, name: data.draw(STEP_OPTIONS[name])}
        with pytest.raises(ValueError):
            self.tested.step(0.1, **options)

    @rule(alpha=st.floats(-5.0, 5.0), flip=st.sampled_from([[-1.0, 1.0], [1.0, -1.0]]))
    def inverted_mesh(self, alpha, flip):
        with pytest.raises(ValueError, match="inverted"):
            self.tested.step(0.1, alpha_deg=alpha, nodes=self.tested.mesh.nodes * flip)

    @rule(cut=st.floats(0.0, 0.99))
    def truncated_checkpoint(self, cut):
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "c.ckpt")
            ref = small_solver()
            ref.save_checkpoint(path)
            data = open(path, "rb").read()
            with open(path, "wb") as f:
                f.write(data[: int(cut * len(data))])
            with pytest.raises(ValueError, match="c.ckpt"):
                self.tested.load_checkpoint(path)

    @invariant()
    def same_as_the_valid_history(self):
        a, b = self.tested, self.reference
        assert (a.time, a.alpha_deg) == (b.time, b.alpha_deg)
        np.testing.assert_array_equal(a.state, b.state)
        np.testing.assert_array_equal(a.mesh.nodes, b.mesh.nodes)


FlowHistoryMachine.TestCase.settings = settings(max_examples=5, stateful_step_count=6,
                                                deadline=None)
test_a_history_of_valid_and_refused_calls = FlowHistoryMachine.TestCase
