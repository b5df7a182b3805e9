"""How much task motion the refinement's smooth functions absorb on the sphere.

Run on demand:  python benchmarks/refine_basis_absorption.py [--seeds 3]
    [--cases 3:30:200 4:30:400 ...]

``refine="rank"`` keeps a row only if the motion it takes out of Ñ u is at least
``RANK_SHARE`` (5 %) not a smooth function of x, "smooth" meaning: explained in-sample by
the refinement's orthonormal functions Z (``refine_basis`` RBFs of x with x appended,
:func:`cclearn._refine.rbf_smooth_functions`). The true row of the sphere takes out the
task motion u_ts. If Z explains nearly all of u_ts on the training rows, the true row looks
smooth and the rule drops it (S = 0), however right step 2 was.

Each case is ``Q:T:M`` (n_action, trajectories, refine_basis) on
``make_point_on_surface(T, Q, "sphere")``. Per seed it prints the share of Σ‖u_ts‖² that Z
leaves unexplained in-sample (the true task motion), and the same share for step 1's
estimate ũ_ts = u − ũ_ns (``NullSpaceComponent(16, linear_features=True,
task_weight="auto")``, as in the sphere recipe), the quantity a rule for M could read
from the data. The default cases are those of ``benchmarks/sphere_kinds.py --cases 4``
quoted in the limitations guide.
"""

from __future__ import annotations

import argparse

import numpy as np

from cclearn import NullSpaceComponent
from cclearn._refine import RANK_SHARE, _unexplained_share, rbf_smooth_functions
from cclearn.systems import make_point_on_surface

DEFAULT_CASES = (
    "3:30:200",
    "3:150:200",
    "4:30:200",
    "4:30:400",
    "4:150:400",
    "4:150:800",
    "5:150:400",
    "5:150:1200",
)


def _span(values) -> str:
    low, high = min(values), max(values)
    return str(low) if low == high else f"{low}–{high}"


def _case(text: str) -> tuple[int, int, int]:
    try:
        n_action, n_trajectories, n_basis = (int(part) for part in text.split(":"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected Q:T:M, got {text!r}") from exc
    return n_action, n_trajectories, n_basis


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--cases", type=_case, nargs="+", default=list(map(_case, DEFAULT_CASES)))
    args = parser.parse_args()
    print(f"The rule keeps a row whose motion is at least {RANK_SHARE:.0%} not smooth.\n")
    header = (
        "Q",
        "trajectories",
        "M",
        "columns of Z",
        "true u_ts unexplained",
        "step-1 ũ_ts unexplained",
    )
    print("| " + " | ".join(header) + " |")
    print("|---|---|---|---|---|---|")
    for n_action, n_trajectories, n_basis in args.cases:
        truth, estimate, columns = [], [], set()
        for seed in range(args.seeds):
            data = make_point_on_surface(n_trajectories, n_action, "sphere", random_state=seed)
            step1 = NullSpaceComponent(
                16, linear_features=True, task_weight="auto", random_state=seed
            ).fit(data.X, data.U)
            smooth = rbf_smooth_functions(data.X, n_basis, True, seed)
            columns.add(smooth.shape[1])
            truth.append(_unexplained_share(data.U_ts, smooth, float(np.sum(data.U_ts**2))))
            task_estimate = data.U - step1.predict(data.X)
            estimate.append(
                _unexplained_share(task_estimate, smooth, float(np.sum(task_estimate**2)))
            )
        print(
            f"| {n_action} | {n_trajectories} | {n_basis} | {_span(columns)} | "
            f"{min(truth):.3f}–{max(truth):.3f} | {min(estimate):.3f}–{max(estimate):.3f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
