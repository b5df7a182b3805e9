"""Why the plain refinement rule drops the sphere's row in R⁴, and what refine_removal does.

Run on demand:  python benchmarks/sphere_tilted_row.py [--seeds 3] [--n-action 4]
    [--trajectories 30] [--refine-basis 200] [--removal 0.01]

On ``make_point_on_surface(T, Q, "sphere")``, step 1 and step 2 as in the sphere recipe
(``NullSpaceComponent(16, linear_features=True, task_weight="auto")``, affine field rows
``ConstraintModel("vector_field", 1, linear_features=True)`` with Q − 1 rows), and the
refinement's smooth functions of its own (``rbf_smooth_functions``, M RBFs with x). Per
seed it refines the first row three ways and prints, for each, the row's NPPE on test
data from another seed, the share of Σ‖u‖² it takes out of u, and the share of what it
takes out that is not smooth (the refinement rule keeps the row above ``RANK_SHARE``):

* from step 2's row, on E alone (the plain rule's trial);
* from the true row (the constraint fitted on the simulator's u_ns and u_ts), on E alone;
* from step 2's row with ``removal`` (E plus μ times the motion taken out), then on E
  alone, as ``refine_removal`` does.

Below each seed: the share of Σ‖u‖² that the task motion u_ts is (what the true row takes
out), and the S that ``rank_by_refinement`` chooses without and with ``removal``.
"""

from __future__ import annotations

import argparse
import copy
import warnings

import numpy as np

from cclearn import ConstraintModel, NullSpaceComponent
from cclearn._refine import (
    RANK_SHARE,
    _projected_actions,
    _unexplained_share,
    first_rows,
    rank_by_refinement,
    rbf_smooth_functions,
    refine_constraint,
)
from cclearn.experiments._common import projection_errors
from cclearn.systems import make_point_on_surface


def _taken_and_share(row, X, U, smooth, E_before: float) -> tuple[float, float, float]:
    """(share of Σ‖u‖² taken out by ``row``, E after it, share of that not smooth)."""
    total = float(np.sum(U**2))
    projected = _projected_actions(row, X, U)
    taken = 1.0 - float(np.sum(projected**2)) / total
    E = _unexplained_share(projected, smooth, total)
    return taken, E, (E_before - E) / max(taken, 1e-300)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--n-action", type=int, default=4)
    parser.add_argument("--trajectories", type=int, default=30)
    parser.add_argument("--refine-basis", type=int, default=200)
    parser.add_argument("--removal", type=float, default=0.01)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    Q, T, M = args.n_action, args.trajectories, args.refine_basis
    print(f"Sphere in R^{Q}, {T} trajectories, {M} smooth RBFs; the rule keeps a row whose")
    print(f"motion taken out is at least {RANK_SHARE:.0%} not smooth.\n")
    print("| seed | first row refined | NPPE | motion taken out | not smooth |")
    print("|---|---|---|---|---|")
    for seed in range(args.seeds):
        data = make_point_on_surface(T, Q, "sphere", random_state=seed)
        test = make_point_on_surface(T, Q, "sphere", random_state=seed + 1000)
        X, U = data.X, data.U
        smooth = rbf_smooth_functions(X, M, True, seed)
        step1 = NullSpaceComponent(16, linear_features=True, task_weight="auto", random_state=seed)
        U_ns = step1.fit(X, U).predict(X)
        full = ConstraintModel("vector_field", 1, linear_features=True, n_constraints=Q - 1)
        full.set_params(random_state=seed).fit(X, U_ns, U - U_ns)
        truth = ConstraintModel("vector_field", 1, linear_features=True, n_constraints=1)
        truth.set_params(random_state=seed).fit(X, data.U_ns, data.U_ts)
        E0 = _unexplained_share(U, smooth, float(np.sum(U**2)))
        rows = {"from step 2, E alone": first_rows(full, 1), "from the truth, E alone": truth}
        with_removal = first_rows(full, 1)
        refine_constraint(with_removal, X, U, smooth, removal=args.removal)
        rows[f"from step 2, removal {args.removal:g}, then E"] = with_removal
        for label, row in rows.items():
            refine_constraint(row, X, U, smooth)
            taken, _, share = _taken_and_share(row, X, U, smooth, E0)
            nppe = projection_errors(row.predict_projection(test.X), test)["nppe"]
            print(f"| {seed} | {label} | {nppe:.2g} | {taken:.3f} | {share:.3f} |")
        task = float(np.sum(data.U_ts**2)) / float(np.sum(U**2))
        plain, _ = rank_by_refinement(copy.deepcopy(full), X, U, smooth)
        kept, _ = rank_by_refinement(copy.deepcopy(full), X, U, smooth, removal=args.removal)
        print(
            f"| {seed} | (task motion {task:.3f} of Σ‖u‖²; S chosen: plain "
            f"{plain.n_constraints_}, with removal {kept.n_constraints_}) | | | |",
            flush=True,
        )


if __name__ == "__main__":
    main()
