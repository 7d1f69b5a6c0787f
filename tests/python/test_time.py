"""The C++ run loop from Python: a run killed with SIGKILL mid-way and started again resumes
from its checkpoint and gives the same history, bitwise, as an uninterrupted run."""

import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import dewing
from dewing import time as dtime

SCRIPTS = {
    # The structural model under a ramped load and a voltage signal.
    "fe": """
        import os, signal, sys
        import numpy as np
        import dewing
        ckpt, out, kill_at = sys.argv[1], sys.argv[2], float(sys.argv[3])
        model = dewing.StructuralModel(dewing.Membrane(n_chord=40))
        def load(t):
            if t > kill_at:
                os.kill(os.getpid(), signal.SIGKILL)
            return 0.3 * min(1.0, t / 2e-3)
        h = model.time_stepper().run(80 * 2e-4, 2e-4, pressure_jump=load,
                                     voltage=lambda t: 150.0 * np.sin(500.0 * t) ** 2,
                                     checkpoint=ckpt, checkpoint_every=7)
        np.savez(out, time=h.time, y=h.deflection, v=h.voltage, it=h.iterations)
    """,
    # The flow solver through a gust, its preconditioner kept across steps.
    "fv": """
        import os, signal, sys
        import numpy as np
        import dewing
        ckpt, out, kill_at = sys.argv[1], sys.argv[2], float(sys.argv[3])
        cond = dewing.FlowConditions(reynolds=100, velocity=1.0, chord=1.0, alpha_deg=0.0,
                                     mach=0.05)
        s = dewing.FlowSolver(dewing.fv.cylinder_mesh(1.0, 24, 10, 15.0), cond,
                              {"wall": "wall", "far_field": "far_field"})
        s.solve_steady(tolerance=1e-4)
        def hook(solver, report):
            if solver.time > kill_at:
                os.kill(os.getpid(), signal.SIGKILL)
        h = s.run(1.2, 0.1, alpha_deg=lambda t: 2.0 * np.sin(2.0 * t), callback=hook,
                  checkpoint=ckpt, checkpoint_every=3)
        np.savez(out, time=h.time, cl=h.cl, cd=h.cd, it=h.iterations)
    """,
}


@pytest.mark.parametrize("model", ["fe", "fv"])
def test_sigkill_mid_run_then_resume_gives_the_uninterrupted_history(tmp_path, model):
    script = tmp_path / "run.py"
    script.write_text(textwrap.dedent(SCRIPTS[model]))
    kill_at = {"fe": 0.0101, "fv": 0.75}[model]  # between two checkpoints

    def run(ckpt, out, kill):
        return subprocess.run([sys.executable, str(script), str(ckpt), str(out), str(kill)],
                              capture_output=True, text=True, timeout=300)

    killed = run(tmp_path / "a.ckpt", tmp_path / "a.npz", kill_at)
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    assert (tmp_path / "a.ckpt").exists() and not (tmp_path / "a.npz").exists()
    resumed = run(tmp_path / "a.ckpt", tmp_path / "a.npz", 1e9)
    assert resumed.returncode == 0, resumed.stderr
    straight = run(tmp_path / "b.ckpt", tmp_path / "b.npz", 1e9)
    assert straight.returncode == 0, straight.stderr
    a, b = np.load(tmp_path / "a.npz"), np.load(tmp_path / "b.npz")
    assert a.files == b.files
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_signal_forms_and_errors():
    s = dtime.signal(lambda t: 2.0 * t, 0.0, 1.0, 0.25, "u")
    assert s(0.5) == 1.0 and s(0.6) == pytest.approx(1.2)
    assert dtime.signal(3.0, 0.0, 1.0, 0.1, "u")(7.0) == 3.0
    assert dtime.signal(([0.0, 1.0], [0.0, 10.0]), 0, 1, 0.1, "u")(0.25) == 2.5
    with pytest.raises(ValueError, match="u"):
        dtime.signal(([0.0, 0.0], [1.0, 2.0]), 0, 1, 0.1, "u")
    with pytest.raises(ValueError, match="u"):
        dtime.signal(lambda t: float("nan"), 0, 1, 0.1, "u")


