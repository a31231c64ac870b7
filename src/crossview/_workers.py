"""One long-lived helper thread per purpose, for numba kernels that release the GIL.

The machines crossview runs on often have two cores: the calling thread does one half of a
job and hands the other to its purpose's worker (`worker("trace").submit(...)`). A forked
child has the pool objects but not their threads, so it starts its own.
"""

from __future__ import annotations

import functools
import os
from concurrent.futures import ThreadPoolExecutor

__all__ = ["worker"]


@functools.lru_cache(maxsize=None)
def worker(purpose: str) -> ThreadPoolExecutor:
    """The single-thread pool for ``purpose`` (made on first use)."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"crossview-{purpose}")


os.register_at_fork(after_in_child=worker.cache_clear)
