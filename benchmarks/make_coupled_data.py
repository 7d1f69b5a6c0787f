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

HERE = Path(__file__).resolve().parent
CASES = ["chirp_V0250_coarse", "harmonic_V250_St008_coarse", "harmonic_V250_St008_half_coarse",
         "chirp_V0150_coarse", "chirp_V0500_coarse"]


def _commit():
    try:
        rev = subprocess.run(["git", "-C", str(HERE), "rev-parse", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(HERE), "status", "--porcelain", "--", "cpp",
                                "python", "bindings"], capture_output=True, text=True).stdout
        return rev + (" (+ uncommitted changes)" if dirty.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("names", nargs="*", default=CASES)
    ap.add_argument("--out", default="/work/shared-data")
    ap.add_argument("--work", default="/tmp/dewing_coupled_data")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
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
        else:
            tmp = out / f".{name}.h5.tmp"
            shutil.copyfile(work / "history.h5", tmp)
            os.replace(tmp, out / f"{name}.h5")
            rec = {"name": name, "file": f"{name}.h5", "wall_seconds": round(time.perf_counter() - t0, 1),
                   "sub_iterations_mean": round(s["sub_iterations_mean"], 3),
                   "cl_final": s["cl_final"], "cells": s["cells"]}
        rec.update({"commit": _commit(), "case_file": f"benchmarks/cases/{name}.toml",
                    "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
        with open(log_path, "a") as f:
            f.write(json.dumps(rec) + "\n")
        print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
