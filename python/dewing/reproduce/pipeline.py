"""The reproduction pipeline: train -> rom -> control -> closed_loop -> report, each stage cached.

Every stage's inputs are hashed into a key (the cases of its full-order runs, the preset, the
upstream stages' keys and the code version); the folder's ``reproduce.json`` records the key of
each finished stage. A stage whose key is recorded is skipped; the others run, and their
full-order runs are tasks (:mod:`.tasks`) that skip a finished run of the same key and resume an
interrupted one from its checkpoint. docs/reproduce.md describes the stages and the choices.
"""

from __future__ import annotations

import copy
import hashlib
import json
import shutil
import time
import warnings
from pathlib import Path

from ..io import _atomic, atomic_write_json
from .presets import PRESETS

__all__ = ["STAGES", "reproduce", "Results", "code_version", "stage_dir"]

STAGES = ("train", "rom", "control", "closed_loop", "report")
#: The stages each stage reads.
UPSTREAM = {"train": (), "rom": ("train",), "control": ("train",), "closed_loop": ("control",),
            "report": ("train", "rom", "control", "closed_loop")}
MANIFEST = "reproduce.json"
#: The training run the aeroelastic ROM and the designs are identified from (the paper's).
CONTROL_AMPLITUDE = 250.0
#: The sections of a user's case the pipeline sets itself, run by run.
_PIPELINE_SECTIONS = {"voltage": "the voltage of each run", "gust": "the gust of each run"}


def _hash(obj):
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


_CODE = {}


#: What each part of :func:`code_version` leaves out (folders and files of the package).
_CODE_SKIP = {
    "solver": ({"rom", "control", "reproduce"}, {"plots.py", "demo.py"}),
    "control": ({"reproduce"}, {"plots.py", "demo.py"}),
    "all": (set(), set()),
}
#: The pipeline's files that the "control" part keeps (the designs and the scenario task).
_CONTROL_FILES = {"control_study.py", "tasks.py"}


def code_version(part="all"):
    """A hash of the code: the package version, the compiled extension and the Python sources.
    ``part="solver"``: without the ROM, control and pipeline layers (the training runs' key:
    a change to the ROM study does not rerun the full-order model); ``"control"``: the solver
    with the ROM and control layers and the pipeline's design and task code (the closed-loop
    runs' key: a change to the report does not rerun them); ``"all"``: everything."""
    if part in _CODE:
        return _CODE[part]
    if part not in _CODE_SKIP:
        raise ValueError(f"part must be one of {list(_CODE_SKIP)}, got {part!r}")
    import dewing
    from dewing import _core

    root = Path(dewing.__file__).parent
    h = hashlib.sha256(dewing.__version__.encode())
    h.update(Path(_core.__file__).read_bytes())
    folders, files = _CODE_SKIP[part]
    for p in sorted(root.rglob("*.py")):
        rel = p.relative_to(root)
        if rel.parts[0] in folders and not (part == "control" and rel.name in _CONTROL_FILES):
            continue
        if len(rel.parts) == 1 and rel.name in files:
            continue
        h.update(str(rel).encode())
        h.update(p.read_bytes())
    _CODE[part] = h.hexdigest()[:16]
    return _CODE[part]


def stage_dir(out, stage):
    return Path(out) / stage


# -- the runs of a preset ------------------------------------------------------------------------

def _merge(base, over):
    out = copy.deepcopy(base)
    for sec, table in over.items():
        out.setdefault(sec, {}).update(table)
    return out


def base_case(preset, case=None):
    """The case every full-order run of the preset starts from: the preset's settings with the
    user's ``case`` (a dict or a TOML file) on top, validated (ValueError naming the key)."""
    from ..case import load_case, validate_case

    user = {}
    if case is not None:
        if isinstance(case, (str, Path)):
            try:
                import tomllib
            except ImportError:  # Python 3.10
                import tomli as tomllib
            path = Path(case)
            load_case(path)  # the file's own errors, named by file and key
            user = tomllib.loads(path.read_text())
        elif isinstance(case, dict):
            user = copy.deepcopy(case)
        else:
            raise ValueError(f"case must be a TOML file or a dict of sections, got {type(case).__name__}")
        validate_case(user)
        for sec, why in _PIPELINE_SECTIONS.items():
            if sec in user:
                raise ValueError(f"case: [{sec}] is set by the pipeline ({why}); remove it")
        if "duration" in user.get("run", {}):
            raise ValueError("case: [run] duration is set by the pipeline (each run's); remove it")
    return validate_case(_merge(preset.case, user))


