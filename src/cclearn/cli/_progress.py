"""Progress of long fits on stderr: one line per step, with the seconds since the start.

``cclearn fit`` and ``cclearn fit-recording`` show it when the data have more than
:data:`LONG_FIT_ROWS` rows (a fit of that size takes a few seconds; 200,000 rows take
about half a minute) or when stderr is a terminal; ``--quiet`` silences it. The lines
look like ``[   4.2 s] step 2: constraint (state_dependent, iterative)``. The library
itself stays silent: it announces its steps (step 1, step 2, the refinement) as INFO
records of the ``cclearn`` logger, which has no handler unless a caller adds one, as
:meth:`Progress.library_steps` does for the length of a fit.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from collections.abc import Iterator

import click

from ._shared import discard_stream

__all__ = ["LONG_FIT_ROWS", "Progress"]

#: More data rows than this make a fit long enough to report its steps.
LONG_FIT_ROWS = 20_000


class Progress:
    """Step lines on stderr for one command, if ``shown``.

    Parameters
    ----------
    shown : bool
        Whether to print anything; see :meth:`for_rows`.
    started : float, optional
        ``time.perf_counter()`` when the command started; default: now.
    """

    def __init__(self, shown: bool, started: float | None = None) -> None:
        self.shown = shown
        self.started = time.perf_counter() if started is None else started

    @classmethod
    def for_rows(cls, n_rows: int, quiet: bool, started: float | None = None) -> Progress:
        """Shown unless ``quiet``, for more than :data:`LONG_FIT_ROWS` rows or on a terminal."""
        shown = not quiet and (n_rows > LONG_FIT_ROWS or _stderr_is_a_terminal())
        return cls(shown, started)

    def step(self, text: str) -> None:
        """Print ``[seconds s] text`` on stderr (if shown).

        If stderr's reader has gone (``cclearn fit ... 2>&1 | head -1``), nothing more is
        shown and the fit goes on: progress is never a reason to stop.
        """
        if not self.shown:
            return
        try:
            click.echo(f"[{time.perf_counter() - self.started:7.1f} s] {text}", err=True)
        except BrokenPipeError:
            self.shown = False
            discard_stream(sys.stderr)

    @contextlib.contextmanager
    def library_steps(self) -> Iterator[None]:
        """Within the block, the library's step announcements are printed as steps."""
        if not self.shown:
            yield
            return
        logger = logging.getLogger("cclearn")
        handler = _StepHandler(self)
        level = logger.level
        logger.addHandler(handler)
        if logger.getEffectiveLevel() > logging.INFO:
            logger.setLevel(logging.INFO)
        try:
            yield
        finally:
            logger.removeHandler(handler)
            logger.setLevel(level)


class _StepHandler(logging.Handler):
    def __init__(self, progress: Progress) -> None:
        super().__init__(level=logging.INFO)
        self.progress = progress

    def emit(self, record: logging.LogRecord) -> None:
        self.progress.step(record.getMessage())


def _stderr_is_a_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced or closed stderr
        return False
