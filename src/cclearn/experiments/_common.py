"""Shared machinery of the experiment runners: seeds, parallel trials, summaries, output.

Every runner seeds trial ``k`` from ``numpy.random.SeedSequence(seed).spawn(n_trials)[k]``,
so a trial's result depends only on ``seed`` and ``k``, not on ``n_jobs`` or on the order
in which the workers finish.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import metrics
from .._atomic import atomic_output
from .._plotting import new_figure, save_figure
from .._step2 import IdentifiabilityWarning
from ._checkpoint import active_folder, load_trial, store_trial, trial_key

__all__ = [
    "BACKENDS",
    "trial_backend",
    "FAILURE_FACTOR",
    "PAPER_SCALE",
    "RunClock",
    "format_median",
    "format_value",
    "markdown_table",
    "paper_entry",
    "plot_errors",
    "projection_errors",
    "prepare_output",
    "run_time_text",
    "run_trials",
    "split_seed",
    "summarise",
    "trial_seeds",
    "write_json",
    "write_text",
]

#: The paper's tables give errors in units of 10⁻².
PAPER_SCALE = 1e-2


def projection_errors(projection: np.ndarray, data: Any) -> dict[str, float]:
    """NPPE and NPOE of a learnt projection on simulated data with ground truth.

    Parameters
    ----------
    projection : ndarray of shape (n_samples, n_action, n_action)
        Ñ at ``data.X``.
    data : cclearn.systems.ConstrainedDataset
        Test data; its total action variance normalises both errors.
    """
    return {
        "nppe": metrics.nppe(data.N, projection, data.Pi, data.U),
        "npoe": metrics.npoe(projection, data.U_ns, data.U_ts, data.U),
    }


def trial_seeds(seed: int, n_trials: int) -> list[int]:
    """One independent 32-bit seed per trial, from ``SeedSequence(seed).spawn(n_trials)``."""
    if n_trials < 1:
        raise ValueError(f"the number of trials must be at least 1; got {n_trials}.")
    children = np.random.SeedSequence(seed).spawn(n_trials)
    return [int(child.generate_state(1)[0]) for child in children]


def split_seed(seed: int, n: int) -> list[int]:
    """``n`` independent 32-bit seeds drawn from one trial seed (e.g. train, test, model)."""
    return [int(value) for value in np.random.SeedSequence(seed).generate_state(n)]


#: The trial backends of :func:`trial_backend`.
BACKENDS = ("local", "dask")
_ON_CLUSTER = False


@contextlib.contextmanager
def trial_backend(backend: str = "local", scheduler: str | None = None, n_jobs: int = 2):
    """Run the :func:`run_trials` calls inside on local processes or a Dask cluster.

    Parameters
    ----------
    backend : {"local", "dask"}, default="local"
        ``"local"``: ``n_jobs`` joblib worker processes on this machine (loky).
        ``"dask"``: joblib's Dask backend on a ``dask.distributed`` cluster, the one at
        ``scheduler`` or, without an address, a local cluster of ``n_jobs`` single-threaded
        worker processes started (and closed) here. Needs ``dask[distributed]``
        (``pip install "cclearn[cluster]"``). Each trial is seeded by its own seed and
        every fit runs its linear algebra on one BLAS thread, so the results are the same
        as a local run's for the same seed (tested).
    scheduler : str or None
        Address of a running scheduler, e.g. ``"tcp://10.0.0.5:8786"`` (``"dask"`` only).
    n_jobs : int, default=2
        Workers of the local cluster (``"dask"`` without ``scheduler``).
    """
    global _ON_CLUSTER
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}; got {backend!r}.")
    if backend == "local":
        if scheduler is not None:
            raise ValueError("a scheduler address needs backend='dask'.")
        yield
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ValueError(
            "the dask backend needs dask.distributed, which is not installed: "
            'pip install "cclearn[cluster]"'
        ) from None
    from joblib import parallel_config

    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=n_jobs, threads_per_worker=1, processes=True, dashboard_address=None
                )
            )
            stack.enter_context(Client(cluster))
        else:
            try:
                stack.enter_context(Client(scheduler, timeout=30))
            except (OSError, TimeoutError, ValueError) as error:
                raise ValueError(
                    f"cannot reach the Dask scheduler at {scheduler!r}: {error}"
                ) from None
        stack.enter_context(parallel_config(backend="dask"))
        _ON_CLUSTER = True
        try:
            yield
        finally:
            _ON_CLUSTER = False


#: Trials that :func:`run_trials` ran and read back from a checkpoint, over the process
#: (counts only grow: a :class:`RunClock` takes the difference, so runs may nest).
_TRIAL_COUNTS = {"run": 0, "read_back": 0}


class RunClock:
    """Wall-clock time of one experiment's run, and how many of the trials it asked
    :func:`run_trials` for were read back from a checkpoint instead of run.

    Made at the start of the run; :meth:`summary` gives the keys that the run's JSON
    holds and :func:`run_time_text` reads.
    """

    def __init__(self) -> None:
        self.started = time.perf_counter()
        self._counted = dict(_TRIAL_COUNTS)

    def summary(self) -> dict[str, float | int]:
        """``seconds`` since the clock was made, ``trials_run`` and ``trials_read_back``."""
        return {
            "seconds": time.perf_counter() - self.started,
            "trials_run": _TRIAL_COUNTS["run"] - self._counted["run"],
            "trials_read_back": _TRIAL_COUNTS["read_back"] - self._counted["read_back"],
        }


def run_time_text(summary: Mapping[str, Any], *, capital: bool = True) -> str:
    """ "Run time 12.3 s", and when trials were read back from a checkpoint how many (the
    time is then that of the trials run, not of the whole experiment). Results written
    before the trial counts were kept give the plain time."""
    text = f"{'R' if capital else 'r'}un time {summary['seconds']:.1f} s"
    read_back = int(summary.get("trials_read_back", 0))
    if read_back:
        total = read_back + int(summary.get("trials_run", 0))
        text += f" ({read_back} of {total} trials read back from the checkpoint, not run)"
    return text


def _quietly(function: Callable[..., Any], seed: int, **kwargs: Any) -> Any:
    """``function(seed, **kwargs)``, ignoring :class:`~cclearn.IdentifiabilityWarning`:
    a trial records the S it found, and a warning per trial, printed by the worker
    through the progress bar, would only garble it (noisy trials warn that their rows
    may be noise, ``cclearn._noise_check``)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentifiabilityWarning)
        return function(seed, **kwargs)


