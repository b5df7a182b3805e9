"""The 2,500-point three-link-arm fit in one thread and in two, alternated in one process.

Run on demand:  python benchmarks/fit_threads.py [--seeds 0 1 2 3] [--rounds 3] [--jobs 2]

``ProjectionLearner(n_basis=100, random_state=seed, n_jobs=j)`` on
``make_arm("xz", n_trajectories=50, random_state=seed)`` (the "arm" case of
``bench_fit.py``), for j = 1 and ``--jobs``, one right after the other, ``--rounds`` times
per seed: the host is shared, so only times taken side by side compare. Prints a
Markdown table per seed (median seconds of each setting, their ratio, and whether the two
models predict Ñ(x) bit for bit alike) and the medians over all fits; below it, the same
for step 1 (``NullSpaceComponent``) alone, where the fold paths run in parallel.

Also times SciPy's ``dsyrk`` wrapper against :mod:`cclearn._lapack`'s ``syrk_upper`` (the
same routine, called without the GIL) in one thread and in two, on the rows of step 1's
Gauss–Newton matrix (2,000 × 300).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np


def _timed(fit) -> tuple[float, object]:
    start = time.perf_counter()
    model = fit()
    return time.perf_counter() - start, model


def _syrk_ratios(repeats: int = 40) -> list[tuple[str, float, float]]:
    """(call, seconds for ``repeats`` calls in one thread, in two threads)."""
    from scipy.linalg.blas import dsyrk

    from cclearn._lapack import syrk_upper

    rows = np.random.default_rng(0).standard_normal((2000, 300))
    calls = {
        "scipy.linalg.blas.dsyrk": lambda: dsyrk(
            1.0, rows.T, trans=0, c=np.zeros((300, 300), order="F"), overwrite_c=1
        ),
        "cclearn._lapack.syrk_upper": lambda: syrk_upper(rows),
    }
    out = []
    for name, call in calls.items():
        start = time.perf_counter()
        for _ in range(repeats):
            call()
        one = time.perf_counter() - start
        with ThreadPoolExecutor(2) as pool:
            start = time.perf_counter()
            list(pool.map(lambda _, call=call: call(), range(repeats)))
            two = time.perf_counter() - start
        out.append((name, one, two))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()

    from cclearn import NullSpaceComponent, ProjectionLearner
    from cclearn._threads import single_threaded_blas
    from cclearn.systems import make_arm

    settings = (1, args.jobs)
    tables = {"ProjectionLearner (whole fit)": {}, "NullSpaceComponent (step 1)": {}}
    for seed in args.seeds:
        data = make_arm("xz", n_trajectories=50, random_state=seed)
        fits = {
            "ProjectionLearner (whole fit)": lambda j, d=data, s=seed: ProjectionLearner(
                n_basis=100, random_state=s, n_jobs=j
            ).fit(d.X, d.U),
            "NullSpaceComponent (step 1)": lambda j, d=data, s=seed: NullSpaceComponent(
                100, random_state=s, n_jobs=j
            ).fit(d.X, d.U),
        }
        for label, fit in fits.items():
            times = {j: [] for j in settings}
            outputs = {}
            for _ in range(args.rounds):
                for j in settings:
                    seconds, model = _timed(lambda j=j, fit=fit: fit(j))
                    times[j].append(seconds)
                    outputs[j] = (
                        model.predict_projection(data.X)
                        if hasattr(model, "predict_projection")
                        else model.predict(data.X)
                    )
            same = np.array_equal(outputs[settings[0]], outputs[settings[1]])
            tables[label][seed] = (times, same)

    for label, rows in tables.items():
        print(f"\n{label}, {args.rounds} rounds per seed, n_jobs 1 against {args.jobs}:\n")
        print(f"| seed | n_jobs=1 median s | n_jobs={args.jobs} median s | ratio | same model |")
        print("|---|---|---|---|---|")
        for seed, (times, same) in rows.items():
            one, many = np.median(times[1]), np.median(times[args.jobs])
            print(f"| {seed} | {one:.3f} | {many:.3f} | {one / many:.2f} | {same} |")
        every_one = [t for times, _ in rows.values() for t in times[1]]
        every_many = [t for times, _ in rows.values() for t in times[args.jobs]]
        print(
            f"| all | {np.median(every_one):.3f} | {np.median(every_many):.3f} | "
            f"{np.median(every_one) / np.median(every_many):.2f} | "
            f"{all(same for _, same in rows.values())} |"
        )

    print("\nsyrk of the 2,000 x 300 rows of step 1's Gauss-Newton matrix, 40 calls:\n")
    print("| call | one thread s | two threads s | speed-up |")
    print("|---|---|---|---|")
    with single_threaded_blas():
        for name, one, two in _syrk_ratios():
            print(f"| {name} | {one:.3f} | {two:.3f} | {one / two:.2f} |")


if __name__ == "__main__":
    main()
