"""Time and peak memory of a full fit (step 1 and step 2) on the 7-joint arm, N = 10³ … 10⁶.

For each size one process simulates N samples of the iiwa under the position constraint
(``cclearn.systems.make_seven_dof``, 50 steps per trajectory) and saves the states and
actions; a fresh process (so that its peak resident memory is the fit's own) loads them,
fits ``ProjectionLearner("selection", n_basis=100, jacobian=...)`` (step 1, the null-space
component; step 2, Λ with the arm's Jacobian) on 2 BLAS threads and scores it on 2,500
fresh test samples. Printed: seconds for the data and for the fit, the fit process's peak
memory (MB) and its growth over the process after imports and loading, S found and the
test NNCE and NPPE; with ``--figure``, time and memory against N on log-log axes, with a
line of slope 1 for reference. ``--task-weight`` sets step 1's ``task_weight`` (a number or
"auto"; "auto", as in ``cclearn reproduce lwr``, if not given: with the library default 0
step 1 collapses to ũ_ns ≈ 0 on these data, ``benchmarks/large_n_step1.py``). ``--refine``
sets ``ProjectionLearner(refine=...)``: "rank" (the default, cclearn's learn Λ in
``cclearn reproduce lwr``) chooses S and Λ by the refinement; "auto" refines at step 2's S.

    python benchmarks/million_samples.py [--sizes 1000 10000 100000 1000000] [--figure PATH]
        [--task-weight auto|τ] [--refine rank|auto]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time

CONSTRAINT = "position"


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def make_data(n_samples: int, seed: int, folder: str) -> float:
    """Simulate the training and test sets into ``folder``; return the seconds taken."""
    import numpy as np

    from cclearn.systems import make_seven_dof

    started = time.perf_counter()
    train = make_seven_dof(CONSTRAINT, n_trajectories=n_samples // 50, random_state=seed)
    test = make_seven_dof(CONSTRAINT, n_trajectories=50, random_state=seed + 1)
    seconds = time.perf_counter() - started
    np.save(f"{folder}/X.npy", train.X)
    np.save(f"{folder}/U.npy", train.U)
    np.save(f"{folder}/ns_energy.npy", np.sum(train.U_ns**2))  # for the energy shares
    np.savez(f"{folder}/test.npz", X=test.X, U=test.U, U_ns=test.U_ns, N=test.N, Pi=test.Pi)
    return seconds


def fit(folder: str, seed: int, task_weight: str = "auto", refine: str = "rank") -> dict:
    """Load the data of ``folder``, fit, score: time and memory of this process."""
    import numpy as np
    from threadpoolctl import threadpool_limits

    from cclearn import ProjectionLearner, metrics
    from cclearn.kinematics import iiwa14

    arm = iiwa14()
    X, U = np.load(f"{folder}/X.npy"), np.load(f"{folder}/U.npy")
    test = np.load(f"{folder}/test.npz")
    baseline = _peak_mb()
    model = ProjectionLearner(
        "selection",
        n_basis=100,
        jacobian=arm.jacobian_function(),
        task_weight=task_weight if task_weight == "auto" else float(task_weight),
        refine=refine,
        random_state=seed,
    )
    started = time.perf_counter()
    with threadpool_limits(2):
        model.fit(X, U)
    fit_seconds = time.perf_counter() - started
    projection = model.predict_projection(test["X"])
    return {
        "n_samples": int(X.shape[0]),
        "fit_s": fit_seconds,
        "peak_mb": _peak_mb(),
        "growth_mb": _peak_mb() - baseline,
        "n_constraints": int(model.n_constraints_),
        "nnce": metrics.nnce(test["U_ns"], model.predict_null_space(test["X"]), test["U"]),
        "nppe": metrics.nppe(test["N"], projection, test["Pi"], test["U"]),
        # step 1's choice of task weight and its inputs (choose_task_weight), the
        # energies as shares of the true u_ns energy of the training rows
        "task_weight": float(model.null_space_.task_weight_),
        "energy_shares": [
            float(e) / float(np.load(f"{folder}/ns_energy.npy"))
            for e in model.null_space_.task_weight_energies_
        ],
        "costs": [float(c) for c in model.null_space_.task_weight_costs_],
    }


def plot(rows: list[dict], path: str) -> None:
    import numpy as np

    from cclearn._plotting import new_figure, save_figure

    n = np.array([r["n_samples"] for r in rows], dtype=float)
    figure = new_figure((9.0, 3.6))
    for axis, key, label in zip(
        figure.subplots(1, 2),
        ("fit_s", "growth_mb"),
        ("fit time (s)", "peak memory of the fit (MB)"),
        strict=True,
    ):
        values = np.array([r[key] for r in rows], dtype=float)
        axis.loglog(n, values, "o-", label="measured")
        axis.loglog(n, values[-1] * n / n[-1], "k:", label="slope 1 (linear)")
        axis.set_xlabel("training samples N")
        axis.set_ylabel(label)
        axis.legend(fontsize="small")
    figure.suptitle(f"iiwa 14, {CONSTRAINT} constraint: full fit against N", fontsize="medium")
    save_figure(figure, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000, 1000000])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--figure", help="Write the time and memory plot here (PNG).")
    parser.add_argument("--data", nargs=2, help=argparse.SUPPRESS)  # N FOLDER
    parser.add_argument("--fit", help=argparse.SUPPRESS)  # FOLDER
    parser.add_argument("--task-weight", default="auto")
    parser.add_argument("--refine", choices=["auto", "rank"], default="rank")
    args = parser.parse_args()
    if args.data is not None:
        print(json.dumps({"data_s": make_data(int(args.data[0]), args.seed, args.data[1])}))
        return
    if args.fit is not None:
        print(json.dumps(fit(args.fit, args.seed, args.task_weight, args.refine)))
        return
    rows = []
    print(
        f"{'N':>9s} {'data s':>7s} {'fit s':>8s} {'peak MB':>8s} {'growth MB':>9s} "
        f"{'S':>2s} {'NNCE':>9s} {'NPPE':>9s} {'τ kept':>7s}  ũ_ns energy share per τ"
    )

    def child(*options: str) -> dict:
        output = subprocess.run(
            [
                sys.executable,
                __file__,
                "--seed",
                str(args.seed),
                "--task-weight",
                args.task_weight,
                "--refine",
                args.refine,
                *options,
            ],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        return json.loads(output.strip().splitlines()[-1])

    for n_samples in args.sizes:
        with tempfile.TemporaryDirectory() as folder:
            row = child("--data", str(n_samples), folder) | child("--fit", folder)
        rows.append(row)
        print(
            f"{row['n_samples']:9d} {row['data_s']:7.1f} {row['fit_s']:8.1f} "
            f"{row['peak_mb']:8.0f} {row['growth_mb']:9.0f} {row['n_constraints']:2d} "
            f"{row['nnce']:9.2e} {row['nppe']:9.2e} {row['task_weight']:7g}  "
            + " ".join(f"{share:.3f}" for share in row["energy_shares"]),
            flush=True,
        )
    if args.figure:
        plot(rows, args.figure)
        print(f"figure written to {args.figure}")


if __name__ == "__main__":
    main()