def training_runs(preset, base):
    """{name: case} of the training and validation runs."""
    from ..case import validate_case

    runs = {}
    for v0 in preset.training_amplitudes:
        runs[f"chirp_V0{v0:03.0f}"] = validate_case(_merge(base, {
            "run": {"duration": preset.chirp_duration},
            "voltage": {"kind": "chirp", "amplitude": v0, "strouhal_end": preset.chirp_strouhal_end,
                        "duration": preset.chirp_duration, "reading": "literal"}}))
    if preset.validation_duration > 0:
        fig5 = {"run": {"duration": preset.validation_duration},
                "voltage": {"kind": "harmonic", "amplitude": 250.0, "strouhal": 0.08}}
        runs["fig5"] = validate_case(_merge(base, fig5))
        if preset.half_electrode:
            runs["fig6"] = validate_case(_merge(base, _merge(fig5, {"membrane": {"electrode": "first_half"}})))
    return runs


def _run_key(case):
    return _hash({"case": case, "code": code_version("solver")})


def scenario_runs(preset, base):
    """{name: (case, scenario dict, controller)} of the closed-loop full-order runs."""
    import dataclasses

    from ..case import validate_case
    from ..control.scenarios import PAPER_SCENARIOS

    runs = {}
    for name, duration in preset.scenarios.items():
        s = dataclasses.replace(PAPER_SCENARIOS[name], duration=float(duration))
        case = validate_case(_merge(base, {"run": {"duration": float(duration)}}))
        for c in preset.controllers:
            runs[f"{name}_{c}"] = (case, dataclasses.asdict(s), c)
    return runs


# -- the folder ----------------------------------------------------------------------------------

def _read_manifest(out):
    p = Path(out) / MANIFEST
    if not p.exists():
        return None
    try:
        m = json.loads(p.read_text())
    except ValueError:
        raise ValueError(f"out: {p} is not a readable pipeline record; use another --out") from None
    if m.get("pipeline") != "dewing.reproduce":
        raise ValueError(f"out: {p} is not a dewing reproduce record; use another --out")
    return m


def _check_out(out, preset, case_name):
    """The folder's record, refusing a folder that holds anything else (nothing is written)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out: {out} is a file, not a folder")
    m = _read_manifest(out)
    if m is None:
        if out.exists() and any(out.iterdir()):
            raise ValueError(f"out: {out} is not empty and holds no dewing reproduce results "
                             f"(no {MANIFEST}): use an empty or new folder")
        return {"pipeline": "dewing.reproduce", "preset": preset.name, "case_name": case_name,
                "stages": {}}
    if m.get("preset") != preset.name or m.get("case_name") != case_name:
        raise ValueError(f"out: {out} holds the results of preset {m.get('preset')!r} and case "
                         f"{m.get('case_name')!r}, not preset {preset.name!r} and case "
                         f"{case_name!r}: use another --out (nothing was changed)")
    return m


class Results:
    """The pipeline's outputs in a folder: ``summary`` (the report's JSON), and the stages'
    folders and files (``path(stage, name)``)."""

    def __init__(self, out):
        self.out = Path(out)
        self.manifest = _read_manifest(self.out) or {}

    def path(self, stage, *parts):
        return stage_dir(self.out, stage).joinpath(*parts)

    def json(self, stage, name):
        return json.loads(self.path(stage, name).read_text())

    @property
    def summary(self):
        return self.json("report", "summary.json")

    @property
    def html(self):
        return self.path("report", "report.html")

    def history(self, run):
        """The training or validation run ``run``'s history (``dewing.fsi.CoupledHistory``)."""
        from ..fsi import read_history

        return read_history(self.path("train", run, "history.h5"))

    def scenario(self, name, controller, model="fom"):
        """A closed-loop result (``ScenarioResult``) of the full-order model or the ROM."""
        from ..control.scenarios import read_result

        return read_result(self.path("closed_loop", f"{model}_{name}_{controller}.h5"))


# -- the stages ----------------------------------------------------------------------------------