def run_trials(
    function: Callable[..., Any],
    seeds: Sequence[int],
    *,
    n_jobs: int = 2,
    desc: str = "trials",
    progress: bool = True,
    **kwargs: Any,
) -> list[Any]:
    """``[function(seed, **kwargs) for seed in seeds]`` in ``n_jobs`` processes.

    ``function`` must be importable (module level) so that the worker processes can
    unpickle it. A tqdm bar on stderr counts finished trials; results come back in the
    order of ``seeds``. Inside :func:`~cclearn.experiments._checkpoint.trial_checkpoint`
    each trial is saved as it finishes, and trials saved by the same code with the same
    arguments are taken from the folder instead of being run.
    """
    from joblib import Parallel, delayed
    from tqdm import tqdm

    if n_jobs < 1:
        raise ValueError(f"the number of jobs must be at least 1; got {n_jobs}.")
    folder = active_folder()
    collected: list[Any] = [None] * len(seeds)
    missing = list(range(len(seeds)))
    if folder is not None:
        keys = [trial_key(function, seed, kwargs) for seed in seeds]
        missing = []
        for index, key in enumerate(keys):
            found, result = load_trial(folder, key)
            if found:
                collected[index] = result
            else:
                missing.append(index)
    tasks = [delayed(_quietly)(function, seeds[index], **kwargs) for index in missing]
    # inside trial_backend("dask"): every worker of the cluster, whatever n_jobs says
    n_jobs = -1 if _ON_CLUSTER else n_jobs
    results: Iterable[Any] = []
    if tasks:
        try:
            results = Parallel(n_jobs=n_jobs, return_as="generator")(tasks)
        except ValueError as error:  # joblib < 1.4: its Dask backend returns lists only
            if not _ON_CLUSTER or "return_as" not in str(error):
                raise
            results = Parallel(n_jobs=n_jobs)(tasks)
    with tqdm(
        total=len(seeds), desc=desc, unit="trial", file=sys.stderr, disable=not progress
    ) as bar:
        bar.update(len(seeds) - len(missing))
        _TRIAL_COUNTS["read_back"] += len(seeds) - len(missing)
        unstored = 0
        for index, result in zip(missing, results, strict=True):
            collected[index] = result
            _TRIAL_COUNTS["run"] += 1
            if folder is not None and not store_trial(folder, keys[index], result):
                unstored += 1
            bar.update(1)
    if unstored:
        warnings.warn(
            f"{desc}: {unstored} trial results hold objects JSON cannot store; they were "
            "not checkpointed and will run again.",
            RuntimeWarning,
            stacklevel=2,
        )
    return collected


#: A trial whose error exceeds this multiple of the median trial's counts as failed.
FAILURE_FACTOR = 10.0
#: Errors below this are rounding noise: a trial fails only above it, whatever the median.
FAILURE_FLOOR = 1e-12