def test_checkpoint_files_refused_when_foreign_or_truncated(tmp_path):
    model = dewing.StructuralModel(dewing.Membrane(n_chord=20))
    ckpt = tmp_path / "run.ckpt"
    model.time_stepper().run(5e-4, 1e-4, checkpoint=ckpt)
    other = dewing.StructuralModel(dewing.Membrane(n_chord=20, prestretch=1.03))
    with pytest.raises(ValueError, match="another"):
        other.time_stepper().run(1e-3, 1e-4, checkpoint=ckpt)
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2])
    ts = model.time_stepper()
    with pytest.raises(ValueError, match="truncated"):
        ts.run(1e-3, 1e-4, checkpoint=ckpt)
    assert ts.time == 0.0
    np.testing.assert_array_equal(ts.state.u, model.prestressed.u)


def test_cvode_stepper_agrees_with_the_exact_zero_order_hold():
    """A damped 2-mode system stepped by CVODE (through LinearDynamics, behind the same
    protocol and run loop) against the exact ZOH stepper, under a sampled input: 1e-7 of the
    response (CVODE's tolerances 1e-10 / 1e-14, restarted each step)."""
    from dewing import _core

    w1, w2, z = 2 * np.pi * 2.0, 2 * np.pi * 7.0, 0.05
    A = np.array([[0, 1, 0, 0], [-w1**2, -2 * z * w1, 0, 0], [0, 0, 0, 1], [0, 0, -w2**2, -2 * z * w2]])
    B = np.array([[0.0], [1.0], [0.0], [0.5]])
    C = np.array([[1.0, 0.0, 1.0, 0.0]])
    from dewing.rom import LinearSystem

    zoh = LinearSystem(A, B, C, inputs=["u"], outputs=["y"])
    opt = _core.time.CvodeOptions()
    opt.relative_tolerance, opt.absolute_tolerance = 1e-10, 1e-14
    dyn = _core.rom.LinearDynamics(zoh)
    cv = _core.time.CvodeStepper(dyn, np.zeros(4), 0.0, opt)
    u = lambda t: np.sin(9.0 * t) + 0.5  # noqa: E731
    a = dtime.run(zoh, 1.0, 0.005, inputs={"u": u})
    b = dtime.run(cv, 1.0, 0.005, inputs={"u": u})
    ya, yb = a.output("y"), b.output("y")
    assert np.max(np.abs(ya - yb)) < 1e-7 * np.max(np.abs(ya))


def test_a_checkpoint_of_another_code_version_or_case_is_refused_naming_it(tmp_path):
    """The run's checkpoint records the code version and the caller's metadata (the case of
    `dewing run`); resuming with other values is refused, naming the key and both values, and
    changes nothing."""
    model = dewing.StructuralModel(dewing.Membrane(n_chord=20))
    ckpt = tmp_path / "run.ckpt"
    ts = model.time_stepper()
    dtime.run(ts._core, 4e-4, 2e-4, inputs={"voltage": 100.0}, checkpoint=ckpt,
              metadata={"case": "a"})
    fresh = model.time_stepper()
    with pytest.raises(ValueError, match="case a, this run has b"):
        dtime.run(fresh._core, 8e-4, 2e-4, checkpoint=ckpt, metadata={"case": "b"})
    assert fresh.time == 0.0
    from dewing._core import time as core_time

    c = core_time.read_checkpoint(str(ckpt))
    strings = dict(c.strings)
    strings["meta/dewing_version"] = "0.0.0-other"
    c.strings = strings
    core_time.write_checkpoint(str(ckpt), c)
    with pytest.raises(ValueError, match="dewing_version 0.0.0-other"):
        dtime.run(fresh._core, 8e-4, 2e-4, checkpoint=ckpt, metadata={"case": "a"})
    with pytest.raises(ValueError, match="metadata"):
        dtime.run(fresh._core, 8e-4, 2e-4, checkpoint=tmp_path / "x.ckpt", metadata={"case": 1})


def test_max_halvings_is_checked_and_refused_with_prescribed_nodes():
    cond = dewing.FlowConditions(reynolds=100, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
    s = dewing.FlowSolver(dewing.fv.cylinder_mesh(1.0, 16, 4, 10.0), cond,
                          {"wall": "wall", "far_field": "far_field"})
    with pytest.raises(ValueError, match="max_halvings"):
        s.run(0.1, 0.05, max_halvings=-1)
    with pytest.raises(ValueError, match="max_halvings"):
        s.run(0.1, 0.05, max_halvings=2, nodes=lambda t: s.mesh.nodes)
    with pytest.raises(ValueError, match="max_halvings"):
        dewing.time.run(s._solver, 0.1, 0.05, max_halvings=31)
    assert dewing.time.run(s._solver, 0.1, 0.05, max_halvings=2).halved_steps == 0
