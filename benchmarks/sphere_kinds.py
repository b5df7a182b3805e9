"""A point held on a sphere: constraint rows by angles (eq. (11)) against a vector field.

Run on demand:  python benchmarks/sphere_kinds.py [--seeds 5] [--trajectories 30 150]
    [--n-basis 16] [--cases 0 1 2 3 4] [--kinds state_dependent vector_field]
    [--n-action 3] [--refine-basis 200]

``make_point_on_surface(surface="sphere")`` in R^Q (``--n-action``, default 3): the
constraint is the radial unit vector
x / ‖x‖, which turns through every direction over the data. Each kind (``"state_dependent"``,
angles θ(x) = W β(x); ``"vector_field"``, rows ∝ W β(x)) is fitted with 16 RBFs and linear
features (so that the field can hold x / ‖x‖ exactly; ``--n-basis`` sets step 1's basis
only) in five ways (``--cases`` picks some):

* on the true components u_ns and u_ts, S fixed to 1 (``ConstraintModel``): can the kind
  represent the constraint at all;
* the same with S chosen by Algorithm 1's rule;
* the whole method from u alone (``ProjectionLearner``, default ``refine="auto"``);
* the same with S chosen by the refinement (``refine="rank"``);
* the same with affine rows (one RBF, i.e. the constant, and x: step 2 given as
  ``ConstraintModel(kind, 1, linear_features=True)``) and the refinement measuring Ñ u
  against 200 RBFs of its own (``refine_basis=200``; ``--refine-basis`` sets the
  number): with step 1's basis the
  refinement's criterion is lower at wrong rows than at the true one
  (``benchmarks/sphere_refine_basis.py``); ``--refine-removal`` sets its
  ``refine_removal``.

Prints, per case, the share of fits with S = 1, the median and largest NPPE on test
data from another seed (the same sphere; NPPE judges Ñ only, so another policy is fine)
and how many fits warned that the refinement's rank rule was undecided (an
``IdentifiabilityWarning``: the row it rejected, on its share of motion that was not
smooth, lowered the criterion E by at least ``RANK_DOUBT`` × E(0) all the same).
``--shares`` also prints, per fit with ``refine="rank"``, S, E(0) and, for each row tried,
its fall of E as a share of E(0) and the share of the motion it took out that was not
smooth (``cclearn._refine.non_smooth_shares``).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from cclearn import ConstraintModel, ProjectionLearner, metrics
from cclearn._refine import rank_trace_text
from cclearn.systems import make_point_on_surface

KINDS = ("state_dependent", "vector_field")
CASES = (
    "true u_ns, S = 1",
    "true u_ns, S chosen",
    "from u, refine=auto",
    "from u, refine=rank",
    "from u, refine=rank, affine rows, refine_basis=M",
)


def _fit(
    case: str,
    kind: str,
    data,
    seed: int,
    n_basis: int,
    refine_basis: int = 200,
    refine_removal: float = 0.0,
):
    if case.startswith("true"):
        fixed = 1 if case.endswith("S = 1") else None
        model = ConstraintModel(
            kind, 16, linear_features=True, n_constraints=fixed, random_state=seed
        )
        return model.fit(data.X, data.U_ns, data.U_ts)
    if case.endswith("refine_basis=M"):
        model = ProjectionLearner(
            n_basis=n_basis,
            linear_features=True,
            refine="rank",
            refine_basis=refine_basis,
            refine_removal=refine_removal,
            task_weight="auto",
            constraint=ConstraintModel(kind, 1, linear_features=True),
            random_state=seed,
        )
        return model.fit(data.X, data.U)
    refine = "rank" if case.endswith("rank") else "auto"
    model = ProjectionLearner(
        kind,
        n_basis,
        constraint_basis=16,
        linear_features=True,
        refine=refine,
        task_weight="auto",
        random_state=seed,
    )
    return model.fit(data.X, data.U)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--trajectories", type=int, nargs="+", default=[30, 150])
    parser.add_argument("--n-basis", type=int, default=16)
    parser.add_argument("--cases", type=int, nargs="+", help="indices into CASES (default all)")
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    parser.add_argument("--n-action", type=int, default=3)
    parser.add_argument("--refine-basis", type=int, default=200, help="M of the last case")
    parser.add_argument(
        "--refine-removal", type=float, default=0.0, help="refine_removal of the last case"
    )
    parser.add_argument(
        "--shares", action="store_true", help="print each fit's non-smooth shares of rows tried"
    )
    args = parser.parse_args()
    cases = CASES if args.cases is None else [CASES[i] for i in args.cases]
    warnings.simplefilter("ignore")  # the rank rule's doubt is read from identifiability_
    print(
        "| case | kind | trajectories | S = 1 | NPPE median | NPPE max | undecided warnings "
        "| s per fit |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for case in cases:
        case_name = case.replace("=M", f"={args.refine_basis}")
        if case.endswith("=M") and args.refine_removal > 0:
            case_name += f", refine_removal={args.refine_removal:g}"
        for kind in args.kinds:
            for n_trajectories in args.trajectories:
                found, errors, undecided = [], [], 0
                started = time.perf_counter()
                for seed in range(args.seeds):
                    data = make_point_on_surface(
                        n_trajectories, args.n_action, "sphere", random_state=seed
                    )
                    test = make_point_on_surface(
                        n_trajectories, args.n_action, "sphere", random_state=seed + 1000
                    )
                    model = _fit(
                        case,
                        kind,
                        data,
                        seed,
                        args.n_basis,
                        args.refine_basis,
                        args.refine_removal,
                    )
                    step2 = getattr(model, "constraint_", model)
                    undecided += step2.identifiability_ == "rank rule undecided"
                    found.append(int(model.n_constraints_))
                    N = model.predict_projection(test.X)
                    errors.append(metrics.nppe(test.N, N, test.Pi, test.U))
                    refinement = getattr(model, "refinement_", None) or {}
                    if args.shares and "rank_costs" in refinement:
                        costs = refinement["rank_costs"]
                        trace = rank_trace_text(costs, refinement["rank_energies"])
                        print(
                            f"  seed {seed}: S = {found[-1]}, NPPE {errors[-1]:.2g}, E(0) "
                            f"{costs[0]:.2g}; {trace}",
                            flush=True,
                        )
                seconds = (time.perf_counter() - started) / args.seeds
                right = sum(s == 1 for s in found)
                print(
                    f"| {case_name} | {kind} | {n_trajectories} | {right}/{len(found)} | "
                    f"{np.median(errors):.2g} | {np.max(errors):.2g} | {undecided} | "
                    f"{seconds:.1f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
