"""Time full ProjectionLearner fits at the sizes of the issue's speed targets, the
closed-form step 2 on the same arm data, and a PolicyLearner fit.

Run on demand:  python benchmarks/bench_fit.py [--repeats 5] [--skip-large] [--memory]

``--memory`` instead fits the arm once at 2,500, 10,000, 25,000, 50,000 and 100,000 points,
each in its own process, and prints the peak resident memory before and after the fit
(the fit's share, and that share per 10,000 points: memory linear in N keeps it level or
falling).

The ``-threads`` cases fit the same models with ``n_jobs=2`` (step 1's fold paths and the
screening of starts in two threads; ``benchmarks/fit_threads.py`` alternates the two
settings in one process and checks that the models are identical).

Prints a Markdown table: median and spread of wall-clock seconds over the repeats, and the
peak resident memory of the process after each case (the 100,000-point case runs in its own
process so that its memory is its own). Below it, the 2,500-point arm fit split into its
steps: step 1 (``NullSpaceComponent``, with the split of u into ũ_ns and ũ_ts), the paper's
step 2 (``ConstraintModel``) and the refinement, medians over the same runs, timed between
the INFO records that ``ProjectionLearner.fit`` logs as each step starts.
"""

from __future__ import annotations

import argparse
import json
import logging
import resource
import subprocess
import sys
import time

import numpy as np

CASES = {
    "toy": "toy system, 150 points, 2-D action, 16 basis functions",
    "arm": "three-link arm, 2,500 points, 3-D action, 100 basis functions",
    "arm-threads": "the same, in two threads (n_jobs=2: the same model)",
    "arm-closed": "the same, step 2 in closed form (method='closed_form')",
    "policy": "PolicyLearner on the arm's true u_ns, 2,500 points, 100 basis functions",
    "large": "three-link arm, 100,000 points, 3-D action, 100 basis functions",
    "large-threads": "the same, in two threads (n_jobs=2)",
}


# the records ProjectionLearner.fit logs as each step starts, by their first words
STEPS = {"step 1": "step 1", "step 2": "step 2", "refinement": "refinement"}


class _StepClock(logging.Handler):
    """Collects (step, time) at each INFO record of ``cclearn._projection``."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.marks: list[tuple[str, float]] = []

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        for prefix, step in STEPS.items():
            if message.startswith(prefix):
                self.marks.append((step, time.perf_counter()))


def _step_seconds(marks: list[tuple[str, float]], end: float) -> dict[str, float]:
    """Seconds from each step's record to the next one (the last: to ``end``)."""
    stops = [t for _, t in marks[1:]] + [end]
    return {step: stop - start for (step, start), stop in zip(marks, stops, strict=True)}


def _data(case: str, seed: int):
    from cclearn.systems import make_arm, make_toy

    if case == "toy":
        return make_toy(150, "limit_cycle", random_state=seed), 16
    if case in ("arm", "arm-threads", "arm-closed", "policy"):
        return make_arm("xz", n_trajectories=50, random_state=seed), 100
    return make_arm("xz", n_trajectories=2000, random_state=seed), 100


def run_case(case: str, repeats: int) -> dict:
    from cclearn import PolicyLearner, ProjectionLearner

    times, found, steps = [], [], []
    clock = _StepClock()
    log = logging.getLogger("cclearn._projection")
    log.setLevel(logging.INFO)
    log.propagate = False
    log.addHandler(clock)
    for seed in range(repeats):
        data, n_basis = _data(case, seed)
        if case == "policy":
            model = PolicyLearner(n_basis=n_basis, random_state=seed)
            start = time.perf_counter()
            model.fit(data.X, data.U_ns)
            times.append(time.perf_counter() - start)
            found.append(-1)  # no constraints: marked "-" in the table
            continue
        method = "closed_form" if case == "arm-closed" else "iterative"
        n_jobs = 2 if case.endswith("-threads") else None
        model = ProjectionLearner(n_basis=n_basis, method=method, random_state=seed, n_jobs=n_jobs)
        clock.marks.clear()
        start = time.perf_counter()
        model.fit(data.X, data.U)
        end = time.perf_counter()
        times.append(end - start)
        steps.append(_step_seconds(clock.marks, end))
        found.append(model.n_constraints_)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "case": case,
        "times": times,
        "n_constraints": found,
        "peak_mb": peak_mb,
        "steps": steps,
    }


