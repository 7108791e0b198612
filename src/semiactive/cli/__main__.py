"""``python -m semiactive.cli``: the same as the ``semiactive`` command."""

import sys

from semiactive.cli.main import main

sys.exit(main())
