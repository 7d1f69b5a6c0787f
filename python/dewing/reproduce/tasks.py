"""The full-order runs of the pipeline as campaign tasks: each runs in its own folder, keyed.

A folder holds ``key.txt`` (the key of the run it belongs to, written before the run starts),
the run loop's checkpoint ``run.ckpt`` and, once the run is over, ``task.json`` (its key, status
and summary). A task whose ``task.json`` has its key returns it without work; one whose folder
holds another key's files starts afresh; otherwise it resumes from the checkpoint.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

from ..io import _atomic, atomic_write_json

__all__ = ["finished", "train_task", "scenario_task", "partial_history"]


def finished(workdir, key):
    """The task's record if its folder holds the finished run of ``key``, else None."""
    p = Path(workdir) / "task.json"
    if not p.exists():
        return None
    try:
        rec = json.loads(p.read_text())
    except ValueError:
        return None
    return rec if rec.get("key") == key else None


def _prepare(workdir, key):
    work = Path(workdir)
    kf = work / "key.txt"
    if work.exists() and (not kf.exists() or kf.read_text() != key):
        shutil.rmtree(work)  # another run's files (a changed case): start afresh
    work.mkdir(parents=True, exist_ok=True)
    if not kf.exists():
        _atomic(kf, lambda tmp: Path(tmp).write_text(key))
    return work


def _record(work, key, t0, c0, res):
    res.update(key=key, wall_seconds=time.perf_counter() - t0, cpu_seconds=time.process_time() - c0)
    atomic_write_json(work / "task.json", res)
    return res


def train_task(case, workdir, key):
    """A full-order run of a case (``dewing.case.run_case``) into ``workdir``: its
    ``history.h5`` and ``summary.json``. A solver failure is recorded (status "failed")."""
    rec = finished(workdir, key)
    if rec is not None:
        return rec
    from ..case import run_case

    work = _prepare(workdir, key)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        s = run_case(case, work, log=lambda *a: None)
        res = {"status": "done", "summary": s}
    except (ValueError, RuntimeError) as e:  # dewing's solver errors: the campaign goes on
        res = {"status": "failed", "error": f"{type(e).__name__}: {e}"}
        # the record up to the last checkpoint, which the ROM study uses as the paper's data
        # (docs/rom.md: the 450 V chirp goes slack)
        part = partial_history(case, work / "run.ckpt", work / "history_partial.h5", str(e))
        if part:
            res["partial_file"], res["partial_t_star"] = part
    return _record(work, key, t0, c0, res)


def partial_history(case, ckpt, path, why):
    """The record of a failed run of ``case`` up to its last checkpoint ``ckpt``, written as a
    history file ``path`` (its case noted PARTIAL with ``why``); (file name, t*) or None if the
    checkpoint holds no record. Moved from benchmarks/make_coupled_data.py."""
    import numpy as np

    from ..case import structure_from_case
    from ..fsi import CoupledHistory
    from ..time import read_checkpoint

    if not ckpt.exists():
        return None
    c = read_checkpoint(ckpt).arrays
    key = next((k for k in c if k.endswith("recorder/outputs")), None)
    if key is None:
        return None
    base = key[: -len("outputs")]
    o, t, u = (np.asarray(c[base + k]) for k in ("outputs", "time", "inputs"))
    t = t.ravel()
    ns = case["membrane"]["n_chord"] + 1
    tc = case["membrane"]["chord"] / case["flow"]["velocity"]
    # The coupled model's output layout: cl, cd, cm, deflection, velocity, acceleration,
    # sub_iterations, interface_residual, pressure_upper, pressure_lower, pressure_jump,
    # station_force (cpp/dewing/fsi/coupled_model.cpp).
    if o.shape[1] != 5 + 7 * ns:
        return None
    f = [o[:, 5 + 3 * ns + k * ns: 5 + 3 * ns + (k + 1) * ns] for k in range(4)]
    h = CoupledHistory(t, t / tc, o[:, 0], o[:, 1], o[:, 2], o[:, 3:3 + ns],
                       o[:, 3 + ns:3 + 2 * ns], o[:, 3 + 2 * ns:3 + 3 * ns],
                       np.array(structure_from_case(case).x), u[:, 0], u[:, 1],
                       o[:, 3 + 3 * ns].astype(int), o[:, 4 + 3 * ns], case["membrane"]["chord"],
                       f[0], f[1], f[2], u[:, 2] if u.shape[1] > 2 else None, f[3])
    note = dict(case, note=f"PARTIAL: the run failed ({why}); its record to the last checkpoint")
    h.write(path, case=note)
    return path.name, round(float(t[-1] / tc), 3)


def scenario_task(case, scenario, controller, rom_path, workdir, key, label):
    """A closed-loop scenario (``dewing.control.scenarios.run_coupled``) in the full-order
    model of ``case`` at its quasi-steady start at 0 V, with the design ``controller`` ("open",
    "pid", "lqg") on the ROM saved at ``rom_path``; the result in ``workdir/result.h5``."""
    rec = finished(workdir, key)
    if rec is not None:
        return rec
    from .. import rom
    from ..case import model_from_case
    from ..control import scenarios as sc
    from .control_study import convective_time, designs

    work = _prepare(workdir, key)
    t0, c0 = time.perf_counter(), time.process_time()
    s = sc.Scenario(**scenario)
    model_rom = rom.StateSpaceROM.load(rom_path)
    pid, lqg = designs(model_rom.to_statespace(), log=lambda *a: None,
                       tc=convective_time(model_rom))
    plant = model_rom.to_statespace()
    design = {"open": None, "pid": pid, "lqg": lqg}[controller]
    if controller != "open" and design is None:
        return _record(work, key, t0, c0, {"status": "skipped", "error": "no design on this ROM"})
    try:
        model = model_from_case(case)
        model.solve_quasi_steady(voltage=0.0)
        cl0 = float(model.flow.coefficients()["cl"])
        step_v2 = (sc.open_loop_v2(plant, s.fraction * cl0)
                   if s.kind == "step" and design is None else None)
        r = sc.run_coupled(model, s, design, dt_convective=case["run"]["dt"], cl0=cl0,
                           open_loop_step=step_v2, checkpoint=work / "run.ckpt")
        r.model = label
        r.write(work / "result.h5")
        res = {"status": "done", "summary": r.summary()}
    except (ValueError, RuntimeError) as e:
        res = {"status": "failed", "error": f"{type(e).__name__}: {e}"}
    return _record(work, key, t0, c0, res)
