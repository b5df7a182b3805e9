"""``cclearn demo``: the experiment :mod:`cclearn.experiments.demo`, its table printed."""

from __future__ import annotations

from pathlib import Path

import click

from ._shared import OneLineUsage, make_output_folder

__all__ = ["demo"]


@click.command(cls=OneLineUsage)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("cclearn-demo"),
    show_default=True,
    metavar="DIR",
    help="Folder for demo.json and the figures.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option(
    "--trajectories",
    "n_trajectories",
    type=click.IntRange(min=1),
    default=50,
    show_default=True,
    help="Trajectories (of 50 steps) for training and for testing.",
)
def demo(out_dir: Path, seed: int, n_trajectories: int) -> None:
    """Learn a simulated three-link arm's constraints two ways and compare.

    Writes DIR/demo.json, DIR/errors.png and DIR/null_space_<constraint>.png.
    """
    make_output_folder(out_dir)
    # imported here: the experiments need joblib, tqdm and matplotlib, ``--help`` does not
    from ..experiments import demo as experiment

    summary = experiment.run(out_dir, seed=seed, n_trajectories=n_trajectories)
    click.echo(experiment.format_table(summary["results"]))
    click.echo(f"total {summary['total_seconds']:.1f} s; results and figures in {out_dir}")
