"""Figures the 7-joint arm guide quotes from a ``cclearn reproduce lwr`` result, per
constraint.

Usage::

    python tools/lwr_summary.py [docs/results/lwr.json]

For cclearn's learn Λ (``refine="rank"``): the trials with S right, the NPPE mean and
median, and each trial with a wrong S (its S and NPPE). For the paper's learn Λ: S right
and the NPPE mean; for learn α: the trials that took more rows than the truth. Then the
constraints on which each learn Λ meets the experiment's goal.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

CONSTRAINTS = ("normal", "position", "wiping", "position_yaw", "position_tilt")


def _meets(entry: dict, goal: dict) -> bool:
    return entry["s_right"] >= goal["s_right"] and entry["nppe"]["mean"] < goal["nppe"]


def summary(result: dict) -> list[str]:
    """The lines printed for one lwr result (the parsed JSON)."""
    trials, goal = result["trials"], result["goal"]
    lines = []
    for name in CONSTRAINTS:
        entry = result[name]
        truth = entry["true_n_constraints"]
        found = entry["n_constraints"]["lambda_refined"]
        nppe = entry["per_trial"]["lambda_refined"]["nppe"]
        wrong = [
            f"trial {i}: S = {s}, NPPE {nppe[i]:.2g}" for i, s in enumerate(found) if s != truth
        ]
        refined = entry["lambda_refined"]["nppe"]
        paper = entry["lambda"]
        over = sum(s > truth for s in entry["n_constraints"]["alpha"])
        lines.append(
            f"{name} (S = {truth}): cclearn S right {sum(s == truth for s in found)}/{trials}, "
            f"NPPE mean {refined['mean']:.2g}, median {refined['median']:.2g}"
            + (f"; wrong S in {'; '.join(wrong)}" if wrong else "")
            + f" | paper's learn Λ S right {round(paper['s_right'] * trials)}/{trials}, NPPE "
            f"mean {paper['nppe']['mean']:.2g} | learn α over-counts in {over}/{trials}"
        )
    for label, key in (("cclearn's learn Λ", "lambda_refined"), ("paper's learn Λ", "lambda")):
        met = [name for name in CONSTRAINTS if _meets(result[name][key], goal)]
        lines.append(f"{label} meets the goal on {len(met)} of {len(CONSTRAINTS)}: {met}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("result", nargs="?", type=Path, default=Path("docs/results/lwr.json"))
    args = parser.parse_args()
    for line in summary(json.loads(args.result.read_text(encoding="utf-8"))):
        print(line)


if __name__ == "__main__":
    main()
