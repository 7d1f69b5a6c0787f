"""Cases of the coupled model as TOML files, and ``dewing run CASE.toml``.

A case has the sections below; every key has the paper's reference case as its default, so an
empty file runs that case (Re 2500, 1.445 m/s, alpha 4 deg, 0 V, section IV). Unknown or
misspelt sections and keys, values of the wrong type or outside their range, and a voltage above
the membrane's slack voltage are refused before any work starts, with a message that names the
key and what is allowed.

.. code-block:: toml

    [membrane]          # dewing.Membrane
    chord = 0.03        # m
    thickness = 5e-5    # m, stress free
    prestretch = 1.02
    n_chord = 200
    supports = "end_faces"
    electrode = "full"  # "full", "first_half", "second_half", or intervals of x / c:
                        # [[0.1, 0.4], [0.6, 0.9]] (elements whose centre lies in one)

    [material]          # dewing.GentMaterial (VHB 4905 by default)
    mu = 20e3           # Pa, shear modulus
    jm = 100.0          # Gent limiting-stretch constant
    bulk = 3.8e8        # Pa
    eps_r = 2.7         # relative permittivity
    density = 960.0     # kg/m^3

    [flow]              # dewing.FlowConditions
    reynolds = 2500.0
    velocity = 1.445    # m/s
    alpha_deg = 4.0
    mach = 0.0          # 0: V over the speed of sound at 288.15 K (the paper's M 0.004)
    far_field_speed_ratio = 2.0  # dewing.FlowSolver: the far field's waves (docs/fluid.md)

    [mesh]              # dewing.fsi.coupled_mesh: a preset, 0 keeps the preset's value
    preset = "quick"
    topology = "o"
    n_around = 0
    n_across = 0
    first_cell_height = 0.0   # m
    far_field_chords = 0.0

    [coupling]          # dewing.CoupledModel
    method = "iqn-ils"
    tolerance = 1e-5    # thicknesses (docs/fsi.md: cl noise ~ 2 (h/c) tolerance / dt*^2)

    [run]
    duration = 1.0      # convective times c / V
    dt = 0.01           # convective times
    record_every = 0.02 # convective times
    checkpoint_every = 50

    [voltage]           # kind: "constant" (value), "step" (value, at), "harmonic"
    kind = "constant"   # (amplitude, strouhal, mean), "chirp" (amplitude, strouhal_end,
    value = 0.0         # duration, reading); harmonic and chirp apply |V| (only V^2 acts)

    [gust]              # Eq. (16): kind "none" or "cosine" (delta_deg, strouhal), reaching the
    kind = "none"       # leading edge as mode "convected" (entering entry_chords upstream,
    mode = "convected"  # docs/fsi.md) or "boundary" (the far field's angle, the paper's way)
    entry_chords = 2.0
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time as _walltime
from pathlib import Path

__all__ = ["DEFAULT_CASE", "load_case", "validate_case", "model_from_case", "run_case",
           "structure_from_case", "main"]

DEFAULT_CASE = {
    "membrane": {"chord": 0.03, "thickness": 5e-5, "prestretch": 1.02, "n_chord": 200,
                 "supports": "end_faces", "prestretch_mode": "equibiaxial", "electrode": "full"},
    "material": {"mu": 20.0e3, "jm": 100.0, "bulk": 3.8e8, "eps_r": 2.7, "density": 960.0},
    "flow": {"reynolds": 2500.0, "velocity": 1.445, "alpha_deg": 4.0, "mach": 0.0,
             "far_field_speed_ratio": 2.0},
    "mesh": {"preset": "quick", "topology": "o", "n_around": 0, "n_across": 0,
             "first_cell_height": 0.0, "far_field_chords": 0.0},
    "coupling": {"method": "iqn-ils", "tolerance": 1e-5, "max_sub_iterations": 30,
                 "relaxation": 0.5, "reuse_steps": 4},
    "run": {"duration": 1.0, "dt": 0.01, "record_every": 0.02, "checkpoint_every": 50},
    "voltage": {"kind": "constant", "value": 0.0, "at": 0.0, "amplitude": 250.0,
                "strouhal": 0.08, "mean": 0.0, "strouhal_end": 0.4, "duration": 90.0,
                "reading": "frequency"},
    "gust": {"kind": "none", "delta_deg": 0.4, "strouhal": 0.02, "mode": "convected",
             "entry_chords": 2.0},
}

# (type, lower, upper) for numbers; a tuple of choices for strings.
_RULES = {
    "membrane": {"chord": (float, 0.0, None), "thickness": (float, 0.0, None),
                 "prestretch": (float, 1.0, 3.0), "n_chord": (int, 4, 100000),
                 "supports": ("end_faces", "lower_edge"),
                 "prestretch_mode": ("equibiaxial", "chordwise"),
                 "electrode": ("full", "first_half", "second_half")},
    "material": {"mu": (float, 0.0, 1e12), "jm": (float, 0.0, 1e12), "bulk": (float, 0.0, 1e15),
                 "eps_r": (float, 0.0, 1e6), "density": (float, 0.0, 1e6)},
    "flow": {"reynolds": (float, 0.0, 1e6), "velocity": (float, 0.0, 300.0),
             "alpha_deg": (float, -30.0, 30.0), "mach": (float, None, 0.9),
             "far_field_speed_ratio": (float, 1.0, 1e6)},
    "mesh": {"preset": ("coarse", "quick", "paper"), "topology": ("o", "c"),
             "n_around": (int, 0, 10**6), "n_across": (int, 0, 10**6),
             "first_cell_height": (float, None, 1.0), "far_field_chords": (float, None, 1e4)},
    "coupling": {"method": ("iqn-ils", "aitken", "fixed-point"), "tolerance": (float, 0.0, 1.0),
                 "max_sub_iterations": (int, 1, 1000), "relaxation": (float, 0.0, 1.0),
                 "reuse_steps": (int, 0, 100)},
    "run": {"duration": (float, 0.0, 1e5), "dt": (float, 0.0, 10.0),
            "record_every": (float, 0.0, 1e5), "checkpoint_every": (int, 1, 10**9)},
    "voltage": {"kind": ("constant", "step", "harmonic", "chirp"), "value": (float, None, None),
                "at": (float, None, None), "amplitude": (float, None, None),
                "strouhal": (float, None, None), "mean": (float, None, None),
                "strouhal_end": (float, None, None), "duration": (float, 0.0, None),
                "reading": ("frequency", "literal")},
    "gust": {"kind": ("none", "cosine"), "delta_deg": (float, -30.0, 30.0),
             "strouhal": (float, 0.0, None), "mode": ("convected", "boundary"),
             "entry_chords": (float, 0.0, 1e4)},
}


def _check(section, key, value):
    rule = _RULES[section][key]
    where = f"[{section}] {key}"
    if (section, key) == ("membrane", "electrode") and isinstance(value, list):
        return _electrode_intervals(value, where)
    if isinstance(rule[0], str):
        if value not in rule:
            raise ValueError(f"{where} must be one of {list(rule)}, got {value!r}")
        return value
    kind, lo, hi = rule
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} must be a number, got {value!r}")
    if kind is int and value != int(value):
        raise ValueError(f"{where} must be an integer, got {value!r}")
    v = kind(value)
    import math

    if not math.isfinite(v):
        raise ValueError(f"{where} must be finite, got {value!r}")
    if lo is not None and ((v <= lo) if kind is float else (v < lo)):
        raise ValueError(f"{where} must be {'>' if kind is float else '>='} {lo}, got {value!r}")
    if hi is not None and v > hi:
        raise ValueError(f"{where} must be <= {hi}, got {value!r}")
    return v


def _electrode_intervals(value, where):
    """[[start, end], ...] in fractions of the chord, each 0 <= start < end <= 1."""
    import math

    out = []
    for pair in value:
        if (not isinstance(pair, list) or len(pair) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair)):
            raise ValueError(f"{where} intervals must be pairs [start, end] of numbers (x / c), "
                             f"got {pair!r}")
        a, b = float(pair[0]), float(pair[1])
        if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a < b <= 1.0):
            raise ValueError(f"{where} intervals must satisfy 0 <= start < end <= 1 (x / c), "
                             f"got {pair!r}")
        out.append([a, b])
    if not out:
        raise ValueError(f"{where} must be a preset name or a non-empty list of intervals")
    return out


def validate_case(case: dict) -> dict:
    """The complete case (defaults filled in) from a partial one; ValueError naming the first
    unknown section or key, or the first value of the wrong type or range."""
    if not isinstance(case, dict):
        raise ValueError("a case is a table of sections")
    out = copy.deepcopy(DEFAULT_CASE)
    for section, table in case.items():
        if section not in DEFAULT_CASE:
            raise ValueError(f"unknown section [{section}]; the sections are {list(DEFAULT_CASE)}")
        if not isinstance(table, dict):
            raise ValueError(f"[{section}] must be a table of keys")
        for key, value in table.items():
            if key not in DEFAULT_CASE[section]:
                raise ValueError(f"[{section}] has no key {key!r}; its keys are "
                                 f"{list(DEFAULT_CASE[section])}")
            out[section][key] = _check(section, key, value)
    if out["flow"]["mach"] < 0 or out["flow"]["mach"] >= 0.9:
        raise ValueError(f"[flow] mach must lie in [0, 0.9) (0: V over the sound speed at "
                         f"288.15 K), got {out['flow']['mach']!r}")
    if out["run"]["dt"] > out["run"]["duration"]:
        raise ValueError("[run] dt must not exceed [run] duration")
    return out


def load_case(path) -> dict:
    """Read and validate a TOML case file (ValueError naming the file or the key)."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    try:
        with open(path, "rb") as f:
            raw = tomllib.load(f)
    except OSError as e:
        raise ValueError(f"case file {path}: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"case file {path}: not valid TOML ({e})") from None
    return validate_case(raw)


def _voltage_signal(v, tc):
    from . import signals

    if v["kind"] == "constant":
        return v["value"]
    if v["kind"] == "step":
        return signals.step(v["value"], v["at"] * tc)
    # Only V^2 acts (the structure refuses V < 0): signals that change sign apply |V|.
    if v["kind"] == "harmonic":
        f = signals.harmonic(v["amplitude"], tc, v["strouhal"], v["mean"])
    else:
        f = signals.chirp(v["amplitude"], tc, v["strouhal_end"], v["duration"], v["reading"])
    return lambda t: abs(f(t))


def _largest_voltage(v):
    if v["kind"] in ("constant", "step"):
        return abs(v["value"])
    if v["kind"] == "harmonic":
        return abs(v["mean"]) + abs(v["amplitude"])
    return abs(v["amplitude"])


def structure_from_case(case: dict):
    """The structural model (``dewing.StructuralModel``) of a case's ``[membrane]`` section
    (the case is validated first): e.g. to rebuild a history's structure from its ``case``
    attribute."""
    import dewing

    import numpy as np

    case = validate_case(case)
    mem = case["membrane"]
    electrode = None if mem["electrode"] == "full" else mem["electrode"]
    if isinstance(electrode, list):
        spans = np.array(electrode) * mem["chord"]
        electrode = lambda x: np.any((x[:, None] >= spans[:, 0])  # noqa: E731
                                     & (x[:, None] <= spans[:, 1]), axis=1).astype(float)
    membrane = dewing.Membrane(chord=mem["chord"], thickness=mem["thickness"],
                               prestretch=mem["prestretch"], n_chord=mem["n_chord"],
                               supports=mem["supports"], prestretch_mode=mem["prestretch_mode"],
                               electrode=electrode, material=dewing.GentMaterial(**case["material"]))
    return dewing.StructuralModel(membrane)


def _resume_key(case: dict) -> str:
    """The case as its checkpoint records it: everything but the run's duration (a run may be
    extended by resuming it with a longer one)."""
    c = copy.deepcopy(case)
    c["run"].pop("duration", None)
    return json.dumps(c, sort_keys=True)


def model_from_case(case: dict):
    """The coupled model of a case (validated first), not yet started: ``dewing.CoupledModel``
    built from its ``[membrane]``, ``[flow]``, ``[mesh]`` and ``[coupling]`` sections.
    ValueError if its ``[voltage]`` reaches the membrane's slack voltage, before any flow work."""
    import dewing

    case = validate_case(case)
    mem, fl, cp = case["membrane"], case["flow"], case["coupling"]
    structure = structure_from_case(case)
    # Refused before any flow work: a voltage at which the unloaded membrane goes slack, found
    # by the structural model itself (any material, electrode layout and prestretch mode).
    v_top = _largest_voltage(case["voltage"])
    v_slack = structure.slack_voltage(v_max=v_top) if v_top > 0 else float("inf")
    if v_slack <= v_top:
        raise ValueError(f"[voltage] reaches {v_top:g} V, above the membrane's slack voltage "
                         f"{v_slack:.0f} V (StructuralModel.slack_voltage): the membrane would "
                         f"go slack")
    cond = dewing.FlowConditions(reynolds=fl["reynolds"], velocity=fl["velocity"],
                                 chord=mem["chord"], alpha_deg=fl["alpha_deg"],
                                 mach=fl["mach"] if fl["mach"] > 0 else None)
    ms = case["mesh"]
    overrides = {k: ms[k] for k in ("n_around", "n_across", "first_cell_height",
                                    "far_field_chords") if ms[k] > 0}
    if ms["first_cell_height"] < 0 or ms["far_field_chords"] < 0:
        raise ValueError("[mesh] first_cell_height and far_field_chords must be >= 0 (0: the preset's)")
    mesh = dewing.fsi.coupled_mesh(structure, ms["preset"], topology=ms["topology"], **overrides)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    flow = dewing.FlowSolver(mesh, cond, bcs, far_field_speed_ratio=fl["far_field_speed_ratio"])
    return dewing.CoupledModel(structure, flow, method=cp["method"], tolerance=cp["tolerance"],
                               max_sub_iterations=cp["max_sub_iterations"],
                               relaxation=cp["relaxation"], reuse_steps=cp["reuse_steps"])


def run_case(case: dict, output, *, progress=False, log=print) -> dict:
    """Run a validated case (``validate_case``) into the folder ``output``: the quasi-steady
    start, then the coupled run, checkpointed to ``run.ckpt`` (a second call resumes), the
    history in ``history.h5`` and a ``summary.json``."""
    import numpy as np

    import dewing

    from .io import atomic_write_json

    case = validate_case(case)
    model = model_from_case(case)
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    mem, fl, rn = case["membrane"], case["flow"], case["run"]
    flow = model.flow
    mesh = flow.mesh
    cond = flow.conditions
    tc = cond.convective_time
    t0 = _walltime.perf_counter()
    v = case["voltage"]
    v_start = _voltage_signal(v, tc)
    v0 = v_start(0.0) if callable(v_start) else v_start
    log(f"dewing run: {mesh.n_cells} cells, {mem['n_chord']} elements, quasi-steady start at "
        f"{v0:g} V")
    state = model.solve_quasi_steady(voltage=v0)
    log(f"  quasi-steady: cl {flow.coefficients()['cl']:.4f}, y/c "
        f"{state.max_deflection / mem['chord']:.4f} ({model.quasi_steady_iterations} iterations)")
    gust, g = None, case["gust"]
    if g["kind"] == "cosine":
        alpha = dewing.signals.gust(fl["alpha_deg"], g["delta_deg"], tc, g["strouhal"])
        gust = lambda t: alpha(t) - fl["alpha_deg"]  # noqa: E731
        if g["mode"] == "convected":
            model.enable_convected_gust(g["entry_chords"] * mem["chord"])
    hist = model.run(rn["duration"] * tc, rn["dt"] * tc, voltage=v_start, gust=gust,
                     gust_mode=g["mode"], metadata={"case": _resume_key(case)},
                     record_every=rn["record_every"], checkpoint=out / "run.ckpt",
                     checkpoint_every=rn["checkpoint_every"], progress=progress)
    hist.write(out / "history.h5", case=case)
    wall = _walltime.perf_counter() - t0
    summary = {"case": case, "cells": mesh.n_cells, "cl_final": float(hist.cl[-1]),
               "camber_final": float(hist.camber[-1, 0]), "x_camber_final": float(hist.camber[-1, 1]),
               "sub_iterations_mean": float(np.mean(hist.sub_iterations[1:])) if len(hist.cl) > 1 else 0.0,
               "wall_seconds": wall, "dewing_version": dewing.__version__}
    atomic_write_json(out / "summary.json", summary)
    log(f"  t* = {rn['duration']:g}: cl {summary['cl_final']:.4f}, y/c {summary['camber_final']:.4f}, "
        f"{summary['sub_iterations_mean']:.2f} sub-iterations a step, {wall:.0f} s; wrote "
        f"{out / 'history.h5'}")
    return summary


def main(argv=None):
    ap = argparse.ArgumentParser(prog="dewing", description="dewing command line")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a coupled case from a TOML file")
    r.add_argument("case", help="the case file (TOML); an empty file is the paper's reference case")
    r.add_argument("--out", default=None, help="output folder (default: next to the case, its name)")
    r.add_argument("--progress", action="store_true", help="a progress bar")
    sub.add_parser("default-case", help="print the default case as JSON")
    from .reproduce import add_arguments, run_from_arguments

    add_arguments(sub.add_parser("reproduce", help="the paper's chain, cached by stage "
                                 "(docs/reproduce.md)"))
    a = ap.parse_args(argv)
    if a.command == "reproduce":
        return run_from_arguments(a)
    if a.command == "default-case":
        print(json.dumps(DEFAULT_CASE, indent=2))
        return 0
    from .errors import DewingError

    try:
        case = load_case(a.case)
        out = a.out or str(Path(a.case).with_suffix(""))
        run_case(case, out, progress=a.progress)
    except ValueError as e:  # the case: fix it
        print(f"dewing run: {e}", file=sys.stderr)
        return 2
    except DewingError as e:  # the solve (ConvergenceError, InstabilityError): its message
        print(f"dewing run: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
