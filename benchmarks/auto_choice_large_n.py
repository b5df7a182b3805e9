"""What ``task_weight="auto"`` chooses between, on many samples of the 7-joint arm.

Fits ``NullSpaceComponent(100, task_weight="auto", random_state=0)`` to N samples of the
iiwa under the position constraint (``make_seven_dof``, trajectories of 50 steps, seed 0)
and prints, per weight of ``AUTO_TASK_WEIGHTS``, the inputs of
:func:`cclearn._null_space.choose_task_weight`: the held-out cost, the ũ_ns energy of the
mean fold model (before the final polish) as a share of the true u_ns energy, and the cost
per unit of energy; then the weight kept, the share of the true energy in the final
model and the seconds.

    python benchmarks/auto_choice_large_n.py [--n 1000000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cclearn._null_space as null_space
from cclearn import NullSpaceComponent
from cclearn.systems import make_seven_dof


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    args = parser.parse_args()
    train = make_seven_dof("position", n_trajectories=args.n // 50, random_state=0)
    true_energy = float(np.sum(train.U_ns**2))
    seen = {}
    choose = null_space.choose_task_weight

    def recording(costs, energies):  # the same rule, with its inputs kept for the table
        seen.update(costs=list(costs), energies=list(energies))
        return choose(costs, energies)

    null_space.choose_task_weight = recording
    started = time.perf_counter()
    model = NullSpaceComponent(100, task_weight="auto", random_state=0).fit(train.X, train.U)
    seconds = time.perf_counter() - started
    null_space.choose_task_weight = choose
    print(f"N = {len(train.X)}")
    print(f"{'τ':>7s} {'held-out cost':>14s} {'energy share':>13s} {'cost / energy':>14s}")
    for weight, cost, energy in zip(
        null_space.AUTO_TASK_WEIGHTS, seen["costs"], seen["energies"], strict=True
    ):
        print(f"{weight:7g} {cost:14.2e} {energy / true_energy:13.4f} {cost / energy:14.2e}")
    final = float(np.sum(model.predict(train.X) ** 2)) / true_energy
    print(f"kept τ = {model.task_weight_:g}; final energy share {final:.4f}; {seconds:.0f} s")


if __name__ == "__main__":
    main()
