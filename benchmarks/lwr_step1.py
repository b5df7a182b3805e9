"""Step 1 on the 7-joint arm against the protocol: start box and null-space gain.

For each setting and constraint of ``cclearn.systems.make_seven_dof`` (KUKA LBR iiwa 14),
three seeds of 50 training and 50 test trajectories of 50 steps: step 1
(``NullSpaceComponent``, 100 basis functions, 5 restarts) and learn Λ on its ũ_ns
(``ConstraintModel(kind="selection")`` with the arm's Jacobian, the library's tol 1e-2 and
the lwr experiment's 3e-3). Prints per row the ratio of null-space to task-space motion
(rms), step-1 NNCE on the test set, its error relative to u_ns itself per seed, the S
found and the test NPPE of learn Λ (tol 3e-3). ``--task-weights`` repeats each row with
step 1's ``task_weight`` (the least-task-energy term for null spaces of two or more
dimensions, see :mod:`cclearn._null_space`).

    python benchmarks/lwr_step1.py [--settings spread30 spread5 ...] [--constraints ...]
        [--task-weights 0 1e-5 auto]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from cclearn import ConstraintModel, NullSpaceComponent, metrics
from cclearn.experiments.lwr import LAMBDA_TOL
from cclearn.kinematics import iiwa14
from cclearn.systems.seven_dof import make_seven_dof

SETTINGS = {
    "spread30": {"start_spread": np.deg2rad(30.0)},
    "spread10": {"start_spread": np.deg2rad(10.0)},
    "spread5": {"start_spread": np.deg2rad(5.0)},
    "spread5_k3": {"start_spread": np.deg2rad(5.0), "null_gain": 3.0},
    "spread5_k10": {"start_spread": np.deg2rad(5.0), "null_gain": 10.0},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=SETTINGS)
    parser.add_argument(
        "--constraints", nargs="+", default=["normal", "position", "wiping", "position_tilt"]
    )
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--task-weights",
        nargs="+",
        type=lambda text: text if text == "auto" else float(text),
        default=[0.0],
        help='values of task_weight: numbers or "auto"',
    )
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    arm = iiwa14()
    print(
        f"{'setting':12s} {'constraint':14s} {'τ':7s} S  ns/ts  NNCE per seed            "
        "ũ_ns err per seed         S (tol 1e-2)  S (tol 3e-3)  NPPE (3e-3) median     s"
    )
    rows = [(n, c, w) for n in args.settings for c in args.constraints for w in args.task_weights]
    for name, constraint, task_weight in rows:
        started = time.perf_counter()
        nnce, error, found, found_tol, nppe = [], [], [], [], []
        for seed in range(args.seeds):
            train = make_seven_dof(constraint, random_state=seed, **SETTINGS[name])
            test = make_seven_dof(constraint, random_state=seed + 1000, **SETTINGS[name])
            step1 = NullSpaceComponent(
                n_basis=100, n_restarts=5, task_weight=task_weight, random_state=seed
            )
            step1.fit(train.X, train.U)
            U_ns = step1.predict(train.X)
            predicted = step1.predict(test.X)
            nnce.append(metrics.nnce(test.U_ns, predicted, test.U))
            error.append(np.sum((predicted - test.U_ns) ** 2) / np.sum(test.U_ns**2))
            for tol, out in ((1e-2, found), (LAMBDA_TOL, found_tol)):
                model = ConstraintModel(
                    kind="selection", jacobian=arm.jacobian_function(), tol=tol, random_state=1
                ).fit(train.X, U_ns, train.U - U_ns)
                out.append(int(model.n_constraints_))
            nppe.append(metrics.nppe(test.N, model.predict_projection(test.X), test.Pi, test.U))
        ratio = np.sqrt(np.sum(train.U_ns**2) / np.sum(train.U_ts**2))
        print(
            f"{name:12s} {constraint:14s} {task_weight!s:7s} {train.n_constraints}  "
            f"{ratio:5.2f}  {' '.join(f'{v:7.3g}' for v in nnce):24s} "
            f"{' '.join(f'{v:7.3g}' for v in error):24s}  "
            f"{found!s:13s} {found_tol!s:13s} {np.median(nppe):9.3g}          "
            f"{time.perf_counter() - started:5.0f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
