"""How far true and surplus constraint rows lie from ``RANK_SHARE``, the rule of ``refine="rank"``.

For each problem, step 1 (``NullSpaceComponent``) and step 2 with every vector
(``ConstraintModel(n_constraints=max)``) are fitted; then the first S = 1, 2, … vectors are
refined (``cclearn._refine.refine_constraint``) and the share of the motion the S-th row
takes out of Ñ u that is not a smooth function of x is printed:

    (E(S − 1) − E(S)) / (P(S − 1) − P(S)),

E the part of Σ‖Ñ u‖² that step 1's basis does not explain and P = Σ‖Ñ u‖² (both over
Σ‖u‖²). ``refine_rank`` keeps a row while its share exceeds ``RANK_SHARE``. Printed per
fit: the shares of the true rows (the smallest matters), of the rows beyond them (the
largest matters), and S as ``refine="rank"`` and step 2's own rule (eq. (9)) choose it.

Problems: points on planes (``make_point_on_surface``, 30 trajectories; Q = 3 to 7), a
point on a sphere (150 trajectories, a state-dependent constraint, step 1 with
``task_weight="auto"``, 16 and 50 basis functions; printed also: E of the true Ñ u, the
floor the basis sets, against E(0)) and the 7-joint arm (``make_seven_dof``, the protocol
of ``cclearn reproduce lwr``: 50 trajectories of 50 steps, 100 basis functions, step 1
with ``task_weight="auto"``; trial seeds as there).

    python benchmarks/refine_rank_margins.py [--seeds 3] [--skip-arm]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from cclearn import ConstraintModel, NullSpaceComponent
from cclearn._refine import RANK_SHARE, non_smooth_shares, rank_by_refinement, refine_rank
from cclearn.experiments._common import split_seed, trial_seeds
from cclearn.kinematics import iiwa14
from cclearn.systems import make_point_on_surface, make_seven_dof

PLANES = [(3, 1, 16), (4, 2, 16), (5, 2, 24), (5, 3, 16), (5, 3, 24), (7, 1, 32), (7, 3, 32)]
SPHERE_BASES = (16, 50)
ARM = ["normal", "position", "wiping", "position_yaw", "position_tilt"]


def shares(full, step1, X, U):
    """Non-smooth share of the motion each of the first 1 … max rows takes out of Ñ u."""
    spectral, k = step1._smooth_coordinates(X)
    _, result = rank_by_refinement(full, X, U, spectral.left[:, :k], stop=False)
    return non_smooth_shares(result.rank_costs, result.rank_energies)


def report(label, true_s, values, ranked, step2, seconds):
    true_rows, surplus = values[:true_s], values[true_s:]
    print(
        f"{label:28s} {true_s:2d}  {np.min(true_rows):8.3f}  "
        f"{np.max(surplus) if surplus.size else float('nan'):8.4f}  {ranked:6d}  {step2:6d}"
        f"  {seconds:5.0f}",
        flush=True,
    )
    return np.min(true_rows), (np.max(surplus) if surplus.size else -np.inf)


def measure(label, true_s, data, step1, step2, full, started):
    """S by ``refine_rank`` and by step 2's own rule, and the shares of every row, printed."""
    ranked, _ = refine_rank(full, step1, data.X, data.U, update_null_space=False)
    values = shares(full, step1, data.X, data.U)
    seconds = time.perf_counter() - started
    return report(label, true_s, values, ranked.n_constraints_, step2.n_constraints_, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--skip-arm", action="store_true")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print(f"RANK_SHARE = {RANK_SHARE:g}")
    print(
        f"{'problem':28s} {'S':>2s}  {'min true':>8s}  {'max more':>8s}  {'rank':>6s}  "
        f"{'eq.(9)':>6s}  {'s':>5s}"
    )
    lows, highs = [], []
    for n_action, n_constraints, n_basis in PLANES:
        for seed in range(args.seeds):
            started = time.perf_counter()
            data = make_point_on_surface(
                30, n_action, "plane", n_constraints=n_constraints, random_state=seed
            )
            step1 = NullSpaceComponent(n_basis, random_state=seed).fit(data.X, data.U)
            U_ts, U_ns = step1.decompose(data.X, data.U)
            step2 = ConstraintModel("state_independent", random_state=seed).fit(data.X, U_ns, U_ts)
            full = ConstraintModel(
                "state_independent", n_constraints=n_action, random_state=seed
            ).fit(data.X, U_ns, U_ts)
            label = f"plane Q={n_action} basis {n_basis} seed {seed}"
            low, high = measure(label, n_constraints, data, step1, step2, full, started)
            lows.append(low)
            highs.append(high)
    for n_basis in SPHERE_BASES:
        for seed in range(args.seeds):
            started = time.perf_counter()
            data = make_point_on_surface(150, 3, "sphere", random_state=seed)
            step1 = NullSpaceComponent(n_basis, task_weight="auto", random_state=seed)
            step1.fit(data.X, data.U)
            U_ts, U_ns = step1.decompose(data.X, data.U)
            options = {"kind": "state_dependent", "n_basis": n_basis, "random_state": seed}
            step2 = ConstraintModel(**options).fit(data.X, U_ns, U_ts)
            full = ConstraintModel(**options, n_constraints=3).fit(data.X, U_ns, U_ts)
            ranked, result = refine_rank(full, step1, data.X, data.U, update_null_space=False)
            report(
                f"sphere basis {n_basis} seed {seed}",
                1,
                shares(full, step1, data.X, data.U),
                ranked.n_constraints_,
                step2.n_constraints_,
                time.perf_counter() - started,
            )
            spectral, k = step1._smooth_coordinates(data.X)
            smooth = spectral.left[:, :k]
            true_nu = np.einsum("nqr,nr->nq", data.N, data.U)
            floor = np.sum((true_nu - smooth @ (smooth.T @ true_nu)) ** 2) / np.sum(data.U**2)
            print(
                f"{'':28s}     E(0) {result.rank_costs[0]:.2e}, E of the true Ñ u {floor:.2e};"
                f" Σ‖N u‖² / Σ‖u‖² true {np.sum(true_nu**2) / np.sum(data.U**2):.3f}, "
                f"after one refined row {result.rank_energies[1]:.3f}"
            )
    if not args.skip_arm:
        arm = iiwa14()
        jacobian = arm.jacobian_function()
        for constraint in ARM:
            for trial, seed in enumerate(trial_seeds(0, 6)[: args.seeds]):
                started = time.perf_counter()
                train_seed, _, model_seed = split_seed(seed, 3)
                data = make_seven_dof(constraint, 50, random_state=train_seed, arm=arm)
                step1 = NullSpaceComponent(100, task_weight="auto", random_state=model_seed)
                step1.fit(data.X, data.U)
                U_ts, U_ns = step1.decompose(data.X, data.U)
                options = {"kind": "selection", "jacobian": jacobian, "tol": 3e-3}
                options["random_state"] = model_seed
                step2 = ConstraintModel(**options).fit(data.X, U_ns, U_ts)
                full = ConstraintModel(**options, n_constraints=6).fit(data.X, U_ns, U_ts)
                label, true_s = f"arm {constraint} trial {trial}", len(data.info["rows"])
                low, high = measure(label, true_s, data, step1, step2, full, started)
                lows.append(low)
                highs.append(high)
    print(
        f"smallest share of a true row {min(lows):.3f}; largest of a row too many "
        f"{max(highs):.4f}; RANK_SHARE {RANK_SHARE:g}"
    )


if __name__ == "__main__":
    main()
