"""Why Algorithm 1's rule over-counts a sphere's constraint with field rows, from the true
components.

Run on demand:  python benchmarks/field_rank_rule.py [--seeds 5] [--trajectories 30 150]
    [--tols 0.01 0.05]

A point on a whole sphere in R³ (``make_point_on_surface(surface="sphere")``), one
constraint (the normal), a null-space policy that is one function of the state. Step 2 is
``ConstraintModel("vector_field", 16, linear_features=True)`` on the simulator's u_ns and
u_ts. With two rows fitted, the table gives, per seed, the share of the task variation
Σ‖ũ_ts^⊥‖² (the rule's unit) by which each row lowers eq. (9), and the share of Σ‖u_ns‖²
along the second row. A field that can follow the tangent direction perpendicular to
u_ns(x) gives a second row along which nothing moves: the data cannot tell it from a
constraint with b = 0. The rule keeps a row that lowers eq. (9) by more than tol; the
last columns give the S it chooses at each ``--tols`` value.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from cclearn import ConstraintModel
from cclearn.systems import make_point_on_surface


def _model(tol: float, seed: int, n_constraints: int | None = None) -> ConstraintModel:
    return ConstraintModel(
        "vector_field",
        16,
        linear_features=True,
        tol=tol,
        n_constraints=n_constraints,
        random_state=seed,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--trajectories", type=int, nargs="+", default=[30, 150])
    parser.add_argument("--tols", type=float, nargs="+", default=[0.01, 0.05])
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # the fits' identifiability notes are not the point here
    chosen = " | ".join(f"S at tol {tol:g}" for tol in args.tols)
    print(
        "| trajectories | seed | row 1 lowers eq. (9) | row 2 lowers it | u_ns on row 2 | "
        f"{chosen} |"
    )
    print("|---|---|---|---|---|" + "---|" * len(args.tols))
    for n_trajectories in args.trajectories:
        for seed in range(args.seeds):
            data = make_point_on_surface(n_trajectories, 3, "sphere", random_state=seed)
            two = _model(0.01, seed, n_constraints=2).fit(data.X, data.U_ns, data.U_ts)
            trace, unit = two.rank_trace_["combined"], two.rank_scale_
            rows = np.asarray(two.predict_constraint(data.X))
            along = np.einsum("nq,nq->n", rows[:, 1], data.U_ns)
            share = float(np.sum(along**2) / np.sum(data.U_ns**2))
            found = [
                _model(tol, seed).fit(data.X, data.U_ns, data.U_ts).n_constraints_
                for tol in args.tols
            ]
            print(
                f"| {n_trajectories} | {seed} | {(trace[0] - trace[1]) / unit:.3f} | "
                f"{(trace[1] - trace[2]) / unit:.4f} | {share:.1e} | "
                + " | ".join(str(s) for s in found)
                + " |",
                flush=True,
            )


if __name__ == "__main__":
    main()
