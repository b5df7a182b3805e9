"""What step 2's task-span spectrum shows on the noise grid, beside the S each fit returns.

Run on demand:  python benchmarks/task_span_grid.py [--seeds 2] [--jobs 2]

The planes of ``benchmarks/noise_contrast.py --groups grid`` (the same cases, data, noise
and defaults: 128 fits with 2 seeds, about 20 min with 2 jobs). Each fit records step 2's
``task_span_`` (:func:`cclearn._step2.task_span_spectrum`) as ``ProjectionLearner.fit``
hands step 2 to the refinement, and the S that the fit returns. Prints the two checks
that use the spectrum:

* ``STRONG_TASK_SHARE`` (the floor under the S the refinement chooses): per noise level,
  the largest share of an error direction (the weakest Q − S directions, S the truth) and
  the smallest share of a constraint direction; and the range of the weakest direction's
  share, against which ``NOISY_SPAN_SHARE`` tells noise that moves along every direction;
* ``warn_if_rows_beyond_task_span``: per noise level and for fits with S right, too high
  and too low, how many there are, how many warned ("rows within the noise", any check),
  how many keep more rows than the directions that stand out of the spectrum, and the
  range of the S-th strongest direction's share over the weakest's.

The S recorded is the one returned, so since ``ProjectionLearner`` lowers S to the
standing directions under noise (``refinement_["task_span_cap"]``) a fit keeps more rows
than they only where that cap did not apply; the figures quoted for the check were
measured before the cap.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

sys.path.insert(0, str(Path(__file__).parent))
from noise_contrast import GRID_NOISE, N_BASIS, grid_planes, noisy  # noqa: E402

from cclearn import IdentifiabilityWarning, ProjectionLearner  # noqa: E402
from cclearn._noise_check import ROWS_WITHIN_NOISE  # noqa: E402
from cclearn._step2 import task_span_rank  # noqa: E402
from cclearn.systems import make_point_on_surface  # noqa: E402


class _Recording(ProjectionLearner):
    """ProjectionLearner that keeps step 2's spectrum before the refinement."""

    def refine_fit(self, X, U):
        self.step2_span_ = self.constraint_.task_span_
        return super().refine_fit(X, U)


def grid_fit(q: int, s_true: int, sigma: float, n_trajectories: int, seed: int) -> dict:
    data = make_point_on_surface(n_trajectories, q, "plane", n_constraints=s_true,
                                 random_state=seed)  # fmt: skip
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        model = _Recording(n_basis=N_BASIS[q], random_state=seed)
        model.fit(data.X, noisy(data.U, sigma, seed))
    reasons = {w.message.reason for w in caught if issubclass(w.category, IdentifiabilityWarning)}
    return {
        "q": q,
        "s_true": s_true,
        "sigma": sigma,
        "S": int(model.n_constraints_),
        "flagged": ROWS_WITHIN_NOISE in reasons,
        "span": getattr(model, "step2_span_", None),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    cases = [(*plane, seed) for plane in grid_planes() for seed in range(args.seeds)]
    fits = Parallel(n_jobs=args.jobs)(delayed(grid_fit)(*case) for case in cases)
    fits = [f for f in fits if f["span"] is not None]  # one run of step 2: no spectrum
    print("| σ | fits | largest error-direction share | smallest constraint-direction share "
          "| weakest direction's share (NOISY_SPAN_SHARE) |")  # fmt: skip
    print("|---|---|---|---|---|")
    for sigma in GRID_NOISE:
        level = [f for f in fits if f["sigma"] == sigma]
        error = max(f["span"][f["q"] - f["s_true"] - 1] for f in level)
        constraint = min(f["span"][f["q"] - f["s_true"]] for f in level)
        weakest = [f["span"][0] for f in level]
        print(f"| {sigma} | {len(level)} | {error:.3g} | {constraint:.3g} "
              f"| {min(weakest):.2g} – {max(weakest):.2g} |")  # fmt: skip
    print("\n| σ | S | fits | warned | S above the standing directions | "
          "S-th strongest / weakest share |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for sigma in GRID_NOISE:
        for name, test in (("right", 0), ("too high", 1), ("too low", -1)):
            group = [f for f in fits if f["sigma"] == sigma
                     and np.sign(f["S"] - f["s_true"]) == test]  # fmt: skip
            if not group:
                continue
            above = sum(f["S"] > task_span_rank(f["span"]) for f in group)
            ratios = [f["span"][f["q"] - f["S"]] / f["span"][0] for f in group if f["S"] > 0]
            spread = f"{min(ratios):.3g} – {max(ratios):.3g}" if ratios else "-"
            warned = sum(f["flagged"] for f in group)
            print(f"| {sigma} | {name} | {len(group)} | {warned} | {above} | {spread} |")


if __name__ == "__main__":
    main()
