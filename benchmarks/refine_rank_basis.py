"""Which smooth functions ``refine="rank"`` should weigh rows against: a trade-off, measured.

``refine_rank`` explains Ñ u by step 1's basis up to the rank step 1's fit chose (k). A
row too many takes out null-space motion, whose share not explained by those functions
is the basis misfit; where k is small that misfit can pass ``RANK_SHARE``. All the basis's
directions lower the misfit, but with few demonstrations they also fit part of the task
motion, which is what tells a true row. Printed per case, for both choices of the
functions: k, E of the true N u (the misfit floor, a share of Σ‖u‖²), the non-smooth
share of the motion each refined row takes out, the S chosen and the test NPPE.

Cases: ``cclearn reproduce lwr``'s `position_tilt` trials 4 and 5 (12 trials, seed 0: the
two where S came out 6) and trial 0, and the 800-sample `position_tilt` problem of
``tests/test_refine_rank.py`` (20 trajectories of 40 steps, 60 basis functions).

    python benchmarks/refine_rank_basis.py
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from cclearn import ConstraintModel, NullSpaceComponent, ProjectionLearner, metrics
from cclearn._refine import RANK_SHARE, non_smooth_shares, rank_by_refinement
from cclearn.experiments._common import split_seed, trial_seeds
from cclearn.kinematics import iiwa14
from cclearn.systems import make_seven_dof


def choose(full, smooth, X, U):
    """refine_rank's rule on the given smooth functions: shares, S and the constraint."""
    kept, result = rank_by_refinement(full, X, U, smooth)
    return non_smooth_shares(result.rank_costs, result.rank_energies), kept


def case(label, train, test, step1, full):
    spectral, k = step1._smooth_coordinates(train.X)
    true_nu = np.einsum("nqr,nr->nq", train.N, train.U)
    total = float(np.sum(train.U**2))
    for name, rank in (("fitted rank", k), ("all directions", spectral.rank(step1.rcond))):
        smooth = spectral.left[:, :rank]
        floor = np.sum((true_nu - smooth @ (smooth.T @ true_nu)) ** 2) / total
        shares, kept = choose(full, smooth, train.X, train.U)
        nppe = metrics.nppe(test.N, kept.predict_projection(test.X), test.Pi, test.U)
        print(
            f"{label:34s} {name:15s} k {rank:3d}  floor {floor:.1e}  shares "
            + " ".join(f"{s:.3f}" for s in shares)
            + f"  S {kept.n_constraints_}  NPPE {nppe:.1e}",
            flush=True,
        )


def main() -> None:
    warnings.simplefilter("ignore")
    arm = iiwa14()
    jacobian = arm.jacobian_function()
    seeds = trial_seeds(0, 12)
    print(f"RANK_SHARE = {RANK_SHARE:g}; true S = 5 throughout")
    for trial in (4, 5, 0):
        started = time.perf_counter()
        train_seed, test_seed, model_seed = split_seed(seeds[trial], 3)
        options = {"arm": arm, "n_steps": 50}
        train = make_seven_dof("position_tilt", 50, random_state=train_seed, **options)
        test = make_seven_dof("position_tilt", 50, random_state=test_seed, **options)
        # step 1 exactly as lwr_trial fits it (learn α's constraint on 2 functions: fast,
        # and step 1 does not depend on it)
        alpha = ProjectionLearner(
            kind="state_dependent",
            n_basis=100,
            task_weight="auto",
            constraint_basis=2,
            random_state=model_seed,
            refine=False,
        ).fit(train.X, train.U)
        U_ts, U_ns = alpha.decompose(train.X, train.U)
        full = ConstraintModel(
            kind="selection",
            jacobian=jacobian,
            n_constraints=6,
            tol=3e-3,
            random_state=alpha.constraint_.random_state,
        ).fit(train.X, U_ns, U_ts)
        case(f"lwr position_tilt trial {trial}", train, test, alpha.null_space_, full)
        print(f"{'':34s} ({time.perf_counter() - started:.0f} s)")
    train = make_seven_dof("position_tilt", 20, 40, arm=arm, random_state=5)
    test = make_seven_dof("position_tilt", 20, 40, arm=arm, random_state=6)
    step1 = NullSpaceComponent(60, random_state=0).fit(train.X, train.U)
    U_ts, U_ns = step1.decompose(train.X, train.U)
    full = ConstraintModel(
        kind="selection", jacobian=jacobian, n_constraints=6, tol=3e-3, random_state=0
    ).fit(train.X, U_ns, U_ts)
    case("800 samples, 60 functions", train, test, step1, full)


if __name__ == "__main__":
    main()
