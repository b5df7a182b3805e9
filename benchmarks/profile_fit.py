"""Where the time of the 2,500-point three-link-arm ProjectionLearner fit goes.

Run on demand:  python benchmarks/profile_fit.py [--seeds 0 1 2 3] [--top 20]

Fits ``ProjectionLearner(n_basis=100, random_state=seed)`` on
``make_arm("xz", n_trajectories=50, random_state=seed)`` (the "arm" case of
``bench_fit.py``) under cProfile and prints, per fit (seconds averaged over the seeds,
cProfile's overhead included), the cumulative time of the parts that dominate it, then the
functions with the most time of their own. BLAS and LAPACK calls made through SciPy's
wrappers are counted in the Python function that makes them.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

#: (label, file ending, function name): cumulative time of these functions.
PARTS = [
    ("whole fit", "_projection.py", "fit"),
    ("step 1 (NullSpaceComponent.fit)", "_null_space.py", "fit"),
    ("step 2 (ConstraintModel.fit)", "_constraints.py", "fit"),
    ("refinement (refine_with_null_space)", "_refine.py", "refine_with_null_space"),
    ("Gauss-Newton matrices, steps 1 and 2 (syrk)", "_optimize.py", "gauss_newton_system"),
    ("refinement's Gauss-Newton system", "_refine.py", "system"),
    ("  of which J_v'J_v (kronecker_gram)", "_optimize.py", "kronecker_gram"),
    ("damped steps (Cholesky factorisations)", "_optimize.py", "step"),
    ("step 1 residuals (null_space_residuals)", "_null_space.py", "null_space_residuals"),
    ("step 2 residuals (_vector_problem)", "_constraints.py", "_vector_problem"),
    ("refinement residuals (evaluate)", "_refine.py", "evaluate"),
    ("k-means of the two bases (RadialBasis.fit)", "_basis.py", "fit"),
    ("SVDs (numpy.linalg.svd)", "_linalg.py", "svd"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--top", type=int, default=20)
    args = parser.parse_args()

    from cclearn import ProjectionLearner
    from cclearn.systems import make_arm

    profile = cProfile.Profile()
    for seed in args.seeds:
        data = make_arm("xz", n_trajectories=50, random_state=seed)
        start = time.perf_counter()
        profile.enable()
        model = ProjectionLearner(n_basis=100, random_state=seed).fit(data.X, data.U)
        profile.disable()
        seconds = time.perf_counter() - start
        print(f"seed {seed}: {seconds:.2f} s under cProfile, S = {model.n_constraints_}")
    stats = pstats.Stats(profile)
    n_fits = len(args.seeds)
    print(f"\nper fit (mean of {n_fits}), cumulative seconds:")
    for label, file_end, name in PARTS:
        total = sum(
            entry[3]
            for (path, _, function), entry in stats.stats.items()
            if path.endswith(file_end) and function == name
        )
        print(f"  {label:48s} {total / n_fits:6.3f}")
    print(f"\nfunctions with the most time of their own (seconds per fit, top {args.top}):")
    rows = sorted(stats.stats.items(), key=lambda item: -item[1][2])[: args.top]
    for (path, line, function), entry in rows:
        where = f"{path.rsplit('/', 1)[-1]}:{line}({function})"
        print(f"  {entry[2] / n_fits:6.3f}  {entry[1]:6d} calls  {where}")


if __name__ == "__main__":
    main()
