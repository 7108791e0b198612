"""``python -m semiactive.cli``: the same as the ``semiactive`` command."""

from semiactive.cli.main import main

main()
