"""Whether cclearn's learn Λ of ``cclearn reproduce lwr`` warns where its S is wrong.

Run on demand:  python benchmarks/lwr_rank_warnings.py [--constraint position_tilt]
                [--trials 4 5 12 17 32 36 0 1 2 3]

For each trial (its index among the 50 of ``cclearn reproduce lwr``, seed 0) the training
data and step 1 are those of :func:`cclearn.experiments.lwr.lwr_trial`; the rows are then
chosen as ``ProjectionLearner(kind="selection", refine="rank")`` chooses them, with the
warnings it raises (``refine_fit`` on step 2 fitted with the experiment's tolerance). The
default trials are ``position_tilt``'s six with S = 6 in ``docs/results/lwr.json`` and
four with S right. About a minute per trial.
"""

from __future__ import annotations

import argparse
import warnings

from cclearn import ConstraintModel, IdentifiabilityWarning, ProjectionLearner
from cclearn.experiments._common import split_seed, trial_seeds
from cclearn.experiments.lwr import ARMS, LAMBDA_TOL, alpha_learner
from cclearn.systems.seven_dof import make_seven_dof

#: position_tilt's trials with S = 6 in docs/results/lwr.json, then four with S right
DEFAULT_TRIALS = [4, 5, 12, 17, 32, 36, 0, 1, 2, 3]


def trial(index: int, constraint: str) -> tuple[int, int, list[str]]:
    """(index, S chosen, the reasons of the IdentifiabilityWarnings raised)."""
    chain = ARMS["iiwa14"]()
    train_seed, _, model_seed = split_seed(trial_seeds(0, 50)[index], 3)
    train = make_seven_dof(constraint, 50, random_state=train_seed, arm=chain, n_steps=50)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentifiabilityWarning)
        alpha = alpha_learner(model_seed).fit(train.X, train.U)
    U_ts, U_ns = alpha.decompose(train.X, train.U)
    selection = {"kind": "selection", "jacobian": chain.jacobian_function(), "tol": LAMBDA_TOL}
    step2 = ConstraintModel(**selection, random_state=alpha.constraint_.random_state)
    step2.fit(train.X, U_ns, U_ts)
    learner = ProjectionLearner(**selection, refine="rank", n_basis=100, random_state=model_seed)
    # the fitted state refine_fit reads, with lwr_trial's step 1 and step 2
    learner.null_space_, learner.constraint_ = alpha.null_space_, step2
    learner.n_constraints_ = step2.n_constraints_
    learner.n_features_in_, learner.n_action_ = train.X.shape[1], train.U.shape[1]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        learner.refine_fit(train.X, train.U)
    reasons = [w.message.reason for w in caught if issubclass(w.category, IdentifiabilityWarning)]
    return index, int(learner.n_constraints_), reasons


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--constraint", default="position_tilt")
    parser.add_argument("--trials", type=int, nargs="+", default=DEFAULT_TRIALS)
    args = parser.parse_args()
    print("| trial | S | warnings |\n|---|---|---|")
    for index in args.trials:
        index, found, reasons = trial(index, args.constraint)
        print(f"| {index} | {found} | {', '.join(reasons) or '-'} |", flush=True)


if __name__ == "__main__":
    main()
