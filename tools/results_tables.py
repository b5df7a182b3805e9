"""The rows of the results guide's Tables 1 and 2 from ``cclearn reproduce`` results.

Usage::

    python tools/results_tables.py [docs/results]

Prints, in the layout of ``docs/guides/results.md``, the Markdown rows of Table 1 (from
``toy.json``: cclearn with the basis selected, and the paper's method with 16 RBFs) and of
Table 2 at dt 0.05 s and 0.1 s (from ``arm.json`` and ``arm-dt0.1.json``: cclearn refined,
the paper's method, and the paper's values), so that the guide can be updated by pasting
them and ``tests/test_docs.py`` can check that it quotes the results it names.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cclearn.experiments._common import format_median, format_value

TOY_POLICIES = ("linear", "limit_cycle", "sinusoidal")
ARM_CONSTRAINTS = ("xz", "xtheta", "ztheta")
#: (key in the JSON, label in the guide) of the fits each table shows.
TOY_FITS = (("selected", "cclearn (refined, basis selected)"),
            ("paper", "cclearn, paper's method (16 RBFs)"))  # fmt: skip
ARM_FITS = (("refined", "cclearn (refined)"), ("paper", "cclearn, paper's method"))


def toy_rows(result: dict) -> list[str]:
    """Table 1's rows of cclearn: S right, then NNCE, NPPE and NPOE with their medians."""
    rows = []
    for policy in TOY_POLICIES:
        for key, label in TOY_FITS:
            entry = result[policy][key]
            truth = result["true_n_constraints"]
            right = sum(1 for s in entry["n_constraints"] if s == truth)
            cells = [
                f"{format_value(entry[m])} (median {format_median(entry[m])})"
                for m in ("nnce", "nppe", "npoe")
            ]
            share = f"{right}/{result['trials']}"
            rows.append(f"| {policy} | {label} | {share} | {' | '.join(cells)} |")
    return rows


def arm_rows(result: dict) -> list[str]:
    """Table 2's rows: NNCE, learn α NPPE and NPOE, learn Λ NPPE and NPOE, mean ± s.d., for
    cclearn, the paper's method and the paper."""
    rows = []
    for constraint in ARM_CONSTRAINTS:
        for key, label in ARM_FITS:
            cells = _arm_cells(result[constraint][key])
            rows.append(f"| {constraint} | {label} | {cells} |")
        rows.append(f"| | paper Table 2 | {_arm_cells(result['paper'][constraint])} |")
    return rows


def _arm_cells(entry: dict) -> str:
    """NNCE, learn α NPPE and NPOE, learn Λ NPPE and NPOE of one fit, as table cells."""
    values = [entry["nnce"], entry["alpha"]["nppe"], entry["alpha"]["npoe"],
              entry["lambda"]["nppe"], entry["lambda"]["npoe"]]  # fmt: skip
    return " | ".join(map(format_value, values))


def tables(folder: Path) -> dict[str, list[str]]:
    """The rows per results file (``toy``, ``arm``, ``arm-dt0.1``) found in ``folder``."""

    def read(name: str) -> dict:
        return json.loads((folder / f"{name}.json").read_text(encoding="utf-8"))

    return {
        "toy": toy_rows(read("toy")),
        "arm": arm_rows(read("arm")),
        "arm-dt0.1": arm_rows(read("arm-dt0.1")),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = Path(__file__).resolve().parents[1] / "docs" / "results"
    parser.add_argument("folder", nargs="?", type=Path, default=default)
    args = parser.parse_args()
    for name, rows in tables(args.folder).items():
        print(f"{name}:")
        print("\n".join(rows))


if __name__ == "__main__":
    main()
