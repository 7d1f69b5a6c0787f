"""Parallel efficiency of a campaign of independent full-order runs on Dask, 1 -> N workers.

    python benchmarks/bench_campaign.py [--tasks 4] [--workers 2] [--t-star 2] [--repeats 3]

Each task is the same short coupled run (the quick preset's case: coarse mesh, 40 elements,
dt* 0.02, a 250 V chirp over ``--t-star`` c/V) in a fresh folder, one thread per task
(OMP_NUM_THREADS=1 on every worker). The campaign runs on a LocalCluster of 1 and of N workers,
one cluster alive at a time, started and warmed before the clock starts (its start-up is
reported apart); the efficiency is
T(1) / (N T(N)), the median of ``--repeats`` pairs measured alternately. On a machine that
others load, the CPU share each campaign got (``cpu_fraction``) and the tasks' CPU-time ratio
(``efficiency_cpu``: whether two runs side by side slow each other's work) are reported too,
with the CPU time of each task's own thread against its worker process's (the difference is
Dask's background threads in the worker) and the CPU time of this process (the scheduler, the
nannies and the client). ``--dask-config dask`` runs the clusters with Dask's own settings
instead of dewing's quiet workers (``campaign.QUIET_WORKERS``); ``both`` alternates the two.
Results: benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import tempfile
import time

from dewing.reproduce import PRESETS
from dewing.reproduce.campaign import Task, _local_cluster, run_tasks
from dewing.reproduce.pipeline import base_case, training_runs
from dewing.reproduce.tasks import train_task


def timed_train_task(**kwargs):
    """train_task with the CPU time of the thread that ran it (pickled by value: __main__)."""
    th0 = time.thread_time()
    r = train_task(**kwargs)
    return dict(r, thread_cpu_seconds=time.thread_time() - th0)


def campaign_seconds(client, case, n_tasks, root):
    tasks = [Task(f"run{i}", timed_train_task, {"case": case, "key": f"bench-{i}",
                                                "workdir": os.path.join(root, f"run{i}")})
             for i in range(n_tasks)]
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_tasks(tasks, client=client, log=lambda *a: None)
    wall, here = time.perf_counter() - t0, time.process_time() - c0
    assert all(r["status"] == "done" for r in res.values()), res
    return wall, here, [[r[k] for r in res.values()]
                        for k in ("wall_seconds", "cpu_seconds", "thread_cpu_seconds")]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--t-star", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dask-config", choices=("quiet", "dask", "both"), default="quiet")
    a = ap.parse_args(argv)
    from distributed import Client

    preset = PRESETS["quick"]
    case = training_runs(preset, base_case(preset))["chirp_V0250"]
    case["run"]["duration"] = a.t_star
    case["voltage"]["duration"] = a.t_star
    configs = {"quiet": None, "dask": {}}  # run_tasks's dask_config
    names = list(configs) if a.dask_config == "both" else [a.dask_config]
    runs = [(cfg, n) for cfg in names for n in (1, a.workers)]
    rec = {r: {"wall": [], "here": [], "task_wall": [], "task_cpu": [], "task_thread": [],
               "startup": []} for r in runs}
    for _ in range(a.repeats):
        for r in runs:
            # One cluster alive at a time (an idle cluster's workers and nannies would tick
            # beside the measured one), started and warmed (its workers import the model) apart.
            t0 = time.perf_counter()
            cluster = _local_cluster(r[1], 1, configs[r[0]])
            client = Client(cluster)
            client.run(importlib.import_module, "dewing.case")
            rec[r]["startup"].append(time.perf_counter() - t0)
            try:
                with tempfile.TemporaryDirectory(prefix="dewing_bench_campaign_") as root:
                    w, here, (tw, tc, tt) = campaign_seconds(client, case, a.tasks, root)
            finally:
                client.close()
                cluster.close()
            for k, v in (("wall", [w]), ("here", [here]), ("task_wall", tw),
                         ("task_cpu", tc), ("task_thread", tt)):
                rec[r][k] += v
    med = statistics.median
    res = {"tasks": a.tasks, "workers": a.workers, "t_star": a.t_star, "repeats": a.repeats,
           "load_average": os.getloadavg()}
    for cfg in names:
        one, many = rec[cfg, 1], rec[cfg, a.workers]
        out = {}
        for n, d in ((1, one), (a.workers, many)):
            out[f"wall_seconds_{n}"] = d["wall"]
            out[f"cluster_startup_seconds_{n}"] = d["startup"]
            out[f"median_task_seconds_{n}"] = med(d["task_wall"])
            out[f"median_task_cpu_seconds_{n}"] = med(d["task_cpu"])
            # the worker's own background threads (the task's process CPU less its thread's)
            out[f"median_worker_background_cpu_seconds_{n}"] = med(
                c - t for c, t in zip(d["task_cpu"], d["task_thread"]))
            # this process: the scheduler, the nannies, the client, per campaign
            out[f"median_scheduler_nanny_cpu_seconds_{n}"] = med(d["here"])
            # the share of its cores the campaign got (1: the cores were its own)
            out[f"cpu_fraction_{n}"] = [
                sum(d["task_cpu"][i * a.tasks:(i + 1) * a.tasks]) / (n * w)
                for i, w in enumerate(d["wall"])]
        t1, tn = med(one["wall"]), med(many["wall"])
        out["speedup"] = t1 / tn
        out["efficiency"] = t1 / (a.workers * tn)
        # a task's CPU time alone against beside another (1: the workers do not slow each
        # other's work: memory bandwidth, caches)
        out["efficiency_cpu"] = med(one["task_thread"]) / med(many["task_thread"])
        res[cfg] = out
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
