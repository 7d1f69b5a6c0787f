"""The paper's chain from one call (docs/reproduce.md): the full-order training runs, the ROMs
and the amplitude study, the PID and LQG designs, the closed-loop full-order runs and a report,
each stage cached; the full-order runs as tasks on Dask.

    from dewing.reproduce import reproduce
    results = reproduce("quick", "reproduce-quick")
    results.summary["comparisons"]

The command line: ``dewing reproduce --preset quick --out DIR``.
"""

from .presets import PRESETS, PUBLIC_PRESETS, Preset
from .pipeline import STAGES, Results, code_version, reproduce

__all__ = ["PRESETS", "PUBLIC_PRESETS", "Preset", "STAGES", "Results", "code_version", "reproduce",
           "main"]


def main(argv=None, prog="dewing reproduce"):
    """``dewing reproduce``: the command line of :func:`reproduce` (exit status 2 and a message
    on bad input)."""
    import argparse

    ap = argparse.ArgumentParser(prog=prog, description="run the paper's chain, cached by stage")
    add_arguments(ap)
    a = ap.parse_args(argv)
    return run_from_arguments(a, prog)


def add_arguments(ap):
    ap.add_argument("--preset", default="quick",
                    help=f"one of {list(PUBLIC_PRESETS)} (and 'tiny', the tests'); default quick")
    ap.add_argument("--out", default=None, help="output folder (default reproduce-PRESET)")
    ap.add_argument("--case", default=None,
                    help="a TOML case applied over the preset's settings of every run")
    ap.add_argument("--only", default=None, help=f"run just this stage: one of {list(STAGES)}")
    ap.add_argument("--force", action="append", default=None,
                    help="rerun this stage from scratch and the stages after it (repeatable)")
    ap.add_argument("--scheduler", default=None, help="address of a Dask scheduler to use")
    ap.add_argument("--workers", type=int, default=None,
                    help="workers of the local Dask cluster (default cores / threads; 0: no Dask)")
    ap.add_argument("--threads", type=int, default=1, help="threads of each full-order run")
    ap.add_argument("--progress", action="store_true", help="a progress bar of the campaigns")


def run_from_arguments(a, prog="dewing reproduce"):
    import sys

    try:
        res = reproduce(a.preset, a.out, case=a.case, only=a.only, force=a.force,
                        scheduler=a.scheduler, workers=a.workers, threads_per_worker=a.threads,
                        progress=a.progress)
    except ValueError as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    if res.html.exists():
        print(f"report: {res.html}")
    return 0
