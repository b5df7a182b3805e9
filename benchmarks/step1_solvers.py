"""Step 1 (eq. 5, ``learn-uns``) on the arm of §4.3: cclearn's optimiser against SciPy's.

Two tables, both on the paper's arm protocol (50 training trajectories of 50 steps, dt
0.05 s, 100 radial basis functions, π = −q), one trial seed per constraint:

1. **Same starts, same coordinates.** In the spectral coordinates step 1 fits in (the k
   leading left singular vectors of the feature matrix, k at the ranks the continuation
   visits), from the regression start and from random smooth starts, cclearn's
   :func:`~cclearn._optimize.minimise` and ``scipy.optimize.least_squares(method="lm")``
   (MINPACK, analytic Jacobian, ftol = xtol = gtol = 1e-12) each get the same budget of
   iterations (MINPACK: function evaluations). Printed: the final costs of eq. (5) side by
   side, their ratio, and the seconds each took.
2. **Whole step 1.** :class:`~cclearn.NullSpaceComponent` with its defaults against the
   plain implementation of issue 8 (raw features, regression start plus three random
   starts W ~ N(0, var U), 15 evaluations each, the lowest-cost one refined for 100, by
   MINPACK): training cost, test NNCE, ‖W‖ and seconds.

Run on demand (about 10 minutes here):  python benchmarks/step1_solvers.py [--seeds 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import least_squares
from threadpoolctl import threadpool_limits

from cclearn import NullSpaceComponent, metrics
from cclearn._basis import RadialBasis
from cclearn._null_space import _cost, _Spectral, null_space_residuals
from cclearn._optimize import minimise
from cclearn.systems import make_arm

CONSTRAINTS = ("xz", "xtheta", "ztheta")


def _dense_jacobian(evaluated, features):
    g = evaluated.g
    return np.einsum("nkp,nm->nkpm", g, features).reshape(g.shape[0] * g.shape[1], -1)


def _minpack(features, U, start, budget):
    shape = start.shape

    def residuals(flat):
        return null_space_residuals(flat.reshape(shape), features, U).residuals.ravel()

    def jacobian(flat):
        return _dense_jacobian(null_space_residuals(flat.reshape(shape), features, U), features)

    result = least_squares(
        residuals,
        start.ravel(),
        jac=jacobian,
        method="lm",
        max_nfev=budget,
        ftol=1e-12,
        xtol=1e-12,
        gtol=1e-12,
    )
    return result.x.reshape(shape), 2.0 * result.cost  # SciPy's cost is ½ Σ r²


def same_starts(seeds: int, budget: int) -> list[list[str]]:
    rows = []
    for constraint in CONSTRAINTS:
        for seed in range(seeds):
            data = make_arm(constraint, 50, dt=0.05, random_state=seed)
            rng = np.random.default_rng(seed)
            features = RadialBasis(100).fit(data.X, rng).transform(data.X)
            spectral = _Spectral(features)
            U = data.U
            scale = np.sqrt(np.mean(U**2, axis=0))[:, None]
            for rcond in (1e-3, 1e-6, 1e-9):
                k = spectral.rank(rcond)
                Z = spectral.left[:, :k]
                starts = {"regression": U.T @ Z}
                for j in range(2):
                    smooth = scale * rng.standard_normal((3, 100))
                    starts[f"random {j + 1}"] = spectral.from_weights(smooth, k)
                for name, start in starts.items():
                    began = time.perf_counter()
                    ours = minimise(
                        lambda c, Z=Z, U=U: null_space_residuals(c, Z, U),
                        Z,
                        start,
                        max_iter=budget,
                        ftol=1e-12,
                        xtol=1e-12,
                    )
                    ours_s = time.perf_counter() - began
                    began = time.perf_counter()
                    _, reference = _minpack(Z, U, start, budget)
                    reference_s = time.perf_counter() - began
                    rows.append(
                        [
                            constraint,
                            str(seed),
                            str(k),
                            name,
                            f"{ours.cost:.3e}",
                            f"{reference:.3e}",
                            f"{ours.cost / max(reference, 1e-300):.2f}",
                            f"{ours_s:.2f}",
                            f"{reference_s:.2f}",
                        ]
                    )
                    print(" | ".join(rows[-1]), flush=True)
    return rows


def plain_step1(features, U, rng):
    """The plain implementation of issue 8, on raw features."""
    starts = [np.linalg.lstsq(features, U, rcond=None)[0].T]
    starts += [
        rng.normal(0.0, np.sqrt(U.var()), (U.shape[1], features.shape[1])) for _ in range(3)
    ]
    screened = [_minpack(features, U, start, 15) for start in starts]
    best = min(screened, key=lambda result: result[1])[0]
    return _minpack(features, U, best, 100)[0]


def whole_step1(seeds: int) -> list[list[str]]:
    rows = []
    for constraint in CONSTRAINTS:
        for seed in range(seeds):
            train = make_arm(constraint, 50, dt=0.05, random_state=seed)
            test = make_arm(constraint, 50, dt=0.05, random_state=1000 + seed)
            began = time.perf_counter()
            model = NullSpaceComponent(100, random_state=seed).fit(train.X, train.U)
            ours_s = time.perf_counter() - began
            features = model.basis_.transform(train.X)
            began = time.perf_counter()
            plain = plain_step1(features, train.U, np.random.default_rng(seed))
            plain_s = time.perf_counter() - began
            test_features = model.basis_.transform(test.X)
            for label, weights, seconds in (
                ("cclearn", model.weights_, ours_s),
                ("plain", plain, plain_s),
            ):
                rows.append(
                    [
                        constraint,
                        str(seed),
                        label,
                        f"{_cost(weights, features, train.U):.3e}",
                        f"{metrics.nnce(test.U_ns, test_features @ weights.T, test.U):.2e}",
                        f"{np.linalg.norm(weights):.1e}",
                        f"{seconds:.1f}",
                    ]
                )
                print(" | ".join(rows[-1]), flush=True)
    return rows


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--budget", type=int, default=100)
    args = parser.parse_args()
    with threadpool_limits(limits=1):
        first = same_starts(args.seeds, args.budget)
        second = whole_step1(args.seeds)
    print(f"\n## Same starts, {args.budget} iterations (MINPACK: evaluations)\n")
    header = ["constraint", "seed", "k", "start", "cclearn cost", "MINPACK cost", "ratio"]
    print(_table(header + ["cclearn s", "MINPACK s"], first))
    ratios = np.array([float(row[6]) for row in first])
    print(
        f"\nratio cclearn/MINPACK: median {np.median(ratios):.2f}, "
        f"cclearn lower or equal (≤ 1.01) in {np.mean(ratios <= 1.01):.0%} of {len(ratios)}, "
        f"worst {ratios.max():.2f}, best {ratios.min():.2g}"
    )
    print("\n## Whole step 1: NullSpaceComponent defaults against the plain implementation\n")
    print(_table(["constraint", "seed", "fit", "train cost", "test NNCE", "‖W‖", "s"], second))


if __name__ == "__main__":
    main()
