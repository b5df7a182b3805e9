"""The refinement on a whole sphere: how rich its smooth functions must be, and how long
it must run, for the true constraint to be its minimum and to be reached.

Run on demand:  python benchmarks/sphere_refine_basis.py [--seeds 4] [--trajectories 150]
    [--sizes 16 50 100 200] [--iterations 20 200] [--continuation] [--directions]

For each seed: step 1 (``NullSpaceComponent(16, linear_features=True,
task_weight="auto")``) and step 2 (``ConstraintModel("vector_field", 16,
linear_features=True, n_constraints=1)``) on ``make_point_on_surface(surface="sphere")``,
then the refinement of that row (``cclearn._refine.refine_constraint``) against the
orthonormal span of M normalised RBFs with linear features (M from ``--sizes``), capped at
each of ``--iterations`` (the library's cap is ``cclearn._refine._MAX_ITER``, 20). Prints
the refined row's NPPE on test data and its criterion E = Σ‖(I − Z Zᵀ) Ñ u‖² / Σ‖u‖²
beside E at the row fitted to the true components (the true normal to rounding): where
E(true) is the lower, the criterion is right and only the search falls short. With
``--continuation`` each seed's row is refined against the sizes in turn (each stage
starting where the last ended, capped at the first of ``--iterations``). With
``--directions`` it prints instead, per size, how many directions the RBFs (with x) span
at each width of ``cclearn._refine.SMOOTH_WIDTHS`` (singular values above 1e-10 times the
largest), on the first seed's data.
"""

from __future__ import annotations

import argparse
import copy
import warnings

import numpy as np

import cclearn._refine as refine_module
from cclearn import ConstraintModel, NullSpaceComponent, metrics
from cclearn._basis import RadialBasis
from cclearn.systems import make_point_on_surface


def _criterion(model, X, U, smooth) -> float:
    rows = model._rows(X)
    projected = U - np.einsum("nsq,nsr,nr->nq", rows, rows, U)
    rest = projected - smooth @ (smooth.T @ projected)
    return float(np.sum(rest**2) / np.sum(U**2))


def _print_directions(args) -> None:
    data = make_point_on_surface(args.trajectories, 3, "sphere", random_state=0)
    widths = refine_module.SMOOTH_WIDTHS
    print("| M | " + " | ".join(f"width {w:.3g}" for w in widths) + " |")
    print("|---|" + "---|" * len(widths))
    for size in args.sizes:
        centres = RadialBasis(size).fit(data.X, np.random.default_rng(0)).centres
        cells = []
        for width in widths:
            basis = RadialBasis(size, width_scale=width, linear_features=True)
            basis.set_params(centres, None, data.X)
            values = np.linalg.svd(basis.transform(data.X), compute_uv=False)
            cells.append(f"{int(np.sum(values > 1e-10 * values[0]))} of {size + 3}")
        print(f"| {size} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--trajectories", type=int, default=150)
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 50, 100, 200])
    parser.add_argument("--iterations", type=int, nargs="+", default=[20, 200])
    parser.add_argument("--continuation", action="store_true")
    parser.add_argument("--directions", action="store_true")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    if args.directions:
        _print_directions(args)
        return
    print("| seed | step 2 NPPE | M | cap | iterations | NPPE | E | E at the true row |")
    print("|---|---|---|---|---|---|---|---|")
    default_cap = refine_module._MAX_ITER
    try:
        for seed in range(args.seeds):
            data = make_point_on_surface(args.trajectories, 3, "sphere", random_state=seed)
            test = make_point_on_surface(args.trajectories, 3, "sphere", random_state=seed + 1000)
            step1 = NullSpaceComponent(16, linear_features=True, task_weight="auto")
            step1.set_params(random_state=seed).fit(data.X, data.U)
            U_ts, U_ns = step1.decompose(data.X, data.U)
            options = dict(linear_features=True, n_constraints=1, random_state=seed)
            start = ConstraintModel("vector_field", 16, **options).fit(data.X, U_ns, U_ts)
            true = ConstraintModel("vector_field", 16, **options)
            true.fit(data.X, data.U_ns, data.U_ts)
            start_error = metrics.nppe(test.N, start.predict_projection(test.X), test.Pi, test.U)
            caps = args.iterations[:1] if args.continuation else args.iterations
            model = copy.deepcopy(start)
            for size in args.sizes:
                basis = RadialBasis(size, linear_features=True)
                features = basis.fit(data.X, np.random.default_rng(0)).transform(data.X)
                smooth = np.linalg.svd(features, full_matrices=False)[0]
                at_true = _criterion(true, data.X, data.U, smooth)
                for cap in caps:
                    refine_module._MAX_ITER = cap
                    if not args.continuation:
                        model = copy.deepcopy(start)
                    result = refine_module.refine_constraint(model, data.X, data.U, smooth)
                    N = model.predict_projection(test.X)
                    error = metrics.nppe(test.N, N, test.Pi, test.U)
                    print(
                        f"| {seed} | {start_error:.2g} | {size} | {cap} | "
                        f"{result.n_evaluations} | {error:.2g} | "
                        f"{_criterion(model, data.X, data.U, smooth):.2g} | {at_true:.2g} |",
                        flush=True,
                    )
    finally:
        refine_module._MAX_ITER = default_cap


if __name__ == "__main__":
    main()
