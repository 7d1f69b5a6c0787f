"""Parallel efficiency of a campaign of independent full-order runs on Dask, 1 -> N workers.

    python benchmarks/bench_campaign.py [--tasks 4] [--workers 2] [--t-star 2] [--repeats 3]

Each task is the same short coupled run (the quick preset's case: coarse mesh, 40 elements,
dt* 0.02, a 250 V chirp over ``--t-star`` c/V) in a fresh folder, one thread per task
(OMP_NUM_THREADS=1 on every worker). The campaign runs on a LocalCluster of 1 and of N workers
started beforehand (the cluster's start-up is reported apart); the efficiency is
T(1) / (N T(N)), the median of ``--repeats`` pairs measured alternately. On a machine that
others load, the CPU share each campaign got (``cpu_fraction``) and the tasks' CPU-time ratio
(``efficiency_cpu``: whether two runs side by side slow each other's work) are reported too.
Results: benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time

from dewing.reproduce import PRESETS
from dewing.reproduce.campaign import Task, _local_cluster, run_tasks
from dewing.reproduce.pipeline import base_case, training_runs
from dewing.reproduce.tasks import train_task


def campaign_seconds(client, case, n_tasks, root):
    tasks = [Task(f"run{i}", train_task, {"case": case, "workdir": os.path.join(root, f"run{i}"),
                                          "key": f"bench-{i}"}) for i in range(n_tasks)]
    t0 = time.perf_counter()
    res = run_tasks(tasks, client=client, log=lambda *a: None)
    wall = time.perf_counter() - t0
    assert all(r["status"] == "done" for r in res.values()), res
    return wall, [r["wall_seconds"] for r in res.values()], [r["cpu_seconds"] for r in res.values()]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--t-star", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    from distributed import Client

    preset = PRESETS["quick"]
    case = training_runs(preset, base_case(preset))["chirp_V0250"]
    case["run"]["duration"] = a.t_star
    case["voltage"]["duration"] = a.t_star
    clients = {}
    startup = {}
    for n in (1, a.workers):
        t0 = time.perf_counter()
        cluster = _local_cluster(n, 1)
        clients[n] = (Client(cluster), cluster)
        startup[n] = time.perf_counter() - t0
    walls = {1: [], a.workers: []}
    task_walls = {1: [], a.workers: []}
    task_cpu = {1: [], a.workers: []}
    cpu_fraction = {1: [], a.workers: []}
    try:
        for _ in range(a.repeats):
            for n in (1, a.workers):
                with tempfile.TemporaryDirectory(prefix="dewing_bench_campaign_") as root:
                    w, tw, tc = campaign_seconds(clients[n][0], case, a.tasks, root)
                walls[n].append(w)
                task_walls[n] += tw
                task_cpu[n] += tc
                cpu_fraction[n].append(sum(tc) / (n * w))
    finally:
        for c, cl in clients.values():
            c.close()
            cl.close()
    t1, tn = statistics.median(walls[1]), statistics.median(walls[a.workers])
    res = {"tasks": a.tasks, "workers": a.workers, "t_star": a.t_star, "repeats": a.repeats,
           "wall_seconds_1": walls[1], f"wall_seconds_{a.workers}": walls[a.workers],
           "median_task_seconds_1": statistics.median(task_walls[1]),
           f"median_task_seconds_{a.workers}": statistics.median(task_walls[a.workers]),
           "median_task_cpu_seconds_1": statistics.median(task_cpu[1]),
           f"median_task_cpu_seconds_{a.workers}": statistics.median(task_cpu[a.workers]),
           # the share of its cores the campaign got (1: the cores were its own)
           "cpu_fraction_1": cpu_fraction[1], f"cpu_fraction_{a.workers}": cpu_fraction[a.workers],
           "cluster_startup_seconds": startup, "speedup": t1 / tn,
           "efficiency": t1 / (a.workers * tn),
           # a task's CPU time alone against beside another (1: the workers do not slow each
           # other's work: memory bandwidth, caches)
           "efficiency_cpu": statistics.median(task_cpu[1]) / statistics.median(task_cpu[a.workers]),
           "load_average": os.getloadavg()}
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
