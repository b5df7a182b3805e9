"""Does the fit say so when the constraint rows it keeps are noise?

Run on demand:  python benchmarks/noise_contrast.py [--seeds 3] [--groups free planes toy arm]

Both rules for S keep a row for the motion it takes out that is not a smooth function of x,
and noise is such motion, in every direction. The fits therefore weigh their rows against
it (:mod:`cclearn._noise_check`) and warn (``IdentifiabilityWarning``, "rows within the
noise") where they do not stand out:

* where ``refine="rank"`` chose S: ρ, the non-smooth motion of u its weakest row takes out
  over that left per free direction, below ``NOISE_CONTRAST`` = 2 on the fit's smooth
  functions and on ``RICHER_BASIS`` times as many;
* where Algorithm 1 did (the defaults) or the closed form: the task contrast of the
  weakest row, the task variation ũ_ts^⊥ along it over that left per free direction
  (``task_contrasts_`` of the fitted step 2), below 2;
* ("no null space left") where S = Q.

Groups:

* ``free``: a point moving freely in R^Q (Q = 2, 3, 5; ``make_point_on_surface`` with
  ``n_constraints=0``: u = π, an attractor and a rotation, 30 trajectories of 40 steps;
  true S = 0), with Gaussian noise of standard deviation σ times the RMS action added to
  every component of u (σ = 0, 0.01, 0.1); the defaults (``refine="auto"``),
  ``method="closed_form"`` and ``refine="rank", task_weight="auto"``;
* ``planes``: ``make_point_on_surface`` planes (Q = 3 with S = 1, Q = 5 with S = 2; 30
  trajectories) with the same noise, the same three fittings;
* ``grid`` (not run by default: about 45 min with ``--jobs 2``): the defaults only, on
  planes (Q, S) = (3, 1), (4, 1), (4, 2), (5, 1), (5, 2), (5, 3), (7, 2), (7, 3) from 30
  and 100 trajectories at σ = 0, 0.01, 0.05 and 0.1, and on spheres in R^3 and R^5 (30
  trajectories, σ = 0 and 0.01); it ends with the count of fits flagged ("rows within
  the noise") among those with S right and those with S wrong, per noise level, and
  the fits where the floor of strong task directions raised the S that the refinement's
  rule chose between step 2's runs (``refinement_["rank_rule"]``, ``["task_span_floor"]``),
  and those where the S found was lowered to the directions that stand out of noisy task
  variation (``refinement_["task_span_cap"]``);
  ``--objective`` chooses the rows' objective (default ``"auto"``, the library's;
  ``--objective ns`` fits them with eq. (7) alone, the paper's);
* ``sphere``: a point on the unit sphere in R^3 (30 trajectories, noise-free), the
  defaults, whose rows are far from the sphere's normal (the limitations guide);
* ``toy``: the paper's limit-cycle toy (150 points, the protocol of ``cclearn reproduce
  toy``: a constant constraint, 16 basis functions) at the noise levels of ``cclearn
  reproduce sweep-noise`` (noise added to π, its variance that share of u's);
* ``arm``: the three-link arm (50 trajectories, 100 basis functions, the defaults), each
  constraint;
* ``algorithm1``: fits whose S Algorithm 1 chose right: the wiping test's arm
  (``make_wiping``, 20 × 150 samples, the table's normal a row with b = 0; kind
  ``"selection"``, whose rule does not use the task variation, so ρ here is on E, and no
  check runs), the toy with 80 points and 6 basis functions, and with 300 points and 8
  (S right, rows far off);
* ``lwr`` (not run by default: slow): the 7-joint arm of ``cclearn reproduce lwr``, each
  constraint, fitted as a user would fit cclearn's learn Λ there
  (``ProjectionLearner("selection", refine="rank")`` with the experiment's basis and
  ``task_weight``; training data made as one of its trials makes them, for seeds 0, 1, …).

Prints one row per case and fitting: S per seed; per seed, for Algorithm 1's S the task
contrast of its weakest row (and of its strongest), else ρ of the weakest row on step 1's
smooth functions (NaN: S = 0 or S = Q); ρ of each row
(:func:`cclearn._noise_check.row_contrasts`) for the seed whose weakest row is weakest;
the median NPPE on the training states (against the true N and π; NaN where the data
have none); and the reasons of the ``IdentifiabilityWarning`` raised per seed.
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections import Counter
from types import SimpleNamespace

import numpy as np
from joblib import Parallel, delayed

from cclearn import IdentifiabilityWarning, ProjectionLearner
from cclearn._constraints import ROW_OBJECTIVES
from cclearn._noise_check import ROWS_WITHIN_NOISE, noise_contrast, row_contrasts
from cclearn.metrics import nppe
from cclearn.systems import make_arm, make_point_on_surface, make_toy

RANK = {"refine": "rank", "task_weight": "auto"}
FITTINGS = (("defaults", {}), ("closed form", {"method": "closed_form"}), ("refine=rank", RANK))
NOISE = (0.0, 0.01, 0.1)
N_BASIS = {2: 16, 3: 16, 4: 20, 5: 24, 7: 32}
GRID = ((3, 1), (4, 1), (4, 2), (5, 1), (5, 2), (5, 3), (7, 2), (7, 3))
GRID_NOISE = (0.0, 0.01, 0.05, 0.1)


def noisy(U, sigma: float, seed: int):
    """U plus Gaussian noise of standard deviation σ · RMS(u) in every component."""
    if sigma == 0:
        return U
    rng = np.random.default_rng([seed, 1])
    scale = sigma * np.sqrt(np.mean(np.sum(U**2, axis=1)))
    return U + scale * rng.standard_normal(U.shape)


def fit(X, U, truth=None, **params):
    """The fitted model, its contrasts, its NPPE and the reasons of the warnings it raised."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        model = ProjectionLearner(**params).fit(X, U)
    reasons = sorted(
        {w.message.reason for w in caught if issubclass(w.category, IdentifiabilityWarning)}
    )
    spectral, k = model.null_space_._smooth_coordinates(X)
    rows = model.constraint_.predict_constraint(X)
    task = getattr(model.constraint_, "task_contrasts_", None)
    if task is not None:  # Algorithm 1 chose S: its weakest row, on the task variation
        rho = f"{np.min(task):.3g} ({np.max(task):.3g})" if task.size else "nan"
    else:
        rho = f"{noise_contrast(rows, U, spectral.left[:, :k]):.3g}"
    error = float("nan")
    if truth is not None:
        error = nppe(truth.N, model.predict_projection(X), truth.Pi, truth.U)
    return model, (rho, row_contrasts(rows, U, spectral.left[:, :k])), error, reasons


