"""Time the same fits under two source trees of cclearn, alternated, and check their bits.

Run on demand, from a checkout, with an older tree beside it (for example made by
``git worktree add /tmp/old HEAD~1``)::

    python benchmarks/alternate_trees.py /tmp/old/src src [--case toy|arm] [--rounds 4]

Each round runs one process per tree, one right after the other, each importing cclearn
from its tree (``PYTHONPATH``). A process fits ``ProjectionLearner`` on the case's seeds
(toy: ``make_toy(150, "limit_cycle")``, 16 basis functions, seeds 0–9; arm:
``make_arm("xz", n_trajectories=50)``, 100 basis functions, seeds 0–2), after one fit to
warm up, and reports the median seconds of a fit. It also reports a hash of every
model's Ñ(x) on its training states and its ũ_ns weights. The machine is shared, so only
times taken side by side compare. Prints a Markdown table of the rounds, the median over
rounds per tree and whether the two trees gave the same models bit for bit.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

_WORKER = """
import hashlib, json, sys, time
from cclearn import ProjectionLearner
from cclearn.systems import make_arm, make_toy
if sys.argv[1] == "toy":
    data = [make_toy(150, "limit_cycle", random_state=seed) for seed in range(10)]
    n_basis = 16
else:
    data = [make_arm("xz", n_trajectories=50, random_state=seed) for seed in range(3)]
    n_basis = 100
ProjectionLearner(n_basis=n_basis, random_state=0).fit(data[0].X, data[0].U)
times, digest = [], hashlib.sha256()
for seed, d in enumerate(data):
    start = time.perf_counter()
    model = ProjectionLearner(n_basis=n_basis, random_state=seed).fit(d.X, d.U)
    times.append(time.perf_counter() - start)
    digest.update(model.predict_projection(d.X).tobytes())
    digest.update(model.null_space_.weights_.tobytes())
times.sort()
print(json.dumps({"median": times[len(times) // 2], "hash": digest.hexdigest()}))
"""


def _run(tree: Path, case: str) -> dict:
    environment = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run(
        [sys.executable, "-c", _WORKER, case],
        capture_output=True,
        text=True,
        env=environment,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path, help="the older tree's src folder")
    parser.add_argument("new", type=Path, help="the newer tree's src folder")
    parser.add_argument("--case", choices=["toy", "arm"], default="toy")
    parser.add_argument("--rounds", type=int, default=4)
    args = parser.parse_args()
    for tree in (args.old, args.new):
        if not (tree / "cclearn" / "__init__.py").is_file():
            parser.error(f"{tree} holds no cclearn package (give a tree's src folder)")
    print(f"| round | {args.old} median s | {args.new} median s | ratio |")
    print("|---|---|---|---|")
    old_times, new_times, hashes = [], [], set()
    for round_ in range(args.rounds):
        old, new = _run(args.old, args.case), _run(args.new, args.case)
        old_times.append(old["median"])
        new_times.append(new["median"])
        hashes.update((("old", old["hash"]), ("new", new["hash"])))
        ratio = old["median"] / new["median"]
        print(f"| {round_ + 1} | {old['median']:.4f} | {new['median']:.4f} | {ratio:.2f} |")
    old_median, new_median = statistics.median(old_times), statistics.median(new_times)
    print(
        f"| all | {old_median:.4f} | {new_median:.4f} | {old_median / new_median:.2f} |",
    )
    same = len({digest for _, digest in hashes}) == 1
    print(f"\nsame models bit for bit: {same}")


if __name__ == "__main__":
    main()
