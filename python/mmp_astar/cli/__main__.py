"""``python -m mmp_astar.cli``: the ``mmp`` command."""

import sys

from .main import main

sys.exit(main())