def grid_planes() -> list[tuple[int, int, float, int]]:
    """The planes of the ``grid`` group: (Q, S, σ, trajectories)."""
    return [(q, s_true, sigma, n_traj) for q, s_true in GRID
            for sigma in GRID_NOISE for n_traj in (30, 100)]  # fmt: skip


def grid_fit(surface, q: int, s_true: int, sigma: float, n_trajectories: int, seed: int,
             objective: str = "auto"):  # fmt: skip
    """One fit of the ``grid`` group (the defaults, with rows fitted on ``objective``), as
    :func:`fit` returns it (the model reduced to its S, so that it travels back from a
    worker)."""
    data = make_point_on_surface(n_trajectories, q, surface, n_constraints=s_true,
                                 random_state=seed)  # fmt: skip
    model, rhos, error, reasons = fit(
        data.X,
        noisy(data.U, sigma, seed),
        data,
        n_basis=N_BASIS[q],
        objective=objective,
        random_state=seed,
    )
    refinement = model.refinement_ or {}
    choice = (refinement.get("rank_rule"), refinement.get("task_span_floor"))
    reduced = SimpleNamespace(
        n_constraints_=model.n_constraints_, choice=choice, cap=refinement.get("task_span_cap")
    )
    return reduced, rhos, error, reasons


