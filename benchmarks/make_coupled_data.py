"""The coupled training and validation data of the ROM study (issue 9, docs/rom.md): runs the
case files of benchmarks/cases/ one after the other (``dewing run``'s ``run_case``) and copies
each history atomically to the data folder as soon as it is done, with a README.txt (case, code
commit, wall time, sub-iterations). COARSE-mesh data: not the converged mesh (issues 8 and 11).

    OMP_NUM_THREADS=1 python benchmarks/make_coupled_data.py [--out /work/shared-data] [NAME ...]

NAME: case names without .toml (default: all five, the 250 V chirp first).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import time
from pathlib import Path

from dewing.case import load_case, run_case
from dewing.reproduce.tasks import partial_history as _partial  # moved to the package

HERE = Path(__file__).resolve().parent
CASES = ["chirp_V0250_coarse", "harmonic_V250_St008_coarse", "harmonic_V250_St008_half_coarse",
         "chirp_V0150_coarse", "chirp_V0350_coarse", "chirp_V0450_coarse"]  # the order (500 V: docs/rom.md)


def _commit():
    try:
        rev = subprocess.run(["git", "-C", str(HERE), "rev-parse", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(HERE), "status", "--porcelain", "--", "cpp",
                                "python", "bindings"], capture_output=True, text=True).stdout
        return rev + (" (+ uncommitted changes)" if dirty.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


README_HEAD = """Coupled full-order histories of dewing (issue 9), written by benchmarks/make_coupled_data.py.

COARSE-MESH DATA: the "coarse" coupled mesh (2,400 cells, O-grid to 50 chords), 80 structural elements
(n_chord = 80, supports "end_faces"), dt* = 0.01, recorded every 0.02 c/V, IQN-ILS coupling to
1e-5 thicknesses. Not the converged mesh (that comes from issues 8 and 11). Re 2500,
1.445 m/s, alpha 4 deg, chord 0.03 m.

Files are dewing.fsi.CoupledHistory (read them with dewing.fsi.read_history(path)): time (s),
time_convective, cl, cd, cm, deflection / velocity / acceleration (n, 81) at the stations x (m),
voltage (V, applied as |V|: only V^2 acts), alpha_deg, sub_iterations, interface_residual and
station_force (n, 81): the fluid's vertical nodal force per station, N per metre of span (the
consistent load F dp of the pressure jump; dewing.rom.history_arrays turns it into dp), and in
files of the 2,400-cell runs also main's pressure_upper / pressure_lower / pressure_jump (Pa,
face pressures interpolated to the stations) and gust_deg. The case (TOML in
benchmarks/cases/NAME.toml) is the file's "case" attribute.

The folder /work/shared-data/v5/ holds the runs after the far-field fix of main c5ab0f2
(far_field_speed_ratio = 2: the growing oscillation that ended every earlier run between t* = 14
and 21 was the domain's acoustic mode, docs/fluid.md); the files one level up (/work/shared-data)
are the earlier, failed attempts (*_partial.h5, records to the last checkpoint) and are kept.

The chirps: V = V0 sin(2 pi St_v(t*) t*), St_v = 0.4 t* / 90 (read literally: Phi = V^2 reaches
St 1.6, the paper's "0 to 1.6"), T* = 90, V0 = 250, 150, 350 and 450 V. The paper's third
amplitude, 500 V, is above this membrane's slack voltage h sqrt(sigma0 / eps) = 475 V at prestretch
1.02 (the case check refuses it: the membrane would go slack); 450 V goes slack dynamically at
t* = 31.9, 350 V runs to the end (the third row, docs/rom.md). Fig. 5: V = 250 sin(2 pi 0.08 t*), T* = 60; Fig. 6: the same with
the half-chord electrode (elements whose centre lies in x < c/2).

Regenerate one: dewing run benchmarks/cases/NAME.toml --out DIR (DIR/history.h5).
NAME_partial.h5: the record of a failed run to its last checkpoint (see its "case" attribute).

Runs (one JSON line each, also in README.jsonl; "commit" is the code the run used):
"""


def write_readme(out):
    """README.txt of the data folder from its README.jsonl."""
    out = Path(out)
    lines = (out / "README.jsonl").read_text().splitlines() if (out / "README.jsonl").exists() else []
    tmp = out / ".README.txt.tmp"
    tmp.write_text(README_HEAD + "\n".join(lines) + "\n")
    os.replace(tmp, out / "README.txt")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("names", nargs="*", default=CASES)
    ap.add_argument("--out", default="/work/shared-data")
    ap.add_argument("--work", default="/tmp/dewing_coupled_data")
    ap.add_argument("--readme-only", action="store_true", help="rewrite README.txt and stop")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    commit = _commit()  # the code the runs use (loaded now)
    if a.readme_only:
        return write_readme(out)
    log_path = out / "README.jsonl"
    for name in a.names:
        case = load_case(HERE / "cases" / f"{name}.toml")
        work = Path(a.work) / name
        t0 = time.perf_counter()
        try:
            s = run_case(case, work)
        except Exception as e:  # reported and the next case run
            print(f"{name}: FAILED: {type(e).__name__}: {e}", flush=True)
            rec = {"name": name, "failed": f"{type(e).__name__}: {e}"}
            part = _partial(case, work / "run.ckpt", out / f"{name}_partial.h5", str(e))
            if part:
                rec["partial_file"], rec["partial_t_star"] = part
        else:
            tmp = out / f".{name}.h5.tmp"
            shutil.copyfile(work / "history.h5", tmp)
            os.replace(tmp, out / f"{name}.h5")
            rec = {"name": name, "file": f"{name}.h5", "wall_seconds": round(time.perf_counter() - t0, 1),
                   "sub_iterations_mean": round(s["sub_iterations_mean"], 3),
                   "cl_final": s["cl_final"], "cells": s["cells"],
                   "n_chord": case["membrane"]["n_chord"],
                   "coupling_tolerance": case["coupling"]["tolerance"]}
        rec.update({"commit": commit, "case_file": f"benchmarks/cases/{name}.toml",
                    "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
        with open(log_path, "a") as f:
            f.write(json.dumps(rec) + "\n")
        write_readme(out)
        print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
