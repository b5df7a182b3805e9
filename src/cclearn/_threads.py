"""One-thread contexts for BLAS and OpenMP, without rescanning the process each time.

``threadpoolctl.threadpool_limits`` finds the thread pools anew on every entry by reading
the process's loaded libraries (``/proc/self/maps`` on Linux), and a fit enters such a
context seven times: ``python benchmarks/thread_limits.py`` measured 3.0 ms an entry
against 0.015 ms here, and the toy system's fit at 0.116 s against 0.090 s. A
:class:`threadpoolctl.ThreadpoolController` made once does that scan once; its ``limit``
sets and restores the same pools.
"""

from __future__ import annotations

from threadpoolctl import ThreadpoolController

__all__ = ["single_threaded", "single_threaded_blas"]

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
    3.5 s on the three-link-arm benchmark). Parallelism belongs to the trials instead.
    """
    return single_threaded("blas")