def row(label: str, true_s: int, results, seconds: float) -> None:
    found = [m.n_constraints_ for m, _, _, _ in results]
    rhos = " ".join(rho for _, (rho, _), _, _ in results)
    weakest = min(
        (contrasts for _, (_, contrasts), _, _ in results if contrasts.size),
        key=np.min,
        default=np.zeros(0),
    )
    per_row = " ".join(f"{value:.3g}" for value in weakest) or "-"
    error = np.median([e for _, _, e, _ in results])
    reasons = " | ".join(", ".join(r) or "-" for _, _, _, r in results)
    right = sum(s == true_s for s in found)
    print(
        f"| {label} | {true_s} | {right}/{len(found)} | {found} | {rhos} | {per_row} "
        f"| {error:.2g} | {reasons} | {seconds:.1f} |",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--groups",
        nargs="+",
        default=["free", "planes", "toy", "arm"],
        choices=["free", "planes", "grid", "sphere", "toy", "arm", "algorithm1", "lwr"],
    )
    parser.add_argument("--jobs", type=int, default=1, help="fits at once (grid only)")
    parser.add_argument(
        "--objective",
        default="auto",
        choices=ROW_OBJECTIVES,
        help="the rows' objective in the grid (ConstraintModel's objective; default 'auto')",
    )
    args = parser.parse_args()
    seeds = range(args.seeds)
    print(
        "| case | true S | S right | S per seed | contrast per seed | ρ of each row, fit with "
        "the weakest row | NPPE median | warnings per seed | s per fit |"
    )
    print("|---|---|---|---|---|---|---|---|---|")

    def case(label, true_s, make, **params):
        start = time.perf_counter()
        results = []
        for seed in seeds:
            X, U, truth = make(seed)
            results.append(fit(X, U, truth, random_state=seed, **params))
        row(label, true_s, results, (time.perf_counter() - start) / len(seeds))

    if "free" in args.groups:
        for name, params in FITTINGS:
            for q in (2, 3, 5):
                for sigma in NOISE:

                    def make(seed, q=q, sigma=sigma):
                        data = make_point_on_surface(30, q, n_constraints=0, random_state=seed)
                        return data.X, noisy(data.U, sigma, seed), data

                    case(
                        f"free, Q = {q}, σ = {sigma}, {name}",
                        0,
                        make,
                        n_basis=N_BASIS[q],
                        **params,
                    )
    if "planes" in args.groups:
        for q, s_true in ((3, 1), (5, 2)):
            for sigma in NOISE:

                def make(seed, q=q, s_true=s_true, sigma=sigma):
                    data = make_point_on_surface(30, q, n_constraints=s_true, random_state=seed)
                    return data.X, noisy(data.U, sigma, seed), data

                for name, params in FITTINGS:
                    label = f"planes, Q = {q}, σ = {sigma}, {name}"
                    case(label, s_true, make, n_basis=N_BASIS[q], **params)
    if "grid" in args.groups:
        cases = [("plane", *case) for case in grid_planes()]
        cases += [("sphere", q, 1, sigma, 30) for q in (3, 5) for sigma in (0.0, 0.01)]
        run = Parallel(n_jobs=args.jobs)  # n_jobs=1: in this process, one fit after another
        tally, raised, capped = Counter(), [], []
        for surface, q, s_true, sigma, n_traj in cases:
            start = time.perf_counter()
            todo = [(surface, q, s_true, sigma, n_traj, seed, args.objective) for seed in seeds]
            results = run(delayed(grid_fit)(*job) for job in todo)
            label = f"{surface}s, Q = {q}, S = {s_true}, σ = {sigma}, {n_traj} trajectories"
            row(label, s_true, results, (time.perf_counter() - start) / len(todo))
            for seed, (model, _, _, reasons) in zip(seeds, results, strict=True):
                rule, floor = model.choice
                if floor is not None and floor > rule:
                    raised.append((label, seed, rule, floor, model.n_constraints_))
                if model.cap is not None:
                    capped.append((label, seed, *model.cap, s_true))
                key = (surface, sigma, model.n_constraints_ == s_true)
                tally[key + ("fits",)] += 1
                tally[key + ("flagged",)] += ROWS_WITHIN_NOISE in reasons
        print("\n| surface | σ | S right: flagged / fits | S wrong: flagged / fits |")
        print("|---|---|---|---|")
        for surface, sigma in sorted({key[:2] for key in tally}):
            cells = [
                f"{tally[(surface, sigma, right, 'flagged')]} / "
                f"{tally[(surface, sigma, right, 'fits')]}"
                for right in (True, False)
            ]
            print(f"| {surface} | {sigma} | {cells[0]} | {cells[1]} |", flush=True)
        # where step 2's runs disagreed and the task directions raised the rule's S
        print("\n| case | seed | S by the refinement's rule | floor of strong task directions "
              "| S returned |")  # fmt: skip
        print("|---|---|---|---|---|")
        for label, seed, rule, floor, found in raised:
            print(f"| {label} | {seed} | {rule} | {floor} | {found} |")
        # where the S found was above the directions standing out of noisy task variation
        right = sum(kept == s_true for *_, kept, s_true in capped)
        print(f"\nS lowered to the standing task directions in {len(capped)} fits, right in "
              f"{right}:\n\n| case | seed | S found | S kept |\n|---|---|---|---|")  # fmt: skip
        for label, seed, found, kept, _ in capped:
            print(f"| {label} | {seed} | {found} | {kept} |")
    if "sphere" in args.groups:

        def make(seed):
            data = make_point_on_surface(30, 3, "sphere", random_state=seed)
            return data.X, data.U, data

        case("sphere, Q = 3, defaults", 1, make, n_basis=16)
    if "toy" in args.groups:
        for level in (0.0, 0.01, 0.02, 0.05, 0.1):

            def make(seed, level=level):
                data = make_toy(150, "limit_cycle", noise=level, random_state=seed)
                return data.X, data.U, data

            case(f"toy, noise {level}", 1, make, kind="state_independent", n_basis=16)
    if "arm" in args.groups:
        for constraint in ("xz", "xtheta", "ztheta"):

            def make(seed, constraint=constraint):
                data = make_arm(constraint, n_trajectories=50, random_state=seed)
                return data.X, data.U, data

            case(f"arm, {constraint}", 2, make, n_basis=100)
    if "algorithm1" in args.groups:
        from cclearn.experiments.wiping import _step1
        from cclearn.systems.wiping import Table, WipingArm, make_wiping

        arm = WipingArm()

        def wiping(seed):
            data = make_wiping(Table(20.0, 0.0, -0.04), 20, 150, arm=arm, random_state=3 + seed)
            return data.X, data.U, data

        selection = {"jacobian": arm.chain.jacobian_function(), "refine": False}
        case("wiping arm, Algorithm 1", 3, wiping, kind="selection", null_space=_step1(50),
             **selection)  # fmt: skip
        for n, n_basis in ((80, 6), (300, 8)):

            def toy(seed, n=n):
                data = make_toy(n, "limit_cycle", random_state=seed)
                return data.X, data.U, data

            case(f"toy, {n} points, {n_basis} functions", 1, toy, n_basis=n_basis, n_restarts=1)
    if "lwr" in args.groups:
        from cclearn.experiments._common import split_seed
        from cclearn.experiments.lwr import ARMS, TASK_WEIGHT
        from cclearn.systems import make_seven_dof
        from cclearn.systems.seven_dof import SEVEN_DOF_CONSTRAINTS

        chain = ARMS["iiwa14"]()
        for constraint in SEVEN_DOF_CONSTRAINTS:

            def make(seed, constraint=constraint):
                train_seed = split_seed(seed, 3)[0]  # the trial's training data
                data = make_seven_dof(constraint, 50, random_state=train_seed, arm=chain)
                return data.X, data.U, data

            true_s = len(make_seven_dof(constraint, 1, n_steps=2, arm=chain).A[0])
            case(
                f"lwr, {constraint}",
                true_s,
                make,
                kind="selection",
                jacobian=chain.jacobian_function(),
                refine="rank",
                n_basis=100,
                task_weight=TASK_WEIGHT,
            )


if __name__ == "__main__":
    main()