class _Run:
    def __init__(self, preset, out, base, campaign, log, progress):
        self.preset, self.out, self.base = preset, Path(out), base
        self.campaign, self.log, self.progress = campaign, log, progress
        self.train_runs = training_runs(preset, base)
        self.train_keys = {n: _run_key(c) for n, c in self.train_runs.items()}
        self.keys = {}
        self.keys["train"] = _hash(self.train_keys)
        self.keys["rom"] = _hash({"train": self.keys["train"], "code": code_version(),
                                  "quick": preset.rom_quick})
        ctl_run = f"chirp_V0{CONTROL_AMPLITUDE:03.0f}"
        if ctl_run not in self.train_keys:
            raise ValueError(f"preset {preset.name!r}: the designs need the {CONTROL_AMPLITUDE:g} V "
                             f"training run")
        # The ROM and the designs are a function of the 250 V run and the control code alone.
        design_key = _hash({"run": self.train_keys[ctl_run], "code": code_version("control")})
        self.keys["control"] = _hash({"design": design_key, "code": code_version()})
        self.scn_runs = scenario_runs(preset, base)
        self.scn_keys = {n: _hash({"case": c, "scenario": s, "controller": k, "design": design_key})
                         for n, (c, s, k) in self.scn_runs.items()}
        self.keys["closed_loop"] = _hash({"runs": self.scn_keys, "code": code_version()})
        self.keys["report"] = _hash({s: self.keys[s] for s in STAGES[:-1]} | {"code": code_version()})

    def _campaign(self, tasks):
        from .campaign import run_tasks

        return run_tasks(tasks, progress=self.progress, log=self.log, **self.campaign)

    def train(self, d):
        from .campaign import Task
        from .tasks import train_task

        tasks = [Task(n, train_task, {"case": c, "workdir": str(d / n), "key": self.train_keys[n]},
                      cost=c["run"]["duration"]) for n, c in self.train_runs.items()]
        res = self._campaign(tasks)
        for n, r in res.items():
            self.log(f"  train {n}: {r['status']} ({r['wall_seconds']:.0f} s)"
                     + (f": {r['error']}" if r["status"] != "done" else ""))
        return {"runs": res}

    def rom(self, d):
        from .rom_study import study

        train = stage_dir(self.out, "train")
        # a run that failed contributes its record to the last checkpoint (history_partial.h5,
        # which the study finds by that name), as in docs/rom.md
        files = {v0: f"chirp_V0{v0:03.0f}/history.h5" for v0 in self.preset.training_amplitudes
                 if any((train / f"chirp_V0{v0:03.0f}" / f).exists()
                        for f in ("history.h5", "history_partial.h5"))}
        res = study(train, d, quick=self.preset.rom_quick, log=lambda *a: None, training=files,
                    fig5="fig5/history.h5", fig6="fig6/history.h5", figures=True)
        return {"study": "rom_from_coupled_data.json", "wall_seconds": res["wall_seconds"]}

    def control(self, d):
        from ..case import structure_from_case
        from ..fsi import read_history
        from .control_study import convective_time, design_study, identify, sweep_figures

        run = f"chirp_V0{CONTROL_AMPLITUDE:03.0f}"
        path = stage_dir(self.out, "train") / run / "history.h5"
        if not path.exists():
            raise ValueError(f"control: the {run} training run failed or is missing ({path})")
        hist = read_history(path)
        model = identify(structure_from_case(self.train_runs[run]), hist)
        model.save(d / "rom.h5")
        res, pid_sweep, lqg_sweep = design_study(model, self.base["run"]["dt"] * convective_time(model),
                                                 log=self.log, figures=d)
        res = {"rom": "rom.h5", "history": str(path.relative_to(self.out)), **res}
        atomic_write_json(d / "design.json", res)
        sweep_figures(d, pid_sweep, lqg_sweep, res["pid"]["ki_v2_per_s"], res["lqg"]["q_integral"])
        return {"design": "design.json"}

    def closed_loop(self, d):
        from .. import rom
        from ..control.scenarios import read_result
        from .campaign import Task
        from .control_study import (convective_time, designs, gust_report, rom_prediction,
                                    scenario_figures, scenario_rows)
        from .tasks import scenario_task

        rom_path = stage_dir(self.out, "control") / "rom.h5"
        mesh = self.base["mesh"]["preset"]
        label = f"full-order ({mesh} mesh, {self.base['membrane']['n_chord']} elements)"
        tasks = [Task(n, scenario_task, {"case": c, "scenario": s, "controller": k,
                                         "rom_path": str(rom_path), "workdir": str(d / "runs" / n),
                                         "key": self.scn_keys[n], "label": label},
                      cost=c["run"]["duration"]) for n, (c, s, k) in self.scn_runs.items()]
        res = self._campaign(tasks)
        model_rom = rom.StateSpaceROM.load(rom_path)
        pid, lqg = designs(model_rom.to_statespace(), log=lambda *a: None,
                           tc=convective_time(model_rom))
        by_name = {"open": None, "pid": pid, "lqg": lqg}
        for old in list(d.glob("fom_*.h5")) + list(d.glob("rom_*.h5")) + list(d.glob("gust_channel.h5")):
            old.unlink()
        dt_star = self.base["run"]["dt"]
        # open loop first: the gust channel is identified from the open-loop gust run
        order = sorted(res, key=lambda n: (self.scn_runs[n][2] != "open", n))
        for n in order:
            r = res[n]
            self.log(f"  closed loop {n}: {r['status']} ({r['wall_seconds']:.0f} s)"
                     + (f": {r['error']}" if r["status"] != "done" else ""))
            if r["status"] != "done":
                continue
            fom = d / f"fom_{n}.h5"
            _atomic(fom, lambda tmp, src=d / "runs" / n / "result.h5": shutil.copyfile(src, tmp))
            rom_prediction(d, model_rom, read_result(fom), by_name[self.scn_runs[n][2]], dt_star,
                           log=self.log)
        rows = scenario_rows(d)
        gust = gust_report(d, dt_star, log=lambda *a: None, rom_path=rom_path)
        atomic_write_json(d / "scenarios.json", {"runs": rows, "gust": gust})
        scenario_figures(d)
        return {"runs": res, "scenarios": "scenarios.json"}

    def report(self, d):
        from .report import write_report

        return write_report(self.out, d, self.preset, self.base)


