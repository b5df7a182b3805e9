"""What every ``cclearn`` command shares: one-line errors, option parsing, output checks.

Every failure the user can cause (a missing file, an unknown column, a non-numeric cell,
too few rows, an invalid parameter, a bad option) ends with one line
``cclearn: error: <message>`` on stderr and exit status 2: click's usage errors are caught
by :class:`OneLineUsage` (each command) and :class:`CommandGroup` (the group), and the
library's ``ValueError`` and ``OSError`` by :class:`CommandGroup` while a command runs.

A reader that stops early (``cclearn fit ... | head -1``) is not an error: the commands
print their results with :func:`echo`, which on a broken pipe points stdout at the null
device and lets the command finish its work (the model is saved); exit status 0, as the
Python documentation recommends for SIGPIPE.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from .. import KINDS
from .._tabular import parse_columns, parse_delimiter

__all__ = [
    "CLI_KINDS",
    "CliError",
    "CommandGroup",
    "OneLineUsage",
    "check_folder",
    "columns",
    "delimiter_option",
    "discard_stream",
    "echo",
    "make_output_folder",
    "model_options",
    "quiet_option",
]

# kinds that need nothing but data; "selection" also needs a Jacobian function
CLI_KINDS = tuple(kind for kind in KINDS if kind != "selection")


class CliError(click.ClickException):
    """A user error: shown as one line ``cclearn: error: …``, exit status 2."""

    exit_code = 2

    def __init__(self, message: object) -> None:
        # a message over several lines would break "one line per error"
        super().__init__(" ".join(str(message).split()))

    def show(self, file=None) -> None:
        click.echo(f"cclearn: error: {self.format_message()}", err=True, file=file)


# raised by click (8.2 and later) for a bare ``cclearn``; older click prints help itself
_NoArgsIsHelp = getattr(click.exceptions, "NoArgsIsHelpError", ())


class OneLineUsage(click.Command):
    """Reports a bad option or argument as one line ``cclearn: error: …``, exit status 2."""

    def make_context(self, info_name, args, parent=None, **extra) -> click.Context:
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as exc:
            raise CliError(exc.format_message()) from None


class CommandGroup(click.Group):
    """Turns the library's ValueError (and OSError from files) into a :class:`CliError`;
    usage errors of the group and of every command are one line too."""

    command_class = OneLineUsage

    def make_context(self, info_name, args, parent=None, **extra) -> click.Context:
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except _NoArgsIsHelp:
            raise  # plain ``cclearn``: click prints the help
        except click.UsageError as exc:
            raise CliError(exc.format_message()) from None

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except BrokenPipeError:
            # stdout closed by its reader, at a line not printed with echo: predict, demo
            # and reproduce print so only once their files are written
            discard_stream(sys.stdout)
            return None
        except click.UsageError as exc:
            raise CliError(exc.format_message()) from None
        except (ValueError, OSError) as exc:
            raise CliError(exc) from None


def echo(message: str = "") -> None:
    """Print one line of results on stdout; once its reader has gone, print nothing more.

    The command goes on (writes its files), and exits with status 0.
    """
    try:
        click.echo(message)
    except BrokenPipeError:
        discard_stream(sys.stdout)


def discard_stream(stream) -> None:
    """Point the file descriptor of ``stream`` (stdout or stderr, whose reader has gone)
    at the null device, so that no later write, nor the final flush at exit, fails again
    (no "Exception ignored" message). A stream without a descriptor (captured in a test)
    is left alone."""
    try:
        descriptor = stream.fileno()
    except (AttributeError, OSError, ValueError):
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, descriptor)
    finally:
        os.close(devnull)


def columns(option: str) -> Callable[[click.Context, click.Parameter, str | None], Any]:
    """Callback parsing a comma-separated column list (``--states x,y``) for ``option``."""

    def convert(ctx: click.Context, param: click.Parameter, value: str | None):
        if value is None:
            return None
        try:
            return parse_columns(value, option)
        except ValueError as exc:
            raise CliError(exc) from None

    return convert


def _delimiter(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    if value is None:
        return None
    try:
        return parse_delimiter(value)
    except ValueError as exc:
        raise CliError(exc) from None


#: ``--delimiter`` of the commands that read CSV files.
delimiter_option = click.option(
    "--delimiter",
    callback=_delimiter,
    metavar="[,|;|tab]",
    help="Field delimiter of CSV data (default: the one of , ; tab in the header line). "
    "Lines starting with # are comments.",
)

#: ``--quiet`` of the commands that fit: no progress lines, no notes on stderr.
quiet_option = click.option(
    "--quiet",
    "-q",
    is_flag=True,
    help="Print no progress (shown for data over 20,000 rows or on a terminal) and no "
    "notes on stderr; errors are still reported.",
)


def _kind(ctx: click.Context, param: click.Parameter, value: str) -> str:
    if value == "selection":
        raise CliError(
            "--kind selection needs the Jacobian function J(x), which cannot be given on the "
            "command line; fit it from Python with "
            "cclearn.ProjectionLearner(kind='selection', jacobian=f), or choose --kind "
            f"{' or '.join(CLI_KINDS)}."
        )
    if value not in CLI_KINDS:
        raise CliError(f"--kind must be one of {', '.join(CLI_KINDS)}; got {value!r}.")
    return value


def model_options(default_kind: str) -> Callable[[Callable], Callable]:
    """The options of a command that fits and saves a model: ``--out MODEL``, ``--kind``
    (default ``default_kind``), ``--n-basis``, ``--n-constraints``, ``--method``, ``--seed``."""
    options = [
        click.option(
            "--out",
            "model_path",
            required=True,
            type=click.Path(path_type=Path),
            metavar="MODEL",
            help="Where to save the fitted model (.npz).",
        ),
        click.option(
            "--kind",
            default=default_kind,
            show_default=True,
            callback=_kind,
            metavar="[" + "|".join(CLI_KINDS) + "]",
            help="Constraint model.",
        ),
        click.option(
            "--n-basis",
            type=click.IntRange(min=1),
            default=16,
            show_default=True,
            help="Radial basis functions.",
        ),
        click.option(
            "--n-constraints",
            type=click.IntRange(min=0),
            default=None,
            help="Fix the number of constraints instead of choosing it.",
        ),
        click.option(
            "--method",
            type=click.Choice(["iterative", "closed_form"]),
            default="iterative",
            show_default=True,
            help="Step 2: Algorithm 1 (Levenberg-Marquardt) or the closed-form estimator.",
        ),
        click.option("--seed", type=int, default=0, show_default=True, help="Random seed."),
    ]

    def decorate(command: Callable) -> Callable:
        for option in reversed(options):
            command = option(command)
        return command

    return decorate


def check_folder(path: Path) -> None:
    """Refuse an output path in a missing folder before any work is done."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise CliError(f"cannot write {str(path)!r}: there is no folder {str(folder)!r}.")


def make_output_folder(out_dir: Path) -> None:
    """Create ``out_dir`` (and parents) or fail with one line saying why."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(
            f"cannot create the output folder {str(out_dir)!r}: {exc.strerror}."
        ) from None
