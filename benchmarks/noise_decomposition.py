"""Where the error of Fig. 6 (right) comes from: oracles on the same noisy toy trials.

Limit-cycle toy, 150 training and 150 noise-free test points, the trials (seeds) of
``cclearn reproduce sweep-noise``. For each noise level and trial, the same data go
through:

* ``oracle u_ns``: step 2 on the true (noisy) u_ns = N(π + ε) and u_ts = u − u_ns, rank rule;
* ``oracle smooth u_ns``: step 2 on N π_clean (the best a smooth step 1 could return) and
  u − N π_clean (which then holds the noise N ε), rank rule;
* ``oracle smooth u_ns, refined``: the same followed by the refinement (step 1's basis);
* ``learnt``: the pipeline (step 1, step 2 with the rank rule) unrefined and refined;
* ``learnt, S = 1``: step 2 on learnt ũ_ns with S forced, unrefined and refined;
* ``refined from true α``: the refinement started at the true constraint (the offset
  of the refinement criterion's own minimum);
* ``eigen limit``: the constant constraint that maximises the non-smooth energy of u
  along it, the top eigenvector of Rᵀ R, R = (I − Z Zᵀ) U with Z step 1's smooth
  functions: the closed-form minimum of the refinement criterion for a constant
  constraint and the direction eq. (5) tilts away from.

and step 1 alone: NNCE, the share of ũ_ns energy along the true constraint α (training
rows, ``tilt``), the median angle of ũ_ns(x_n) to the null direction, and the rank its
folds chose. The rank rule's quantities (cf. ``noise_rank_rule.py``): eq. (7) at the
fitted vector against the varying task motion that vector explains, and whether the
paper's rule (eq. (9) on raw ũ_ts, no smooth part removed) would keep that vector.

Prints per noise level: median, mean and failure share (NPPE > 1e-2, or S ≠ 1) of each.

    python benchmarks/noise_decomposition.py [--trials 20] [--levels 0.01 0.02 0.05]
"""

from __future__ import annotations

import argparse
import copy
import warnings

import numpy as np

from cclearn import ConstraintModel, ProjectionLearner, metrics
from cclearn._objectives import objective_terms
from cclearn._refine import refine_with_null_space
from cclearn.experiments._common import projection_errors, split_seed, trial_seeds
from cclearn.systems import make_toy

FAIL = 1e-2


def _nppe(constraint_or_model, test) -> float:
    return projection_errors(constraint_or_model.predict_projection(test.X), test)["nppe"]


def _step2(X, U_ns, U_ts, seed, **options) -> ConstraintModel:
    return ConstraintModel("state_independent", 16, random_state=seed, **options).fit(
        X, U_ns, U_ts
    )


def _angle_to(direction, alpha) -> float:
    """Degrees between the line of a constant unit ``direction`` and that of ``alpha``."""
    return float(np.degrees(np.arccos(min(1.0, abs(float(direction @ alpha))))))


