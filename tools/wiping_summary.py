"""Figures the wiping guide quotes that the wiping table does not print, read from a
``cclearn reproduce wiping`` result.

Usage::

    python tools/wiping_summary.py [docs/results/wiping.json]

Prints, for the pooled π̃ on each new table: the trials that ran away (path error above
10× the median), the worst trial with the S and normal error of each training table in
it, and the correlation over trials between the path error and the worst training table's
normal error. Then the range of the per-table means of S and of the medians of the normal
error, and the largest tool-axis error of the pooled and oracle π̃ on the new tables.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def summary(result: dict) -> list[str]:
    """The lines printed for one wiping result (the parsed JSON)."""
    tables = result["tables"]
    normals = np.array([table["normal_deg"]["per_trial"] for table in tables])  # (tables, trials)
    ranks = np.array([table["n_constraints"]["per_trial"] for table in tables])
    worst_normal = normals.max(axis=0)
    lines = []
    for scenario in ("new_tilt", "new_centre"):
        path = np.asarray(result["errors"][scenario]["pooled"]["path_m"]["per_trial"])
        runaway = int(np.sum(path > 10 * np.median(path)))
        worst = int(np.argmax(path))
        lines.append(
            f"{scenario}, pooled: {runaway} of {len(path)} trials ran away; the worst "
            f"(trial {worst}, shape {1e3 * path[worst]:.0f} mm) learnt S = "
            f"{ranks[:, worst].tolist()} with normals {np.round(normals[:, worst], 1).tolist()}°"
            f" off; correlation of the shape error with the worst table's normal error "
            f"{np.corrcoef(path, worst_normal)[0, 1]:.2f}"
        )
    means = [float(np.mean(row)) for row in ranks]
    medians = [float(np.median(row)) for row in normals]
    lines.append(f"S per table, means over trials: {min(means):.2f} to {max(means):.2f}")
    lines.append(f"normal error per table, medians: {min(medians):.1f}° to {max(medians):.1f}°")
    for method in ("pooled", "oracle"):
        axis = [
            max(result["errors"][scenario][method]["axis_deg"]["per_trial"])
            for scenario in ("new_tilt", "new_centre")
        ]
        lines.append(f"{method}: largest tool-axis RMS error on the new tables {max(axis):.2g}°")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("result", nargs="?", type=Path, default=Path("docs/results/wiping.json"))
    args = parser.parse_args()
    for line in summary(json.loads(args.result.read_text(encoding="utf-8"))):
        print(line)


if __name__ == "__main__":
    main()
