"""Does reweighting the closed-form selection fit close its gap to Algorithm 1?

Run on demand:  python benchmarks/closed_form_reweighting.py

On the arm (25 training and 25 test trajectories, 40 basis functions, seeds 0–7, the (x, z)
and (x, θ) constraints), step 1 is fitted once per case; step 2 is then fitted by
Algorithm 1 (ConstraintModel), by the closed form (ClosedFormConstraint), and by the closed
form reweighted per sample by 1 / mean_s ‖J(xₙ)ᵀλ_s‖² with the current Λ (1 and 3 passes),
and the test NPPE of each is printed (mean and median).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from cclearn import ClosedFormConstraint, ConstraintModel, ProjectionLearner, metrics
from cclearn._validation import make_rng
from cclearn.systems import ThreeLinkArm, make_arm


def _projection(rows: np.ndarray, jacobians: np.ndarray) -> np.ndarray:
    A = np.einsum("st,ntq->nsq", rows, jacobians)
    return np.eye(jacobians.shape[2]) - np.linalg.pinv(A) @ A


def _reweighted(rows, jacobians, U_ns, n_rows):
    omega = 1.0 / np.mean(np.sum(np.einsum("st,ntq->nsq", rows, jacobians) ** 2, -1), -1)
    Z = np.einsum("ntq,nq->nt", jacobians, U_ns)
    M = (Z * omega[:, None]).T @ Z
    D = np.einsum("n,ntq,nsq->ts", omega, jacobians, jacobians)
    _, vectors = scipy.linalg.eigh(M, D)
    return scipy.linalg.orth(vectors[:, :n_rows]).T


def main() -> None:
    arm = ThreeLinkArm()
    errors: dict[str, list[float]] = {
        "iterative": [],
        "closed form": [],
        "1 pass": [],
        "3 passes": [],
    }
    for seed in range(8):
        for constraint in ("xz", "xtheta"):
            train = make_arm(constraint, 25, random_state=100 + seed)
            test = make_arm(constraint, 25, random_state=200 + seed)
            step1, _ = ProjectionLearner(n_basis=40, random_state=seed)._steps(make_rng(seed))
            step1.fit(train.X, train.U)
            U_ts, U_ns = step1.decompose(train.X, train.U)
            closed = ClosedFormConstraint("selection", jacobian=arm.jacobian)
            closed.fit(train.X, U_ns, U_ts)
            iterative = ConstraintModel("selection", jacobian=arm.jacobian, random_state=0)
            iterative.fit(train.X, U_ns, U_ts)
            J_train, J_test = arm.jacobian(train.X), arm.jacobian(test.X)

            def nppe(projection, test=test):
                return metrics.nppe(test.N, projection, test.Pi, test.U)

            errors["iterative"].append(nppe(iterative.predict_projection(test.X)))
            errors["closed form"].append(nppe(closed.predict_projection(test.X)))
            rows = closed.selection_
            for n_pass in range(1, 4):
                rows = _reweighted(rows, J_train, U_ns, closed.n_constraints_)
                if n_pass in (1, 3):
                    label = "1 pass" if n_pass == 1 else "3 passes"
                    errors[label].append(nppe(_projection(rows, J_test)))
    print("| step 2 | fits | mean NPPE | median NPPE |")
    print("|---|---|---|---|")
    for label, values in errors.items():
        print(f"| {label} | {len(values)} | {np.mean(values):.3g} | {np.median(values):.3g} |")


if __name__ == "__main__":
    main()
