"""Campaigns of independent full-order runs on Dask (``dask.distributed``).

Each run is a task that checkpoints through the run loop into its own folder on a file system
the workers share; a task whose worker dies is taken again by the scheduler (Dask's
``allowed-failures``) and resumes from its last checkpoint, so the campaign's result is
unchanged (a resumed run equals an uninterrupted one bitwise, docs/architecture.md).

Threads: a task runs with the number of threads it is given (``threads_per_worker``): the
workers of a :class:`~distributed.LocalCluster` start with ``OMP_NUM_THREADS`` set to it, and the
task also limits the OpenMP pool with threadpoolctl (for workers of an existing cluster). The
default local cluster has ``cores // threads_per_worker`` workers, one task each at a time: the
cores are never oversubscribed.

Quiet workers: a worker's own background threads (Dask's statistical profiler sampling the
task's stack every 10 ms, the event-loop tick every 20 ms, the memory and system monitors)
took 0.3-0.6 CPU-seconds of a 10 s task; on a machine with one core per worker they run on the
core another task needs. The local cluster therefore starts with :data:`QUIET_WORKERS` (0.06 s
a task): no profiler (the dashboard's profile tab stays empty), 1 s ticks and monitors. Pass
``dask_config={}`` to :func:`run_tasks` for Dask's own settings; an existing cluster
(``scheduler=``) keeps its configuration.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

__all__ = ["Task", "run_tasks", "connect", "available_cores", "QUIET_WORKERS"]

#: The Dask configuration of the local cluster's workers (module docstring): the profiler off,
#: the event-loop tick and the memory and system monitors at 1 s instead of 20-500 ms.
QUIET_WORKERS = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "1s",
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
}


@dataclass
class Task:
    """A task: ``fn(**kwargs)`` run on a worker, its result a JSON-able dict. ``fn`` must be a
    module-level function (tasks are pickled by reference). ``cost``: its expected length (any
    unit): the longest tasks are started first, which shortens the campaign."""

    name: str
    fn: object
    kwargs: dict = field(default_factory=dict)
    cost: float = 0.0


def available_cores():
    """The cores this process may use (its CPU affinity)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _limited(fn, kwargs, threads):
    """Run ``fn(**kwargs)`` with at most ``threads`` OpenMP / BLAS threads."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # the environment variable set at the worker's start still holds
        return fn(**kwargs)
    with threadpool_limits(limits=threads):
        return fn(**kwargs)


def connect(address, timeout=10.0):
    """A ``distributed.Client`` of the scheduler at ``address``; ValueError naming the address
    if it cannot be reached within ``timeout`` seconds."""
    try:
        from distributed import Client
    except ImportError:
        raise ValueError("scheduler: dask.distributed is not installed (pip install "
                         "'dask[distributed]')") from None
    try:
        return Client(address, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError) as e:
        raise ValueError(f"scheduler: cannot reach the Dask scheduler at {address!r} within "
                         f"{timeout:g} s ({type(e).__name__}: {e})") from None


def _local_cluster(n_workers, threads, dask_config=None):
    """A LocalCluster of ``n_workers`` processes, one task each, ``threads`` OpenMP threads a
    task, configured with ``dask_config`` (None: :data:`QUIET_WORKERS`). The nannies hand the
    configuration to the workers they start, restarted ones included."""
    import logging

    import dask
    from distributed import LocalCluster

    env = {"OMP_NUM_THREADS": str(threads), "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    cfg = dict(QUIET_WORKERS if dask_config is None else dask_config)
    # The scheduler and the nannies (in this process) read it at their start; each nanny also
    # hands it, as dotted keys applied after its copy of the configuration, to every worker it
    # starts (its copy shares the nested dicts that ``config.set`` restores on exit).
    with dask.config.set(cfg):
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            dashboard_address=":0", silence_logs=logging.ERROR, env=env,
                            config=cfg)


def run_tasks(tasks, *, scheduler=None, client=None, workers=None, threads_per_worker=1,
              progress=False, log=print, dask_config=None):
    """Run ``tasks`` (a list of :class:`Task`) and return ``{name: result}``.

    ``client``: a ``distributed.Client`` to use; else ``scheduler``: the address of an existing
    cluster; else a LocalCluster of ``workers`` workers (default: as many as the tasks, at most
    ``cores // threads_per_worker``). ``workers=0`` runs the tasks one after the other in this
    process (no Dask). ``progress``: a tqdm bar. The dashboard link is logged. ``dask_config``:
    the local cluster's Dask configuration (None: :data:`QUIET_WORKERS`; ``{}``: Dask's own).
    """
    if threads_per_worker < 1 or int(threads_per_worker) != threads_per_worker:
        raise ValueError(f"threads_per_worker must be an integer >= 1, got {threads_per_worker!r}")
    if workers is not None and (workers < 0 or int(workers) != workers):
        raise ValueError(f"workers must be an integer >= 0, got {workers!r}")
    if dask_config is not None and not isinstance(dask_config, dict):
        raise TypeError(f"dask_config must be a dict of Dask settings or None, got "
                        f"{type(dask_config).__name__}")
    if not tasks:
        return {}
    names = [t.name for t in tasks]
    if len(set(names)) != len(names):
        raise ValueError("tasks: the names must be unique")
    from tqdm.auto import tqdm

    if client is None and scheduler is None and workers == 0:
        out = {}
        for t in tqdm(sorted(tasks, key=lambda t: -t.cost), disable=not progress, desc="campaign"):
            out[t.name] = _limited(t.fn, t.kwargs, threads_per_worker)
        return out
    cluster = own_client = None
    try:
        if client is None and scheduler is not None:
            client = own_client = connect(scheduler)
        elif client is None:
            n = workers or max(1, min(len(tasks), available_cores() // threads_per_worker))
            cluster = _local_cluster(n, threads_per_worker, dask_config)
            from distributed import Client

            client = own_client = Client(cluster)
        n_workers = len(client.scheduler_info().get("workers", {}))
        log(f"campaign: {len(tasks)} tasks on {n_workers} workers x {threads_per_worker} "
            f"thread(s); dashboard {client.dashboard_link}")
        from distributed import as_completed

        futures = {client.submit(_limited, t.fn, t.kwargs, threads_per_worker, pure=False,
                                 priority=t.cost, key=f"{t.name}-{os.getpid()}-{id(t)}"): t.name
                   for t in tasks}
        out = {}
        with tqdm(total=len(tasks), disable=not progress, desc="campaign") as bar:
            for fut in as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.update(1)
        return {n: out[n] for n in names}
    finally:
        if own_client is not None:
            own_client.close()
        if cluster is not None:
            cluster.close()
