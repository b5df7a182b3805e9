"""How ``task_weight="auto"`` should choose: every candidate weight on the 7-joint arm.

For each constraint of ``cclearn.systems.make_seven_dof`` (start spread 5°, 50 training and
50 test trajectories of 50 steps) and seed, step 1 (``NullSpaceComponent``, 100 basis
functions, 5 restarts) is fitted with each weight of ``AUTO_TASK_WEIGHTS``, and learn Λ
(``ConstraintModel(kind="selection")``, the arm's Jacobian, tol 3e-3 as in
``cclearn reproduce lwr``) on its ũ_ns. Printed per fit: the ũ_ns energy on the training
rows as a share of the true u_ns energy, the held-out cost ``validation_cost_``, the ũ_ns
error Σ‖ũ_ns − u_ns‖² / Σ‖u_ns‖² and the share of ũ_ns energy outside the true null space
(``tilt``) on the test set, and S and NPPE of learn Λ. Then, per rule, which weight it
keeps per seed, S right and the median NPPE: each weight alone, the largest energy among
the cost-eligible fits (the rule before, with and without 1e-3 in the grid), and
:func:`cclearn._null_space.choose_task_weight`'s rule (the smallest weight within a
tolerance of the largest energy) at several tolerances.

    python benchmarks/auto_task_weight.py [--constraints normal position ...] [--seeds 4]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from cclearn import ConstraintModel, NullSpaceComponent, metrics
from cclearn._null_space import AUTO_TASK_WEIGHTS, ENERGY_COST_FACTOR
from cclearn.experiments.lwr import LAMBDA_TOL
from cclearn.kinematics import iiwa14
from cclearn.systems.seven_dof import SEVEN_DOF_CONSTRAINTS, make_seven_dof


def fit_all(constraint: str, seed: int, arm) -> list[dict]:
    """One row per candidate weight for this constraint and seed."""
    spread = np.deg2rad(5.0)
    train = make_seven_dof(constraint, random_state=seed, start_spread=spread)
    test = make_seven_dof(constraint, random_state=seed + 1000, start_spread=spread)
    rows = []
    for weight in AUTO_TASK_WEIGHTS:
        step1 = NullSpaceComponent(100, n_restarts=5, task_weight=weight, random_state=seed)
        step1.fit(train.X, train.U)
        U_ns = step1.predict(train.X)
        predicted = step1.predict(test.X)
        inside = np.einsum("nij,nj->ni", test.N, predicted)
        model = ConstraintModel(
            kind="selection", jacobian=arm.jacobian_function(), tol=LAMBDA_TOL, random_state=1
        ).fit(train.X, U_ns, train.U - U_ns)
        rows.append(
            {
                "weight": weight,
                "energy": float(np.sum(U_ns**2)),
                "share": float(np.sum(U_ns**2) / np.sum(train.U_ns**2)),
                "cost": float(step1.validation_cost_),
                "error": float(np.sum((predicted - test.U_ns) ** 2) / np.sum(test.U_ns**2)),
                "tilt": float(np.sum((predicted - inside) ** 2) / np.sum(predicted**2)),
                "S": int(model.n_constraints_),
                "nppe": float(
                    metrics.nppe(test.N, model.predict_projection(test.X), test.Pi, test.U)
                ),
            }
        )
    return rows


def _eligible(rows, grid, per_energy=False):
    """The rows of ``grid`` whose held-out cost (per unit of energy) is within
    ENERGY_COST_FACTOR of the lowest."""
    chosen = [r for r in rows if r["weight"] in grid]
    cost = (lambda r: r["cost"] / r["energy"]) if per_energy else (lambda r: r["cost"])
    lowest = min(cost(r) for r in chosen)
    return [r for r in chosen if cost(r) <= ENERGY_COST_FACTOR * lowest]


def largest_energy(grid):
    """The rule before: the largest energy among the fits of ``grid`` within the cost."""
    return lambda rows: max(_eligible(rows, grid), key=lambda r: r["energy"])


def smallest_within(tolerance):
    """choose_task_weight's rule with its tolerance set to ``tolerance``."""

    def rule(rows):
        eligible = _eligible(rows, AUTO_TASK_WEIGHTS, per_energy=True)
        largest = max(r["energy"] for r in eligible)
        return next(r for r in eligible if r["energy"] >= (1 - tolerance) * largest)

    return rule


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--constraints",
        nargs="+",
        default=["normal", "position", "wiping", "position_yaw", "position_tilt"],
    )
    parser.add_argument("--seeds", type=int, default=4)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    arm = iiwa14()
    rules = {
        **{f"τ = {w:g} alone": _alone(i) for i, w in enumerate(AUTO_TASK_WEIGHTS)},
        "largest energy, grid (0, 1e-5)": largest_energy((0.0, 1e-5)),
        f"largest energy, grid {AUTO_TASK_WEIGHTS}": largest_energy(AUTO_TASK_WEIGHTS),
        **{f"smallest within {t:.0%}": smallest_within(t) for t in (0.05, 0.1, 0.2)},
    }
    print(
        f"{'constraint':14s} seed {'τ':>6s} {'share':>6s} {'cost':>8s} {'error':>7s} "
        f"{'tilt':>8s}  S  {'NPPE':>8s}"
    )
    results = {}
    for constraint in args.constraints:
        truth = len(SEVEN_DOF_CONSTRAINTS[constraint])
        for seed in range(args.seeds):
            rows = fit_all(constraint, seed, arm)
            results[constraint, seed] = rows
            for r in rows:
                print(
                    f"{constraint:14s} {seed:4d} {r['weight']:6g} {r['share']:6.3f} "
                    f"{r['cost']:8.1e} {r['error']:7.4f} {r['tilt']:8.1e} {r['S']:2d}  "
                    f"{r['nppe']:8.1e}",
                    flush=True,
                )
        print()
        for name, rule in rules.items():
            kept = [rule(results[constraint, seed]) for seed in range(args.seeds)]
            weights = ", ".join(f"{r['weight']:g}" for r in kept)
            right = sum(r["S"] == truth for r in kept)
            print(
                f"  {name:34s} τ kept: {weights:24s} S right {right}/{len(kept)}  "
                f"NPPE median {np.median([r['nppe'] for r in kept]):.1e}",
                flush=True,
            )
        print()


def _alone(index):
    return lambda rows: rows[index]


if __name__ == "__main__":
    main()
