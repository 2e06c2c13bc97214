"""``python -m vvtlab``: the same as the ``vvtlab`` console script."""

import sys

from vvtlab.cli import main

sys.exit(main())
