"""One-thread contexts for BLAS and OpenMP, without rescanning the process each time.

``threadpoolctl.threadpool_limits`` finds the thread pools anew on every entry by reading
the process's loaded libraries (``/proc/self/maps`` on Linux), and a fit enters such a
context seven times: ``python benchmarks/thread_limits.py`` measured 3.0 ms an entry
against 0.015 ms here, and the toy system's fit at 0.116 s against 0.090 s. A
:class:`threadpoolctl.ThreadpoolController` made once does that scan once; its ``limit``
sets and restores the same pools.

:func:`thread_map` runs independent parts of one fit (step 1's fold paths, the screening
of starts) in threads: the BLAS and LAPACK calls they spend their time in release the GIL
(:mod:`cclearn._lapack`, NumPy's), and each part keeps one BLAS thread, so the result is
the same, bit for bit, for every number of threads.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from joblib import cpu_count
from threadpoolctl import ThreadpoolController

__all__ = ["single_threaded", "single_threaded_blas", "thread_count", "thread_map"]

_Item = TypeVar("_Item")
_Result = TypeVar("_Result")

_controller: ThreadpoolController | None = None


def _pools() -> ThreadpoolController:
    """The thread pools of the libraries loaded when first asked (NumPy's and SciPy's BLAS,
    and OpenMP once scikit-learn is imported: :mod:`cclearn` imports all three before any
    fit runs)."""
    global _controller
    if _controller is None:
        _controller = ThreadpoolController()
    return _controller


def single_threaded(user_api: str | None = None):
    """Context in which the pools of ``user_api`` ("blas", "openmp", or None for all) use
    one thread; the previous limits are restored on exit."""
    return _pools().limit(limits=1, user_api=user_api)


def single_threaded_blas():
    """Context in which BLAS uses one thread.

    The systems solved here are small (a few hundred unknowns); on a 2-core machine,
    waking BLAS threads for each of them made a constraint fit 4x slower (13.8 s against
    3.5 s on the three-link-arm benchmark). Parallelism belongs to the trials, or to
    independent parts of one fit (:func:`thread_map`), each with one BLAS thread.
    """
    return single_threaded("blas")


def thread_count(n_jobs: int | None) -> int:
    """Threads meant by ``n_jobs`` (see :func:`thread_map`), at least 1."""
    if n_jobs is None:
        return 1
    if n_jobs < 0:
        return max(1, cpu_count() + 1 + n_jobs)
    return n_jobs


def thread_map(
    function: Callable[[_Item], _Result], items: Iterable[_Item], n_jobs: int | None
) -> list[_Result]:
    """``[function(item) for item in items]``, in up to ``n_jobs`` threads.

    ``n_jobs`` counts as in scikit-learn: None and 1 are one thread, −1 every CPU this
    process may use (:func:`joblib.cpu_count`, which respects CPU affinity and container
    limits), −2 all but one, and so on. The threads are local whatever joblib backend is
    active (a Dask cluster's cores are not this process's). With one thread, or one item,
    no pool is started. The results are in the order of ``items``; the first exception
    raised by ``function`` is raised here.

    ``function`` must not share mutable state between items, nor draw random numbers
    (draw them before, in order, so that the result does not depend on the threads).
    """
    items = list(items)
    workers = min(len(items), thread_count(n_jobs))
    if workers <= 1:
        return [function(item) for item in items]
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="cclearn") as pool:
        return list(pool.map(function, items))
