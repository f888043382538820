"""``python -m walksim`` is the ``walksim`` command."""

import sys

from .app.cli import main

sys.exit(main())
