"""Learn α on the 7-joint arm with its rows fitted by eq. (7) (as published) and by "auto".

Run on demand:  python benchmarks/lwr_alpha_objective.py [--trials 3]
    [--constraints normal position ...] [--jobs 2]

The data, step 1 and seeds of ``cclearn reproduce lwr``'s learn α (trial k of seed 0, as
``cclearn.experiments.lwr.lwr_trial`` makes them). Step 1 is fitted once, by
``ProjectionLearner(objective="ns")`` as published (``lwr.ALPHA_OBJECTIVE``); its step 2 is
then fitted again, the same ``ConstraintModel`` with ``objective="auto"`` (the library's
default), on the same ũ_ns and ũ_ts. Where ``"auto"`` returns eq. (7)'s rows it must give
the published step 2 bit for bit, which the script checks. Prints per constraint the S per
trial and the test NPPE and NPOE (median and mean) of both, and step 2's seconds.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from joblib import Parallel, delayed
from sklearn.base import clone

from cclearn._step2 import task_span_rank
from cclearn.experiments._common import projection_errors, split_seed, trial_seeds
from cclearn.experiments.lwr import ARMS, CONSTRAINTS, alpha_learner
from cclearn.systems.seven_dof import SEVEN_DOF_CONSTRAINTS, make_seven_dof


def _trial(seed: int, constraint: str) -> dict:
    """Learn α's step 2 by eq. (7) and by "auto" on one trial of ``reproduce lwr``."""
    chain = ARMS["iiwa14"]()
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_seven_dof(constraint, 50, random_state=train_seed, arm=chain, n_steps=50)
    test = make_seven_dof(constraint, 50, random_state=test_seed, arm=chain, n_steps=50)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the identifiability warnings are not measured here
        started = time.perf_counter()
        alpha = alpha_learner(model_seed).fit(train.X, train.U)
        step1_end = time.perf_counter()
        U_ts, U_ns = alpha.decompose(train.X, train.U)
        auto = clone(alpha.constraint_).set_params(objective="auto")
        auto_start = time.perf_counter()
        auto.fit(train.X, U_ns, U_ts)
        auto_seconds = time.perf_counter() - auto_start
    published = alpha.constraint_
    if auto.row_objective_ == "ns" and not np.array_equal(auto.weights_, published.weights_):
        raise AssertionError(f"{constraint}: auto's rows of eq. (7) differ from the published")
    row = {"auto_seconds": auto_seconds, "fit_seconds": step1_end - started}
    # the task variation's shares (weakest first) and the lower bound on S they give
    row["span"] = None if auto.task_span_ is None else [float(v) for v in auto.task_span_]
    row["bound"] = None if auto.task_span_ is None else task_span_rank(auto.task_span_)
    for name, model in (("ns", published), ("auto", auto)):
        row[name] = {
            **projection_errors(model.predict_projection(test.X), test),
            "S": int(model.n_constraints_),
            "objective": model.row_objective_,
        }
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3, help="trials 0 .. TRIALS-1")
    parser.add_argument("--constraints", nargs="+", default=list(CONSTRAINTS))
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    seeds = trial_seeds(0, 50)[: args.trials]
    tasks = [(c, k) for c in args.constraints for k in range(args.trials)]
    results = Parallel(n_jobs=args.jobs)(delayed(_trial)(seeds[k], c) for c, k in tasks)
    found = dict(zip(tasks, results, strict=True))
    print(
        "| constraint | true S | S per trial: ns / auto | bound on S per trial "
        "| auto's objective per trial | NPPE median: ns / auto | NPPE mean: ns / auto "
        "| NPOE median: ns / auto "
        "| s (ns fit incl. step 1) / s (auto step 2) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for c in args.constraints:
        rows = [found[(c, k)] for k in range(args.trials)]
        true_s = len(SEVEN_DOF_CONSTRAINTS[c])
        s = {m: [r[m]["S"] for r in rows] for m in ("ns", "auto")}
        objective = [r["auto"]["objective"] for r in rows]

        def stat(metric, how, rows=rows):
            return " / ".join(f"{how([r[m][metric] for r in rows]):.3g}" for m in ("ns", "auto"))

        seconds = (np.median([r["fit_seconds"] for r in rows]),
                   np.median([r["auto_seconds"] for r in rows]))  # fmt: skip
        print(
            f"| {c} | {true_s} | {s['ns']} / {s['auto']} | {[r['bound'] for r in rows]} "
            f"| {objective} "
            f"| {stat('nppe', np.median)} | {stat('nppe', np.mean)} "
            f"| {stat('npoe', np.median)} | {seconds[0]:.0f} / {seconds[1]:.0f} |"
        )
    right = {m: sum(found[t][m]["S"] == len(SEVEN_DOF_CONSTRAINTS[t[0]]) for t in tasks)
             for m in ("ns", "auto")}  # fmt: skip
    print("\nThe task variation's shares, per cent, weakest direction first:")
    for c, k in tasks:
        span = found[(c, k)]["span"]
        shares = "-" if span is None else ", ".join(f"{100 * v:.2g}" for v in span)
        print(f"- {c}, trial {k}: {shares}")
    print(f"\nS right: ns {right['ns']} of {len(tasks)}, auto {right['auto']} of {len(tasks)}")


if __name__ == "__main__":
    main()
