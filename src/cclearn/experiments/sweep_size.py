"""Paper Fig. 6 (left): the three errors against the size of the training set.

Limit-cycle toy system; test sets keep 150 points. Step 1 uses ``min(16, N // 2)`` basis
functions so that the smallest sets still have more points than centres.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from ._sweep import run_sweep

__all__ = ["DEFAULT_SIZES", "NAME", "run"]

NAME = "sweep-size"
#: Training-set sizes N (the paper: 5 < N < 250).
DEFAULT_SIZES = (10, 20, 50, 100, 150, 250)


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    sizes: Sequence[int] = DEFAULT_SIZES,
    n_test: int = 150,
    progress: bool = True,
) -> dict[str, Any]:
    """Write ``sweep-size.json`` (``points``: per size N, mean/s.d. of each error and S
    per trial), ``sweep-size.md`` and ``sweep-size.png``; return the JSON content."""
    for size in sizes:
        if size < 2:
            raise ValueError(f"training-set sizes must be at least 2; got {size}.")
    return run_sweep(
        NAME,
        "n_train",
        [int(size) for size in sizes],
        lambda size: {"n_train": size, "n_test": n_test, "n_basis": min(16, size // 2)},
        out_dir,
        trials=trials,
        seed=seed,
        jobs=jobs,
        progress=progress,
        xlabel="training points N",
        log_x=True,
        title="Fig. 6 (left): limit-cycle toy, errors against training-set size",
        notes=f"Test sets of {n_test} points; n_basis = min(16, N // 2).",
        extra={"n_test": n_test},
    )
