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
