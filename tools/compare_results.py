"""Compare two folders of ``cclearn reproduce`` results, ignoring run times.

Usage::

    python tools/compare_results.py docs/results NEW_DIR [--rtol 1e-9]

Every ``*.json`` of the first folder is compared with the file of the same name in the
second: keys must match, strings and integers exactly, floats to ``--rtol`` (relative; an
absolute difference below 1e-13 counts as equal). Keys naming a time (``seconds``,
``time``, ``fit_s``) and the counts of trials run and read back from a checkpoint are
skipped, on either side. Prints the largest relative difference per file and exits
with status 1 if any file differs, so that a refactoring can show that every published
number reproduces. ``--list`` also prints each differing summary value (the per-trial lists
left out) with both sides and their relative difference: what another machine or version
changes in a published table.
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


def _differences(a, b, path="", in_list=False):
    """(relative difference, where, a, b, inside a list) for every leaf of two JSON values;
    inf where the structures differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        a = {key: value for key, value in a.items() if _compared(key)}
        b = {key: value for key, value in b.items() if _compared(key)}
        if set(a) != set(b):
            yield float("inf"), f"{path}: keys {sorted(set(a) ^ set(b))}", None, None, in_list
            return
        for key in a:
            yield from _differences(a[key], b[key], f"{path}/{key}", in_list)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield float("inf"), f"{path}: lengths {len(a)} and {len(b)}", None, None, in_list
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            yield from _differences(x, y, f"{path}[{i}]", True)
    elif isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        relative = 0.0 if abs(a - b) <= 1e-13 else abs(a - b) / max(abs(a), abs(b))
        yield relative, path, a, b, in_list
    elif a == b:
        yield 0.0, path, a, b, in_list
    else:
        yield float("inf"), f"{path}: {a!r} and {b!r}", a, b, in_list


def _largest_difference(a, b) -> tuple[float, str]:
    """(largest relative difference, where) between two JSON values; inf if the
    structures differ."""
    return max(((d[0], d[1]) for d in _differences(a, b)), default=(0.0, ""))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference", type=Path)
    parser.add_argument("other", type=Path)
    parser.add_argument("--rtol", type=float, default=1e-9)
    parser.add_argument(
        "--list",
        action="store_true",
        help="also print every summary value (not per-trial lists) that differs, both sides",
    )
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
        ours, theirs = json.loads(reference.read_text()), json.loads(other.read_text())
        worst, where = _largest_difference(ours, theirs)
        status = "same" if worst <= args.rtol else "DIFFERS"
        print(f"{reference.name}: {status} (largest relative difference {worst:.2g} {where})")
        if args.list:
            for relative, path, a, b, in_list in _differences(ours, theirs):
                if relative > args.rtol and not in_list:
                    print(f"  {path:<44} {a!r:>24} {b!r:>24}  {relative:.2g}")
        failed += worst > args.rtol
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