def trial(seed: int, level: float) -> dict[str, float]:
    train_seed, test_seed, model_seed = split_seed(seed, 3)
    train = make_toy(150, "limit_cycle", noise=level, random_state=train_seed)
    test = make_toy(150, "limit_cycle", theta=train.info["theta"], random_state=test_seed)
    alpha = train.info["alpha"]
    null = np.array([-alpha[1], alpha[0]])
    row: dict[str, float] = {}

    # oracles on the true components
    oracle = _step2(train.X, train.U_ns, train.U - train.U_ns, model_seed)
    row["oracle u_ns: NPPE"] = _nppe(oracle, test)
    row["oracle u_ns: S = 1"] = float(oracle.n_constraints_ == 1)
    smooth_ns = np.einsum("nij,nj->ni", train.N, train.info["per_sample"]["Pi_clean"])
    smooth = _step2(train.X, smooth_ns, train.U - smooth_ns, model_seed)
    row["oracle smooth u_ns: NPPE"] = _nppe(smooth, test)
    row["oracle smooth u_ns: S = 1"] = float(smooth.n_constraints_ == 1)

    # the pipeline, unrefined then refined (one fit)
    model = ProjectionLearner("state_independent", 16, refine=False, random_state=model_seed)
    model.fit(train.X, train.U)
    step1 = copy.deepcopy(model.null_space_)
    U_ns = step1.predict(train.X)
    row["step 1: NNCE"] = metrics.nnce(test.U_ns, step1.predict(test.X), test.U)
    row["step 1: tilt (share along α)"] = float(np.sum((U_ns @ alpha) ** 2) / np.sum(U_ns**2))
    cosines = np.abs(U_ns @ null) / np.maximum(np.linalg.norm(U_ns, axis=1), 1e-300)
    row["step 1: median angle (deg)"] = float(
        np.median(np.degrees(np.arccos(np.minimum(cosines, 1))))
    )
    row["step 1: chosen rank"] = float(np.max(step1.ranks_))
    row["learnt: NPPE"] = _nppe(model, test)
    row["learnt: S = 1"] = float(model.n_constraints_ == 1)
    trace = model.constraint_.rank_trace_
    row["rule: eq. (7) at vector 1"] = float(trace["ns"][1])
    row["rule: task variation explained"] = float(trace["ts"][0] - trace["ts"][1])
    # the paper's rule, eq. (9) on raw ũ_ts, for the same first vector
    vector = model.constraint_.predict_constraint(train.X) if model.n_constraints_ else None
    if vector is None:
        vector = _step2(train.X, U_ns, train.U - U_ns, model_seed, n_constraints=1)
        vector = vector.predict_constraint(train.X)
    raw = objective_terms(vector[:, :1], U_ns, train.U - U_ns)["combined"]
    row["paper's rule (raw ũ_ts): S = 1"] = float(
        raw < objective_terms(vector[:, :0], U_ns, train.U - U_ns)["combined"]
    )
    model.refine_fit(train.X, train.U)
    row["learnt, refined: NPPE"] = _nppe(model, test)

    # S forced to 1
    forced = _step2(train.X, U_ns, train.U - U_ns, model_seed, n_constraints=1)
    row["S = 1: NPPE"] = _nppe(forced, test)
    row["S = 1: angle (deg)"] = _angle_to(forced.predict_constraint(test.X[:1])[0, 0], alpha)
    refine_with_null_space(forced, copy.deepcopy(step1), train.X, train.U, model_seed)
    row["S = 1, refined: NPPE"] = _nppe(forced, test)
    row["S = 1, refined: angle (deg)"] = _angle_to(
        forced.predict_constraint(test.X[:1])[0, 0], alpha
    )

    # the refinement from the truth, and from the oracle smooth u_ns' fit
    truth = _step2(train.X, train.U_ns, train.U - train.U_ns, model_seed, n_constraints=1)
    refine_with_null_space(truth, copy.deepcopy(step1), train.X, train.U, model_seed)
    row["refined from true α: NPPE"] = _nppe(truth, test)
    row["refined from true α: angle (deg)"] = _angle_to(
        truth.predict_constraint(test.X[:1])[0, 0], alpha
    )

    # the closed-form minimum of the refinement criterion (constant constraint)
    spectral, k = step1._smooth_coordinates(train.X)
    Z = spectral.left[:, :k]
    R = train.U - Z @ (Z.T @ train.U)
    top = np.linalg.eigh(R.T @ R)[1][:, -1]
    row["eigen limit: angle (deg)"] = _angle_to(top, alpha)
    row["non-smooth energy along α"] = float(np.sum((R @ alpha) ** 2))
    row["non-smooth energy along null"] = float(np.sum((R @ null) ** 2))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--levels", type=float, nargs="+", default=[0.01, 0.02, 0.05])
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    seeds = trial_seeds(0, args.trials)
    for level in args.levels:
        rows = [trial(seed, level) for seed in seeds]
        print(f"\nnoise {level:g}, {args.trials} trials")
        print(f"  {'quantity':36s} {'median':>10s} {'mean':>10s} {'failed':>7s}")
        for key in rows[0]:
            values = np.array([row[key] for row in rows])
            if key.endswith("NPPE"):
                failed = f"{np.mean(values > FAIL):7.2f}"
            elif key.endswith("S = 1"):
                failed = f"{np.mean(values < 1):7.2f}"
            else:
                failed = f"{'':7s}"
            print(f"  {key:36s} {np.median(values):10.3g} {values.mean():10.3g} {failed}")


if __name__ == "__main__":
    main()
