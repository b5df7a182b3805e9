"""What the one-thread contexts of a fit cost, and whether threads could share a fit's work.

Run on demand:  python benchmarks/thread_limits.py [--fits 20] [--entries 200]

Three tables:

* the time to enter and leave a one-thread BLAS context with
  ``threadpoolctl.threadpool_limits`` (which finds the thread pools anew each time) and
  with :func:`cclearn._threads.single_threaded_blas` (one ``ThreadpoolController``, made
  once), median over ``--entries``;
* the toy system's fit (150 points, 16 basis functions, seeds 0 … ``--fits`` − 1): how
  many such contexts one fit enters, and its median time with the contexts made either
  way (alternating, in this process);
* on the three-link arm's sizes (2,500 rows, 200 parameters), one BLAS thread: the time
  of 2 × k calls in one thread against k calls in each of two threads, for SciPy's
  ``dsyrk`` and ``dpotrf`` (the calls a fit makes) and NumPy's ``A.T @ A``. A ratio near 1
  means the call holds the GIL, so threads inside a fit would not run it in parallel.
  Below it: whether NumPy's product has ``dsyrk``'s bits.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.linalg.blas import dsyrk
from scipy.linalg.lapack import dpotrf
from threadpoolctl import threadpool_limits

import cclearn._threads as threads
from cclearn import ProjectionLearner
from cclearn.systems import make_toy


class _Rescanning:
    """Stands in for the shared controller: each ``limit`` is a ``threadpool_limits``,
    which scans the loaded libraries again (what every fit did before)."""

    def limit(self, limits, user_api):
        return threadpool_limits(limits=limits, user_api=user_api)


def _entry_seconds(context, entries: int) -> float:
    times = []
    for _ in range(entries):
        started = time.perf_counter()
        with context():
            pass
        times.append(time.perf_counter() - started)
    return float(np.median(times))


def _toy_fits(n_fits: int) -> tuple[int, dict[str, float]]:
    shared = threads._pools
    counted = [0]

    def counting():
        counted[0] += 1
        return shared()

    data = [make_toy(150, "limit_cycle", random_state=seed) for seed in range(n_fits)]
    ProjectionLearner(n_basis=16, random_state=0).fit(data[0].X, data[0].U)  # warm up
    threads._pools = counting
    ProjectionLearner(n_basis=16, random_state=0).fit(data[0].X, data[0].U)
    entries = counted[0]
    rescanning = _Rescanning()
    times: dict[str, list[float]] = {"one controller": [], "threadpool_limits": []}
    try:
        for seed, fit_data in enumerate(data):
            for label in times:
                threads._pools = shared if label == "one controller" else (lambda: rescanning)
                started = time.perf_counter()
                ProjectionLearner(n_basis=16, random_state=seed).fit(fit_data.X, fit_data.U)
                times[label].append(time.perf_counter() - started)
    finally:
        threads._pools = shared
    return entries, {label: float(np.median(values)) for label, values in times.items()}


def _thread_ratio(work, calls: int) -> float:
    """Seconds of 2·calls in one thread over those of calls in each of two threads."""
    started = time.perf_counter()
    for _ in range(2 * calls):
        work()
    serial = time.perf_counter() - started
    with ThreadPoolExecutor(2) as pool:
        started = time.perf_counter()
        list(pool.map(lambda _: [work() for _ in range(calls)], range(2)))
        parallel = time.perf_counter() - started
    return serial / parallel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fits", type=int, default=20)
    parser.add_argument("--entries", type=int, default=200)
    args = parser.parse_args()

    def old():
        return threadpool_limits(limits=1, user_api="blas")

    print("| one-thread BLAS context | ms to enter and leave |")
    print("|---|---|")
    print(f"| threadpool_limits | {1e3 * _entry_seconds(old, args.entries):.2f} |")
    new_ms = 1e3 * _entry_seconds(threads.single_threaded_blas, args.entries)
    print(f"| cclearn._threads.single_threaded_blas | {new_ms:.3f} |")

    entries, medians = _toy_fits(args.fits)
    print(f"\nToy fit: {entries} one-thread contexts per fit; median of {args.fits} fits.\n")
    print("| contexts made by | median s |")
    print("|---|---|")
    for label, seconds in medians.items():
        print(f"| {label} | {seconds:.4f} |")

    rng = np.random.default_rng(0)
    rows = rng.standard_normal((2500, 200))
    gram = rows.T @ rows + np.eye(200)
    work = {
        "scipy dsyrk (2,500 × 200)": (lambda: dsyrk(1.0, rows.T, trans=0), 25),
        "scipy dpotrf (200 × 200)": (lambda: dpotrf(gram, lower=1, clean=0), 300),
        "numpy rows.T @ rows": (lambda: rows.T @ rows, 25),
    }
    print("\n| call (one BLAS thread) | one thread ÷ two threads |")
    print("|---|---|")
    with threads.single_threaded_blas():
        for label, (call, calls) in work.items():
            print(f"| {label} | {_thread_ratio(call, calls):.2f} |")
        same = {}
        for shape in ((2500, 200), (2000, 300), (500, 60)):  # the last two: step 1's sizes
            other = rng.standard_normal(shape)
            upper = np.triu(dsyrk(1.0, other.T, trans=0))
            same[shape] = np.array_equal(upper, np.triu(other.T @ other))
    print("\nNumPy's rows.T @ rows equals dsyrk's upper triangle bit for bit:")
    for (n, p), equal in same.items():
        print(f"  rows {n} x {p}: {equal}")


if __name__ == "__main__":
    main()