def summarise(values: Iterable[float]) -> dict[str, float | None]:
    """Mean, sample standard deviation (``ddof=1``; 0 for one value), median, and
    ``failed``: the share of trials above :data:`FAILURE_FACTOR` times the median (or
    times :data:`FAILURE_FLOOR`, for medians at rounding level). NaN-free for JSON."""
    array = np.asarray(list(values), dtype=np.float64)
    mean = float(np.mean(array)) if array.size else math.nan
    sd = float(np.std(array, ddof=1)) if array.size > 1 else 0.0
    median = float(np.median(array)) if array.size else math.nan
    threshold = FAILURE_FACTOR * max(median, FAILURE_FLOOR)
    failed = float(np.mean(array > threshold)) if array.size else math.nan
    return {
        "mean": _finite(mean),
        "sd": _finite(sd),
        "median": _finite(median),
        "failed": _finite(failed),
    }


def format_median(entry: Mapping[str, float | None] | None) -> str:
    """``median (k% failed)``: the median trial and the share of failed trials."""
    if entry is None or entry.get("median") is None:
        return "n/a"
    text = _number(entry["median"])
    failed = entry.get("failed") or 0.0
    return f"{text} ({failed:.0%} failed)" if failed else text


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def paper_entry(mean: float, sd: float | None) -> dict[str, float | None]:
    """A paper value given ×10⁻² in its tables, as a raw ``{"mean", "sd"}``."""
    return {"mean": mean * PAPER_SCALE, "sd": None if sd is None else sd * PAPER_SCALE}


def format_value(entry: Mapping[str, float | None] | None, *, approximate: bool = False) -> str:
    """``mean ± sd`` in raw units, e.g. ``0.0008 ± 0.0002``; ``~1e-09`` for an order only."""
    if entry is None or entry.get("mean") is None:
        return "n/a"
    mean = entry["mean"]
    if approximate or entry.get("sd") is None:
        return f"~{mean:.0e}"
    return f"{_number(mean)} ± {_number(entry['sd'])}"


def _number(value: float) -> str:
    if value == 0:
        return "0"
    if 1e-4 <= abs(value) < 1e4:
        return f"{value:.4g}"
    return f"{value:.2e}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def prepare_output(out_dir: str | os.PathLike) -> Path:
    """Create the output folder (and parents) if missing."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return out_dir


def write_json(path: str | os.PathLike, content: Mapping[str, Any]) -> None:
    """Write ``content`` as indented JSON, atomically."""
    with atomic_output(path, "w") as stream:
        stream.write(json.dumps(content, indent=2, allow_nan=False) + "\n")


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` atomically."""
    with atomic_output(path, "w") as stream:
        stream.write(text)


# ------------------------------------------------------------------- figure
def plot_errors(
    errors: ArrayLike,
    groups: Sequence[str],
    methods: Sequence[str],
    metrics: Sequence[str],
    path: str | os.PathLike,
    *,
    title: str | None = None,
) -> None:
    """Bar chart of errors on a log scale: one panel per metric, bars grouped.

    Parameters
    ----------
    errors : array-like of shape (n_groups, n_methods, n_metrics)
        Positive errors; zero or non-finite values are left out (no bar).
    groups : sequence of n_groups str
        Labels along the x axis (e.g. constraints).
    methods : sequence of n_methods str
        One bar colour per method, named in the legend.
    metrics : sequence of n_metrics str
        Panel titles (e.g. ``"NNCE"``, ``"NPPE"``, ``"NPOE"``).
    path : str or path-like
        Output file.
    title : str, optional
    """
    errors = np.array(errors, dtype=np.float64)
    expected = (len(groups), len(methods), len(metrics))
    if errors.shape != expected:
        raise ValueError(
            f"errors must have shape (n_groups, n_methods, n_metrics) = {expected}; "
            f"got {errors.shape}."
        )
    errors[~(np.isfinite(errors) & (errors > 0))] = np.nan  # a log axis cannot show them
    figure = new_figure((3.2 * len(metrics) + 0.8, 3.6 if len(methods) <= 3 else 4.2))
    axes = figure.subplots(1, len(metrics), squeeze=False)[0]
    positions = np.arange(len(groups))
    width = 0.8 / len(methods)
    # long labels (the 7-joint arm's constraint names) would run into each other
    slanted = max(len(group) for group in groups) * len(groups) > 40
    for m, (axis, metric) in enumerate(zip(axes, metrics, strict=True)):
        for k, method in enumerate(methods):
            offset = (k - (len(methods) - 1) / 2) * width
            axis.bar(positions + offset, errors[:, k, m], width, label=method)
        axis.set_yscale("log")
        axis.set_xticks(positions, list(groups), rotation=30 if slanted else 0,
                        ha="right" if slanted else "center")  # fmt: skip
        axis.set_title(metric)
        axis.grid(axis="y", which="both", alpha=0.3)
    axes[0].set_ylabel("normalised error")
    if len(methods) > 3:  # below the panels, where it hides no bar
        handles, labels = axes[0].get_legend_handles_labels()
        figure.legend(handles, labels, loc="outside lower center", ncol=min(len(methods), 5),
                      fontsize="small", frameon=False)  # fmt: skip
    else:
        axes[-1].legend(loc="best", fontsize="small")
    if title:
        figure.suptitle(title)
    save_figure(figure, path)
