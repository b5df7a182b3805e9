"""How the task variation spreads over local directions, where ``objective="auto"`` asks it.

Run on demand:  python benchmarks/task_span.py [--trials 50] [--seeds 2] [--jobs 2]

``ConstraintModel(objective="auto")`` (the default) first bounds S from below with the
task variation ũ_ts^⊥, which lies in the row space of A(x): where its local second
moment moves along all directions but one, S ≥ Q − 1 and eq. (7) pins the rows, so one
run with them is enough (:func:`cclearn._step2.task_span_rank`, with the thresholds
:data:`~cclearn._step2.TASK_SPAN_SHARE` and :data:`~cclearn._step2.TASK_SPAN_CONTRAST`).
This benchmark measures what those thresholds separate, from the fitted
``constraint_.task_span_`` of the default ``ProjectionLearner`` (``refine=False``):

* the three-link arm of Table 2 (S = Q − 1 = 2), the trials of ``cclearn reproduce arm``
  (its seeds, dt and sizes), each constraint;
* planes (``make_point_on_surface``, 30 trajectories, the basis sizes of
  ``benchmarks/noise_contrast.py``) with S < Q − 1 and with S = Q − 1, noise-free and
  with noise of σ = 0.05 RMS(u) in every component, and a sphere in R^3 and R^5.

Prints per case: the second-weakest direction's share and its ratio to the weakest
(min, median, max over the fits), the lower bound on S per fit, which rows were kept, and
how often S was right.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from cclearn import ProjectionLearner
from cclearn._step2 import task_span_rank
from cclearn.experiments._common import split_seed, trial_seeds
from cclearn.experiments.arm import DEFAULT_DT
from cclearn.systems import make_arm, make_point_on_surface

sys.path.insert(0, str(Path(__file__).resolve().parent))
from noise_contrast import N_BASIS, noisy  # noqa: E402

PLANES = ((3, 1), (4, 1), (4, 2), (5, 2), (7, 3), (3, 2), (4, 3), (5, 4), (7, 6))
NOISE = (0.0, 0.05)


def one(case: str, size, sigma: float, seed: int):
    """(task_span_, bound, row objective, S) of one default fit."""
    warnings.simplefilter("ignore")  # the warnings are not what is measured here
    if case == "arm":
        train_seed, _, model_seed = split_seed(seed, 3)
        data = make_arm(size, 50, dt=DEFAULT_DT, random_state=train_seed)
        X, U, n_basis = data.X, data.U, 100
    else:
        q, s = size
        data = make_point_on_surface(30, q, case, n_constraints=s, random_state=seed)
        X, U, n_basis, model_seed = data.X, noisy(data.U, sigma, seed), N_BASIS[q], seed
    model = ProjectionLearner(n_basis=n_basis, refine=False, random_state=model_seed)
    model.fit(X, U)
    spectrum = model.constraint_.task_span_
    bound = None if spectrum is None else task_span_rank(spectrum)
    return spectrum, bound, model.constraint_.row_objective_, model.n_constraints_


def _spread(values) -> str:
    return f"{np.min(values):.2g} / {np.median(values):.2g} / {np.max(values):.2g}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50, help="arm trials per constraint")
    parser.add_argument("--seeds", type=int, default=2, help="seeds per plane case")
    parser.add_argument("--jobs", type=int, default=1, help="fits at once")
    args = parser.parse_args()
    blocks = [("arm", c, 0.0, 2, trial_seeds(0, args.trials))
              for c in ("xz", "xtheta", "ztheta")]  # fmt: skip
    seeds = list(range(args.seeds))
    blocks += [("plane", size, sigma, size[1], seeds) for size in PLANES for sigma in NOISE]
    blocks += [("sphere", (q, 1), 0.0, 1, seeds) for q in (3, 5)]
    jobs = [(case, size, sigma, seed) for case, size, sigma, _, block in blocks
            for seed in block]  # fmt: skip
    results = iter(Parallel(n_jobs=args.jobs)(delayed(one)(*job) for job in jobs))
    print(
        "| case | σ | true S | fits | 2nd-weakest share: min / median / max | ratio to "
        "the weakest: min / median / max | bound on S: fits | rows kept | S right |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for case, size, sigma, true_s, block in blocks:
        found = [next(results) for _ in block]
        spectra = [r[0] for r in found if r[0] is not None]
        second = [s[1] for s in spectra]
        ratio = [s[1] / s[0] if s[0] > 0 else np.inf for s in spectra]
        bounds = Counter(r[1] for r in found)
        kept = Counter(r[2] for r in found)
        right = sum(r[3] == true_s for r in found)
        label = f"arm, {size}" if case == "arm" else f"{case}s, Q = {size[0]}"
        print(
            f"| {label} | {sigma:g} | {true_s} | {len(found)} | "
            f"{_spread(second) if spectra else '-'} | {_spread(ratio) if spectra else '-'} | "
            + ", ".join(f"{b}: {n}" for b, n in sorted(bounds.items(), key=str))
            + " | "
            + ", ".join(f"{k}: {n}" for k, n in sorted(kept.items()))
            + f" | {right} of {len(found)} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
