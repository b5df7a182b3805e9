"""Paper Fig. 6 (right): the three errors against the noise level of the training data.

Limit-cycle toy system, 150 training and 150 test points. Gaussian noise whose total
variance is ``level`` times that of the noise-free actions is added to π before it is
projected (see :func:`~cclearn.systems.make_toy`), in the training set only.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from ._sweep import run_sweep

__all__ = ["DEFAULT_LEVELS", "NAME", "run"]

NAME = "sweep-noise"
#: Noise levels, as fractions of the variance of the actions (the paper: up to 20 %).
DEFAULT_LEVELS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 50,
    seed: int = 0,
    jobs: int = 2,
    levels: Sequence[float] = DEFAULT_LEVELS,
    n_samples: int = 150,
    progress: bool = True,
) -> dict[str, Any]:
    """Write ``sweep-noise.json`` (``points``: per level, mean/s.d. of each error and S
    per trial), ``sweep-noise.md`` and ``sweep-noise.png``; return the JSON content."""
    return run_sweep(
        NAME,
        "noise",
        [float(level) for level in levels],
        lambda level: {"n_train": n_samples, "n_test": n_samples, "noise": level},
        out_dir,
        trials=trials,
        seed=seed,
        jobs=jobs,
        progress=progress,
        xlabel="noise level (fraction of the variance of u)",
        title="Fig. 6 (right): limit-cycle toy, errors against training noise",
        notes=f"{n_samples} training and test points; noise on the training set only.",
        extra={"n_samples": n_samples},
    )
