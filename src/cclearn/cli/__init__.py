"""The ``cclearn`` command line: ``demo``, ``fit``, ``fit-recording``, ``predict`` and
``reproduce``.

It sits on top of the library and adds no learning of its own: one module per command
(:mod:`._demo`, :mod:`._fit`, :mod:`._fit_recording`, :mod:`._predict`,
:mod:`._reproduce`), and in :mod:`._shared` what they share: the option parsing and the
error handling, and in :mod:`._progress` the step lines of long fits. Every failure the
user can cause (a missing file, a file that is not a model, an unknown column, a bad cell,
named ``FILE:LINE:COLUMN``, too few rows, an invalid parameter) ends with one line
``cclearn: error: <message>`` on stderr and exit status 2; a reader closing the output
early is no failure (exit status 0).
"""

from __future__ import annotations

from collections.abc import Sequence

import click

from .. import __version__
from ._demo import demo
from ._fit import fit
from ._fit_recording import fit_recording
from ._predict import predict
from ._reproduce import reproduce
from ._shared import CommandGroup

__all__ = ["main"]


@click.group(cls=CommandGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="cclearn")
def cli() -> None:
    """Constraint-consistent learning: learn null-space projections from (state, action)
    data (Lin & Howard, 2016)."""


for _command in (demo, fit, fit_recording, predict, reproduce):
    cli.add_command(_command)


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``cclearn`` console script."""
    cli.main(args=list(argv) if argv is not None else None, prog_name="cclearn")
