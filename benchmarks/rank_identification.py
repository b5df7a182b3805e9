"""How often the number of constraints S comes out right on identifiable problems.

A point moving on planes or a sphere (``make_point_on_surface``: a task target drawn per
trajectory, a smooth null-space policy, 40 steps per trajectory), fitted by
``ProjectionLearner`` with both step-2 methods at two data sizes, of kind
``"state_independent"`` on planes and ``"state_dependent"`` on the sphere (``--kind``
sets one kind for all cases, e.g. the default ``state_dependent`` for a user who does
not know that the planes are constant). Prints one row per case:
the share of seeds with S right and the S found per seed. ``--task-weight`` sets step 1's
``task_weight`` (a number or "auto"; see :mod:`cclearn._null_space`); ``--refine rank``
chooses S by the refinement (``ProjectionLearner(refine="rank")``, iterative step 2 only:
the closed form is then skipped), and ``--refine-removal MU`` gives it
``refine_removal=MU``. ``warned`` counts the fits that raised an
``IdentifiabilityWarning`` (any reason, the refinement's undecided rank rule among them).
With ``--refine rank``, ``--shares`` also prints per fit how much each row tried lowered
the refinement's criterion E, as a share of E(0), and the share of the motion it took out
that was not smooth (what :data:`cclearn._refine.RANK_SHARE` and ``RANK_DOUBT`` are set
against).

    python benchmarks/rank_identification.py [--seeds 5] [--task-weight auto]
        [--refine auto|rank] [--refine-removal 0.01] [--kind state_dependent]
"""

from __future__ import annotations

import argparse
import time
import warnings

from cclearn import ProjectionLearner
from cclearn._refine import rank_trace_text
from cclearn.systems import make_point_on_surface

CASES = [
    ("plane", 3, 1),
    ("plane", 3, 2),
    ("plane", 5, 2),
    ("plane", 7, 1),
    ("plane", 7, 3),
    ("sphere", 3, 1),
]
N_BASIS = {3: 16, 5: 24, 7: 32}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--trajectories", type=int, nargs="+", default=[30, 150])
    parser.add_argument(
        "--task-weight", default=0.0, type=lambda text: text if text == "auto" else float(text)
    )
    parser.add_argument("--cases", type=int, nargs="+", help="indices into CASES (default all)")
    parser.add_argument("--refine", choices=["auto", "rank"], default="auto")
    parser.add_argument("--refine-removal", type=float, default=0.0)
    parser.add_argument("--shares", action="store_true", help="print each fit's rows tried")
    parser.add_argument(
        "--kind",
        choices=["state_independent", "state_dependent", "vector_field"],
        help="step 2's kind for every case (default: constant rows on planes, "
        "state_dependent on the sphere)",
    )
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # counted from each fit's identifiability_ instead
    print(
        f"{'surface':8s} {'Q':>2s} {'S':>2s}  {'method':11s} {'traj':>4s}  right  warned  "
        "S found    s"
    )
    cases = CASES if args.cases is None else [CASES[i] for i in args.cases]
    for surface, n_action, n_constraints in cases:
        kind = "state_dependent" if surface == "sphere" else "state_independent"
        kind = args.kind or kind
        methods = ("iterative",) if args.refine == "rank" else ("iterative", "closed_form")
        for method in methods:
            for n_trajectories in args.trajectories:
                started = time.perf_counter()
                found, warned = [], 0
                for seed in range(args.seeds):
                    data = make_point_on_surface(
                        n_trajectories,
                        n_action,
                        surface,
                        n_constraints=n_constraints,
                        random_state=seed,
                    )
                    model = ProjectionLearner(
                        kind,
                        N_BASIS[n_action],
                        method=method,
                        task_weight=args.task_weight,
                        refine=args.refine,
                        refine_removal=args.refine_removal,
                        random_state=seed,
                    )
                    model.fit(data.X, data.U)
                    # the reason of the fit's IdentifiabilityWarning, if it raised one
                    warned += model.constraint_.identifiability_ is not None
                    found.append(int(model.n_constraints_))
                    refinement = model.refinement_ or {}
                    if args.shares and "rank_costs" in refinement:
                        trace = rank_trace_text(
                            refinement["rank_costs"], refinement["rank_energies"]
                        )
                        print(f"  seed {seed}: S = {found[-1]}; {trace}", flush=True)
                right = sum(s == n_constraints for s in found)
                print(
                    f"{surface:8s} {n_action:2d} {n_constraints:2d}  {method:11s} "
                    f"{n_trajectories:4d}  {right}/{len(found)}  {warned:6d}  {found}  "
                    f"{time.perf_counter() - started:4.0f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
