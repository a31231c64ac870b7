"""A Dask client for a command: a local cluster of worker processes, or an existing
scheduler."""

from __future__ import annotations

import contextlib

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
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        yield client
