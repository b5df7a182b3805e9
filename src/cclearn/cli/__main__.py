"""``python -m cclearn.cli``: the ``cclearn`` command."""

from . import main

main()
