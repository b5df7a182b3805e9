"""The fits that the cap on S changed in session 24, and the arm's weakest task direction.

Run on demand:  python benchmarks/cap_cases.py

Two planes of ``benchmarks/noise_contrast.py --groups grid`` (the same data, noise and
defaults), each fitted by ``ProjectionLearner`` with its defaults: the S returned,
``refinement_["task_span_cap"]``, the share of Σ‖u‖² per row along the rows dropped
(:func:`cclearn._noise_check.motion_beyond`, where step 2 found them), the reasons of
the warnings and the NPPE on the training states. Then the arm of Table 2 (50
trajectories, 100 basis functions, seeds 0 to 2, noise-free), as ``noise_contrast.py
--groups arm`` fits it: the weakest local direction's share of step 2's task variation,
which :data:`cclearn._noise_check.NOISY_SPAN_SHARE` is held against, and the S
returned. About 2 minutes.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from noise_contrast import N_BASIS, noisy  # noqa: E402

from cclearn import IdentifiabilityWarning, ProjectionLearner  # noqa: E402
from cclearn._noise_check import motion_beyond  # noqa: E402
from cclearn.metrics import nppe  # noqa: E402
from cclearn.systems import make_point_on_surface  # noqa: E402
from cclearn.systems.arm import make_arm  # noqa: E402

#: (Q, S, σ, trajectories, seed): each one fit the cap changed
PLANES = ((5, 3, 0.05, 100, 3), (5, 2, 0.0, 100, 3))


class _Recording(ProjectionLearner):
    """ProjectionLearner that keeps step 2's spectrum before the refinement."""

    def refine_fit(self, X, U):
        self.step2_span_, self.step2_ = self.constraint_.task_span_, self.constraint_
        return super().refine_fit(X, U)


def _fit(data, U, n_basis, seed):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        model = _Recording(n_basis=n_basis, random_state=seed).fit(data.X, U)
    reasons = sorted(
        {w.message.reason for w in caught if issubclass(w.category, IdentifiabilityWarning)}
    )
    error = nppe(data.N, model.predict_projection(data.X), data.Pi, data.U)
    return model, reasons, error


def main() -> None:
    print("| Q | true S | σ | trajectories | seed | S | task_span_cap "
          "| motion beyond the rows kept | warnings | NPPE |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for q, s_true, sigma, n_traj, seed in PLANES:
        data = make_point_on_surface(n_traj, q, n_constraints=s_true, random_state=seed)
        model, reasons, error = _fit(data, noisy(data.U, sigma, seed), N_BASIS[q], seed)
        cap = (model.refinement_ or {}).get("task_span_cap")
        moved = "-"
        if cap is not None and model.step2_.n_constraints_ == cap[0]:  # step 2's rows found
            rows = model.step2_.predict_constraint(data.X)
            moved = f"{motion_beyond(rows, noisy(data.U, sigma, seed), cap[1]):.2g}"
        print(f"| {q} | {s_true} | {sigma} | {n_traj} | {seed} | {model.n_constraints_} "
              f"| {cap} | {moved} "
              f"| {', '.join(reasons) or '-'} | {error:.3g} |", flush=True)  # fmt: skip
    print("\n| arm | seed | S | weakest direction's share | NPPE |\n|---|---|---|---|---|")
    for constraint in ("xz", "xtheta", "ztheta"):
        for seed in range(3):
            data = make_arm(constraint, n_trajectories=50, random_state=seed)
            model, _, error = _fit(data, data.U, 100, seed)
            span = getattr(model, "step2_span_", None)
            weakest = "-" if span is None else f"{span[0]:.2g}"
            print(f"| {constraint} | {seed} | {model.n_constraints_} | {weakest} | {error:.3g} |",
                  flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
