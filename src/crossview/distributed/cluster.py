"""A Dask client for a command: a local cluster of worker processes, or an existing
scheduler."""

from __future__ import annotations

import contextlib
import logging
import os

from ..errors import InputError

__all__ = ["client_for"]


@contextlib.contextmanager
def client_for(workers: int | None = None, scheduler: str | None = None):
    """A ``distributed.Client`` on a LocalCluster of ``workers`` processes (one thread
    each), or on the scheduler at ``scheduler``; closed (and the local cluster stopped) on
    exit."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError("--workers / --scheduler: Dask distributed is not installed "
                         "(pip install 'dask[distributed]')") from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler: cannot reach {scheduler!r} ({exc})") from None
        with client:
            yield client
        return
    if not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"--workers: expected a positive number of worker processes, got {workers!r}")
    import dask

    # Dask starts its workers with MALLOC_TRIM_THRESHOLD_ set, which also fixes glibc's mmap
    # threshold: every scan-sized temporary of the extraction is then a fresh mapping, its
    # pages faulted in and zeroed anew (a 4 Mpx scan's preparation took 0.74 s on a worker
    # against 0.64 s without it). A worker here holds a scan at a time, so its heap stays small.
    environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
               if k != "MALLOC_TRIM_THRESHOLD_"}
    # Workers that take every core between them each run the extraction's helper halves on
    # their own thread (crossview._workers): a helper thread per worker only competes for the
    # same cores with the other workers and the scheduler.
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if workers >= cores:
        environ["CROSSVIEW_THREADS"] = "1"
    # (A local cluster's nannies live in this process and write their workers' variables into
    # its os.environ before each spawn, where they would stay: put back as they were.)
    before = {k: os.environ.get(k) for k in environ}
    try:
        # Its processes' own logs stay quiet: what fails reaches the client as the task's
        # exception (a damaged scan: one line naming the file), not as a worker's traceback
        # on the command's stderr before it.
        # A local cluster here has no dashboard, so its workers do not sample their own stacks
        # every 10 ms for its profile page (5% of the 40-scan campaign's time on two cores),
        # and its processes check their event loops' health every second instead of every
        # 20 ms (an idle cluster of two workers took 1.5 s of CPU in 15 s, 0.8 s so), their
        # memory every second instead of every 100 ms (a worker holds a scan at a time) and
        # the system's load, for a dashboard, every 2 s instead of 0.5 s (idle: 0.47 -> 0.18 s
        # of CPU in 10 s; the scheduler's share of the two cores in a campaign's run).
        # Its scheduler hands out the reads as they are submitted, not one at a time as each
        # worker frees its thread (Dask's queuing of root tasks, there to keep workers from
        # loading too much at once; the fusion's own read-ahead bound does that here): a worker
        # no longer waits for the scheduler between two reads (the 40-station campaign on 2
        # workers, medians of 8 interleaved runs 10.1 -> 9.8 s).
        with dask.config.set({"distributed.nanny.pre-spawn-environ": environ,
                              "distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                              "distributed.worker.memory.monitor-interval": "1s",
                              "distributed.admin.system-monitor.interval": "2s",
                              "distributed.scheduler.worker-saturation": float("inf")}), \
                LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                             silence_logs=logging.CRITICAL) as cluster, \
                Client(cluster) as client:
            _restore(before)
            yield client
    finally:
        _restore(before)


def _restore(values: dict) -> None:
    for k, v in values.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