def memory_case(n_trajectories: int) -> dict:
    """One default fit of the arm from ``n_trajectories`` × 50 points: seconds, and the
    process's peak resident memory before the fit (imports and data) and after it."""
    from cclearn import ProjectionLearner
    from cclearn.systems import make_arm

    data = make_arm("xz", n_trajectories=n_trajectories, random_state=0)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    start = time.perf_counter()
    model = ProjectionLearner(n_basis=100, random_state=0).fit(data.X, data.U)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "points": len(data.X),
        "seconds": seconds,
        "before_mb": before,
        "peak_mb": after,
        "n_constraints": int(model.n_constraints_),
    }


def _child(*arguments: str) -> dict:
    """This script run again in its own process with ``arguments``; its last line, JSON."""
    out = subprocess.run(
        [sys.executable, __file__, *arguments], check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def memory_table(trajectories: list[int]) -> None:
    """Peak memory against N, each fit in its own process (``--memory``)."""
    print("| points N | fit s | S found | peak MB before the fit | peak MB | fit's MB | "
          "fit's MB per 10,000 points |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for count in trajectories:
        row = _child("--memory-case", str(count))
        grown = row["peak_mb"] - row["before_mb"]
        print(
            f"| {row['points']:,} | {row['seconds']:.1f} | {row['n_constraints']} | "
            f"{row['before_mb']:.0f} | {row['peak_mb']:.0f} | {grown:.0f} | "
            f"{grown / row['points'] * 1e4:.1f} |",
            flush=True,
        )


def _found(values: list[int]) -> str:
    return "-" if values and values[0] < 0 else str(sorted(set(values)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--skip-large", action="store_true")
    parser.add_argument(
        "--memory",
        action="store_true",
        help="instead: peak memory of one arm fit at N = 2,500 to 100,000 points",
    )
    parser.add_argument("--case", choices=sorted(CASES), help=argparse.SUPPRESS)
    parser.add_argument("--memory-case", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case:  # child process: one case, JSON on stdout
        print(json.dumps(run_case(args.case, args.repeats)))
        return
    if args.memory_case:  # child process: one fit, JSON on stdout
        print(json.dumps(memory_case(args.memory_case)))
        return
    if args.memory:
        memory_table([50, 200, 500, 1000, 2000])
        return
    rows = []
    for case in CASES:
        large = case.startswith("large")
        if large and args.skip_large:
            continue
        repeats = 1 if large else args.repeats
        rows.append(_child("--case", case, "--repeats", str(repeats)))
    print("| case | runs | median s | min s | max s | S found | peak memory MB |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        t = np.array(row["times"])
        print(
            f"| {CASES[row['case']]} | {len(t)} | {np.median(t):.3f} | {t.min():.3f} | "
            f"{t.max():.3f} | {_found(row['n_constraints'])} | {row['peak_mb']:.0f} |"
        )
    for row in rows:
        if row["case"] in ("arm", "arm-threads"):
            medians = {
                step: np.median([seconds.get(step, 0.0) for seconds in row["steps"]])
                for step in STEPS.values()
            }
            parts = ", ".join(f"{step} {value:.2f} s" for step, value in medians.items())
            runs = len(row["steps"])
            threads = ", two threads" if row["case"] == "arm-threads" else ""
            print(
                f"\nThree-link arm, 2,500 points{threads}, by step (medians of {runs} runs): "
                f"{parts}"
            )


if __name__ == "__main__":
    main()