def reproduce(preset="quick", out=None, *, case=None, case_name=None, only=None, force=None,
              scheduler=None, workers=None, threads_per_worker=1, progress=False, log=print):
    """Run the paper's chain (docs/reproduce.md) into the folder ``out`` and return its
    :class:`Results`.

    Parameters
    ----------
    preset : {"quick", "paper", "tiny"}
    out : path, default ``reproduce-PRESET``
        The output folder: empty, new, or one of an earlier call with the same preset and case.
    case : path or dict, optional
        A TOML case (``dewing run``'s format) applied over the preset's settings of every
        full-order run (not ``[voltage]``, ``[gust]`` or ``[run] duration``, set run by run).
    case_name : str, optional
        The name of the case in the folder's record (default: the file's stem, or
        "reference"): a folder holds the results of one preset and one case name.
    only : str, optional
        Run just this stage (its upstream stages must be complete).
    force : str or list of str, optional
        Rerun these stages from scratch (their full-order runs too) and the stages after them.
    scheduler : str, optional
        The address of a Dask scheduler (``tcp://host:8786``) for the full-order runs; default
        a LocalCluster of this machine.
    workers : int, optional
        The LocalCluster's workers (default cores // threads_per_worker); 0: no Dask, the runs
        one after the other in this process.
    threads_per_worker : int
        Threads of each full-order run (OMP_NUM_THREADS of the workers).
    """
    if preset not in PRESETS:
        raise ValueError(f"preset must be one of {list(PRESETS)}, got {preset!r}")
    p = PRESETS[preset]
    if only is not None and only not in STAGES:
        raise ValueError(f"only: unknown stage {only!r}; the stages are {list(STAGES)}")
    forced = [force] if isinstance(force, str) else list(force or [])
    for f in forced:
        if f not in STAGES:
            raise ValueError(f"force: unknown stage {f!r}; the stages are {list(STAGES)}")
    if case_name is None:
        case_name = Path(case).stem if isinstance(case, (str, Path)) else (
            "custom" if case else "reference")
    base = base_case(p, case)
    out = Path(out if out is not None else f"reproduce-{preset}")
    manifest = _check_out(out, p, case_name)
    campaign = {"workers": workers, "threads_per_worker": threads_per_worker}
    client = None
    if scheduler is not None:
        from .campaign import connect

        client = connect(scheduler)  # refused before anything is written
        campaign["client"] = client
    try:
        run = _Run(p, out, base, campaign, log, progress)
        out.mkdir(parents=True, exist_ok=True)
        if not (out / MANIFEST).exists():
            atomic_write_json(out / MANIFEST, manifest)
        done = manifest["stages"]
        first_forced = min((STAGES.index(f) for f in forced), default=len(STAGES))
        stages = [only] if only else list(STAGES)
        if only:
            for up in UPSTREAM[only]:
                if done.get(up, {}).get("key") != run.keys[up]:
                    raise ValueError(f"only: stage {only!r} needs stage {up!r}, which is not "
                                     f"complete for this preset and case; run without --only")
        t_all = time.perf_counter()
        for stage in stages:
            i = STAGES.index(stage)
            d = stage_dir(out, stage)
            if stage in forced and d.exists():
                shutil.rmtree(d)
            if i < first_forced and done.get(stage, {}).get("key") == run.keys[stage] and d.exists():
                log(f"{stage}: cached")
                continue
            log(f"{stage}: running")
            d.mkdir(parents=True, exist_ok=True)
            t0, c0 = time.perf_counter(), time.process_time()
            with warnings.catch_warnings():
                # python-control's notes on the closed loops' unused outputs, once a design
                warnings.filterwarnings("ignore", message="Unused output", category=UserWarning)
                result = getattr(run, stage)(d)
            done[stage] = {"key": run.keys[stage], "wall_seconds": time.perf_counter() - t0,
                           "cpu_seconds_main": time.process_time() - c0,
                           "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
            atomic_write_json(d / "stage.json", {"key": run.keys[stage], **result})
            atomic_write_json(out / MANIFEST, manifest)
            log(f"{stage}: done in {done[stage]['wall_seconds']:.0f} s")
        log(f"reproduce: {out} ({time.perf_counter() - t_all:.0f} s)")
    finally:
        if client is not None:
            client.close()
    return Results(out)
