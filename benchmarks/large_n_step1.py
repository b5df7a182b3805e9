"""Step 1 alone on many samples of the 7-joint arm: does ũ_ns collapse towards 0?

Fits ``NullSpaceComponent(100, task_weight=τ)`` on N samples of the iiwa under the position
constraint (``make_seven_dof``, trajectories of 50 steps, seed 0) for each τ, and prints the
share of the true null-space energy the fit carries on the training states (0: collapsed),
its error Σ‖ũ_ns − u_ns‖² / Σ‖u_ns‖² on 50 fresh trajectories, the ranks the folds chose,
the held-out cost and the seconds.

    python benchmarks/large_n_step1.py [--sizes 2500 20000] [--task-weights 0 1e-5 1e-3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cclearn import NullSpaceComponent
from cclearn.systems import make_seven_dof


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2500, 20000])
    parser.add_argument(
        "--task-weights",
        nargs="+",
        type=lambda text: text if text == "auto" else float(text),
        default=[0.0, 1e-5, 1e-3],
    )
    args = parser.parse_args()
    test = make_seven_dof("position", n_trajectories=50, random_state=1)
    print(f"{'N':>7s} {'τ':>6s}  energy share  ũ_ns error  held-out cost  ranks            s")
    for n_samples in args.sizes:
        train = make_seven_dof("position", n_trajectories=n_samples // 50, random_state=0)
        for weight in args.task_weights:
            started = time.perf_counter()
            model = NullSpaceComponent(100, task_weight=weight, random_state=0)
            model.fit(train.X, train.U)
            share = np.sum(model.predict(train.X) ** 2) / np.sum(train.U_ns**2)
            predicted = model.predict(test.X)
            error = np.sum((predicted - test.U_ns) ** 2) / np.sum(test.U_ns**2)
            print(
                f"{n_samples:7d} {weight!s:>6s}  {share:12.3f}  {error:10.3f}  "
                f"{model.validation_cost_:13.2e}  {model.ranks_.tolist()!s:15s} "
                f"{time.perf_counter() - started:4.0f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
