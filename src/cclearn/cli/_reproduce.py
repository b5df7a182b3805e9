"""``cclearn reproduce``: the runners of :mod:`cclearn.experiments`, their tables printed."""

from __future__ import annotations

import time
from pathlib import Path

import click

from ._shared import OneLineUsage, make_output_folder

__all__ = ["reproduce", "reproduce_names"]


def reproduce_names() -> list[str]:
    """The names ``cclearn reproduce`` accepts: those of
    :data:`cclearn.experiments.EXPERIMENTS`, in order, then ``all``."""
    # the names are fixed; listing them here keeps ``cclearn --help`` from importing
    # joblib and matplotlib through the experiments subpackage
    return [
        "toy",
        "arm",
        "arm-dt0.1",
        "rank",
        "sweep-size",
        "sweep-noise",
        "trajectories",
        "adapt",
        "compare",
        "surfaces",
        "wiping",
        "lwr",
        "all",
    ]


@click.command(cls=OneLineUsage)
@click.argument("experiment", type=click.Choice(reproduce_names()), metavar="EXPERIMENT")
@click.option(
    "--trials",
    type=click.IntRange(min=1),
    default=50,
    show_default=True,
    help="Trials per setting; trial k is seeded by SeedSequence(SEED).spawn(TRIALS)[k].",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option(
    "--jobs",
    type=click.IntRange(min=1),
    default=2,
    show_default=True,
    help="Worker processes for the trials.",
)
@click.option(
    "--backend",
    type=click.Choice(["local", "dask"]),
    default="local",
    show_default=True,
    help="Where the trials run: local worker processes, or a Dask cluster (needs "
    "dask[distributed]; the same results for the same seed).",
)
@click.option(
    "--scheduler",
    metavar="ADDRESS",
    default=None,
    help="With --backend dask: the scheduler's address (e.g. tcp://host:8786); without "
    "it a local cluster of --jobs workers is started.",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("cclearn-results"),
    show_default=True,
    metavar="DIR",
    help="Folder for <name>.json, <name>.md and <name>.png.",
)
@click.option(
    "--checkpoint",
    "checkpoint",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    metavar="DIR",
    help="Save each finished trial in DIR and reuse those saved by the same code with the "
    "same settings: rerun the same command to resume an interrupted run.",
)
def reproduce(
    experiment: str,
    trials: int,
    seed: int,
    jobs: int,
    backend: str,
    scheduler: str | None,
    out_dir: Path,
    checkpoint: Path | None,
) -> None:
    """Reproduce a table or figure of the paper (§4), or all of them.

    toy: Table 1; arm: Table 2 (arm-dt0.1: the same with the arm simulated at dt 0.1 s
    instead of 0.05 s); rank: Fig. 4; sweep-size and sweep-noise: Fig. 6;
    trajectories: Fig. 7; adapt: a learnt constraint and policy carried to a new
    constraint and a new task (§2); compare: the iterative against the closed-form
    constraint estimator; surfaces: curved-surface recordings; wiping: the paper's
    motivation on a 7-joint arm (tables at new tilts and centres); lwr: Table 2 on a
    7-joint arm (the KUKA LBR iiwa 14), constraints of 1 to 5 operational-space rows.
    Writes DIR/<name>.json, DIR/<name>.md (the paper's values beside ours) and
    DIR/<name>.png. With --backend dask the trials run on a Dask cluster (the one at
    --scheduler, or a local one). With --checkpoint every finished trial is saved, and a
    rerun of the same command after an interruption runs only the trials still missing;
    a change to cclearn or to the settings runs them all again.
    """
    from ..experiments import EXPERIMENTS
    from ..experiments._checkpoint import trial_checkpoint
    from ..experiments._common import trial_backend

    if scheduler is not None and backend != "dask":
        raise click.UsageError("--scheduler needs --backend dask.")
    make_output_folder(out_dir)
    names = list(EXPERIMENTS) if experiment == "all" else [experiment]
    started = time.perf_counter()
    if checkpoint is not None:
        make_output_folder(checkpoint)
    with trial_backend(backend, scheduler, jobs), trial_checkpoint(checkpoint):
        for name in names:
            EXPERIMENTS[name](out_dir, trials=trials, seed=seed, jobs=jobs)
            click.echo((out_dir / f"{name}.md").read_text(encoding="utf-8"))
    click.echo(f"total {time.perf_counter() - started:.1f} s; results and figures in {out_dir}")
