"""Step 1 on the wiping demonstrations: four free directions, one table per fit.

For the first training tables of ``cclearn reproduce wiping`` (10 demonstrations of 150
steps each, 5 held out), fits ``ProjectionLearner("selection")`` with the arm's Jacobian
and step 1 as given, and prints per table the error of ũ_ns relative to u_ns on the held-out
demonstrations, the S found (true 3) and the NPPE. Step 1 variants: ``default``
(``NullSpaceComponent(50)``), ``auto`` (``task_weight="auto"``), a number (that
``task_weight``) and ``experiment`` (the settings ``reproduce wiping`` uses).

    python benchmarks/wiping_step1.py [--variants experiment default auto 0.01] [--tables 3]
"""

from __future__ import annotations

import argparse

import numpy as np

from cclearn import NullSpaceComponent, ProjectionLearner
from cclearn.experiments._common import projection_errors
from cclearn.experiments.wiping import TRAINING_TABLES, _step1
from cclearn.systems.wiping import WipingArm, make_wiping

N_BASIS = 50


def step1(variant: str) -> NullSpaceComponent:
    if variant == "experiment":
        return _step1(N_BASIS)
    if variant == "default":
        return NullSpaceComponent(N_BASIS)
    return NullSpaceComponent(N_BASIS, task_weight="auto" if variant == "auto" else float(variant))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", nargs="+", default=["experiment", "default", "auto", "0.01"])
    parser.add_argument("--tables", type=int, default=3)
    args = parser.parse_args()
    arm = WipingArm()
    jacobian = arm.chain.jacobian_function()
    print(f"{'step 1':10s} {'table':>5s}  ũ_ns error  S   NPPE")
    for variant in args.variants:
        for k in range(args.tables):
            table = TRAINING_TABLES[k % len(TRAINING_TABLES)]
            data = make_wiping(table, 10, 150, arm=arm, random_state=k)
            test = make_wiping(table, 5, 150, arm=arm, random_state=k + 100)
            model = ProjectionLearner(
                "selection", jacobian=jacobian, null_space=step1(variant), refine=False,
                random_state=k,
            ).fit(data.X, data.U)  # fmt: skip
            predicted = model.predict_null_space(test.X)
            error = np.sum((predicted - test.U_ns) ** 2) / np.sum(test.U_ns**2)
            nppe = projection_errors(model.predict_projection(test.X), test)["nppe"]
            print(
                f"{variant:10s} {k:5d}  {error:10.3g}  {model.n_constraints_}  {nppe:6.3g}",
                flush=True,
            )


if __name__ == "__main__":
    main()
