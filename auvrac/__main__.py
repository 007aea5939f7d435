"""``python -m auvrac``: the same as the ``auvrac`` command."""

import sys

from auvrac.app.cli import main

sys.exit(main())
