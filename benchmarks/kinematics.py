"""Forward kinematics and geometric Jacobians of 100,000 configurations: cclearn.kinematics
against roboticstoolbox-python, for the Franka Panda and the KUKA LBR iiwa 14.

cclearn computes all configurations in one call (:meth:`SerialChain.forward_kinematics`,
:meth:`SerialChain.jacobian`). The toolbox's fastest routes are used for it: the compiled
``ETS.eval`` takes a stack of configurations (its C++ loops over them), and ``ETS.jacob0``
(compiled too) takes one configuration per call, so it is timed on ``--oracle-n``
configurations and scaled to ``--n``. Each time is the best of ``--repeats`` runs, with
BLAS and OpenMP held to one thread (threadpoolctl). The last column is the largest
difference between the two libraries' results over the configurations the toolbox saw.

Run (about 30 s here):  python benchmarks/kinematics.py [--n 100000] [--oracle-n 10000]
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import platform
import time

import numpy as np
import roboticstoolbox as rtb
from threadpoolctl import threadpool_limits

from cclearn.kinematics import iiwa14, panda

ARMS = {
    # name: (our chain, the toolbox's model of the same arm, its end-effector link)
    "Panda": (panda, rtb.models.URDF.Panda, "panda_link8"),
    "iiwa 14": (iiwa14, rtb.models.URDF.LBR, "tool0"),
}


def _best(function, repeats: int) -> tuple[float, object]:
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def measure(n: int, oracle_n: int, repeats: int) -> list[list[str]]:
    rows = []
    for arm, (make_chain, make_model, end) in ARMS.items():
        chain = make_chain()
        ets = make_model().ets(end=end)
        q = chain.random_configurations(n, random_state=0)
        sample = q[:oracle_n]

        ours_fk, poses = _best(lambda: chain.forward_kinematics(q), repeats)  # noqa: B023
        theirs_fk, their_poses = _best(lambda: np.asarray(ets.eval(q)), repeats)  # noqa: B023
        fk_error = np.abs(poses - their_poses).max()
        rows.append(
            [arm, "forward kinematics", f"{ours_fk:.3f}", f"{theirs_fk:.3f}", f"{n:,} (one call)"]
            + [f"{theirs_fk / ours_fk:.1f}", f"{fk_error:.1e}"]
        )

        ours_j, jacobians = _best(lambda: chain.jacobian(q), repeats)  # noqa: B023
        theirs_j, their_jacobians = _best(
            lambda: np.stack([ets.jacob0(row) for row in sample]),  # noqa: B023
            repeats,
        )
        theirs_j *= n / oracle_n
        j_error = np.abs(jacobians[:oracle_n] - their_jacobians).max()
        rows.append(
            [arm, "Jacobian 6 × 7", f"{ours_j:.3f}", f"{theirs_j:.3f}", f"{oracle_n:,}, scaled"]
            + [f"{theirs_j / ours_j:.1f}", f"{j_error:.1e}"]
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000, help="configurations (100000)")
    parser.add_argument(
        "--oracle-n", type=int, default=10_000, help="configurations of the toolbox's Jacobian"
    )
    parser.add_argument("--repeats", type=int, default=5, help="runs per timing, best kept")
    args = parser.parse_args()
    with threadpool_limits(limits=1):
        rows = measure(args.n, min(args.oracle_n, args.n), args.repeats)
    versions = ", ".join(
        f"{name} {importlib.metadata.version(name)}"
        for name in ("numpy", "roboticstoolbox-python")
    )
    print(
        f"\n{args.n:,} configurations, best of {args.repeats}, one thread; {versions}; "
        f"Python {platform.python_version()}, {os.cpu_count()} CPUs\n"
    )
    header = ["arm", "quantity", "cclearn s", "toolbox s", "toolbox timed on", "ratio", "max |Δ|"]
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
