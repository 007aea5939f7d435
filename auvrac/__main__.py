"""``python -m auvrac``: the same as the ``auvrac`` command."""

import sys

from auvrac.cli import main

sys.exit(main())
