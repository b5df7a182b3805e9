"""Compare two folders of ``cclearn reproduce`` results, ignoring run times.

Usage::

    python tools/compare_results.py docs/results NEW_DIR [--rtol 1e-9]

Every ``*.json`` of the first folder is compared with the file of the same name in the
second: keys must match, strings and integers exactly, floats to ``--rtol`` (relative; an
absolute difference below 1e-13 counts as equal). Keys naming a time (``seconds``,
``time``, ``fit_s``) and the counts of trials run and read back from a checkpoint are
skipped, on either side. Prints the largest relative difference per file and exits
with status 1 if any file differs, so that a refactoring can show that every published
number reproduces.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

_TIME_WORDS = ("second", "time", "fit_s")
#: How a run went rather than what it found: trials run and read back from a checkpoint.
_RUN_KEYS = ("trials_run", "trials_read_back")


def _compared(key: str) -> bool:
    """Whether a key holds a result (not a time, nor a count of :data:`_RUN_KEYS`)."""
    return key not in _RUN_KEYS and not any(word in key.lower() for word in _TIME_WORDS)


def _largest_difference(a, b, path="") -> tuple[float, str]:
    """(largest relative difference, where) between two JSON values; inf if the
    structures differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        a = {key: value for key, value in a.items() if _compared(key)}
        b = {key: value for key, value in b.items() if _compared(key)}
        if set(a) != set(b):
            return float("inf"), f"{path}: keys {sorted(set(a) ^ set(b))}"
        worst = (0.0, "")
        for key in a:
            worst = max(worst, _largest_difference(a[key], b[key], f"{path}/{key}"))
        return worst
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return float("inf"), f"{path}: lengths {len(a)} and {len(b)}"
        worst = (0.0, "")
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            worst = max(worst, _largest_difference(x, y, f"{path}[{i}]"))
        return worst
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        if abs(a - b) <= 1e-13:
            return 0.0, path
        return abs(a - b) / max(abs(a), abs(b)), path
    return (0.0, path) if a == b else (float("inf"), f"{path}: {a!r} and {b!r}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference", type=Path)
    parser.add_argument("other", type=Path)
    parser.add_argument("--rtol", type=float, default=1e-9)
    args = parser.parse_args(argv)
    files = sorted(args.reference.glob("*.json"))
    if not files:
        parser.error(f"no .json files in {args.reference}")
    failed = 0
    for reference in files:
        other = args.other / reference.name
        if not other.exists():
            print(f"{reference.name}: missing in {args.other}")
            failed += 1
            continue
        worst, where = _largest_difference(
            json.loads(reference.read_text()), json.loads(other.read_text())
        )
        status = "same" if worst <= args.rtol else "DIFFERS"
        print(f"{reference.name}: {status} (largest relative difference {worst:.2g} {where})")
        failed += worst > args.rtol
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
