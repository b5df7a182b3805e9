"""Why noise hurts the number of constraints on the paper's toy (Fig. 6 right).

For the limit-cycle toy at one noise level (150 training points, the paper's 16 RBFs),
per seed: step 1's NNCE; NPPE with S chosen and with S fixed to 1 (refined and not); and
the energies the rank rule weighs for the true constraint direction α: the varying task
motion Σ(α·ũ_ts^⊥)² it rewards, the same along the null direction (noise), and step 1's
error along α, Σ(α·ũ_ns)², it charges. Prints medians over the seeds.

    python benchmarks/noise_rank_rule.py [--noise 0.05] [--seeds 20]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from cclearn import ProjectionLearner, metrics
from cclearn._basis import RadialBasis
from cclearn._step2 import task_variation
from cclearn.experiments._common import split_seed
from cclearn.experiments.toy import projection_errors
from cclearn.systems import make_toy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--noise", type=float, default=0.05)
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    rows = []
    for seed in range(args.seeds):
        train_seed, test_seed, model_seed = split_seed(seed, 3)
        train = make_toy(150, "limit_cycle", noise=args.noise, random_state=train_seed)
        test = make_toy(150, "limit_cycle", theta=train.info["theta"], random_state=test_seed)
        row = {}
        for label, options in {
            "chosen": {},
            "S=1": {"n_constraints": 1},
            "S=1, unrefined": {"n_constraints": 1, "refine": False},
        }.items():
            model = ProjectionLearner(
                "state_independent", 16, random_state=model_seed, **options
            ).fit(train.X, train.U)
            row[f"NPPE {label}"] = projection_errors(model.predict_projection(test.X), test)[
                "nppe"
            ]
            if label == "chosen":
                row["S = 1 chosen"] = float(model.n_constraints_ == 1)
            if label == "S=1, unrefined":
                row["step-1 NNCE"] = metrics.nnce(
                    test.U_ns, model.null_space_.predict(test.X), test.U
                )
                U_ns = model.null_space_.predict(train.X)
                smooth = RadialBasis(16).fit(train.X, np.random.default_rng(0))
                varying = task_variation(smooth.transform(train.X), train.U - U_ns)
                alpha = train.info["alpha"]
                null = np.array([-alpha[1], alpha[0]])
                row["varying task motion along α"] = float(np.sum((varying @ alpha) ** 2))
                row["varying motion along null dir."] = float(np.sum((varying @ null) ** 2))
                row["step-1 error along α"] = float(np.sum((U_ns @ alpha) ** 2))
        rows.append(row)
    print(f"limit-cycle toy, noise {args.noise:g}, {args.seeds} seeds: medians (mean)")
    for key in rows[0]:
        values = np.array([row[key] for row in rows])
        print(f"  {key:32s} {np.median(values):10.4g}  ({values.mean():.4g})")


if __name__ == "__main__":
    main()
