"""One long-lived helper thread per purpose, for numba kernels that release the GIL.

The machines crossview runs on often have two cores: the calling thread does one half of a
job and hands the other to its purpose's worker (`worker("trace").submit(...)`). A forked
child has the pool objects but not their threads, so it starts its own.

``CROSSVIEW_THREADS=1`` (set by ``crossview model --workers N`` for its local worker
processes when N of them take every core) runs the handed-over halves on the calling thread
instead: the results are the same, and processes that already fill the cores do not each
add a thread competing for them.
"""

from __future__ import annotations

import functools
import os
from concurrent.futures import Future, ThreadPoolExecutor

__all__ = ["worker"]


@functools.lru_cache(maxsize=None)
def worker(purpose: str):
    """The single-thread pool for ``purpose`` (made on first use), or an executor running
    each job as it is submitted when ``CROSSVIEW_THREADS`` is 1."""
    if os.environ.get("CROSSVIEW_THREADS", "").strip() == "1":
        return _Inline()
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"crossview-{purpose}")


class _Inline:
    """An executor of no threads: ``submit`` runs the job and returns its finished future."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        f = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # (as a pool's future holds it, raised by result())
            f.set_exception(exc)
        return f


os.register_at_fork(after_in_child=worker.cache_clear)
