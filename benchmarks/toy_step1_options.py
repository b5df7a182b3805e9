"""Table 1's "refined, basis selected" fit with other step-1 options: mean, median, failures.

Runs the toy experiment's trials (``cclearn reproduce toy``'s seeds) for one policy with
``NullSpaceComponent`` options given as JSON, and prints NNCE, NPPE and NPOE (mean, s.d.,
median, share of trials above 10× the median), the median fit time and the worst trials
with the basis step 1 chose and its held-out selection costs.

    python benchmarks/toy_step1_options.py [--policy sinusoidal] [--options '{"n_folds": 8}']
"""

from __future__ import annotations

import argparse
import itertools
import json
import time

import numpy as np

from cclearn import NullSpaceComponent, ProjectionLearner, metrics
from cclearn.experiments._common import projection_errors, run_trials, split_seed, trial_seeds
from cclearn.experiments.toy import SELECTED_BASIS
from cclearn.systems import make_toy


def trial(seed: int, policy: str, options: dict) -> dict:
    """The toy experiment's "selected" trial, with step-1 ``options``."""
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_toy(150, policy, random_state=train_seed)
    test = make_toy(150, policy, theta=train.info["theta"], random_state=test_seed)
    linear = policy == "linear"
    step1 = NullSpaceComponent(**SELECTED_BASIS, linear_features=linear, **options)
    started = time.perf_counter()
    model = ProjectionLearner(
        kind="state_independent",
        null_space=step1,  # linear_features lives on step 1 only (step 2 has no such option)
        refine="auto",
        random_state=model_seed,
    ).fit(train.X, train.U)
    seconds = time.perf_counter() - started
    chosen = model.null_space_
    return {
        "nnce": metrics.nnce(test.U_ns, model.predict_null_space(test.X), test.U),
        **projection_errors(model.predict_projection(test.X), test),
        "seconds": seconds,
        "basis": (int(chosen.n_basis_), float(chosen.width_scale_)),
        "selection_costs": np.round(chosen.selection_costs_, 5).tolist(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="sinusoidal")
    parser.add_argument("--options", default="{}", help="NullSpaceComponent options (JSON)")
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    options = json.loads(args.options)
    seeds = trial_seeds(0, args.trials)
    results = run_trials(
        trial, seeds, n_jobs=args.jobs, desc=args.policy, policy=args.policy, options=options
    )
    print(f"{args.policy}, step-1 options {options}, {args.trials} trials")
    for key in ("nnce", "nppe", "npoe"):
        values = np.array([r[key] for r in results])
        median = np.median(values)
        print(
            f"  {key}: mean {values.mean():.3g} ± {values.std(ddof=1):.3g}, median "
            f"{median:.3g}, failed {np.mean(values > 10 * median):.0%}"
        )
    print(f"  median fit {np.median([r['seconds'] for r in results]):.2f} s")
    nppe = np.array([r["nppe"] for r in results])
    grid = list(itertools.product(*SELECTED_BASIS.values()))  # the order of the costs
    print(f"  candidates (n_basis, width_scale): {grid}")
    for index in np.argsort(-nppe)[:3]:
        r = results[index]
        print(
            f"  worst: trial {index} (seed {seeds[index]}): NPPE {r['nppe']:.3g}, NNCE "
            f"{r['nnce']:.3g}, basis {r['basis']}, selection costs {r['selection_costs']}"
        )


if __name__ == "__main__":
    main()
