"""``refine="rank"`` against the default ``refine="auto"`` on the paper's problems.

Table 1's toy (150 training and test points, ``state_independent``, 16 basis functions,
x appended for the linear policy) and Table 2's three-link arm (50 training and test
trajectories at dt 0.05 s, 100 basis functions; learn α ``state_dependent`` and learn Λ
``selection`` with the arm's Jacobian), the trial seeds of ``cclearn reproduce``. Both are
``ProjectionLearner`` fits with the same seed; printed per problem and choice: S right, and
NPPE mean and median on the test data. Whether ``"rank"`` could become the default
depends on this: it must not lose S where the paper's rule finds it.

    python benchmarks/refine_rank_paper.py [--trials 10]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from cclearn import ProjectionLearner, metrics
from cclearn.experiments._common import split_seed, trial_seeds
from cclearn.systems import ThreeLinkArm, make_arm, make_toy

TOY = ("linear", "limit_cycle", "sinusoidal")
ARM = ("xz", "xtheta", "ztheta")


def toy_fits(policy, seed, refine):
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_toy(150, policy, random_state=train_seed)
    test = make_toy(150, policy, theta=train.info["theta"], random_state=test_seed)
    model = ProjectionLearner(
        "state_independent",
        16,
        linear_features=policy == "linear",
        refine=refine,
        random_state=model_seed,
    ).fit(train.X, train.U)
    nppe = metrics.nppe(test.N, model.predict_projection(test.X), test.Pi, test.U)
    return {"toy": (model.n_constraints_ == 1, nppe)}


def arm_fits(constraint, seed, refine):
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_arm(constraint, 50, random_state=train_seed)
    test = make_arm(constraint, 50, random_state=test_seed)
    out = {}
    for method, options in (
        ("learn α", {"kind": "state_dependent"}),
        ("learn Λ", {"kind": "selection", "jacobian": ThreeLinkArm().jacobian}),
    ):
        model = ProjectionLearner(
            n_basis=100, refine=refine, random_state=model_seed, **options
        ).fit(train.X, train.U)
        nppe = metrics.nppe(test.N, model.predict_projection(test.X), test.Pi, test.U)
        out[method] = (model.n_constraints_ == 2, nppe)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    seeds = trial_seeds(0, args.trials)
    print(f"{'problem':24s} {'refine':6s} {'S right':>8s} {'NPPE mean':>10s} {'median':>10s}  s")
    problems = [(f"toy {p}", toy_fits, p) for p in TOY] + [(f"arm {c}", arm_fits, c) for c in ARM]
    for label, fits, name in problems:
        for refine in ("auto", "rank"):
            started = time.perf_counter()
            rows: dict[str, list] = {}
            for seed in seeds:
                for method, value in fits(name, seed, refine).items():
                    rows.setdefault(method, []).append(value)
            for method, values in rows.items():
                right = sum(ok for ok, _ in values)
                nppe = np.array([e for _, e in values])
                tag = label if method == "toy" else f"{label} {method}"
                print(
                    f"{tag:24s} {refine:6s} {right:4d}/{len(values):<3d} {nppe.mean():10.2e} "
                    f"{np.median(nppe):10.2e}  {time.perf_counter() - started:.0f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
